//! `atomcast info` and `atomcast export`, run as the binary on real and malformed files: exit codes,
//! `error: … (<path>:<line>)` on stderr, the JSON fields, and export → re-read round trips.

#![allow(clippy::unwrap_used)] // helpers outside #[test] functions unwrap too

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use atomcast::io::{self, Frame};

fn data(name: &str) -> PathBuf {
    PathBuf::from(concat!(env!("CARGO_MANIFEST_DIR"), "/../shared/data")).join(name)
}

/// A fresh folder under the system temp folder, removed when the guard drops (a panic included).
fn temp_dir(tag: &str) -> tempfile::TempDir {
    tempfile::Builder::new().prefix(&format!("atomcast-cli-{tag}-")).tempdir().unwrap()
}

fn atomcast(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_atomcast")).args(args).output().unwrap()
}

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

/// `atomcast export ARGS -o OUT`, which must succeed; the file it wrote.
fn exported(args: &[&str], out: &Path) -> String {
    let o = atomcast(&[&["export"][..], args, &["-o", s(out)]].concat());
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    std::fs::read_to_string(out).unwrap()
}

fn json(args: &[&str]) -> serde_json::Value {
    let out = atomcast(args);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    serde_json::from_slice(&out.stdout).unwrap()
}

#[test]
fn info_text_reports_atoms_frames_and_cell() {
    let out = atomcast(&["info", s(&data("adk_oplsaa.gro"))]);
    assert!(out.status.success());
    let text = String::from_utf8(out.stdout).unwrap();
    assert!(text.contains("47,681"), "{text}");
    assert!(text.contains("GRO"), "{text}");
    assert!(text.contains("80.017"), "{text}");
    assert!(text.contains("60.00°"), "{text}");
}

/// `info --check` reads every frame, as `gmx check` does: a frame in the middle whose coordinate
/// was damaged (which `info` alone, reading frame 0 and the last, does not see) is named with its
/// line, and the exit status is 1; a whole file says every frame was read.
#[test]
fn info_check_reads_every_frame_and_names_those_that_cannot_be_read() {
    let dir = temp_dir("check");
    let one = std::fs::read_to_string(data("two_water_gro_multiframe.gro")).unwrap();
    let three = format!("{}\n{}\n", one.trim_end(), one.trim_end());
    // frames of 9 lines: frame 2's first atom is line 21, its z in columns 37–44
    let mut lines: Vec<String> = three.lines().map(String::from).collect();
    lines[20].replace_range(36..44, "   x.113");
    let damaged = dir.path().join("damaged.gro");
    std::fs::write(&damaged, lines.join("\n") + "\n").unwrap();
    let plain = atomcast(&["info", s(&damaged)]);
    assert!(plain.status.success() && !String::from_utf8_lossy(&plain.stdout).contains("checked"));
    let o = atomcast(&["info", "--check", s(&damaged)]);
    let text = String::from_utf8_lossy(&o.stdout);
    assert_eq!(o.status.code(), Some(1), "{text}");
    assert!(text.contains("checked:   1 of 4 frames cannot be read"), "{text}");
    assert!(
        text.contains(&format!("frame 2: z coordinate is not a number: \"x.113\" ({}:21)", damaged.display())),
        "{text}"
    );
    assert!(String::from_utf8_lossy(&o.stderr).contains("1 of 4 frames cannot be read"));
    // frame 0 the damaged one: the report all the same (it said only "cannot read frame 0"), in
    // text and in JSON, without what frame 0 would have told
    // (an XYZ: a GRO whose frame 0 is damaged is refused when it is opened)
    let xyz = std::fs::read_to_string(data("2r9r-1b.xyz")).unwrap();
    let mut lines: Vec<String> = xyz.lines().map(String::from).collect();
    lines[4] = "H  abc 1.0 2.0".into();
    let first = dir.path().join("first.xyz");
    std::fs::write(&first, lines.join("\n") + "\n").unwrap();
    let o = atomcast(&["info", "--check", s(&first)]);
    let text = String::from_utf8_lossy(&o.stdout);
    assert_eq!(o.status.code(), Some(1), "{text}");
    assert!(
        text.contains("checked:   1 of 10 frames cannot be read") && text.contains("frame 0: x coordinate"),
        "{text}"
    );
    let o = atomcast(&["info", "--check", "--json", s(&first)]);
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!((v["check"]["unreadable"].as_u64(), v["cell"].is_null()), (Some(1), true), "{v}");
    let o = atomcast(&["info", s(&first)]);
    assert!(!o.status.success() && String::from_utf8_lossy(&o.stderr).contains("cannot read frame 0"));
    let o = atomcast(&["info", "--check", s(&data("adk_oplsaa.gro")), s(&data("adk_oplsaa.xtc"))]);
    assert!(o.status.success() && String::from_utf8_lossy(&o.stdout).contains("checked:   every frame read (10)"));
    let v = json(&["info", "--check", "--json", s(&data("adk_oplsaa.gro")), s(&data("adk_oplsaa.xtc"))]);
    assert_eq!((v["check"]["frames"].as_u64(), v["check"]["unreadable"].as_u64()), (Some(10), Some(0)));
    assert!(json(&["info", "--json", s(&data("1hvr.pdb"))])["check"].is_null());
    // frames of another atom count after frame 0 (a selection made again at each frame, written
    // as GRO): the reader keeps frame 0 and warns, and the check fails, though frame 0 reads
    let mut two = one.trim_end().to_string() + "\n";
    two.push_str("t\n    3\n    1SOL     OW    1   0.230   0.628   0.113\n    1SOL    HW1    2   0.137   0.626   0.150\n    1SOL    HW2    3   0.231   0.589   0.021\n   1.86206   1.86206   1.86206\n");
    let varying = dir.path().join("varying.gro");
    std::fs::write(&varying, two).unwrap();
    let o = atomcast(&["info", "--check", s(&varying)]);
    let text = String::from_utf8_lossy(&o.stdout);
    assert_eq!(o.status.code(), Some(1), "{text}");
    assert!(text.contains("checked:   every frame indexed read (2), but the reader warned of the file"), "{text}");
}

#[test]
fn info_json_fields_on_a_pdb() {
    let path = data("1hvr.pdb");
    let v = json(&["info", s(&path), "--json"]);
    assert_eq!(v["atoms"], 1890);
    assert_eq!(v["frames"], 1);
    assert_eq!(v["format"], "PDB");
    assert!(v["warnings"].as_array().unwrap().is_empty());
    // Element counts, read here from columns 77–78.
    let text = std::fs::read_to_string(&path).unwrap();
    let mut want = std::collections::BTreeMap::new();
    for l in text.lines().filter(|l| l.starts_with("ATOM") || l.starts_with("HETATM")) {
        *want.entry(l[76..78].trim().to_string()).or_insert(0u64) += 1;
    }
    let got: std::collections::BTreeMap<String, u64> =
        v["elements"].as_object().unwrap().iter().map(|(k, n)| (k.to_ascii_uppercase(), n.as_u64().unwrap())).collect();
    assert_eq!(got, want);
    let lengths: Vec<f64> = v["cell"]["lengths"].as_array().unwrap().iter().map(|x| x.as_f64().unwrap()).collect();
    let angles: Vec<f64> = v["cell"]["angles"].as_array().unwrap().iter().map(|x| x.as_f64().unwrap()).collect();
    for (g, w) in lengths.iter().chain(&angles).zip([62.8, 62.8, 83.5, 90.0, 90.0, 120.0]) {
        assert!((g - w).abs() < 1e-3, "{lengths:?} {angles:?}");
    }
    // The bounding box of frame 0, against the reader.
    let r = io::open_trajectory(&path).unwrap();
    let mut f = Frame::default();
    r.read_frame(0, &mut f).unwrap();
    let (lo, hi) = f.bounding_box().unwrap();
    for k in 0..3 {
        assert!((v["bbox"]["min"][k].as_f64().unwrap() - f64::from(lo[k])).abs() < 1e-4);
        assert!((v["bbox"]["max"][k].as_f64().unwrap() - f64::from(hi[k])).abs() < 1e-4);
    }
    assert!(v["time"].is_null());
    // the temperature factors' range, columns 61–66 as read here; a GRO file has none
    let betas: Vec<f64> = text
        .lines()
        .filter(|l| l.starts_with("ATOM") || l.starts_with("HETATM"))
        .map(|l| l[60..66].trim().parse().unwrap())
        .collect();
    let (lo, hi) = betas.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(l, h), &b| (l.min(b), h.max(b)));
    let range: Vec<f64> = v["beta"].as_array().unwrap().iter().map(|x| x.as_f64().unwrap()).collect();
    assert!((range[0] - lo).abs() < 1e-4 && (range[1] - hi).abs() < 1e-4, "{range:?} against {lo} – {hi}");
    assert!(json(&["info", s(&data("adk_oplsaa.gro")), "--json"])["beta"].is_null());
}

#[test]
fn info_gives_where_a_lammps_cell_starts() {
    let path = data("albite_triclinic.dump");
    let v = json(&["info", "--json", s(&path)]);
    // LAMMPS docs (Howto triclinic): `xlo_bound = xlo + min(0, xy, xz, xy + xz)`, `ylo_bound = ylo + min(0, yz)`
    let text = std::fs::read_to_string(&path).unwrap();
    let rows: Vec<Vec<f64>> = text
        .lines()
        .skip_while(|l| !l.starts_with("ITEM: BOX BOUNDS"))
        .skip(1)
        .take(3)
        .map(|l| l.split_whitespace().map(|t| t.parse().unwrap()).collect())
        .collect();
    let (xy, xz, yz) = (rows[0][2], rows[1][2], rows[2][2]);
    let want = [rows[0][0] - 0f64.min(xy).min(xz).min(xy + xz), rows[1][0] - 0f64.min(yz), rows[2][0]];
    for (k, w) in want.iter().enumerate() {
        let got = v["cell"]["origin"][k].as_f64().unwrap();
        assert!((got - w).abs() < 1e-4, "origin {k}: {got} against {w}");
    }
    let out = atomcast(&["info", s(&path)]);
    let text = String::from_utf8(out.stdout).unwrap();
    assert!(text.contains(&format!("from ({:.3}, ", want[0])), "{text}");
    // a cell at the origin says so in the JSON, and nothing more in the text
    let pdb = json(&["info", "--json", s(&data("1hvr.pdb"))]);
    assert_eq!(pdb["cell"]["origin"], serde_json::json!([0.0, 0.0, 0.0]));
    let out = atomcast(&["info", s(&data("1hvr.pdb"))]);
    assert!(!String::from_utf8(out.stdout).unwrap().contains("from ("));
}

#[test]
fn info_json_time_range_and_topology_plus_trajectory() {
    let d = temp_dir("time");
    let gro = d.path().join("t.gro");
    let one = "    1SOL     OW    1   0.230   0.628   0.113\n    1SOL    HW1    2   0.137   0.626   0.150\n";
    std::fs::write(
        &gro,
        format!("w t= 1.5\n    2\n{one} 1 1 1\nw t= 2.5 step= 10\n    2\n{one} 1 1 1\nw t= 4\n    2\n{one} 1 1 1\n"),
    )
    .unwrap();
    let v = json(&["info", "--json", s(&gro)]);
    assert_eq!(v["frames"], 3);
    assert_eq!(v["time"]["first"], 1.5);
    assert_eq!(v["time"]["last"], 4.0);
    assert_eq!(v["elements"]["O"], 1);
    assert_eq!(v["elements"]["H"], 1);
    // Topology then trajectory, and --top.
    let xyz = data("2r9r-1b.xyz");
    let v = json(&["info", "--json", s(&xyz), s(&xyz)]);
    assert_eq!((v["atoms"].as_u64(), v["frames"].as_u64()), (Some(1284), Some(10)));
    let v = json(&["info", "--json", "--top", s(&xyz), s(&xyz)]);
    assert_eq!(v["frames"], 10);
    let out = atomcast(&["info", "--top", s(&xyz), s(&xyz), s(&xyz)]);
    assert!(!out.status.success());
    // Atom counts that differ are refused.
    let out = atomcast(&["info", s(&gro), s(&xyz)]);
    assert_eq!(out.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&out.stderr).contains("atom counts differ"));
}

