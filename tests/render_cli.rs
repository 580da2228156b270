//! `atomcast render` end to end: the PNG it writes has the fitted default camera of DESIGN.md §3
//! exactly (checked against the f64 reference), `--radius vdw:0.5` halves the van der Waals radii,
//! `--depth-cue` blends toward the background with depth as its formula says, `--color spectrum`
//! ramps along the residues drawn, `--color beta` along the temperature factors the file gives,
//! `--antialias` averages an image drawn larger,
//! `--select` draws its atoms alone, `--frames` writes a folder of numbered PNGs, a file
//! without elements is coloured by atom type, and bad input is an error naming the file.

#![allow(clippy::unwrap_used)] // unwrap is fine in tests, helpers included

use std::path::{Path, PathBuf};
use std::process::Command;

use atomcast::camera::Camera;
use atomcast::io::{self, Frame};
use atomcast::reference::{self, Shape};
use glam::DVec3;

fn data(name: &str) -> PathBuf {
    Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/../shared/data")).join(name)
}

fn atomcast() -> Command {
    Command::new(env!("CARGO_BIN_EXE_atomcast"))
}

/// A fresh folder under the system temp folder, removed when the guard drops (a panic included).
fn temp(tag: &str) -> tempfile::TempDir {
    tempfile::Builder::new().prefix(&format!("atomcast-render-cli-{tag}-")).tempdir().unwrap()
}

fn read_png(path: &Path) -> (u32, u32, Vec<u8>) {
    let decoder = png::Decoder::new(std::io::BufReader::new(std::fs::File::open(path).unwrap()));
    let mut reader = decoder.read_info().unwrap();
    let mut buf = vec![0; reader.output_buffer_size().unwrap()];
    let info = reader.next_frame(&mut buf).unwrap();
    assert_eq!(info.color_type, png::ColorType::Rgba);
    buf.truncate(info.buffer_size());
    (info.width, info.height, buf)
}

/// `atomcast render FILE ARGS -o OUT`, which must succeed: the RGBA pixels of OUT.
fn rendered(file: &Path, args: &[&str], out: &Path) -> (u32, u32, Vec<u8>) {
    let o = atomcast().arg("render").arg(file).args(args).arg("-o").arg(out).output().unwrap();
    assert!(o.status.success(), "{args:?}: {}", String::from_utf8_lossy(&o.stderr));
    read_png(out)
}

#[test]
fn default_view_is_the_fitted_camera_exactly() {
    let dir = temp("fit");
    let out = dir.path().join("v2.png");
    let status = atomcast()
        .args(["render", data("1hvr.pdb").to_str().unwrap(), "--shader", "v2", "--size", "400x300", "-o"])
        .arg(&out)
        .status()
        .unwrap();
    assert!(status.success());
    let (w, h, rgba) = read_png(&out);
    assert_eq!((w, h), (400, 300));

    let system = io::open_system(None, &data("1hvr.pdb")).unwrap();
    let mut frame = Frame::default();
    system.trajectory.read_frame(0, &mut frame).unwrap();
    let (lo, hi) = frame.bounding_box().unwrap();
    let cam = Camera::fit(DVec3::from(lo.map(f64::from)), DVec3::from(hi.map(f64::from)), 1.2, 400.0 / 300.0);
    let n = frame.positions.len();
    let reference =
        reference::cast(&cam, w, h, &reference::centres_of(&frame.positions), Shape::Spheres(&vec![1.2; n]));
    let drawn: Vec<bool> = rgba.chunks_exact(4).map(|p| p[0] > 0 || p[1] > 0 || p[2] > 0).collect();
    let (mut either, mut both) = (0, 0);
    for (d, hit) in drawn.iter().zip(&reference.hits) {
        either += usize::from(*d || hit.is_some());
        both += usize::from(*d && hit.is_some());
    }
    assert!(either > 5000);
    assert!(both as f64 / either as f64 >= 0.999, "{both} of {either} pixels agree with the fitted reference");
}

/// `--radius vdw:0.5` draws the van der Waals radii at half their size, as VMD's sphere scale does:
/// v2's discs of the render against the f64 reference cast of spheres of half each element's
/// radius, in the view fitted to those radii. At full size they would cover far more pixels.
#[test]
fn scaled_van_der_waals_radii_match_the_reference() {
    let dir = temp("vdw-scale");
    let out = dir.path().join("half.png");
    let o = atomcast()
        .args(["render", data("1hvr.pdb").to_str().unwrap(), "--shader", "v2", "--size", "400x300"])
        .args(["--radius", "vdw:0.5", "-o"])
        .arg(&out)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let (w, h, rgba) = read_png(&out);

    let system = io::open_system(None, &data("1hvr.pdb")).unwrap();
    let mut frame = Frame::default();
    system.trajectory.read_frame(0, &mut frame).unwrap();
    let half: Vec<f64> = system.topology.atoms.iter().map(|a| 0.5 * f64::from(a.element.vdw_radius())).collect();
    let largest = half.iter().copied().fold(0.0, f64::max);
    let (lo, hi) = frame.bounding_box().unwrap();
    let cam = Camera::fit(DVec3::from(lo.map(f64::from)), DVec3::from(hi.map(f64::from)), largest, 400.0 / 300.0);
    let centres = reference::centres_of(&frame.positions);
    let reference = reference::cast(&cam, w, h, &centres, Shape::Spheres(&half));
    let full: Vec<f64> = half.iter().map(|r| 2.0 * r).collect();
    let at_full = reference::cast(&cam, w, h, &centres, Shape::Spheres(&full));
    let drawn: Vec<bool> = rgba.chunks_exact(4).map(|p| p[0] > 0 || p[1] > 0 || p[2] > 0).collect();
    // the pixels either image covers, and the share of them both cover
    let agreement = |hits: &[Option<reference::Hit>]| {
        let (mut either, mut both) = (0, 0);
        for (d, hit) in drawn.iter().zip(hits) {
            either += usize::from(*d || hit.is_some());
            both += usize::from(*d && hit.is_some());
        }
        (either, both as f64 / either.max(1) as f64)
    };
    let (either, share) = agreement(&reference.hits);
    assert!(either > 5000 && share >= 0.999, "{share} of {either} pixels agree with the half-size reference");
    let (_, at_full_share) = agreement(&at_full.hits);
    assert!(at_full_share < 0.9, "{at_full_share} of the pixels agree with full-size radii too");
    // a radius beyond any atom's (the shaders' f32 overflowed from 1e9 Å) is refused too
    for bad in ["vdw:0", "vdw:x", "vdw:-1", "1.2:3", "1e10", "1000.1", "vdw:101", "inf", "nan", "1e-46", "1e-7"] {
        let o = atomcast().arg("render").arg(data("1hvr.pdb")).args(["--radius", bad, "-o"]).arg(&out).output();
        let o = o.unwrap();
        let e = String::from_utf8_lossy(&o.stderr);
        assert!(!o.status.success() && e.contains(bad), "{bad}: {e}");
    }
}

/// `--depth-cue=0.6` on white blends each lit pixel toward the background by 0.6 × its depth's
/// share of the atoms' depth: from the front of their bounding box (grown by the radius), as the
/// camera sees it, to its back. Each pixel of the cued image is the uncued image's blended so, at
/// the depth the f64 reference finds along that pixel's ray. `--depth-cue=1.5` is refused.
#[test]
fn the_depth_cue_blends_toward_the_background_with_depth() {
    let dir = temp("depth-cue");
    let pdb = data("adk_open.pdb");
    let (w, h) = (400u32, 300u32);
    let render = |name: &str, extra: &[&str]| {
        let out = dir.path().join(name);
        let o = atomcast()
            .arg("render")
            .arg(&pdb)
            .args(["--size", "400x300", "--background", "1,1,1"])
            .args(extra)
            .arg("-o")
            .arg(&out)
            .output()
            .unwrap();
        assert!(o.status.success(), "{extra:?}: {}", String::from_utf8_lossy(&o.stderr));
        read_png(&out).2
    };
    let plain = render("plain.png", &[]);
    let cued = render("cued.png", &["--depth-cue=0.6"]);
    assert_eq!(render("zero.png", &["--depth-cue=0"]), plain, "a cue of strength 0 changes nothing");

    let system = io::open_system(None, &pdb).unwrap();
    let mut frame = Frame::default();
    system.trajectory.read_frame(0, &mut frame).unwrap();
    let (lo, hi) = frame.bounding_box().unwrap();
    let (lo, hi) = (DVec3::from(lo.map(f64::from)), DVec3::from(hi.map(f64::from)));
    let cam = Camera::fit(lo, hi, 1.2, f64::from(w) / f64::from(h));
    let forward = cam.forward();
    let depths: Vec<f64> = (0..8)
        .map(|k| {
            let pick = |bit: usize, a: f64, b: f64| if k & bit == 0 { a - 1.2 } else { b + 1.2 };
            let corner = DVec3::new(pick(1, lo.x, hi.x), pick(2, lo.y, hi.y), pick(4, lo.z, hi.z));
            (corner - cam.eye).dot(forward)
        })
        .collect();
    let start = depths.iter().copied().fold(f64::INFINITY, f64::min).max(0.0);
    let end = depths.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    let n = frame.positions.len();
    let reference =
        reference::cast(&cam, w, h, &reference::centres_of(&frame.positions), Shape::Spheres(&vec![1.2; n]));
    let (mut checked, mut off, mut shares) = (0, 0, Vec::new());
    for y in 0..h {
        for x in 0..w {
            let Some(hit) = reference.at(x, y) else { continue };
            let i = ((y * w + x) * 4) as usize;
            let (p, c) = (&plain[i..i + 3], &cued[i..i + 3]);
            if p == [255, 255, 255] {
                continue; // an edge pixel the reference hits and the image does not
            }
            let (origin, ray) = cam.pixel_ray(x, y, w, h);
            let z = (origin + ray * hit.t - cam.eye).dot(forward);
            let share = 0.6 * ((z - start) / (end - start)).clamp(0.0, 1.0);
            shares.push(share);
            checked += 1;
            let expected = p.iter().map(|&v| f64::from(v) * (1.0 - share) + 255.0 * share);
            if expected.zip(c).any(|(e, &v)| (e - f64::from(v)).abs() > 2.0) {
                off += 1;
            }
        }
    }
    shares.sort_by(f64::total_cmp);
    let spread = shares.last().unwrap() - shares.first().unwrap();
    assert!(checked > 5000 && spread > 0.2, "{checked} pixels, blends from {shares:?}");
    assert!(off as f64 <= 0.002 * checked as f64, "{off} of {checked} pixels off the depth cue's blend");
    let o = atomcast().arg("render").arg(&pdb).args(["--depth-cue=1.5", "-o"]).arg(dir.path().join("x.png")).output();
    let o = o.unwrap();
    let e = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success() && e.contains("1.5"), "{e}");
}

