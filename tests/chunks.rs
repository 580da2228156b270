//! How the fast path's chunks fall on a real solvated protein (adk_oplsaa.gro, 47,681 atoms): the
//! protein, which the file lists bonded atom after bonded atom, is cut into runs of the file (chunks
//! in the file's own order), the water, which it lists in no order of place, into Morton cells; and
//! either kind holds its atoms within its bounds, each atom exactly once.

#![allow(clippy::unwrap_used)]

use atomcast::io::{self, Frame};
use atomcast::render::deferred::FAST_CHUNK_ATOMS;
use atomcast::scene::{ChunkedPositions, RUN_REACH};
use atomcast::select::Selection;

const GRO: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/../shared/data/adk_oplsaa.gro");

#[test]
fn a_protein_is_cut_in_the_files_order_and_its_water_by_place() {
    let system = io::open_system(None, std::path::Path::new(GRO)).unwrap();
    let mut frame = Frame::default();
    system.trajectory.read_frame(0, &mut frame).unwrap();
    let positions = frame.positions.clone();
    let select = |text: &str| {
        let s = Selection::parse(text, &system.topology, &positions, frame.cell).unwrap();
        let mut mask = vec![false; positions.len()];
        for &i in s.atoms() {
            mask[i as usize] = true;
        }
        mask
    };
    let (protein, water) = (select("protein"), select("water"));
    assert_eq!(protein.iter().filter(|&&p| p).count(), 3341, "adk's atoms");

    let chunks = ChunkedPositions::new_lazy(positions.as_slice(), FAST_CHUNK_ATOMS);
    let mut seen = vec![false; positions.len()];
    let (mut protein_in_runs, mut water_in_runs, mut runs_done) = (0, 0, false);
    for chunk in chunks.chunks() {
        let atoms = &chunks.order()[chunk.start..chunk.start + chunk.len];
        assert!(!atoms.is_empty() && atoms.len() <= FAST_CHUNK_ATOMS);
        for &i in atoms {
            assert!(!std::mem::replace(&mut seen[i as usize], true), "atom {i} in two chunks");
            let p = glam::DVec3::from_array(positions[i as usize].map(f64::from));
            // the lazy box of the positions, grown by 2⁻²³ of the offsets (and so by far less than this)
            let d = (p - chunk.center).abs() - chunk.half_extent;
            assert!(d.max_element() <= 1e-4, "atom {i} outside its chunk's box by {d}");
        }
        // a run: at least half a run of consecutive atoms (a Morton cell's atoms are consecutive in
        // the file only by chance, and then few: a water or two)
        let run = atoms.len() >= FAST_CHUNK_ATOMS / 4 && atoms.windows(2).all(|w| w[1] == w[0] + 1);
        if run {
            assert!(!runs_done, "the runs come first in the chunk order, then the sorted atoms");
            assert!(atoms.len() <= FAST_CHUNK_ATOMS / 2);
            // the box's half-diagonal, as the run was taken (grown by the rounding of the offsets)
            assert!(chunk.radius <= RUN_REACH + 1e-4, "a run of half-diagonal {} Å", chunk.radius);
            protein_in_runs += atoms.iter().filter(|&&i| protein[i as usize]).count();
            water_in_runs += atoms.iter().filter(|&&i| water[i as usize]).count();
        } else {
            runs_done = true;
        }
    }
    assert!(seen.iter().all(|&s| s), "an atom in no chunk");
    // 32 consecutive atoms of adk (hydrogens included) lie within 6.9 Å of their box's centre (the
    // median); the runs of it that spread wider than 10 Å, and the one that reaches into the first
    // waters, are sorted instead
    assert!(protein_in_runs * 100 >= 3341 * 80, "{protein_in_runs} of adk's 3341 atoms in runs of the file");
    let waters = water.iter().filter(|&&w| w).count();
    assert!(water_in_runs * 100 <= waters, "{water_in_runs} of {waters} water atoms in runs of the file");
}

