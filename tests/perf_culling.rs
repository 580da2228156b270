//! The fast path changes the cost, never the picture: culled frames equal unculled ones pixel for
//! pixel (colour and picking id), and the deferred image equals the forward `best` image (ids
//! identical, colours within 1/255 per channel on ≥ 99.9 % of pixels). Scenes: the adk system and a
//! 100k-atom random box, fitted, and a view from inside the box. No timing here (that is
//! `atomcast bench render`).

#![allow(clippy::unwrap_used)] // test helpers, not only #[test] fns, unwrap

use atomcast::camera::Camera;
use atomcast::generate;
use atomcast::io::{self, Frame};
use atomcast::render::best::{BestRenderer, Variant};
use atomcast::render::deferred::{Culling, DeferredRenderer, FAST_CHUNK_ATOMS, FrameReport, NEAR_START_CHUNKS};
use atomcast::render::gl_util::check_error;
use atomcast::render::{DepthCue, DrawParams, Headless, ShaderVersion, element_colors};
use atomcast::scene::DEFAULT_CHUNK_ATOMS;
use glam::DVec3;

const GRO: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/../shared/data/adk_oplsaa.gro");
const XTC: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/../shared/data/adk_oplsaa.xtc");
const W: u32 = 640;
const H: u32 = 360;

struct Image {
    rgba: Vec<u8>,
    ids: Vec<u32>,
    depth: Vec<f32>,
}

impl Image {
    fn read(h: &Headless) -> Image {
        Image { rgba: h.read_rgba(), ids: h.read_ids(), depth: h.read_depth() }
    }
}

fn headless() -> Headless {
    Headless::new(W, H).unwrap_or_else(|e| panic!("no headless OpenGL context: {e}"))
}

fn fitted(positions: &[[f32; 3]]) -> Camera {
    let f = Frame { positions: positions.to_vec(), ..Frame::default() };
    let (lo, hi) = f.bounding_box().unwrap();
    let v = |p: [f32; 3]| DVec3::new(f64::from(p[0]), f64::from(p[1]), f64::from(p[2]));
    Camera::fit(v(lo), v(hi), 1.2, f64::from(W) / f64::from(H))
}

fn deferred(
    h: &Headless,
    culling: Culling,
    chunk_atoms: usize,
    cam: &Camera,
    pos: &[[f32; 3]],
    colors: &[[f32; 3]],
) -> (Image, FrameReport) {
    deferred_with(h, culling, chunk_atoms, &DrawParams::new(*cam, W, H, ShaderVersion::V4), pos, colors)
}

fn deferred_with(
    h: &Headless,
    culling: Culling,
    chunk_atoms: usize,
    params: &DrawParams,
    pos: &[[f32; 3]],
    colors: &[[f32; 3]],
) -> (Image, FrameReport) {
    let gl = h.gl();
    let mut r = DeferredRenderer::new(gl, h.clip_control(), culling).unwrap();
    r.set_chunk_atoms(chunk_atoms);
    r.set_colors(colors);
    r.set_positions(gl, pos);
    h.bind();
    r.draw(gl, params).unwrap();
    let report = r.report();
    r.destroy(gl);
    (Image::read(h), report)
}

fn forward(h: &Headless, cam: &Camera, pos: &[[f32; 3]], colors: &[[f32; 3]]) -> Image {
    forward_with(h, &DrawParams::new(*cam, W, H, ShaderVersion::V4), pos, colors)
}

fn forward_with(h: &Headless, params: &DrawParams, pos: &[[f32; 3]], colors: &[[f32; 3]]) -> Image {
    let gl = h.gl();
    let mut r = BestRenderer::new(gl, Variant::BEST, h.clip_control()).unwrap();
    r.set_fast_path(gl, false).unwrap(); // the forward pass, which the fast path must match
    r.set_colors(gl, colors);
    r.set_positions(gl, pos);
    h.bind();
    r.draw(gl, params).unwrap();
    r.destroy(gl);
    Image::read(h)
}

/// Pixels whose id, and pixels whose colour, differ between `a` and `b`, leaving out exact ties:
/// where two atoms reach a pixel at bit-identical depth the depth test keeps the one drawn first, so
/// a renderer that draws in another order may show the other (culling changes the order). Such a
/// pixel has the same depth in both images; a pixel where culling lost the nearer atom does not.
/// Fails if the ties are more than 10⁻⁴ of the pixels.
fn differing(a: &Image, b: &Image) -> (usize, usize) {
    let tie = |i: usize| a.ids[i] != b.ids[i] && a.depth[i] == b.depth[i] && a.depth[i] != 0.0;
    let ties = (0..a.ids.len()).filter(|&i| tie(i)).count();
    assert!(ties as f64 <= 1e-4 * a.ids.len() as f64, "{ties} pixels tie in depth");
    let ids = (0..a.ids.len()).filter(|&i| a.ids[i] != b.ids[i] && !tie(i)).count();
    let rgba = (0..a.ids.len()).filter(|&i| a.rgba[4 * i..4 * i + 4] != b.rgba[4 * i..4 * i + 4] && !tie(i)).count();
    (ids, rgba)
}

