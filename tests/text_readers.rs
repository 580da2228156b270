//! The text readers (XYZ, PDB, GRO, LAMMPS dump) on real files from ../shared/data, checked against the
//! figures of its README and against values this test reads out of the files' own lines.

#![allow(clippy::unwrap_used)] // helpers outside #[test] functions unwrap too

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use atomcast::io::{self, Element, Format, Frame, Topology, TrajectoryReader, gro, lammps, pdb, xyz};
use rayon::prelude::*;

fn data(name: &str) -> PathBuf {
    PathBuf::from(concat!(env!("CARGO_MANIFEST_DIR"), "/../shared/data")).join(name)
}

/// A fresh folder under the system temp folder, removed when the guard drops (a panic included).
fn temp_dir(tag: &str) -> tempfile::TempDir {
    tempfile::Builder::new().prefix(&format!("atomcast-text-readers-{tag}-")).tempdir().unwrap()
}

fn frame(r: &dyn TrajectoryReader, i: usize) -> Frame {
    let mut f = Frame::default();
    r.read_frame(i, &mut f).unwrap();
    f
}

fn close(a: [f32; 3], b: [f64; 3], tol: f64) {
    for k in 0..3 {
        assert!((f64::from(a[k]) - b[k]).abs() <= tol, "{a:?} vs {b:?}");
    }
}

fn lines(path: &Path) -> Vec<String> {
    std::fs::read_to_string(path).unwrap().lines().map(str::to_string).collect()
}

#[test]
fn gro_adk_atoms_first_atom_and_triclinic_box() {
    let path = data("adk_oplsaa.gro");
    let r = gro::GroReader::open(&path).unwrap();
    assert_eq!(r.atom_count(), 47_681);
    assert_eq!(r.frame_count(), 1);
    let f = frame(&r, 0);
    close(f.positions[0], [52.02, 43.56, 31.55], 1e-3);
    // The box line, read here as the GRO manual orders it: v1x v2y v3z v1y v1z v2x v2z v3x v3y (nm).
    let text = lines(&path);
    let b: Vec<f64> = text.last().unwrap().split_whitespace().map(|t| t.parse::<f64>().unwrap() * 10.0).collect();
    let cell = f.cell.unwrap();
    close(cell[0], [b[0], b[3], b[4]], 1e-3);
    close(cell[1], [b[5], b[1], b[6]], 1e-3);
    close(cell[2], [b[7], b[8], b[2]], 1e-3);
    assert!((f64::from(cell[0][0]) - 80.017).abs() < 1e-3);
    // The last atom, from its own line.
    let last = &text[text.len() - 2];
    let want: Vec<f64> = last[20..44].split_whitespace().map(|t| t.parse::<f64>().unwrap() * 10.0).collect();
    close(*f.positions.last().unwrap(), [want[0], want[1], want[2]], 1e-3);

    let top = gro::read_topology(&path).unwrap();
    assert_eq!(top.len(), 47_681);
    assert_eq!((top.atoms[0].name.as_str(), top.atoms[0].residue_name.as_str()), ("N", "MET"));
    assert_eq!(top.atoms[0].residue_number, 1);
    assert_eq!(top.atoms[0].element, Element::N);
    let na = top.atoms.last().unwrap();
    assert_eq!((na.name.as_str(), na.residue_name.as_str(), na.element), ("NA", "NA+", Element(11)));
    // Water: OW is oxygen, HW1/HW2 hydrogen.
    for (a, l) in top.atoms.iter().zip(&text[2..]) {
        match l[10..15].trim() {
            "OW" => assert_eq!(a.element, Element::O),
            "HW1" | "HW2" => assert_eq!(a.element, Element::H),
            _ => {}
        }
    }
}

#[test]
#[allow(clippy::approx_constant)] // 6.28 Å is the file's coordinate, not τ
fn gro_multiframe_box_changes_and_time_is_absent() {
    let path = data("two_water_gro_multiframe.gro");
    let r = gro::GroReader::open(&path).unwrap();
    assert_eq!((r.atom_count(), r.frame_count()), (6, 2));
    let f0 = frame(&r, 0);
    let f1 = frame(&r, 1);
    assert_eq!(f0.cell.unwrap(), [[100.0, 0.0, 0.0], [0.0, 100.0, 0.0], [0.0, 0.0, 100.0]]);
    assert_eq!(f1.cell.unwrap(), [[120.0, 0.0, 0.0], [0.0, 120.0, 0.0], [0.0, 0.0, 120.0]]);
    close(f0.positions[0], [2.30, 6.28, 1.13], 1e-3);
    close(f1.positions[0], [12.30, 16.28, 11.13], 1e-3);
    let top = gro::read_topology(&path).unwrap();
    let e: Vec<Element> = top.atoms.iter().map(|a| a.element).collect();
    assert_eq!(e, [Element::O, Element::H, Element::H, Element::O, Element::H, Element::H]);
}

#[test]
fn gro_later_frame_with_an_empty_title_and_blank_lines_between_frames() {
    // the real two-frame file, its second title blanked; then with blank lines between the frames
    let src = std::fs::read_to_string(data("two_water_gro_multiframe.gro")).unwrap();
    let second = src.find("This is step 2").unwrap();
    let end_of_title = second + src[second..].find('\n').unwrap();
    let blank_title = format!("{}{}", &src[..second], &src[end_of_title..]);
    let with_gaps = format!("{}\n\n{}\n\n", &src[..second], &src[second..]);
    let d = temp_dir("gro-blank");
    for (name, text) in [("blank-title.gro", &blank_title), ("gaps.gro", &with_gaps)] {
        let path = d.path().join(name);
        std::fs::write(&path, text).unwrap();
        let r = gro::GroReader::open(&path).unwrap();
        assert_eq!((r.atom_count(), r.frame_count()), (6, 2), "{name}");
        assert!(r.warnings().is_empty(), "{name}: {:?}", r.warnings());
        close(frame(&r, 1).positions[0], [12.30, 16.28, 11.13], 1e-3);
        assert_eq!(frame(&r, 1).cell.unwrap()[0], [120.0, 0.0, 0.0], "{name}");
    }
}

