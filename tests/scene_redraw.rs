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
                assert_eq!(handed, b.positions, "the last frame's positions come back");
                assert_eq!(r.positions(), a.positions.as_slice());
            }),
        ),
        (
            "and the next",
            Box::new(|r, _| {
                let mut handed = b.positions.clone();
                r.swap_positions(&mut handed);
                assert_eq!(handed, a.positions);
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