/// How many pixels' ids differ between `a` and `b`; `Err` with the first pixel where they differ
/// although all four neighbours in both images hold the same id as that pixel (a difference inside
/// an atom's disc, not on an edge between two ids).
fn edge_only_differences(a: &[u32], b: &[u32]) -> Result<usize, (usize, usize)> {
    let (w, h) = (W as usize, H as usize);
    let mut count = 0;
    for y in 0..h {
        for x in 0..w {
            let i = y * w + x;
            if a[i] == b[i] {
                continue;
            }
            count += 1;
            let neighbours = [(x.wrapping_sub(1), y), (x + 1, y), (x, y.wrapping_sub(1)), (x, y + 1)];
            let on_edge = neighbours
                .iter()
                .any(|&(nx, ny)| nx >= w || ny >= h || a[ny * w + nx] != a[i] || b[ny * w + nx] != b[i]);
            if !on_edge {
                return Err((x, y));
            }
        }
    }
    Ok(count)
}

/// How many atoms an image shows: its distinct ids other than background.
fn distinct_ids(image: &Image) -> usize {
    image.ids.iter().filter(|&&i| i != 0).collect::<std::collections::HashSet<_>>().len()
}

/// Frame 0 of the adk trajectory and its element colours.
fn adk_frame0() -> (Frame, Vec<[f32; 3]>) {
    let system = io::open_system(Some(std::path::Path::new(GRO)), std::path::Path::new(XTC)).unwrap();
    let mut f = Frame::default();
    system.trajectory.read_frame(0, &mut f).unwrap();
    (f, element_colors(&system.topology))
}

/// A fast-path renderer with every culling on and one with none, both coloured by `colors`.
fn culled_and_plain(h: &Headless, colors: &[[f32; 3]]) -> (DeferredRenderer, DeferredRenderer) {
    let mut culled = DeferredRenderer::new(h.gl(), h.clip_control(), Culling::ALL).unwrap();
    let mut plain = DeferredRenderer::new(h.gl(), h.clip_control(), Culling::NONE).unwrap();
    culled.set_colors(colors);
    plain.set_colors(colors);
    (culled, plain)
}

/// A first frame (no seed) of a view: culling on against culling off (same front-to-back order,
/// and storage order), then deferred against forward. Returns the full-culling report and how many
/// atoms its image shows.
fn check_scene(name: &str, cam: &Camera, pos: &[[f32; 3]], colors: &[[f32; 3]]) -> (FrameReport, usize) {
    let h = headless();
    let (culled, report) = deferred(&h, Culling::ALL, FAST_CHUNK_ATOMS, cam, pos, colors);
    let covered = culled.ids.iter().filter(|&&i| i != 0).count();
    assert!(covered > 1000, "{name}: only {covered} pixels covered: the view is wrong");
    let shown = distinct_ids(&culled);
    let ordered = Culling { front_to_back: true, ..Culling::NONE };
    let (all_ordered, _) = deferred(&h, ordered, FAST_CHUNK_ATOMS, cam, pos, colors);
    assert_eq!(differing(&culled, &all_ordered), (0, 0), "{name}: culled vs unculled (front to back); {report:?}");
    let (all_stored, r_none) = deferred(&h, Culling::NONE, FAST_CHUNK_ATOMS, cam, pos, colors);
    assert_eq!(r_none.atoms_submitted, pos.len());
    assert_eq!(differing(&culled, &all_stored), (0, 0), "{name}: culled vs unculled (storage order)");

    // against forward best with the same chunks (so each centre is rounded to f32 the same way)
    let (culled, _) = deferred(&h, Culling::ALL, DEFAULT_CHUNK_ATOMS, cam, pos, colors);
    let fwd = forward(&h, cam, pos, colors);
    assert_deferred_like_forward(name, &culled, &fwd);
    h.destroy();
    (report, shown)
}

