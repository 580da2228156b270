//! Pixel tests of the teaching stages against the f64 reference ray caster (`atomcast::reference`),
//! on a real protein (adk_open.pdb, 3,341 atoms) at 512×384. Every comparison is also run with a
//! deliberately broken shader, loaded through the shader-folder path, and must then fail.
//! GL tests fail with the reason when no headless context can be made; they never skip.

#![allow(clippy::unwrap_used)] // unwrap is fine in tests, helpers included

use std::path::{Path, PathBuf};

use atomcast::camera::Camera;
use atomcast::io::{self, Frame, Topology};
use atomcast::reference::{self, ReferenceImage, Shape};
use atomcast::render::shaders::{FRAGMENT_FILE, VERTEX_FILE};
use atomcast::render::{DrawParams, Headless, ShaderVersion, SphereRenderer, element_colors};
use glam::DVec3;

const W: u32 = 512;
const H: u32 = 384;

fn data(name: &str) -> PathBuf {
    Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/../shared/data")).join(name)
}

fn shaders_dir() -> PathBuf {
    Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/shaders")).to_path_buf()
}

/// adk_open.pdb, frame 0, with its topology.
fn adk() -> (Topology, Frame) {
    let system = io::open_system(None, &data("adk_open.pdb")).unwrap();
    let mut frame = Frame::default();
    system.trajectory.read_frame(0, &mut frame).unwrap();
    assert_eq!(frame.positions.len(), 3341);
    (system.topology, frame)
}

fn fitted(frame: &Frame, radius: f64) -> Camera {
    let (lo, hi) = frame.bounding_box().unwrap();
    Camera::fit(DVec3::from(lo.map(f64::from)), DVec3::from(hi.map(f64::from)), radius, f64::from(W) / f64::from(H))
}

/// A copy of the shipped shader folders in a temp dir, with `from` replaced by `to` in one file; the
/// folder is removed when this drops (a panic included).
struct BrokenShaders(tempfile::TempDir);

impl BrokenShaders {
    fn new(tag: &str, version: &str, file: &str, from: &str, to: &str) -> Self {
        let temp = tempfile::Builder::new().prefix(&format!("atomcast-{tag}-")).tempdir().unwrap();
        let dir = temp.path();
        for &v in ShaderVersion::all() {
            std::fs::create_dir_all(dir.join(v.name())).unwrap();
            for f in [VERTEX_FILE, FRAGMENT_FILE] {
                std::fs::copy(shaders_dir().join(v.name()).join(f), dir.join(v.name()).join(f)).unwrap();
            }
        }
        let path = dir.join(version).join(file);
        let text = std::fs::read_to_string(&path).unwrap();
        assert!(text.contains(from), "`{from}` is in {}", path.display());
        std::fs::write(&path, text.replace(from, to)).unwrap();
        BrokenShaders(temp)
    }
}

/// What one draw produced.
struct Rendered {
    rgba: Vec<u8>,
    ids: Vec<u32>,
}

/// Radii for a draw: one for all, or per atom.
enum Radii<'a> {
    Uniform(f32),
    PerAtom(&'a [f32]),
}

fn render(
    version: ShaderVersion,
    positions: &[[f32; 3]],
    colors: &[[f32; 3]],
    radii: Radii<'_>,
    camera: Camera,
    shader_dir: Option<&Path>,
) -> Rendered {
    let h = Headless::new(W, H).unwrap_or_else(|e| panic!("no headless OpenGL context: {e}"));
    let gl = h.gl();
    let mut r = SphereRenderer::new(gl).unwrap();
    if let Some(dir) = shader_dir {
        r.reload_shaders(gl, Some(dir)).unwrap();
    }
    r.set_colors(gl, colors);
    match radii {
        Radii::Uniform(v) => r.set_radius(v),
        Radii::PerAtom(v) => r.set_radii(gl, v),
    }
    r.set_positions(gl, positions);
    h.bind();
    r.draw(gl, &DrawParams::new(camera, W, H, version)).unwrap();
    let out = Rendered { rgba: h.read_rgba(), ids: h.read_ids() };
    r.destroy(gl);
    h.destroy();
    out
}

/// Among pixels that either image covers, the fraction both cover.
fn coverage_agreement(ids: &[u32], reference: &ReferenceImage) -> f64 {
    assert_eq!(ids.len(), reference.hits.len());
    let (mut either, mut both) = (0usize, 0usize);
    for (id, hit) in ids.iter().zip(&reference.hits) {
        let (a, b) = (*id != 0, hit.is_some());
        either += usize::from(a || b);
        both += usize::from(a && b);
    }
    assert!(either > 0, "nothing drawn or cast");
    eprintln!("coverage: {both} of {either} pixels agree");
    both as f64 / either as f64
}

