//! Tests of the synthetic systems: the melting Lennard-Jones droplet (determinism, energy, melting,
//! checked against sums computed here), tiling (counts, exact translates), random boxes, and files
//! written by `generate::write_trajectory` read back through `io::open_system`.

#![allow(clippy::unwrap_used)] // helpers outside #[test] functions unwrap too: a failure is a test failure

use std::path::{Path, PathBuf};
use std::sync::OnceLock;

use atomcast::generate::{
    self, ARGON_SIGMA, Droplet, DropletParams, RandomBox, lj_droplet, random_box, tile_counts, tiled,
};
use atomcast::io::write::FrameWriter;
use atomcast::io::{self, Frame, Topology};

/// The bundled sample's droplet, simulated once for all tests.
fn droplet() -> &'static Droplet {
    static D: OnceLock<Droplet> = OnceLock::new();
    D.get_or_init(|| lj_droplet(&DropletParams::default()))
}

fn small_params(seed: u64) -> DropletParams {
    DropletParams { atoms: 300, frames: 12, steps_per_frame: 20, constant_energy_frames: 5, seed, ..Default::default() }
}

fn centre_of_mass(f: &Frame) -> [f64; 3] {
    let n = f.positions.len() as f64;
    let mut c = [0.0; 3];
    for p in &f.positions {
        for k in 0..3 {
            c[k] += f64::from(p[k]) / n;
        }
    }
    c
}

/// Mean-square displacement from frame `a` to frame `b` about their centres of mass, in σ².
fn msd(a: &Frame, b: &Frame) -> f64 {
    let (ca, cb) = (centre_of_mass(a), centre_of_mass(b));
    let sum: f64 = a
        .positions
        .iter()
        .zip(&b.positions)
        .map(|(p, q)| (0..3).map(|k| ((f64::from(q[k]) - cb[k]) - (f64::from(p[k]) - ca[k])).powi(2)).sum::<f64>())
        .sum();
    sum / a.positions.len() as f64 / (ARGON_SIGMA * ARGON_SIGMA)
}

/// Lennard-Jones energy per atom of a frame, in ε, by a plain double loop over all pairs: 4(r⁻¹² − r⁻⁶)
/// truncated at 2.5 σ and shifted to zero there.
fn lj_energy_per_atom(f: &Frame) -> f64 {
    let s: Vec<[f64; 3]> = f.positions.iter().map(|p| p.map(|x| f64::from(x) / ARGON_SIGMA)).collect();
    let v = |r2: f64| 4.0 * (r2.powi(-6) - r2.powi(-3));
    let rc2 = 2.5f64 * 2.5;
    let mut total = 0.0;
    for i in 0..s.len() {
        for j in i + 1..s.len() {
            let r2: f64 = (0..3).map(|k| (s[i][k] - s[j][k]).powi(2)).sum();
            if r2 < rc2 {
                total += v(r2) - v(rc2);
            }
        }
    }
    total / s.len() as f64
}

/// Fraction of atoms with exactly 12 neighbours closer than 1.35 σ (between the fcc first shell at
/// 1.09 σ and the second at 1.54 σ): high in the crystal's interior, low in a liquid.
fn twelve_coordinated(f: &Frame) -> f64 {
    let cut2 = (1.35 * ARGON_SIGMA).powi(2);
    let p = &f.positions;
    let mut count = vec![0usize; p.len()];
    for i in 0..p.len() {
        for j in i + 1..p.len() {
            let r2: f64 = (0..3).map(|k| (f64::from(p[i][k]) - f64::from(p[j][k])).powi(2)).sum();
            if r2 < cut2 {
                count[i] += 1;
                count[j] += 1;
            }
        }
    }
    count.iter().filter(|&&c| c == 12).count() as f64 / p.len() as f64
}

#[test]
fn droplet_is_deterministic_and_the_seed_matters() {
    let a = lj_droplet(&small_params(5));
    let b = lj_droplet(&small_params(5));
    assert_eq!(a, b);
    let c = lj_droplet(&small_params(6));
    assert_eq!(a.frames[0], c.frames[0], "the starting crystal does not depend on the seed");
    assert_ne!(a.frames.last(), c.frames.last(), "velocities do");
    assert_eq!(a.frames.len(), 12);
    assert_eq!(a.topology.len(), 300);
}