/// The deferred image against forward best's: ids identical bar edges, colours within 1/255.
fn assert_deferred_like_forward(name: &str, culled: &Image, fwd: &Image) {
    // the fast path rounds each centre to f32 once from f64 (forward best adds two f32 terms) and
    // points rebuild the pixel's ray from gl_FragCoord: an id may differ only where the answer
    // hangs on the last bit, a pixel centre on a silhouette or on the curve where two spheres meet
    let edge = edge_only_differences(&culled.ids, &fwd.ids);
    assert!(edge.is_ok(), "{name}: deferred ids differ from forward best off the edges: {edge:?}");
    let ids = edge.unwrap_or(0);
    assert!(ids as f64 <= 1e-4 * (W * H) as f64, "{name}: deferred ids differ from forward best on {ids} pixels");
    let far = culled
        .rgba
        .chunks_exact(4)
        .zip(fwd.rgba.chunks_exact(4))
        .filter(|(a, b)| a.iter().zip(b.iter()).any(|(x, y)| x.abs_diff(*y) > 1))
        .count();
    let total = (W * H) as usize;
    if std::env::var("PERF_DEBUG").is_ok() {
        let mut shown = 0;
        for (i, (a, b)) in culled.rgba.chunks_exact(4).zip(fwd.rgba.chunks_exact(4)).enumerate() {
            if a.iter().zip(b.iter()).any(|(x, y)| x.abs_diff(*y) > 1) && shown < 30 && i % 7 == 0 {
                shown += 1;
                eprintln!("{} {} {:?} {:?} id {}", i % W as usize, i / W as usize, a, b, culled.ids[i]);
            }
        }
    }
    assert!(
        far as f64 <= 0.001 * total as f64,
        "{name}: {far} of {total} pixels differ from forward best by more than 1/255"
    );
}

/// A first frame tests its atoms against the depth of those accepted before them (recorded on the
/// CPU), so it submits little more than its image shows; without that it submitted 2–5× as many.
fn assert_first_frame_submits_about_what_shows(name: &str, (report, shown): (FrameReport, usize)) {
    assert!(
        report.atoms_submitted as f64 <= 1.25 * shown as f64,
        "{name}: {} atoms submitted for {shown} shown: {report:?}",
        report.atoms_submitted
    );
}

#[test]
fn adk_fitted_culled_equals_unculled_and_deferred_equals_forward() {
    let (f, colors) = adk_frame0();
    let cam = fitted(&f.positions);
    let checked = check_scene("adk fitted", &cam, &f.positions, &colors);
    let report = checked.0;
    assert_first_frame_submits_about_what_shows("adk fitted", checked);
    assert!(report.chunks_hidden > 0, "occlusion culled nothing in a 47k-atom solvated box: {report:?}");

    // every atom a quad (no points) draws the same image
    let h = headless();
    let gl = h.gl();
    let (plain, _) = deferred(&h, Culling::ALL, FAST_CHUNK_ATOMS, &cam, &f.positions, &colors);
    let mut r = DeferredRenderer::new(gl, h.clip_control(), Culling::ALL).unwrap();
    r.set_points(false);
    r.set_colors(&colors);
    r.set_positions(gl, &f.positions);
    h.bind();
    r.draw(gl, &DrawParams::new(cam, W, H, ShaderVersion::V4)).unwrap();
    assert_eq!(r.report().atoms_as_points, 0);
    let quads = Image::read(&h);
    r.destroy(gl);
    let edge = edge_only_differences(&plain.ids, &quads.ids);
    assert!(edge.is_ok(), "points against quads: ids differ off the edges: {edge:?}");
    let ids = edge.unwrap_or(0);
    assert!(ids as f64 <= 1e-4 * (W * H) as f64, "points against quads: {ids} ids differ");
    assert!(report.atoms_as_points > report.atoms_submitted / 2, "small atoms are points: {report:?}");
    h.destroy();
}

/// Orthographic views take the fast path too: parallel rays, the volume's eye moved behind every
/// atom. Culled equals unculled and deferred equals forward best's orthographic image, for the adk
/// system fitted, and for a box with the camera's eye inside it (parallel rays see the atoms behind
/// the eye's plane too, as forward best draws them).
#[test]
fn orthographic_views_culled_equal_unculled_and_deferred_equals_forward() {
    let (f, colors) = adk_frame0();
    let cam = fitted(&f.positions).toggled_projection();
    assert!(cam.is_orthographic());
    let checked = check_scene("adk orthographic", &cam, &f.positions, &colors);
    let report = checked.0;
    assert_first_frame_submits_about_what_shows("adk orthographic", checked);
    assert!(report.chunks_hidden > 0, "occlusion culled nothing in orthographic: {report:?}");
    assert!(report.atoms_as_points > report.atoms_submitted / 2, "small atoms are points: {report:?}");

    let b = generate::random_box(100_000, 0.1, 7);
    let frame = b.frame(0);
    let colors = element_colors(&b.topology);
    let s = f64::from(b.side);
    let centre = DVec3::splat(s * 0.5);
    let mut inside = fitted(&frame.positions);
    inside.target = centre;
    inside.eye = centre + DVec3::new(0.0, 0.0, s * 0.3);
    let inside = inside.toggled_projection();
    let (report, _) = check_scene("100k box orthographic, eye inside", &inside, &frame.positions, &colors);
    assert!(
        report.atoms_submitted < frame.positions.len() / 4,
        "occlusion should drop most of a dense box: {report:?}"
    );
}

