//! Stress tests of the `best` pipeline on llvmpipe against the f64 reference caster, each with a
//! control variant (a documented `best::Variant`) that must fail, so each test is shown to bite:
//! - telephoto pair: two overlapping spheres filling the view from 10 to 10⁴ Å away;
//! - far from the origin: a molecule and its camera moved by 10⁵ Å, and 10⁻³ Å camera steps there;
//! - grazing rays and an eye in or next to an atom: no NaN or infinity, the near-plane cap is drawn;
//! - the proxy covers every pixel the sphere covers, at fields of view from 10° to 120°.
//!
//! GL tests fail (never skip) when no headless context can be made.

#![allow(clippy::unwrap_used)] // test helpers, not only #[test] fns, unwrap

use atomcast::camera::{Camera, Projection};
use atomcast::intersect::RootForm;
use atomcast::io::{self, Frame};
use atomcast::reference::{self, Shape, ray_sphere};
use atomcast::render::best::{BestRenderer, DepthMode, Proxy, Variant};
use atomcast::render::target::{ColorFormat, DepthFormat, RenderTarget};
use atomcast::render::{DrawParams, Headless, ShaderVersion};
use glam::DVec3;

const PDB: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/../shared/data/adk_open.pdb");

struct Image {
    ids: Vec<u32>,
    rgba: Vec<[f32; 4]>,
    depth: Vec<f32>,
}

fn headless() -> Headless {
    Headless::new(16, 16).unwrap_or_else(|e| panic!("no headless OpenGL context: {e}"))
}

/// Draw spheres (f64 centres, radii) with `variant` into a `w`×`h` RGBA32F / float-depth target.
fn render(h: &Headless, variant: Variant, cam: &Camera, centres: &[DVec3], radii: &[f32], w: u32, ht: u32) -> Image {
    let gl = h.gl();
    let depth = match variant.depth {
        DepthMode::Standard { near: Some(_) } => DepthFormat::Fixed24,
        _ => DepthFormat::Float32,
    };
    let target = RenderTarget::new(gl, w, ht, ColorFormat::Rgba32F, depth).unwrap();
    let mut r = BestRenderer::new(gl, variant, h.clip_control()).unwrap();
    let colors: Vec<[f32; 3]> = (0..centres.len()).map(|i| [0.3 + 0.1 * (i % 7) as f32, 0.5, 0.8]).collect();
    r.set_colors(gl, &colors);
    r.set_radii(gl, radii);
    r.set_positions_f64(gl, centres);
    target.bind(gl);
    r.draw(gl, &DrawParams::new(*cam, w, ht, ShaderVersion::V4)).unwrap();
    let image = Image { ids: target.read_ids(gl), rgba: target.read_rgba_f32(gl), depth: target.read_depth(gl) };
    r.destroy(gl);
    target.destroy(gl);
    image
}

fn wide(radii: &[f32]) -> Vec<f64> {
    radii.iter().map(|&r| f64::from(r)).collect()
}

/// (pixels whose front sphere differs, outside the depth-resolution band; coverage differences).
fn telephoto_errors(h: &Headless, variant: Variant, distance: f64) -> (usize, usize) {
    let (w, ht) = (512, 512);
    let centres = [DVec3::new(-0.9, 0.0, 0.0), DVec3::new(0.9, 0.2, -0.6)];
    let radii = [1.5f32, 1.5];
    let target = DVec3::new(0.0, 0.1, -0.3);
    let eye = target + DVec3::new(0.0, 0.0, distance);
    // the pair spans about 4.8 × 3 Å: narrow the field until it fills the image
    let fov = 2.0 * (2.6 / distance).atan().to_degrees();
    let cam = Camera { eye, target, up: DVec3::Y, projection: Projection::Perspective { fov_y_deg: fov } };
    let img = render(h, variant, &cam, &centres, &radii, w, ht);
    let reference = reference::cast(&cam, w, ht, &centres, Shape::Spheres(&wide(&radii)));
    // a 32-bit float depth stores depth to a relative 2⁻²⁴: closer surfaces than this are a tie
    let band = 4.0 * distance * f64::from(f32::EPSILON);
    let ref_ids = reference.ids();
    let (mut front, mut coverage) = (0, 0);
    for y in 0..ht {
        for x in 0..w {
            let k = (y * w + x) as usize;
            let want = ref_ids[k];
            let got = img.ids[k];
            if (want != 0) != (got != 0) {
                coverage += 1;
            } else if want != 0 && want != got {
                let (o, d) = cam.pixel_ray(x, y, w, ht);
                let ta = ray_sphere(o, d, centres[0], 1.5);
                let tb = ray_sphere(o, d, centres[1], 1.5);
                let tie = matches!((ta, tb), (Some(a), Some(b)) if (a - b).abs() < band);
                if !tie {
                    front += 1;
                }
            }
        }
    }
    (front, coverage)
}