#[test]
fn info_on_malformed_files_exits_1_naming_file_and_line() {
    for name in ["bad/missing_atomname.gro", "bad/empty_atom.gro"] {
        let p = data(name);
        let out = atomcast(&["info", s(&p)]);
        assert_eq!(out.status.code(), Some(1), "{name}");
        let err = String::from_utf8(out.stderr).unwrap();
        assert!(err.starts_with("error: "), "{err}");
        assert!(err.trim_end().ends_with(&format!("({}:3)", p.display())), "{err}");
    }
    let d = temp_dir("bad");
    let p = d.path().join("nan.xyz");
    std::fs::write(&p, "2\nc\nH 0 0 0\nH 0 NaN 0\n").unwrap();
    let out = atomcast(&["info", "--json", s(&p)]);
    assert_eq!(out.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&out.stderr).contains(&format!("{}:4)", p.display())));
    let out = atomcast(&["info", s(&d.path().join("does-not-exist.xyz"))]);
    assert_eq!(out.status.code(), Some(1));
    // the file and the system's reason, each once, on one line
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("does-not-exist.xyz"), "{err}");
    assert_eq!(err.matches("os error").count(), 1, "{err}");
    assert_eq!(err.trim_end().lines().count(), 1, "{err}");
}

#[test]
fn info_reports_a_damaged_tail_as_a_warning() {
    let d = temp_dir("tail");
    let p = d.path().join("cut.xyz");
    let bytes = std::fs::read(data("2r9r-1b.xyz")).unwrap();
    std::fs::write(&p, &bytes[..bytes.len() - 1000]).unwrap();
    let v = json(&["info", "--json", s(&p)]);
    assert_eq!(v["frames"], 9);
    let w = v["warnings"].as_array().unwrap();
    assert_eq!(w.len(), 1);
    assert!(w[0].as_str().unwrap().contains(&format!("{}:{}", p.display(), 9 * 1286 + 1)), "{w:?}");
}