/// A depth cue blends toward the background with the distance from the camera's eye, whichever
/// path draws: the deferred image equals forward best's with a strong cue on a grey background,
/// in perspective and in an orthographic view (whose fast path takes depths from an eye moved
/// behind every atom, and must shift the cue by as much). The cue changes most pixels.
#[test]
fn a_depth_cue_draws_the_same_in_the_deferred_and_forward_paths() {
    let (f, colors) = adk_frame0();
    let h = headless();
    for cam in [fitted(&f.positions), fitted(&f.positions).toggled_projection()] {
        let name = if cam.is_orthographic() { "adk orthographic, cued" } else { "adk perspective, cued" };
        let (lo, hi) = Frame { positions: f.positions.clone(), ..Frame::default() }.bounding_box().unwrap();
        let b = (DVec3::from(lo.map(f64::from)), DVec3::from(hi.map(f64::from)));
        let mut params = DrawParams::new(cam, W, H, ShaderVersion::V4);
        params.background = Some([0.5, 0.6, 0.7]);
        let plain = forward_with(&h, &params, &f.positions, &colors);
        params.depth_cue = Some(DepthCue::spanning(&cam, b, 1.2, 0.9, [0.5, 0.6, 0.7]));
        let (culled, _) = deferred_with(&h, Culling::ALL, DEFAULT_CHUNK_ATOMS, &params, &f.positions, &colors);
        let fwd = forward_with(&h, &params, &f.positions, &colors);
        assert_deferred_like_forward(name, &culled, &fwd);
        let changed = plain.rgba.chunks_exact(4).zip(fwd.rgba.chunks_exact(4)).filter(|(a, b)| a != b).count();
        let covered = fwd.ids.iter().filter(|&&i| i != 0).count();
        assert!(changed as f64 > 0.9 * covered as f64, "{name}: the cue changed {changed} of {covered} pixels");
    }
    h.destroy();
}

/// A telephoto view (the eye 1.4·10⁶ Å from one atom of 1.2 Å, a field of 10⁻⁴°): the shading
/// pass found the hit again from the stored depth, good to a float's step of that distance
/// (≈ 0.1 Å), and shaded the sphere in rings, dozens of levels off forward best's; it now finds the
/// hit from small terms, as forward best and the geometry pass's points do.
#[test]
fn a_telephoto_view_is_shaded_as_forward_best_shades_it() {
    let h = headless();
    let pos = [[0.0f32, 0.0, 0.0]];
    let colors = [[0.7f32, 0.7, 0.7]];
    let target = DVec3::ZERO;
    let distance: f64 = 1.4e6;
    let fov_y_deg = 2.0 * (1.5 / distance).atan().to_degrees();
    let projection = atomcast::camera::Projection::Perspective { fov_y_deg };
    let cam = Camera { eye: DVec3::new(0.0, 0.0, distance), target, up: DVec3::Y, projection };
    let (culled, _) = deferred(&h, Culling::ALL, DEFAULT_CHUNK_ATOMS, &cam, &pos, &colors);
    let covered = culled.ids.iter().filter(|&&i| i != 0).count();
    assert!(covered > 50_000, "the atom fills the view: {covered} pixels");
    let fwd = forward(&h, &cam, &pos, &colors);
    assert_deferred_like_forward("telephoto", &culled, &fwd);
    h.destroy();
}

#[test]
fn atoms_of_a_few_pixels_drawn_in_clusters_equal_unculled_and_forward() {
    // adk from three times the fitted distance: atoms ≈ 2–3 px across, so points draw up to four
    // neighbours at once; the image must still equal the unculled one and forward best's
    let (f, colors) = adk_frame0();
    let mut cam = fitted(&f.positions);
    cam.eye = cam.target + (cam.eye - cam.target) * 3.0;
    let checked = check_scene("adk far", &cam, &f.positions, &colors);
    let report = checked.0;
    assert_first_frame_submits_about_what_shows("adk far", checked);
    assert!(report.atoms_clustered > report.atoms_as_points / 2, "most small atoms are drawn in clusters: {report:?}");
}

