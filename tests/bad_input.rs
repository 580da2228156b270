//! Malformed input: every text reader refuses it with an error naming the file and the line, never
//! panics, never allocates what the file cannot hold, and keeps the complete frames before damage.

#![allow(clippy::unwrap_used)] // helpers outside #[test] functions unwrap too

use std::path::{Path, PathBuf};

use atomcast::io::{self, Frame, TrajectoryReader, gro, lammps, pdb, xyz};

fn data(name: &str) -> PathBuf {
    PathBuf::from(concat!(env!("CARGO_MANIFEST_DIR"), "/../shared/data")).join(name)
}

/// A fresh folder under the system temp folder, removed when the guard drops (a panic included).
fn temp_dir(tag: &str) -> tempfile::TempDir {
    tempfile::Builder::new().prefix(&format!("atomcast-bad-input-{tag}-")).tempdir().unwrap()
}

fn write(dir: &Path, name: &str, content: &[u8]) -> PathBuf {
    let p = dir.join(name);
    std::fs::write(&p, content).unwrap();
    p
}

/// Open, read every frame and the topology; the first error met.
fn read_all(path: &Path) -> Result<usize, io::Error> {
    let r = io::open_trajectory(path)?;
    let mut f = Frame::default();
    for i in 0..r.frame_count() {
        r.read_frame(i, &mut f)?;
    }
    io::read_topology(path)?;
    Ok(r.frame_count())
}

#[track_caller]
fn assert_error_at(result: Result<usize, io::Error>, path: &Path, line: u64) {
    let e = result.expect_err("malformed input must be refused");
    let msg = e.to_string();
    assert!(msg.contains(&format!("{}:{line})", path.display())), "expected {}:{line} in: {msg}", path.display());
}