#[test]
fn telephoto_pair_matches_the_reference_from_10_to_10000_angstrom() {
    let h = headless();
    let control = Variant { roots: RootForm::EyeOrigin, ..Variant::BEST };
    for distance in [10.0, 1e2, 1e3, 1e4] {
        let (front, coverage) = telephoto_errors(&h, Variant::BEST, distance);
        assert_eq!(front, 0, "best at {distance} Å: {front} pixels show the wrong sphere in front");
        assert!(coverage <= 2, "best at {distance} Å: coverage differs in {coverage} pixels");
        let (cf, cc) = telephoto_errors(&h, control, distance);
        eprintln!("{distance} Å: best ({front}, {coverage}), eye-origin roots ({cf}, {cc})");
        if distance >= 1e3 {
            assert!(cf > 0 || cc > 2, "the eye-origin control must fail at {distance} Å: ({cf}, {cc})");
        }
    }
    // a standard 24-bit depth buffer with a 0.5 Å near plane loses the front sphere from 10³ Å
    let std24 = Variant { depth: DepthMode::Standard { near: Some(0.5) }, ..Variant::BEST };
    for distance in [1e3, 1e4] {
        let (front, _) = telephoto_errors(&h, std24, distance);
        assert!(front > 0, "the 24-bit control must fail at {distance} Å");
    }
}

fn adk() -> (Vec<DVec3>, Vec<f32>) {
    let system = io::open_system(None, std::path::Path::new(PDB)).unwrap();
    let mut f = Frame::default();
    system.trajectory.read_frame(0, &mut f).unwrap();
    (atomcast::scene::widen(&f.positions), vec![1.2; f.positions.len()])
}

fn zoomed_adk_camera(centres: &[DVec3]) -> Camera {
    let lo = centres.iter().fold(DVec3::INFINITY, |a, &p| a.min(p));
    let hi = centres.iter().fold(DVec3::NEG_INFINITY, |a, &p| a.max(p));
    let mut cam = Camera::fit(lo, hi, 1.2, 1.0);
    cam.orbit(0.4, 0.3);
    cam.zoom_toward(cam.target, 0.35);
    cam
}

fn differing(a: &[u32], b: &[u32]) -> usize {
    a.iter().zip(b).filter(|(x, y)| x != y).count()
}

#[test]
fn a_molecule_far_from_the_origin_renders_as_at_the_origin() {
    let h = headless();
    let (centres, radii) = adk();
    let shift = DVec3::splat(1e5);
    let moved: Vec<DVec3> = centres.iter().map(|&p| p + shift).collect();
    let (w, ht) = (400, 400);
    // in perspective and in the orthographic view of the same camera
    for cam in [zoomed_adk_camera(&centres), zoomed_adk_camera(&centres).toggled_projection()] {
        let mut far_cam = cam;
        far_cam.eye += shift;
        far_cam.target += shift;
        let world_f32 = Variant { eye_relative: false, ..Variant::BEST };
        for (variant, must_pass) in [(Variant::BEST, true), (world_f32, false)] {
            let near = render(&h, variant, &cam, &centres, &radii, w, ht);
            let far = render(&h, variant, &far_cam, &moved, &radii, w, ht);
            let covered = near.ids.iter().filter(|&&i| i != 0).count();
            assert!(covered > 50_000, "the molecule fills the view: {covered}");
            let diff = differing(&near.ids, &far.ids);
            let what = format!("{} {:?}", variant.name(), cam.projection);
            eprintln!("{what}: {diff} of {} pixels differ", w * ht);
            let ok = diff * 1000 <= (w * ht) as usize;
            assert_eq!(ok, must_pass, "{what}: {diff} pixels differ between origin and 10⁵ Å");
        }
    }
}