#[test]
fn export_selected_frames_round_trip() {
    let d = temp_dir("export");
    let src = data("nmr_neopetrosiamide.pdb");
    let out_path = d.path().join("nmr.xyz");
    let out = atomcast(&["export", s(&src), "--frames", "2:10:3", "-o", s(&out_path)]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let original = io::open_system(None, &src).unwrap();
    let back = io::open_system(None, &out_path).unwrap();
    assert_eq!(back.trajectory.frame_count(), 3);
    assert_eq!(back.trajectory.atom_count(), 392);
    let elements = |t: &io::Topology| t.atoms.iter().map(|a| a.element).collect::<Vec<_>>();
    assert_eq!(elements(&back.topology), elements(&original.topology));
    for (k, i) in [2usize, 5, 8].into_iter().enumerate() {
        let (mut a, mut b) = (Frame::default(), Frame::default());
        original.trajectory.read_frame(i, &mut a).unwrap();
        back.trajectory.read_frame(k, &mut b).unwrap();
        for (p, q) in a.positions.iter().zip(&b.positions) {
            for c in 0..3 {
                assert!((p[c] - q[c]).abs() < 1e-4, "frame {i}: {p:?} vs {q:?}");
            }
        }
    }
}

#[test]
fn export_keeps_the_cell_and_can_write_gro() {
    let d = temp_dir("export-cell");
    let src = data("adk_oplsaa.gro");
    let xyz = d.path().join("adk.xyz");
    assert!(atomcast(&["export", s(&src), "-o", s(&xyz)]).status.success());
    let (a, b) = (io::open_trajectory(&src).unwrap(), io::open_trajectory(&xyz).unwrap());
    let (mut fa, mut fb) = (Frame::default(), Frame::default());
    a.read_frame(0, &mut fa).unwrap();
    b.read_frame(0, &mut fb).unwrap();
    assert_eq!(fa.cell, fb.cell);
    assert!(fa.positions.iter().zip(&fb.positions).all(|(p, q)| (0..3).all(|c| (p[c] - q[c]).abs() < 1e-4)));
    let gro = d.path().join("back.gro");
    assert!(atomcast(&["export", s(&xyz), "-o", s(&gro)]).status.success());
    let g = io::open_trajectory(&gro).unwrap();
    let mut fg = Frame::default();
    g.read_frame(0, &mut fg).unwrap();
    assert!(fa.positions.iter().zip(&fg.positions).all(|(p, q)| (0..3).all(|c| (p[c] - q[c]).abs() < 5.01e-3)));
    // an XTC's times and steps go into the titles, as GROMACS writes them, and are read back
    let (xtc, frames) = (data("adk_oplsaa.xtc"), d.path().join("frames.gro"));
    let o = atomcast(&["export", s(&src), s(&xtc), "--frames", "2:4", "-o", s(&frames)]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let (x, g) = (io::open_trajectory(&xtc).unwrap(), io::open_trajectory(&frames).unwrap());
    for k in 0..2 {
        x.read_frame(k + 2, &mut fa).unwrap();
        g.read_frame(k, &mut fg).unwrap();
        assert!(fa.step.is_some() && fa.time.is_some());
        // (an XTC's time is an f32, written as its shortest decimal)
        let narrow = |t: Option<f64>| t.map(|t| t as f32);
        assert_eq!((fg.step, narrow(fg.time)), (fa.step, narrow(fa.time)), "frame {k}");
    }
    // and into an extended XYZ's comments, as `Time=` and `step=`
    let frames = d.path().join("frames.xyz");
    let o = atomcast(&["export", s(&src), s(&xtc), "--frames", "2:4", "-o", s(&frames)]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let xyz = io::open_trajectory(&frames).unwrap();
    for k in 0..2 {
        x.read_frame(k + 2, &mut fa).unwrap();
        xyz.read_frame(k, &mut fb).unwrap();
        let narrow = |t: Option<f64>| t.map(|t| t as f32);
        assert_eq!((fb.step, narrow(fb.time)), (fa.step, narrow(fa.time)), "xyz frame {k}");
    }
    // Nothing selected, and a malformed input: exit 1.
    let out = atomcast(&["export", s(&src), "--frames", "5:", "-o", s(&d.path().join("none.xyz"))]);
    assert_eq!(out.status.code(), Some(1));
    let bad = data("bad/empty_atom.gro");
    let out = atomcast(&["export", s(&bad), "-o", s(&d.path().join("bad.xyz"))]);
    assert_eq!(out.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&out.stderr).contains(&format!("({}:3)", bad.display())));
}

/// `export --select "not water"` writes the atoms of the GRO file whose residue name (columns 6–10)
/// is not SOL, as the file gives them, in order: the test reads those lines itself and compares
/// the written file's lines field by field (the atom number, columns 16–20, is renumbered).
/// `within 6 of serial 1` writes the atoms the test finds within 6 Å of the first one.
#[test]
fn export_writes_the_selected_atoms_as_the_file_gives_them() {
    let dir = temp_dir("export-select");
    let out = dir.path().join("dry.gro");
    let gro = data("adk_oplsaa.gro");
    let o = atomcast(&["export", s(&gro), "--select", "not water", "-o", s(&out)]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let atom_lines = |text: &str| -> Vec<String> {
        let n: usize = text.lines().nth(1).unwrap().trim().parse().unwrap();
        text.lines().skip(2).take(n).map(str::to_string).collect()
    };
    let source = std::fs::read_to_string(&gro).unwrap();
    let dry: Vec<String> = atom_lines(&source).into_iter().filter(|l| l[5..10].trim() != "SOL").collect();
    assert!((3000..47_681).contains(&dry.len()), "the protein and its ions: {}", dry.len());
    let written = atom_lines(&std::fs::read_to_string(&out).unwrap());
    assert_eq!(written.len(), dry.len());
    for (w, d) in written.iter().zip(&dry) {
        // residue number and name, atom name; then the positions, as numbers
        assert_eq!(&w[..15], &d[..15]);
        let xyz = |l: &str| -> Vec<f64> { l[20..44].split_whitespace().map(|v| v.parse().unwrap()).collect() };
        assert_eq!(xyz(w), xyz(d), "{w} against {d}");
    }
    // `within` at the frame exported: the atoms within 6 Å of atom 1, by the file's own numbers
    let near = dir.path().join("near.gro");
    let o = atomcast(&["export", s(&gro), "--select", "within 6 of serial 1", "-o", s(&near)]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let nm = |l: &str| -> Vec<f64> { l[20..44].split_whitespace().map(|v| v.parse::<f64>().unwrap() * 10.0).collect() };
    let all = atom_lines(&source);
    let first = nm(&all[0]);
    let want: Vec<&String> = all
        .iter()
        .filter(|l| nm(l).iter().zip(&first).map(|(a, b)| (a - b).powi(2)).sum::<f64>().sqrt() <= 6.0)
        .collect();
    let got = atom_lines(&std::fs::read_to_string(&near).unwrap());
    assert!(want.len() > 10, "{}", want.len());
    assert_eq!(got.len(), want.len());
    for (g, w) in got.iter().zip(want) {
        assert_eq!(&g[..15], &w[..15]);
    }
    let e = atomcast(&["export", s(&gro), "--select", "resname", "-o", s(&dir.path().join("x.xyz"))]);
    assert!(!e.status.success());
    assert!(String::from_utf8_lossy(&e.stderr).contains("`resname` needs at least one value"));
}

/// `export --select "water and within 3 of resid 1 to 3" --update-selection` writes, at each of
/// four frames, the waters the test finds within 3 Å of the first three residues at that frame's
/// positions (read by the XTC reader; the residues and names from the GRO's own columns). The shell
/// changes from frame to frame; without `--update-selection` every frame keeps frame 0's atoms.
#[test]
fn export_update_selection_makes_a_within_selection_again_at_each_frame() {
    let dir = temp_dir("export-update");
    let (gro, xtc) = (data("adk_oplsaa.gro"), data("adk_oplsaa.xtc"));
    let text = "water and within 3 of resid 1 to 3";
    // each frame's atom lines: residue number and name, atom name (columns 1–15)
    let frames_of = |extra: &[&str], name: &str| -> Vec<Vec<String>> {
        let args = [s(&gro), s(&xtc), "--frames", "0:4", "--select", text];
        let written = exported(&[&args[..], extra].concat(), &dir.path().join(name));
        let mut lines = written.lines();
        let mut frames = Vec::new();
        while lines.next().is_some() {
            let n: usize = lines.next().unwrap().trim().parse().unwrap();
            frames.push(lines.by_ref().take(n).map(|l| l[..15].to_string()).collect());
            lines.next(); // the box
        }
        frames
    };
    let updated = frames_of(&["--update-selection"], "shell.gro");
    let fixed = frames_of(&[], "fixed.gro");
    // the reference: the GRO's columns name the atoms, the XTC reader gives each frame's positions
    let source = std::fs::read_to_string(&gro).unwrap();
    let n: usize = source.lines().nth(1).unwrap().trim().parse().unwrap();
    let lines: Vec<&str> = source.lines().skip(2).take(n).collect();
    let water: Vec<bool> = lines.iter().map(|l| l[5..10].trim() == "SOL").collect();
    let first_residues: Vec<bool> =
        lines.iter().map(|l| (1..=3).contains(&l[..5].trim().parse::<i64>().unwrap())).collect();
    let reader = io::open_trajectory(&xtc).unwrap();
    let mut frame = Frame::default();
    let mut sets = Vec::new();
    for (k, got) in updated.iter().enumerate() {
        reader.read_frame(k, &mut frame).unwrap();
        let p = |i: usize| glam::Vec3::from_array(frame.positions[i]).as_dvec3();
        let centres: Vec<usize> = (0..n).filter(|&i| first_residues[i]).collect();
        let want: Vec<String> = (0..n)
            .filter(|&i| water[i] && centres.iter().any(|&j| p(i).distance(p(j)) <= 3.0))
            .map(|i| lines[i][..15].to_string())
            .collect();
        assert!(!want.is_empty(), "frame {k}: some water touches the first residues");
        assert_eq!(got, &want, "frame {k}");
        sets.push(want);
    }
    assert!(sets.windows(2).any(|w| w[0] != w[1]), "the shell changes between the frames");
    assert_eq!(fixed.len(), 4);
    assert!(fixed.iter().all(|f| f == &sets[0]), "made once, at frame 0");
    // it needs a selection to update
    let o = atomcast(&["export", s(&gro), "--update-selection", "-o", s(&dir.path().join("x.gro"))]);
    assert!(!o.status.success());
    assert!(String::from_utf8_lossy(&o.stderr).contains("--select"), "{}", String::from_utf8_lossy(&o.stderr));
}

/// `export --whole` makes the molecules whole across the cell, as `gmx trjconv -pbc whole` does: in
/// adk_oplsaa's frames the protein crosses the rhombic dodecahedron's faces. As the file gives them,
/// some protein atom lies more than 30 Å from the atom before it (a jump through the cell); made
/// whole, none lies more than 12 Å from it. The waters, which GROMACS wrote whole, stay whole (each
/// a molecule of its own: every hydrogen within 1.1 Å of its oxygen). The distances are the test's
/// own, from the text.
#[test]
fn export_whole_joins_the_molecules_that_cross_the_cell() {
    let dir = temp_dir("export-whole");
    let (gro, xtc) = (data("adk_oplsaa.gro"), data("adk_oplsaa.xtc"));
    let nm = |l: &str| -> [f64; 3] {
        let v: Vec<f64> = l[20..44].split_whitespace().map(|v| v.parse::<f64>().unwrap() * 10.0).collect();
        [v[0], v[1], v[2]]
    };
    let d = |a: [f64; 3], b: [f64; 3]| ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2) + (a[2] - b[2]).powi(2)).sqrt();
    // each frame's atom lines of a GRO file written with `extra`
    let frames_of = |extra: &[&str], name: &str| -> Vec<Vec<String>> {
        let text = exported(&[&[s(&gro), s(&xtc), "--frames", "0:10:3"][..], extra].concat(), &dir.path().join(name));
        let lines: Vec<&str> = text.lines().collect();
        let mut frames = Vec::new();
        let mut at = 0;
        while at + 1 < lines.len() {
            let n: usize = lines[at + 1].trim().parse().unwrap();
            frames.push(lines[at + 2..at + 2 + n].iter().map(|l| l.to_string()).collect());
            at += n + 3;
        }
        frames
    };
    let longest_step = |atoms: &[String]| atoms.windows(2).map(|w| d(nm(&w[0]), nm(&w[1]))).fold(0.0, f64::max);
    let wrapped = frames_of(&["--select", "protein"], "wrapped.gro");
    let whole = frames_of(&["--select", "protein", "--whole"], "whole.gro");
    assert_eq!((wrapped.len(), whole.len()), (4, 4));
    assert!(wrapped.iter().any(|f| longest_step(f) > 30.0), "the protein crosses the cell as written");
    for (k, f) in whole.iter().enumerate() {
        assert!(longest_step(f) < 12.0, "frame {k}: a step of {:.1} Å", longest_step(f));
    }
    for (k, f) in frames_of(&["--select", "water", "--whole"], "water.gro").iter().enumerate() {
        for (i, line) in f.iter().enumerate() {
            if line[10..15].trim() == "OW" {
                for h in &f[i + 1..i + 3] {
                    assert!(d(nm(line), nm(h)) < 1.1, "frame {k}: {line} / {h}");
                }
            }
        }
    }
}

/// `--whole` over atoms that name no molecules (a bare XTC: every atom one of its own) makes
/// nothing whole, and says so, as it says so of a frame without a cell (it wrote the file as
/// given without a word); with the topology it does not.
#[test]
fn whole_without_molecules_says_so() {
    let dir = temp_dir("whole-bare");
    let (gro, xtc) = (data("adk_oplsaa.gro"), data("adk_oplsaa.xtc"));
    let out = dir.path().join("w.xtc");
    let said = |args: &[&str]| {
        let o = atomcast(&[&["export"], args, &["--whole", "--frames", "0", "-o", s(&out)]].concat());
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        String::from_utf8_lossy(&o.stderr).into_owned()
    };
    let bare = said(&[s(&xtc)]);
    assert!(
        bare.contains("--whole: ") && bare.contains("names no molecules") && bare.contains("adk_oplsaa.xtc"),
        "{bare}"
    );
    let named = said(&[s(&gro), s(&xtc)]);
    assert!(!named.contains("names no molecules"), "{named}");
}

/// `--center protein` on adk's rhombic dodecahedron, much as `gmx trjconv -pbc mol -center -ur compact`:
/// at each frame written the protein's centre is the middle of the cell, and every molecule (the
/// protein, each water, each ion: a residue here) lies at its periodic image nearest it, whole.
/// Checked with the test's own arithmetic on the GRO that export wrote (nm, 3 decimals): no image
/// of a molecule's centre by −1 … 1 cell vectors lies nearer the middle, and each molecule moved
/// from where the XTC has it by whole cell vectors plus the one shift of the protein's centre.
#[test]
fn export_center_puts_each_molecule_nearest_the_protein() {
    let dir = temp_dir("export-center");
    let (gro, xtc) = (data("adk_oplsaa.gro"), data("adk_oplsaa.xtc"));
    let out = dir.path().join("centred.gro");
    let o = atomcast(&["export", s(&gro), s(&xtc), "--frames", "0:10:9", "--center", "protein", "-o", s(&out)]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let text = std::fs::read_to_string(&out).unwrap();
    let lines: Vec<&str> = text.lines().collect();
    let n: usize = lines[1].trim().parse().unwrap();
    let reader = atomcast::io::open_trajectory(&xtc).unwrap();
    let v3 = |a: [f64; 3]| glam::DVec3::from_array(a);
    for (k, frame_index) in [0usize, 9].into_iter().enumerate() {
        let block = &lines[k * (n + 3)..(k + 1) * (n + 3)];
        let atoms = &block[2..2 + n];
        let position = |l: &str| {
            let v: Vec<f64> = l[20..44].split_whitespace().map(|v| v.parse::<f64>().unwrap() * 10.0).collect();
            v3([v[0], v[1], v[2]])
        };
        let b: Vec<f64> = block[n + 2].split_whitespace().map(|v| v.parse::<f64>().unwrap() * 10.0).collect();
        // GROMACS order: v1(x) v2(y) v3(z) v1(y) v1(z) v2(x) v2(z) v3(x) v3(y)
        let cell = glam::DMat3::from_cols(v3([b[0], b[3], b[4]]), v3([b[5], b[1], b[6]]), v3([b[7], b[8], b[2]]));
        let middle = cell * glam::DVec3::splat(0.5);
        let mut original = atomcast::io::Frame::default();
        reader.read_frame(frame_index, &mut original).unwrap();
        // molecules: the protein (the first 3,341 atoms), then one per residue
        let mut molecules: Vec<std::ops::Range<usize>> = Vec::new();
        molecules.push(0..3341);
        let mut start = 3341;
        for i in 3342..=n {
            if i == n || atoms[i][..10] != atoms[start][..10] {
                molecules.push(start..i);
                start = i;
            }
        }
        assert_eq!(molecules.len(), 1 + 11_084 + 4, "the protein, 11,084 four-site waters, 4 ions");
        let mean = |r: &std::ops::Range<usize>, at: &dyn Fn(usize) -> glam::DVec3| {
            r.clone().map(at).fold(glam::DVec3::ZERO, |s, p| s + p) / r.len() as f64
        };
        let written = |i: usize| position(atoms[i]);
        let read = |i: usize| v3(original.positions[i].map(f64::from));
        let protein = mean(&molecules[0], &written);
        assert!(
            (protein - middle).length() < 0.02,
            "frame {frame_index}: the protein's centre {protein} against {middle}"
        );
        // the shift that brought the protein's centre (made whole) to the middle
        let mut shift = None;
        for r in &molecules {
            let c = mean(r, &written) - middle;
            for x in -1..=1 {
                for y in -1..=1 {
                    for z in -1..=1 {
                        let image = c - cell * glam::DVec3::new(f64::from(x), f64::from(y), f64::from(z));
                        assert!(
                            c.length() <= image.length() + 0.02,
                            "frame {frame_index}: {:?} has a nearer image",
                            atoms[r.start]
                        );
                    }
                }
            }
            // every atom moved by the same whole cell vectors plus the protein's shift
            let moved = |i: usize| written(i) - read(i);
            let s = *shift.get_or_insert_with(|| {
                let m = moved(r.start);
                m - cell * (cell.inverse() * m).round()
            });
            for i in r.clone() {
                let lattice = cell.inverse() * (moved(i) - s);
                assert!(
                    (lattice - lattice.round()).abs().max_element() < 0.002,
                    "frame {frame_index}, atom {i}: {lattice}"
                );
            }
        }
    }
}

/// `--fit backbone` moves each frame rigidly so that adk's backbone (857 atoms, as the test finds
/// them in the GRO file) lies as close as it can to where it lay at the first frame written: frame
/// 0 is unchanged; every later frame keeps every distance between its atoms, puts the backbone's
/// centroid where frame 0 has it, and has a backbone RMSD to frame 0 that no small turn of it
/// lowers and that is far below the unfitted one (4.6–7.6 Å against 1.6–2.0 Å here, the protein
/// having diffused and turned in its water). A fit on no atom is refused.
#[test]
fn export_fit_superposes_each_frame_on_the_first() {
    let dir = temp_dir("export-fit");
    let (gro, xtc) = (data("adk_oplsaa.gro"), data("adk_oplsaa.xtc"));
    let frames_of = |extra: &[&str], name: &str| -> Vec<Vec<[f64; 3]>> {
        let args = [s(&gro), s(&xtc), "--select", "protein", "--whole", "--frames", "0:10:3"];
        let text = exported(&[&args[..], extra].concat(), &dir.path().join(name));
        let lines: Vec<&str> = text.lines().collect();
        let mut frames = Vec::new();
        let mut at = 0;
        while at < lines.len() {
            let n: usize = lines[at].trim().parse().unwrap();
            let xyz = |l: &&str| -> [f64; 3] {
                let v: Vec<f64> = l.split_whitespace().skip(1).map(|v| v.parse().unwrap()).collect();
                [v[0], v[1], v[2]]
            };
            frames.push(lines[at + 2..at + 2 + n].iter().map(xyz).collect());
            at += n + 2;
        }
        frames
    };
    let raw = frames_of(&[], "raw.xyz");
    let fitted = frames_of(&["--fit", "backbone"], "fitted.xyz");
    assert_eq!((raw.len(), fitted.len()), (4, 4));
    let gro_text = std::fs::read_to_string(&gro).unwrap();
    let backbone: Vec<usize> = gro_text
        .lines()
        .skip(2)
        .take(raw[0].len())
        .enumerate()
        // the last residue's carbonyl is O1 and O2 (OPLS's C terminus), backbone as VMD's OT1 and OXT
        .filter(|(_, l)| ["N", "CA", "C", "O", "O1", "O2"].contains(&l[10..15].trim()))
        .map(|(i, _)| i)
        .collect();
    assert_eq!(backbone.len(), 857);
    let d = |a: [f64; 3], b: [f64; 3]| ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2) + (a[2] - b[2]).powi(2)).sqrt();
    let centroid = |f: &[[f64; 3]]| -> [f64; 3] {
        let n = backbone.len() as f64;
        [0, 1, 2].map(|k| backbone.iter().map(|&i| f[i][k]).sum::<f64>() / n)
    };
    let rmsd = |a: &[[f64; 3]], b: &[[f64; 3]]| {
        (backbone.iter().map(|&i| d(a[i], b[i]).powi(2)).sum::<f64>() / backbone.len() as f64).sqrt()
    };
    let worst = raw[0].iter().zip(&fitted[0]).map(|(a, b)| d(*a, *b)).fold(0.0, f64::max);
    assert!(worst < 2e-3, "frame 0 moved by {worst} Å");
    let c0 = centroid(&fitted[0]);
    for k in 1..4 {
        let (r, f) = (&raw[k], &fitted[k]);
        for (i, j) in [(0, 3340), (17, 2100), (500, 501), (1200, 3000)] {
            assert!((d(r[i], r[j]) - d(f[i], f[j])).abs() < 5e-3, "frame {k}: atoms {i}–{j} not rigidly moved");
        }
        assert!(d(centroid(f), c0) < 1e-3, "frame {k}: the backbone's centroid {:?} against {c0:?}", centroid(f));
        let (before, after) = (rmsd(r, &raw[0]), rmsd(f, &fitted[0]));
        assert!(before > 4.0 && after < 0.5 * before, "frame {k}: RMSD {before:.3} Å unfitted, {after:.3} Å fitted");
        // no small turn about the centroid fits better
        for (axis, angle) in [(0, 1e-3), (1, -1e-3), (2, 1e-3), (0, -1e-3)] {
            let (sin, cos) = f64::sin_cos(angle);
            let turned: Vec<[f64; 3]> = f
                .iter()
                .map(|p| {
                    let mut q = [p[0] - c0[0], p[1] - c0[1], p[2] - c0[2]];
                    let (a, b) = ((axis + 1) % 3, (axis + 2) % 3);
                    (q[a], q[b]) = (cos * q[a] - sin * q[b], sin * q[a] + cos * q[b]);
                    [q[0] + c0[0], q[1] + c0[1], q[2] + c0[2]]
                })
                .collect();
            assert!(rmsd(&turned, &fitted[0]) >= after - 1e-4, "frame {k}: a turn about axis {axis} fits better");
        }
    }
    let o = atomcast(&["export", s(&gro), "--fit", "resname NOPE", "-o", s(&dir.path().join("x.xyz"))]);
    assert!(!o.status.success() && String::from_utf8_lossy(&o.stderr).contains("NOPE"));
    // the file wraps adk's chain across the cell's faces: a fit without --whole says to add it
    let out = dir.path().join("w.xyz");
    let warned = |fit: &str, extra: &[&str]| {
        let args = [&["export", s(&gro), "--fit", fit, "-o", s(&out)][..], extra].concat();
        let o = atomcast(&args);
        assert!(o.status.success());
        String::from_utf8_lossy(&o.stderr).contains("a rigid fit cannot join them: add --whole")
    };
    assert_eq!((warned("backbone", &[]), warned("backbone", &["--whole"])), (true, false));
    // 12 atoms in one piece, in another image than their molecule's first atom: nothing to join
    assert!(!warned("index 1901 to 1912", &[]));
    // two whole waters more than half the cell apart: each is in one piece
    let two = dir.path().join("two.gro");
    let waters = "two waters\n    6\n    1SOL     OW    1   0.200   0.200   0.200\n    1SOL    HW1    2   0.290   0.200   0.200\n    1SOL    HW2    3   0.180   0.290   0.200\n    2SOL     OW    4   2.700   2.700   2.700\n    2SOL    HW1    5   2.790   2.700   2.700\n    2SOL    HW2    6   2.680   2.790   2.700\n   3.00000   3.00000   3.00000\n";
    std::fs::write(&two, waters).unwrap();
    let o = atomcast(&["export", s(&two), "--fit", "all", "-o", s(&out)]);
    assert!(o.status.success() && !String::from_utf8_lossy(&o.stderr).contains("add --whole"), "{o:?}");
}

/// A selection by coordinates with `--fit` measures the frame as it is shown, fitted: exported at
/// frame 3 fitted onto frame 0, every atom of `protein and x > 60` lies past x = 60, and fewer
/// than all of the protein's do, so the slab cuts it. Measured on the frame before its fit, 109
/// of 1,710 did not.
#[test]
fn a_selection_by_coordinates_measures_the_fitted_frame() {
    let dir = temp_dir("export-fit-slab");
    let (gro, xtc) = (data("adk_oplsaa.gro"), data("adk_oplsaa.xtc"));
    let args = [s(&gro), s(&xtc), "--whole", "--fit", "backbone", "--fit-frame", "0", "--frames", "3:4"];
    let text = exported(&[&args[..], &["--select", "protein and x > 60"]].concat(), &dir.path().join("slab.xyz"));
    let xs: Vec<f64> =
        text.lines().skip(2).map(|l| l.split_whitespace().nth(1).unwrap().parse::<f64>().unwrap()).collect();
    assert!(xs.len() > 100 && xs.len() < 3341, "{} atoms", xs.len());
    let inside = xs.iter().filter(|&&x| x <= 60.0).count();
    assert_eq!(inside, 0, "{inside} of {} atoms at x ≤ 60 Å", xs.len());
}

/// `--select-frame` makes a selection that measures the frame at that frame: the waters within
/// 3 Å of the protein at frame 0 are 2,371 atoms, written at frame 5 too, where its own such
/// waters are another number; past the last frame it is an error naming the file.
#[test]
fn a_selection_is_made_at_the_frame_select_frame_names() {
    let dir = temp_dir("select-frame");
    let (gro, xtc) = (data("adk_oplsaa.gro"), data("adk_oplsaa.xtc"));
    let atoms_written = |extra: &[&str]| -> usize {
        let args = [s(&gro), s(&xtc), "--select", "water and within 3 of protein"];
        let text = exported(&[&args[..], extra].concat(), &dir.path().join("shell.xyz"));
        text.lines().next().unwrap().trim().parse().unwrap()
    };
    let at_0 = atoms_written(&["--frames", "0:1"]);
    let at_5 = atoms_written(&["--frames", "5:6"]);
    assert_ne!(at_0, at_5, "the shell is the same at both frames: no test");
    assert_eq!(atoms_written(&["--frames", "5:6", "--select-frame", "0"]), at_0);
    // from the end, as --frame counts: -5 of 10 frames is frame 5
    assert_eq!(atoms_written(&["--frames", "0:1", "--select-frame", "-5"]), at_5);
    let o = atomcast(&["export", s(&gro), s(&xtc), "--select", "water", "--select-frame", "10", "-o", "/dev/null"]);
    assert_eq!(o.status.code(), Some(1));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("--select-frame 10") && err.contains("adk_oplsaa.xtc"), "{err}");
    // --fit-frame past the end names itself as well
    let o = atomcast(&["export", s(&gro), s(&xtc), "--fit", "backbone", "--fit-frame", "10", "-o", "/dev/null"]);
    assert_eq!(o.status.code(), Some(1));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains("--fit-frame 10") && err.contains("has 10 frames (") && err.contains("adk_oplsaa.xtc"),
        "{err}"
    );
    // from the end, as --frame and --select-frame count: -1 of 10 frames is frame 9
    let fitted = |onto: &str| {
        let args =
            [s(&gro), s(&xtc), "--select", "backbone", "--fit", "backbone", "--fit-frame", onto, "--frames", "0:2"];
        exported(&args, &dir.path().join("fitted.xyz"))
    };
    assert_eq!(fitted("-1"), fitted("9"));
    assert_ne!(fitted("-1"), fitted("0"), "the frame fitted onto changes nothing: no test");
}