#[test]
fn random_box_fitted_and_inside_views_are_unchanged_by_culling() {
    let b = generate::random_box(100_000, 0.1, 7);
    let frame = b.frame(0);
    let colors = element_colors(&b.topology);
    let checked = check_scene("100k box fitted", &fitted(&frame.positions), &frame.positions, &colors);
    let report = checked.0;
    assert_first_frame_submits_about_what_shows("100k box fitted", checked);
    assert!(
        report.atoms_submitted < frame.positions.len() * 3 / 5,
        "occlusion should drop much of a dense box: {report:?}"
    );

    let s = f64::from(b.side);
    let centre = DVec3::splat(s * 0.5);
    let mut inside = fitted(&frame.positions);
    inside.target = centre;
    inside.eye = centre + DVec3::new(0.0, 0.0, s * 0.3);
    let (report, shown) = check_scene("100k box inside", &inside, &frame.positions, &colors);
    assert!(report.chunks_outside > 0, "from inside, the frustum test must drop chunks behind the eye: {report:?}");
    // the first frame from among the atoms: after its first small round (the nearest chunks, tested
    // against a blank image), the far sides those large atoms recorded hide what lies behind them
    // (it drew 5,915 atoms for 6 shown when it started with an eighth of the chunks)
    assert!(
        report.atoms_submitted <= NEAR_START_CHUNKS * FAST_CHUNK_ATOMS,
        "100k box inside: {} atoms submitted for {shown} shown: {report:?}",
        report.atoms_submitted
    );
}

/// A trajectory in the fitted view of its first frame, drawn frame by frame with every culling and
/// with none.
struct Played {
    system: io::System,
    h: Headless,
    culled: DeferredRenderer,
    plain: DeferredRenderer,
    params: DrawParams,
    frame: Frame,
}

impl Played {
    fn open(topology: &str, trajectory: &str) -> Played {
        let system = io::open_system(Some(std::path::Path::new(topology)), std::path::Path::new(trajectory)).unwrap();
        let colors = element_colors(&system.topology);
        let h = headless();
        let (culled, plain) = culled_and_plain(&h, &colors);
        let mut frame = Frame::default();
        system.trajectory.read_frame(0, &mut frame).unwrap();
        let params = DrawParams::new(fitted(&frame.positions), W, H, ShaderVersion::V4);
        Played { system, h, culled, plain, params, frame }
    }

    /// Frame `k` into both renderers.
    fn set(&mut self, k: usize) {
        self.system.trajectory.read_frame(k, &mut self.frame).unwrap();
        let gl = self.h.gl();
        self.culled.set_positions(gl, &self.frame.positions);
        self.plain.set_positions(gl, &self.frame.positions);
    }

    /// Both renderers' images of the frame set last; the culled one, once it equals the other.
    fn draw(&mut self, what: &str) -> Image {
        let gl = self.h.gl();
        self.h.bind();
        self.culled.draw(gl, &self.params).unwrap();
        let a = Image::read(&self.h);
        self.plain.draw(gl, &self.params).unwrap();
        let c = Image::read(&self.h);
        assert_eq!(differing(&a, &c), (0, 0), "{what}: {:?}", self.culled.report());
        a
    }

    fn destroy(self) {
        let gl = self.h.gl();
        self.culled.destroy(gl);
        self.plain.destroy(gl);
        self.h.destroy();
    }
}

#[test]
fn frames_far_apart_re_chunk_and_still_equal_the_unculled_image() {
    // adk's stored frames are 100 ps apart: the water moves several Å, the chunks are rebuilt every
    // frame, and the first round is taken from the last frame's surface instead of its atoms
    let mut p = Played::open(GRO, XTC);
    let mut rebuilt = 0;
    let mut order: Vec<u32> = Vec::new();
    for k in 0..4 {
        p.set(k);
        let o = p.culled.chunks().order().to_vec();
        if k > 0 && o != order {
            rebuilt += 1;
        }
        order = o;
        p.draw(&format!("frame {k}"));
        if k > 0 {
            let r = p.culled.report();
            assert!(r.atoms_seeded > 0 && r.atoms_submitted < p.frame.positions.len() / 2, "frame {k}: {r:?}");
        }
    }
    assert!(rebuilt >= 2, "the frames re-chunked only {rebuilt} times: the test misses its case");
    p.destroy();
}