/// `--select` draws only the atoms it names, in the fitted view of those atoms: HIV protease's
/// chain B alone against the f64 reference cast over the chain B atoms that the test finds itself
/// (column 22 of the PDB file's ATOM and HETATM records).
#[test]
fn a_selection_draws_its_atoms_alone_in_their_fitted_view() {
    let dir = temp("select");
    let out = dir.path().join("chain_b.png");
    let pdb = data("1hvr.pdb");
    let status = atomcast()
        .arg("render")
        .arg(&pdb)
        .args(["--select", "chain B", "--shader", "v2", "--size", "400x300", "-o"])
        .arg(&out)
        .status()
        .unwrap();
    assert!(status.success());
    let (w, h, rgba) = read_png(&out);
    let text = std::fs::read_to_string(&pdb).unwrap();
    let chains: Vec<u8> =
        text.lines().filter(|l| l.starts_with("ATOM") || l.starts_with("HETATM")).map(|l| l.as_bytes()[21]).collect();
    let system = io::open_system(None, &pdb).unwrap();
    let mut frame = Frame::default();
    system.trajectory.read_frame(0, &mut frame).unwrap();
    assert_eq!(chains.len(), frame.positions.len());
    let chain_b: Vec<[f32; 3]> =
        frame.positions.iter().zip(&chains).filter(|&(_, &c)| c == b'B').map(|(p, _)| *p).collect();
    assert_eq!(chain_b.len(), 922);
    let only_b = Frame { positions: chain_b.clone(), ..Frame::default() };
    let (lo, hi) = only_b.bounding_box().unwrap();
    let cam = Camera::fit(DVec3::from(lo.map(f64::from)), DVec3::from(hi.map(f64::from)), 1.2, 400.0 / 300.0);
    let reference = reference::cast(&cam, w, h, &reference::centres_of(&chain_b), Shape::Spheres(&vec![1.2; 922]));
    let drawn: Vec<bool> = rgba.chunks_exact(4).map(|p| p[0] > 0 || p[1] > 0 || p[2] > 0).collect();
    let (mut either, mut both) = (0, 0);
    for (d, hit) in drawn.iter().zip(&reference.hits) {
        either += usize::from(*d || hit.is_some());
        both += usize::from(*d && hit.is_some());
    }
    assert!(either > 5000, "{either}");
    assert!(both as f64 / either as f64 >= 0.999, "{both} of {either} pixels agree with chain B's reference");

    // an expression that makes no sense, or matches nothing, is an error that says so
    let run = |select: &str| {
        let o =
            atomcast().arg("render").arg(&pdb).args(["--select", select, "-o"]).arg(dir.path().join("x.png")).output();
        let o = o.unwrap();
        assert!(!o.status.success(), "{select} must fail");
        String::from_utf8_lossy(&o.stderr).into_owned()
    };
    let e = run("chain B and");
    assert!(e.contains("selection `chain B and`: at the end"), "{e}");
    let e = run("chain B or colour red");
    assert!(e.contains("`colour` at column 12: unknown word"), "{e}");
    let e = run("chain Q");
    assert!(e.contains("matches none of the 1890 atoms of") && e.contains("1hvr.pdb"), "{e}");
    assert!(!dir.path().join("x.png").exists(), "no image for a bad selection");
}

/// `--frames` writes a folder of PNGs numbered in the order drawn (as VMD's movie maker and
/// PyMOL's `mpng` do, so that `ffmpeg -i %06d.png` runs through them): frames 0 and 45 are
/// 000000.png and 000001.png, backward the other way round, each the image `--frame` draws. A
/// folder that holds more numbered images than the film wrote is said to, and a file in the
/// folder's place is named as such.
#[test]
fn frames_option_writes_pngs_numbered_in_the_order_drawn() {
    let dir = temp("frames");
    let out = dir.path().join("movie");
    let render = |frames: &[&str], out: &Path| {
        let o = atomcast()
            .arg("render")
            .arg(data("adk_open.pdb"))
            .arg(data("adk_dims.dcd"))
            .args(frames)
            .args(["--shader", "v3", "--size", "160x120", "--background", "0.2,0.4,0.6"])
            // one camera for all (a film is fitted to its first frame, `--frame` to its own)
            .args(["--eye", "-2,6,130", "--target", "-2,6,12", "-o"])
            .arg(out)
            .output()
            .unwrap();
        (o.status.code(), String::from_utf8_lossy(&o.stderr).into_owned())
    };
    let names = |out: &Path| {
        let mut names: Vec<String> =
            std::fs::read_dir(out).unwrap().map(|e| e.unwrap().file_name().to_string_lossy().into_owned()).collect();
        names.sort();
        names
    };
    assert_eq!(render(&["--frames", "0:90:45"], &out).0, Some(0));
    assert_eq!(names(&out), ["000000.png", "000001.png"]);
    let (_, _, a) = read_png(&out.join("000000.png"));
    let (_, _, b) = read_png(&out.join("000001.png"));
    assert_eq!(&a[..4], &[51, 102, 153, 255], "the corner pixel has the background colour");
    assert_ne!(a, b, "frame 45 is not frame 0");
    let single = dir.path().join("45.png");
    assert_eq!(render(&["--frame", "45"], &single).0, Some(0));
    assert!(read_png(&single).2 == b, "the film's second image is frame 45's");
    let back = dir.path().join("back");
    assert_eq!(render(&["--frames", "45::-45"], &back).0, Some(0));
    assert_eq!(names(&back), ["000000.png", "000001.png"]);
    assert!(read_png(&back.join("000000.png")).2 == b && read_png(&back.join("000001.png")).2 == a);
    // a shorter film into the first folder: the image it did not write is said to be there
    let (code, err) = render(&["--frames", "0:1"], &out);
    assert_eq!(code, Some(0), "{err}");
    assert!(err.contains("also holds 1 numbered PNG that this film did not write (000001.png to 000001.png)"), "{err}");
    let file = dir.path().join("afile");
    std::fs::write(&file, b"").unwrap();
    let (code, err) = render(&["--frames", "0:2"], &file);
    assert_eq!(code, Some(1));
    assert!(err.contains("afile is a file, not a folder"), "{err}");
}

/// A film over a frame that cannot be read ends at that frame, naming it and the images written
/// before it (each whole: an image is written beside its name and renamed, so no `.partial` or
/// cut PNG is left).
#[test]
fn a_film_over_a_damaged_frame_names_it_and_the_images_before_it() {
    let dir = temp("film-damage");
    let src = std::fs::read(data("adk_dims.dcd")).unwrap();
    // DCD frames without a cell: X, Y and Z records of 3,341 floats, after the header
    let frame_len = 3 * (4 * 3341 + 8);
    let frame2 = src.len() - 96 * frame_len;
    let mut damaged = src.clone();
    damaged[frame2 + 4..frame2 + 8].copy_from_slice(&f32::NAN.to_le_bytes());
    let dcd = dir.path().join("nan.dcd");
    std::fs::write(&dcd, &damaged).unwrap();
    let out = dir.path().join("film");
    let o = atomcast()
        .arg("render")
        .arg(data("adk_open.pdb"))
        .arg(&dcd)
        .args(["--frames", "0:5", "--shader", "v3", "--size", "80x60", "-o"])
        .arg(&out)
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(1), "{err}");
    assert!(err.contains("frame 2: ") && err.contains("nan.dcd"), "{err}");
    assert!(err.contains("the 2 frames before it are") && err.contains("000001.png"), "{err}");
    let mut names: Vec<String> =
        std::fs::read_dir(&out).unwrap().map(|e| e.unwrap().file_name().to_string_lossy().into_owned()).collect();
    names.sort();
    assert_eq!(names, ["000000.png", "000001.png"]);
    // a film that starts at the damaged frame names it too, and says no image was written
    let o = atomcast()
        .arg("render")
        .arg(data("adk_open.pdb"))
        .arg(&dcd)
        .args(["--frames", "2:5", "--shader", "v3", "--size", "80x60", "-o"])
        .arg(dir.path().join("film2"))
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(1), "{err}");
    assert!(err.contains("frame 2: ") && err.contains("(no image was written)"), "{err}");
}

