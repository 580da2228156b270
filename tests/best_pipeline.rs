//! The `best` pipeline on real molecules against the f64 reference caster: every variant compiles,
//! the nearest atom per pixel matches, van der Waals radii work (in v2–v4 too), chunked positions
//! follow a trajectory, and the shipped shader files are the embedded ones.

#![allow(clippy::unwrap_used)] // test helpers, not only #[test] fns, unwrap

use atomcast::camera::Camera;
use atomcast::intersect::RootForm;
use atomcast::io::{self, Frame};
use atomcast::reference::{self, Shape};
use atomcast::render::best::{BestRenderer, DepthMode, Proxy, Variant};
use atomcast::render::target::{ColorFormat, DepthFormat, RenderTarget};
use atomcast::render::{DrawParams, Headless, RadiusChoice, ShaderVersion, SphereRenderer, element_colors};
use glam::DVec3;

const PDB: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/../shared/data/adk_open.pdb");
const DCD: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/../shared/data/adk_dims.dcd");

fn headless() -> Headless {
    Headless::new(64, 64).unwrap_or_else(|e| panic!("no headless OpenGL context: {e}"))
}

fn frame(system: &io::System, index: usize) -> Frame {
    let mut f = Frame::default();
    system.trajectory.read_frame(index, &mut f).unwrap();
    f
}

fn fitted(f: &Frame, r: f64, w: u32, h: u32) -> Camera {
    let (lo, hi) = f.bounding_box().unwrap();
    let v = |p: [f32; 3]| DVec3::new(f64::from(p[0]), f64::from(p[1]), f64::from(p[2]));
    Camera::fit(v(lo), v(hi), r, f64::from(w) / f64::from(h))
}

fn mismatches(a: &[u32], b: &[u32]) -> usize {
    a.iter().zip(b).filter(|(x, y)| x != y).count()
}

#[test]
fn every_variant_compiles_and_clip_control_loads() {
    let h = headless();
    let gl = h.gl();
    let clip = h.clip_control();
    assert!(clip.is_some(), "llvmpipe offers GL 4.5: glClipControl must load ({})", h.description());
    for roots in RootForm::ALL {
        for proxy in [Proxy::TangentQuad, Proxy::Cube, Proxy::Billboard] {
            for depth in [DepthMode::Reversed, DepthMode::Standard { near: None }] {
                let v = Variant { roots, proxy, depth, eye_relative: roots == RootForm::Stable, near_cap: true };
                let r = BestRenderer::new(gl, v, clip).unwrap_or_else(|e| panic!("{}: {e}", v.name()));
                assert_eq!(r.variant(), v);
                r.destroy(gl);
            }
        }
    }
    // without clip control, reversed depth falls back to fitted standard depth
    let r = BestRenderer::new(gl, Variant::BEST, None).unwrap();
    assert_eq!(r.variant().depth, DepthMode::Standard { near: None });
    assert!(!r.reversed_z());
    r.destroy(gl);
}

#[test]
fn shipped_files_are_the_embedded_ones() {
    let dir = std::path::Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/shaders/best"));
    let e = atomcast::render::best::embedded_source();
    assert_eq!(std::fs::read_to_string(dir.join("VertexShader.vert")).unwrap(), e.vertex);
    assert_eq!(std::fs::read_to_string(dir.join("FragmentShader.frag")).unwrap(), e.fragment);
}

/// The ids `version` draws of `positions` (per-atom `radii`) with `cam` at 320×240: `best` through
/// [`BestRenderer`] (its fast path), a teaching stage through [`SphereRenderer`].
fn ids_of(
    h: &Headless,
    version: ShaderVersion,
    cam: &Camera,
    positions: &[[f32; 3]],
    radii: &[f32],
    colors: &[[f32; 3]],
) -> Vec<u32> {
    ids_with(h, version, true, cam, positions, radii, colors)
}

