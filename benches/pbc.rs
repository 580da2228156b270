//! Molecules made whole across the periodic cell (`atomcast::pbc`), per frame: the adk system tiled
//! to about a million atoms (its protein and TIP4P waters, in a rhombic dodecahedron), on one core
//! and on all. `cargo bench --bench pbc`.

use atomcast::generate;
use atomcast::io::{self, Frame};
use atomcast::pbc::{Molecules, make_whole};

fn main() {
    divan::main();
}

const GRO: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/../shared/data/adk_oplsaa.gro");

/// The adk frame tiled `n` times over (about 47,681 × n atoms), its molecules and its cell.
fn tiled(n: usize) -> (Vec<[f32; 3]>, Molecules, [[f32; 3]; 3]) {
    let system = io::open_system(None, std::path::Path::new(GRO)).unwrap_or_else(|e| panic!("{e}"));
    let mut f = Frame::default();
    system.trajectory.read_frame(0, &mut f).unwrap_or_else(|e| panic!("{e}"));
    let counts = generate::tile_counts(n);
    let mut out = Frame::default();
    generate::tile_frame(&f, &generate::tile_lattice(&f), counts, &mut out);
    let topology = generate::tile_topology(&system.topology, counts);
    let cell = f.cell.unwrap_or_else(|| panic!("adk_oplsaa.gro gives a cell"));
    (out.positions, Molecules::of(&topology), cell)
}

#[divan::bench(args = [1, 21], sample_count = 10)]
fn make_molecules_whole(bencher: divan::Bencher, tiles: usize) {
    let (positions, molecules, cell) = tiled(tiles);
    bencher.with_inputs(|| positions.clone()).bench_local_values(|mut p| {
        make_whole(&mut p, cell, &molecules);
        p
    });
}