/// `render --frames --update-selection` draws at each frame the atoms the selection takes there,
/// with their own colours and radii: frame k of the movie is, to the byte, the image of `render
/// --frame k` (a selection made at frame k), with the same camera. Made once instead, frame 2 shows
/// frame 0's atoms and differs.
#[test]
fn update_selection_draws_each_frame_with_the_atoms_it_takes_there() {
    let dir = temp("update-selection");
    let text = "resid 1 to 30 or (water and same residue as within 4 of resid 1 to 30)";
    let render = |extra: &[&str], out: &Path| {
        let o = atomcast()
            .arg("render")
            .arg(data("adk_oplsaa.gro"))
            .arg(data("adk_oplsaa.xtc"))
            .args(["--select", text, "--radius", "vdw", "--color", "residue", "--size", "240x180"])
            .args(["--eye", "60,40,140", "--target", "60,40,28", "-o"])
            .arg(out)
            .args(extra)
            .output()
            .unwrap();
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    };
    let (movie, fixed) = (dir.path().join("movie"), dir.path().join("fixed"));
    render(&["--frames", "0:3", "--update-selection"], &movie);
    render(&["--frames", "0:3"], &fixed);
    for k in 0..3 {
        let single = dir.path().join(format!("single{k}.png"));
        render(&["--frame", &k.to_string()], &single);
        let (_, _, want) = read_png(&single);
        let (_, _, got) = read_png(&movie.join(format!("{k:06}.png")));
        assert!(got == want, "frame {k}: the movie's image is that of the selection made at frame {k}");
    }
    let (_, _, a) = read_png(&movie.join("000002.png"));
    let (_, _, b) = read_png(&fixed.join("000002.png"));
    assert!(a != b, "made once, at frame 0, the selection draws other atoms at frame 2");
}

#[test]
fn bad_input_is_an_error_naming_the_file() {
    let dir = temp("bad");
    let pdb = data("adk_open.pdb");
    let run = |extra: &[&str]| {
        let o =
            atomcast().arg("render").arg(&pdb).args(extra).arg("-o").arg(dir.path().join("x.png")).output().unwrap();
        assert!(!o.status.success(), "{extra:?} must fail");
        String::from_utf8_lossy(&o.stderr).into_owned()
    };
    let e = run(&["--frame", "7"]);
    assert!(e.contains("frame 7") && e.contains("adk_open.pdb"), "{e}");
    let e = run(&["--shader-dir", dir.path().join("none").to_str().unwrap()]);
    assert!(e.contains("not a folder") && e.contains("none"), "{e}");
    std::fs::create_dir_all(dir.path().join("empty")).unwrap();
    let e = run(&["--shader-dir", dir.path().join("empty").to_str().unwrap()]);
    assert!(e.contains("holds none of the shader folders") && e.contains("empty"), "{e}");
    let e = run(&["--radius", "big"]);
    assert!(e.contains("big"), "{e}");
    // a shader folder whose v2 does not compile: v2 is refused, naming the file; v4 and best,
    // which it leaves as built in, still draw (every version was compiled, and any error stopped all)
    let broken = dir.path().join("broken");
    std::fs::create_dir_all(broken.join("v2")).unwrap();
    for file in ["VertexShader.vert", "FragmentShader.frag"] {
        let text =
            std::fs::read_to_string(Path::new(env!("CARGO_MANIFEST_DIR")).join("shaders/v2").join(file)).unwrap();
        let text = if file.ends_with(".frag") { format!("{text}\nnot glsl;\n") } else { text };
        std::fs::write(broken.join("v2").join(file), text).unwrap();
    }
    let e = run(&["--shader", "v2", "--shader-dir", broken.to_str().unwrap()]);
    assert!(e.contains("v2") && e.contains("FragmentShader.frag"), "{e}");
    for version in ["v4", "best"] {
        let out = dir.path().join(format!("{version}.png"));
        let o = atomcast()
            .arg("render")
            .arg(&pdb)
            .args(["--size", "64x48", "--shader", version, "--shader-dir", broken.to_str().unwrap(), "-o"])
            .arg(&out)
            .output()
            .unwrap();
        assert!(o.status.success(), "{version}: {}", String::from_utf8_lossy(&o.stderr));
    }
}

/// `--light` is the panel's light: the default written out, or scaled by any factor, draws the same
/// bytes; intensity 0
/// leaves the ambient term alone, one flat colour per element (a handful of colours where the
/// lit spheres have thousands of shades); a zero direction or a wrong count is refused.
#[test]
fn the_light_option_sets_the_direction_and_intensity_of_best() {
    let dir = temp("light");
    let pdb = data("adk_open.pdb");
    let render = |name: &str, extra: &[&str]| {
        let out = dir.path().join(name);
        let o = atomcast().arg("render").arg(&pdb).args(["--size", "320x240"]).args(extra).arg("-o").arg(&out).output();
        let o = o.unwrap();
        assert!(o.status.success(), "{extra:?}: {}", String::from_utf8_lossy(&o.stderr));
        read_png(&out).2
    };
    let colours = |rgba: &[u8]| -> std::collections::BTreeSet<[u8; 3]> {
        rgba.chunks_exact(4).map(|p| [p[0], p[1], p[2]]).filter(|p| *p != [0, 0, 0]).collect()
    };
    let default = render("default.png", &[]);
    assert_eq!(render("written.png", &["--light", "-0.4,0.6,1,1"]), default);
    assert_eq!(render("three.png", &["--light", "-0.4,0.6,1"]), default, "intensity 1 where left out");
    // only the direction counts: the default's scaled by 2⁻⁷⁰ or 2⁷⁰ (exactly, in f32), whose
    // squared length f32 cannot hold (the shaders' `normalize` gave NaN and 0: black holes)
    for scaled in [
        "-3.3881318395042993e-22,5.082197885474194e-22,8.470329472543003e-22",
        "-4.7223665532383894e20,7.083550005779445e20,1.1805916207174113e21",
    ] {
        for shader in ["best", "v4"] {
            let reference = render(&format!("{shader}.png"), &["--shader", shader]);
            assert!(render("scaled.png", &["--light", scaled, "--shader", shader]) == reference, "{shader}: {scaled}");
        }
    }
    let (lit, flat) = (colours(&default).len(), colours(&render("flat.png", &["--light", "0,0,1,0"])).len());
    assert!(lit > 500 && (1..=8).contains(&flat), "{lit} shades lit, {flat} colours at intensity 0");
    for bad in ["0,0,0", "1,2", "1,2,3,-1", "a,b,c"] {
        let o = atomcast().arg("render").arg(&pdb).args(["--light", bad, "-o"]).arg(dir.path().join("x.png")).output();
        let o = o.unwrap();
        let e = String::from_utf8_lossy(&o.stderr);
        assert!(!o.status.success() && e.contains(bad) && e.contains("light"), "{bad}: {e}");
    }
}

/// The distinct colours of the drawn pixels (anything but the black background) of one render of
/// `atomcast render INPUTS ARGS -o OUT`, which must succeed; what it logged at info level.
fn render_ok(inputs: &[PathBuf], args: &[&str], out: &Path) -> String {
    let mut command = atomcast();
    command.env("RUST_LOG", "atomcast=info").arg("render").args(inputs).args(args).arg("-o").arg(out);
    let o = command.output().unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    String::from_utf8_lossy(&o.stderr).into_owned()
}

/// `file` with `extra` arguments, flat-shaded (v2) so that each atom's colour is its own.
fn drawn_colours(file: &str, extra: &[&str], out: &Path) -> std::collections::BTreeMap<[u8; 3], usize> {
    render_ok(&[data(file)], &[&["--shader", "v2", "--size", "320x240"][..], extra].concat(), out);
    let mut colours = std::collections::BTreeMap::new();
    for p in read_png(out).2.chunks_exact(4).filter(|p| p[..3] != [0, 0, 0]) {
        *colours.entry([p[0], p[1], p[2]]).or_insert(0) += 1;
    }
    colours
}