#[test]
fn droplet_has_the_asked_shape_and_argon_atoms() {
    let d = droplet();
    let p = DropletParams::default();
    assert_eq!(d.frames.len(), p.frames);
    assert_eq!(d.energies.len(), p.frames);
    assert_eq!(d.topology.len(), p.atoms);
    assert!(d.topology.atoms.iter().all(|a| a.element == io::Element(18) && a.name == "AR"));
    for (i, f) in d.frames.iter().enumerate() {
        assert_eq!(f.positions.len(), p.atoms);
        let expected = (i * p.steps_per_frame) as f64 * p.time_step * generate::ARGON_TAU_PS;
        assert!((f.time.unwrap() - expected).abs() < 1e-9);
    }
}

#[test]
fn droplet_atoms_stay_finite_and_inside_the_box() {
    let d = droplet();
    for f in &d.frames {
        let side = f.cell.unwrap()[0][0];
        for p in &f.positions {
            assert!(p.iter().all(|x| x.is_finite() && *x > 0.0 && *x < side), "{p:?} outside 0..{side}");
        }
    }
}

#[test]
fn droplet_conserves_energy_before_heating() {
    let d = droplet();
    let p = DropletParams::default();
    let e0 = d.energies[0].total();
    for e in &d.energies[..=p.constant_energy_frames] {
        assert!(((e.total() - e0) / e0).abs() < 1e-3, "total energy {} drifted from {e0}", e.total());
    }
    // Kinetic energy does change (equipartition halves it), so the check above is not trivially met.
    assert!(d.energies[p.constant_energy_frames].kinetic < 0.8 * d.energies[0].kinetic);
    // The reported potential is the plain all-pairs sum (no wall energy yet: all atoms are inside).
    for i in [0, p.constant_energy_frames / 2, p.constant_energy_frames] {
        let reference = lj_energy_per_atom(&d.frames[i]);
        let reported = d.energies[i].potential;
        assert!(((reported - reference) / reference).abs() < 1e-5, "frame {i}: {reported} vs {reference}");
    }
}

#[test]
fn droplet_melts_when_heated() {
    let d = droplet();
    let p = DropletParams::default();
    let first = &d.frames[0];
    let cold = &d.frames[p.constant_energy_frames];
    let last = d.frames.last().unwrap();
    // A crystal only vibrates; a liquid diffuses.
    let msd_cold = msd(first, cold);
    let msd_hot = msd(first, last);
    assert!(msd_cold < 0.02, "cold crystal moved {msd_cold} σ²");
    assert!(msd_hot > 2.0, "heated droplet moved only {msd_hot} σ²");
    // And its fcc order is lost.
    let order_first = twelve_coordinated(first);
    let order_cold = twelve_coordinated(cold);
    let order_last = twelve_coordinated(last);
    assert!(order_first > 0.6 && order_cold > 0.4, "fcc order {order_first}, {order_cold}");
    assert!(order_last < 0.5 * order_cold, "fcc order {order_cold} → {order_last}");
    // The thermostat heated it above argon's triple point (0.69 ε/k_B).
    assert!(d.energies.last().unwrap().temperature > 0.7);
}

/// The tile translations computed here, independently of the library: i·a + j·b + k·c, x fastest.
fn expected_shifts(cell: &[[f32; 3]; 3], counts: [usize; 3]) -> Vec<[f64; 3]> {
    let mut v = Vec::new();
    for k in 0..counts[2] {
        for j in 0..counts[1] {
            for i in 0..counts[0] {
                v.push(std::array::from_fn(|d| {
                    i as f64 * f64::from(cell[0][d])
                        + j as f64 * f64::from(cell[1][d])
                        + k as f64 * f64::from(cell[2][d])
                }));
            }
        }
    }
    v
}