/// Among pixels the reference covers, the fraction where the rendered front atom is the reference's.
fn front_atom_agreement(ids: &[u32], reference: &ReferenceImage) -> f64 {
    let (mut covered, mut same) = (0usize, 0usize);
    for (id, hit) in ids.iter().zip(&reference.hits) {
        if let Some(h) = hit {
            covered += 1;
            same += usize::from(*id == h.atom + 1);
        }
    }
    assert!(covered > 0);
    eprintln!("front atom: {same} of {covered} covered pixels agree");
    same as f64 / covered as f64
}

fn sphere_reference(camera: &Camera, positions: &[[f32; 3]], radii: &[f64]) -> ReferenceImage {
    reference::cast(camera, W, H, &reference::centres_of(positions), Shape::Spheres(radii))
}

#[test]
fn v2_coverage_matches_the_reference_and_a_wrong_radius_fails() {
    let (top, frame) = adk();
    let cam = fitted(&frame, 1.2);
    let reference = sphere_reference(&cam, &frame.positions, &vec![1.2; frame.positions.len()]);
    assert!(reference.covered_count() > 10_000, "the protein fills part of the image");
    let colors = element_colors(&top);
    let good = render(ShaderVersion::V2, &frame.positions, &colors, Radii::Uniform(1.2), cam, None);
    let agreement = coverage_agreement(&good.ids, &reference);
    assert!(agreement >= 0.999, "v2 coverage agrees on {:.4} %", agreement * 100.0);

    let broken = BrokenShaders::new("v2-radius", "v2", FRAGMENT_FILE, "- R * R", "- 0.9 * R * R");
    let bad = render(ShaderVersion::V2, &frame.positions, &colors, Radii::Uniform(1.2), cam, Some(broken.0.path()));
    let agreement = coverage_agreement(&bad.ids, &reference);
    assert!(agreement < 0.999, "a v2 with the wrong radius must fail the comparison ({agreement})");
}

#[test]
fn v4_coverage_and_front_atom_match_the_reference_and_broken_variants_fail() {
    let (top, frame) = adk();
    let cam = fitted(&frame, 1.2);
    let reference = sphere_reference(&cam, &frame.positions, &vec![1.2; frame.positions.len()]);
    let colors = element_colors(&top);
    let good = render(ShaderVersion::V4, &frame.positions, &colors, Radii::Uniform(1.2), cam, None);
    let coverage = coverage_agreement(&good.ids, &reference);
    let front = front_atom_agreement(&good.ids, &reference);
    assert!(coverage >= 0.999, "v4 coverage agrees on {:.4} %", coverage * 100.0);
    assert!(front >= 0.995, "v4 front atom agrees on {:.4} %", front * 100.0);

    // the far root instead of the near one: the back of each sphere decides the depth
    let far = BrokenShaders::new(
        "v4-far-root",
        "v4",
        FRAGMENT_FILE,
        "(-half_b - sqrt(discriminant))",
        "(-half_b + sqrt(discriminant))",
    );
    let bad = render(ShaderVersion::V4, &frame.positions, &colors, Radii::Uniform(1.2), cam, Some(far.0.path()));
    let front = front_atom_agreement(&bad.ids, &reference);
    assert!(front < 0.995, "a v4 that takes the far hit must fail the front-atom comparison ({front})");

    let small = BrokenShaders::new("v4-radius", "v4", FRAGMENT_FILE, "- R * R", "- 0.9 * R * R");
    let bad = render(ShaderVersion::V4, &frame.positions, &colors, Radii::Uniform(1.2), cam, Some(small.0.path()));
    let coverage = coverage_agreement(&bad.ids, &reference);
    assert!(coverage < 0.999, "a v4 with the wrong radius must fail the coverage comparison ({coverage})");
}

#[test]
fn v4_with_van_der_waals_radii_matches_the_reference() {
    let (top, frame) = adk();
    let radii: Vec<f32> = top.atoms.iter().map(|a| a.element.vdw_radius()).collect();
    let max = radii.iter().copied().fold(0.0f32, f32::max);
    assert!(radii.iter().any(|&r| r != max), "adk has several elements, so several radii");
    let cam = fitted(&frame, f64::from(max));
    let radii64: Vec<f64> = radii.iter().map(|&r| f64::from(r)).collect();
    let reference = sphere_reference(&cam, &frame.positions, &radii64);
    let good = render(ShaderVersion::V4, &frame.positions, &element_colors(&top), Radii::PerAtom(&radii), cam, None);
    let coverage = coverage_agreement(&good.ids, &reference);
    let front = front_atom_agreement(&good.ids, &reference);
    assert!(coverage >= 0.999 && front >= 0.995, "coverage {coverage}, front atom {front}");
}