#[test]
fn a_lammps_dump_without_elements_is_coloured_by_type() {
    // image_vf.lammpstrj: a `type` column (two atoms of type 1, five of type 2), no `element`
    let dir = temp("types");
    let by_default = drawn_colours("image_vf.lammpstrj", &[], &dir.path().join("default.png"));
    let by_type = drawn_colours("image_vf.lammpstrj", &["--color", "type"], &dir.path().join("type.png"));
    let by_element = drawn_colours("image_vf.lammpstrj", &["--color", "element"], &dir.path().join("element.png"));
    assert_eq!(by_default, by_type, "the default for a file without elements");
    assert_eq!(by_type.len(), 2, "one colour per type: {by_type:?}");
    assert_eq!(by_element.len(), 1, "every atom the unknown element: {by_element:?}");
    // a protein keeps its element colours by default
    let pdb = drawn_colours("1hvr.pdb", &[], &dir.path().join("pdb.png"));
    assert_eq!(pdb, drawn_colours("1hvr.pdb", &["--color", "element"], &dir.path().join("pdb_element.png")));
    assert!(pdb.len() >= 4, "C, N, O, S at least: {pdb:?}");
    let e = atomcast().args(["render", "--color", "mood", "-o", "x.png"]).arg(data("1hvr.pdb")).output().unwrap();
    assert!(!e.status.success());
    assert!(String::from_utf8_lossy(&e.stderr).contains("`mood` is not element"));
}

/// The ramp's colour at `t` (0–1) as a PNG stores it: the hue from 240° down to 0° at full
/// saturation and value, PyMOL's rainbow, stated here apart from `appearance::rainbow`.
fn rainbow_stop(t: f64) -> [i32; 3] {
    let h = (1.0 - t) * 4.0;
    let x = ((1.0 - (h % 2.0 - 1.0).abs()) * 255.0).round() as i32;
    match h as u32 {
        0 => [255, x, 0],
        1 => [x, 255, 0],
        2 => [0, 255, x],
        3 => [0, x, 255],
        _ => [0, 0, 255],
    }
}

/// `--color spectrum` ramps from blue to red along the residues drawn, as PyMOL's `spectrum`: the
/// 214 residues of adk in flat v2 discs show only the ramp's colours, from near blue (the N
/// terminus) to near red (the C terminus), in more than a hundred shades; a selection of ten
/// residues spans the whole ramp again, in its ten stops (a palette colour would be the whole
/// system's).
#[test]
fn the_spectrum_spans_the_residues_drawn() {
    let dir = temp("spectrum");
    let stop = |t: f64| rainbow_stop(t).map(|v| v as u8);
    let all = drawn_colours("adk_open.pdb", &["--color", "spectrum"], &dir.path().join("all.png"));
    let ramp: std::collections::BTreeSet<[u8; 3]> = (0..214).map(|k| stop(f64::from(k) / 213.0)).collect();
    assert!(
        all.keys().all(|c| ramp.contains(c)),
        "a colour off the ramp: {:?}",
        all.keys().find(|c| !ramp.contains(*c))
    );
    let bluest = all.keys().filter(|c| c[0] == 0 && c[2] == 255).map(|c| c[1]).min();
    let reddest = all.keys().filter(|c| c[0] == 255 && c[2] == 0).map(|c| c[1]).min();
    assert!(bluest < Some(64) && reddest < Some(64) && all.len() > 100, "{} shades, {bluest:?} {reddest:?}", all.len());
    // ten residues: the ramp in ten stops, from blue to red again
    let ten = ["--color", "spectrum", "--select", "resid 101 to 110"];
    let some = drawn_colours("adk_open.pdb", &ten, &dir.path().join("ten.png"));
    let stops: Vec<[u8; 3]> = (0..10).map(|k| stop(f64::from(k) / 9.0)).collect();
    assert!(some.keys().all(|c| stops.contains(c)) && some.len() >= 8, "{some:?}");
    assert!(some.contains_key(&stops[0]) || some.contains_key(&stops[1]), "the blue end: {some:?}");
    assert!(some.contains_key(&stops[9]) || some.contains_key(&stops[8]), "the red end: {some:?}");
}

/// A film's depth cue holds still: `--frames` blends every frame over the depths of the first
/// frame's atoms (it says which), so frame 9 of the film is `--frame 9` with that
/// `--depth-cue-range`, and not `--frame 9` alone, whose cue spans frame 9's own atoms.
#[test]
fn a_films_depth_cue_spans_the_first_frames_atoms() {
    let dir = temp("cue-film");
    // one view for all (`--frame 9` alone fits frame 9; the film fits its first frame)
    let view = ["--eye", "60,40,250", "--target", "60,40,28", "--up", "0,1,0"];
    let shown = [&["--select", "protein", "--whole", "--depth-cue", "--size", "320x240"][..], &view].concat();
    let files = [data("adk_oplsaa.gro"), data("adk_oplsaa.xtc")];
    let run = |extra: &[&str], out: &Path| render_ok(&files, &[&shown[..], extra].concat(), out);
    let film = dir.path().join("film");
    let said = run(&["--frames", "0:10:9"], &film);
    let line = said.lines().find_map(|l| l.split_once("depth cue from ")).map(|(_, r)| r.to_string());
    let line = line.unwrap_or_else(|| panic!("no range said: {said}"));
    assert_eq!(said.matches("depth cue from ").count(), 1, "{said}");
    let (start, rest) = line.split_once(" to ").unwrap();
    let end = rest.split_once(' ').unwrap().0;
    let range = format!("{start},{end}");
    let ninth = read_png(&film.join("000001.png")).2;
    let given = dir.path().join("given.png");
    run(&["--frame", "9", "--depth-cue-range", &range], &given);
    let own = dir.path().join("own.png");
    run(&["--frame", "9"], &own);
    let differ = |a: &[u8], b: &[u8]| a.chunks(4).zip(b.chunks(4)).filter(|(p, q)| p != q).count();
    assert_eq!(differ(&ninth, &read_png(&given).2), 0, "frame 9 of the film and --depth-cue-range {range}");
    assert!(differ(&ninth, &read_png(&own).2) > 1000, "frame 9's own box gives the same cue");
}

/// `--color beta` colours 1HVR by its temperature factors, which the test reads from the file's
/// columns 61–66: every colour drawn is the ramp's at (B − lowest) / (highest − lowest) of some
/// atom, to the last bit of a byte; selected atoms (`beta > 40`) span the ramp again over their own
/// range, so that their lowest is blue.
#[test]
fn beta_colours_follow_the_temperature_factors_in_the_file() {
    let dir = temp("beta");
    let text = std::fs::read_to_string(data("1hvr.pdb")).unwrap();
    let betas: Vec<f64> = text
        .lines()
        .filter(|l| l.starts_with("ATOM") || l.starts_with("HETATM"))
        .map(|l| l[60..66].trim().parse().unwrap())
        .collect();
    assert_eq!(betas.len(), 1890);
    let stop = rainbow_stop;
    let ramp_over = |keep: &dyn Fn(f64) -> bool| -> Vec<[i32; 3]> {
        let kept: Vec<f64> = betas.iter().copied().filter(|&b| keep(b)).collect();
        let (lo, hi) = kept.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(l, h), &b| (l.min(b), h.max(b)));
        kept.iter().map(|b| stop((b - lo) / (hi - lo))).collect()
    };
    let on_ramp = |c: &[u8; 3], ramp: &[[i32; 3]]| {
        ramp.iter().any(|r| r.iter().zip(c).all(|(a, &b)| (a - i32::from(b)).abs() <= 1))
    };
    let all = drawn_colours("1hvr.pdb", &["--color", "beta"], &dir.path().join("all.png"));
    let ramp = ramp_over(&|_| true);
    assert!(all.keys().all(|c| on_ramp(c, &ramp)), "off the ramp: {:?}", all.keys().find(|c| !on_ramp(c, &ramp)));
    assert!(all.len() > 50, "{} shades", all.len());
    let hot = drawn_colours("1hvr.pdb", &["--color", "beta", "--select", "beta > 40"], &dir.path().join("hot.png"));
    let hot_ramp = ramp_over(&|b| b > 40.0);
    assert!(
        hot.keys().all(|c| on_ramp(c, &hot_ramp)),
        "off the ramp: {:?}",
        hot.keys().find(|c| !on_ramp(c, &hot_ramp))
    );
    assert!(hot.keys().any(|c| c[0] == 0 && c[2] == 255 && c[1] < 64), "the selection's lowest is blue: {hot:?}");
    assert_ne!(hot, all);
}

