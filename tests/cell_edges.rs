//! The periodic cell's edges (`DrawParams::cell`) over the atoms, in each depth convention (the
//! standard depth of v2 and v4, the reversed-Z of `best`'s fast path): an edge shows at the pixels
//! the camera projects it to, except where an atom lies in front of it, and shows over an atom that
//! lies behind it, in perspective and orthographic views (there `best`'s fast path writes the depth
//! of an eye moved behind the atoms, and the edges follow it). `best` draws the same edges 10⁵ Å from
//! the origin, and a cell far larger than the atoms leaves their image as it was. GL tests fail
//! with the reason when no headless context can be made; they never skip.

#![allow(clippy::unwrap_used)] // unwrap is fine in tests, helpers included

use atomcast::camera::Camera;
use atomcast::render::cell::CELL_COLOUR;
use atomcast::render::{CellBox, DrawParams, Headless, MoleculeRenderer, ShaderVersion};
use glam::{DVec3, DVec4};

const W: u32 = 400;
const H: u32 = 300;
const SIDE: f64 = 20.0;

/// Atom 1 sits in front of the middle of the cell's front bottom edge (y = 0, z = 20) and hides it;
/// atom 2 sits behind the middle of the front top edge (y = 20, z = 20), which passes in front of it.
fn atoms(offset: DVec3) -> Vec<[f32; 3]> {
    [DVec3::new(10.0, 0.0, 24.0), DVec3::new(10.0, 20.0, 15.0)].map(|p| (p + offset).as_vec3().to_array()).to_vec()
}

fn cell(offset: DVec3) -> CellBox {
    CellBox { origin: offset, vectors: [DVec3::X * SIDE, DVec3::Y * SIDE, DVec3::Z * SIDE] }
}

fn camera(offset: DVec3) -> Camera {
    let mut c = Camera::fit(offset, offset + DVec3::splat(SIDE), 2.5, f64::from(W) / f64::from(H));
    c.eye = offset + DVec3::new(10.0, 10.0, 70.0);
    c
}

/// The pixel (column, row from the top) that world point `p` projects to.
fn pixel_of(camera: &Camera, p: DVec3) -> (i64, i64) {
    let clip = camera.projection_matrix(f64::from(W) / f64::from(H), 1.0, 1000.0)
        * camera.view_matrix()
        * DVec4::new(p.x, p.y, p.z, 1.0);
    let (x, y) = (clip.x / clip.w, clip.y / clip.w);
    let column = ((x + 1.0) * 0.5 * f64::from(W)).floor() as i64;
    let row_up = ((y + 1.0) * 0.5 * f64::from(H)).floor() as i64;
    (column, i64::from(H) - 1 - row_up)
}

struct Drawn {
    rgba: Vec<u8>,
    ids: Vec<u32>,
}

fn draw(version: ShaderVersion, cam: Camera, offset: DVec3, cell: Option<CellBox>) -> Drawn {
    let h = Headless::new(W, H).unwrap_or_else(|e| panic!("no headless OpenGL context: {e}"));
    let gl = h.gl();
    let mut r = MoleculeRenderer::new(gl, h.clip_control()).unwrap();
    r.set_colors(&[[1.0, 0.0, 0.0]; 2]);
    r.set_radius(2.5);
    r.set_positions(&atoms(offset));
    let mut params = DrawParams::new(cam, W, H, version);
    params.cell = cell;
    h.bind();
    r.draw(gl, &params).unwrap();
    let drawn = Drawn { rgba: h.read_rgba(), ids: h.read_ids() };
    r.destroy(gl);
    h.destroy();
    drawn
}

const EDGE: [u8; 3] = [(CELL_COLOUR[0] * 255.0).round() as u8; 3];

impl Drawn {
    fn is_edge(&self, (x, y): (i64, i64)) -> bool {
        let (Ok(x), Ok(y)) = (usize::try_from(x), usize::try_from(y)) else { return false };
        let i = (y * W as usize + x) * 4;
        x < W as usize && self.rgba.get(i..i + 3) == Some(&EDGE[..])
    }

    /// Whether an edge pixel lies within `reach` pixels (a square) of `(x, y)`.
    fn edge_within(&self, (x, y): (i64, i64), reach: i64) -> bool {
        (-reach..=reach).any(|dy| (-reach..=reach).any(|dx| self.is_edge((x + dx, y + dy))))
    }

    fn id(&self, (x, y): (i64, i64)) -> u32 {
        self.ids[y as usize * W as usize + x as usize]
    }

    fn edge_pixels(&self) -> usize {
        self.rgba.chunks_exact(4).filter(|p| p[..3] == EDGE).count()
    }
}

/// Head on, in perspective: the edges in front of and behind the atoms.
fn check_perspective(version: ShaderVersion, offset: DVec3) {
    check_head_on(version, camera(offset), offset);
}