#[test]
fn pdb_1hvr_cell_elements_and_bonds() {
    let path = data("1hvr.pdb");
    let r = pdb::PdbReader::open(&path).unwrap();
    assert_eq!((r.atom_count(), r.frame_count()), (1890, 1));
    let f = frame(&r, 0);
    let (g, s) = (120f64.to_radians().cos(), 120f64.to_radians().sin());
    let cell = f.cell.unwrap();
    close(cell[0], [62.8, 0.0, 0.0], 1e-3);
    close(cell[1], [62.8 * g, 62.8 * s, 0.0], 1e-3);
    close(cell[2], [0.0, 0.0, 83.5], 1e-3);
    let text = lines(&path);
    let atom_lines: Vec<&String> = text.iter().filter(|l| l.starts_with("ATOM") || l.starts_with("HETATM")).collect();
    for (p, l) in f.positions.iter().zip(&atom_lines).step_by(97) {
        let c = |a: usize, b: usize| l[a..b].trim().parse::<f64>().unwrap();
        close(*p, [c(30, 38), c(38, 46), c(46, 54)], 1e-3);
    }
    let top = pdb::read_topology(&path).unwrap();
    let mut want = BTreeMap::new();
    for l in &atom_lines {
        *want.entry(l[76..78].trim().to_string()).or_insert(0) += 1;
    }
    let mut got = BTreeMap::new();
    for a in &top.atoms {
        *got.entry(a.element.symbol().to_ascii_uppercase()).or_insert(0) += 1;
    }
    assert_eq!(got, want);
    assert_eq!(top.atoms[0].chain, atom_lines[0][21..22].trim());
    assert_eq!(top.atoms[0].residue_name, atom_lines[0][17..20].trim());
    // every atom's temperature factor, columns 61–66 as the test reads them
    for (a, l) in top.atoms.iter().zip(&atom_lines) {
        assert_eq!(a.beta, l[60..66].trim().parse::<f32>().unwrap(), "{l}");
    }
    let betas: std::collections::BTreeSet<u32> = top.atoms.iter().map(|a| a.beta.to_bits()).collect();
    assert!(betas.len() > 100, "{} distinct temperature factors", betas.len());
    assert!(!top.bonds.is_empty());
    assert!(top.bonds.iter().all(|&[a, b]| a < b && (b as usize) < top.len()));
    // The file's first CONECT record, read here: its first two serials are bonded.
    let index_of =
        |serial: i64| atom_lines.iter().position(|l| l[6..11].trim().parse::<i64>().unwrap() == serial).unwrap() as u32;
    let conect = text.iter().find(|l| l.starts_with("CONECT")).unwrap();
    let s: Vec<i64> = conect[6..].split_whitespace().map(|t| t.parse().unwrap()).collect();
    let (a, b) = (index_of(s[0]), index_of(s[1]));
    assert!(top.bonds.contains(&[a.min(b), a.max(b)]));
}

#[test]
fn pdb_nmr_ensemble_has_24_models() {
    let path = data("nmr_neopetrosiamide.pdb");
    let r = pdb::PdbReader::open(&path).unwrap();
    assert_eq!((r.atom_count(), r.frame_count()), (392, 24));
    close(frame(&r, 0).positions[0], [-8.154, -0.523, -1.535], 1e-3);
    let text = lines(&path);
    let m24 = text.iter().position(|l| l.starts_with("MODEL") && l[5..].trim() == "24").unwrap();
    let first = text[m24..].iter().find(|l| l.starts_with("ATOM")).unwrap();
    let c = |a: usize, b: usize| first[a..b].trim().parse::<f64>().unwrap();
    close(frame(&r, 23).positions[0], [c(30, 38), c(38, 46), c(46, 54)], 1e-3);
}

#[test]
fn pdb_incomplete_gives_two_models_with_guessed_elements() {
    let path = data("bad/incomplete.pdb");
    let r = pdb::PdbReader::open(&path).unwrap();
    assert_eq!((r.atom_count(), r.frame_count()), (3, 2));
    close(frame(&r, 1).positions[2], [107.607, 102.968, 96.316], 1e-3);
    let top = pdb::read_topology(&path).unwrap();
    assert!(top.atoms.iter().all(|a| a.element == Element::C), "{:?}", top.atoms);
    assert_eq!(top.atoms[1].residue_name, "VAL");
}

#[test]
fn xyz_multiframe_counts_coordinates_and_elements() {
    let path = data("2r9r-1b.xyz");
    let r = xyz::XyzReader::open(&path).unwrap();
    assert_eq!((r.atom_count(), r.frame_count()), (1284, 10));
    let text = lines(&path);
    for (fi, ai) in [(0usize, 0usize), (3, 5), (9, 1283)] {
        let l = &text[fi * 1286 + 2 + ai];
        let v: Vec<f64> = l.split_whitespace().skip(1).map(|t| t.parse().unwrap()).collect();
        close(frame(&r, fi).positions[ai], [v[0], v[1], v[2]], 1e-3);
    }
    let top = xyz::read_topology(&path).unwrap();
    let mut want = BTreeMap::new();
    for l in &text[2..1286] {
        *want.entry(l.split_whitespace().next().unwrap().to_string()).or_insert(0) += 1;
    }
    let mut got = BTreeMap::new();
    for a in &top.atoms {
        *got.entry(a.element.symbol().to_string()).or_insert(0) += 1;
    }
    assert_eq!(got, want);
}

/// Atom lines of every frame of a LAMMPS dump, as this test reads them: (id, columns by name).
fn lammps_frames(path: &Path) -> Vec<Vec<(i64, BTreeMap<String, f64>)>> {
    let text = lines(path);
    let mut frames = Vec::new();
    let mut i = 0;
    while i < text.len() {
        if text[i].starts_with("ITEM: NUMBER OF ATOMS") {
            let n: usize = text[i + 1].trim().parse().unwrap();
            let header = text[i + 2..].iter().position(|l| l.starts_with("ITEM: ATOMS")).unwrap() + i + 2;
            let cols: Vec<&str> = text[header].split_whitespace().skip(2).collect();
            let mut atoms: Vec<(i64, BTreeMap<String, f64>)> = text[header + 1..header + 1 + n]
                .iter()
                .map(|l| {
                    let m: BTreeMap<String, f64> = cols
                        .iter()
                        .zip(l.split_whitespace())
                        .map(|(c, v)| (c.to_string(), v.parse().unwrap()))
                        .collect();
                    (m["id"] as i64, m)
                })
                .collect();
            atoms.sort_by_key(|a| a.0);
            frames.push(atoms);
            i = header + n;
        }
        i += 1;
    }
    frames
}