fn assert_exact_tiles(topology: &Topology, frame: &Frame, counts: [usize; 3]) {
    let (t, f) = tiled(topology, frame, counts[0], counts[1], counts[2]);
    let n = topology.len();
    let copies = counts.iter().product::<usize>();
    assert_eq!(t.len(), n * copies);
    assert_eq!(f.positions.len(), n * copies);
    let cell = frame.cell.unwrap();
    let shifts = expected_shifts(&cell, counts);
    for (tile, shift) in shifts.iter().enumerate() {
        for i in 0..n {
            let p = frame.positions[i];
            let q = f.positions[tile * n + i];
            for d in 0..3 {
                // Exact up to the rounding of the sum to f32.
                let exact = f64::from(p[d]) + shift[d];
                let tolerance = exact.abs() * f64::from(f32::EPSILON);
                assert!(
                    (f64::from(q[d]) - exact).abs() <= tolerance,
                    "tile {tile} atom {i}: {q:?} vs {p:?} + {shift:?}"
                );
            }
            assert_eq!(t.atoms[tile * n + i].name, topology.atoms[i].name);
            assert_eq!(t.atoms[tile * n + i].element, topology.atoms[i].element);
        }
    }
    let tiled_cell = f.cell.unwrap();
    for r in 0..3 {
        for d in 0..3 {
            assert!((tiled_cell[r][d] - cell[r][d] * counts[r] as f32).abs() <= 1e-3);
        }
    }
}

#[test]
fn tiles_are_exact_translates_of_the_droplet() {
    let d = lj_droplet(&small_params(1));
    assert_exact_tiles(&d.topology, &d.frames[0], [3, 2, 2]);
}

/// A trajectory without a cell (adk's DIMS DCD) tiles along its first frame's bounding box, and
/// the cell it gets is those tiles from half a spacing below that box: every copy lies inside it
/// (it had started at 0 and left half the atoms outside), and the whole trajectory is moved by one
/// shift, the same at every frame (not each frame by its own box's corner), as GRO starts the
/// cell at 0.
#[test]
fn a_trajectory_without_a_cell_tiles_into_a_cell_that_holds_every_copy() {
    let (pdb, dcd) = (shared("adk_open.pdb"), shared("adk_dims.dcd"));
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("tiled.gro");
    let o = std::process::Command::new(env!("CARGO_BIN_EXE_atomcast"))
        .args(["generate", "tile", "--copies", "2", "--frames", "4", "--top"])
        .arg(&pdb)
        .arg("--traj")
        .arg(&dcd)
        .arg("-o")
        .arg(&out)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(String::from_utf8_lossy(&o.stderr).contains("gives no cell"), "no note of the cell made up");
    let source = io::open_system(Some(&pdb), &dcd).unwrap();
    let tiled = io::open_trajectory(&out).unwrap();
    let mut shifts = Vec::new();
    for k in 0..4 {
        let (mut a, mut b) = (Frame::default(), Frame::default());
        source.trajectory.read_frame(k, &mut a).unwrap();
        tiled.read_frame(k, &mut b).unwrap();
        assert_eq!(a.cell, None);
        let cell = b.cell.unwrap();
        for p in &b.positions {
            for d in 0..3 {
                assert!(p[d] > 0.0 && p[d] < cell[d][d], "frame {k}: {p:?} outside the cell {cell:?}");
            }
        }
        shifts.push(std::array::from_fn::<f32, 3, _>(|d| b.positions[0][d] - a.positions[0][d]));
    }
    for s in &shifts {
        for d in 0..3 {
            assert!((s[d] - shifts[0][d]).abs() < 0.02, "the copies moved by {s:?} and {:?}", shifts[0]);
        }
    }
}

#[test]
fn adk_tiles_to_a_million_atoms() {
    let system = io::open_system(None, &shared("adk_oplsaa.gro")).unwrap();
    let mut frame = Frame::default();
    system.trajectory.read_frame(0, &mut frame).unwrap();
    assert_eq!(system.topology.len(), 47_681);
    let counts = tile_counts(21);
    assert_eq!(counts.iter().product::<usize>(), 21);
    let (t, f) = tiled(&system.topology, &frame, counts[0], counts[1], counts[2]);
    assert_eq!(t.len(), 1_001_301);
    assert_eq!(f.positions.len(), 1_001_301);
    // The triclinic (rhombic dodecahedron) cell is used as it is.
    assert_exact_tiles(&system.topology, &frame, [2, 2, 1]);
}

