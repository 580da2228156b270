//! The binary trajectory readers (XTC, TRR, DCD) on real files from other tools, and round trips
//! through atomcast's writers (plus a big-endian DCD and a double-precision TRR written by hand).

#![allow(clippy::unwrap_used)] // helpers outside #[test] functions unwrap too

use std::path::{Path, PathBuf};

use atomcast::io::dcd::{DcdReader, DcdWriter};
use atomcast::io::index_cache::IndexCache;
use atomcast::io::trr::{TrrReader, TrrWriter};
use atomcast::io::xtc::{XtcReader, XtcWriter};
use atomcast::io::{Frame, TrajectoryReader};
use rayon::prelude::*;

fn data(name: &str) -> PathBuf {
    Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/../shared/data/")).join(name)
}

/// A fresh folder under the system temp folder, removed when the guard drops (a panic included).
fn temp_dir(name: &str) -> tempfile::TempDir {
    tempfile::Builder::new().prefix(&format!("atomcast-binary-{name}-")).tempdir().unwrap()
}

fn xtc(path: &Path) -> XtcReader {
    XtcReader::open_with(path, &IndexCache::disabled(), false).unwrap()
}

fn trr(path: &Path) -> TrrReader {
    TrrReader::open_with(path, &IndexCache::disabled(), false).unwrap()
}

fn frame(r: &dyn TrajectoryReader, i: usize) -> Frame {
    let mut f = Frame::default();
    r.read_frame(i, &mut f).unwrap();
    f
}

fn close(a: [f32; 3], b: [f32; 3], tol: f32) -> bool {
    (0..3).all(|k| (a[k] - b[k]).abs() <= tol)
}

fn max_diff(a: &[[f32; 3]], b: &[[f32; 3]]) -> f32 {
    assert_eq!(a.len(), b.len());
    a.iter().zip(b).flat_map(|(p, q)| (0..3).map(move |k| (p[k] - q[k]).abs())).fold(0.0, f32::max)
}

/// A deterministic test system: `n` atoms spread over ~50 Å, moving a little each frame.
fn synthetic(n: usize, frames: usize, cell: bool) -> Vec<Frame> {
    let mut s: u64 = 0x9E37_79B9_7F4A_7C15;
    let mut rnd = move || {
        s ^= s << 13;
        s ^= s >> 7;
        s ^= s << 17;
        (s >> 11) as f32 / (1u64 << 53) as f32
    };
    let base: Vec<[f32; 3]> = (0..n).map(|_| [rnd() * 50.0, rnd() * 50.0 - 20.0, rnd() * 50.0]).collect();
    (0..frames)
        .map(|i| Frame {
            positions: base.iter().map(|p| [p[0] + 0.3 * i as f32, p[1] - 0.1 * i as f32, p[2] + rnd()]).collect(),
            cell: cell.then_some([[50.0 + i as f32, 0.0, 0.0], [10.0, 48.0, 0.0], [-5.0, 7.0, 45.5]]),
            time: Some(2.5 * i as f64),
            step: Some(1000 * i as i64),
            ..Frame::default()
        })
        .collect()
}