/// `--antialias 3` draws the image three times wider and higher and averages each 3 × 3 block:
/// the PNG is, to the byte, the test's own box filter of the image drawn at that size (the fitted
/// camera depends on the aspect only, so the view is the same), with more than twice the shades
/// of the plain image (the outlines' blends with the background); 9 is refused.
#[test]
fn antialiasing_averages_the_image_drawn_larger() {
    let dir = temp("antialias");
    let render = |size: &str, extra: &[&str], name: &str| {
        let out = dir.path().join(name);
        render_ok(&[data("adk_open.pdb")], &[&["--size", size][..], extra].concat(), &out);
        read_png(&out)
    };
    let (w, h, smooth) = render("200x150", &["--antialias", "3"], "smooth.png");
    assert_eq!((w, h), (200, 150));
    let (bw, _, big) = render("600x450", &[], "big.png");
    let mut want = Vec::with_capacity(smooth.len());
    for y in 0..150usize {
        for x in 0..200usize {
            for c in 0..4 {
                let sum: u32 =
                    (0..9).map(|k| u32::from(big[((y * 3 + k / 3) * bw as usize + x * 3 + k % 3) * 4 + c])).sum();
                want.push(((sum + 4) / 9) as u8);
            }
        }
    }
    let differ = smooth.iter().zip(&want).filter(|(a, b)| a != b).count();
    assert_eq!(differ, 0, "{differ} bytes differ from the 3 × 3 mean of the 600x450 image");
    // an outline pixel: some atom and some background, a share of each
    let (_, _, plain) = render("200x150", &[], "plain.png");
    let shades =
        |img: &[u8]| img.chunks_exact(4).map(|p| [p[0], p[1], p[2]]).collect::<std::collections::HashSet<_>>().len();
    assert!(shades(&smooth) > 2 * shades(&plain), "{} shades smoothed, {} plain", shades(&smooth), shades(&plain));
    let e = atomcast()
        .arg("render")
        .arg(data("adk_open.pdb"))
        .args(["--antialias", "9", "-o"])
        .arg(dir.path().join("x.png"))
        .output()
        .unwrap();
    assert!(!e.status.success());
}

/// The "N pixels covered" of `atomcast bench render`'s pipeline table, and the FS inv/px column of
/// its first row. Both floors are rows of every table (the bench fails where the early floor's image
/// differs from the floor's).
fn bench_rows(rows: &str) -> (usize, String) {
    let out = atomcast()
        .args(["bench", "render", "--skip-stages", "--scene", "synthetic:20000", "--size", "320x180"])
        .args(["--frames", "1", "--warmup", "0", "--rows", rows])
        .output()
        .unwrap();
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(out.status.success(), "bench render --rows {rows} failed: {text}{}", String::from_utf8_lossy(&out.stderr));
    let header = text.lines().find(|l| l.starts_with("pipelines:")).unwrap_or_else(|| panic!("no table: {text}"));
    for floor in ["FLOOR: shading pass alone", "EARLY FLOOR: covered pixels only"] {
        assert!(text.lines().any(|l| l.starts_with(floor)), "no row {floor:?} in {text}");
    }
    let covered = header.split(", ").last().and_then(|s| s.split(' ').next()).and_then(|n| n.parse().ok());
    let first = text.lines().skip_while(|l| !l.starts_with("case")).nth(1).unwrap_or_default();
    // columns from the right: bytes/frame, FS inv/px
    let inv = first.split_whitespace().rev().nth(1).unwrap_or_default().to_string();
    (covered.unwrap_or_else(|| panic!("no pixel count in {header:?}")), inv)
}

#[test]
fn bench_render_counts_the_covered_pixels_whichever_rows_run() {
    // the count (the denominator of "FS inv/px") used to be taken by the final row only: without
    // it every row said 0 pixels covered and "n/a"
    let (with_final, final_inv) = bench_rows("final");
    let (without, playing_inv) = bench_rows("playing");
    assert!(with_final > 1000, "the final image covers {with_final} pixels");
    assert_eq!(without, with_final);
    // "n/a" only where the context lacks GL_ARB_pipeline_statistics_query, and then in every row
    assert_eq!(final_inv == "n/a", playing_inv == "n/a", "final {final_inv:?}, playing {playing_inv:?}");
    if final_inv != "n/a" {
        for (row, inv) in [("final", &final_inv), ("playing", &playing_inv)] {
            assert!(inv.parse::<f64>().is_ok_and(|v| v > 0.5), "{row} row FS inv/px {inv:?}");
        }
    }
}

/// The "atoms submitted" column of `bench render`'s row `label` (N of `N/total`), and the whole
/// output.
fn submitted(rows: &str, label: &str) -> (usize, String) {
    let text = bench_text(rows, &[]);
    (atoms_submitted(&text, label), text)
}

/// The output of `bench render --rows ROWS` on a small random box, with more arguments.
fn bench_text(rows: &str, more: &[&str]) -> String {
    let out = atomcast()
        .args(["bench", "render", "--skip-stages", "--scene", "synthetic:20000", "--size", "320x180"])
        .args(["--frames", "2", "--warmup", "1", "--radius", "vdw", "--rows", rows])
        .args(more)
        .output()
        .unwrap();
    let text = String::from_utf8_lossy(&out.stdout).to_string();
    assert!(out.status.success(), "bench render --rows {rows} failed: {text}{}", String::from_utf8_lossy(&out.stderr));
    text
}

/// The "atoms submitted" (N of `N/total`) of the row `label` in `bench render`'s output.
fn atoms_submitted(text: &str, label: &str) -> usize {
    let line = text.lines().find(|l| l.starts_with(label)).unwrap_or_else(|| panic!("no row {label:?} in {text}"));
    let n = line.split_whitespace().find_map(|w| w.split_once('/').and_then(|(a, _)| a.parse().ok()));
    n.unwrap_or_else(|| panic!("no atoms submitted in {line:?}"))
}

#[test]
fn bench_render_measures_the_static_frame_beside_the_playing_one() {
    // with the playing row, the static one is drawn in alternation with it by a renderer of its
    // own: that renderer must draw the static frame the row alone draws (the same radii, here
    // each element's own)
    let final_row = "final: deferred, all culling, points";
    let (alone, text_alone) = submitted("final", final_row);
    let (paired, text) = submitted("final,playing", final_row);
    assert!(alone > 100, "{text_alone}");
    assert_eq!(paired, alone, "the static frame beside the playing one submits other atoms:\n{text}");
    assert!(!text_alone.contains("playing / static"), "{text_alone}");
    let ratio = text.lines().find_map(|l| l.strip_prefix("playing / static: ")).unwrap_or_else(|| panic!("{text}"));
    let value: f64 = ratio.split('×').next().and_then(|v| v.parse().ok()).unwrap_or_else(|| panic!("{ratio:?}"));
    assert!(value.is_finite() && value > 0.0, "{ratio:?}");
    // and frame by frame: each playing frame over the static one drawn just before it
    let paired = text
        .lines()
        .find_map(|l| l.strip_prefix("playing / static, frame by frame: median "))
        .unwrap_or_else(|| panic!("no frame-by-frame ratio in {text}"));
    let numbers: Vec<f64> = paired.split(['×', ',', '–', ' ']).filter_map(|w| w.parse().ok()).collect();
    let [median, q1, q3] = numbers[..] else { panic!("{paired:?}") };
    assert!(q1 > 0.0 && q1 <= median && median <= q3 && q3.is_finite(), "{paired:?}");
    assert!(!text_alone.contains("frame by frame"), "{text_alone}");
    // the rows keep the table's order
    let at = |label: &str| text.find(label).unwrap_or_else(|| panic!("no {label:?} in {text}"));
    assert!(at(final_row) < at("final, trajectory playing"), "{text}");
}

#[test]
fn bench_render_plays_one_frame_handed_over_again_as_the_static_frame() {
    // `--trajectory-frames 1`: every playing draw is handed the same frame anew (it once cycled
    // through 2 all the same). The frame is taken as a new one, yet it holds what the static frame
    // holds, so the same atoms are drawn
    let (static_row, playing_row) = ("final: deferred", "final, trajectory playing");
    let text = bench_text("final,playing", &["--trajectory-frames", "1"]);
    assert!(text.contains("the playing row cycles through 1)"), "{text}");
    assert_eq!(atoms_submitted(&text, playing_row), atoms_submitted(&text, static_row), "{text}");
    // two frames: the second differs, and other atoms are drawn
    let text = bench_text("final,playing", &["--trajectory-frames", "2"]);
    assert!(text.contains("the playing row cycles through 2)"), "{text}");
    assert_ne!(atoms_submitted(&text, playing_row), atoms_submitted(&text, static_row), "{text}");
}

#[test]
fn bench_render_tiles_a_trajectory_of_files() {
    // adk_dims.dcd (3,341 atoms) three times over: 10,023 atoms, each frame tiled alike
    let out = atomcast()
        .args(["bench", "render", "--skip-stages", "--scene"])
        .arg(data("adk_open.pdb"))
        .arg(data("adk_dims.dcd"))
        .args(["--tile", "10000", "--size", "320x180", "--frames", "1", "--warmup", "0", "--rows", "playing"])
        .output()
        .unwrap();
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(out.status.success(), "{text}{}", String::from_utf8_lossy(&out.stderr));
    assert!(text.contains("adk_dims.dcd tiled 3×1×1 (10023 atoms)"), "{text}");
    let playing = text.lines().find(|l| l.starts_with("final, trajectory playing")).unwrap_or_default();
    assert!(playing.split_whitespace().any(|w| w.ends_with("/10023")), "{playing}");
    // the adk system's shorthand keeps its name; a random box is made at its size
    let out = atomcast()
        .args(["bench", "render", "--skip-stages", "--skip-pipelines", "--scene", "tiled:100000"])
        .output()
        .unwrap();
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(text.contains("adk tiled 3×1×1 (143043 atoms)"), "{text}");
    let out = atomcast().args(["bench", "render", "--scene", "synthetic:1000", "--tile", "5000"]).output().unwrap();
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("--tile"));
}