#[test]
fn lammps_atoms_come_in_id_order() {
    let path = data("image_vf.lammpstrj");
    let r = lammps::LammpsDumpReader::open(&path).unwrap();
    let want = lammps_frames(&path);
    assert_eq!((r.atom_count(), r.frame_count()), (7, want.len()));
    assert_eq!(want.len(), 3);
    for (fi, atoms) in want.iter().enumerate() {
        let f = frame(&r, fi);
        assert_eq!(f.step, Some(fi as i64 * 1000));
        for (p, (_, m)) in f.positions.iter().zip(atoms) {
            close(*p, [m["x"], m["y"], m["z"]], 1e-4);
        }
    }
    let top = lammps::read_topology(&path).unwrap();
    let types: Vec<String> = want[0].iter().map(|(_, m)| format!("{}", m["type"])).collect();
    assert_eq!(top.atoms.iter().map(|a| a.name.clone()).collect::<Vec<_>>(), types);
    assert!(top.atoms.iter().all(|a| a.element == Element::UNKNOWN));
}

#[test]
fn lammps_triclinic_scaled_coordinates_are_unscaled() {
    let path = data("albite_triclinic.dump");
    let r = lammps::LammpsDumpReader::open(&path).unwrap();
    assert_eq!((r.atom_count(), r.frame_count()), (17, 1));
    let text = lines(&path);
    let b = text.iter().position(|l| l.starts_with("ITEM: BOX BOUNDS xy xz yz")).unwrap();
    let row = |k: usize| -> Vec<f64> { text[b + 1 + k].split_whitespace().map(|t| t.parse().unwrap()).collect() };
    let (x, y, z) = (row(0), row(1), row(2));
    let (xy, xz, yz) = (x[2], y[2], z[2]);
    // LAMMPS docs (Howto triclinic): the bounds include the tilt.
    let xlo = x[0] - [0.0, xy, xz, xy + xz].into_iter().fold(f64::INFINITY, f64::min);
    let xhi = x[1] - [0.0, xy, xz, xy + xz].into_iter().fold(f64::NEG_INFINITY, f64::max);
    let ylo = y[0] - 0f64.min(yz);
    let yhi = y[1] - 0f64.max(yz);
    let (zlo, zhi) = (z[0], z[1]);
    let f = frame(&r, 0);
    let cell = f.cell.unwrap();
    close(cell[0], [xhi - xlo, 0.0, 0.0], 1e-4);
    close(cell[1], [xy, yhi - ylo, 0.0], 1e-4);
    close(cell[2], [xz, yz, zhi - zlo], 1e-4);
    // the cell starts at (xlo, ylo, zlo), not at the origin
    close(f.cell_origin, [xlo, ylo, zlo], 1e-4);
    for (p, (_, m)) in f.positions.iter().zip(&lammps_frames(&path)[0]) {
        let (s0, s1, s2) = (m["xs"], m["ys"], m["zs"]);
        let want =
            [xlo + s0 * (xhi - xlo) + s1 * xy + s2 * xz, ylo + s1 * (yhi - ylo) + s2 * yz, zlo + s2 * (zhi - zlo)];
        close(*p, want, 1e-3);
    }
}

/// LAMMPS's general triclinic box (`ITEM: BOX BOUNDS abc origin`, rows `ax ay az xlo` …; its
/// `dump_atom.cpp`, `header_item_triclinic_general`): the albite box turned by a rotation R about
/// its origin, written in that form, with its atoms both as the file's fractions (`xs`, which the
/// turn leaves as they are) and as turned positions (`x`). Both read as the restricted box's atoms
/// turned by R, and the cell as its rows turned: same lengths and angles. (It was read as an
/// orthogonal box of the first two numbers of each line.)
#[test]
fn lammps_general_triclinic_box_is_the_restricted_one_turned() {
    let path = data("albite_triclinic.dump");
    let restricted = frame(&lammps::LammpsDumpReader::open(&path).unwrap(), 0);
    let (cell, origin) = (restricted.cell.unwrap(), restricted.cell_origin.map(f64::from));
    // 30° about z, then 50° about x
    let (c1, s1) = (30f64.to_radians().cos(), 30f64.to_radians().sin());
    let (c2, s2) = (50f64.to_radians().cos(), 50f64.to_radians().sin());
    let turn = |v: [f64; 3]| {
        let [x, y, z] = [c1 * v[0] - s1 * v[1], s1 * v[0] + c1 * v[1], v[2]];
        [x, c2 * y - s2 * z, s2 * y + c2 * z]
    };
    let turned_cell: Vec<[f64; 3]> = cell.iter().map(|r| turn(r.map(f64::from))).collect();
    let about_origin = |p: [f32; 3]| {
        let t = turn(std::array::from_fn(|k| f64::from(p[k]) - origin[k]));
        std::array::from_fn::<f64, 3, _>(|k| t[k] + origin[k])
    };
    let text = lines(&path);
    let header = text.iter().position(|l| l.starts_with("ITEM: BOX BOUNDS")).unwrap();
    let atoms = text.iter().position(|l| l.starts_with("ITEM: ATOMS")).unwrap();
    let mut general = text[..header].to_vec();
    general.push("ITEM: BOX BOUNDS abc origin pp pp pp".into());
    for (v, o) in turned_cell.iter().zip(origin) {
        general.push(format!("{:.16e} {:.16e} {:.16e} {:.16e}", v[0], v[1], v[2], o));
    }
    let dir = temp_dir("general-triclinic");
    // the atoms as fractions, as the file gives them
    let scaled = dir.path().join("scaled.lammpstrj");
    std::fs::write(&scaled, [general.clone(), text[atoms..].to_vec()].concat().join("\n") + "\n").unwrap();
    // and as positions: each restricted position turned, by the atom's id
    let ids: Vec<i64> = lammps_frames(&path)[0].iter().map(|(id, _)| *id).collect();
    let mut cartesian = general;
    cartesian.push("ITEM: ATOMS id type x y z".into());
    for (id, p) in ids.iter().zip(&restricted.positions) {
        let q = about_origin(*p);
        cartesian.push(format!("{id} 1 {} {} {}", q[0], q[1], q[2]));
    }
    let cartesian_path = dir.path().join("cartesian.lammpstrj");
    std::fs::write(&cartesian_path, cartesian.join("\n") + "\n").unwrap();
    for file in [&scaled, &cartesian_path] {
        let f = frame(&lammps::LammpsDumpReader::open(file).unwrap(), 0);
        let got = f.cell.unwrap();
        for (row, want) in got.iter().zip(&turned_cell) {
            close(*row, *want, 1e-4);
        }
        close(f.cell_origin, origin, 1e-5);
        assert_eq!(f.positions.len(), 17);
        for (p, q) in f.positions.iter().zip(&restricted.positions) {
            close(*p, about_origin(*q), 1e-3);
        }
        // the same cell: its lengths and angles are the restricted one's
        let length = |v: [f32; 3]| v.iter().map(|&x| f64::from(x).powi(2)).sum::<f64>().sqrt();
        let dot = |a: [f32; 3], b: [f32; 3]| (0..3).map(|k| f64::from(a[k]) * f64::from(b[k])).sum::<f64>();
        for (i, j) in [(0, 1), (0, 2), (1, 2)] {
            assert!((length(got[i]) - length(cell[i])).abs() < 1e-4);
            assert!((dot(got[i], got[j]) - dot(cell[i], cell[j])).abs() < 1e-3);
        }
    }
}