#[test]
fn adk_xtc_matches_mdanalysis() {
    let r = xtc(&data("adk_oplsaa.xtc"));
    assert_eq!(r.atom_count(), 47_681);
    assert_eq!(r.frame_count(), 10);
    assert!(r.warnings().is_empty(), "{:?}", r.warnings());
    let first = frame(&r, 0);
    assert!(close(first.positions[0], [52.02, 43.56, 31.55], 0.01), "{:?}", first.positions[0]);
    let last = frame(&r, 9);
    let p = *last.positions.last().unwrap();
    assert!(close(p, [72.25, 34.57, 51.08], 0.01), "{p:?}");
    // Rhombic dodecahedron of 80.017 Å, angles 60/60/90: |a| = |b| = |c|, a·b = 0, a·c = |a|²/2.
    let cell = first.cell.unwrap();
    let len = |v: [f32; 3]| (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
    let dot = |u: [f32; 3], v: [f32; 3]| u[0] * v[0] + u[1] * v[1] + u[2] * v[2];
    for v in cell {
        assert!((len(v) - 80.017).abs() < 0.01, "{cell:?}");
    }
    assert!(dot(cell[0], cell[1]).abs() < 0.1, "{cell:?}");
    assert!((dot(cell[0], cell[2]) / (80.017f32 * 80.017) - 0.5).abs() < 1e-3, "{cell:?}");
}

#[test]
fn adk_xtc_with_its_gro_through_open_system() {
    let system = atomcast::io::open_system(Some(&data("adk_oplsaa.gro")), &data("adk_oplsaa.xtc")).unwrap();
    assert_eq!(system.topology.len(), 47_681);
    assert_eq!(system.trajectory.frame_count(), 10);
}

#[test]
fn adk_dcd_matches_mdanalysis() {
    let r = DcdReader::open(&data("adk_dims.dcd")).unwrap();
    assert_eq!(r.atom_count(), 3341);
    assert_eq!(r.frame_count(), 98);
    assert!(!r.has_cell());
    let f0 = frame(&r, 0);
    assert!(close(f0.positions[0], [11.736, 8.501, -10.445], 0.001), "{:?}", f0.positions[0]);
    let last = frame(&r, 97);
    let p = *last.positions.last().unwrap();
    assert!(close(p, [12.377, 14.945, -6.561], 0.001), "{p:?}");
    assert_eq!(f0.cell, None);
    // Its header announces 500 frames (NSET), the file holds 98: said, not hidden.
    assert!(r.warnings().iter().any(|w| w.contains("500") && w.contains("98")), "{:?}", r.warnings());
    // Through the format-detecting entry point too.
    let any = atomcast::io::open_trajectory(&data("adk_dims.dcd")).unwrap();
    assert_eq!(frame(any.as_ref(), 97).positions, last.positions);
}

#[test]
fn tiny_xtc_and_trr_of_the_same_system_agree() {
    let x = xtc(&data("xtc_test_only_10_frame_10_atoms.xtc"));
    let t = trr(&data("trr_test_only_10_frame_10_atoms.trr"));
    assert_eq!((x.atom_count(), x.frame_count()), (10, 10));
    assert_eq!((t.atom_count(), t.frame_count()), (10, 10));
    assert!(t.warnings().is_empty(), "{:?}", t.warnings());
    for i in 0..10 {
        let (a, b) = (frame(&x, i), frame(&t, i));
        // XTC precision 1000 per nm: 0.005 Å of rounding, plus float noise.
        assert!(max_diff(&a.positions, &b.positions) <= 0.006, "frame {i}");
        assert_eq!(a.step, b.step, "frame {i}");
        assert_eq!(a.step, Some(i as i64));
        assert!((a.time.unwrap() - b.time.unwrap()).abs() < 1e-6, "frame {i}");
        match (a.cell, b.cell) {
            (Some(p), Some(q)) => assert!(max_diff(&p, &q) < 1e-4),
            (p, q) => assert_eq!(p, q),
        }
    }
    // The frames differ from each other (the test is not comparing constants).
    assert_ne!(frame(&x, 0).positions, frame(&x, 1).positions);
}

#[test]
fn empty_dcd_is_refused() {
    let e = DcdReader::open(&data("bad/empty.dcd")).unwrap_err().to_string();
    assert!(e.contains("empty") && e.contains("empty.dcd"), "{e}");
    assert!(atomcast::io::open_trajectory(&data("bad/empty.dcd")).is_err());
}

#[test]
fn xtc_round_trip() {
    let dir = temp_dir("xtc");
    let path = dir.path().join("t.xtc");
    let frames = synthetic(500, 6, true);
    let mut w = XtcWriter::create(&path).unwrap();
    for f in &frames {
        w.write_frame(f).unwrap();
    }
    w.finish().unwrap();
    let r = xtc(&path);
    assert_eq!((r.atom_count(), r.frame_count()), (500, 6));
    for (i, f) in frames.iter().enumerate() {
        let g = frame(&r, i);
        assert!(max_diff(&f.positions, &g.positions) <= 0.0051, "frame {i}");
        assert!(max_diff(&f.cell.unwrap(), &g.cell.unwrap()) < 1e-4);
        assert_eq!(g.step, f.step);
        assert_eq!(g.time, f.time);
    }
    // A tiny frame (≤ 9 atoms) is stored uncompressed.
    let small = dir.path().join("s.xtc");
    let frames = synthetic(4, 3, false);
    let mut w = XtcWriter::create(&small).unwrap();
    for f in &frames {
        w.write_frame(f).unwrap();
    }
    w.finish().unwrap();
    let r = xtc(&small);
    assert_eq!((r.atom_count(), r.frame_count()), (4, 3));
    assert!(max_diff(&frames[2].positions, &frame(&r, 2).positions) < 1e-4);
    assert_eq!(frame(&r, 2).cell, None);
}

#[test]
fn xtc_far_coordinates_are_written_as_they_are_or_refused() {
    let dir = temp_dir("xtc-far");
    // one atom far out: the frame's integer range is wider than 2^24, the encoder's large-size case,
    // up to the most an integer holds (2^31 − 3 thousandths of a nm: 2.1e7 Å)
    let mut f = synthetic(12, 1, false).remove(0);
    for far in [5e5f32, -1e6, 2e7] {
        f.positions[3][0] = far;
        let path = dir.path().join("far.xtc");
        let mut w = XtcWriter::create(&path).unwrap();
        w.write_frame(&f).unwrap();
        w.finish().unwrap();
        let g = frame(&xtc(&path), 0);
        // 0.005 Å of rounding, and f32's own spacing out there (2 Å at 2e7)
        assert!((g.positions[3][0] - far).abs() <= 0.005 + far.abs() * 2.0 * f32::EPSILON, "{far}");
        let others = |p: &[[f32; 3]]| [&p[..3], &p[4..]].concat();
        assert!(max_diff(&others(&f.positions), &others(&g.positions)) <= 0.0051, "{far}");
    }
    // beyond an integer, or two atoms further apart than one can span: refused, the frames written
    // before kept
    for (k, far, words) in [(3, 1e8f32, "atom 4's x is 1e8 Å"), (5, -1.5e7, "the atoms' x spans")] {
        let mut g = f.clone();
        g.positions[3][0] = 1.5e7;
        g.positions[k][0] = far;
        let path = dir.path().join("refused.xtc");
        let mut w = XtcWriter::create(&path).unwrap();
        w.write_frame(&synthetic(12, 1, false)[0]).unwrap();
        let e = w.write_frame(&g).unwrap_err().to_string();
        assert!(e.contains(words) && e.contains("TRR or DCD") && e.contains("refused.xtc"), "{e}");
        w.finish().unwrap();
        assert_eq!(xtc(&path).frame_count(), 1);
    }
}

#[test]
fn xtc_steps_are_signed_32_bit_integers_both_ways() {
    let dir = temp_dir("xtc-step");
    let path = dir.path().join("steps.xtc");
    let mut frames = synthetic(20, 3, false);
    for (f, step) in frames.iter_mut().zip([-16_777_216, i64::from(i32::MAX), 0]) {
        f.step = Some(step);
    }
    let mut w = XtcWriter::create(&path).unwrap();
    for f in &frames {
        w.write_frame(f).unwrap();
    }
    let mut past = frames[0].clone();
    past.step = Some(1 << 31);
    let e = w.write_frame(&past).unwrap_err().to_string();
    assert!(e.contains("step 2147483648 does not fit an XTC frame"), "{e}");
    w.finish().unwrap();
    let r = xtc(&path);
    let steps: Vec<Option<i64>> = (0..r.frame_count()).map(|i| frame(&r, i).step).collect();
    assert_eq!(steps, [Some(-16_777_216), Some(i64::from(i32::MAX)), Some(0)]);
}

#[test]
fn trr_round_trip() {
    let dir = temp_dir("trr");
    let path = dir.path().join("t.trr");
    let frames = synthetic(300, 5, true);
    let mut w = TrrWriter::create(&path).unwrap();
    for f in &frames {
        w.write_frame(f).unwrap();
    }
    w.finish().unwrap();
    let r = trr(&path);
    assert_eq!((r.atom_count(), r.frame_count()), (300, 5));
    for (i, f) in frames.iter().enumerate() {
        let g = frame(&r, i);
        assert!(max_diff(&f.positions, &g.positions) <= 1e-4, "frame {i}");
        assert!(max_diff(&f.cell.unwrap(), &g.cell.unwrap()) < 1e-4);
        assert_eq!((g.step, g.time), (f.step, f.time));
    }
}

/// One double-precision TRR frame with box, positions and velocities, written byte by byte.
fn trr_double_frame(out: &mut Vec<u8>, step: i32, time: f64, cell: [[f64; 3]; 3], x: &[[f64; 3]]) {
    let n = x.len() as i32;
    let int = |o: &mut Vec<u8>, v: i32| o.extend_from_slice(&v.to_be_bytes());
    int(out, 1993);
    int(out, 13);
    int(out, 12);
    out.extend_from_slice(b"GMX_trn_file");
    for v in [0, 0, 72, 0, 0, 0, 0, n * 24, n * 24, 0, n, step, 0] {
        int(out, v);
    }
    out.extend_from_slice(&time.to_be_bytes());
    out.extend_from_slice(&0.0f64.to_be_bytes());
    for v in cell.iter().flatten() {
        out.extend_from_slice(&v.to_be_bytes());
    }
    for p in x.iter().flatten() {
        out.extend_from_slice(&p.to_be_bytes());
    }
    for p in x.iter().flatten() {
        out.extend_from_slice(&(-p).to_be_bytes()); // velocities: not positions
    }
}

#[test]
fn double_precision_trr_written_by_hand() {
    let dir = temp_dir("trr-double");
    let path = dir.path().join("d.trr");
    let x0 = [[0.1234567891, 1.5, -2.25], [3.0, 4.125, 5.0625], [0.0, 0.0, 7.75]];
    let x1 = x0.map(|p| p.map(|v| v + 0.5));
    let cell = [[3.0, 0.0, 0.0], [0.0, 4.0, 0.0], [0.5, 0.5, 5.0]];
    let mut bytes = Vec::new();
    trr_double_frame(&mut bytes, 10, 0.02, cell, &x0);
    trr_double_frame(&mut bytes, 20, 0.04, cell, &x1);
    std::fs::write(&path, &bytes).unwrap();
    let r = trr(&path);
    assert_eq!((r.atom_count(), r.frame_count()), (3, 2));
    for (i, x) in [x0, x1].iter().enumerate() {
        let f = frame(&r, i);
        let want: Vec<[f32; 3]> = x.iter().map(|p| p.map(|v| (v * 10.0) as f32)).collect();
        assert!(max_diff(&want, &f.positions) < 1e-5, "frame {i}: {:?}", f.positions);
        assert_eq!(f.step, Some(10 * (i as i64 + 1)));
        assert!((f.time.unwrap() - 0.02 * (i as f64 + 1.0)).abs() < 1e-12);
        assert_eq!(f.cell.unwrap()[2], [5.0, 5.0, 50.0]);
    }
}

#[test]
fn dcd_round_trip_with_and_without_cell() {
    let dir = temp_dir("dcd");
    for with_cell in [false, true] {
        let path = dir.path().join(format!("t{with_cell}.dcd"));
        let frames = synthetic(200, 4, with_cell);
        let mut w = DcdWriter::create(&path, 200, with_cell).unwrap();
        for f in &frames {
            w.write_frame(f).unwrap();
        }
        w.finish().unwrap();
        let r = DcdReader::open(&path).unwrap();
        assert_eq!((r.atom_count(), r.frame_count(), r.has_cell()), (200, 4, with_cell));
        assert!(r.warnings().is_empty(), "{:?}", r.warnings());
        for (i, f) in frames.iter().enumerate() {
            let g = frame(&r, i);
            assert_eq!(g.positions, f.positions, "frame {i}");
            assert_eq!(g.step, f.step);
            assert!((g.time.unwrap() - f.time.unwrap()).abs() < 1e-4, "{:?} {:?}", g.time, f.time);
            match (f.cell, g.cell) {
                // Lengths and angles describe the cell up to a rotation: compare those.
                (Some(a), Some(b)) => {
                    let shape = |c: [[f32; 3]; 3]| {
                        let d = |u: [f32; 3], v: [f32; 3]| u[0] * v[0] + u[1] * v[1] + u[2] * v[2];
                        [d(c[0], c[0]), d(c[1], c[1]), d(c[2], c[2]), d(c[0], c[1]), d(c[0], c[2]), d(c[1], c[2])]
                    };
                    let (sa, sb) = (shape(a), shape(b));
                    for k in 0..6 {
                        assert!((sa[k] - sb[k]).abs() < 1e-3 * sa[k].abs().max(1.0), "{a:?} vs {b:?}");
                    }
                }
                (None, None) => {}
                other => panic!("cell mismatch {other:?}"),
            }
        }
        assert_eq!(frame(&r, 0).cell.is_some(), with_cell);
    }
    // a single frame keeps its time too (as step × DELTA: there is no second frame to space them)
    let path = dir.path().join("one.dcd");
    let one = synthetic(200, 2, true).swap_remove(1);
    let mut w = DcdWriter::create(&path, 200, true).unwrap();
    w.write_frame(&one).unwrap();
    w.finish().unwrap();
    let g = frame(&DcdReader::open(&path).unwrap(), 0);
    assert_eq!(g.step, one.step);
    assert!((g.time.unwrap() - one.time.unwrap()).abs() < 1e-6 * one.time.unwrap(), "{:?} {:?}", g.time, one.time);
    // frames whose steps fall (written backward) have no time a DCD can give: none, not made up
    let path = dir.path().join("backward.dcd");
    let mut w = DcdWriter::create(&path, 200, true).unwrap();
    for f in synthetic(200, 3, true).iter().rev() {
        w.write_frame(f).unwrap();
    }
    w.finish().unwrap();
    let r = DcdReader::open(&path).unwrap();
    assert!((0..3).all(|i| frame(&r, i).time.is_none()), "{:?}", frame(&r, 1).time);
}

/// A DCD frame read for its first atoms only (the unit cell and the start of each of the X, Y
/// and Z records) gives those atoms as the whole frame does, to the bit, with the same cell,
/// step and time: on NAMD's adk_dims.dcd (no cell) and on a DCD written with one. Damage after
/// them (the X record's closing marker) stops only the whole frame, which names its byte.
#[test]
fn dcd_frames_read_for_their_first_atoms_give_the_whole_frames_first_atoms() {
    let bits = |f: &Frame| f.positions.iter().flatten().map(|v| v.to_bits()).collect::<Vec<u32>>();
    let check = |r: &DcdReader, frames: &[usize]| {
        let n = r.atom_count();
        for &i in frames {
            let whole = frame(r, i);
            for k in [0, 1, 2, 7, n / 2, n - 1, n, n + 5] {
                let mut part = Frame::default();
                r.read_frame_atoms(i, k, &mut part).unwrap();
                let want = Frame { positions: whole.positions[..k.min(n)].to_vec(), ..whole.clone() };
                assert_eq!(bits(&part), bits(&want), "frame {i}, {k} atoms");
                assert_eq!((part.cell, part.step, part.time), (whole.cell, whole.step, whole.time), "frame {i}");
            }
        }
    };
    let adk = DcdReader::open(&data("adk_dims.dcd")).unwrap();
    assert_eq!(adk.atom_count(), 3341);
    check(&adk, &[0, 50, 97]);
    let dir = temp_dir("dcd-prefix");
    let path = dir.path().join("cell.dcd");
    let mut w = DcdWriter::create(&path, 200, true).unwrap();
    for f in &synthetic(200, 3, true) {
        w.write_frame(f).unwrap();
    }
    w.finish().unwrap();
    let r = DcdReader::open(&path).unwrap();
    assert!(frame(&r, 1).cell.is_some());
    check(&r, &[0, 1, 2]);
    // the X record's closing marker of frame 0 broken: after the 200 values it frames
    let whole = frame(&r, 0);
    let mut bytes = std::fs::read(&path).unwrap();
    // three frames of a cell record (56 bytes) and three records of 200 floats (8 + 800 bytes)
    let frame_len = 56 + 3 * (8 + 4 * 200);
    let x_end = bytes.len() - 3 * frame_len + 56 + 4 + 4 * 200;
    bytes[x_end..x_end + 4].copy_from_slice(&7i32.to_le_bytes());
    let damaged_path = dir.path().join("damaged.dcd");
    std::fs::write(&damaged_path, &bytes).unwrap();
    let damaged = DcdReader::open(&damaged_path).unwrap();
    let err = damaged.read_frame(0, &mut Frame::default()).unwrap_err().to_string();
    assert!(err.contains(&format!("byte {x_end}")) && err.contains("X record"), "{err}");
    let mut part = Frame::default();
    damaged.read_frame_atoms(0, 150, &mut part).unwrap();
    assert_eq!(part.positions, whole.positions[..150]);
}

/// A TRR frame read for its first atoms only (its header, box, virial and pressure, and those
/// atoms' positions) gives them as the whole frame does, to the bit, with the same cell, step and
/// time: on GROMACS's 10-atom test file and on a 200-atom file written here.
#[test]
fn trr_frames_read_for_their_first_atoms_give_the_whole_frames_first_atoms() {
    let bits = |f: &Frame| f.positions.iter().flatten().map(|v| v.to_bits()).collect::<Vec<u32>>();
    let check = |r: &TrrReader| {
        let n = r.atom_count();
        for i in 0..r.frame_count() {
            let whole = frame(r, i);
            for k in [0, 1, 2, n / 2, n - 1, n, n + 5] {
                let mut part = Frame::default();
                r.read_frame_atoms(i, k, &mut part).unwrap();
                assert_eq!(bits(&part), bits(&whole)[..3 * k.min(n)], "frame {i}, {k} atoms");
                assert_eq!((part.cell, part.step, part.time), (whole.cell, whole.step, whole.time), "frame {i}");
            }
        }
    };
    let gromacs = TrrReader::open_with(&data("trr_test_only_10_frame_10_atoms.trr"), &IndexCache::disabled(), false);
    check(&gromacs.unwrap());
    let dir = temp_dir("trr-prefix");
    let path = dir.path().join("t.trr");
    let mut w = TrrWriter::create(&path).unwrap();
    for f in &synthetic(200, 3, true) {
        w.write_frame(f).unwrap();
    }
    w.finish().unwrap();
    let written = TrrReader::open_with(&path, &IndexCache::disabled(), false).unwrap();
    assert_eq!((written.atom_count(), written.frame_count()), (200, 3));
    check(&written);
    // the file cut, after it was indexed, 150 atoms into the last frame's positions (each frame
    // ends with them: a single-precision frame of 200 atoms holds 2,400 bytes of them): the
    // whole frame is refused, its first 150 atoms are still read
    let whole = frame(&written, 2);
    let len = std::fs::metadata(&path).unwrap().len();
    std::fs::OpenOptions::new().write(true).open(&path).unwrap().set_len(len - 50 * 12).unwrap();
    let err = written.read_frame(2, &mut Frame::default()).unwrap_err().to_string();
    assert!(err.contains("ends inside"), "{err}");
    let mut part = Frame::default();
    written.read_frame_atoms(2, 150, &mut part).unwrap();
    assert_eq!(part.positions, whole.positions[..150]);
}

/// A big-endian CHARMM DCD with a unit cell given as angles in degrees, written by hand.
#[test]
fn big_endian_dcd_written_by_hand() {
    let dir = temp_dir("dcd-be");
    let path = dir.path().join("be.dcd");
    let n = 3usize;
    let frames = [
        [[1.0f32, 2.0, 3.0], [4.0, 5.5, -6.0], [7.25, 8.0, 9.0]],
        [[1.5f32, 2.5, 3.5], [4.5, 6.0, -6.5], [7.75, 8.5, 9.5]],
    ];
    let mut b = Vec::new();
    let int = |b: &mut Vec<u8>, v: i32| b.extend_from_slice(&v.to_be_bytes());
    int(&mut b, 84);
    b.extend_from_slice(b"CORD");
    let mut icntrl = [0i32; 20];
    icntrl[0] = 2; // NSET
    icntrl[1] = 100; // ISTART
    icntrl[2] = 50; // NSAVC
    icntrl[10] = 1; // unit cell
    icntrl[19] = 24; // CHARMM version
    for (k, v) in icntrl.iter().enumerate() {
        if k == 9 {
            b.extend_from_slice(&0.5f32.to_be_bytes()); // DELTA
        } else {
            int(&mut b, *v);
        }
    }
    int(&mut b, 84);
    int(&mut b, 84);
    int(&mut b, 1);
    b.extend_from_slice(&[b'T'; 80]);
    int(&mut b, 84);
    int(&mut b, 4);
    int(&mut b, n as i32);
    int(&mut b, 4);
    for f in &frames {
        int(&mut b, 48);
        for v in [20.0f64, 90.0, 30.0, 90.0, 90.0, 40.0] {
            b.extend_from_slice(&v.to_be_bytes());
        }
        int(&mut b, 48);
        for k in 0..3 {
            int(&mut b, 4 * n as i32);
            for p in f {
                b.extend_from_slice(&p[k].to_be_bytes());
            }
            int(&mut b, 4 * n as i32);
        }
    }
    std::fs::write(&path, &b).unwrap();
    let r = DcdReader::open(&path).unwrap();
    assert_eq!(r.endian(), atomcast::io::binary::Endian::Big);
    assert_eq!((r.atom_count(), r.frame_count()), (3, 2));
    for (i, want) in frames.iter().enumerate() {
        let f = frame(&r, i);
        assert_eq!(f.positions, want.to_vec());
        assert_eq!(f.step, Some(100 + 50 * i as i64));
        assert!((f.time.unwrap() - (100.0 + 50.0 * i as f64) * 0.5 * 0.04888821).abs() < 1e-6);
        assert_eq!(f.cell, Some([[20.0, 0.0, 0.0], [0.0, 30.0, 0.0], [0.0, 0.0, 40.0]]));
    }
}

#[test]
fn parallel_decoding_equals_sequential() {
    let readers: Vec<Box<dyn TrajectoryReader>> = vec![
        Box::new(xtc(&data("adk_oplsaa.xtc"))),
        Box::new(DcdReader::open(&data("adk_dims.dcd")).unwrap()),
        Box::new(trr(&data("trr_test_only_10_frame_10_atoms.trr"))),
    ];
    for r in &readers {
        let sequential: Vec<Frame> = (0..r.frame_count()).map(|i| frame(r.as_ref(), i)).collect();
        // Many threads, frames in scrambled order, each thread reusing its buffers.
        let pool = rayon::ThreadPoolBuilder::new().num_threads(4).build().unwrap();
        let parallel: Vec<Frame> =
            pool.install(|| (0..r.frame_count()).into_par_iter().rev().map(|i| frame(r.as_ref(), i)).collect());
        let parallel: Vec<Frame> = parallel.into_iter().rev().collect();
        assert_eq!(sequential, parallel, "{}", r.path().display());
        assert_ne!(sequential[0], sequential[sequential.len() - 1]);
    }
}

#[test]
fn index_cache_is_used_and_a_corrupt_one_ignored() {
    let dir = temp_dir("cache");
    let cache_dir = dir.path().join("cache");
    let cache = IndexCache::in_dir(&cache_dir);
    let path = dir.path().join("c.xtc");
    std::fs::copy(data("adk_oplsaa.xtc"), &path).unwrap();
    let fresh = XtcReader::open_with(&path, &cache, false).unwrap();
    // one entry (beside the stamp that says when the folder was last pruned)
    let listing = std::fs::read_dir(&cache_dir).unwrap().map(|e| e.unwrap().path());
    let cached_files: Vec<_> = listing.filter(|p| p.extension().is_some_and(|x| x == "idx")).collect();
    assert_eq!(cached_files.len(), 1, "{cached_files:?}");
    let again = XtcReader::open_with(&path, &cache, false).unwrap();
    assert_eq!(again.offsets(), fresh.offsets());
    assert_eq!(frame(&again, 9), frame(&fresh, 9));

    // A cache file whose offsets lie (checksum recomputed would be needed to fool it; here we just
    // scribble) is ignored, and the reader rescans.
    let cache_file = &cached_files[0];
    let mut bytes = std::fs::read(cache_file).unwrap();
    let n = bytes.len();
    for b in &mut bytes[n - 40..n - 8] {
        *b = 0x5a;
    }
    std::fs::write(cache_file, &bytes).unwrap();
    let scribbled = XtcReader::open_with(&path, &cache, false).unwrap();
    assert_eq!(scribbled.offsets(), fresh.offsets());
    std::fs::write(cache_file, b"garbage").unwrap();
    assert_eq!(XtcReader::open_with(&path, &cache, false).unwrap().offsets(), fresh.offsets());

    // A cache folder that cannot be written is not an error.
    let blocked = dir.path().join("not-a-folder");
    std::fs::write(&blocked, b"x").unwrap();
    let r = XtcReader::open_with(&path, &IndexCache::in_dir(&blocked.join("index")), false).unwrap();
    assert_eq!(r.frame_count(), 10);

    // The second open reads the cache, not the file's headers: a quick open, which scans frame 0
    // alone, has all 10 frames.
    let quick = XtcReader::open_with(&path, &cache, true).unwrap();
    assert_eq!((quick.frame_count(), quick.offsets()), (10, fresh.offsets()), "the cached index was used");
    assert_eq!(XtcReader::open_with(&path, &IndexCache::disabled(), true).unwrap().frame_count(), 1);

    // A file written again in place as long as before, its modification time then set back (as
    // `cp -p`, `rsync -a` or `touch -r` do), is another version: its status-change time moved,
    // so the cache misses and the file is scanned (frame 5's magic number scribbled over: a scan
    // stops there, where the stale index would claim 10 frames).
    let mtime = std::fs::metadata(&path).unwrap().modified().unwrap();
    let mut bytes = std::fs::read(&path).unwrap();
    let at = fresh.offsets()[5] as usize;
    bytes[at..at + 4].copy_from_slice(&[0; 4]);
    std::fs::write(&path, &bytes).unwrap();
    std::fs::File::options().write(true).open(&path).unwrap().set_modified(mtime).unwrap();
    assert_eq!(std::fs::metadata(&path).unwrap().modified().unwrap(), mtime);
    let cached = XtcReader::open_with(&path, &cache, false).unwrap();
    assert_eq!(cached.frame_count(), 5, "the stale index was not used");
}

#[test]
fn quick_open_indexes_frame_zero_then_refresh_the_rest() {
    let path = data("adk_oplsaa.xtc");
    let full = xtc(&path);
    let mut quick = XtcReader::open_with(&path, &IndexCache::disabled(), true).unwrap();
    assert_eq!(quick.frame_count(), 1);
    assert!(!quick.index_complete());
    assert_eq!(frame(&quick, 0), frame(&full, 0));
    assert_eq!(quick.refresh().unwrap(), 10);
    assert!(quick.index_complete());
    assert_eq!(quick.offsets(), full.offsets());
    assert_eq!(frame(&quick, 9), frame(&full, 9));

    let mut t =
        TrrReader::open_with(&data("trr_test_only_10_frame_10_atoms.trr"), &IndexCache::disabled(), true).unwrap();
    assert_eq!(t.frame_count(), 1);
    assert_eq!(t.refresh().unwrap(), 10);
}

/// One single-precision TRR record with a box, and positions and velocities as asked.
fn trr_single_record(out: &mut Vec<u8>, step: i32, x: Option<&[[f32; 3]]>, v: Option<&[[f32; 3]]>) {
    let n = x.or(v).map_or(0, |a| a.len()) as i32;
    let int = |o: &mut Vec<u8>, v: i32| o.extend_from_slice(&v.to_be_bytes());
    int(out, 1993);
    int(out, 13);
    int(out, 12);
    out.extend_from_slice(b"GMX_trn_file");
    let (xs, vs) = (x.map_or(0, |_| n * 12), v.map_or(0, |_| n * 12));
    for s in [0, 0, 36, 0, 0, 0, 0, xs, vs, 0, n, step, 0] {
        int(out, s);
    }
    out.extend_from_slice(&(step as f32 * 0.5).to_be_bytes());
    out.extend_from_slice(&0.0f32.to_be_bytes());
    for c in [5.0f32, 0.0, 0.0, 0.0, 5.0, 0.0, 0.0, 0.0, 5.0] {
        out.extend_from_slice(&c.to_be_bytes());
    }
    for p in x.into_iter().chain(v).flatten().flatten() {
        out.extend_from_slice(&p.to_be_bytes());
    }
}

/// GROMACS writes velocities (and forces) every `nstvout` steps, positions every `nstxout`: the
/// records between the frames that carry no positions are passed over with a note, which is no
/// reason for a check to fail, and the same note comes from the cached index.
#[test]
fn a_trr_with_records_of_velocities_only_is_no_damage() {
    let dir = temp_dir("trr-vonly");
    let path = dir.path().join("v.trr");
    let x: Vec<[f32; 3]> = (0..50).map(|i| [i as f32 * 0.1, 0.2, 0.3]).collect();
    let mut bytes = Vec::new();
    let mut ends = Vec::new();
    for step in 0..12 {
        let frame = step % 4 == 0;
        trr_single_record(&mut bytes, step, frame.then_some(&x[..]), Some(&x[..]));
        if frame {
            ends.push(bytes.len());
        }
    }
    assert_eq!(ends.len(), 3);
    std::fs::write(&path, &bytes).unwrap();
    let cache = IndexCache::in_dir(&dir.path().join("cache"));
    for pass in ["scanned", "cached"] {
        let r = TrrReader::open_with(&path, &cache, false).unwrap();
        assert_eq!(r.frame_count(), 3, "{pass}");
        assert!(r.warnings().is_empty(), "{pass}: {:?}", r.warnings());
        assert_eq!(r.notes().len(), 1, "{pass}: {:?}", r.notes());
        assert!(r.notes()[0].starts_with("9 records without positions"), "{pass}: {:?}", r.notes());
        for i in 0..3 {
            let f = frame(&r, i);
            assert_eq!(f.step, Some(4 * i as i64), "{pass}");
            assert!(max_diff(&f.positions, &x.iter().map(|p| p.map(|v| v * 10.0)).collect::<Vec<_>>()) < 1e-5);
        }
    }
    // the file cut inside the last frame: the frames before it, and the records after them, stay
    let mut cut = bytes.clone();
    cut.truncate(ends[2] - 1);
    let cut_path = dir.path().join("cut.trr");
    std::fs::write(&cut_path, &cut).unwrap();
    let r = trr(&cut_path);
    assert_eq!(r.frame_count(), 2);
    assert_eq!(frame(&r, 1).step, Some(4));
}

/// GROMACS writes an XTC of more than 298,261,617 atoms with the magic 2023 and a 64-bit byte
/// count: the adk trajectory rewritten so (every frame's magic, and its count widened) reads as the
/// original, frame for frame, and is told an XTC by its first bytes alone.
#[test]
fn an_xtc_of_the_2023_magic_reads_as_the_same_frames() {
    let original = data("adk_oplsaa.xtc");
    let bytes = std::fs::read(&original).unwrap();
    let r = xtc(&original);
    let mut starts = r.offsets().to_vec();
    starts.push(bytes.len() as u64);
    let mut wide = Vec::with_capacity(bytes.len() + 4 * starts.len());
    for w in starts.windows(2) {
        let f = &bytes[w[0] as usize..w[1] as usize];
        assert_eq!(i32::from_be_bytes(f[..4].try_into().unwrap()), 1995);
        wide.extend_from_slice(&2023i32.to_be_bytes());
        wide.extend_from_slice(&f[4..88]);
        let n = i32::from_be_bytes(f[88..92].try_into().unwrap());
        wide.extend_from_slice(&(n as u64).to_be_bytes());
        wide.extend_from_slice(&f[92..]);
    }
    let dir = temp_dir("xtc-2023");
    for name in ["adk2023.xtc", "adk2023.bin"] {
        let path = dir.path().join(name);
        std::fs::write(&path, &wide).unwrap();
        let new = atomcast::io::open_trajectory(&path).unwrap();
        assert_eq!((new.frame_count(), new.atom_count()), (r.frame_count(), r.atom_count()), "{name}");
        assert!(new.warnings().is_empty(), "{name}: {:?}", new.warnings());
        for i in 0..r.frame_count() {
            let (a, b) = (frame(&r, i), frame(new.as_ref(), i));
            assert_eq!(a.positions, b.positions, "{name} frame {i}");
            assert_eq!((a.cell, a.time, a.step), (b.cell, b.time, b.step), "{name} frame {i}");
        }
    }
}