/// A chunk's atoms lie within `MAX_CHUNK_SPAN` of each other wherever they lie, so that an atom
/// drawn as its chunk's origin plus an f32 offset is where the file puts it: 50 atoms in a 12 Å
/// box and one 10⁶ (10⁷) Å away were one chunk (at most 2,048 atoms), the near atoms' offsets
/// 10⁶ Å long and rounded to 0.06 Å; and `best` drew two atoms beside one 10⁶ Å away otherwise
/// than the f64 reference in 31 of 54,326 pixels (the reviewer's scenes: hundreds). Now the far atom is a chunk of its own, every atom
/// is drawn within 10⁻⁵ Å of its place, and the image is the reference's.
#[test]
fn a_far_atom_leaves_the_chunks_of_the_near_ones_small() {
    use atomcast::camera::{Camera, Projection};
    use atomcast::reference::{self, Shape};
    use atomcast::render::best::{BestRenderer, Variant};
    use atomcast::render::target::{ColorFormat, DepthFormat, RenderTarget};
    use atomcast::render::{DrawParams, Headless, ShaderVersion};
    use atomcast::scene::{DEFAULT_CHUNK_ATOMS, MAX_CHUNK_SPAN};
    use glam::DVec3;

    // a pseudo-random cluster (dyadic coordinates: f32 holds them exactly) and one far atom
    let mut state = 12345u64;
    let mut next = || {
        state = state.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        ((state >> 40) % 3072) as f32 / 256.0
    };
    for far in [1e6f32, 1e7] {
        let mut positions: Vec<[f32; 3]> = (0..50).map(|_| [next(), next(), next()]).collect();
        positions.push([6.25, 6.125, -far]);
        let chunks = ChunkedPositions::new(positions.as_slice(), DEFAULT_CHUNK_ATOMS);
        for chunk in chunks.chunks() {
            let atoms = &chunks.order()[chunk.start..chunk.start + chunk.len];
            let at = |i: u32| DVec3::from_array(positions[i as usize].map(f64::from));
            for &a in atoms {
                for &b in atoms {
                    assert!(at(a).distance(at(b)) <= MAX_CHUNK_SPAN, "atoms {a} and {b} share a chunk ({far} Å)");
                }
            }
        }
        for (i, p) in chunks.positions_in_file_order().iter().enumerate() {
            let want = DVec3::from_array(positions[i].map(f64::from));
            assert!(p.distance(want) < 1e-5, "atom {i} drawn at {p}, not {want} ({far} Å)");
        }
    }

    // two atoms seen from 40 Å, beside one 10⁶ or 10⁷ Å behind them
    let h = Headless::new(16, 16).unwrap_or_else(|e| panic!("no headless OpenGL context: {e}"));
    let gl = h.gl();
    for far in [1e6, 1e7] {
        let centres = [DVec3::ZERO, DVec3::new(1.53, 0.07, 0.31), DVec3::new(0.0, 0.0, -far)];
        let radii = [1.5f32; 3];
        let target = DVec3::new(0.75, 0.0, 0.1);
        let eye = target + DVec3::new(0.01, 0.02, 40.0);
        let cam = Camera { eye, target, up: DVec3::Y, projection: Projection::Perspective { fov_y_deg: 5.0 } };
        let (w, ht) = (320, 240);
        let image = RenderTarget::new(gl, w, ht, ColorFormat::Rgba8, DepthFormat::Float32).unwrap();
        let mut r = BestRenderer::new(gl, Variant::BEST, h.clip_control()).unwrap();
        r.set_colors(gl, &[[0.5, 0.5, 0.5]; 3]);
        r.set_radii(gl, &radii);
        r.set_positions_f64(gl, &centres);
        image.bind(gl);
        r.draw(gl, &DrawParams::new(cam, w, ht, ShaderVersion::V4)).unwrap();
        let ids = image.read_ids(gl);
        r.destroy(gl);
        image.destroy(gl);
        let want = reference::cast(&cam, w, ht, &centres, Shape::Spheres(&[1.5; 3])).ids();
        let shown = want.iter().filter(|&&i| i != 0).count();
        let differ = ids.iter().zip(&want).filter(|(a, b)| a != b).count();
        assert!(shown > 10_000, "the pair fills the view: {shown} pixels");
        assert!(differ <= 2, "{differ} of {shown} pixels differ from the f64 reference ({far} Å)");
    }
}