#[test]
fn random_box_is_reproducible_and_mixed() {
    let a = random_box(20_000, 0.1, 3);
    let b = random_box(20_000, 0.1, 3);
    assert_eq!(a.base, b.base);
    assert_eq!(a.frame(4), b.frame(4));
    assert_ne!(a.frame(4), a.frame(5));
    let side = (20_000f64 / 0.1).cbrt() as f32;
    assert!((a.side - side).abs() < 1e-3);
    assert!(a.base.iter().all(|p| p.iter().all(|x| (0.0..side).contains(x))));
    for (z, share) in [(1u8, 0.45), (6, 0.30), (7, 0.08), (8, 0.15), (16, 0.02)] {
        let got = a.topology.atoms.iter().filter(|at| at.element == io::Element(z)).count() as f64 / 20_000.0;
        assert!((got - share).abs() < 0.015, "element {z}: share {got}, expected {share}");
    }
    // Jitter: Gaussian, 0.1 Å per axis around the base positions.
    let f = a.frame(0);
    let var = f.positions.iter().zip(&a.base).map(|(p, q)| (p[0] - q[0]).powi(2) as f64).sum::<f64>() / 20_000.0;
    let sd = var.sqrt();
    assert!((sd - f64::from(generate::RANDOM_JITTER)).abs() < 0.005, "jitter {sd}");
}

fn shared(name: &str) -> PathBuf {
    Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/../shared/data")).join(name)
}

/// A fresh folder under the system temp folder, removed when the guard drops (a panic included).
fn scratch() -> tempfile::TempDir {
    tempfile::Builder::new().prefix("atomcast-test-generate-").tempdir().unwrap()
}

/// Write `frames` to `path`, read it back (with `top` as topology where given) and compare.
fn round_trip(path: &Path, top: Option<&Path>, topology: &Topology, frames: &[Frame], tolerance: f32) {
    let w = FrameWriter::create(path, topology.len()).unwrap();
    generate::write_trajectory(
        w,
        topology,
        frames.len(),
        |i, f| {
            f.clone_from(&frames[i]);
            Ok(())
        },
        |_| {},
    )
    .unwrap();
    let system = io::open_system(top, path).unwrap();
    assert_eq!(system.topology.len(), topology.len(), "{}", path.display());
    assert_eq!(system.trajectory.frame_count(), frames.len(), "{}", path.display());
    let mut back = Frame::default();
    for (i, f) in frames.iter().enumerate() {
        system.trajectory.read_frame(i, &mut back).unwrap();
        assert_eq!(back.positions.len(), f.positions.len());
        let worst = f
            .positions
            .iter()
            .zip(&back.positions)
            .flat_map(|(p, q)| (0..3).map(move |k| (p[k] - q[k]).abs()))
            .fold(0.0f32, f32::max);
        assert!(worst <= tolerance, "{} frame {i}: off by {worst} Å (tolerance {tolerance})", path.display());
    }
}

#[test]
fn written_files_read_back_within_their_precision() {
    let d = lj_droplet(&small_params(2));
    let frames = &d.frames[..4];
    let dir = scratch();
    // GRO and XTC keep 0.001 nm: half a step is 0.005 Å, plus f32 rounding.
    let gro = dir.path().join("droplet.gro");
    round_trip(&gro, None, &d.topology, frames, 0.0051);
    round_trip(&dir.path().join("droplet.xtc"), Some(&gro), &d.topology, frames, 0.0051);
    round_trip(&dir.path().join("droplet.xyz"), None, &d.topology, frames, 0.0051);
    round_trip(&dir.path().join("droplet.trr"), Some(&gro), &d.topology, frames, 1e-4);
    round_trip(&dir.path().join("droplet.dcd"), Some(&gro), &d.topology, frames, 1e-4);
    // A random box of mixed elements keeps its elements through XYZ.
    let rb: RandomBox = random_box(500, 0.1, 9);
    let rframes: Vec<Frame> = (0..3).map(|i| rb.frame(i)).collect();
    let xyz = dir.path().join("random.xyz");
    round_trip(&xyz, None, &rb.topology, &rframes, 0.0051);
    let back = io::read_topology(&xyz).unwrap();
    assert!(back.atoms.iter().zip(&rb.topology.atoms).all(|(a, b)| a.element == b.element));
}