#[test]
fn a_proteins_close_frames_bounded_with_their_runs_offsets_equal_the_unculled_image() {
    // NAMD's adk in vacuum, frames ≈ 0.5 Å apart: the chunks stay, and most are runs of the file,
    // whose offsets a new frame makes as it bounds them (the rest are gathered where drawn)
    let pdb = concat!(env!("CARGO_MANIFEST_DIR"), "/../shared/data/adk_open.pdb");
    let dcd = concat!(env!("CARGO_MANIFEST_DIR"), "/../shared/data/adk_dims.dcd");
    let mut p = Played::open(pdb, dcd);
    let mut order = None;
    for k in 0..4 {
        p.set(k * 10);
        let chunks = p.culled.chunks();
        if let Some(prev) = &order {
            assert_eq!(prev, chunks.order(), "frame {k}: close frames must not re-split the chunks");
        }
        order = Some(chunks.order().to_vec());
        // the first chunk is a run of the file (its atoms consecutive in it)
        let first = chunks.chunks()[0];
        let atoms = &chunks.order()[first.start..first.start + first.len];
        assert!(first.len >= 16 && atoms.windows(2).all(|w| w[1] == w[0] + 1), "frame {k}: no run first");
        if (1..3).contains(&k) {
            assert!(chunks.chunk_offsets(0).is_some(), "frame {k}: the run's offsets are not made");
        }
        let a = p.draw(&format!("frame {k}"));
        let r = p.culled.report();
        assert!(r.atoms_submitted < p.frame.positions.len() / 2, "frame {k}: {r:?}");
        // and the forward pass, which draws the file's positions as they are
        if k == 1 {
            let colors = element_colors(&p.system.topology);
            let fwd = forward(&p.h, &p.params.camera, &p.frame.positions, &colors);
            assert_deferred_like_forward("adk_dims frame 10", &a, &fwd);
        }
    }
    p.destroy();
}

#[test]
fn culled_frames_follow_a_trajectory() {
    // positions change frame to frame: the chunks are kept (bounds updated) and the image still
    // equals the unculled one
    let b = generate::random_box(40_000, 0.1, 3);
    let colors = element_colors(&b.topology);
    let h = headless();
    let gl = h.gl();
    let (mut culled, mut plain) = culled_and_plain(&h, &colors);
    let cam = fitted(&b.base);
    let params = DrawParams::new(cam, W, H, ShaderVersion::V4);
    let mut order = None;
    let mut hidden = 0;
    for k in 0..4 {
        let f = b.frame(k);
        culled.set_positions(gl, &f.positions);
        plain.set_positions(gl, &f.positions);
        let o = culled.chunks().order().to_vec();
        if let Some(prev) = &order {
            assert_eq!(prev, &o, "frame {k}: thermal jitter must not re-split the chunks");
        }
        order = Some(o);
        h.bind();
        culled.draw(gl, &params).unwrap();
        let a = Image::read(&h);
        plain.draw(gl, &params).unwrap();
        let c = Image::read(&h);
        assert_eq!(differing(&a, &c), (0, 0), "frame {k}");
        let report = culled.report();
        hidden += report.chunks_hidden;
        // the atoms shown, as the image's ids count them; a moved frame shows some the last one's
        // seed did not draw (the first: all)
        assert_eq!(report.atoms_shown, distinct_ids(&a), "frame {k}: atoms shown");
        let unseeded = report.atoms_shown_unseeded;
        assert!(if k == 0 { unseeded == report.atoms_shown } else { unseeded > 0 }, "frame {k}: {report:?}");
        // a new frame's offsets (after the first, which builds the chunks) are gathered where the
        // draw reads them, and made for every chunk by the second draw of the same frame (a paused
        // trajectory): the same image
        assert_eq!(culled.chunks().offsets_made(), k == 0, "frame {k}: offsets made before a second draw");
        culled.draw(gl, &params).unwrap();
        assert!(culled.chunks().offsets_made(), "frame {k}: the second draw made no offsets");
        let again = Image::read(&h);
        assert_eq!(differing(&again, &c), (0, 0), "frame {k}, drawn again");
        // the same frame and view again: its seed is all it shows
        let report = culled.report();
        assert_eq!(report.atoms_shown, distinct_ids(&again), "frame {k}, drawn again: atoms shown");
        assert_eq!((report.atoms_shown_unseeded, report.atoms_seeded), (0, report.atoms_shown), "frame {k}, again");
    }
    assert!(hidden > 0, "occlusion never culled: {:?}", culled.report());
    culled.destroy(gl);
    plain.destroy(gl);
    h.destroy();
}

#[test]
fn best_renderer_fast_path_draws_the_deferred_image() {
    let b = generate::random_box(30_000, 0.1, 5);
    let frame = b.frame(0);
    let colors = element_colors(&b.topology);
    let cam = fitted(&frame.positions);
    let h = headless();
    let gl = h.gl();
    let (direct, _) = deferred(&h, Culling::ALL, FAST_CHUNK_ATOMS, &cam, &frame.positions, &colors);
    let mut r = BestRenderer::new(gl, Variant::BEST, h.clip_control()).unwrap();
    assert!(r.fast_path(), "best draws through the fast path by default");
    r.set_fast_path(gl, false).unwrap();
    r.set_colors(gl, &colors);
    r.set_positions(gl, &frame.positions);
    // switched on after the data arrived: it must pick them up
    r.set_fast_path(gl, true).unwrap();
    assert!(r.fast_path());
    h.bind();
    r.draw(gl, &DrawParams::new(cam, W, H, ShaderVersion::V4)).unwrap();
    let through_best = Image::read(&h);
    assert!(r.stats().atoms < frame.positions.len(), "the fast path culls: {:?}", r.stats());
    // ids identical; colours within 1/255 (the positions were rebuilt from the forward path's chunks,
    // origin + f32 offset, so a centre can differ in its last bit)
    assert_eq!(differing(&direct, &through_best).0, 0);
    let far = direct.rgba.iter().zip(&through_best.rgba).filter(|(a, b)| a.abs_diff(**b) > 1).count();
    assert_eq!(far, 0, "colours differ by more than 1/255");
    r.set_fast_path(gl, false).unwrap();
    assert!(!r.fast_path());
    r.destroy(gl);
    h.destroy();
}