/// Head on through `cam`: the edges in front of and behind the atoms (in an orthographic view the
/// back edges lie under the front ones, so only a perspective one shows a back edge apart).
fn check_head_on(version: ShaderVersion, cam: Camera, offset: DVec3) {
    let at = |x: f64, y: f64, z: f64| pixel_of(&cam, offset + DVec3::new(x, y, z));
    let d = draw(version, cam, offset, Some(cell(offset)));
    let what = format!("{version} at {offset}, {:?}", cam.projection);
    // the front bottom edge, clear of atom 1 at both ends, hidden behind it in the middle
    for x in [2.0, 5.0, 15.0, 18.0] {
        assert!(d.edge_within(at(x, 0.0, SIDE), 1), "{what}: the front bottom edge at x = {x}");
    }
    assert!(!d.edge_within(at(10.0, 0.0, SIDE), 2), "{what}: atom 1 must hide the edge behind it");
    assert_eq!(d.id(at(10.0, 0.0, SIDE)), 1, "{what}: atom 1 in front of the edge");
    // the front top edge in front of atom 2, which shows around it
    assert!(d.edge_within(at(10.0, SIDE, SIDE), 1), "{what}: the edge in front of atom 2");
    // and the picking ids under that edge are atom 2's: a double-click on the edge picks the atom
    let (ex, ey) = at(10.0, SIDE, SIDE);
    let under: Vec<u32> = (-1..=1)
        .flat_map(|dy| (-1..=1).map(move |dx| (ex + dx, ey + dy)))
        .filter(|&p| d.is_edge(p))
        .map(|p| d.id(p))
        .collect();
    assert!(!under.is_empty() && under.iter().all(|&i| i == 2), "{what}: ids {under:?} under the edge over atom 2");
    assert_eq!(d.id(at(10.0, SIDE - 1.5, SIDE)), 2, "{what}: atom 2 behind the edge");
    // a back edge, behind nothing
    if !cam.is_orthographic() {
        assert!(d.edge_within(at(10.0, 0.0, 0.0), 1), "{what}: the back bottom edge");
    }
    // and none of it without a cell
    let bare = draw(version, cam, offset, None);
    assert_eq!(bare.edge_pixels(), 0, "{what}: no cell asked for");
    // (head on in an orthographic view only the front square shows: 453 pixels)
    let least = if cam.is_orthographic() { 400 } else { 500 };
    assert!(d.edge_pixels() > least, "{what}: {} edge pixels", d.edge_pixels());
    // a cell ten million Å across leaves the atoms as they were: their depth range is their own
    let huge = CellBox { origin: offset - DVec3::splat(5e6), vectors: [DVec3::X, DVec3::Y, DVec3::Z].map(|v| v * 1e7) };
    let around = draw(version, cam, offset, Some(huge));
    assert_eq!(around.ids, bare.ids, "{what}: the atoms under a huge cell");
}

/// Turned a little (so that the back edges do not project onto the front ones), orthographic: the
/// back edges lie beyond the far plane, which is fitted to the atoms, and show all the same (the
/// depth clamp); a huge cell leaves the atoms as they were.
fn check_orthographic(version: ShaderVersion, offset: DVec3) {
    check_head_on(version, camera(offset).toggled_projection(), offset);
    let mut cam = camera(offset);
    cam.orbit(0.35, 0.3);
    let cam = cam.toggled_projection();
    let at = |x: f64, y: f64, z: f64| pixel_of(&cam, offset + DVec3::new(x, y, z));
    let what = format!("{version} at {offset}, {:?}", cam.projection);
    let d = draw(version, cam, offset, Some(cell(offset)));
    for x in [4.0, 16.0] {
        assert!(d.edge_within(at(x, 0.0, 0.0), 1), "{what}: the back bottom edge at x = {x}");
    }
    assert!(d.edge_within(at(0.0, 10.0, 0.0), 1), "{what}: the back left edge");
    let bare = draw(version, cam, offset, None);
    assert_eq!(bare.edge_pixels(), 0, "{what}: no cell asked for");
    let huge = CellBox { origin: offset - DVec3::splat(5e6), vectors: [DVec3::X, DVec3::Y, DVec3::Z].map(|v| v * 1e7) };
    assert_eq!(draw(version, cam, offset, Some(huge)).ids, bare.ids, "{what}: the atoms under a huge cell");
}

#[test]
fn the_teaching_stages_draw_the_cell_behind_and_in_front_of_atoms() {
    for version in [ShaderVersion::V2, ShaderVersion::V4] {
        check_perspective(version, DVec3::ZERO);
    }
    check_orthographic(ShaderVersion::V4, DVec3::ZERO);
}

#[test]
fn best_draws_the_cell_in_reversed_z_near_the_origin_and_far_from_it_in_both_projections() {
    for offset in [DVec3::ZERO, DVec3::splat(1e5)] {
        check_perspective(ShaderVersion::Best, offset);
        check_orthographic(ShaderVersion::Best, offset);
    }
}