#[test]
fn bundled_sample_is_the_generated_droplet() {
    let data = Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/data"));
    let system = io::open_system(Some(&data.join("droplet.gro")), &data.join("droplet.xtc")).unwrap();
    let d = droplet();
    assert_eq!(system.topology.len(), d.topology.len());
    assert_eq!(system.trajectory.frame_count(), d.frames.len());
    // Frame 0 is the starting crystal, which is exact arithmetic; later frames depend on libm's ln
    // and cos through the velocities, so only their count is compared.
    let mut f = Frame::default();
    system.trajectory.read_frame(0, &mut f).unwrap();
    for (p, q) in f.positions.iter().zip(&d.frames[0].positions) {
        assert!((0..3).all(|k| (p[k] - q[k]).abs() <= 0.0051), "{p:?} vs {q:?}");
    }
}

/// `generate tile` of a trajectory whose cell changes (adk's pressure coupling: 80.017 Å at frame
/// 0, 80.130 Å at frame 1) tiles each frame along its own cell: the copies are that frame's
/// periodic images, and the cell written is its cell times the counts; its times and steps go on
/// at the source's spacing.
#[test]
fn a_tiled_trajectory_follows_each_frames_own_cell() {
    let data = PathBuf::from(concat!(env!("CARGO_MANIFEST_DIR"), "/../shared/data"));
    let (gro, xtc) = (data.join("adk_oplsaa.gro"), data.join("adk_oplsaa.xtc"));
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("tiled.trr");
    let o = std::process::Command::new(env!("CARGO_BIN_EXE_atomcast"))
        .args(["generate", "tile", "--copies", "2", "--frames", "3", "--top"])
        .arg(&gro)
        .arg("--traj")
        .arg(&xtc)
        .arg("-o")
        .arg(&out)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let source = io::open_system(Some(&gro), &xtc).unwrap();
    let tiled = io::open_trajectory(&out).unwrap();
    let counts = tile_counts(2);
    let n = source.topology.len();
    let mut cells = Vec::new();
    for k in 0..3 {
        let (mut a, mut b) = (Frame::default(), Frame::default());
        source.trajectory.read_frame(k, &mut a).unwrap();
        tiled.read_frame(k, &mut b).unwrap();
        // the times and steps go on at the source's spacing (100 ps between adk's stored frames)
        let (mut s0, mut s1) = (Frame::default(), Frame::default());
        source.trajectory.read_frame(0, &mut s0).unwrap();
        source.trajectory.read_frame(1, &mut s1).unwrap();
        let (dt, ds) = (s1.time.unwrap() - s0.time.unwrap(), s1.step.unwrap() - s0.step.unwrap());
        assert!(dt > 99.0 && ds > 0, "adk's frames lie 100 ps apart: {dt} ps, {ds} steps");
        assert_eq!(b.time, Some(k as f64 * dt), "frame {k}'s time");
        assert_eq!(b.step, Some(k as i64 * ds), "frame {k}'s step");
        let cell = a.cell.unwrap();
        cells.push(cell);
        let written = b.cell.unwrap();
        for (r, ((row, source), count)) in written.iter().zip(&cell).zip(counts).enumerate() {
            let want = source.map(|x| x * count as f32);
            assert!(
                row.iter().zip(want).all(|(w, x)| (w - x).abs() < 1e-3),
                "frame {k}: cell row {r} {row:?} vs {want:?}"
            );
        }
        // the second copy is the first moved by the frame's own first cell vector (counts [2, 1, 1])
        assert_eq!(counts, [2, 1, 1]);
        for i in (0..n).step_by(97) {
            let want: [f32; 3] = std::array::from_fn(|d| a.positions[i][d] + cell[0][d]);
            let got = b.positions[n + i];
            assert!(got.iter().zip(want).all(|(g, w)| (g - w).abs() < 1e-3), "frame {k} atom {i}: {got:?} vs {want:?}");
        }
    }
    assert!((cells[1][0][0] - cells[0][0][0]).abs() > 0.05, "the source's cell changes: {cells:?}");
}