/// [`ids_of`], `best` through its fast path or, with `fast_path` off, its forward pass.
fn ids_with(
    h: &Headless,
    version: ShaderVersion,
    fast_path: bool,
    cam: &Camera,
    positions: &[[f32; 3]],
    radii: &[f32],
    colors: &[[f32; 3]],
) -> Vec<u32> {
    let gl = h.gl();
    let target = RenderTarget::new(gl, 320, 240, ColorFormat::Rgba8, DepthFormat::Float32).unwrap();
    target.bind(gl);
    let params = DrawParams::new(*cam, 320, 240, version);
    if version == ShaderVersion::Best {
        let mut r = BestRenderer::new(gl, Variant::BEST, h.clip_control()).unwrap();
        r.set_fast_path(gl, fast_path).unwrap();
        r.set_colors(gl, colors);
        r.set_radii(gl, radii);
        r.set_positions(gl, positions);
        r.draw(gl, &params).unwrap();
        r.destroy(gl);
    } else {
        let mut r = SphereRenderer::new(gl).unwrap();
        r.set_colors(gl, colors);
        r.set_radii(gl, radii);
        r.set_positions(gl, positions);
        r.draw(gl, &params).unwrap();
        r.destroy(gl);
    }
    let ids = target.read_ids(gl);
    target.destroy(gl);
    ids
}

/// The f64 reference's ids of `positions` (per-atom `radii`) with `cam` at 320×240.
fn reference_of(cam: &Camera, positions: &[[f32; 3]], radii: &[f32]) -> reference::ReferenceImage {
    let radii64: Vec<f64> = radii.iter().map(|&x| f64::from(x)).collect();
    reference::cast(cam, 320, 240, &reference::centres_of(positions), Shape::Spheres(&radii64))
}

/// Draw `positions` with per-atom `radii` through `best` and compare ids to the reference.
fn best_vs_reference(
    h: &Headless,
    cam: &Camera,
    positions: &[[f32; 3]],
    radii: &[f32],
    colors: &[[f32; 3]],
) -> (usize, usize) {
    let ids = ids_of(h, ShaderVersion::Best, cam, positions, radii, colors);
    let reference = reference_of(cam, positions, radii);
    (mismatches(&ids, &reference.ids()), reference.covered_count())
}

#[test]
fn nearest_atom_per_pixel_matches_the_reference_with_fixed_and_vdw_radii() {
    let h = headless();
    let system = io::open_system(None, std::path::Path::new(PDB)).unwrap();
    let f = frame(&system, 0);
    let colors = element_colors(&system.topology);
    for choice in [RadiusChoice::Fixed(1.2), RadiusChoice::VDW] {
        let radii = choice.radii(&system.topology);
        let cam = fitted(&f, f64::from(choice.max_radius(&system.topology)), 320, 240);
        let (bad, covered) = best_vs_reference(&h, &cam, &f.positions, &radii, &colors);
        eprintln!("{choice:?}: {bad} of {covered}");
        assert!(covered > 8_000, "{choice:?}: the molecule fills the view ({covered})");
        // pixels whose centre lies within float rounding of a silhouette or an intersection curve
        assert!(bad * 1000 <= covered, "{choice:?}: {bad} of {covered} pixels name another atom");
    }
    // vdw radii differ from 1.2 Å, so the images must differ: the per-atom radii are really used
    let fixed = vec![1.2f32; f.positions.len()];
    let vdw = RadiusChoice::VDW.radii(&system.topology);
    assert!(vdw.iter().any(|&r| (r - 1.2).abs() > 0.1));
    let cam = fitted(&f, 2.0, 320, 240);
    let gl = h.gl();
    let target = RenderTarget::new(gl, 320, 240, ColorFormat::Rgba8, DepthFormat::Float32).unwrap();
    let mut r = BestRenderer::new(gl, Variant::BEST, h.clip_control()).unwrap();
    r.set_colors(gl, &colors);
    r.set_positions(gl, &f.positions);
    let mut images = Vec::new();
    for radii in [&fixed, &vdw] {
        r.set_radii(gl, radii);
        target.bind(gl);
        r.draw(gl, &DrawParams::new(cam, 320, 240, ShaderVersion::V4)).unwrap();
        images.push(target.read_ids(gl));
    }
    assert!(mismatches(&images[0], &images[1]) > 1000);
    r.destroy(gl);
    target.destroy(gl);
}