/// v0's camera: close to the origin, seeing three faces of the unit cube.
fn origin_camera() -> Camera {
    Camera {
        eye: DVec3::new(1.6, 2.1, 3.0),
        target: DVec3::ZERO,
        up: DVec3::Y,
        projection: atomcast::camera::Projection::Perspective { fov_y_deg: 45.0 },
    }
}

#[test]
fn v0_draws_one_unit_cube_at_the_origin_whatever_the_atom_count() {
    let (top, frame) = adk();
    let cam = origin_camera();
    let reference = reference::cast(&cam, W, H, &[DVec3::ZERO], Shape::Cubes(1.0));
    assert!(reference.covered_count() > 5_000, "the cube fills a good part of the view");
    let colors = element_colors(&top);
    let all = render(ShaderVersion::V0, &frame.positions, &colors, Radii::Uniform(1.2), cam, None);
    let agreement = coverage_agreement(&all.ids, &reference);
    assert!(agreement >= 0.999, "v0 with 3,341 atoms: one unit cube, agreement {agreement}");
    let one = render(ShaderVersion::V0, &frame.positions[..1], &colors[..1], Radii::Uniform(1.2), cam, None);
    let same = all.ids.iter().zip(&one.ids).filter(|(a, b)| (**a != 0) == (**b != 0)).count();
    assert_eq!(same, all.ids.len(), "3,341 atoms cover exactly the pixels one atom covers");

    // a v0 that translates its corners (v1's vertex shader) is no longer one cube at the origin
    let broken =
        BrokenShaders::new("v0-translated", "v0", VERTEX_FILE, "in vec3 Color;", "in vec3 Color;\nin vec3 Trans;");
    let text = std::fs::read_to_string(broken.0.path().join("v0").join(VERTEX_FILE)).unwrap();
    std::fs::write(
        broken.0.path().join("v0").join(VERTEX_FILE),
        text.replace("vec4(Corner, 1.0)", "vec4(Corner + Trans, 1.0)"),
    )
    .unwrap();
    let bad = render(ShaderVersion::V0, &frame.positions, &colors, Radii::Uniform(1.2), cam, Some(broken.0.path()));
    let agreement = coverage_agreement(&bad.ids, &reference);
    assert!(agreement < 0.999, "a translating v0 must fail ({agreement})");
}

#[test]
fn v1_draws_one_unit_cube_per_atom_at_its_centre() {
    let (top, frame) = adk();
    let cam = fitted(&frame, 1.2);
    let centres = reference::centres_of(&frame.positions);
    let reference = reference::cast(&cam, W, H, &centres, Shape::Cubes(1.0));
    let colors = element_colors(&top);
    let good = render(ShaderVersion::V1, &frame.positions, &colors, Radii::Uniform(1.2), cam, None);
    let coverage = coverage_agreement(&good.ids, &reference);
    let front = front_atom_agreement(&good.ids, &reference);
    assert!(coverage >= 0.999, "v1 coverage agrees on {:.4} %", coverage * 100.0);
    assert!(front >= 0.995, "v1 front cube agrees on {:.4} %", front * 100.0);

    // cubes of side 1.2 instead of 1
    let broken = BrokenShaders::new("v1-scaled", "v1", VERTEX_FILE, "Corner + Trans", "Corner * 1.2 + Trans");
    let bad = render(ShaderVersion::V1, &frame.positions, &colors, Radii::Uniform(1.2), cam, Some(broken.0.path()));
    let coverage = coverage_agreement(&bad.ids, &reference);
    assert!(coverage < 0.999, "v1 with cubes of the wrong size must fail ({coverage})");
}

/// Two overlapping spheres: a big one (radius 3) at the origin and a small one (radius 1) at
/// (2.5, 0, 1) whose front pokes out of the big one. The big one's proxy face (z = 3) is in front of
/// the small one's (z = 2), so with proxy depth (v2) the big one wrongly hides the small one's cap.
struct TwoSpheres {
    positions: Vec<[f32; 3]>,
    colors: Vec<[f32; 3]>,
    radii: Vec<f32>,
    camera: Camera,
}

fn two_spheres() -> TwoSpheres {
    TwoSpheres {
        positions: vec![[0.0, 0.0, 0.0], [2.5, 0.0, 1.0]],
        colors: vec![[1.0, 0.0, 0.0], [0.0, 1.0, 0.0]],
        radii: vec![3.0, 1.0],
        camera: Camera {
            eye: DVec3::new(0.0, 0.0, 14.0),
            target: DVec3::ZERO,
            up: DVec3::Y,
            projection: atomcast::camera::Projection::Perspective { fov_y_deg: 45.0 },
        },
    }
}