/// A general triclinic cell written where readers take a along x and b in the xy plane (GRO,
/// XTC, TRR, DCD): turned with its atoms, so that each atom keeps its place in the cell (its
/// fractional coordinates) and the cell its lengths and angles; XYZ's `Lattice=` keeps it as it is.
#[test]
fn a_general_triclinic_cell_is_written_turned_with_its_atoms() {
    // a cell turned every way, and two whose a lies along x already but whose b or c points
    // down (turned 180° about x, and about z): those were written as they were, another crystal
    let boxes = [
        ["4.0 3.0 0.0 -1.0", "-2.0 11.0 1.0 -2.0", "3.0 4.0 12.0 -3.0"],
        ["10.0 0.0 0.0 0.0", "3.0 -10.0 0.0 0.0", "2.0 -1.0 -10.0 0.0"],
        ["-10.0 0.0 0.0 0.0", "-3.0 -10.0 0.0 0.0", "-2.0 -1.0 10.0 0.0"],
    ];
    for (k, rows) in boxes.iter().enumerate() {
        written_turned(rows, &format!("box {k}"));
    }
}

fn written_turned(rows: &[&str; 3], name: &str) {
    let dir = temp_dir("general-written");
    let path = dir.path().join("general.lammpstrj");
    let atoms = ["1 1 1.0 2.0 3.0", "2 1 4.5 -1.0 7.25", "3 1 -2.0 9.0 0.5"];
    let text = ["ITEM: TIMESTEP", "0", "ITEM: NUMBER OF ATOMS", "3", "ITEM: BOX BOUNDS abc origin pp pp pp"];
    let rows = [&rows[..], &["ITEM: ATOMS id type x y z"]].concat();
    std::fs::write(&path, [&text[..], &rows, &atoms].concat().join("\n") + "\n").unwrap();
    let given = frame(&lammps::LammpsDumpReader::open(&path).unwrap(), 0);
    let top = lammps::read_topology(&path).unwrap();
    // fractional coordinates, from the cell's rows and its corner
    let fractions = |f: &Frame| -> Vec<[f64; 3]> {
        let c = f.cell.unwrap().map(|r| r.map(f64::from));
        let m = glam::DMat3::from_cols(c[0].into(), c[1].into(), c[2].into()).inverse();
        let o = glam::DVec3::from(f.cell_origin.map(f64::from));
        f.positions.iter().map(|p| (m * (glam::DVec3::from(p.map(f64::from)) - o)).to_array()).collect()
    };
    let want = fractions(&given);
    let metric = |f: &Frame| {
        let c = f.cell.unwrap().map(|r| glam::DVec3::from(r.map(f64::from)));
        [c[0].dot(c[0]), c[1].dot(c[1]), c[2].dot(c[2]), c[0].dot(c[1]), c[0].dot(c[2]), c[1].dot(c[2])]
    };
    for ext in ["gro", "xtc", "trr", "dcd", "xyz"] {
        let out = dir.path().join(format!("out.{ext}"));
        let mut w = io::write::FrameWriter::create(&out, 3).unwrap();
        w.write_frame(&top, &given, "turned").unwrap();
        w.flush().unwrap();
        drop(w);
        let back = frame(io::open_trajectory(&out).unwrap().as_ref(), 0);
        let cell = back.cell.unwrap();
        if ext == "xyz" {
            close(cell[0], given.cell.unwrap()[0].map(f64::from), 1e-5);
        } else {
            assert_eq!([cell[0][1], cell[0][2], cell[1][2]], [0.0; 3], "{name} {ext}: a along x, b in the xy plane");
            assert!(cell[0][0] > 0.0 && cell[1][1] > 0.0 && cell[2][2] > 0.0, "{name} {ext}: {cell:?}");
        }
        for (got, want) in metric(&back).iter().zip(metric(&given)) {
            assert!((got - want).abs() < 2e-3 * want.abs().max(1.0), "{name} {ext}: {got} against {want}");
        }
        // GRO and XTC keep 0.01 Å: 0.005 Å in a cell edge 5 Å long
        for (got, want) in fractions(&back).iter().zip(&want) {
            assert!((0..3).all(|k| (got[k] - want[k]).abs() < 1.5e-3), "{name} {ext}: {got:?} against {want:?}");
        }
    }
}