/// Parallel rays see the same from anywhere on the view axis: the orthographic view with its eye
/// 10⁵ Å back gives the image of the eye near the molecule. `best`'s fast path puts its depth's eye
/// before the nearest atom whatever the camera's. The control is the forward pass, whose depth is
/// fitted between planes 10⁵ Å away: it loses depth precision there, and its image changes (137 of
/// 131,009 pixels here).
#[test]
fn an_orthographic_view_from_far_along_its_axis_is_the_near_one() {
    let h = headless();
    let (centres, radii) = adk();
    let (w, ht) = (400, 400);
    let cam = zoomed_adk_camera(&centres).toggled_projection();
    let mut far_cam = cam;
    far_cam.eye -= cam.forward() * 1e5;
    let near = render(&h, Variant::BEST, &cam, &centres, &radii, w, ht);
    let far = render(&h, Variant::BEST, &far_cam, &centres, &radii, w, ht);
    let covered = near.ids.iter().filter(|&&i| i != 0).count();
    assert!(covered > 50_000, "the molecule fills the view: {covered}");
    assert_eq!(differing(&near.ids, &far.ids), 0, "the fast path from 10⁵ Å back");
    let gl = h.gl();
    let forward = |cam: &Camera| {
        let target = RenderTarget::new(gl, w, ht, ColorFormat::Rgba32F, DepthFormat::Float32).unwrap();
        let mut r = BestRenderer::new(gl, Variant::BEST, h.clip_control()).unwrap();
        r.set_fast_path(gl, false).unwrap();
        r.set_radii(gl, &radii);
        r.set_colors(gl, &vec![[0.5; 3]; centres.len()]);
        r.set_positions_f64(gl, &centres);
        target.bind(gl);
        r.draw(gl, &DrawParams::new(*cam, w, ht, ShaderVersion::V4)).unwrap();
        let ids = target.read_ids(gl);
        r.destroy(gl);
        target.destroy(gl);
        ids
    };
    let control = differing(&forward(&cam), &forward(&far_cam));
    eprintln!("forward pass from 10⁵ Å back: {control} of {covered} pixels differ");
    assert!(control > 0, "the control (the forward pass from 10⁵ Å back) saw no difference: the scene tests nothing");
}

/// Mean x (pixels) of the covered pixel centres: a sub-pixel measure of where the disc is.
fn centroid_x(ids: &[u32], w: u32) -> f64 {
    let (mut sum, mut n) = (0.0, 0usize);
    for (k, &id) in ids.iter().enumerate() {
        if id != 0 {
            sum += (k % w as usize) as f64 + 0.5;
            n += 1;
        }
    }
    sum / n.max(1) as f64
}

/// Largest |measured − predicted| silhouette shift (px) over ten 10⁻³ Å camera steps at 10⁵ Å.
fn step_error(h: &Headless, variant: Variant) -> (f64, f64) {
    let (w, ht) = (512, 512);
    let base = DVec3::splat(1e5) + DVec3::new(0.1234, -0.0567, 0.0891);
    let centre = [base];
    let radii = [2.0f32];
    let mut worst: f64 = 0.0;
    let mut total_predicted = 0.0;
    let (mut gpu0, mut ref0) = (0.0, 0.0);
    for step in 0..=10 {
        let dx = 1e-3 * f64::from(step);
        let eye = base + DVec3::new(dx, 0.0, 60.0);
        let cam = Camera {
            eye,
            target: eye - DVec3::Z * 60.0,
            up: DVec3::Y,
            projection: Projection::Perspective { fov_y_deg: 10.0 },
        };
        let img = render(h, variant, &cam, &centre, &radii, w, ht);
        let reference = reference::cast(&cam, w, ht, &centre, Shape::Spheres(&[2.0]));
        let (g, r) = (centroid_x(&img.ids, w), centroid_x(&reference.ids(), w));
        if step == 0 {
            (gpu0, ref0) = (g, r);
        }
        total_predicted = r - ref0;
        worst = worst.max(((g - gpu0) - (r - ref0)).abs());
    }
    (worst, total_predicted)
}

#[test]
fn thousandth_of_an_angstrom_camera_steps_move_the_silhouette_as_predicted_at_1e5() {
    let h = headless();
    let (worst, predicted) = step_error(&h, Variant::BEST);
    eprintln!("best: worst {worst:.4} px over a predicted {predicted:.3} px");
    assert!(predicted.abs() > 0.3, "ten steps move the disc by a measurable amount: {predicted}");
    assert!(worst <= 0.05, "best: silhouette off the predicted position by {worst} px");
    let (control, _) = step_error(&h, Variant { eye_relative: false, ..Variant::BEST });
    eprintln!("world-f32 control: worst {control:.4} px");
    assert!(control > 0.05, "the world-f32 control must fail: {control}");
}

/// Spheres around an eye at the origin looking down −Z, one containing the eye and one whose surface
/// is closer than the near plane, plus a field of spheres that graze many pixel rays.
fn near_scene() -> (Vec<DVec3>, Vec<f32>) {
    let mut centres = vec![DVec3::new(0.3, 0.1, -0.2), DVec3::new(-2.2, -1.0, -1.2)];
    let mut radii = vec![1.5f32, 2.0];
    for i in 0..400 {
        let f = f64::from(i);
        centres.push(DVec3::new(
            (f * 0.618).fract() * 40.0 - 20.0,
            (f * 0.414).fract() * 40.0 - 20.0,
            -3.0 - (f * 0.732).fract() * 30.0,
        ));
        radii.push(0.3 + (i % 5) as f32 * 0.4);
    }
    (centres, radii)
}