#[test]
fn count_larger_than_the_file_is_refused_before_allocating() {
    let d = temp_dir("count");
    let p = write(d.path(), "huge.xyz", b"4000000000000\ncomment\nH 0 0 0\n");
    assert_error_at(read_all(&p), &p, 1);
    let p = write(d.path(), "huge.gro", b"title\n999999999\n    1SOL     OW    1   0.230   0.628   0.113\n 1 1 1\n");
    assert_error_at(read_all(&p), &p, 2);
    let p = write(
        d.path(),
        "huge.lammpstrj",
        b"ITEM: TIMESTEP\n0\nITEM: NUMBER OF ATOMS\n18446744073709551615\nITEM: ATOMS id x y z\n",
    );
    assert!(read_all(&p).unwrap_err().to_string().contains(&p.display().to_string()));
    let p = write(
        d.path(),
        "huge2.lammpstrj",
        b"ITEM: TIMESTEP\n0\nITEM: NUMBER OF ATOMS\n900000000\nITEM: ATOMS id x y z\n1 0 0 0\n",
    );
    // the count's own line, as GRO's and XYZ's are named
    assert_error_at(read_all(&p), &p, 4);
    // and a later frame's other count: its count line (20), not its `ITEM: TIMESTEP` (17)
    let text = std::fs::read_to_string(data("image_vf.lammpstrj")).unwrap();
    let mut lines: Vec<&str> = text.lines().collect();
    assert_eq!(lines[18], "ITEM: NUMBER OF ATOMS");
    lines[19] = "8";
    let p = write(d.path(), "other.lammpstrj", (lines.join("\n") + "\n").as_bytes());
    let r = io::open_trajectory(&p).unwrap();
    assert_eq!(r.frame_count(), 1);
    let w = r.warnings().join("\n");
    assert!(w.contains(&format!("{}:20)", p.display())), "{w}");
    // a unit style of control bytes is quoted escaped, as every value of a file is
    let p = write(
        d.path(),
        "units.lammpstrj",
        b"ITEM: UNITS\nre\x1b[2Jal\nITEM: TIMESTEP\n0\nITEM: NUMBER OF ATOMS\n1\nITEM: ATOMS id x y z\n1 0 0 0\n",
    );
    let notes = io::open_trajectory(&p).unwrap().notes().join("\n");
    assert!(notes.contains(r#"unit style "re\u{1b}[2Jal""#) && !notes.contains('\x1b'), "{notes}");
    // an XYZ count over lines that cannot be atoms' is refused at its first atom line by the
    // topology too, before an atom is made of each line (it took 17 times the file's size)
    let p = write(d.path(), "junk.xyz", &[&b"100000\nc\n"[..], &b"xxxxx\n".repeat(100_000)].concat());
    let e = xyz::read_topology(&p).unwrap_err().to_string();
    assert!(e.contains(&format!("{}:3)", p.display())) && e.contains("expected at least 4 columns"), "{e}");
}

#[test]
fn letters_where_numbers_belong() {
    let d = temp_dir("letters");
    let p = write(d.path(), "a.xyz", b"2\ncomment\nH 1 2 3\nH 1 two 3\n");
    assert_error_at(read_all(&p), &p, 4);
    let p = write(d.path(), "a.gro", b"t\n    2\n    1SOL     OW    1   0.230   0.628   0.113\n    1SOL    HW1    2   0.137   x.626   0.150\n 1 1 1\n");
    assert_error_at(read_all(&p), &p, 4);
    let p = write(d.path(), "b.gro", b"t\n    1\n    1SOL     OW    1   0.230   0.628   0.113\n 1 one 1\n");
    assert_error_at(read_all(&p), &p, 4);
    let p = write(
        d.path(),
        "a.pdb",
        b"ATOM      1  N   ALA A   1      11.104   abcde  -8.000  1.00  0.00           N\nEND\n",
    );
    assert_error_at(read_all(&p), &p, 1);
    let p = write(d.path(), "a.lammpstrj", b"ITEM: TIMESTEP\n0\nITEM: NUMBER OF ATOMS\n2\nITEM: BOX BOUNDS pp pp pp\n0 1\n0 1\n0 1\nITEM: ATOMS id type x y z\n1 1 0 0 0\n2 1 0 q 0\n");
    assert_error_at(read_all(&p), &p, 11);
    let p = write(d.path(), "b.lammpstrj", b"ITEM: TIMESTEP\n0\nITEM: NUMBER OF ATOMS\n1\nITEM: BOX BOUNDS pp pp pp\n0 1\n0 x\n0 1\nITEM: ATOMS id type x y z\n1 1 0 0 0\n");
    assert_error_at(read_all(&p), &p, 7);
    // two atoms of one id (frames are matched atom by atom through the ids): at its second line
    let p = write(d.path(), "d.lammpstrj", b"ITEM: TIMESTEP\n0\nITEM: NUMBER OF ATOMS\n2\nITEM: BOX BOUNDS pp pp pp\n0 1\n0 1\n0 1\nITEM: ATOMS id type x y z\n7 1 0 0 0\n7 1 1 0 0\n");
    assert_error_at(read_all(&p), &p, 11);
    // a box whose lower bound lies above its upper one (it read as a box of the other way round)
    let p = write(d.path(), "c.lammpstrj", b"ITEM: TIMESTEP\n0\nITEM: NUMBER OF ATOMS\n1\nITEM: BOX BOUNDS pp pp pp\n0 1\n10 -10\n0 1\nITEM: ATOMS id type xs ys zs\n1 1 0.5 0.5 0.5\n");
    assert_error_at(read_all(&p), &p, 7);
    let p = write(d.path(), "c.xyz", b"two\ncomment\nH 1 2 3\n");
    assert_error_at(read_all(&p), &p, 1);
}

#[test]
fn binary_noise_in_a_text_file() {
    let d = temp_dir("noise");
    let mut noise = Vec::new();
    let mut x: u32 = 12345;
    for _ in 0..5000 {
        x = x.wrapping_mul(1_103_515_245).wrapping_add(12345);
        noise.push((x >> 16) as u8);
    }
    for name in ["noise.xyz", "noise.gro", "noise.pdb", "noise.lammpstrj"] {
        let p = write(d.path(), name, &noise);
        let e = read_all(&p).expect_err(name).to_string();
        assert!(e.contains(&p.display().to_string()), "{e}");
    }
    let p =
        write(d.path(), "noise2.xyz", &[b"3\nc\n".as_slice(), &noise[..40], b"\n\xff\xfe 1 2\n\x00\x01\n"].concat());
    assert!(read_all(&p).is_err());
    // Non-ASCII bytes inside fixed columns must not panic.
    let p = write(d.path(), "utf.gro", "t\n    1\n    1SÖL    ÖW€    1   0.230   0.628   0.113\n 1 1 1\n".as_bytes());
    let _ = read_all(&p);
    let p = write(
        d.path(),
        "utf.pdb",
        "ATOM      1  Ñ€  ALA A   1      11.104   5.000  -8.000  1.00  0.00           Ö\nEND\n".as_bytes(),
    );
    let _ = read_all(&p);
}

#[test]
fn empty_files_are_refused() {
    let d = temp_dir("empty");
    for name in ["e.xyz", "e.gro", "e.pdb", "e.lammpstrj"] {
        let p = write(d.path(), name, b"");
        let e = read_all(&p).unwrap_err().to_string();
        assert!(e.contains(&p.display().to_string()) && e.contains("empty"), "{e}");
    }
    let p = write(d.path(), "e.xyz", b"");
    let e = xyz::XyzReader::open(&p).err().unwrap().to_string();
    assert!(e.contains(&p.display().to_string()) && e.contains("empty"), "{e}");
    let e = gro::GroReader::open(&p).err().unwrap().to_string();
    assert!(e.contains("empty"), "{e}");
    let e = io::open_trajectory(&data("bad/empty.dcd")).err().unwrap().to_string();
    assert!(e.contains("empty.dcd"), "{e}");
    // Only blank lines.
    let p = write(d.path(), "blank.xyz", b"\n\n  \n");
    assert!(read_all(&p).is_err());
}

#[test]
fn a_single_frame_cut_short_is_refused_with_its_line() {
    let d = temp_dir("short");
    let p = write(d.path(), "s.xyz", b"3\ncomment\nH 0 0 0\nH 1 1 1\n");
    assert_error_at(read_all(&p), &p, 1);
    let p = write(
        d.path(),
        "s.gro",
        b"t\n    3\n    1SOL     OW    1   0.230   0.628   0.113\n    1SOL    HW1    2   0.137   0.626   0.150\n",
    );
    assert_error_at(read_all(&p), &p, 1);
    let p = write(d.path(), "s.lammpstrj", b"ITEM: TIMESTEP\n0\nITEM: NUMBER OF ATOMS\n3\nITEM: BOX BOUNDS pp pp pp\n0 1\n0 1\n0 1\nITEM: ATOMS id type x y z\n1 1 0 0 0\n");
    // (the rest of the file cannot hold 3 atom lines: the count's line is named)
    assert_error_at(read_all(&p), &p, 4);
    // A line cut in the middle of its coordinates.
    let p = write(
        d.path(),
        "s2.gro",
        b"t\n    2\n    1SOL     OW    1   0.230   0.628   0.113\n    1SOL    HW1    2   0.137   0.6\n 1 1 1\n",
    );
    assert_error_at(read_all(&p), &p, 4);
    let p = write(d.path(), "s.pdb", b"ATOM      1  N   ALA A   1      11.104   5.000  -8.000  1.00  0.00           N\nATOM      2  CA  ALA A   1      11.104   5.0\n");
    assert_error_at(read_all(&p), &p, 2);
}

#[test]
fn nan_and_infinite_coordinates_are_refused() {
    let d = temp_dir("nan");
    let p = write(d.path(), "n.xyz", b"2\ncomment\nH 0 0 0\nH nan 0 0\n");
    assert_error_at(read_all(&p), &p, 4);
    let p = write(d.path(), "i.xyz", b"1\ncomment\nH 0 inf 0\n");
    assert_error_at(read_all(&p), &p, 3);
    let p = write(d.path(), "n.gro", b"t\n    1\n    1SOL     OW    1     NaN   0.628   0.113\n 1 1 1\n");
    assert_error_at(read_all(&p), &p, 3);
    let p = write(
        d.path(),
        "n.pdb",
        b"REMARK x\nATOM      1  N   ALA A   1         nan   5.000  -8.000  1.00  0.00           N\nEND\n",
    );
    assert_error_at(read_all(&p), &p, 2);
    let p = write(d.path(), "n.lammpstrj", b"ITEM: TIMESTEP\n0\nITEM: NUMBER OF ATOMS\n1\nITEM: BOX BOUNDS pp pp pp\n0 1\n0 1\n0 1\nITEM: ATOMS id type x y z\n1 1 0 -inf 0\n");
    assert_error_at(read_all(&p), &p, 10);
    let p = write(d.path(), "n2.xyz", b"1\nLattice=\"1 0 0 0 nan 0 0 0 1\"\nH 0 0 0\n");
    assert_error_at(read_all(&p), &p, 2);
}

/// Cut `path` (a real multi-frame file) inside its last frame, in a copy; the complete frames stay.
fn cut_inside_last_frame(path: &Path, dir: &Path, name: &str, keep_fraction: f64) -> (PathBuf, usize) {
    let full = io::open_trajectory(path).unwrap();
    let frames = full.frame_count();
    let bytes = std::fs::read(path).unwrap();
    // The last frame starts where a reader indexing only the frames before it would stop: find it by
    // cutting at increasing lengths is slow; instead cut a fraction into the last frame's share.
    let frame_len = bytes.len() / frames;
    let cut = bytes.len() - frame_len + (frame_len as f64 * keep_fraction) as usize;
    let p = write(dir, name, &bytes[..cut]);
    (p, frames)
}

/// The line number that follows `path:` in a message.
fn line_in(msg: &str, path: &Path) -> Option<u64> {
    let key = format!("{}:", path.display());
    let at = msg.find(&key)? + key.len();
    msg[at..].chars().take_while(char::is_ascii_digit).collect::<String>().parse().ok()
}

#[test]
fn a_damaged_last_frame_keeps_the_complete_frames() {
    let d = temp_dir("tail");
    for (name, out) in [
        ("2r9r-1b.xyz", "t.xyz"),
        ("nmr_neopetrosiamide.pdb", "t.pdb"),
        ("two_water_gro_multiframe.gro", "t.gro"),
        ("image_vf.lammpstrj", "t.lammpstrj"),
    ] {
        let (p, frames) = cut_inside_last_frame(&data(name), d.path(), out, 0.5);
        let r = io::open_trajectory(&p).unwrap();
        assert_eq!(r.frame_count(), frames - 1, "{name}");
        let w = r.warnings().join("\n");
        assert!(w.contains(&format!("{}:", p.display())), "{name}: warnings {w:?}");
        let line = line_in(&w, &p).unwrap_or(0);
        assert!(line > 1, "{name}: {w}");
        let mut f = Frame::default();
        for i in 0..r.frame_count() {
            r.read_frame(i, &mut f).unwrap();
        }
        assert!(r.read_frame(frames - 1, &mut f).is_err());
    }
    // The damaged line is named: XYZ frame 9 of 2r9r starts at line 9 × 1286 + 1.
    let (p, _) = cut_inside_last_frame(&data("2r9r-1b.xyz"), d.path(), "u.xyz", 0.3);
    let r = xyz::XyzReader::open(&p).unwrap();
    assert!(r.warnings()[0].contains(&format!("{}:{}", p.display(), 9 * 1286 + 1)), "{:?}", r.warnings());
}

#[test]
fn frames_with_a_different_atom_count_end_the_trajectory() {
    let d = temp_dir("count-change");
    let p = write(d.path(), "c.xyz", b"1\na\nH 0 0 0\n1\nb\nH 1 1 1\n2\nc\nH 0 0 0\nH 1 1 1\n");
    let r = xyz::XyzReader::open(&p).unwrap();
    assert_eq!(r.frame_count(), 2);
    assert!(r.warnings()[0].contains(&format!("{}:7", p.display())), "{:?}", r.warnings());
    let said = "frame 2 has 2 atoms where the first has 1 (a trajectory is read as frames of one atom count)";
    assert!(r.warnings()[0].contains(said), "{:?}", r.warnings());
    // a GRO whose second frame lost a water, with a third frame after it
    let gro = std::fs::read_to_string(data("two_water_gro_multiframe.gro")).unwrap();
    let frames: Vec<&str> = gro.lines().collect();
    let (first, second) = frames.split_at(frames.len() / 2);
    let mut short = vec![second[0], "    3"];
    short.extend(&second[2..5]);
    short.push(second[8]);
    let text = [first, &short[..], first].concat().join("\n") + "\n";
    let p = write(d.path(), "c.gro", text.as_bytes());
    let r = gro::GroReader::open(&p).unwrap();
    assert_eq!(r.frame_count(), 1, "{:?}", r.warnings());
    let said = "frame 1 has 3 atoms where the first has 6 (a trajectory is read as frames of one atom count)";
    assert!(
        r.warnings().iter().any(|w| w.contains(said) && w.contains(&format!("{}:", p.display()))),
        "{:?}",
        r.warnings()
    );
}

#[test]
fn the_malformed_gro_files_name_their_line() {
    for name in ["bad/missing_atomname.gro", "bad/empty_atom.gro"] {
        let p = data(name);
        assert_error_at(read_all(&p), &p, 3);
        let e = gro::read_topology(&p).unwrap_err().to_string();
        assert!(e.contains(&format!("{}:3", p.display())), "{e}");
        assert!(io::open_system(None, &p).is_err());
    }
    let e = gro::read_topology(&data("bad/empty_atom.gro")).unwrap_err().to_string();
    assert!(e.contains("blank") || e.contains("too short"), "{e}");
    let e = gro::read_topology(&data("bad/missing_atomname.gro")).unwrap_err().to_string();
    assert!(e.contains("atom name"), "{e}");
}

#[test]
fn out_of_range_frames_are_errors() {
    let r = pdb::PdbReader::open(&data("1hvr.pdb")).unwrap();
    let mut f = Frame::default();
    assert!(r.read_frame(1, &mut f).unwrap_err().to_string().contains("1hvr.pdb"));
    let r = lammps::LammpsDumpReader::open(&data("image_vf.lammpstrj")).unwrap();
    assert!(r.read_frame(usize::MAX, &mut f).is_err());
}

/// A number that is finite in f64 but past the f32 range (`9.73E56`, as one flipped byte of a dump
/// made it; found by tests/fuzz_text.rs) is refused with its line rather than kept as an infinity:
/// a coordinate of a LAMMPS dump or GRO file, a box bound, a GRO box; a PDB `CRYST1` that large
/// gives no cell. The frames before it stay readable.
#[test]
fn numbers_past_the_f32_range_are_refused_with_their_line() {
    let d = temp_dir("f32");
    let dump = |x: &str, bound: &str| {
        format!(
            "ITEM: TIMESTEP\n0\nITEM: NUMBER OF ATOMS\n1\nITEM: BOX BOUNDS pp pp pp\n0 10\n0 {bound}\n0 10\n\
             ITEM: ATOMS id type x y z\n1 1 1 2 3\n\
             ITEM: TIMESTEP\n1\nITEM: NUMBER OF ATOMS\n1\nITEM: BOX BOUNDS pp pp pp\n0 10\n0 10\n0 10\n\
             ITEM: ATOMS id type x y z\n1 1 {x} 2 3\n"
        )
    };
    let p = write(d.path(), "x.lammpstrj", dump("9.73E56", "10").as_bytes());
    let r = io::open_trajectory(&p).unwrap();
    let mut f = Frame::default();
    r.read_frame(0, &mut f).unwrap();
    assert_eq!(f.positions, vec![[1.0, 2.0, 3.0]]);
    let e = r.read_frame(1, &mut f).unwrap_err().to_string();
    assert!(e.contains(&format!("{}:20)", p.display())) && e.contains("32-bit"), "{e}");
    let p = write(d.path(), "box.lammpstrj", dump("1", "1e39").as_bytes());
    let e = io::open_trajectory(&p).and_then(|r| r.read_frame(0, &mut f)).unwrap_err().to_string();
    assert!(e.contains(&format!("{}:5)", p.display())) && e.contains("32-bit"), "{e}");
    let gro = |x: &str, bx: &str| format!("t\n    1\n    1SOL     OW    1{x:>8}   0.628   0.113\n{bx}\n");
    let p = write(d.path(), "x.gro", gro(" 9.7E38", "   3.0   3.0   3.0").as_bytes());
    assert_error_at(read_all(&p), &p, 3);
    let p = write(d.path(), "box.gro", gro("   0.230", "   3.0 9.7E38   3.0").as_bytes());
    assert_error_at(read_all(&p), &p, 4);
    let cryst = b"CRYST1 9.99E99   62.800   83.500  90.00  90.00 120.00 P 61 2 2     12\n";
    assert_eq!(pdb::parse_cryst1(cryst), None);
}

/// `lines` of a file with line `number` (1-based) replaced by `with`.
fn with_line(text: &str, number: usize, with: &str) -> String {
    let mut lines: Vec<&str> = text.lines().collect();
    lines[number - 1] = with;
    lines.join("\n") + "\n"
}

/// A frame whose atom count was lowered is followed by one of its own atom lines where the next
/// frame belongs: that frame is damage too, not a smaller system (frame 0: an error; a later
/// frame: the frames before it kept).
#[test]
fn a_frame_that_holds_more_atoms_than_it_announces_is_damage() {
    let d = temp_dir("more-atoms");
    let xyz = std::fs::read_to_string(data("2r9r-1b.xyz")).unwrap();
    let first = write(d.path(), "first.xyz", with_line(&xyz, 1, "1283").as_bytes());
    // frame 0 is lines 1–1285 as announced; line 1286 is its 1284th atom
    assert_error_at(read_all(&first), &first, 1286);
    // frame 1's count, lowered, differs from frame 0's: the trajectory ends before frame 1
    let second = write(d.path(), "second.xyz", with_line(&xyz, 1287, "1283").as_bytes());
    let r = xyz::XyzReader::open(&second).unwrap();
    assert_eq!(r.frame_count(), 1, "{:?}", r.warnings());
    assert!(r.warnings()[0].contains(&format!("{}:1287", second.display())), "{:?}", r.warnings());

    // frame 3 (lines 3862–5147) loses an atom line: its last "atom" is frame 4's count, and the
    // line where a count belongs is frame 4's comment; frame 3 is damage, frames 0–2 are kept
    let lines: Vec<&str> = xyz.lines().collect();
    assert_eq!(lines[3 * 1286].trim(), "1284");
    let lost: Vec<&str> = lines.iter().enumerate().filter(|&(i, _)| i != 3 * 1286 + 5).map(|(_, l)| *l).collect();
    let lost = write(d.path(), "lost.xyz", (lost.join("\n") + "\n").as_bytes());
    let r = xyz::XyzReader::open(&lost).unwrap();
    assert_eq!(r.frame_count(), 3, "{:?}", r.warnings());
    assert!(r.warnings()[0].contains("frame 3 (from line 3859) lacks an atom line"), "{:?}", r.warnings());
    assert_eq!(read_all(&lost).unwrap(), 3);

    // the same with the frames' comments bare numbers (steps): such a comment reads as a count
    let numbered: Vec<String> = lines
        .iter()
        .enumerate()
        .map(|(i, l)| if i % 1286 == 1 { (i / 1286).to_string() } else { l.to_string() })
        .collect();
    let numbered: Vec<&str> =
        numbered.iter().enumerate().filter(|&(i, _)| i != 3 * 1286 + 5).map(|(_, l)| l.as_str()).collect();
    let numbered = write(d.path(), "numbered.xyz", (numbered.join("\n") + "\n").as_bytes());
    let r = xyz::XyzReader::open(&numbered).unwrap();
    assert_eq!(r.frame_count(), 3, "{:?}", r.warnings());
    assert!(r.warnings()[0].contains("frame 3 (from line 3859) lacks an atom line"), "{:?}", r.warnings());

    let dump = std::fs::read_to_string(data("image_vf.lammpstrj")).unwrap();
    let first = write(d.path(), "first.lammpstrj", with_line(&dump, 4, "6").as_bytes());
    // the atoms of frame 0 from line 10: its 7th is line 16
    assert_error_at(read_all(&first), &first, 16);
    // frame 1 (lines 17–32) without its last three atom lines: it takes the first three lines of
    // frame 2's header for them, and frame 1 is the damage (frame 0 kept)
    let short: Vec<&str> = dump.lines().enumerate().filter(|&(i, _)| !(29..32).contains(&i)).map(|(_, l)| l).collect();
    let short = write(d.path(), "short.lammpstrj", (short.join("\n") + "\n").as_bytes());
    let r = lammps::LammpsDumpReader::open(&short).unwrap();
    assert_eq!(r.frame_count(), 1, "{:?}", r.warnings());
    assert!(r.warnings()[0].contains("frame 1 (from line 17) holds fewer atom lines than the 7"), "{:?}", r.warnings());
}

/// A LAMMPS frame is its atoms in id order, so every frame must list the same ids, each once: an id
/// changed in frame 1 is an error there (not atoms silently matched in another order), a repeated
/// id is named at its second line, and a frame whose `ITEM: ATOMS` line is lost ends the trajectory
/// before it (not the next frame's atoms read as its own).
#[test]
fn lammps_frames_list_the_same_atom_ids_each_once() {
    let d = temp_dir("lammps-ids");
    let dump = std::fs::read_to_string(data("image_vf.lammpstrj")).unwrap();
    let lines: Vec<&str> = dump.lines().collect();
    // frame 1 is lines 17–32, its atoms from line 26 (its header is as long as frame 0's: 9 lines)
    assert!(lines[16].starts_with("ITEM: TIMESTEP") && lines[24].starts_with("ITEM: ATOMS"));
    let (k, line) = lines.iter().enumerate().skip(25).find(|(_, l)| l.starts_with("4 ")).unwrap();
    let changed = write(d.path(), "changed.lammpstrj", with_line(&dump, k + 1, &line.replacen('4', "9", 1)).as_bytes());
    let r = lammps::LammpsDumpReader::open(&changed).unwrap();
    let mut f = Frame::default();
    r.read_frame(0, &mut f).unwrap();
    let e = r.read_frame(1, &mut f).unwrap_err().to_string();
    assert!(e.contains("atom id 9 is not one of frame 0's atoms") && e.contains(&format!(":{})", k + 1)), "{e}");
    r.read_frame(2, &mut f).unwrap();

    // id 4 first at line 10; line 15 given id 4 too
    let twice = write(d.path(), "twice.lammpstrj", with_line(&dump, 15, &lines[14].replacen('5', "4", 1)).as_bytes());
    let e = read_all(&twice).unwrap_err().to_string();
    assert!(e.contains("atom id 4 is given twice"), "{e}");
    assert_error_at(read_all(&twice), &twice, 15);

    let lost = write(d.path(), "lost.lammpstrj", with_line(&dump, 25, "ITEM: ATOMZ id mol type").as_bytes());
    let r = lammps::LammpsDumpReader::open(&lost).unwrap();
    assert_eq!(r.frame_count(), 1, "{:?}", r.warnings());
    assert!(r.warnings()[0].contains("no `ITEM: ATOMS` line"), "{:?}", r.warnings());
}

/// A GRO frame that lost an atom line takes the next line for its box: the index reads each box
/// line, so the damage is found at that frame (not one later, with the frame before it reported
/// whole and then unreadable).
#[test]
fn a_gro_frame_that_lost_an_atom_line_is_damage_at_its_box_line() {
    let d = temp_dir("gro-box");
    let one = std::fs::read_to_string(data("two_water_gro_multiframe.gro")).unwrap();
    let four = format!("{}\n{}\n", one.trim_end(), one.trim_end());
    // frames of 9 lines (title, count, 6 atoms, box): frame 1 is lines 10–18; line 13 goes
    let lines: Vec<&str> = four.lines().enumerate().filter(|&(i, _)| i != 12).map(|(_, l)| l).collect();
    let p = write(d.path(), "lost.gro", (lines.join("\n") + "\n").as_bytes());
    let r = gro::GroReader::open(&p).unwrap();
    assert_eq!(r.frame_count(), 1, "{:?}", r.warnings());
    assert!(r.warnings()[0].contains(&format!("{}:18)", p.display())), "{:?}", r.warnings());
    assert_eq!(read_all(&p).unwrap(), 1);
}

/// A PDB atom record cut inside its z coordinate (columns 47–54) is refused at its line, not read
/// as a shorter number; a file cut inside its first model (no ENDMDL) says it may be cut short.
#[test]
fn a_pdb_cut_inside_a_record_or_a_model_says_so() {
    let d = temp_dir("pdb-cut");
    let pdb = std::fs::read_to_string(data("nmr_neopetrosiamide.pdb")).unwrap();
    let lines: Vec<&str> = pdb.lines().collect();
    let k = lines.iter().position(|l| l.starts_with("ATOM")).unwrap() + 5;
    let cut = write(d.path(), "cut.pdb", with_line(&pdb, k + 1, &lines[k][..52]).as_bytes());
    assert_error_at(read_all(&cut), &cut, k as u64 + 1);
    let model = lines.iter().position(|l| l.starts_with("MODEL")).unwrap();
    let short = write(d.path(), "short.pdb", (lines[..model + 100].join("\n") + "\n").as_bytes());
    let r = pdb::PdbReader::open(&short).unwrap();
    assert_eq!(r.frame_count(), 1);
    let told =
        format!("model 1 has no ENDMDL: the file may be cut short inside it ({}:{})", short.display(), model + 1);
    assert!(r.warnings().iter().any(|w| w.contains(&told)), "{:?}", r.warnings());
    // whole, it says nothing of the kind
    assert!(pdb::PdbReader::open(&data("nmr_neopetrosiamide.pdb")).unwrap().warnings().is_empty());
}

/// A LAMMPS triclinic box whose tilts are wider than its bounds (xy 50 in albite's x bounds of
/// 25 Å) leaves an edge of negative length: refused at its `BOX BOUNDS` line, where the reader took
/// the cell's volume as it came (its sign dropped).
#[test]
fn a_lammps_box_tilted_past_its_bounds_is_refused() {
    let d = temp_dir("lammps-tilt");
    let dump = std::fs::read_to_string(data("albite_triclinic.dump")).unwrap();
    let line = "-6.5875693349397721e+00 1.8337813315377392e+01 5.0e+01";
    let tilted = write(d.path(), "tilted.dump", with_line(&dump, 6, line).as_bytes());
    let e = read_all(&tilted).unwrap_err().to_string();
    assert!(e.contains("wider than the box bounds") && e.contains("x edge"), "{e}");
    assert_error_at(read_all(&tilted), &tilted, 5);
    // the file as it is reads
    assert_eq!(read_all(&data("albite_triclinic.dump")).unwrap(), 1);
}

/// `lines` of `text` but those whose 0-based index `skip` holds, each ended by a newline.
fn without_lines(text: &str, skip: impl Fn(usize) -> bool) -> String {
    text.lines().enumerate().filter(|&(i, _)| !skip(i)).map(|(_, l)| format!("{l}\n")).collect()
}

/// Damage in the middle of a text file (a line lost, with whole frames after it) is not a file cut
/// short, whose last frame a writer may still be finishing: the reader says where damage ended
/// its frames ([`TrajectoryReader::damaged_tail`]), as the binary readers do, so that `export`
/// fails once the frames before it are written and refuses frames counted from the end. A file cut
/// inside its last frame keeps warning of a cut, and exports.
#[test]
fn damage_inside_a_text_file_is_not_a_cut_end() {
    let d = temp_dir("mid-damage");
    let xyz = std::fs::read_to_string(data("2r9r-1b.xyz")).unwrap();
    let gro = std::fs::read_to_string(data("two_water_gro_multiframe.gro")).unwrap();
    let gro = format!("{}\n{}\n", gro.trim_end(), gro.trim_end());
    let pdb = std::fs::read_to_string(data("nmr_neopetrosiamide.pdb")).unwrap();
    let model_2 = pdb.lines().enumerate().filter(|(_, l)| l.starts_with("MODEL")).nth(1).unwrap().0;
    let model_3 = pdb.lines().enumerate().filter(|(_, l)| l.starts_with("MODEL")).nth(2).unwrap().0;
    let end_3 = pdb.lines().enumerate().filter(|(_, l)| l.starts_with("ENDMDL")).nth(2).unwrap().0;
    let dump = std::fs::read_to_string(data("image_vf.lammpstrj")).unwrap();
    // (name, the file with a line lost in frame 1 or 3, the frames kept before it)
    let damaged = [
        ("lost.xyz", without_lines(&xyz, |i| i == 3 * 1286 + 5), 3),
        ("lost.gro", without_lines(&gro, |i| i == 12), 1),
        ("lost.pdb", without_lines(&pdb, |i| i == model_2 + 5), 1),
        ("lost.lammpstrj", without_lines(&dump, |i| (29..32).contains(&i)), 1),
        // a count the rest of the file cannot hold, in frame 2 of 10: no writer still writing it
        ("count.xyz", with_line(&xyz, 2 * 1286 + 1, "99999999"), 2),
        // the last model whole (its ENDMDL the file's last line) but an atom short
        ("last.pdb", without_lines(&pdb, |i| i == model_3 + 5 || i > end_3), 2),
    ];
    let export = |args: &[&str]| {
        std::process::Command::new(env!("CARGO_BIN_EXE_atomcast")).arg("export").args(args).output().unwrap()
    };
    for (name, text, kept) in damaged {
        let p = write(d.path(), name, text.as_bytes());
        let r = io::open_trajectory(&p).unwrap();
        assert_eq!(r.frame_count(), kept, "{name}: {:?}", r.warnings());
        let damage = r.damaged_tail().unwrap_or_else(|| panic!("{name}: no damage told: {:?}", r.warnings()));
        assert!(damage.contains("the file goes on after it: its frames end there"), "{name}: {damage}");
        assert!(damage.contains(&format!("{}:", p.display())), "{name}: names no line: {damage}");
        let out = d.path().join(format!("{name}.xyz"));
        let o = export(&[p.to_str().unwrap(), "-o", out.to_str().unwrap()]);
        let said = String::from_utf8_lossy(&o.stderr);
        assert!(!o.status.success() && said.contains("its frames end there"), "{name}: {said}");
        // the frames before the damage were written, whole
        assert_eq!(io::open_trajectory(&out).unwrap().frame_count(), kept, "{name}: {said}");
        let o = export(&[p.to_str().unwrap(), "-o", out.to_str().unwrap(), "--frames", "-1"]);
        let said = String::from_utf8_lossy(&o.stderr);
        assert!(!o.status.success() && said.contains("counts from the end"), "{name}: {said}");
    }
    // frame sizes say nothing: a long first frame (a comment of 4 kB) before the damage, and a last
    // frame longer than the one before it (its comment too) cut short
    let comment = format!("Properties=species:S:1:pos:R:3 {}", "x".repeat(4000));
    let frames: Vec<String> = (0..4)
        .map(|k| format!("3\n{}\nO 0 0 {k}\nH 1 0 {k}\nH 0 1 {k}\n", if k == 0 { comment.as_str() } else { "c" }))
        .collect();
    let lost = frames.concat().replacen("H 1 0 1\n", "", 1);
    let p = write(d.path(), "long-first.xyz", lost.as_bytes());
    let r = io::open_trajectory(&p).unwrap();
    assert!(r.frame_count() == 1 && r.damaged_tail().is_some(), "{:?}", r.warnings());
    let mut longer = frames[..3].concat() + &frames[3].replacen("\nc\n", &format!("\n{comment}\n"), 1);
    longer.truncate(longer.len() - 12);
    let p = write(d.path(), "long-last.xyz", longer.as_bytes());
    let r = io::open_trajectory(&p).unwrap();
    assert_eq!((r.frame_count(), r.damaged_tail()), (3, None), "{:?}", r.warnings());
    for (name, out) in [
        ("2r9r-1b.xyz", "cut.xyz"),
        ("nmr_neopetrosiamide.pdb", "cut.pdb"),
        ("two_water_gro_multiframe.gro", "cut.gro"),
        ("image_vf.lammpstrj", "cut.lammpstrj"),
    ] {
        let (p, frames) = cut_inside_last_frame(&data(name), d.path(), out, 0.5);
        let r = io::open_trajectory(&p).unwrap();
        assert_eq!((r.frame_count(), r.damaged_tail()), (frames - 1, None), "{name}: {:?}", r.warnings());
        assert!(r.warnings().iter().any(|w| w.contains(io::CUT_OR_BEING_WRITTEN)), "{name}: {:?}", r.warnings());
        let to = d.path().join(format!("{out}.xyz"));
        let o = export(&[p.to_str().unwrap(), "-o", to.to_str().unwrap()]);
        assert!(o.status.success(), "{name}: {}", String::from_utf8_lossy(&o.stderr));
    }
}

/// A LAMMPS atom line with fewer columns than `ITEM: ATOMS` names (cut, or columns lost) is refused
/// at its line, even where the columns atomcast reads (id, type, x y z) are all still there.
#[test]
fn a_lammps_atom_line_short_of_its_columns_is_refused() {
    let d = temp_dir("lammps-columns");
    let dump = std::fs::read_to_string(data("image_vf.lammpstrj")).unwrap();
    let lines: Vec<&str> = dump.lines().collect();
    assert_eq!(lines[8].split_whitespace().count() - 2, 16, "{}", lines[8]);
    let short: String = lines[28].split_whitespace().take(7).collect::<Vec<_>>().join(" ");
    let p = write(d.path(), "short.lammpstrj", with_line(&dump, 29, &short).as_bytes());
    let r = lammps::LammpsDumpReader::open(&p).unwrap();
    let e = r.read_frame(1, &mut Frame::default()).unwrap_err().to_string();
    assert!(e.contains("expected the 16 columns `ITEM: ATOMS` names, found 7"), "{e}");
    assert_error_at(read_all(&p), &p, 29);
}