#[test]
fn sphere_renderer_v2_to_v4_honour_vdw_radii() {
    let h = Headless::new(320, 240).unwrap_or_else(|e| panic!("no headless OpenGL context: {e}"));
    let gl = h.gl();
    let system = io::open_system(None, std::path::Path::new(PDB)).unwrap();
    let f = frame(&system, 0);
    let radii = RadiusChoice::VDW.radii(&system.topology);
    let radii64: Vec<f64> = radii.iter().map(|&x| f64::from(x)).collect();
    let cam = fitted(&f, 2.0, 320, 240);
    let reference = reference::cast(&cam, 320, 240, &reference::centres_of(&f.positions), Shape::Spheres(&radii64));
    let mut s = SphereRenderer::new(gl).unwrap();
    s.set_colors(gl, &element_colors(&system.topology));
    RadiusChoice::VDW.apply(gl, &mut s, &system.topology);
    s.set_positions(gl, &f.positions);
    let coverage: Vec<bool> = reference.coverage();
    for v in [ShaderVersion::V2, ShaderVersion::V3, ShaderVersion::V4] {
        h.bind();
        s.draw(gl, &DrawParams::new(cam, 320, 240, v)).unwrap();
        let ids = h.read_ids();
        let covered_diff = ids.iter().zip(&coverage).filter(|(i, c)| (**i != 0) != **c).count();
        assert!(covered_diff * 200 <= reference.covered_count(), "{v}: coverage differs in {covered_diff} pixels");
    }
    s.destroy(gl);
}

#[test]
fn chunked_positions_follow_the_trajectory() {
    let h = headless();
    let gl = h.gl();
    let system = io::open_system(Some(std::path::Path::new(PDB)), std::path::Path::new(DCD)).unwrap();
    let colors = element_colors(&system.topology);
    let f0 = frame(&system, 0);
    let last = frame(&system, system.trajectory.frame_count() - 1);
    let cam = fitted(&f0, 1.2, 320, 240);
    let target = RenderTarget::new(gl, 320, 240, ColorFormat::Rgba8, DepthFormat::Float32).unwrap();
    let mut r = BestRenderer::new(gl, Variant::BEST, h.clip_control()).unwrap();
    r.set_colors(gl, &colors);
    r.set_radius(1.2);
    r.set_positions(gl, &f0.positions);
    target.bind(gl);
    r.draw(gl, &DrawParams::new(cam, 320, 240, ShaderVersion::V4)).unwrap();
    let after_first = r.stats().bytes_uploaded;
    // the next frame keeps the chunks and uploads nothing by itself (a jump to a far-off
    // conformation may re-split chunks, which uploads the permuted tables once): the draw sends the
    // eye-space centres of the atoms it draws, 16 bytes each (+ 16 for a point: its rectangle, first
    // atom and count, shared by the atoms of a cluster)
    r.set_positions(gl, &frame(&system, 1).positions);
    let per_frame = r.stats().bytes_uploaded - after_first;
    assert_eq!(per_frame, 0, "a new frame uploads nothing until it is drawn");
    r.draw(gl, &DrawParams::new(cam, 320, 240, ShaderVersion::V4)).unwrap();
    let sent = r.stats().bytes_last_frame;
    assert!(sent > 0 && sent <= 32 * r.stats().atoms as u64, "{sent} bytes for {} atoms drawn", r.stats().atoms);
    r.set_positions(gl, &last.positions);
    r.draw(gl, &DrawParams::new(cam, 320, 240, ShaderVersion::V4)).unwrap();
    let ids = target.read_ids(gl);
    let reference = reference::cast(
        &cam,
        320,
        240,
        &reference::centres_of(&last.positions),
        Shape::Spheres(&vec![1.2; last.positions.len()]),
    );
    let bad = mismatches(&ids, &reference.ids());
    let before = reference::cast(
        &cam,
        320,
        240,
        &reference::centres_of(&f0.positions),
        Shape::Spheres(&vec![1.2; f0.positions.len()]),
    );
    assert!(mismatches(&before.ids(), &reference.ids()) > 5000, "the frames differ");
    assert!(bad * 1000 <= reference.covered_count(), "{bad} pixels differ from the last frame's reference");
    r.destroy(gl);
    target.destroy(gl);
}