/// Tiles of a LAMMPS dump whose cell starts off the origin are tiled from that corner: the tiled
/// cell starts where the dump's does (it started at 0, 0.32 Å off the atoms).
#[test]
fn a_tiled_cell_starts_where_the_source_cell_starts() {
    let dump = PathBuf::from(concat!(env!("CARGO_MANIFEST_DIR"), "/../shared/data/albite_triclinic.dump"));
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("tiled.xyz");
    let o = std::process::Command::new(env!("CARGO_BIN_EXE_atomcast"))
        .args(["generate", "tile", "--copies", "4", "--top"])
        .arg(&dump)
        .arg("-o")
        .arg(&out)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let (source, tiled) = (io::open_trajectory(&dump).unwrap(), io::open_trajectory(&out).unwrap());
    let (mut a, mut b) = (Frame::default(), Frame::default());
    source.read_frame(0, &mut a).unwrap();
    tiled.read_frame(0, &mut b).unwrap();
    assert_ne!(a.cell_origin, [0.0; 3]);
    assert_eq!(b.cell_origin, a.cell_origin);
}

/// `atomcast generate` refuses, before it writes or holds anything, what would give a file no
/// reader takes (no atom, no frame), a topology that is none (a bare XTC as `--top`), a density
/// past any matter's, and a sample whose frames would not fit in memory (it keeps them all), as
/// `random` and `tile` refuse theirs: no panic, no abort, no giant allocation.
#[test]
fn generate_refuses_what_it_cannot_write_before_writing() {
    let dir = scratch();
    let run = |args: &[&str]| {
        let o = std::process::Command::new(env!("CARGO_BIN_EXE_atomcast")).arg("generate").args(args).output().unwrap();
        (o.status.code(), String::from_utf8_lossy(&o.stderr).into_owned())
    };
    let out = dir.path().join("x.xyz");
    let out = out.to_str().unwrap();
    let sample = dir.path().join("sample");
    let sample = sample.to_str().unwrap();
    let (xtc, gro) = (shared("adk_oplsaa.xtc"), shared("two_water_gro_multiframe.gro"));
    let cases: [(Vec<&str>, &str); 9] = [
        (vec!["random", "--atoms", "5", "--frames", "0", "-o", out], "--frames must be at least 1"),
        (vec!["random", "--atoms", "0", "-o", out], "--atoms must be at least 1"),
        (vec!["random", "--atoms", "5", "--density", "1e30", "-o", out], "at most 10"),
        (vec!["sample", "--out-dir", sample, "--atoms", "5", "--frames", "0"], "--frames must be at least 1"),
        (vec!["sample", "--out-dir", sample, "--atoms", "100", "--frames", "18446744073709551615"], "GiB of memory"),
        (vec!["sample", "--out-dir", sample, "--atoms", "4000000000", "--frames", "1"], "GiB of memory"),
        // one atom, but each frame held costs its own bookkeeping
        (vec!["sample", "--out-dir", sample, "--atoms", "1", "--frames", "400000000"], "GiB of memory"),
        (vec!["tile", "--top", xtc.to_str().unwrap(), "--copies", "2", "-o", out], "carries no topology"),
        (vec!["tile", "--top", gro.to_str().unwrap(), "--copies", "2", "--frames", "0", "-o", out], "--frames must be"),
    ];
    for (args, message) in cases {
        let (code, err) = run(&args);
        // 1 for a refusal, 2 for a value the option's parser refuses (clap's usage error)
        assert!(matches!(code, Some(1 | 2)), "{args:?}: {code:?}: {err}");
        assert!(err.contains(message) && !err.contains("panicked"), "{args:?}: {err}");
    }
    assert!(!Path::new(out).exists() && !Path::new(sample).exists(), "nothing was written");
}