/// A left-handed general box is none LAMMPS writes (it keeps a general box as a restricted one
/// turned, which is right-handed): refused at its header's line, where it was written with a
/// negative c_z, or mirrored into a DCD's lengths and angles.
#[test]
fn a_left_handed_general_box_is_refused() {
    let dir = temp_dir("left-handed");
    let path = dir.path().join("left.lammpstrj");
    let text = "ITEM: TIMESTEP\n0\nITEM: NUMBER OF ATOMS\n1\nITEM: BOX BOUNDS abc origin pp pp pp\n\
                10 0 0 0\n0 10 0 0\n2 1 -10 0\nITEM: ATOMS id type xs ys zs\n1 1 0.5 0.5 0.5\n";
    std::fs::write(&path, text).unwrap();
    let e = lammps::LammpsDumpReader::open(&path)
        .and_then(|r| {
            let mut f = Frame::default();
            r.read_frame(0, &mut f)
        })
        .unwrap_err()
        .to_string();
    assert!(e.contains("left-handed") && e.contains(&format!("{}:5)", path.display())), "{e}");
}

#[test]
fn frames_read_in_parallel_equal_frames_read_in_sequence() {
    for name in ["2r9r-1b.xyz", "nmr_neopetrosiamide.pdb", "image_vf.lammpstrj", "two_water_gro_multiframe.gro"] {
        let r = io::open_trajectory(&data(name)).unwrap();
        let seq: Vec<Frame> = io::frames(r.as_ref()).map(Result::unwrap).collect();
        let par: Vec<Frame> = (0..r.frame_count()).into_par_iter().map(|i| frame(r.as_ref(), i)).collect();
        assert_eq!(seq, par, "{name}");
        assert_eq!(seq.len(), r.frame_count());
    }
}

/// A system big enough for the parallel chunk parser, written by the writers under test.
fn big_system(n: usize) -> (Topology, Frame) {
    let names = [("OW", Element::O), ("HW1", Element::H), ("HW2", Element::H)];
    let atoms = (0..n)
        .map(|i| io::Atom {
            name: names[i % 3].0.into(),
            element: names[i % 3].1,
            residue_name: "SOL".into(),
            residue_number: (i / 3 + 1) as i64,
            ..io::Atom::default()
        })
        .collect();
    let positions =
        (0..n).map(|i| [(i % 97) as f32 * 1.37, (i % 89) as f32 * 2.11 - 50.0, (i / 1000) as f32 * 0.73]).collect();
    let cell = Some([[130.0, 0.0, 0.0], [0.0, 190.0, 0.0], [10.0, 20.0, 80.0]]);
    (Topology { atoms, bonds: Vec::new() }, Frame { positions, cell, time: Some(4.0), step: None, ..Frame::default() })
}

#[test]
fn large_frames_round_trip_through_the_writers_and_parallel_parser() {
    let dir = temp_dir("big");
    let n = 150_001;
    let (top, f) = big_system(n);
    let gro_path = dir.path().join("big.gro");
    let xyz_path = dir.path().join("big.xyz");
    {
        let mut w = std::io::BufWriter::new(std::fs::File::create(&gro_path).unwrap());
        gro::write_frame(&mut w, &top, &f, "big t= 4.0").unwrap();
        gro::write_frame(&mut w, &top, &f, "big t= 5.0").unwrap();
        let mut w = std::io::BufWriter::new(std::fs::File::create(&xyz_path).unwrap());
        xyz::write_frame(&mut w, &top, &f, "big").unwrap();
    }
    let r = gro::GroReader::open(&gro_path).unwrap();
    assert_eq!((r.atom_count(), r.frame_count()), (n, 2));
    let g = frame(&r, 1);
    assert_eq!(g.time, Some(5.0));
    for (a, b) in g.positions.iter().zip(&f.positions) {
        close(*a, b.map(f64::from), 5.01e-3);
    }
    let gc = g.cell.unwrap();
    for (got, want) in gc.iter().zip(f.cell.unwrap()) {
        close(*got, want.map(f64::from), 1e-4);
    }
    let gt = gro::read_topology(&gro_path).unwrap();
    assert_eq!(gt.len(), n);
    assert_eq!(gt.atoms[100_000].element, top.atoms[100_000].element);
    assert_eq!(gt.atoms[n - 1].residue_number, (top.atoms[n - 1].residue_number) % 100_000);

    let r = xyz::XyzReader::open(&xyz_path).unwrap();
    let x = frame(&r, 0);
    assert_eq!(x.cell, f.cell);
    assert_eq!(x.time, Some(4.0));
    for (a, b) in x.positions.iter().zip(&f.positions) {
        close(*a, b.map(f64::from), 1e-4);
    }
    let xt = xyz::read_topology(&xyz_path).unwrap();
    assert!(xt.atoms.iter().zip(&top.atoms).all(|(a, b)| a.element == b.element));
}