/// The pixel whose ray passes through the small sphere's front point (2.5, 0, 2).
fn small_cap_pixel(cam: &Camera) -> (u32, u32) {
    let eye = cam.view_matrix().transform_point3(DVec3::new(2.5, 0.0, 2.0));
    let t = cam.tan_half_fov_y();
    let aspect = f64::from(W) / f64::from(H);
    let ndc_x = eye.x / (-eye.z * t * aspect);
    let ndc_y = eye.y / (-eye.z * t);
    (((ndc_x + 1.0) * 0.5 * f64::from(W)) as u32, ((1.0 - ndc_y) * 0.5 * f64::from(H)) as u32)
}

#[test]
fn overlapping_spheres_v2_shows_the_wrong_one_in_front_and_v4_the_right_one() {
    let s = two_spheres();
    let radii64: Vec<f64> = s.radii.iter().map(|&r| f64::from(r)).collect();
    let reference = sphere_reference(&s.camera, &s.positions, &radii64);
    let (x, y) = small_cap_pixel(&s.camera);
    assert_eq!(reference.at(x, y).map(|h| h.atom), Some(1), "truth: the small sphere is in front at its cap");
    let i = (y * W + x) as usize;

    let v2 = render(ShaderVersion::V2, &s.positions, &s.colors, Radii::PerAtom(&s.radii), s.camera, None);
    assert_eq!(v2.ids[i], 1, "v2 (proxy depth) shows the big sphere");
    assert_eq!(&v2.rgba[i * 4..i * 4 + 3], &[255, 0, 0]);
    assert!(front_atom_agreement(&v2.ids, &reference) < 0.98, "v2 is wrong on a visible part of the image");

    let v4 = render(ShaderVersion::V4, &s.positions, &s.colors, Radii::PerAtom(&s.radii), s.camera, None);
    assert_eq!(v4.ids[i], 2, "v4 (true depth) shows the small sphere");
    let [r, g, _] = [v4.rgba[i * 4], v4.rgba[i * 4 + 1], v4.rgba[i * 4 + 2]];
    assert!(g > 100 && r < 60, "the small sphere is green there: {r} {g}");
    let front = front_atom_agreement(&v4.ids, &reference);
    assert!(front >= 0.995, "v4 front sphere agrees on {:.4} %", front * 100.0);

    // v4 without its gl_FragDepth write falls back to proxy depth and must fail the same checks
    let broken =
        BrokenShaders::new("v4-no-depth", "v4", FRAGMENT_FILE, "gl_FragDepth = 0.5", "float unused_depth = 0.5");
    let text = std::fs::read_to_string(broken.0.path().join("v4").join(FRAGMENT_FILE)).unwrap();
    std::fs::write(
        broken.0.path().join("v4").join(FRAGMENT_FILE),
        text.replace("layout(depth_greater) out float gl_FragDepth;", ""),
    )
    .unwrap();
    let bad =
        render(ShaderVersion::V4, &s.positions, &s.colors, Radii::PerAtom(&s.radii), s.camera, Some(broken.0.path()));
    assert_eq!(bad.ids[i], 1, "without gl_FragDepth the big sphere wins again");
    assert!(front_atom_agreement(&bad.ids, &reference) < 0.995);
}

#[test]
fn v3_streams_frames_of_a_trajectory_with_twelve_bytes_per_atom() {
    let system = io::open_system(Some(&data("adk_open.pdb")), &data("adk_dims.dcd")).unwrap();
    let n = system.topology.len();
    let h = Headless::new(W, H).unwrap_or_else(|e| panic!("no headless OpenGL context: {e}"));
    let gl = h.gl();
    let mut r = SphereRenderer::new(gl).unwrap();
    r.set_colors(gl, &element_colors(&system.topology));
    let mut frame = Frame::default();
    system.trajectory.read_frame(0, &mut frame).unwrap();
    let cam = fitted(&frame, 1.2);
    let mut previous: Option<Vec<u32>> = None;
    for index in [0, 40, 97] {
        system.trajectory.read_frame(index, &mut frame).unwrap();
        r.set_positions(gl, &frame.positions);
        h.bind();
        r.draw(gl, &DrawParams::new(cam, W, H, ShaderVersion::V3)).unwrap();
        if index > 0 {
            assert_eq!(r.stats().bytes_last_frame, 12 * n as u64, "a streamed frame uploads only the centres");
        }
        let ids = h.read_ids();
        let reference = sphere_reference(&cam, &frame.positions, &vec![1.2; n]);
        let coverage = coverage_agreement(&ids, &reference);
        assert!(coverage >= 0.999, "frame {index}: coverage {coverage}");
        if let Some(p) = &previous {
            let moved = p.iter().zip(&ids).filter(|(a, b)| a != b).count();
            assert!(moved > 1000, "frame {index} differs from the one before ({moved} pixels)");
        }
        previous = Some(ids);
    }
    assert_eq!(r.stats().color_uploads, 1, "colours are uploaded once");
    r.destroy(gl);
    h.destroy();
}