/// Frames asked for past the end of a one-frame file are refused in words that agree with the
/// count ("has 1 frame", where it said "1 frames").
#[test]
fn frames_past_the_end_are_refused_in_agreeing_words() {
    let dir = temp_dir("frames-words");
    let out = dir.path().join("x.xyz");
    let o = atomcast(&["export", s(&data("1hvr.pdb")), "-o", s(&out), "--frames", "5:9:1"]);
    assert_eq!(o.status.code(), Some(1));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("1hvr.pdb has 1 frame") && !err.contains("1 frames"), "{err}");
    assert!(!out.exists(), "a file was written");
}

#[test]
fn a_gro_written_from_names_past_ascii_keeps_its_columns() {
    // GRO's columns count bytes: a name of characters past ASCII was clipped to 5 characters (more
    // bytes), which moved every column after it, and the GRO written could not be read back
    let d = temp_dir("export-unicode");
    let src = d.path().join("names.xyz");
    std::fs::write(&src, "3\nnames\nÅngström 1.0 2.0 3.0\nCα 4.0 5.0 6.0\nOW 7.0 8.0 9.0\n").unwrap();
    let gro = d.path().join("names.gro");
    let text = exported(&[s(&src)], &gro);
    for line in text.lines().skip(2).take(3) {
        assert_eq!(line.len(), 44, "an atom line of {} bytes: {line:?}", line.len());
    }
    let top = io::read_topology(&gro).unwrap();
    let names: Vec<&str> = top.atoms.iter().map(|a| a.name.as_str()).collect();
    // "Ångström" in 5 bytes: Å (2), n, g, s; "Cα" whole (3 bytes)
    assert_eq!(names, ["Ångs", "Cα", "OW"]);
    let r = io::open_trajectory(&gro).unwrap();
    let mut f = Frame::default();
    r.read_frame(0, &mut f).unwrap();
    assert_eq!(f.positions, [[1.0, 2.0, 3.0], [4.0, 5.0, 6.0], [7.0, 8.0, 9.0]]);
}

#[test]
fn a_gro_refuses_a_coordinate_its_columns_cannot_hold() {
    // −20,000 Å is −2,000 nm, nine characters where GRO has eight: the line's columns moved and the
    // file could not be read back. The frame is refused before its first line, the one before it
    // stays whole, and the error names the frame and the atom.
    let d = temp_dir("export-far");
    let src = d.path().join("far.xyz");
    std::fs::write(&src, "2\nf0\nC 1 2 3\nO 4 5 6\n2\nf1\nC 4 5 6\nO -20000 2 3\n").unwrap();
    let gro = d.path().join("far.gro");
    let out = atomcast(&["export", s(&src), "-o", s(&gro)]);
    assert_eq!(out.status.code(), Some(1));
    let said = String::from_utf8_lossy(&out.stderr);
    assert!(said.contains("cannot write frame 1: atom 2's x is -2000 nm") && said.contains(s(&gro)), "{said}");
    assert!(said.contains("the frame before it is in"), "{said}");
    let r = io::open_trajectory(&gro).unwrap();
    assert_eq!(r.frame_count(), 1);
    let mut f = Frame::default();
    r.read_frame(0, &mut f).unwrap();
    assert_eq!(f.positions, [[1.0, 2.0, 3.0], [4.0, 5.0, 6.0]]);
    // where the first frame cannot be written, no empty file is left behind
    let first_far = d.path().join("first_far.xyz");
    std::fs::write(&first_far, "1\nf0\nO -20000 2 3\n").unwrap();
    let never = d.path().join("never.gro");
    let out = atomcast(&["export", s(&first_far), "-o", s(&never)]);
    assert_eq!(out.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&out.stderr).contains("no frame was written, and nothing is left at"));
    assert!(!never.exists());
    // as XYZ it is written, and the count of what was written is in words that agree with it
    let out = atomcast(&["export", s(&src), "-o", s(&d.path().join("far_out.xyz"))]);
    assert!(out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("wrote 2 frames of 2 atoms to"));
    let one = d.path().join("one.xyz");
    std::fs::write(&one, "1\nf0\nC 1 2 3\n").unwrap();
    let out = atomcast(&["export", s(&one), "-o", s(&d.path().join("one.gro"))]);
    let said = String::from_utf8_lossy(&out.stderr);
    assert!(said.contains("wrote 1 frame of 1 atom to"), "{said}");
}

#[test]
fn info_into_a_reader_that_stops_reading_ends_quietly() {
    // `atomcast info … | head -1`: the reader's end is closed before info writes (the pipe's
    // read end is dropped at once, while info still opens the file); println! panicked there
    for file in ["1hvr.pdb", "adk_oplsaa.gro"] {
        let mut child = Command::new(env!("CARGO_BIN_EXE_atomcast"))
            .args(["info", s(&data(file))])
            .stdout(std::process::Stdio::piped())
            .stderr(std::process::Stdio::piped())
            .spawn()
            .unwrap();
        drop(child.stdout.take());
        let out = child.wait_with_output().unwrap();
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert!(out.status.success() && !stderr.contains("panicked"), "{file}: {:?} {stderr}", out.status);
    }
}

#[test]
fn frames_are_chosen_as_python_slices_choose_them() {
    // xtc_test_only_10_frame_10_atoms.xtc: frame i at t = 0.5 i ps
    let xtc = data("xtc_test_only_10_frame_10_atoms.xtc");
    let d = temp_dir("slices");
    let out = d.path().join("f.xyz");
    let times = |frames: &str| -> Vec<String> {
        let text = exported(&[s(&xtc), "--frames", frames], &out);
        text.split_whitespace().filter_map(|w| w.strip_prefix("Time=")).map(str::to_string).collect()
    };
    assert_eq!(times("-3:"), ["3.5", "4", "4.5"], "the last three");
    assert_eq!(times("::-4"), ["4.5", "2.5", "0.5"], "backward from the last");
    assert_eq!(times("-1"), ["4.5"], "the last frame alone");
    assert_eq!(times("1:-7"), ["0.5", "1"]);
    // a single frame past either end is an error naming the file
    let o = atomcast(&["export", s(&xtc), "--frames=-11", "-o", s(&out)]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success() && err.contains("frame -11 does not exist: the trajectory has 10 frames"), "{err}");
    assert!(err.contains("xtc_test_only_10_frame_10_atoms.xtc"), "{err}");
}