#[test]
fn format_is_detected_by_content_when_the_extension_lies() {
    let dir = temp_dir("detect");
    for name in ["copy.dat", "copy.xyz", "copy"] {
        let p = dir.path().join(name);
        std::fs::copy(data("1hvr.pdb"), &p).unwrap();
        assert_eq!(io::detect_format(&p).unwrap(), Format::Pdb, "{name}");
        let s = io::open_system(None, &p).unwrap();
        assert_eq!((s.trajectory.atom_count(), s.topology.len()), (1890, 1890));
    }
    let p = dir.path().join("dump.xyz");
    std::fs::copy(data("image_vf.lammpstrj"), &p).unwrap();
    assert_eq!(io::open_trajectory(&p).unwrap().format(), Format::LammpsDump);
    let p = dir.path().join("water.dat");
    std::fs::copy(data("two_water_gro_multiframe.gro"), &p).unwrap();
    assert_eq!(io::open_trajectory(&p).unwrap().frame_count(), 2);
    let p = dir.path().join("frames.txt");
    std::fs::copy(data("2r9r-1b.xyz"), &p).unwrap();
    assert_eq!(io::open_trajectory(&p).unwrap().frame_count(), 10);
    // an XYZ comment or a GRO title that starts as a PDB record does (`REMARK`, `TITLE`) is a
    // comment: these files were refused as a PDB of no ATOM record
    for (name, text, format) in [
        ("remark.xyz", "2\nREMARK made by hand\nC 0 0 0\nO 1.2 0 0\n", Format::Xyz),
        ("title.xyz", "2\nTITLE benzene fragment\nC 0 0 0\nO 1.2 0 0\n", Format::Xyz),
        (
            "title.gro",
            "TITLE  water box\n    1\n    1SOL     OW    1   0.230   0.628   0.113\n   1.00000   1.00000   1.00000\n",
            Format::Gro,
        ),
        (
            "header",
            "HEADER  a water\n    1\n    1SOL     OW    1   0.230   0.628   0.113\n   1.00000   1.00000   1.00000\n",
            Format::Gro,
        ),
    ] {
        let p = dir.path().join(name);
        std::fs::write(&p, text).unwrap();
        assert_eq!(io::detect_format(&p).unwrap(), format, "{name}");
        let s = io::open_system(None, &p).unwrap();
        assert_eq!(s.trajectory.frame_count(), 1, "{name}");
    }
}

#[test]
fn a_utf8_byte_order_mark_is_not_part_of_the_first_line() {
    // as a Windows editor saves a file: the mark, then the file as it was
    let dir = temp_dir("bom");
    for (name, atoms, frames) in
        [("1hvr.pdb", 1890, 1), ("2r9r-1b.xyz", 1284, 10), ("image_vf.lammpstrj", 7, 3), ("adk_oplsaa.gro", 47681, 1)]
    {
        let p = dir.path().join(name);
        let mut bytes = b"\xEF\xBB\xBF".to_vec();
        bytes.extend(std::fs::read(data(name)).unwrap());
        std::fs::write(&p, bytes).unwrap();
        let with = io::open_system(None, &p).unwrap();
        let without = io::open_system(None, &data(name)).unwrap();
        assert_eq!((with.trajectory.atom_count(), with.trajectory.frame_count()), (atoms, frames), "{name}");
        assert_eq!(frame(&*with.trajectory, frames - 1).positions, frame(&*without.trajectory, frames - 1).positions);
        assert_eq!(with.topology.atoms, without.topology.atoms, "{name}");
    }
    // a PDB whose first line is an ATOM record keeps that atom
    let p = dir.path().join("two.pdb");
    std::fs::write(
        &p,
        "\u{FEFF}ATOM      1  CA  LYS A   1     111.252  98.373  98.187\n\
         ATOM      2  CA  VAL A   2     111.203 101.742  96.430\nEND\n",
    )
    .unwrap();
    let s = io::open_system(None, &p).unwrap();
    assert_eq!(s.topology.len(), 2);
    assert_eq!(frame(&*s.trajectory, 0).positions[0], [111.252, 98.373, 98.187]);
}

#[test]
fn a_topology_and_a_trajectory_of_different_systems_are_refused() {
    // adk_open.pdb and adk_oplsaa.gro are different systems: open_system must refuse the pairing.
    let err = io::open_system(Some(&data("adk_oplsaa.gro")), &data("adk_open.pdb")).err().unwrap();
    assert!(err.to_string().contains("atom counts differ"), "{err}");
}

#[test]
fn a_pdb_topology_names_the_atoms_of_a_dcd_trajectory_in_its_order() {
    // adk_open.pdb names the 3,341 atoms of adk_dims.dcd: atom k takes the name of the k-th ATOM
    // record (columns 13–16), read here straight from the text
    let system = io::open_system(Some(&data("adk_open.pdb")), &data("adk_dims.dcd")).unwrap();
    let text = std::fs::read_to_string(data("adk_open.pdb")).unwrap();
    let names: Vec<&str> = text
        .lines()
        .filter(|l| l.starts_with("ATOM  ") || l.starts_with("HETATM"))
        .map(|l| l.get(12..16).unwrap().trim())
        .collect();
    assert_eq!(names.len(), 3341);
    assert_eq!(system.topology.len(), names.len());
    assert_eq!(system.trajectory.atom_count(), names.len());
    assert_eq!(system.trajectory.frame_count(), 98);
    for (k, (atom, name)) in system.topology.atoms.iter().zip(&names).enumerate() {
        assert_eq!(atom.name, *name, "atom {k}");
    }
}

/// An extended XYZ whose only property is `pos` has atom lines as short as `0 0 0`: 6 bytes, not
/// the 8 of `X 0 0 0`, which the count check once took as the shortest, refusing 100 such atoms as
/// more than the file could hold.
#[test]
fn an_extended_xyz_of_positions_alone_reads() {
    let dir = temp_dir("xyz-pos");
    let path = dir.path().join("pos.xyz");
    let mut text = String::new();
    for frame in 0..2 {
        text.push_str("100\nProperties=pos:R:3\n");
        for i in 0..100 {
            text.push_str(&format!("{} {frame} 0\n", i % 10));
        }
    }
    std::fs::write(&path, &text).unwrap();
    let r = io::open_trajectory(&path).unwrap();
    assert_eq!((r.atom_count(), r.frame_count()), (100, 2));
    let mut f = Frame::default();
    r.read_frame(1, &mut f).unwrap();
    assert_eq!(f.positions[37], [7.0, 1.0, 0.0]);
    // a last frame one atom line short is still found out: frame 0 is kept, and the warning names
    // the line of frame 1's count (line 103)
    std::fs::write(&path, text.replacen("9 1 0\n", "", 1)).unwrap();
    let r = io::open_trajectory(&path).unwrap();
    assert_eq!(r.frame_count(), 1);
    let warned = r.warnings().join("\n");
    assert!(warned.contains("cut short") && warned.contains("pos.xyz:103)"), "{warned}");
}

