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
