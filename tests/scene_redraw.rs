//! The viewer redraws its scene only when something the scene shows changed
//! (`MoleculeRenderer::draw_if_changed`): a redraw for the panel alone draws nothing, and every
//! change of atoms (set, or handed over by `swap_positions`), colours, radii, camera, size, version or
//! shaders draws again.

#![allow(clippy::unwrap_used)] // test helpers: a failed unwrap is a failed test

use atomcast::camera::Camera;
use atomcast::io::{self, Frame};
use atomcast::render::target::{ColorFormat, DepthFormat, RenderTarget};
use atomcast::render::{DrawParams, Headless, MoleculeRenderer, ShaderVersion, element_colors};
use glam::DVec3;

const GRO: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/data/droplet.gro");
const XTC: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/data/droplet.xtc");

#[test]
fn the_scene_is_drawn_again_only_when_what_it_shows_changed() {
    let h = Headless::new(160, 120).unwrap_or_else(|e| panic!("no headless OpenGL context: {e}"));
    let gl = h.gl();
    let system = io::open_system(Some(std::path::Path::new(GRO)), std::path::Path::new(XTC)).unwrap();
    let (mut a, mut b) = (Frame::default(), Frame::default());
    system.trajectory.read_frame(0, &mut a).unwrap();
    system.trajectory.read_frame(system.trajectory.frame_count() - 1, &mut b).unwrap();
    assert_ne!(a.positions, b.positions, "the two frames differ");
    let (lo, hi) = a.bounding_box().unwrap();
    let cam = Camera::fit(DVec3::from_array(lo.map(f64::from)), DVec3::from_array(hi.map(f64::from)), 1.2, 4.0 / 3.0);
    let colors = element_colors(&system.topology);
    let mut r = MoleculeRenderer::new(gl, h.clip_control()).unwrap();
    let scene = RenderTarget::new(gl, 160, 120, ColorFormat::Rgba8, DepthFormat::Float32).unwrap();
    let other = RenderTarget::new(gl, 160, 120, ColorFormat::Rgba8, DepthFormat::Float32).unwrap();
    r.set_colors(&colors);
    r.set_positions(&a.positions);
    let params = DrawParams::new(cam, 160, 120, ShaderVersion::Best);

    scene.bind(gl);
    assert!(r.draw_if_changed(gl, &params).unwrap(), "the first draw draws");
    let first = scene.read_ids(gl);
    assert!(first.iter().any(|&id| id != 0), "the droplet is on screen");
    // the same again draws nothing: a target bound now stays empty
    other.bind(gl);
    assert!(!r.draw_if_changed(gl, &params).unwrap(), "nothing changed");
    assert!(other.read_ids(gl).iter().all(|&id| id == 0), "a skipped draw drew nothing");
    // and setting what is already set changes nothing
    r.set_colors(&colors);
    r.set_radius(atomcast::render::DEFAULT_RADIUS);
    assert!(!r.draw_if_changed(gl, &params).unwrap(), "the same colours and radius");

    // each change draws again, into whatever is bound
    let mut turned = cam;
    turned.orbit(0.1, 0.0);
    type Change<'a> = Box<dyn Fn(&mut MoleculeRenderer, &mut DrawParams) + 'a>;
    let mut changes: Vec<(&str, Change)> = vec![
        ("a new frame", Box::new(|r, _| r.set_positions(&b.positions))),
        (
            "a frame handed over",
            Box::new(|r, _| {
                let mut handed = a.positions.clone();
                r.swap_positions(&mut handed);
                assert_eq!(r.positions(), a.positions.as_slice());
            }),
        ),
        (
            "and the next",
            Box::new(|r, _| {
                let mut handed = b.positions.clone();
                r.swap_positions(&mut handed);
                assert_eq!(r.positions(), b.positions.as_slice());
            }),
        ),
        ("other colours", Box::new(|r, _| r.set_colors(&vec![[0.2, 0.9, 0.1]; colors.len()]))),
        ("another radius", Box::new(|r, _| r.set_radius(1.5))),
        ("the camera", Box::new(move |_, p| p.camera = turned)),
        ("the size", Box::new(|_, p| p.width = 150)),
        ("the version", Box::new(|_, p| p.version = ShaderVersion::V4)),
        ("the shaders", Box::new(|r, _| r.reload_shaders(gl, None).unwrap())),
        ("the light", Box::new(|_, p| p.light.intensity = 0.5)),
        ("a plain draw in between", Box::new(|r, p| r.draw(gl, p).unwrap())),
        ("a redraw asked for", Box::new(|r, _| r.redraw_next())),
    ];
    let mut p = params;
    for (what, change) in changes.iter_mut() {
        change(&mut r, &mut p);
        scene.bind(gl);
        assert!(r.draw_if_changed(gl, &p).unwrap(), "{what}: drawn again");
        assert!(!r.draw_if_changed(gl, &p).unwrap(), "{what}: then not again");
    }
    drop(changes);

    // what a changed draw leaves is what a plain draw of the same state gives
    let mut fresh = MoleculeRenderer::new(gl, h.clip_control()).unwrap();
    fresh.set_colors(&colors);
    fresh.set_positions(&b.positions);
    r.set_colors(&colors);
    r.set_radius(atomcast::render::DEFAULT_RADIUS);
    scene.bind(gl);
    assert!(r.draw_if_changed(gl, &params).unwrap());
    other.bind(gl);
    fresh.draw(gl, &params).unwrap();
    assert_eq!(scene.read_ids(gl), other.read_ids(gl), "frame b, both ways");
    assert_ne!(scene.read_ids(gl), first, "frame b is not frame a");
    fresh.destroy(gl);
    r.destroy(gl);
    scene.destroy(gl);
    other.destroy(gl);
    h.destroy();
}