/// VMD writes a trajectory as PDB blocks each ended by `END`, with no `MODEL` records (as chemfiles
/// reads them): each block is a frame. The first 30 atoms of adk_open.pdb in three blocks, moved by
/// 1 Å along x from one to the next; it once read as one frame, without a warning.
#[test]
fn pdb_blocks_ended_by_end_are_frames() {
    let source = std::fs::read_to_string(data("adk_open.pdb")).unwrap();
    let atoms: Vec<&str> = source.lines().filter(|l| l.starts_with("ATOM  ")).take(30).collect();
    let x0: f64 = atoms[0][30..38].trim().parse().unwrap();
    let mut text = String::new();
    for k in 0..3 {
        text.push_str("CRYST1   60.000   60.000   60.000  90.00  90.00  90.00 P 1           1\n");
        for line in &atoms {
            let x: f64 = line[30..38].trim().parse().unwrap();
            text.push_str(&format!("{}{:8.3}{}\n", &line[..30], x + k as f64, &line[38..]));
        }
        text.push_str("END\n");
    }
    let dir = temp_dir("pdb-end");
    let path = dir.path().join("vmd.pdb");
    std::fs::write(&path, &text).unwrap();
    let r = io::open_trajectory(&path).unwrap();
    assert_eq!((r.atom_count(), r.frame_count()), (30, 3));
    assert!(r.warnings().is_empty(), "{:?}", r.warnings());
    for k in 0..3 {
        let mut f = Frame::default();
        r.read_frame(k, &mut f).unwrap();
        assert!((f64::from(f.positions[0][0]) - (x0 + k as f64)).abs() < 1e-4, "frame {k}: {:?}", f.positions[0]);
    }
    assert_eq!(io::read_topology(&path).unwrap().len(), 30);
}

/// A CRYST1 record whose angles no three vectors make gives no cell, and says so, naming its line
/// (1HVR's record with its angles made 10°, 10° and 170°: it once gave a cell with c = 943.5 Å, and
/// then none, silently). The placeholder 1 Å cube of NMR files gives none without a word.
#[test]
fn an_impossible_cryst1_is_no_cell_and_a_warning_naming_its_line() {
    let text = std::fs::read_to_string(data("1hvr.pdb")).unwrap();
    let line = text.lines().position(|l| l.starts_with("CRYST1")).unwrap() + 1;
    let record = text.lines().nth(line - 1).unwrap();
    let impossible = format!("{}  10.00  10.00 170.00{}", &record[..33], &record[54..]);
    let dir = temp_dir("cryst1");
    let path = dir.path().join("impossible.pdb");
    std::fs::write(&path, text.replacen(record, &impossible, 1)).unwrap();
    let r = io::open_trajectory(&path).unwrap();
    let mut f = Frame::default();
    r.read_frame(0, &mut f).unwrap();
    assert_eq!(f.cell, None);
    let warned = r.warnings().join("\n");
    assert!(warned.contains("CRYST1") && warned.contains(&format!("impossible.pdb:{line})")), "{warned}");
    // the intact file has its cell and no such warning; the NMR ensemble's placeholder, no word
    let intact = io::open_trajectory(&data("1hvr.pdb")).unwrap();
    assert!(intact.warnings().iter().all(|w| !w.contains("CRYST1")), "{:?}", intact.warnings());
    let nmr = io::open_trajectory(&data("nmr_neopetrosiamide.pdb")).unwrap();
    assert!(nmr.warnings().iter().all(|w| !w.contains("CRYST1")), "{:?}", nmr.warnings());
}

#[test]
fn the_names_of_every_format_are_held_without_an_allocation_each() {
    // a million atoms were three million small allocations (≈ 160 bytes an atom, `info` on the
    // adk system tiled 21 times took 224 MB); the names are now held in place
    for file in ["adk_oplsaa.gro", "1hvr.pdb", "2r9r-1b.xyz", "albite_triclinic.dump", "nmr_neopetrosiamide.pdb"] {
        let top = io::read_topology(&data(file)).unwrap();
        assert!(top.len() > 10, "{file}");
        let named = top.atoms.iter().filter(|a| !a.name.is_empty()).count();
        assert!(named == top.len(), "{file}: {named} of {} atoms named", top.len());
        for (i, a) in top.atoms.iter().enumerate() {
            for (field, n) in [("name", &a.name), ("residue name", &a.residue_name), ("chain", &a.chain)] {
                assert!(!n.is_heap_allocated(), "{file}: atom {i}'s {field} {n:?} is allocated");
            }
        }
    }
    assert!(std::mem::size_of::<io::Atom>() <= 88, "an atom takes {} bytes", std::mem::size_of::<io::Atom>());
}

#[test]
fn a_flat_box_is_no_cell() {
    // a GRO box with a length of zero spans no volume: no molecule can be made whole in it, and
    // it drew as a flat cell; it is now no cell, as a box of zeros is
    let dir = temp_dir("flat-box");
    let text = std::fs::read_to_string(data("two_water_gro_multiframe.gro")).unwrap();
    let square = "  10.00000  10.00000  10.00000";
    assert!(text.contains(square));
    let read = |replacement: &str| {
        let path = dir.path().join("box.gro");
        std::fs::write(&path, text.replacen(square, replacement, 1)).unwrap();
        let r = io::open_trajectory(&path).unwrap();
        (frame(r.as_ref(), 0).cell, frame(r.as_ref(), 1).cell)
    };
    let (first, second) = read(square);
    assert_eq!(first, Some([[100.0, 0.0, 0.0], [0.0, 100.0, 0.0], [0.0, 0.0, 100.0]]));
    assert!(second.is_some());
    // the other frames keep theirs
    assert_eq!(read("  10.00000   0.00000  10.00000"), (None, second));
    // three vectors in a plane: c = a + b
    assert_eq!(read("  10.00000  10.00000   0.00000 0 0 0 0 10.00000 10.00000"), (None, second));
    // a negative length is a left-handed cell, still a lattice
    assert!(read("  10.00000 -10.00000  10.00000").0.is_some());
}