#[cfg(target_os = "linux")]
#[test]
fn sizes_past_the_machines_memory_are_refused_before_any_work() {
    // 10^11 atoms need terabytes: a clear error and exit status 1, not the abort of a failed
    // allocation (synthetic:3000000000 used to die asking for 264 GB)
    let cases: [&[&str]; 4] = [
        &["bench", "render", "--skip-stages", "--skip-pipelines", "--scene", "synthetic:100000000000"],
        &["bench", "render", "--skip-stages", "--skip-pipelines", "--scene", "tiled:100000000000"],
        &["generate", "random", "--atoms", "100000000000", "--frames", "1", "-o", "never-written.xtc"],
        &["generate", "tile", "--copies", "1000000000", "-o", "never-written.gro"],
    ];
    for args in cases {
        let mut cmd = atomcast();
        cmd.args(args);
        if args[1] == "tile" {
            cmd.arg("--top").arg(data("adk_oplsaa.gro"));
        }
        let out = cmd.current_dir(std::env::temp_dir()).output().unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(1), "{args:?}: {err}");
        assert!(err.contains("GiB of memory, more than this machine's"), "{args:?}: {err}");
        assert!(!std::env::temp_dir().join(args.last().unwrap_or(&"")).exists());
    }
}

/// A generated trajectory larger than the free space of its disk is refused before anything is
/// written (10 atoms × 10¹⁴ frames was taken and filled 41.7 GB in ten minutes), by the fewest
/// bytes its format can take an atom; one that fits is written.
#[test]
fn a_generated_file_past_its_disks_free_space_is_refused() {
    let dir = tempfile::tempdir().unwrap();
    for (args, out) in [
        (&["random", "--atoms", "10", "--frames", "99999999999999"][..], "never.xtc"),
        (&["tile", "--copies", "2", "--frames", "999999999999"], "never.gro"),
    ] {
        let path = dir.path().join(out);
        let mut cmd = atomcast();
        cmd.arg("generate").args(args).arg("-o").arg(&path);
        if args[0] == "tile" {
            cmd.arg("--top").arg(data("adk_oplsaa.gro"));
        }
        let o = cmd.output().unwrap();
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(1), "{args:?}: {err}");
        assert!(err.contains("writes at least") && err.contains("free") && err.contains(out), "{args:?}: {err}");
        assert!(std::fs::read_dir(dir.path()).unwrap().next().is_none(), "{args:?}: something was written");
    }
    let path = dir.path().join("small.xtc");
    let o =
        atomcast().args(["generate", "random", "--atoms", "10", "--frames", "3", "-o"]).arg(&path).output().unwrap();
    assert!(o.status.success() && path.exists(), "{}", String::from_utf8_lossy(&o.stderr));
}

#[test]
fn render_cell_says_when_the_frame_has_no_cell() {
    // the NMR file's CRYST1 is the 1 Å placeholder: no cell, which `--cell` drew nothing of, silently
    let dir = tempfile::tempdir().unwrap();
    let run = |file: &str| {
        let out = atomcast()
            .args(["render", &data(file).to_string_lossy(), "--cell", "--size", "64x64", "-o"])
            .arg(dir.path().join("cell.png"))
            .output()
            .unwrap();
        assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
        String::from_utf8_lossy(&out.stderr).to_string()
    };
    let said = run("nmr_neopetrosiamide.pdb");
    assert!(
        said.contains("warning: --cell: frame 0 of") && said.contains("nmr_neopetrosiamide.pdb has no periodic cell"),
        "{said}"
    );
    assert!(!run("1hvr.pdb").contains("--cell"), "1HVR has a cell");
}

#[test]
fn render_depth_cue_says_when_the_version_draws_none() {
    // only best draws the cue: a teaching stage drew the same image with or without it, silently
    let dir = tempfile::tempdir().unwrap();
    let run = |shader: &str| {
        let out = atomcast()
            .args(["render", &data("1hvr.pdb").to_string_lossy(), "--depth-cue=0.5", "--shader", shader])
            .args(["--size", "64x64", "-o"])
            .arg(dir.path().join("cue.png"))
            .output()
            .unwrap();
        assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
        String::from_utf8_lossy(&out.stderr).to_string()
    };
    let said = run("v4");
    assert!(said.contains("warning: --depth-cue: only best draws the depth cue; v4 draws without it"), "{said}");
    assert!(!run("best").contains("--depth-cue"));
}

#[test]
fn render_light_says_when_the_version_is_not_lit() {
    // v0–v3 draw flat colours: a light given to them changed nothing, silently
    let dir = tempfile::tempdir().unwrap();
    let run = |shader: &str| {
        let out = atomcast()
            .args(["render", &data("1hvr.pdb").to_string_lossy(), "--light", "1,0,0,0.2", "--shader", shader])
            .args(["--size", "64x64", "-o"])
            .arg(dir.path().join("lit.png"))
            .output()
            .unwrap();
        assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
        String::from_utf8_lossy(&out.stderr).to_string()
    };
    let said = run("v2");
    assert!(said.contains("warning: --light: only v4 and best are lit; v2 draws without it"), "{said}");
    assert!(!run("v4").contains("--light") && !run("best").contains("--light"));
}

#[test]
fn with_van_der_waals_radii_a_tip4p_water_shows_no_m_site() {
    // adk_oplsaa.gro's waters are TIP4P: OW, HW1, HW2 and the massless M site MW, 0.15 Å from the
    // oxygen. It has no van der Waals sphere: drawn with the radii, the waters are the image of
    // their O and H alone (not covered by an unknown element's 2 Å sphere)
    let dir = temp("tip4p");
    let render = |select: &str, radius: &str, name: &str| {
        let out = dir.path().join(name);
        let run = atomcast()
            .arg("render")
            .arg(data("adk_oplsaa.gro"))
            .args(["--select", select, "--radius", radius, "--size", "320x240", "-o"])
            .arg(&out)
            .output()
            .unwrap();
        assert!(run.status.success(), "{}", String::from_utf8_lossy(&run.stderr));
        read_png(&out)
    };
    let waters = "water and (within 6 of resid 50)";
    let all = render(waters, "vdw", "all.png");
    let without_m = render(&format!("{waters} and not name MW"), "vdw", "without.png");
    let background = all.2.get(..4).unwrap().to_vec();
    assert!(all.2.chunks(4).filter(|p| *p != background.as_slice()).count() > 1000, "the waters drew nothing");
    assert!(all == without_m, "the M sites show with van der Waals radii");
    // with one radius for every atom, the M site is drawn as the file's other atoms are
    let fixed = render(waters, "1.2", "fixed.png");
    let fixed_without_m = render(&format!("{waters} and not name MW"), "1.2", "fixed-without.png");
    assert!(fixed != fixed_without_m, "with a fixed radius the M sites are drawn");
}

/// A view that sees nothing is refused, not drawn black: a field of view of 0° or of 180° and more
/// (or not a number), an eye on the point it looks at; and one with no way up (an up direction of
/// zero, or along the line of sight), which was turned silently. So is a field of view under 1°,
/// whose eye lies too far for 32-bit depth to order the atoms (`--ortho` is that view). Nothing is
/// written.
#[test]
fn render_refuses_a_view_that_sees_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("never.png");
    let cases: [(&[&str], &str); 12] = [
        (&["--up", "0,0,0"], "the up direction is 0,0,0"),
        (&["--eye", "1e300,0,0"], "lie too far apart to draw"),
        (&["--target", "-1e308,0,0", "--eye", "1e308,0,0"], "lie too far apart to draw"),
        // the fitted view looks along −z
        (&["--up", "0,0,1"], "the view looks along its up direction (0,0,1)"),
        (&["--eye", "10,100,10", "--target", "10,0,10"], "the view looks along its up direction (0,1,0)"),
        (&["--fov", "0"], "at least 1 and less than 180"),
        (&["--fov", "180"], "at least 1 and less than 180"),
        (&["--fov", "1000"], "at least 1 and less than 180"),
        (&["--fov", "nan"], "at least 1 and less than 180"),
        (&["--fov", "0.001"], "use --ortho"),
        (&["--eye", "0,0,0", "--target", "0,0,0"], "the eye is the point it looks at"),
        (&["--eye", "1.5,-2,3", "--target", "1.5,-2,3"], "(1.500,-2.000,3.000)"),
    ];
    for (args, said) in cases {
        let o = atomcast()
            .args(["render", &data("adk_open.pdb").to_string_lossy(), "--size", "64x48"])
            .args(args)
            .arg("-o")
            .arg(&out)
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(!o.status.success() && err.contains(said), "{args:?}: {err}");
        assert!(!out.exists(), "{args:?}: nothing is written");
    }
    // an image named for another format is refused, not written as PNG under its name
    let jpg = dir.path().join("picture.jpg");
    let o = atomcast().args(["render", &data("adk_open.pdb").to_string_lossy(), "-o"]).arg(&jpg).output().unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success() && err.contains("render writes PNG images: name the output .png"), "{err}");
    assert!(!jpg.exists());
    // the image of `file` drawn with `option value`, which must draw
    let drawn = |file: &str, option: &str, value: &str| {
        let o = atomcast()
            .args(["render", &data(file).to_string_lossy(), "--size", "96x64", option, value, "-o"])
            .arg(&out)
            .output()
            .unwrap();
        assert!(o.status.success(), "{option} {value}: {}", String::from_utf8_lossy(&o.stderr));
        read_png(&out)
    };
    // a narrow view and a wide one still draw
    for fov in ["1", "179"] {
        drawn("adk_open.pdb", "--fov", fov);
    }
    // only the up direction's direction counts: a tiny or huge vector draws the unit one's image
    let up = |v: &str| drawn("1hvr.pdb", "--up", v);
    for (unit, scaled) in
        [("1,0,0", ["1e-13,0,0", "1e-200,0,0", "1e200,0,0"]), ("0,1,0", ["0,1e-13,0", "0,3e-300,0", "0,7,0"])]
    {
        let expected = up(unit);
        for v in scaled {
            assert!(up(v) == expected, "--up {v} drew another image than --up {unit}");
        }
    }
}