/// `generate tile` whose source frame cannot be read part-way (adk's DIMS DCD with a NaN in its
/// frame 1) ends with that frame's error, and the output is all or nothing: a file that was at the
/// output is as it was (it used to be written over, then removed), and a new one is not left; a
/// `--write-top` GRO written before the failure is not put in place either.
#[test]
fn a_tile_whose_source_fails_part_way_leaves_the_output_as_it_was() {
    use std::ffi::OsStr;
    let dir = scratch();
    let src = std::fs::read(shared("adk_dims.dcd")).unwrap();
    // DCD frames without a cell: X, Y and Z records of 3,341 floats each, after the header
    let frame_len = 3 * (4 * 3341 + 8);
    let frame1 = src.len() - 97 * frame_len;
    let mut damaged = src.clone();
    damaged[frame1 + 4..frame1 + 8].copy_from_slice(&f32::NAN.to_le_bytes());
    let dcd = dir.path().join("nan.dcd");
    std::fs::write(&dcd, &damaged).unwrap();
    // `generate` with `args`: it fails (exit 1), leaves no `.partial`, and its message is returned
    let failing = |args: &[&OsStr]| {
        let o = std::process::Command::new(env!("CARGO_BIN_EXE_atomcast")).arg("generate").args(args).output().unwrap();
        let err = String::from_utf8_lossy(&o.stderr).into_owned();
        assert_eq!(o.status.code(), Some(1), "{err}");
        let partials: Vec<_> = std::fs::read_dir(dir.path())
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .filter(|n| n.contains(".partial"))
            .collect();
        assert!(partials.is_empty(), "{partials:?}");
        err
    };
    let top = shared("adk_open.pdb");
    let tile = |extra: &[&OsStr]| {
        let args: Vec<&OsStr> = ["tile", "--copies", "2", "--frames", "3", "--top"].iter().map(OsStr::new).collect();
        let source = [top.as_os_str(), OsStr::new("--traj"), dcd.as_os_str()];
        failing(&[&args[..], &source, extra].concat())
    };
    let (old, new) = (dir.path().join("old.xtc"), dir.path().join("new.xtc"));
    std::fs::write(&old, b"an earlier file, kept").unwrap();
    for out in [&old, &new] {
        let err = tile(&["-o".as_ref(), out.as_os_str()]);
        assert!(err.contains("nan.dcd") && err.contains(&format!("byte {}", frame1)), "{err}");
        if out == &old {
            assert!(err.contains("old.xtc is as it was"), "{err}");
            assert_eq!(std::fs::read(&old).unwrap(), b"an earlier file, kept");
        } else {
            assert!(err.contains("nothing is left at"), "{err}");
            assert!(!new.exists());
        }
    }
    // a --write-top GRO written whole before the output failed is not put in place either
    let gro = dir.path().join("top.gro");
    std::fs::write(&gro, b"an earlier topology").unwrap();
    let err = tile(&["--write-top".as_ref(), gro.as_os_str(), "-o".as_ref(), new.as_os_str()]);
    assert!(err.contains("top.gro is as it was"), "{err}");
    assert_eq!(std::fs::read(&gro).unwrap(), b"an earlier topology");
    // a name that ends in a separator names a folder: refused before anything is made
    let slashed = format!("{}/", old.display());
    let err = failing(&["random".as_ref(), "--atoms".as_ref(), "50".as_ref(), "-o".as_ref(), slashed.as_ref()]);
    assert!(err.contains("names a folder"), "{err}");
    // a link that leads to no file yet: the file it names is made beside, and not left cut
    #[cfg(unix)]
    {
        let link = dir.path().join("link.xtc");
        std::os::unix::fs::symlink("nowhere.xtc", &link).unwrap();
        let err = tile(&["-o".as_ref(), link.as_os_str()]);
        assert!(!dir.path().join("nowhere.xtc").exists(), "a cut file was left where the link leads: {err}");
        assert!(std::fs::symlink_metadata(&link).is_ok_and(|m| m.file_type().is_symlink()));
    }
}