/// One frame of an orbiting camera: where the camera was, what the culled renderer reported, and how
/// many atoms the image shows.
struct Orbited {
    camera: Camera,
    report: FrameReport,
    shown: usize,
}

/// `steps` frames of `positions` drawn culled (with the seed of the frame before) and unculled while
/// `cam` orbits its target by (`yaw`, `pitch`) radians a frame; every frame must give the same image.
fn orbit_and_compare(
    positions: &[[f32; 3]],
    colors: &[[f32; 3]],
    mut cam: Camera,
    steps: usize,
    (yaw, pitch): (f64, f64),
) -> Vec<Orbited> {
    let h = headless();
    let gl = h.gl();
    let (mut culled, mut plain) = culled_and_plain(&h, colors);
    for r in [&mut culled, &mut plain] {
        r.set_positions(gl, positions);
    }
    let mut frames = Vec::new();
    for k in 0..steps {
        cam.orbit(yaw, pitch);
        let params = DrawParams::new(cam, W, H, ShaderVersion::V4);
        h.bind();
        culled.draw(gl, &params).unwrap();
        let a = Image::read(&h);
        plain.draw(gl, &params).unwrap();
        let c = Image::read(&h);
        assert_eq!(differing(&a, &c), (0, 0), "frame {k}: {:?}", culled.report());
        let shown = a.ids.iter().filter(|&&i| i != 0).collect::<std::collections::HashSet<_>>().len();
        frames.push(Orbited { camera: cam, report: culled.report(), shown });
    }
    culled.destroy(gl);
    plain.destroy(gl);
    h.destroy();
    frames
}

#[test]
fn a_camera_turning_among_the_atoms_gives_the_unculled_image_and_draws_about_what_shows() {
    // from inside a box the nearest atoms fill the screen; as the view turns, the part that comes
    // in is not in the seed, and its atoms are hundreds of pixels wide
    let b = generate::random_box(100_000, 0.1, 7);
    let frame = b.frame(0);
    let s = f64::from(b.side);
    let mut cam = fitted(&frame.positions);
    cam.target = DVec3::splat(s * 0.5);
    cam.eye = cam.target + DVec3::new(0.1, 0.1, 0.25) * s;
    // about the box's centre, 1° a frame, as `bench render`'s orbiting row turns
    let frames = orbit_and_compare(&frame.positions, &element_colors(&b.topology), cam, 5, (1f64.to_radians(), 0.0));
    for (k, Orbited { camera, report, shown }) in frames.iter().enumerate() {
        let nearest =
            frame.positions.iter().map(|p| DVec3::from(p.map(f64::from)).distance(camera.eye)).fold(f64::MAX, f64::min);
        assert!(nearest > 1.5, "frame {k}: the eye is {nearest} Å from an atom: the test wants it outside every one");
        // where the view has just come in the seed says nothing, and the nearest atoms there are
        // hundreds of pixels wide: small rounds against their far sides drop what lies behind them
        // (without those rounds in seeded frames, frame 2 drew 96 atoms for 26 shown)
        assert!(
            k == 0 || report.atoms_submitted <= 2 * shown,
            "frame {k}: {} atoms submitted for {shown} shown: {report:?}",
            report.atoms_submitted
        );
    }
}

#[test]
fn an_orbiting_camera_with_the_seed_gives_the_unculled_image_every_frame() {
    // the seed is the last frame's visible atoms; as the view turns it goes stale, and the per-atom
    // tests must still draw whatever it misses
    let b = generate::random_box(40_000, 0.1, 11);
    let frame = b.frame(0);
    let mut cam = fitted(&frame.positions);
    cam.zoom_toward(cam.target, 0.6);
    let turn = (4f64.to_radians(), 1f64.to_radians());
    // and orthographic, whose volume's eye moves with the view (behind the atoms each frame)
    for cam in [cam, cam.toggled_projection()] {
        let frames = orbit_and_compare(&frame.positions, &element_colors(&b.topology), cam, 6, turn);
        for (k, Orbited { report, .. }) in frames.iter().enumerate().skip(1) {
            assert!(report.atoms_seeded > 0, "frame {k}: the seed is used: {report:?}");
            assert!(report.atoms_submitted < frame.positions.len() / 2, "frame {k}: {report:?}");
        }
    }
}