/// DCD numbers its frames ISTART + i × NSAVC: frames written backward (or unevenly) cannot be
/// numbered so, and the file numbers them 0, 1, 2, … with no time, saying so, where it wrote steps
/// 450000, 450001, … and no time without a word. NSAVC is 1, never 0: CHARMM and NAMD never write
/// 0, and MDAnalysis 2.11 cannot open a file that has it (a division by zero). Frames in step keep
/// theirs.
#[test]
fn a_dcd_of_frames_out_of_step_gives_them_no_step() {
    let d = temp_dir("dcd-steps");
    let (gro, xtc) = (data("adk_oplsaa.gro"), data("adk_oplsaa.xtc"));
    let out = d.path().join("f.dcd");
    let export = |frames: &str| {
        let o = atomcast(&["export", s(&gro), s(&xtc), "--frames", frames, "-o", s(&out)]);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        (String::from_utf8_lossy(&o.stderr).into_owned(), json(&["info", "--json", s(&gro), s(&out)]))
    };
    // backward: no time, and said; the header's ISTART 0, NSAVC 1, DELTA 0 (bytes 12, 16 and 44)
    let (err, v) = export("::-3");
    assert!(err.contains("numbers them 0, 1, 2, … and gives them no time"), "{err}");
    assert!(v["time"].is_null(), "{v}");
    let header = std::fs::read(&out).unwrap();
    let word = |at: usize| <[u8; 4]>::try_from(&header[at..at + 4]).unwrap();
    assert_eq!((i32::from_le_bytes(word(12)), i32::from_le_bytes(word(16))), (0, 1), "ISTART, NSAVC");
    assert_eq!(f32::from_le_bytes(word(44)), 0.0, "DELTA");
    let mut frame = Frame::default();
    let system = io::open_system(Some(&gro), &out).unwrap();
    let mut steps = Vec::new();
    for i in 0..system.trajectory.frame_count() {
        system.trajectory.read_frame(i, &mut frame).unwrap();
        steps.push(frame.step);
    }
    assert_eq!(steps, [Some(0), Some(1), Some(2), Some(3)], "frames 9, 6, 3, 0 numbered anew");
    // every third frame, forward: 0 to 900 ps, as the XTC has them
    let (err, v) = export("::3");
    assert!(!err.contains("no step"), "{err}");
    let (first, last) = (v["time"]["first"].as_f64().unwrap(), v["time"]["last"].as_f64().unwrap());
    assert!(first.abs() < 1e-2 && (last - 900.0).abs() < 1e-2, "{v}");
    // a clock offset from the step count (steps 1000, 1005, 1010 at 1000, 1002, 1004 ps): a reader
    // makes step × DELTA of them (400 ps), so the file keeps the steps, gives no time, and says so;
    // times that are their steps × 0.4 fs are kept
    let gro_of = |frames: &[(f64, i64)]| {
        let path = d.path().join("clock.gro");
        let text: String = frames
            .iter()
            .map(|(t, step)| {
                format!(
                    "w t= {t} step= {step}\n    2\n    1SOL     OW    1   0.100   0.200   0.300\n    1SOL    HW1    2   \
                     0.150   0.200   0.300\n   1.00000   1.00000   1.00000\n"
                )
            })
            .collect();
        std::fs::write(&path, text).unwrap();
        path
    };
    let out = d.path().join("clock.dcd");
    for (frames, timed) in [
        (&[(1000.0, 1000), (1002.0, 1005), (1004.0, 1010)][..], false),
        (&[(0.4, 1000), (0.402, 1005), (0.404, 1010)], true),
    ] {
        let gro = gro_of(frames);
        let o = atomcast(&["export", s(&gro), "-o", s(&out)]);
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(o.status.success(), "{err}");
        assert_eq!(err.contains("gives them no time"), !timed, "{err}");
        let v = json(&["info", "--json", s(&gro), s(&out)]);
        let mut frame = Frame::default();
        let system = io::open_system(Some(&gro), &out).unwrap();
        system.trajectory.read_frame(2, &mut frame).unwrap();
        assert_eq!(frame.step, Some(1010), "the steps are kept");
        if timed {
            assert!((v["time"]["last"].as_f64().unwrap() - 0.404).abs() < 1e-6, "{v}");
        } else {
            assert!(v["time"].is_null(), "{v}");
        }
    }
}

/// `pbwithin` on fitted atoms measures through the cell turned with them: a rigid motion of the
/// atoms and their lattice changes no periodic distance, so the waters within 6 Å of an atom near
/// the cell's faces, images included, are the same with `--fit` as without. It searched the turned
/// atoms with the file's cell (118 atoms became 25, or 159 with `--whole`).
#[test]
fn pbwithin_on_fitted_atoms_measures_through_the_cell_turned_with_them() {
    let d = temp_dir("pbwithin-fit");
    let (gro, xtc) = (data("adk_oplsaa.gro"), data("adk_oplsaa.xtc"));
    let out = d.path().join("sel.gro");
    let atoms_of = |extra: &[&str], select: &str| -> Vec<String> {
        let mut args = vec!["export", s(&gro), s(&xtc), "--frames", "9", "--select", select, "-o", s(&out)];
        args.extend_from_slice(extra);
        let o = atomcast(&args);
        assert!(o.status.success(), "{args:?}: {}", String::from_utf8_lossy(&o.stderr));
        // each atom by its residue and name (columns 1–15), which the fit does not move
        let text = std::fs::read_to_string(&out).unwrap();
        let lines: Vec<&str> = text.lines().collect();
        lines[2..lines.len() - 1].iter().map(|l| l[..15].to_string()).collect()
    };
    for atom in ["41871", "29207", "21671"] {
        let select = format!("pbwithin 6 of index {atom}");
        let plain = atoms_of(&[], &select);
        assert!(plain.len() > 50, "{select}: {}", plain.len());
        for extra in
            [&["--fit", "backbone", "--fit-frame", "0"][..], &["--whole", "--fit", "backbone", "--fit-frame", "0"]]
        {
            assert_eq!(atoms_of(extra, &select), plain, "{select} {extra:?}");
        }
        // made again at the frame written, as well
        let again = ["--fit", "backbone", "--fit-frame", "0", "--update-selection"];
        assert_eq!(atoms_of(&again, &select), plain, "{select} --update-selection");
    }
}