/// A frame handed over is drawn by `best` without a copy: the fast path keeps the frame itself, and
/// lets go of it as it takes the next. So the allocation a hand-over gives back is, from the fourth
/// on, that of the frame handed over two before: never one the fast path still draws from. (The
/// first frame builds the chunks and is not kept; the third finds no free allocation yet.)
#[test]
fn frames_handed_over_come_back_once_no_renderer_holds_them() {
    let h = Headless::new(160, 120).unwrap_or_else(|e| panic!("no headless OpenGL context: {e}"));
    let gl = h.gl();
    let system = io::open_system(Some(std::path::Path::new(GRO)), std::path::Path::new(XTC)).unwrap();
    let frames: Vec<Frame> = (0..system.trajectory.frame_count().min(6))
        .map(|i| {
            let mut f = Frame::default();
            system.trajectory.read_frame(i, &mut f).unwrap();
            f
        })
        .collect();
    let (lo, hi) = frames[0].bounding_box().unwrap();
    let cam = Camera::fit(DVec3::from_array(lo.map(f64::from)), DVec3::from_array(hi.map(f64::from)), 1.2, 4.0 / 3.0);
    let params = DrawParams::new(cam, 160, 120, ShaderVersion::Best);
    let colors = element_colors(&system.topology);
    let mut r = MoleculeRenderer::new(gl, h.clip_control()).unwrap();
    let mut fresh = MoleculeRenderer::new(gl, h.clip_control()).unwrap();
    r.set_colors(&colors);
    fresh.set_colors(&colors);
    let target = RenderTarget::new(gl, 160, 120, ColorFormat::Rgba8, DepthFormat::Float32).unwrap();
    let mut handed_over = Vec::new();
    let mut buffer = Vec::new();
    for (k, f) in frames.iter().enumerate() {
        // the reader fills the allocation it was given back
        buffer.clear();
        buffer.extend_from_slice(&f.positions);
        handed_over.push(buffer.as_ptr());
        r.swap_positions(&mut buffer);
        assert_eq!(r.positions(), f.positions.as_slice(), "frame {k}");
        if k >= 3 {
            assert!(buffer.capacity() >= f.positions.len(), "frame {k}: an allocation came back");
            assert_eq!(buffer.as_ptr(), handed_over[k - 2], "frame {k}: the one handed over two frames before");
        }
        target.bind(gl);
        r.draw(gl, &params).unwrap();
        let drawn = target.read_ids(gl);
        fresh.set_positions(&f.positions);
        fresh.draw(gl, &params).unwrap();
        assert_eq!(drawn, target.read_ids(gl), "frame {k}: the frame handed over is drawn as one set");
    }
    fresh.destroy(gl);
    r.destroy(gl);
    target.destroy(gl);
    h.destroy();
}

/// An image at another size than the window (the viewer's I) leaves no buffers of its size in
/// `best`'s fast path, and one at the window's own size keeps the window's (and its seed).
#[test]
fn an_image_of_another_size_gives_its_buffers_back() {
    let h = Headless::new(160, 120).unwrap_or_else(|e| panic!("no headless OpenGL context: {e}"));
    let gl = h.gl();
    let system = io::open_system(Some(std::path::Path::new(GRO)), std::path::Path::new(XTC)).unwrap();
    let mut a = Frame::default();
    system.trajectory.read_frame(0, &mut a).unwrap();
    let (lo, hi) = a.bounding_box().unwrap();
    let cam = Camera::fit(DVec3::from_array(lo.map(f64::from)), DVec3::from_array(hi.map(f64::from)), 1.2, 4.0 / 3.0);
    let mut r = MoleculeRenderer::new(gl, h.clip_control()).unwrap();
    r.set_colors(&element_colors(&system.topology));
    r.set_positions(&a.positions);
    let window = DrawParams::new(cam, 160, 120, ShaderVersion::Best);
    let scene = RenderTarget::new(gl, 160, 120, ColorFormat::Rgba8, DepthFormat::Float32).unwrap();
    scene.bind(gl);
    r.draw(gl, &window).unwrap();
    assert!(r.best().fast_path(), "best draws through its fast path here");
    assert_eq!(r.best().fast_gbuffer_size(), Some((160, 120)));
    // the window's size: nothing given back
    let same = r.draw_image(gl, &window).unwrap();
    assert_eq!(same.len(), 160 * 120 * 4);
    assert_eq!(r.best().fast_gbuffer_size(), Some((160, 120)));
    // a larger image: drawn, then its buffers go
    let large = r.draw_image(gl, &DrawParams { width: 1280, height: 960, ..window }).unwrap();
    assert!(large.chunks_exact(4).filter(|p| p[..3] != large[..3]).count() > 10_000, "the droplet is in the image");
    assert_eq!(r.best().fast_gbuffer_size(), None, "the image's G-buffer was given back");
    scene.bind(gl);
    r.draw(gl, &window).unwrap();
    assert_eq!(r.best().fast_gbuffer_size(), Some((160, 120)), "the window's is made again");
    scene.destroy(gl);
    r.destroy(gl);
}