/// `render --frame N` fits frame N: this XTC's ten atoms drift far from where frame 0 has them,
/// and its last frame, fitted on frame 0, was a black image.
#[test]
fn render_frame_fits_the_frame_it_draws() {
    let dir = tempfile::tempdir().unwrap();
    let xtc = data("xtc_test_only_10_frame_10_atoms.xtc");
    for frame in ["0", "9", "-1"] {
        let out = dir.path().join(format!("f{frame}.png"));
        let o = atomcast()
            .args(["render", &xtc.to_string_lossy(), "--size", "160x120", "--frame", frame, "-o"])
            .arg(&out)
            .output()
            .unwrap();
        assert!(o.status.success(), "--frame {frame}: {}", String::from_utf8_lossy(&o.stderr));
        let (_, _, rgba) = read_png(&out);
        let lit = rgba.chunks(4).filter(|p| p[..3].iter().any(|&c| c > 30)).count();
        assert!(lit > 200, "--frame {frame}: {lit} lit pixels");
    }
}

/// `--whole` on a trajectory without a cell cannot make anything whole, and says so once, where it
/// did nothing silently.
#[test]
fn whole_without_a_cell_says_so() {
    let dir = tempfile::tempdir().unwrap();
    let o = atomcast()
        .args(["render", &data("adk_open.pdb").to_string_lossy(), &data("adk_dims.dcd").to_string_lossy()])
        .args(["--whole", "--frames", "0:3", "--size", "64x48", "-o"])
        .arg(dir.path().join("film"))
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success(), "{err}");
    let said = format!("--whole: frame 0 of {} has no periodic cell", data("adk_dims.dcd").display());
    assert_eq!(err.matches(&said).count(), 1, "{err}");
}

/// A scene smaller than an ångström (atoms of 0.05 Å, fitted) draws every atom in `best` as the
/// reference ray caster covers it: the near plane of `best`'s reversed Z lies far nearer the eye
/// than the atoms (at 0.5 Å it cut them into flat discs, or away).
#[test]
fn a_scene_smaller_than_an_angstrom_is_drawn_whole() {
    let dir = temp("tiny");
    let xyz = dir.path().join("tiny.xyz");
    std::fs::write(&xyz, "4\nc\nC 0 0 0\nC 0.06 0.02 0.01\nC 0.03 0.08 -0.02\nC 0.07 0.09 0.03\n").unwrap();
    let args = ["--radius", "0.05", "--size", "160x120", "--background", "1,0,1"];
    let (w, h, rgba) = rendered(&xyz, &args, &dir.path().join("tiny.png"));
    let system = io::open_system(None, &xyz).unwrap();
    let mut frame = Frame::default();
    system.trajectory.read_frame(0, &mut frame).unwrap();
    let (lo, hi) = frame.bounding_box().unwrap();
    let cam = Camera::fit(DVec3::from(lo.map(f64::from)), DVec3::from(hi.map(f64::from)), 0.05, 160.0 / 120.0);
    let radii = vec![0.05; 4];
    let want = reference::cast(&cam, w, h, &reference::centres_of(&frame.positions), Shape::Spheres(&radii));
    let drawn: Vec<bool> = rgba.chunks_exact(4).map(|p| p[..3] != [255, 0, 255]).collect();
    let covered = want.hits.iter().filter(|h| h.is_some()).count();
    let differ = drawn.iter().zip(&want.hits).filter(|(d, h)| **d != h.is_some()).count();
    assert!(covered > 2000 && differ * 200 < covered, "{differ} of {covered} pixels differ from the reference");
}

/// The teaching stages fit their near plane to the atoms, not to the origin (only v0 draws there),
/// and never past the nearest atom ahead of the eye: a molecule at x = 10⁵ Å seen from 20 Å,
/// three atoms at the origin seen from 20 Å beside one 10⁵ Å away, and the same with the eye
/// inside the box that the far one makes, cover in v1–v4 the pixels `best` covers (they were
/// blank: the near plane lay 50–87 Å from the eye).
#[test]
fn the_teaching_stages_see_atoms_near_the_eye_far_from_the_origin() {
    let dir = temp("near-far");
    let scenes = [
        ("far.xyz", "3\nc\nC 100000 0 0\nO 100001.2 0 0\nN 100000 1.3 0.5\n", "100000,0,20", "100000,0,0"),
        ("outlier.xyz", "4\nc\nC 0 0 0\nO 1.2 0 0\nN 0 1.3 0.5\nC 100000 0 0\n", "0,0,20", "0,0,0"),
        ("inside.xyz", "4\nc\nC 0 0 0\nO 1.2 0 0\nN 0 1.3 0.5\nC 100000 100000 100000\n", "0,0,20", "0,0,0"),
    ];
    for (name, text, eye, target) in scenes {
        let xyz = dir.path().join(name);
        std::fs::write(&xyz, text).unwrap();
        let covered = |shader: &str| -> Vec<bool> {
            let args =
                ["--shader", shader, "--eye", eye, "--target", target, "--size", "160x120", "--background", "1,0,1"];
            let out = dir.path().join(format!("{name}-{shader}.png"));
            rendered(&xyz, &args, &out).2.chunks_exact(4).map(|p| p[..3] != [255, 0, 255]).collect()
        };
        let best = covered("best");
        let shown = best.iter().filter(|&&c| c).count();
        assert!(shown > 300, "{name}: best covers {shown} pixels");
        for shader in ["v2", "v4"] {
            let differ = covered(shader).iter().zip(&best).filter(|(a, b)| a != b).count();
            assert!(differ * 50 < shown, "{name}, {shader}: {differ} of {shown} pixels differ from best");
        }
    }
}

/// A cell 10⁸ Å wide (a GRO box of 10⁷ nm) seen from 10 Å off one of its edges: the edge runs
/// across the whole image, in best and in v4 (handed to llvmpipe whole, its f32 clipping cut it at
/// 180 of 200 pixels; the edges are clipped to the view in f64 first).
#[test]
fn a_huge_cells_edge_crosses_the_whole_image() {
    let dir = temp("huge-cell");
    let gro = dir.path().join("huge.gro");
    std::fs::write(&gro, "cell test\n    1\n    1SOL     OW    1   2.500   2.500   0.500\n   1e7   1e7   1e7\n")
        .unwrap();
    for shader in ["best", "v4"] {
        let args = ["--shader", shader, "--cell", "--size", "200x200", "--eye", "25,1,10", "--target", "25,1,0"];
        let out = dir.path().join(format!("{shader}.png"));
        let (w, _, rgba) = rendered(&gro, &[&args[..], &["--fov", "90"]].concat(), &out);
        // the edge at y = z = 0 lies 1 Å below the eye, 10 Å ahead: NDC y −0.1, row 110
        let row: Vec<&[u8]> = rgba.chunks_exact(4).skip(110 * w as usize).take(w as usize).collect();
        let grey = row.iter().filter(|p| p[0] > 150 && p[0] == p[1] && p[1] == p[2]).count();
        assert!(grey >= 198, "{shader}: the edge covers {grey} of the row's {w} pixels");
    }
}