/// The benchmark's two floors light the same pixels the same way: the shading pass alone, over the
/// whole screen, and the same pass behind an early depth test (the G-buffer's depth copied into the
/// target first). Each floor draws into a target cleared first, so that neither can pass by leaving
/// the frame's image in place; were the depth copy missing, the early test would pass nowhere and
/// the image be blank.
#[test]
fn the_early_depth_floor_lights_what_the_floor_lights() {
    let h = headless();
    let gl = h.gl();
    let (frame, colors) = adk_frame0();
    let params = DrawParams::new(fitted(&frame.positions), W, H, ShaderVersion::V4);
    let mut r = DeferredRenderer::new(gl, h.clip_control(), Culling::ALL).unwrap();
    r.set_colors(&colors);
    r.set_positions(gl, &frame.positions);
    h.bind();
    r.draw(gl, &params).unwrap();
    let drawn = Image::read(&h);
    // a blank target (a renderer of no atoms clears it), so that nothing left there can pass for
    // a floor's work
    let clear_target = |what: &str| {
        let mut blank = DeferredRenderer::new(gl, h.clip_control(), Culling::ALL).unwrap();
        blank.set_positions(gl, &[]);
        h.bind();
        blank.draw(gl, &params).unwrap();
        blank.destroy(gl);
        let cleared = Image::read(&h);
        assert!(cleared.ids.iter().all(|&i| i == 0), "the target was not cleared before {what}");
        assert!(differing(&drawn, &cleared).0 > 10_000, "the cleared target still shows the frame before {what}");
    };
    clear_target("the floor");
    r.shade_only(gl, &params).unwrap();
    let floor = Image::read(&h);
    clear_target("the early floor");
    check_error(gl, "before the early floor").unwrap();
    r.shade_only_early_depth(gl, &params).unwrap();
    check_error(gl, "the early floor (the depth copy needs the same depth format)").unwrap();
    let early = Image::read(&h);
    r.destroy(gl);
    let covered = drawn.ids.iter().filter(|&&i| i != 0).count();
    assert!(covered > 10_000, "the fitted adk frame covers only {covered} pixels");
    assert_eq!(differing(&drawn, &floor), (0, 0), "the floor differs from the frame it shades again");
    assert_eq!(differing(&floor, &early), (0, 0), "the early-depth floor differs from the floor");
    assert!(floor.depth == early.depth, "the early-depth floor left another depth");
}

/// An image far larger than the window (the viewer's I) leaves nothing of its size behind: the
/// per-pixel buffers the fast path keeps between frames are made again at the window's size when it
/// draws there next, so a 16384² image does not keep gigabytes for the rest of the session.
#[test]
fn the_buffers_of_a_large_image_are_given_back_at_the_next_smaller_draw() {
    let (frame, colors) = adk_frame0();
    let mut h = headless();
    let gl = h.gl();
    let mut r = DeferredRenderer::new(gl, h.clip_control(), Culling::ALL).unwrap();
    r.set_colors(&colors);
    r.set_positions(gl, &frame.positions);
    let cam = fitted(&frame.positions);
    let draw = |h: &mut Headless, r: &mut DeferredRenderer, w: u32, hh: u32| {
        h.resize(w, hh).unwrap();
        r.draw(h.gl(), &DrawParams::new(cam, w, hh, ShaderVersion::V4)).unwrap();
        check_error(h.gl(), "draw").unwrap();
        let covered = h.read_ids().iter().filter(|&&i| i != 0).count();
        assert!(covered as u64 * 10 > u64::from(w) * u64::from(hh), "{w}×{hh}: only {covered} pixels covered");
    };
    // twice at each size: the second frame of a size is seeded, and reads back depth and ids
    for _ in 0..2 {
        draw(&mut h, &mut r, W, H);
    }
    let small = r.pixel_buffer_bytes();
    let pixels = (W * H) as usize;
    assert!(small >= 8 * pixels && small <= 16 * pixels, "{small} bytes for {pixels} pixels");
    let (big_w, big_h) = (W * 4, H * 4);
    for _ in 0..2 {
        draw(&mut h, &mut r, big_w, big_h);
    }
    assert!(r.pixel_buffer_bytes() >= 8 * 16 * pixels, "the large image's buffers: {}", r.pixel_buffer_bytes());
    for _ in 0..2 {
        draw(&mut h, &mut r, W, H);
    }
    assert_eq!(r.pixel_buffer_bytes(), small, "the window's size again holds what it held before the image");
    r.destroy(h.gl());
}