/// Atoms of no residue (a LAMMPS dump's, an XYZ's) exported to GRO are each a residue of their
/// own, `UNK` numbered from 1 as GROMACS numbers, as atomcast takes them: read back, `same residue as` takes one atom and `--whole` moves
/// none, as on the dump. They were all written as residue 1 UNK, one molecule of seven atoms that
/// `--whole` then moved 10 Å.
#[test]
fn atoms_of_no_residue_are_written_to_gro_as_residues_of_their_own() {
    let d = temp_dir("gro-residues");
    let dump = data("image_vf.lammpstrj");
    let gro = d.path().join("image_vf.gro");
    let o = atomcast(&["export", s(&dump), "-o", s(&gro)]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let top = io::read_topology(&gro).unwrap();
    let numbers: Vec<i64> = top.atoms.iter().map(|a| a.residue_number).collect();
    assert_eq!(numbers, (1..=7).collect::<Vec<i64>>());
    let positions = |files: &[&Path], extra: &[&str]| {
        let out = d.path().join("out.xyz");
        let mut args = vec!["export"];
        args.extend(files.iter().map(|f| s(f)));
        args.extend_from_slice(extra);
        args.extend_from_slice(&["--frames", "0", "-o", s(&out)]);
        let o = atomcast(&args);
        assert!(o.status.success(), "{args:?}: {}", String::from_utf8_lossy(&o.stderr));
        let mut f = Frame::default();
        io::open_trajectory(&out).unwrap().read_frame(0, &mut f).unwrap();
        f.positions
    };
    let plain = positions(&[&gro], &[]);
    let whole = positions(&[&gro], &["--whole"]);
    for (a, b) in plain.iter().zip(&whole) {
        for k in 0..3 {
            assert!((a[k] - b[k]).abs() < 1e-4, "--whole moved an atom of its own residue: {a:?} to {b:?}");
        }
    }
    assert_eq!(positions(&[&gro], &["--select", "same residue as index 0"]).len(), 1);
}

/// A left-handed cell (an extended XYZ's `Lattice=` may give one) exported where readers take a
/// right-handed one is said to be so: written silently, a DCD's lengths and angles put its atom
/// outside the cell read back. A right-handed cell is not.
#[test]
fn a_left_handed_cell_exported_is_warned_of() {
    let d = temp_dir("left-handed");
    for (lattice, left) in [("10 0 0 0 10 0 0 0 -10", true), ("10 0 0 0 10 0 0 0 10", false)] {
        let xyz = d.path().join("given.xyz");
        std::fs::write(&xyz, format!("1\nLattice=\"{lattice}\" Properties=species:S:1:pos:R:3\nO 1 2 -3\n")).unwrap();
        for ext in ["gro", "xtc", "trr", "dcd", "xyz"] {
            let out = d.path().join(format!("written.{ext}"));
            let o = atomcast(&["export", s(&xyz), "-o", s(&out)]);
            let err = String::from_utf8_lossy(&o.stderr);
            assert!(o.status.success(), "{ext}: {err}");
            assert_eq!(err.contains("cell is left-handed"), left && ext != "xyz", "{lattice} {ext}: {err}");
        }
    }
}

/// A time past a 32-bit float (an XYZ's `Time=1e308`, which XYZ keeps as a double) is refused by
/// the XTC and TRR writers, whose headers hold f32: it was written as an infinity, a file that
/// atomcast itself then refused to read ("the frame's time is inf").
#[test]
fn a_time_past_a_32_bit_float_is_refused_by_the_xtc_and_trr_writers() {
    let d = temp_dir("f32-time");
    let xyz = d.path().join("t.xyz");
    std::fs::write(&xyz, "2\nTime=1e308\nH 0 0 0\nO 1 2 3\n").unwrap();
    for ext in ["xtc", "trr"] {
        let out = d.path().join(format!("t.{ext}"));
        let o = atomcast(&["export", s(&xyz), "-o", s(&out)]);
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(!o.status.success() && err.contains("the time 1e308 ps does not fit"), "{ext}: {err}");
        assert!(!out.exists(), "{ext}: nothing written");
    }
    // DCD keeps a time step (DELTA, f32): one past it is refused too, not written as infinity
    let two = d.path().join("two.xyz");
    std::fs::write(&two, "2\nTime=0\nH 0 0 0\nO 1 2 3\n2\nTime=1e38\nH 0 0 0\nO 1 2 3\n").unwrap();
    let out = d.path().join("t.dcd");
    let o = atomcast(&["export", s(&two), "-o", s(&out)]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success() && err.contains("does not fit DCD's 32-bit DELTA"), "{err}");
    // a time that fits is written, and reads back
    std::fs::write(&xyz, "2\nTime=2.5e30\nH 0 0 0\nO 1 2 3\n").unwrap();
    let out = d.path().join("t.xtc");
    let o = atomcast(&["export", s(&xyz), "-o", s(&out)]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let v = json(&["info", "--json", s(&out)]);
    assert!((v["time"]["first"].as_f64().unwrap() / 2.5e30 - 1.0).abs() < 1e-6, "{v}");
}

/// `export -o NAME` writes the format NAME's extension names: each of XYZ, GRO, XTC, TRR and DCD
/// reads back as that format with the frames, atoms, cell and positions written (to the format's
/// precision: GRO 0.005 Å, XTC 0.005 Å); a name of a format atomcast cannot write is refused, and
/// nothing is created.
#[test]
fn export_writes_the_format_its_output_is_named_for() {
    let d = temp_dir("formats");
    let (gro, xtc) = (data("adk_oplsaa.gro"), data("adk_oplsaa.xtc"));
    let source = io::open_system(Some(&gro), &xtc).unwrap();
    for (ext, format, tolerance) in [
        ("xyz", "XYZ", 1e-4),
        ("gro", "GRO", 5.01e-3),
        ("xtc", "XTC", 5.01e-3),
        ("trr", "TRR", 1e-4),
        ("dcd", "DCD", 1e-4),
    ] {
        let out = d.path().join(format!("adk.{ext}"));
        let o = atomcast(&["export", s(&gro), s(&xtc), "--frames", "2:8:2", "-o", s(&out)]);
        assert!(o.status.success(), "{ext}: {}", String::from_utf8_lossy(&o.stderr));
        let v = json(&["info", "--json", s(&out)]);
        assert_eq!(v["format"], format, "{ext}");
        assert_eq!((v["frames"].as_u64(), v["atoms"].as_u64()), (Some(3), Some(47_681)), "{ext}");
        let back = io::open_trajectory(&out).unwrap();
        for (k, i) in [2usize, 4, 6].into_iter().enumerate() {
            let (mut a, mut b) = (Frame::default(), Frame::default());
            source.trajectory.read_frame(i, &mut a).unwrap();
            back.read_frame(k, &mut b).unwrap();
            let worst =
                a.positions.iter().zip(&b.positions).flat_map(|(p, q)| (0..3).map(move |c| (p[c] - q[c]).abs()));
            let worst = worst.fold(0.0f32, f32::max);
            assert!(worst <= tolerance, "{ext} frame {i}: a coordinate off by {worst} Å");
            let (ca, cb) = (a.cell.unwrap(), b.cell.unwrap());
            let cell_off = ca.iter().flatten().zip(cb.iter().flatten()).map(|(x, y)| (x - y).abs()).fold(0.0, f32::max);
            assert!(cell_off <= 1e-3, "{ext} frame {i}: the cell off by {cell_off} Å");
        }
    }
    for ext in ["pdb", "lammpstrj", "txt"] {
        let out = d.path().join(format!("adk.{ext}"));
        let o = atomcast(&["export", s(&gro), "-o", s(&out)]);
        assert_eq!(o.status.code(), Some(1), "{ext}");
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(err.contains(".xyz, .gro, .xtc, .trr or .dcd") && err.contains(s(&out)), "{ext}: {err}");
        assert!(!out.exists(), "{ext}: nothing is created");
    }
}

/// Damage that ends the frames the reader keeps (frame 3's byte count 100 bytes short: the scan
/// stops there, as `a_frame_whose_byte_count_lies` shows) took frames that `::` asks for: export and
/// a film fail, naming the byte, once the frames before it are written (they exited 0 with a
/// warning). A range that ends before the damage is whole; a file merely cut short (a writer may be
/// finishing it) still exports with a warning.
#[test]
fn frames_lost_to_damage_fail_the_export_after_the_frames_before_it() {
    let d = temp_dir("export-damaged-tail");
    let mut bytes = std::fs::read(data("adk_oplsaa.xtc")).unwrap();
    let count_at = 495_520 + 88;
    let nbytes = u32::from_be_bytes(bytes[count_at..count_at + 4].try_into().unwrap());
    bytes[count_at..count_at + 4].copy_from_slice(&(nbytes - 100).to_be_bytes());
    let src = d.path().join("damaged.xtc");
    std::fs::write(&src, &bytes).unwrap();
    let gro = data("adk_oplsaa.gro");
    let out = d.path().join("all.xtc");
    let o = atomcast(&["export", s(&gro), s(&src), "-o", s(&out)]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(1), "{err}");
    assert!(err.contains("damaged.xtc") && err.contains("byte 495520"), "{err}");
    assert!(err.contains(&format!("the 3 frames before it are in {}", out.display())), "{err}");
    assert_eq!(json(&["info", "--json", s(&gro), s(&out)])["frames"], 3);
    // a slice that would go on past frame 2 within its end, and frames past the damage, say it
    for range in ["0:1000", "0:5:2", "::2"] {
        let o = atomcast(&["export", s(&gro), s(&src), "--frames", range, "-o", s(&d.path().join("past.xtc"))]);
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(1), "--frames {range}: {err}");
        assert!(err.contains("byte 495520") && err.contains("before it are in"), "--frames {range}: {err}");
    }
    for range in ["5:", "3"] {
        let o = atomcast(&["export", s(&gro), s(&src), "--frames", range, "-o", s(&d.path().join("past.xtc"))]);
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(err.contains("the frames end early, at damage") && err.contains("byte 495520"), "{range}: {err}");
    }
    // ranges that end before the damage (`0:4:2`: its next frame, 4, is past its end)
    for range in ["0:3", "1", "0:2", "0:4:2", "2:0:-1"] {
        let o = atomcast(&["export", s(&gro), s(&src), "--frames", range, "-o", s(&d.path().join("some.xtc"))]);
        assert!(o.status.success(), "--frames {range}: {}", String::from_utf8_lossy(&o.stderr));
    }
    // frames counted from the end are other frames than the file's last: refused, nothing written
    // (`-1` wrote frame 2 as the last)
    for range in ["-1", "-10:", "::-1", "3:1:-1"] {
        let last = d.path().join("last.xtc");
        let o = atomcast(&["export", s(&gro), s(&src), "--frames", range, "-o", s(&last)]);
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(1), "--frames {range}: {err}");
        assert!(err.contains("counts from the end") && err.contains("byte 495520"), "--frames {range}: {err}");
        assert!(!last.exists(), "--frames {range}: a file was written");
    }
    for args in [&["--frame", "-1"][..], &["--select-frame", "-1", "--select", "protein"]] {
        let o = atomcast(&[&["render", s(&gro), s(&src), "-o", s(&d.path().join("l.png"))][..], args].concat());
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(1), "{args:?}: {err}");
        assert!(err.contains(&format!("{} -1 counts from the end", args[0])) && err.contains("byte 495520"), "{err}");
    }
    let film = d.path().join("film");
    let o = atomcast(&["render", s(&gro), s(&src), "--frames", "::", "--size", "64x48", "-o", s(&film)]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(1), "{err}");
    assert!(
        err.contains("frame 3: ") && err.contains("byte 495520") && err.contains("the 3 frames before it"),
        "{err}"
    );
    assert_eq!(std::fs::read_dir(&film).unwrap().count(), 3);
    // cut inside frame 3: the file may still be being written, and the export goes on
    let cut = d.path().join("cut.xtc");
    std::fs::write(&cut, &std::fs::read(data("adk_oplsaa.xtc")).unwrap()[..495_520 + 1000]).unwrap();
    let o = atomcast(&["export", s(&gro), s(&cut), "-o", s(&d.path().join("cut_out.xtc"))]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success() && err.contains("cut or still being written"), "{err}");
}

/// Export stops at a frame it cannot read, and the frames before it are in the file, complete: a
/// DCD's header counts them.
#[test]
fn an_export_that_meets_a_damaged_frame_keeps_the_frames_before_it() {
    let d = temp_dir("export-damaged");
    let lines: Vec<String> = std::fs::read_to_string(data("2r9r-1b.xyz")).unwrap().lines().map(String::from).collect();
    // 1,286 lines a frame: damage an atom of frame 6
    let mut damaged = lines.clone();
    damaged[6 * 1286 + 40] = "H 1.0 2.0 zz".into();
    let src = d.path().join("damaged.xyz");
    std::fs::write(&src, damaged.join("\n") + "\n").unwrap();
    for ext in ["xyz", "dcd", "xtc"] {
        let out = d.path().join(format!("out.{ext}"));
        let o = atomcast(&["export", s(&src), "-o", s(&out)]);
        assert_eq!(o.status.code(), Some(1), "{ext}");
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(err.contains(&format!("{}:{}", src.display(), 6 * 1286 + 41)), "{ext}: {err}");
        assert!(err.contains("the 6 frames before it are in"), "{ext}: {err}");
        let v = json(&["info", "--json", s(&out)]);
        assert_eq!(v["frames"], 6, "{ext}");
        // (no warning but that a DCD or XTC names no elements)
        let warnings = v["warnings"].as_array().unwrap();
        assert!(warnings.iter().all(|w| w.as_str().unwrap().contains("has no topology")), "{ext}: {v}");
        assert!(!d.path().join(format!("out.{ext}.partial")).exists(), "{ext}: the partial file was renamed");
    }
    // over a file already there: that file is left as it was, and the frames written are beside it
    for ext in ["gro", "trr"] {
        let out = d.path().join(format!("old.{ext}"));
        assert!(atomcast(&["export", s(&data("2r9r-1b.xyz")), "--frames", "0", "-o", s(&out)]).status.success());
        let before = std::fs::read(&out).unwrap();
        let o = atomcast(&["export", s(&src), "-o", s(&out)]);
        assert_eq!(o.status.code(), Some(1), "{ext}");
        let err = String::from_utf8_lossy(&o.stderr);
        let partial = d.path().join(format!("old.{ext}.partial"));
        assert!(err.contains(&format!("the 6 frames before it are in {}", partial.display())), "{ext}: {err}");
        assert!(err.contains(&format!("{} is as it was", out.display())), "{ext}: {err}");
        assert_eq!(std::fs::read(&out).unwrap(), before, "{ext}: the file there is untouched");
        // (its name gives no format: read under the output's)
        let copy = d.path().join(format!("partial.{ext}"));
        std::fs::copy(&partial, &copy).unwrap();
        assert_eq!(json(&["info", "--json", s(&copy)])["frames"], 6, "{ext}");
        // and a whole export replaces it, and says so
        let o = atomcast(&["export", s(&data("2r9r-1b.xyz")), "-o", s(&out)]);
        assert!(o.status.success(), "{ext}");
        assert!(String::from_utf8_lossy(&o.stderr).contains("(it replaced the file there)"), "{ext}");
        assert_eq!(json(&["info", "--json", s(&out)])["frames"], 10, "{ext}");
    }
}

/// An export over a file already there replaces that file as writing in place would: through a
/// link (the link stays), keeping the file's permissions, refusing a file that cannot be written,
/// and never over a partial file an earlier export left; a folder is refused before anything is
/// written.
#[cfg(unix)]
#[test]
fn an_export_over_a_file_keeps_its_link_and_permissions() {
    use std::os::unix::fs::PermissionsExt;
    let d = temp_dir("export-over");
    let src = data("two_water_gro_multiframe.gro");
    let (real, link) = (d.path().join("real.gro"), d.path().join("link.gro"));
    std::fs::write(&real, "old\n").unwrap();
    std::fs::set_permissions(&real, std::fs::Permissions::from_mode(0o600)).unwrap();
    std::os::unix::fs::symlink(&real, &link).unwrap();
    let leftover = d.path().join("real.gro.partial");
    std::fs::write(&leftover, "an earlier export's frames\n").unwrap();
    assert!(atomcast(&["export", s(&src), "-o", s(&link)]).status.success());
    assert!(std::fs::symlink_metadata(&link).unwrap().file_type().is_symlink(), "the link stays a link");
    assert_eq!(json(&["info", "--json", s(&real)])["frames"], 2, "the file it leads to is the new one");
    assert_eq!(std::fs::metadata(&real).unwrap().permissions().mode() & 0o777, 0o600);
    assert_eq!(std::fs::read_to_string(&leftover).unwrap(), "an earlier export's frames\n");
    let names: Vec<_> = std::fs::read_dir(d.path()).unwrap().map(|e| e.unwrap().file_name()).collect();
    assert_eq!(names.len(), 3, "no partial file is left: {names:?}");
    for folder in [d.path().to_path_buf(), d.path().join("none.gro/")] {
        let o = atomcast(&["export", s(&src), "-o", s(&folder)]);
        assert_eq!(o.status.code(), Some(1));
        assert!(String::from_utf8_lossy(&o.stderr).contains("is a folder"), "{}", String::from_utf8_lossy(&o.stderr));
    }
    assert_eq!(std::fs::read_dir(d.path()).unwrap().count(), 3, "nothing was written for a folder");
    // a file of two names is written in place (a rename would part them); a name atomcast cannot
    // write leaves it as it was
    let (one, two) = (d.path().join("one.gro"), d.path().join("two.gro"));
    std::fs::write(&one, "old\n").unwrap();
    std::fs::hard_link(&one, &two).unwrap();
    assert!(atomcast(&["export", s(&src), "-o", s(&one)]).status.success());
    assert_eq!(json(&["info", "--json", s(&two)])["frames"], 2, "both names hold the new file");
    let (foo, bar) = (d.path().join("a.foo"), d.path().join("b.foo"));
    std::fs::write(&foo, "old\n").unwrap();
    std::fs::hard_link(&foo, &bar).unwrap();
    assert_eq!(atomcast(&["export", s(&src), "-o", s(&foo)]).status.code(), Some(1));
    assert_eq!(std::fs::read_to_string(&foo).unwrap(), "old\n");
}