/// A lone atom of any radius the command line takes (10⁻³ Å up), at any field of view it takes, is
/// framed where the near plane leaves it whole: framed from R / sin(φ/2), an atom of 10⁻³ Å (the
/// eye 1.6·10⁻³ Å from its surface, taken down to 10⁻⁶ Å then) or of 0.25 Å at 179° (10⁻⁵ Å)
/// lay within best's near plane, 10⁻³ Å ahead of the eye, and the image was blank or cut. Each
/// covers what the f64 reference covers from the fitted eye; a smaller radius is refused.
#[test]
fn a_lone_atom_of_any_size_is_framed_whole() {
    let dir = temp("lone");
    let xyz = dir.path().join("one.xyz");
    std::fs::write(&xyz, "1\nc\nC 0 0 0\n").unwrap();
    for (radius, fov) in [("1e-3", "45"), ("2e-3", "90"), ("0.25", "179"), ("1.2", "179")] {
        let args = ["--radius", radius, "--fov", fov, "--size", "160x100", "--background", "1,0,1"];
        let out = dir.path().join(format!("{radius}-{fov}.png"));
        let (w, h, rgba) = rendered(&xyz, &args, &out);
        let drawn: Vec<bool> = rgba.chunks_exact(4).map(|p| p[..3] != [255, 0, 255]).collect();
        let r: f64 = radius.parse().unwrap();
        let cam = Camera::fit_with_fov(DVec3::ZERO, DVec3::ZERO, r, 1.6, fov.parse().unwrap());
        let want = reference::cast(&cam, w, h, &[DVec3::ZERO], Shape::Spheres(&[r]));
        let covered = want.hits.iter().filter(|h| h.is_some()).count();
        let differ = drawn.iter().zip(&want.hits).filter(|(d, h)| **d != h.is_some()).count();
        assert!(
            covered > 0 && differ * 20 <= covered,
            "radius {radius} at {fov}°: {differ} of {covered} pixels differ"
        );
    }
    let o = atomcast()
        .args(["render", xyz.to_str().unwrap(), "--radius", "1e-4", "-o"])
        .arg(dir.path().join("no.png"))
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success() && err.contains("from 1e-3 to 1000"), "{err}");
}

/// An eye within the near distance (10⁻³ Å) of an atom's surface sees the cap where the near plane
/// cuts the atom, and the surface beyond the plane as it is: the cap's rays start on the near plane.
/// They started 1.001 times as far, so the surface 1.000–1.001·10⁻³ Å away was cut away and drawn
/// as the flat cap (14,586 of 30,000 pixels differed from a reference). Here, every pixel whose
/// ray meets the surface beyond the near plane (the f64 reference's hit) is lit as the same view
/// from 10⁻⁶ Å farther back, which draws no cap, lights it.
#[test]
fn an_eye_within_the_near_distance_sees_the_surface_beyond_the_plane() {
    let dir = temp("near-band");
    let xyz = dir.path().join("one.xyz");
    std::fs::write(&xyz, "1\nc\nC 0 0 0\n").unwrap();
    let r = f64::from(1.2f32);
    let (w, h) = (200, 150);
    let image = |gap: f64, name: &str| {
        let eye = format!("0,0,{}", r + gap);
        let args = ["--eye", &eye, "--target", "0,0,0", "--fov", "120", "--size", "200x150", "--background", "1,0,1"];
        rendered(&xyz, &args, &dir.path().join(name)).2
    };
    let (capped, clear) = (image(0.9995e-3, "capped.png"), image(1.0005e-3, "clear.png"));
    let cam = Camera {
        eye: DVec3::new(0.0, 0.0, r + 0.9995e-3),
        target: DVec3::ZERO,
        up: DVec3::Y,
        projection: atomcast::camera::Projection::Perspective { fov_y_deg: 120.0 },
    };
    let want = reference::cast(&cam, w, h, &[DVec3::ZERO], Shape::Spheres(&[r]));
    let near = atomcast::render::best::REVERSED_Z_NEAR;
    let (mut band, mut differ) = (0, 0);
    for (k, hit) in want.hits.iter().enumerate() {
        // the hit's depth along the view, which the near plane cuts
        let (x, y) = ((k % w as usize) as u32, (k / w as usize) as u32);
        let depth = |t: f64| t * -cam.pixel_ray(x, y, w, h).1.z;
        // (the centre as drawn is an f32 of the eye-relative 1.201 Å: a tenth of a µÅ off, the width
        // of many pixels here, where the surface's depth varies by 2 µÅ over the image)
        let Some(hit) = hit.filter(|h| depth(h.t) > near + 5e-7) else { continue };
        band += usize::from(depth(hit.t) < near * 1.001);
        let (a, b) = (&capped[4 * k..4 * k + 3], &clear[4 * k..4 * k + 3]);
        differ += usize::from(a.iter().zip(b).any(|(x, y)| x.abs_diff(*y) > 3));
    }
    assert!(band > 1000, "{band} pixels whose surface lies between the near plane and 1.001 times it");
    assert_eq!(differ, 0, "{differ} pixels beyond the near plane not lit as the surface");
}

/// At wide fields of view `best` covers what v4 (a cube proxy, its near plane fitted) covers: from
/// inside a cube of 8 atoms at 160°, 170° and 179°, and an atom 75° off the axis at 170° (the near
/// plane at 0.5 Å cut atoms the eye stood beside, whose centres lay behind it).
#[test]
fn best_covers_at_wide_fields_of_view_what_v4_covers() {
    let dir = temp("wide");
    // the corners of a cube 4 Å wide around the eye (none holds it), and an atom ahead
    let cube = dir.path().join("cube.xyz");
    let corners: Vec<String> = (0..8)
        .map(|k| format!("C {} {} {}", 4 * (k & 1) - 2, 4 * ((k >> 1) & 1) - 2, 4 * ((k >> 2) & 1) - 2))
        .collect();
    std::fs::write(&cube, format!("9\nc\n{}\nC 0 0 -6\n", corners.join("\n"))).unwrap();
    let aside = dir.path().join("aside.xyz");
    std::fs::write(&aside, "2\nc\nC 0 3.8637 -1.0353\nO 0 0 -20\n").unwrap();
    let cases = [
        (&cube, "160", "0.1,0.2,0.3", "0.5,0.3,-1"),
        (&cube, "170", "0.1,0.2,0.3", "0.5,0.3,-1"),
        (&cube, "179", "0.1,0.2,0.3", "0.5,0.3,-1"),
        (&aside, "170", "0,0,0", "0,0,-1"),
    ];
    for (xyz, fov, eye, target) in cases {
        let covered = |shader: &str| -> Vec<bool> {
            let args = ["--shader", shader, "--fov", fov, "--eye", eye, "--target", target, "--size", "120x90"];
            let args = [&args[..], &["--background", "1,0,1"]].concat();
            let out = dir.path().join(format!("{fov}-{shader}.png"));
            rendered(xyz, &args, &out).2.chunks_exact(4).map(|p| p[..3] != [255, 0, 255]).collect()
        };
        let (best, v4) = (covered("best"), covered("v4"));
        let shown = v4.iter().filter(|&&c| c).count();
        let differ = best.iter().zip(&v4).filter(|(a, b)| a != b).count();
        assert!(shown > 500 && differ * 100 < shown, "{fov}°: {differ} of {shown} pixels differ from v4");
    }
}

/// The cell's edges are light grey on a dark background and dark grey on a light one (on white,
/// a figure's, the light grey all but vanished).
#[test]
fn the_cells_edges_stand_out_from_the_background() {
    let dir = temp("cell-colour");
    let edge_pixels = |background: &str, grey: f32| -> usize {
        let args = ["--cell", "--size", "400x300", "--background", background];
        let (_, _, rgba) =
            rendered(&data("albite_triclinic.dump"), &args, &dir.path().join(format!("{background}.png")));
        let want = (grey * 255.0).round() as i32;
        rgba.chunks_exact(4).filter(|p| p[..3].iter().all(|&c| (i32::from(c) - want).abs() <= 1)).count()
    };
    use atomcast::render::cell::{CELL_COLOUR, CELL_COLOUR_ON_LIGHT};
    assert!(edge_pixels("1,1,1", CELL_COLOUR_ON_LIGHT[0]) > 300);
    assert_eq!(edge_pixels("1,1,1", CELL_COLOUR[0]), 0);
    assert!(edge_pixels("0,0,0", CELL_COLOUR[0]) > 300);
}

/// Mistakes a VMD or PyMOL user makes on the command line get an error that names the option:
/// a negative number after a space (clap took it for an option, and named another token), a
/// depth cue's strength after a space (taken for a file), a film's folder named `.png`, and a
/// selection that matches nothing (the same words came from --select, --center and --fit).
#[test]
fn command_line_mistakes_are_named_by_their_option() {
    let dir = tempfile::tempdir().unwrap();
    let pdb = data("1hvr.pdb").to_string_lossy().to_string();
    let out = dir.path().join("x.png").to_string_lossy().to_string();
    let cases: [(&[&str], &str); 6] = [
        (&["--fov", "-10"], "invalid value '-10' for '--fov <FOV>'"),
        (&["--radius", "-1"], "--radius"),
        (&["--size", "-5x10"], "invalid value '-5x10' for '--size"),
        (&["--depth-cue", "0.5"], "`--depth-cue=0.5`"),
        (&["--select", "resname XYZ"], "--select: selection `resname XYZ` matches none"),
        (&["--fit", "resname XYZ"], "--fit: selection `resname XYZ` matches none"),
    ];
    for (extra, said) in cases {
        let size: &[&str] = if extra[0] == "--size" { &[] } else { &["--size", "32x32"] };
        let o = atomcast().args(["render", &pdb, "-o", &out]).args(size).args(extra).output().unwrap();
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(!o.status.success() && err.contains(said), "{extra:?}: {err}");
        assert!(!err.contains("unexpected argument"), "{extra:?}: {err}");
    }
    let film = dir.path().join("film.png");
    let o = atomcast().args(["render", &pdb, "--frames", "0:1", "-o"]).arg(&film).output().unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success() && err.contains("name the folder without .png"), "{err}");
    assert!(!film.exists());
}