#[test]
fn the_forward_pass_catches_up_with_frames_only_the_fast_path_had() {
    let h = headless();
    let gl = h.gl();
    let system = io::open_system(Some(std::path::Path::new(PDB)), std::path::Path::new(DCD)).unwrap();
    let (f0, f1) = (frame(&system, 0), frame(&system, 97));
    let cam = fitted(&f0, 1.2, 320, 240);
    let params = DrawParams::new(cam, 320, 240, ShaderVersion::Best);
    let target = RenderTarget::new(gl, 320, 240, ColorFormat::Rgba8, DepthFormat::Float32).unwrap();
    let mut r = BestRenderer::new(gl, Variant::BEST, h.clip_control()).unwrap();
    assert!(r.fast_path(), "llvmpipe has glClipControl: best draws through the fast path");
    r.set_colors(gl, &element_colors(&system.topology));
    r.set_positions(gl, &f0.positions);
    target.bind(gl);
    r.draw(gl, &params).unwrap();
    // a new frame goes to the fast path alone …
    r.set_positions(gl, &f1.positions);
    r.draw(gl, &params).unwrap();
    let fast = target.read_ids(gl);
    // … and the forward pass draws that frame, not the first, once the fast path is switched off
    r.set_fast_path(gl, false).unwrap();
    r.draw(gl, &params).unwrap();
    let forward = target.read_ids(gl);
    let covered = fast.iter().filter(|&&i| i != 0).count();
    assert!(covered > 1000);
    assert!(mismatches(&fast, &forward) * 1000 <= covered, "{} of {covered} differ", mismatches(&fast, &forward));
    // both show frame 97, not frame 0 (were both stale they would agree too)
    let cast = |f: &Frame| {
        reference::cast(
            &cam,
            320,
            240,
            &reference::centres_of(&f.positions),
            Shape::Spheres(&vec![1.2; f.positions.len()]),
        )
    };
    let (last, first) = (cast(&f1), cast(&f0));
    assert!(mismatches(&first.ids(), &last.ids()) > 5000, "frames 0 and 97 look alike");
    for (what, ids) in [("fast path", &fast), ("forward pass", &forward)] {
        let bad = mismatches(ids, &last.ids());
        assert!(bad * 1000 <= last.covered_count(), "the {what}: {bad} pixels differ from frame 97's reference");
    }
    r.destroy(gl);
    target.destroy(gl);
    h.destroy();
}

#[test]
fn an_orthographic_view_matches_the_reference_in_every_ray_cast_version() {
    let h = headless();
    let system = io::open_system(None, std::path::Path::new(PDB)).unwrap();
    let f = frame(&system, 0);
    let colors = element_colors(&system.topology);
    let radii = RadiusChoice::VDW.radii(&system.topology);
    let mut cam = fitted(&f, 2.0, 320, 240);
    cam.orbit(0.6, -0.3);
    let ortho = cam.toggled_projection();
    assert!(ortho.is_orthographic());
    let reference = reference_of(&ortho, &f.positions, &radii);
    let covered = reference.covered_count();
    assert!(covered > 8_000, "the molecule fills the view ({covered})");
    // best through its fast path and through its forward pass, and v4
    for (version, fast, what) in [
        (ShaderVersion::Best, true, "best"),
        (ShaderVersion::Best, false, "best forward"),
        (ShaderVersion::V4, false, "v4"),
    ] {
        let ids = ids_with(&h, version, fast, &ortho, &f.positions, &radii, &colors);
        let bad = mismatches(&ids, &reference.ids());
        eprintln!("{what}, orthographic: {bad} of {covered}");
        assert!(bad * 1000 <= covered, "{what}: {bad} of {covered} pixels name another atom");
    }
    // v2 and v3 keep the proxy's depth (two spheres that overlap can show the wrong one), but their
    // discs are the spheres' outlines: parallel rays, not rays from an eye the view does not have
    let coverage = reference.coverage();
    for version in [ShaderVersion::V2, ShaderVersion::V3] {
        let ids = ids_with(&h, version, false, &ortho, &f.positions, &radii, &colors);
        let bad = ids.iter().zip(&coverage).filter(|(i, c)| (**i != 0) != **c).count();
        eprintln!("{version}, orthographic: coverage differs in {bad} of {covered}");
        assert!(bad * 200 <= covered, "{version}: coverage differs in {bad} of {covered} pixels");
    }
    // the perspective image of the same camera is another image: the projection is really used
    let perspective =
        mismatches(&ids_of(&h, ShaderVersion::Best, &cam, &f.positions, &radii, &colors), &reference.ids());
    assert!(perspective * 2 > covered, "perspective against the orthographic reference: {perspective}");
}