/// A coordinate GRO's columns cannot hold is refused before its frame's first line, naming the
/// output (not the partial file it is written to) and the number as a person reads it.
#[test]
fn a_coordinate_too_large_for_gro_is_refused_by_name() {
    let d = temp_dir("gro-large");
    let src = d.path().join("far.xyz");
    std::fs::write(&src, "2\nfar\nC 1e30 0 0\nC 1 1 1\n").unwrap();
    let out = d.path().join("far.gro");
    let o = atomcast(&["export", s(&src), "-o", s(&out)]);
    assert_eq!(o.status.code(), Some(1));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("atom 1's x is 1e29 nm") && err.contains(&format!("({})", out.display())), "{err}");
    assert!(!err.contains(".partial") && !out.exists() && !d.path().join("far.gro.partial").exists(), "{err}");
}

/// An export that the file system stops partway (a file-size limit) says how many frames the file
/// holds, and holds them whole: nothing of the frame that failed is left after them.
#[cfg(unix)]
#[test]
fn an_export_stopped_partway_holds_whole_frames_only() {
    let d = temp_dir("export-limit");
    let (gro, xtc) = (data("adk_oplsaa.gro"), data("adk_oplsaa.xtc"));
    for ext in ["xyz", "dcd"] {
        let out = d.path().join(format!("cut.{ext}"));
        // 5,000 KiB: two or three of adk's frames (1.9 MB of XYZ, 0.57 MB of DCD a frame)
        let limit = if ext == "xyz" { 5000 } else { 1500 };
        let script = format!(
            "trap '' XFSZ; ulimit -f {limit}; exec {} export {} {} -o {}",
            env!("CARGO_BIN_EXE_atomcast"),
            s(&gro),
            s(&xtc),
            s(&out)
        );
        let o = Command::new("bash").args(["-c", &script]).output().unwrap();
        assert_eq!(o.status.code(), Some(1), "{ext}");
        let err = String::from_utf8_lossy(&o.stderr);
        let said: u64 = err.split("(the ").nth(1).and_then(|r| r.split(' ').next()).unwrap().parse().unwrap();
        assert!(said >= 2, "{ext}: {err}");
        let v = json(&["info", "--json", s(&out)]);
        assert_eq!(v["frames"], said, "{ext}: {err}");
        let warnings = v["warnings"].as_array().unwrap();
        assert!(warnings.iter().all(|w| w.as_str().unwrap().contains("has no topology")), "{ext}: {v}");
    }
}

/// A topology and a trajectory that both do not exist are both named.
#[test]
fn two_missing_files_are_both_named() {
    let d = temp_dir("missing");
    let (a, b) = (d.path().join("conf.gro"), d.path().join("traj.xtc"));
    let o = atomcast(&["info", s(&a), s(&b)]);
    assert_eq!(o.status.code(), Some(1));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains(s(&a)) && err.contains(s(&b)), "{err}");
}

/// A bare trajectory named before its structure: the message says to name the topology first,
/// with the files in that order, and that order works.
#[test]
fn a_trajectory_named_before_its_topology_is_refused_with_the_order_to_use() {
    let (pdb, dcd) = (data("adk_open.pdb"), data("adk_dims.dcd"));
    let o = atomcast(&["info", s(&dcd), s(&pdb)]);
    assert_eq!(o.status.code(), Some(1));
    let err = String::from_utf8_lossy(&o.stderr);
    let order = format!("give the topology first, as in `{} {}`", pdb.display(), dcd.display());
    assert!(err.contains(s(&dcd)) && err.contains(&order), "{err}");
    let o = atomcast(&["info", s(&pdb), s(&dcd)]);
    assert_eq!(o.status.code(), Some(0), "{}", String::from_utf8_lossy(&o.stderr));
}

/// A LAMMPS dump's atoms have types, not elements: XYZ writes them `X`, since a reader takes a
/// number in the species column for an atomic number (a type 1 atom read back as hydrogen). And
/// the corner its cell starts from is written too.
#[test]
fn lammps_types_are_written_to_xyz_as_unknown_elements() {
    let d = temp_dir("lammps-xyz");
    let out = d.path().join("dump.xyz");
    let text = exported(&[s(&data("image_vf.lammpstrj"))], &out);
    let species: std::collections::BTreeSet<&str> =
        text.lines().skip(2).take(7).filter_map(|l| l.split_whitespace().next()).collect();
    assert_eq!(species.into_iter().collect::<Vec<_>>(), ["X"], "{text}");
    let v = json(&["info", "--json", s(&out)]);
    assert_eq!(v["elements"], serde_json::json!({"X": 7}), "as the dump reads: {v}");
    // a triclinic dump's cell starts off the origin: extended XYZ keeps where (OVITO's Origin=)
    let dump = data("albite_triclinic.dump");
    let out = d.path().join("albite.xyz");
    exported(&[s(&dump)], &out);
    let (a, b) = (json(&["info", "--json", s(&dump)]), json(&["info", "--json", s(&out)]));
    assert_ne!(a["cell"]["origin"], serde_json::json!([0.0, 0.0, 0.0]), "{a}");
    assert_eq!(a["cell"]["origin"], b["cell"]["origin"]);
    let close = |x: &serde_json::Value, y: &serde_json::Value| (x.as_f64().unwrap() - y.as_f64().unwrap()).abs() < 1e-5;
    let (va, vb) = (a["cell"]["vectors"].as_array().unwrap(), b["cell"]["vectors"].as_array().unwrap());
    assert!(
        va.iter().zip(vb).all(|(p, q)| p
            .as_array()
            .unwrap()
            .iter()
            .zip(q.as_array().unwrap())
            .all(|(x, y)| close(x, y)))
    );
}

/// `info` on a file whose last frame is damaged reports it with a warning, and the time range up
/// to the frame before, instead of failing: the frames before it are whole.
#[test]
fn info_on_a_file_whose_last_frame_is_damaged_warns_and_reports() {
    let d = temp_dir("last-damaged");
    let mut lines: Vec<String> =
        std::fs::read_to_string(data("2r9r-1b.xyz")).unwrap().lines().map(String::from).collect();
    lines[9 * 1286 + 1283] = "H 1.0 2.0 zz".into();
    let p = d.path().join("lastbad.xyz");
    std::fs::write(&p, lines.join("\n") + "\n").unwrap();
    let out = atomcast(&["info", s(&p)]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let text = String::from_utf8(out.stdout).unwrap();
    assert!(text.contains("frames:    10"), "{text}");
    assert!(
        text.contains("the last frame, 9, cannot be read")
            && text.contains(&format!("{}:{}", p.display(), 9 * 1286 + 1284)),
        "{text}"
    );
    assert!(text.contains("the time range ends at frame 8"), "{text}");
}

/// An output that is one of the inputs by another name is refused, and the input stays whole:
/// a hard link to it for `export`, the topology or the trajectory itself for `generate tile`
/// (which deleted its input: it wrote over it, failed to read it, and removed what it wrote), and
/// for `render` and the viewer's `--screenshot` a structure whose name ends `.png` (read by its
/// content; the image replaced it).
#[test]
fn an_output_that_is_an_input_by_any_name_is_refused() {
    let d = temp_dir("same-file");
    let source = data("two_water_gro_multiframe.gro");
    let original = std::fs::read(&source).unwrap();
    let input = d.path().join("in.gro");
    std::fs::write(&input, &original).unwrap();
    let link = d.path().join("link.gro");
    std::fs::hard_link(&input, &link).unwrap();
    let pdb = std::fs::read(data("adk_open.pdb")).unwrap();
    let named_png = d.path().join("in.png");
    std::fs::write(&named_png, &pdb).unwrap();
    let png_link = d.path().join("link.png");
    std::fs::hard_link(&named_png, &png_link).unwrap();
    let info = atomcast(&["info", s(&named_png)]);
    assert!(String::from_utf8_lossy(&info.stdout).contains("PDB"), "read as the PDB it holds");
    // each command, and the input that must stay as it was
    let cases: [(&[&str], &Path, &[u8]); 6] = [
        (&["export", s(&link), "-o", s(&input)], &input, &original),
        (&["export", s(&input), "-o", s(&link)], &input, &original),
        (&["generate", "tile", "--top", s(&input), "--copies", "2", "-o", s(&input)], &input, &original),
        (
            &["generate", "tile", "--top", s(&source), "--traj", s(&link), "--copies", "2", "-o", s(&input)],
            &input,
            &original,
        ),
        (&["render", s(&named_png), "--size", "32x24", "-o", s(&png_link)], &named_png, &pdb),
        (&["view", s(&png_link), "--screenshot", s(&named_png)], &named_png, &pdb),
    ];
    for (args, kept, was) in cases {
        let o = atomcast(args);
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(1), "{args:?}: {err}");
        assert!(err.contains("is one of the inputs"), "{args:?}: {err}");
        assert_eq!(std::fs::read(kept).unwrap(), was, "{args:?}: the input is intact");
    }
}

/// A selection made again at every frame that holds no atom at any frame writes no file: it wrote
/// frames of no atoms, which no reader takes (an XTC of 0 atoms a frame), and exited 0. One that
/// holds none at some frames only writes them, in a format that gives each frame its count.
#[test]
fn a_selection_made_again_that_never_holds_an_atom_writes_nothing() {
    let d = temp_dir("empty-selection");
    let (pdb, dcd) = (data("adk_open.pdb"), data("adk_dims.dcd"));
    for ext in ["xtc", "gro", "xyz"] {
        let none = d.path().join(format!("none.{ext}"));
        let args = ["export", s(&pdb), s(&dcd), "--select", "x > 1000", "--update-selection", "-o", s(&none)];
        let o = atomcast(&args);
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(1), "{ext}: {err}");
        assert!(err.contains("no frame holds an atom of the selection"), "{ext}: {err}");
        assert!(!none.exists(), "{ext}: nothing left");
    }
    // atom 0 lies at x = 2.3 Å in frame 0 and 12.3 Å in frame 1
    let gro = data("two_water_gro_multiframe.gro");
    let out = d.path().join("first.gro");
    let o = atomcast(&["export", s(&gro), "--select", "index 0 and x < 5", "--update-selection", "-o", s(&out)]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let text = std::fs::read_to_string(&out).unwrap();
    let counts: Vec<&str> =
        text.lines().enumerate().filter(|(k, _)| [1, 5].contains(k)).map(|(_, l)| l.trim()).collect();
    assert_eq!(counts, ["1", "0"], "{text}");
}

/// XTC, TRR and DCD hold one atom count in a file, as atomcast reads them: a selection made again at
/// every frame whose count changes is refused at the first frame that differs, naming the file and
/// the formats that can hold it, and the frames before it are read back whole. GRO takes them, with
/// a note that readers of one system read only the frames before the first change.
#[test]
fn a_changing_atom_count_is_refused_by_formats_of_one_count() {
    let d = temp_dir("one-count");
    let (gro, xtc) = (data("adk_oplsaa.gro"), data("adk_oplsaa.xtc"));
    let shell = "water and same residue as within 3 of protein";
    for (ext, format) in [("xtc", "an XTC"), ("trr", "a TRR"), ("dcd", "a DCD")] {
        let out = d.path().join(format!("shell.{ext}"));
        let o = atomcast(&["export", s(&gro), s(&xtc), "--select", shell, "--update-selection", "-o", s(&out)]);
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(1), "{ext}: {err}");
        assert!(
            err.contains(&format!("atoms given to {format} file of")) && err.contains("GRO and XYZ"),
            "{ext}: {err}"
        );
        let v = json(&["info", "--json", s(&out)]);
        assert_eq!(v["frames"], 1, "{ext}: the frame before the change");
    }
    // GRO gives every frame its own count; a reader of one system (atomcast's own) reads the
    // frames up to the first change only, and the export says so
    let out = d.path().join("shell.gro");
    let o = atomcast(&["export", s(&gro), s(&xtc), "--select", shell, "--update-selection", "-o", s(&out)]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success(), "{err}");
    assert!(err.contains("note: GRO gives each frame its own atom count") && err.contains("atomcast's"), "{err}");
    assert_eq!(json(&["info", "--json", s(&out)])["frames"], 1);
}