/// (non-finite values, pixels where the near plane cuts an atom but nothing is drawn).
fn near_errors(h: &Headless, variant: Variant, fov: f64) -> (usize, usize) {
    let (w, ht) = (320, 240);
    let (centres, radii) = near_scene();
    let cam = Camera {
        eye: DVec3::ZERO,
        target: DVec3::NEG_Z,
        up: DVec3::Y,
        projection: Projection::Perspective { fov_y_deg: fov },
    };
    let img = render(h, variant, &cam, &centres, &radii, w, ht);
    let bad_values = img.rgba.iter().flatten().chain(&img.depth).filter(|v| !v.is_finite()).count();
    let mut missing_cap = 0;
    // the cap lies on the near plane (it lay 1.001 times as far, and cut the surface between)
    let near = atomcast::render::best::REVERSED_Z_NEAR;
    for y in 0..ht {
        for x in 0..w {
            let (o, d) = cam.pixel_ray(x, y, w, ht);
            let p = o + d * (near / -d.z);
            let inside = centres.iter().zip(&radii).take(2).any(|(&c, &r)| p.distance(c) < f64::from(r) * 0.999);
            if inside && img.ids[(y * w + x) as usize] == 0 {
                missing_cap += 1;
            }
        }
    }
    (bad_values, missing_cap)
}

#[test]
fn grazing_rays_and_an_eye_inside_an_atom_give_no_nan_and_a_cap() {
    let h = headless();
    for fov in [30.0, 90.0, 120.0] {
        let (bad, missing) = near_errors(&h, Variant::BEST, fov);
        assert_eq!(bad, 0, "fov {fov}: {bad} NaN or infinite values");
        assert_eq!(missing, 0, "fov {fov}: the near-plane cap misses {missing} pixels");
        let (cbad, cmissing) = near_errors(&h, Variant { near_cap: false, ..Variant::BEST }, fov);
        assert_eq!(cbad, 0);
        assert!(cmissing > 1000, "the no-cap control must leave the cut atoms out: {cmissing}");
    }
}

/// Pixels the reference covers that `variant` leaves empty, with spheres at the corners, the edges
/// (half off-screen) and the centre of a `fov`° view.
fn holes(h: &Headless, variant: Variant, fov: f64) -> (usize, usize) {
    let (w, ht) = (320, 240);
    let aspect = f64::from(w) / f64::from(ht);
    let cam = Camera {
        eye: DVec3::ZERO,
        target: DVec3::NEG_Z,
        up: DVec3::Y,
        projection: Projection::Perspective { fov_y_deg: fov },
    };
    let t = (fov.to_radians() * 0.5).tan();
    let mut centres = Vec::new();
    let mut radii = Vec::new();
    for (nx, ny) in [
        (-0.9, -0.9),
        (0.9, -0.9),
        (-0.9, 0.9),
        (0.9, 0.9),
        (1.0, 0.0),
        (-1.0, 0.3),
        (0.2, 1.0),
        (0.0, -1.0),
        (0.0, 0.0),
    ] {
        for (k, depth) in [8.0, 20.0].into_iter().enumerate() {
            centres.push(DVec3::new(nx * t * aspect * depth, ny * t * depth, -depth));
            radii.push((0.08 * t * depth) as f32 * (1.0 + k as f32 * 0.5));
        }
    }
    let img = render(h, variant, &cam, &centres, &radii, w, ht);
    let reference = reference::cast(&cam, w, ht, &centres, Shape::Spheres(&wide(&radii)));
    let missing = reference.ids().iter().zip(&img.ids).filter(|(r, g)| **r != 0 && **g == 0).count();
    (missing, reference.covered_count())
}

#[test]
fn the_tangent_quad_leaves_no_holes_from_10_to_120_degrees() {
    let h = headless();
    let mut control_holes = 0;
    for fov in [10.0, 45.0, 90.0, 120.0] {
        let (missing, covered) = holes(&h, Variant::BEST, fov);
        assert!(covered > 2000, "fov {fov}: the spheres are on screen ({covered})");
        assert_eq!(missing, 0, "fov {fov}: {missing} holes of {covered}");
        let (cube, _) = holes(&h, Variant { proxy: Proxy::Cube, ..Variant::BEST }, fov);
        assert_eq!(cube, 0, "fov {fov}: the cube proxy is conservative too ({cube} holes)");
        let (c, _) = holes(&h, Variant { proxy: Proxy::Billboard, ..Variant::BEST }, fov);
        eprintln!("fov {fov}: billboard control {c} holes of {covered}");
        control_holes += c;
        if fov >= 90.0 {
            assert!(c > 0, "the billboard control must leave holes at {fov}°");
        }
    }
    assert!(control_holes > 100);
}