/// LAMMPS writes `ITEM: UNITS` (in the first frame) and `ITEM: TIME` before `ITEM: TIMESTEP`
/// (`dump_modify units yes time yes`): such a dump reads as the same frames, its times in ps from
/// the units' (fs under `real`).
#[test]
fn lammps_units_and_time_items_come_before_the_timestep() {
    let dir = temp_dir("lammps-units");
    let plain = std::fs::read_to_string(data("image_vf.lammpstrj")).unwrap();
    let want = lammps::LammpsDumpReader::open(&data("image_vf.lammpstrj")).unwrap();
    // (style, Å per length, ps per time, warned): LAMMPS's `units` command
    for (style, to_a, to_ps, warned) in [
        ("real", 1.0, 1e-3, false),
        ("nano", 10.0, 1e3, false),
        ("electron", 0.529177210544, 1e-3, false),
        ("lj", 1.0, 1.0, true),
    ] {
        let mut dump = String::new();
        for (k, frame) in plain.split("ITEM: TIMESTEP").skip(1).enumerate() {
            if k == 0 {
                dump.push_str(&format!("ITEM: UNITS\n{style}\n"));
            }
            dump.push_str(&format!("ITEM: TIME\n{}\nITEM: TIMESTEP{frame}", 500.0 * k as f64));
        }
        let path = dir.path().join(format!("{style}.lammpstrj"));
        std::fs::write(&path, &dump).unwrap();
        let r = lammps::LammpsDumpReader::open(&path).unwrap();
        assert_eq!(r.frame_count(), 3, "{style}");
        // reduced units are a note, not a problem of the file: a check of it passes
        assert!(r.warnings().is_empty(), "{style}: {:?}", r.warnings());
        match warned {
            false => assert!(r.notes().is_empty(), "{style}: {:?}", r.notes()),
            true => assert!(
                r.notes().len() == 1
                    && r.notes()[0].contains("reduced units")
                    && r.notes()[0].contains("not converted"),
                "{style}: {:?}",
                r.notes()
            ),
        }
        let check = std::process::Command::new(env!("CARGO_BIN_EXE_atomcast"))
            .args(["info", "--check"])
            .arg(&path)
            .output()
            .unwrap();
        let said = String::from_utf8_lossy(&check.stdout);
        assert!(check.status.success(), "{style}: {said}{}", String::from_utf8_lossy(&check.stderr));
        assert_eq!(said.contains("reduced units"), warned, "{style}: the note is shown: {said}");
        if style == "nano" {
            // a length that fits f32 in nm but not in Å is refused at its line, not read as infinite
            let far = dump.replacen("\n1 0 1 0 4.99944 ", "\n1 0 1 0 1e38 ", 1);
            assert_ne!(far, dump);
            let at = dir.path().join("far.lammpstrj");
            std::fs::write(&at, &far).unwrap();
            let err = lammps::LammpsDumpReader::open(&at).unwrap().read_frame(0, &mut Frame::default()).unwrap_err();
            assert!(err.to_string().contains("does not fit a 32-bit float"), "{err}");
        }
        // the file's numbers times the factor, rounded once (to within f32's last bit of the
        // rounded numbers times it)
        let close = |u: f32, v: f32| (f64::from(u) - f64::from(v) * to_a).abs() <= 1e-6 * f64::from(u).abs();
        for i in 0..3 {
            let (mut a, mut b) = (Frame::default(), Frame::default());
            r.read_frame(i, &mut a).unwrap();
            want.read_frame(i, &mut b).unwrap();
            let near = a.positions.iter().flatten().zip(b.positions.iter().flatten()).all(|(&u, &v)| close(u, v));
            assert!(near && a.positions.len() == b.positions.len(), "{style} {i}: {:?} {:?}", a.positions, b.positions);
            assert_eq!((a.step, a.time), (b.step, Some(500.0 * i as f64 * to_ps)), "{style} {i}");
            let (ca, cb) = (a.cell.unwrap(), b.cell.unwrap());
            for (u, v) in ca.iter().flatten().zip(cb.iter().flatten()) {
                assert!(
                    (f64::from(*u) - f64::from(*v) * to_a).abs() <= 1e-6 * f64::from(*u).abs(),
                    "{style} {i}: {ca:?} {cb:?}"
                );
            }
        }
    }
}

/// A PDB's insertion code (column 27) is kept: residue 82A after 82 is another residue, in
/// `same residue as` and on the panel's line for a picked atom.
#[test]
fn pdb_insertion_codes_part_residues_of_one_number() {
    let dir = temp_dir("icode");
    let path = dir.path().join("kabat.pdb");
    let mut text = String::new();
    for (serial, (name, code)) in [("N", ' '), ("CA", ' '), ("N", 'A'), ("CA", 'A')].iter().enumerate() {
        text.push_str(&format!(
            "ATOM  {:>5} {:<4} GLY H  82{code}   {:>8.3}{:>8.3}{:>8.3}  1.00  0.00           {}\n",
            serial + 1,
            format!(" {name}"),
            serial as f64 * 20.0,
            0.0,
            0.0,
            &name[..1]
        ));
    }
    text.push_str("END\n");
    std::fs::write(&path, text).unwrap();
    let system = io::open_system(None, &path).unwrap();
    let codes: Vec<Option<char>> =
        system.topology.atoms.iter().map(|a| a.insertion_code.map(|c| char::from(c.get()))).collect();
    assert_eq!(codes, [None, None, Some('A'), Some('A')]);
    let f = frame(system.trajectory.as_ref(), 0);
    let same =
        atomcast::select::Selection::parse("same residue as index 2", &system.topology, &f.positions, None).unwrap();
    assert_eq!(same.atoms(), [2, 3]);
    let line = atomcast::app::panel::describe_atom(&system.topology, 2, [0.0; 3]);
    assert!(line.contains("GLY 82A"), "{line}");
}

/// A pipe named as a file is refused at once: opening it waited for a writer for ever.
#[test]
fn a_pipe_is_refused_not_waited_on() {
    let dir = temp_dir("fifo");
    let fifo = dir.path().join("pipe.gro");
    assert!(std::process::Command::new("mkfifo").arg(&fifo).status().unwrap().success());
    let e = io::open_system(None, &fifo).err().expect("a pipe was opened");
    assert!(e.to_string().contains("not a file") && e.to_string().contains("pipe.gro"), "{e}");
}