/// A selection made again at every frame may match nothing at the first frame, as at any other
/// (adk's largest x is 119.80 Å at frame 0 and 120.13 Å at frame 1): the frame is written empty,
/// and a warning says so once. Made once, such a selection is refused.
#[test]
fn a_selection_made_again_may_be_empty_at_the_first_frame() {
    let d = temp_dir("empty-first");
    let (gro, xtc) = (data("adk_oplsaa.gro"), data("adk_oplsaa.xtc"));
    let out = d.path().join("slab.xyz");
    let args = [s(&gro), s(&xtc), "--frames", "0:3", "--select", "x > 120"];
    let o = atomcast(&[&["export"][..], &args, &["--update-selection", "-o", s(&out)]].concat());
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let text = std::fs::read_to_string(&out).unwrap();
    assert!(text.starts_with("0\n"), "frame 0 holds no atom: {}", &text[..40.min(text.len())]);
    // and the user is told, once
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(err.matches("`x > 120` matches no atom at frame 0 of").count(), 1, "{err}");
    assert_eq!(err.matches("matches no atom at frame").count(), 1, "{err}");
    let o = atomcast(&[&["export"][..], &args, &["-o", s(&out)]].concat());
    // named by the frame it measured, since another frame may hold some
    let frame0 = format!("matches none of the 47681 atoms of {} at frame 0 of {}", gro.display(), xtc.display());
    assert!(String::from_utf8_lossy(&o.stderr).contains(&frame0), "{}", String::from_utf8_lossy(&o.stderr));
    // one file, topology and frames alike: named once
    let hvr = data("1hvr.pdb");
    let o = atomcast(&["export", s(&hvr), "--select", "x > 1000", "-o", s(&out)]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.trim_end().ends_with(&format!("matches none of the 1890 atoms of {} at frame 0", hvr.display())),
        "{err}"
    );
    let film = d.path().join("film");
    let o = atomcast(&[&["render"][..], &args, &["--update-selection", "--size", "64x48", "-o", s(&film)]].concat());
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
}

/// Options with no meaning are refused before any work: a density of 0 or less (or one whose box
/// 32-bit coordinates cannot hold), a rate of 0 frames a second, a benchmark of no runs, no
/// frames, no atoms or no threads, a screenshot named for another format.
#[test]
fn options_with_no_meaning_are_refused() {
    let d = temp_dir("no-meaning");
    let out = d.path().join("never.xyz");
    let pdb = data("1hvr.pdb");
    let cases: [(&[&str], &str); 16] = [
        (&["generate", "random", "--atoms", "10", "--density", "0", "-o", s(&out)], "more than 0"),
        (&["generate", "random", "--atoms", "10", "--density", "1e-20", "-o", s(&out)], "a box 1.000e7 Å wide"),
        (&["generate", "random", "--atoms", "10", "--density=-1", "-o", s(&out)], "more than 0"),
        (&["generate", "random", "--atoms", "10", "--density", "nan", "-o", s(&out)], "more than 0"),
        // a negative number is the option's value, refused by its own words (it read as an
        // argument of its own: "unexpected argument '-1' found")
        (&["generate", "random", "--atoms", "10", "--density", "-1", "-o", s(&out)], "more than 0"),
        (&["generate", "random", "--atoms", "-5", "-o", s(&out)], "invalid value '-5' for '--atoms"),
        (&["generate", "random", "--atoms", "5", "--frames", "-3", "-o", s(&out)], "invalid value '-3' for '--frames"),
        (&["view", s(&pdb), "--fps", "0"], "from 0.1 to 1000"),
        (&["view", s(&pdb), "--fps", "nan"], "from 0.1 to 1000"),
        (&["view", s(&pdb), "--screenshot", "x.jpg"], "--screenshot writes a PNG image"),
        (&["bench", "read", s(&pdb), "--repeat", "0"], "--repeat"),
        (&["bench", "read", s(&pdb), "--atoms", "0"], "--atoms"),
        (&["bench", "read", s(&pdb), "--threads", "0"], "--threads"),
        (&["bench", "render", "--scene", s(&pdb), "--rows", "final,bogus"], "--rows: unknown row `bogus`"),
        (&["bench", "render", "--scene", s(&pdb), "--view", "nowhere"], "--view: unknown view `nowhere`"),
        (&["bench", "render", "--scene", "synthetic:100", "--frames", "0"], "--frames"),
    ];
    for (args, said) in cases {
        let o = atomcast(args);
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(!o.status.success() && err.contains(said), "{args:?}: {err}");
        assert!(!out.exists(), "{args:?}");
    }
    // a thin gas is as thin as asked (its density was taken as at least 1e-9 atoms per Å³)
    let gas = d.path().join("gas.gro");
    let o = atomcast(&["generate", "random", "--atoms", "1000", "--density", "1e-12", "-o", s(&gas)]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let mut frame = atomcast::io::Frame::default();
    atomcast::io::open_trajectory(&gas).unwrap().read_frame(0, &mut frame).unwrap();
    let side = frame.cell.unwrap()[0][0];
    assert!((side - 1e5).abs() < 1.0, "a box {side} Å wide");
    // a GRO whose columns cannot hold the box's first atom is refused, and no empty file is left
    let wide = d.path().join("wide.gro");
    let o = atomcast(&["generate", "random", "--atoms", "10", "--density", "1e-15", "-o", s(&wide)]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success() && err.contains("GRO"), "{err}");
    assert!(!wide.exists(), "a refused file was left behind");
    // refused before the file is opened: one already there is left whole
    std::fs::write(&wide, "kept").unwrap();
    let o = atomcast(&["generate", "random", "--atoms", "10", "--density", "1e-15", "-o", s(&wide)]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success() && err.contains("wider than the 9999.999 nm a GRO file's columns hold"), "{err}");
    assert_eq!(std::fs::read_to_string(&wide).unwrap(), "kept");
    // the topology --write-top writes is a GRO file
    let top = d.path().join("top.xtc");
    let o = atomcast(&["generate", "random", "--atoms", "10", "-o", s(&gas), "--write-top", s(&top)]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success() && err.contains("no GRO file"), "{err}");
    assert!(!top.exists());
}

/// A cell that starts away from 0 (albite's LAMMPS box, at xlo ylo zlo ≈ −0.32 Å) goes into GRO,
/// XTC, TRR and DCD, which start every cell at 0, with its atoms moved by minus the corner: each
/// atom keeps its place in the cell (its fractional coordinates), as MDAnalysis reads such a dump.
/// A note says so once.
#[test]
fn a_cell_off_the_origin_is_written_from_0_with_its_atoms_moved_along() {
    let d = temp_dir("origin-moved");
    let dump = data("albite_triclinic.dump");
    let mut before = atomcast::io::Frame::default();
    atomcast::io::open_trajectory(&dump).unwrap().read_frame(0, &mut before).unwrap();
    let corner = before.cell_origin;
    assert!(corner.iter().all(|&c| c != 0.0), "albite's cell starts at {corner:?}");
    let fractional = |f: &atomcast::io::Frame, p: [f32; 3]| {
        let m = glam::DMat3::from_cols_array_2d(&f.cell.unwrap().map(|v| v.map(f64::from)));
        m.inverse()
            * (glam::DVec3::from_array(p.map(f64::from)) - glam::DVec3::from_array(f.cell_origin.map(f64::from)))
    };
    for (ext, tolerance) in [("gro", 1e-3), ("xtc", 1e-3), ("trr", 1e-5), ("dcd", 1e-5)] {
        let out = d.path().join(format!("albite.{ext}"));
        let o = atomcast(&["export", s(&dump), "-o", s(&out)]);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(err.matches("written moved by minus that corner").count(), 1, "{ext}: {err}");
        let mut after = atomcast::io::Frame::default();
        atomcast::io::open_trajectory(&out).unwrap().read_frame(0, &mut after).unwrap();
        assert_eq!(after.cell_origin, [0.0; 3], "{ext}");
        assert_eq!(after.positions.len(), before.positions.len());
        for (i, (&p, &q)) in before.positions.iter().zip(&after.positions).enumerate() {
            let (a, b) = (fractional(&before, p), fractional(&after, q));
            assert!((a - b).abs().max_element() < tolerance, "{ext}: atom {i} at {a} in the cell, written at {b}");
        }
    }
    // XYZ keeps the corner, and the atoms where they were
    let out = d.path().join("albite.xyz");
    let o = atomcast(&["export", s(&dump), "-o", s(&out)]);
    assert!(!String::from_utf8_lossy(&o.stderr).contains("corner"), "{}", String::from_utf8_lossy(&o.stderr));
}

/// `--center` puts the centre in the middle of the cell where the cell's corner is (LAMMPS's `xlo
/// ylo zlo`), not where a GROMACS cell's would be; and the atoms of a LAMMPS dump, which name no
/// residue, are each a molecule of their own (they were chained into one across the cell).
#[test]
fn center_finds_the_middle_of_a_cell_whose_corner_is_not_at_0() {
    let d = temp_dir("center-origin");
    let out = d.path().join("centred.xyz");
    let o = atomcast(&["export", s(&data("albite_triclinic.dump")), "--center", "all", "-o", s(&out)]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let mut frame = atomcast::io::Frame::default();
    atomcast::io::open_trajectory(&out).unwrap().read_frame(0, &mut frame).unwrap();
    let cell = frame.cell.unwrap();
    assert!(frame.cell_origin.iter().any(|&o| o != 0.0), "albite's cell has its corner at {:?}", frame.cell_origin);
    let n = frame.positions.len() as f64;
    for k in 0..3 {
        let mean = frame.positions.iter().map(|p| f64::from(p[k])).sum::<f64>() / n;
        let middle = f64::from(frame.cell_origin[k]) + cell.iter().map(|v| f64::from(v[k])).sum::<f64>() / 2.0;
        assert!((mean - middle).abs() < 1e-3, "axis {k}: the atoms' centre {mean}, the cell's middle {middle}");
    }
    // made whole, a dump's atoms stay where they are: each in the cell, none chained to another
    let whole = d.path().join("whole.xyz");
    let o = atomcast(&["export", s(&data("image_vf.lammpstrj")), "--whole", "-o", s(&whole)]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let (mut before, mut after) = (atomcast::io::Frame::default(), atomcast::io::Frame::default());
    atomcast::io::open_trajectory(&data("image_vf.lammpstrj")).unwrap().read_frame(0, &mut before).unwrap();
    atomcast::io::open_trajectory(&whole).unwrap().read_frame(0, &mut after).unwrap();
    // (XYZ keeps five decimals)
    assert_eq!(before.positions.len(), after.positions.len());
    for (i, (p, q)) in before.positions.iter().zip(&after.positions).enumerate() {
        assert!((0..3).all(|k| (p[k] - q[k]).abs() < 1e-5), "atom {i} moved from {p:?} to {q:?}");
    }
}

/// A benchmark refuses at once what its end could not do or its rows could not mean (a plot that
/// is no PNG or has no folder, a missing font, a reference of no pixels, zero repeats, frames or
/// idle seconds), before the minutes of measuring, and says which option.
#[test]
fn benchmarks_refuse_what_they_cannot_do_before_measuring() {
    let cases: [(&[&str], &str); 8] = [
        (&["bench", "accuracy", "--repeats", "0"], "--repeats"),
        (&["bench", "accuracy", "--plot", "/nonexistent-folder/a.png"], "no folder /nonexistent-folder"),
        (&["bench", "accuracy", "--plot", "a.txt"], "--plot writes a PNG image"),
        (&["bench", "accuracy", "--font", "/nonexistent.ttf"], "--font"),
        (&["bench", "playback", "--frames", "0"], "--frames"),
        (&["bench", "playback", "--idle", "0"], "0.1 or more"),
        (&["bench", "render", "--trajectory-frames", "0"], "--trajectory-frames"),
        (&["bench", "render", "--reference", "0x0"], "--reference: size `0x0`"),
    ];
    for (args, message) in cases {
        let o = atomcast(args);
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(matches!(o.status.code(), Some(1 | 2)), "{args:?}: {:?} {err}", o.status.code());
        assert!(err.contains(message), "{args:?}: {err}");
        assert!(o.stdout.is_empty(), "{args:?} measured before refusing: {}", String::from_utf8_lossy(&o.stdout));
    }
}
