//! The viewer binary end to end under Xvfb: `--screenshot` saves the window's image at the requested
//! size, and the scene area shows atoms for v0, v2 and v4 and while playing; playback keeps showing
//! frames when they decode slower than its rate; `--select` draws its atoms alone, frame after frame,
//! and a double-click names the file's atom; `bench playback` times every frame it shows; the
//! mouse turns and zooms the view and S saves it (input sent by xdotool). Fails (never skips) when
//! Xvfb or xdotool is missing.

#![allow(clippy::unwrap_used)] // test helpers: a failed unwrap is a failed test

use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::sync::{RwLock, RwLockReadGuard, RwLockWriteGuard};
use std::time::{Duration, Instant};

const GRO: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/../shared/data/adk_oplsaa.gro");
const XTC: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/../shared/data/adk_oplsaa.xtc");
// adenylate kinase centred near the origin, where v0 puts its one cube
const PDB: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/../shared/data/adk_open.pdb");
const DCD: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/../shared/data/adk_dims.dcd");

/// An Xvfb server on a display number nobody uses; killed on drop.
struct Xvfb {
    child: Child,
    display: String,
    /// Held while the server lives: shared by the tests that may run side by side, or alone by
    /// one that counts how often the viewer keeps up.
    _shared: Option<RwLockReadGuard<'static, ()>>,
    _alone: Option<RwLockWriteGuard<'static, ()>>,
}

/// The tests of this file run in parallel, each with a server and a viewer of its own. One that
/// counts frames shown (a throughput under load) runs alone: with up to five other viewers
/// beside it, it once saw 14 frames where it asks for 15 (28–30 alone).
static TURNS: RwLock<()> = RwLock::new(());

impl Xvfb {
    /// Start Xvfb on a display number it picks itself (`-displayfd`), so parallel tests never race
    /// for one.
    fn start() -> Xvfb {
        Xvfb::start_with(Some(TURNS.read().unwrap_or_else(|e| e.into_inner())), None)
    }

    /// [`Xvfb::start`], once no other test of this file has a server, and none starts one until
    /// this one is dropped.
    fn start_alone() -> Xvfb {
        Xvfb::start_with(None, Some(TURNS.write().unwrap_or_else(|e| e.into_inner())))
    }

    fn start_with(shared: Option<RwLockReadGuard<'static, ()>>, alone: Option<RwLockWriteGuard<'static, ()>>) -> Xvfb {
        use std::io::BufRead;
        // `-noreset`: a server resets when its last client leaves, and a client that connects
        // meanwhile is refused. A test polling with xdotool while its viewer starts made the viewer
        // fail that way ("Failed to open connection to X server") once in a few dozen runs.
        let child = Command::new("Xvfb")
            .args(["-displayfd", "1", "-noreset", "-screen", "0", "1280x800x24", "-nolisten", "tcp"])
            .stdout(Stdio::piped())
            .stderr(Stdio::null())
            .spawn();
        let mut child = match child {
            Ok(c) => c,
            Err(e) => panic!("cannot run Xvfb ({e}); install the `xvfb` package (.ci/run does)"),
        };
        let mut line = String::new();
        let stdout = child.stdout.take().unwrap();
        std::io::BufReader::new(stdout).read_line(&mut line).unwrap();
        let n: u32 = line.trim().parse().unwrap_or_else(|_| panic!("Xvfb did not report a display: {line:?}"));
        Xvfb { child, display: format!(":{n}"), _shared: shared, _alone: alone }
    }
}

impl Drop for Xvfb {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

/// A fresh folder under the system temp folder, removed when the guard drops (a panic included).
fn temp_dir() -> tempfile::TempDir {
    tempfile::Builder::new().prefix("atomcast-viewer-e2e-").tempdir().unwrap()
}

/// Run the viewer with `args` and return the screenshot's (width, height, RGB bytes).
fn screenshot(x: &Xvfb, name: &str, args: &[&str]) -> (u32, u32, Vec<u8>) {
    let dir = temp_dir();
    let png_path = dir.path().join(name);
    let out = Command::new(env!("CARGO_BIN_EXE_atomcast"))
        .args(args)
        .args(["--screenshot", png_path.to_str().unwrap()])
        .env("DISPLAY", &x.display)
        .output()
        .unwrap();
    assert!(out.status.success(), "viewer failed: {}", String::from_utf8_lossy(&out.stderr));
    read_png(&png_path).unwrap()
}

/// The trajectory frames a `--screenshot` run says it showed after the first (`saved … at redraw
/// 61 (9 frames shown after the first)`).
fn frames_shown(stdout: &str) -> u64 {
    stdout
        .split_once(" at redraw ")
        .and_then(|(_, rest)| rest.split_once('('))
        .and_then(|(_, rest)| rest.split_whitespace().next())
        .and_then(|n| n.parse().ok())
        .unwrap_or_else(|| panic!("no count of frames shown in {stdout:?}"))
}

/// An RGB or RGBA PNG's (width, height, RGB bytes); `None` while it cannot be read whole (not yet
/// written).
fn read_png(path: &Path) -> Option<(u32, u32, Vec<u8>)> {
    let decoder = png::Decoder::new(std::io::BufReader::new(std::fs::File::open(path).ok()?));
    let mut reader = decoder.read_info().ok()?;
    let mut buf = vec![0; reader.output_buffer_size()?];
    let info = reader.next_frame(&mut buf).ok()?;
    buf.truncate(info.buffer_size());
    match info.color_type {
        png::ColorType::Rgb => {}
        png::ColorType::Rgba => buf = buf.chunks_exact(4).flat_map(|p| [p[0], p[1], p[2]]).collect(),
        other => panic!("{}: a {other:?} PNG", path.display()),
    }
    Some((info.width, info.height, buf))
}

/// Pixels of the scene area (right of the panel) that differ clearly from the background, which is
/// taken from the top-right corner pixel (no atom is drawn there in a fitted view).
fn atom_pixels(w: u32, h: u32, rgb: &[u8]) -> usize {
    let px = |x: u32, y: u32| {
        let i = ((y * w + x) * 3) as usize;
        [rgb[i], rgb[i + 1], rgb[i + 2]]
    };
    let bg = px(w - 1, 0);
    let mut n = 0;
    for y in 0..h {
        for x in (w * 2 / 5)..w {
            let p = px(x, y);
            if p.iter().zip(bg).any(|(a, b)| a.abs_diff(b) > 40) {
                n += 1;
            }
        }
    }
    n
}

#[test]
fn screenshots_have_the_window_size_and_show_atoms_for_each_version() {
    let x = Xvfb::start();
    let scene = |w: u32, h: u32| (w - w * 2 / 5) as usize * h as usize;
    for (version, min_share) in [("v2", 0.05), ("v4", 0.05)] {
        let (w, h, rgb) =
            screenshot(&x, &format!("{version}.png"), &[GRO, XTC, "--shader", version, "--size", "900x600"]);
        assert_eq!((w, h), (900, 600), "{version}");
        let n = atom_pixels(w, h, &rgb);
        assert!(n as f64 > min_share * scene(w, h) as f64, "{version}: only {n} atom pixels");
    }
    // v0 draws every atom as the unit cube at the origin: a small square, no more
    let (w, h, rgb) = screenshot(&x, "v0.png", &["view", PDB, DCD, "--shader", "v0", "--size", "900x600"]);
    assert_eq!((w, h), (900, 600));
    let n = atom_pixels(w, h, &rgb);
    assert!(n > 0 && (n as f64) < 0.01 * scene(w, h) as f64, "v0: {n} pixels");
}

#[test]
fn playing_and_seeking_still_show_atoms() {
    let x = Xvfb::start();
    let (w, h, playing) = screenshot(
        &x,
        "playing.png",
        &[GRO, XTC, "--play", "--fps", "60", "--after-frames", "20", "--size", "640x480"],
    );
    assert_eq!((w, h), (640, 480));
    assert!(atom_pixels(w, h, &playing) > 10_000);
    let (_, _, first) = screenshot(&x, "frame0.png", &[GRO, XTC, "--size", "640x480"]);
    let (_, _, last) = screenshot(&x, "frame9.png", &[GRO, XTC, "--frame", "9", "--size", "640x480"]);
    assert!(atom_pixels(w, h, &last) > 10_000);
    // the atoms moved between frame 0 and frame 9: the scene pixels differ
    let differing = first.chunks(3).zip(last.chunks(3)).filter(|(a, b)| a != b).count();
    assert!(differing > 1000, "frames 0 and 9 look the same ({differing} pixels differ)");
    // with a selection, each frame read is gathered: the protein alone, and it moves too
    let protein = |frame: &str| {
        let name = format!("protein{frame}.png");
        screenshot(&x, &name, &[GRO, XTC, "--select", "protein", "--frame", frame, "--size", "640x480"]).2
    };
    let (p0, p9) = (protein("0"), protein("9"));
    assert!(atom_pixels(w, h, &p9) > 10_000);
    let differing = p0.chunks(3).zip(p9.chunks(3)).filter(|(a, b)| a != b).count();
    assert!(differing > 1000, "the protein looks the same in frames 0 and 9 ({differing} pixels differ)");
    let hidden = last.chunks(3).zip(p9.chunks(3)).filter(|(a, b)| a != b).count();
    assert!(hidden > 10_000, "frame 9 looks the same without its water ({hidden} pixels differ)");
}

/// `--update-selection` in the window: played once to the end, a selection of the waters near the
/// first residues is made again at every frame shown, and at the last one it holds the atoms the
/// test finds itself there (the GRO's columns for residues, the XTC reader for positions): other
/// atoms than at frame 0. The viewer's debug log says how many atoms it handed the renderer at each
/// frame.
#[test]
fn a_selection_updated_every_frame_follows_the_waters() {
    let text = "water and same residue as within 3 of resid 1 to 3";
    // the test's own count of the atoms `text` takes at frame `k`
    let gro = std::fs::read_to_string(GRO).unwrap();
    let n: usize = gro.lines().nth(1).unwrap().trim().parse().unwrap();
    let lines: Vec<&str> = gro.lines().skip(2).take(n).collect();
    let residue = |i: usize| lines[i][..10].to_string();
    let reader = atomcast::io::open_trajectory(Path::new(XTC)).unwrap();
    let count_at = |k: usize| -> usize {
        let mut frame = atomcast::io::Frame::default();
        reader.read_frame(k, &mut frame).unwrap();
        let p = |i: usize| glam::Vec3::from_array(frame.positions[i]);
        let first: Vec<usize> =
            (0..n).filter(|&i| (1..=3).contains(&lines[i][..5].trim().parse::<i64>().unwrap())).collect();
        let near: std::collections::HashSet<String> = (0..n)
            .filter(|&i| lines[i][5..10].trim() == "SOL" && first.iter().any(|&j| p(i).distance(p(j)) <= 3.0))
            .map(residue)
            .collect();
        (0..n).filter(|&i| near.contains(&residue(i))).count()
    };
    let x = Xvfb::start();
    let dir = temp_dir();
    let png_path = dir.path().join("updated.png");
    let out = Command::new(env!("CARGO_BIN_EXE_atomcast"))
        .args([GRO, XTC, "--select", text, "--update-selection", "--play", "--mode", "once", "--fps", "1000"])
        .args(["--after-frames", "80", "--size", "640x480", "--screenshot", png_path.to_str().unwrap()])
        .env("DISPLAY", &x.display)
        .env("RUST_LOG", "atomcast::app=debug")
        .output()
        .unwrap();
    let log = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "viewer failed: {log}");
    // "selection `…` made again at frame F: N atoms drawn", per frame shown
    let made: Vec<(usize, usize)> = log
        .lines()
        .filter_map(|l| l.split_once("` made again at frame ").map(|(_, rest)| rest))
        .map(|rest| {
            let (frame, atoms) = rest.split_once(": ").unwrap();
            (frame.parse().unwrap(), atoms.trim_end_matches(" atoms drawn").parse().unwrap())
        })
        .collect();
    assert_eq!(made.last().map(|m| m.0), Some(9), "played to the last frame: {made:?}");
    let (at0, at9) = (count_at(0), count_at(9));
    assert_ne!(at0, at9, "the waters near the first residues change between frames 0 and 9");
    assert_eq!(made.last().map(|m| m.1), Some(at9), "{made:?}");
    for &(k, atoms) in &made {
        assert_eq!(atoms, count_at(k), "frame {k}");
    }
    let (w, h, rgb) = read_png(&png_path).unwrap();
    assert!(atom_pixels(w, h, &rgb) > 500, "the waters drawn");
}

/// A selection of the protein, the first 3,341 atoms of the adk system, has the reader decode only
/// those atoms of each XTC frame (its debug log says so), and the frame it played to looks, to the
/// pixel, as it does when every atom of it is decoded: the same protein selected by an expression
/// made again at every frame (`within` measures every atom, so the reader decodes them all).
#[test]
fn a_selection_of_the_first_atoms_decodes_only_them_and_draws_the_same() {
    let x = Xvfb::start();
    let dir = temp_dir();
    let played = |name: &str, select: &[&str]| {
        let png = dir.path().join(name);
        let out = Command::new(env!("CARGO_BIN_EXE_atomcast"))
            .args([GRO, XTC, "--frame", "8", "--play", "--mode", "once", "--fps", "1000", "--after-frames", "40"])
            .args(select)
            .args(["--size", "640x480", "--screenshot", png.to_str().unwrap()])
            .env("DISPLAY", &x.display)
            .env("RUST_LOG", "atomcast::app=debug")
            .output()
            .unwrap();
        let log = String::from_utf8_lossy(&out.stderr).into_owned();
        assert!(out.status.success(), "viewer failed: {log}");
        (read_png(&png).unwrap(), log)
    };
    let ((w, h, part), log) = played("part.png", &["--select", "protein"]);
    assert!(log.contains("the reader decodes the first 3341 atoms of each frame"), "{log}");
    let every = ["--select", "protein and within 1000 of protein", "--update-selection"];
    let ((_, _, whole), log) = played("whole.png", &every);
    assert!(!log.contains("the reader decodes the first"), "{log}");
    assert!(atom_pixels(w, h, &part) > 10_000, "the protein is drawn");
    assert_eq!(differing_scene_pixels(w, &part, &whole), 0, "frame 9 decoded in part and whole");
    // and it is frame 9, not the first frame shown
    let (_, _, frame8) =
        screenshot(&x, "frame8.png", &[GRO, XTC, "--select", "protein", "--frame", "8", "--size", "640x480"]);
    assert!(differing_scene_pixels(w, &part, &frame8) > 1000, "the protein moved from frame 8 to 9");
}

/// The atoms whole molecules are put around, typed on the panel (the field under *whole molecules
/// (W)*, clicked where the panel's trace log says it lies) and entered: in the fitted view (R) the
/// scene is, to the pixel, the one `--center protein` opens with, whole molecules turned on with it.
#[test]
fn a_centre_typed_on_the_panel_draws_what_center_draws() {
    let x = Xvfb::start();
    let dir = temp_dir();
    let args = [GRO, XTC, "--cell"];
    let (mut viewer, window, _) = open_window_logging(&x, dir.path(), &args, "atomcast::app::panel=trace");
    let (w, _, before) = saved_by_key(&x, dir.path(), "before.png");
    let (fx, fy) = type_into_field(&x, dir.path(), &window, "centre", "protein");
    // the camera stays; R frames the atoms where they now are, as --center's first view does
    xdotool(&x, &["mousemove", "--window", &window, "800", "400"]);
    xdotool(&x, &["key", "r"]);
    let (_, _, typed) = saved_by_key(&x, dir.path(), "typed.png");
    let (_, _, flag) = screenshot(&x, "flag.png", &[GRO, XTC, "--cell", "--center", "protein"]);
    assert!(differing_scene_pixels(w, &before, &flag) > 10_000, "centring moved no molecule");
    let differing = differing_scene_pixels(w, &typed, &flag);
    assert_eq!(differing, 0, "typed on the panel (at {fx}, {fy}) and --center differ");
    quit(&x, &mut viewer);
}

/// The atoms every frame is fitted on, typed on the panel (the field *fit on* under *Selection*,
/// clicked where the panel's trace log says it lies) and entered at frame 0: one frame on, the
/// scene is, to the pixel, the one `--fit backbone --fit-frame 0` opens with at frame 1, and far
/// from frame 1 unfitted (the protein diffused and turned in 100 ps). The RMSD the window gives
/// there is the backbone's between frames 0 and 1 as `export --fit` writes them.
#[test]
fn a_fit_typed_on_the_panel_draws_what_fit_draws() {
    let x = Xvfb::start();
    let dir = temp_dir();
    let view = ["--select", "protein", "--whole", "--eye", "60,60,150", "--target", "60,60,28"];
    let args = [&[GRO, XTC][..], &view[..]].concat();
    let filter = "atomcast::app::panel=trace,atomcast::app::window=debug";
    let (mut viewer, window, _) = open_window_logging(&x, dir.path(), &args, filter);
    // the panel is taller than the window: fold its first section (its header at the top left),
    // and the field comes up into view; an image then, by which the panel was laid out again
    // (and the field's place logged)
    saved_by_key(&x, dir.path(), "before.png");
    xdotool(&x, &["mousemove", "--window", &window, "60", "36", "click", "1"]);
    saved_by_key(&x, dir.path(), "folded.png");
    let (fx, fy) = type_into_field(&x, dir.path(), &window, "fit", "backbone");
    xdotool(&x, &["mousemove", "--window", &window, "900", "400"]);
    xdotool(&x, &["key", "Right"]);
    let (w, _, typed) = saved_by_key(&x, dir.path(), "typed.png");
    let flag_args = [&[GRO, XTC, "--frame", "1", "--fit", "backbone", "--fit-frame", "0"][..], &view[..]].concat();
    let (_, _, flag) = screenshot(&x, "flag.png", &flag_args);
    let (_, _, unfitted) = screenshot(&x, "unfitted.png", &[&[GRO, XTC, "--frame", "1"][..], &view[..]].concat());
    assert!(differing_scene_pixels(w, &unfitted, &flag) > 10_000, "fitting moved no atom");
    let differing = differing_scene_pixels(w, &typed, &flag);
    assert_eq!(differing, 0, "typed on the panel (at {fx}, {fy}) and --fit differ");
    // the RMSD the window gives for frame 1 is the backbone's in the frames `export --fit` writes,
    // by the test's own arithmetic
    let log = std::fs::read_to_string(dir.path().join("viewer.log")).unwrap();
    let said = log.lines().rev().find_map(|l| l.split_once("fitted RMSD ")).map(|(_, rest)| rest.to_string());
    let said = said.unwrap_or_else(|| panic!("no RMSD logged in {log}"));
    assert!(said.ends_with("Å at frame 1"), "{said}");
    let rmsd: f64 = said.split_whitespace().next().unwrap().parse().unwrap();
    let xyz = dir.path().join("fitted.xyz");
    let export = Command::new(env!("CARGO_BIN_EXE_atomcast"))
        .args(["export", GRO, XTC, "--select", "protein", "--whole", "--fit", "backbone", "--fit-frame", "0"])
        .args(["--frames", "0:2", "-o"])
        .arg(&xyz)
        .output()
        .unwrap();
    assert!(export.status.success(), "{}", String::from_utf8_lossy(&export.stderr));
    let text = std::fs::read_to_string(&xyz).unwrap();
    let lines: Vec<&str> = text.lines().collect();
    let n: usize = lines[0].trim().parse().unwrap();
    let atom = |frame: usize, i: usize| -> (String, [f64; 3]) {
        let l = lines[frame * (n + 2) + 2 + i];
        let mut w = l.split_whitespace();
        let element = w.next().unwrap().to_string();
        let v: Vec<f64> = w.map(|v| v.parse().unwrap()).collect();
        (element, [v[0], v[1], v[2]])
    };
    let names: Vec<String> =
        std::fs::read_to_string(GRO).unwrap().lines().skip(2).take(n).map(|l| l[10..15].trim().to_string()).collect();
    // (the last residue's O1 and O2, OPLS's C terminus, are backbone as VMD's OT1 and OXT are)
    let backbone: Vec<usize> =
        (0..n).filter(|&i| ["N", "CA", "C", "O", "O1", "O2"].contains(&names[i].as_str())).collect();
    let squares: f64 = backbone
        .iter()
        .map(|&i| {
            let (a, b) = (atom(0, i).1, atom(1, i).1);
            (0..3).map(|k| (a[k] - b[k]).powi(2)).sum::<f64>()
        })
        .sum();
    let ours = (squares / backbone.len() as f64).sqrt();
    assert!(ours > 1.0 && (ours - rmsd).abs() < 1e-3, "the window says {rmsd} Å, the exported frames {ours} Å");
    quit(&x, &mut viewer);
}

/// I saves the scene alone at the panel's image size (1920×1080 here, not the window's), and
/// prints the `atomcast render` command that draws it again: run by a shell, that command writes
/// the same pixels. The view was turned by a drag first, and the window shows frame 3 of a
/// selection coloured by residue with the cell and a depth cue, its molecules whole and fitted onto
/// frame 0 over the backbone, so each of those options has to be said.
#[test]
fn the_image_i_saves_is_drawn_again_by_the_command_it_prints() {
    let x = Xvfb::start();
    let dir = temp_dir();
    let args = [
        GRO,
        XTC,
        "--select",
        "protein and resid 1 to 120",
        "--color",
        "residue",
        "--cell",
        "--frame",
        "3",
        "--depth-cue=0.5",
        "--whole",
        "--fit",
        "backbone",
        "--fit-frame",
        "0",
    ];
    let (mut viewer, window, said) = open_window(&x, dir.path(), &args);
    xdotool(&x, &["mousemove", "--window", &window, "800", "400", "mousedown", "1"]);
    xdotool(&x, &["mousemove", "--window", &window, "870", "430", "mouseup", "1"]);
    xdotool(&x, &["key", "i"]);
    let line = printed_line(&said, "image ");
    assert!(line.contains(" --depth-cue=0.5 ") && line.contains(" --fit backbone --fit-frame 0 "), "{line}");
    assert_the_command_draws_the_image(dir.path(), &line);
    // the film it prints draws every frame in that view: its frame 3 is the image, but where two
    // atoms tie in depth to the bit (drawn after frames 0–2, the fast path orders the atoms
    // otherwise, and the first drawn keeps such a pixel: at most 10⁻⁴ of them, as perf_culling
    // allows)
    let film = printed_line(&said, "  a film of its frames, one PNG each: ");
    let film =
        film.split_once("one PNG each: atomcast ").map(|(_, c)| c.to_string()).unwrap_or_else(|| panic!("{film}"));
    assert!(film.contains(" --frames 0:10:1 "), "{film}");
    let binary = env!("CARGO_BIN_EXE_atomcast");
    let out = Command::new("sh").args(["-c", &format!("'{binary}' {film}")]).current_dir(dir.path()).output().unwrap();
    assert!(out.status.success(), "{film}: {}", String::from_utf8_lossy(&out.stderr));
    let folder = film.rsplit_once(" -o ").map(|(_, f)| f.trim_matches('\'')).unwrap_or_else(|| panic!("{film}"));
    let third = read_png(&dir.path().join(folder).join("000003.png")).unwrap();
    let image = read_png(&dir.path().join("viewer.png")).unwrap();
    let differing = image.2.chunks(3).zip(third.2.chunks(3)).filter(|(a, b)| a != b).count();
    assert!(
        differing <= 1920 * 1080 / 10_000,
        "{differing} pixels of frame 3 of `{film}` and the window's image differ"
    );
    // the depth cue holds still while the frames change: the last frame's image blends over the
    // same depths
    let range =
        |line: &str| line.split_once("--depth-cue-range ").map(|(_, r)| r.split(' ').next().unwrap_or("").to_string());
    assert!(range(&line).is_some(), "{line}");
    xdotool(&x, &["mousemove", "--window", &window, "900", "400", "key", "End"]);
    std::thread::sleep(std::time::Duration::from_secs(1));
    xdotool(&x, &["key", "i"]);
    let next = printed_line_number(&said, "image ", 1);
    assert!(next.contains(" --frame 9 "), "{next}");
    assert_eq!(range(&next), range(&line), "{next}");
    // under v4, which draws no depth cue, the command says none (render warned of it)
    xdotool(&x, &["key", "4"]);
    std::thread::sleep(std::time::Duration::from_millis(500));
    xdotool(&x, &["key", "i"]);
    let v4 = printed_line_number(&said, "image ", 2);
    assert!(v4.contains(" --shader v4 ") && !v4.contains("--depth-cue"), "{v4}");
    quit(&x, &mut viewer);
}

/// A selection that measures the frame, made when the window opened at frame 0 and drawn at the
/// last frame: the image command says `--select-frame 0`, and draws the window's pixels (the waters
/// near the protein at frame 9 are other atoms).
#[test]
fn a_selection_made_at_another_frame_is_drawn_again_by_the_command_it_prints() {
    let x = Xvfb::start();
    let dir = temp_dir();
    let args = [GRO, XTC, "--select", "protein or (water and within 3 of protein)"];
    let (mut viewer, window, said) = open_window(&x, dir.path(), &args);
    // End: the last frame (one key, so that the X server's key repeat under load cannot step twice)
    xdotool(&x, &["mousemove", "--window", &window, "900", "400", "key", "End"]);
    std::thread::sleep(std::time::Duration::from_secs(1));
    xdotool(&x, &["key", "i"]);
    let line = printed_line(&said, "image ");
    assert!(line.contains(" --frame 9 ") && line.contains(" --select-frame 0 "), "{line}");
    assert_the_command_draws_the_image(dir.path(), &line);
    quit(&x, &mut viewer);
}

/// The image (I) antialiased on the panel (its *aa* field at 2) is drawn twice as wide and high and
/// averaged down, as `atomcast render --antialias 2` does: the command it prints says so and draws
/// the same pixels, the cell's edges (drawn two pixels wide) included.
#[test]
fn an_antialiased_image_is_drawn_again_by_the_command_it_prints() {
    let x = Xvfb::start();
    let dir = temp_dir();
    let args = [GRO, "--select", "protein", "--cell"];
    let (mut viewer, window, said) = open_window_logging(&x, dir.path(), &args, "atomcast::app::panel=trace");
    // the first section folded (its header at the top left), so that the field comes into view
    saved_by_key(&x, dir.path(), "before.png");
    xdotool(&x, &["mousemove", "--window", &window, "60", "36", "click", "1"]);
    saved_by_key(&x, dir.path(), "folded.png");
    let (fx, fy) = type_into_field(&x, dir.path(), &window, "antialiasing", "2");
    xdotool(&x, &["mousemove", "--window", &window, "900", "400", "key", "i"]);
    let line = printed_line(&said, "image ");
    assert!(line.contains(" --antialias 2 "), "the field at {fx}, {fy}: {line}");
    assert_the_command_draws_the_image(dir.path(), &line);
    quit(&x, &mut viewer);
}

/// `--whole --fit backbone --frame 3`: every frame the window shows is made whole before it is
/// fitted, the first one included (it was fitted once as the file gives it, its protein in
/// pieces, 22 Å RMSD from the frame fitted onto), and frame 3 lies on itself.
/// The window opens fitted to the frame it starts at: the last frame of this XTC lies far from its
/// first (its ten atoms drift away), and a view fitted to frame 0 showed nothing of it.
#[test]
fn the_window_opens_fitted_to_the_frame_it_starts_at() {
    let x = Xvfb::start();
    let xtc = concat!(env!("CARGO_MANIFEST_DIR"), "/../shared/data/xtc_test_only_10_frame_10_atoms.xtc");
    let (w, h, rgb) = screenshot(&x, "last.png", &[xtc, "--frame", "9", "--size", "900x600"]);
    let n = atom_pixels(w, h, &rgb);
    assert!(n > 500, "frame 9 shows only {n} atom pixels");
}

/// `--frame 9 --mode once --play`: playing once from the last frame starts again from the first,
/// and the window shows it (or a frame after it). It kept frame 9's atoms on screen, named frame 0
/// by the panel: the window took the frame it opened with for frame 0.
#[test]
fn a_play_once_from_the_last_frame_shows_the_first() {
    let x = Xvfb::start();
    let dir = temp_dir();
    let (mut viewer, _, _) = open_window(&x, dir.path(), &[GRO, XTC, "--frame", "9"]);
    let (w, _, last) = saved_by_key(&x, dir.path(), "last.png");
    quit(&x, &mut viewer);
    let played = [GRO, XTC, "--frame", "9", "--mode", "once", "--play", "--fps", "0.2"];
    let (mut viewer, _, _) = open_window(&x, dir.path(), &played);
    // (frame 0 is read in a few milliseconds; the next is due five seconds on)
    std::thread::sleep(Duration::from_secs(1));
    let (_, _, first) = saved_by_key(&x, dir.path(), "played.png");
    quit(&x, &mut viewer);
    let differ = differing_scene_pixels(w, &last, &first);
    assert!(differ > 1000, "frame 9 still on screen after the play went back to frame 0 ({differ} pixels differ)");
}

/// A trajectory with a damaged frame, played for a screenshot: the playback moves past the frame
/// (the one shown before it stays on screen), and the screenshot is taken, here while the
/// playback is at the damaged frame it started at. It failed with "frame 3 cannot be read": the
/// check that spares a paused window a wait without end stopped a playing one too.
#[test]
fn a_screenshot_while_playing_past_a_damaged_frame_is_taken() {
    let x = Xvfb::start();
    let dir = temp_dir();
    let xyz = dir.path().join("damaged.xyz");
    let frames: String = (0..8)
        .map(|k| {
            let x0 = if k == 3 { "x.xxx".to_string() } else { format!("{:.3}", k as f32 * 0.5) };
            format!("2\nframe {k}\nC {x0} 0 0\nO 3 0 0\n")
        })
        .collect();
    std::fs::write(&xyz, frames).unwrap();
    let shot = |args: &[&str]| {
        let png = dir.path().join("shot.png");
        let _ = std::fs::remove_file(&png);
        let out = Command::new(env!("CARGO_BIN_EXE_atomcast"))
            .arg(&xyz)
            .args(args)
            .args(["--size", "640x400", "--screenshot"])
            .arg(&png)
            .env("DISPLAY", &x.display)
            .output()
            .unwrap();
        (out.status.success(), String::from_utf8_lossy(&out.stderr).into_owned(), read_png(&png).is_some())
    };
    // playing: taken, at the frame it starts at (3, two seconds a frame) and as it plays on
    for after in ["2", "12"] {
        let (ok, err, saved) = shot(&["--frame", "3", "--play", "--fps", "0.5", "--after-frames", after]);
        assert!(ok && saved, "after {after} redraws: {err}");
    }
    // paused at it: an error, not a wait without end
    let (ok, err, saved) = shot(&["--frame", "3", "--after-frames", "2"]);
    assert!(!ok && !saved && err.contains("frame 3 cannot be read"), "{err}");
}

#[test]
fn the_first_frame_shown_is_whole_before_it_is_fitted() {
    let x = Xvfb::start();
    let dir = temp_dir();
    let args = [GRO, XTC, "--whole", "--fit", "backbone", "--frame", "3"];
    let (mut viewer, _window, _) = open_window_logging(&x, dir.path(), &args, "atomcast::app::window=debug");
    saved_by_key(&x, dir.path(), "shown.png");
    let log = std::fs::read_to_string(dir.path().join("viewer.log")).unwrap();
    let said: Vec<&str> = log.lines().filter_map(|l| l.split_once("fitted RMSD ").map(|(_, r)| r)).collect();
    let rmsd = |r: &str| r.split_whitespace().next().and_then(|v| v.parse::<f64>().ok()).unwrap_or(f64::NAN);
    assert!(said.iter().all(|r| rmsd(r) < 3.0), "{said:?}");
    assert_eq!(said.last().copied(), Some("0.0000 Å at frame 3"), "{said:?}");
    quit(&x, &mut viewer);
}

/// R right after Home fits the first frame, as a window opened at it is fitted, not the frame
/// still on screen while the first is read (it fitted frame 9's atoms, off the first's centre).
#[test]
fn the_fitted_view_asked_for_after_home_fits_the_first_frame() {
    let x = Xvfb::start();
    let dir = temp_dir();
    let (mut viewer, _, _) = open_window(&x, dir.path(), &[GRO, XTC, "--frame", "0"]);
    let (w, _, first) = saved_by_key(&x, dir.path(), "first.png");
    quit(&x, &mut viewer);
    let (mut viewer, window9, _) = open_window(&x, dir.path(), &[GRO, XTC, "--frame", "9"]);
    let (_, _, ninth) = saved_by_key(&x, dir.path(), "ninth.png");
    assert!(differing_scene_pixels(w, &first, &ninth) > 1000, "frames 0 and 9 look alike");
    xdotool(&x, &["mousemove", "--window", &window9, "900", "400", "key", "--delay", "0", "Home", "r"]);
    // frame 0 is read and fitted after the keys: screenshots until one shows it, or a minute
    let deadline = std::time::Instant::now() + std::time::Duration::from_secs(60);
    let mut differing = usize::MAX;
    while differing > 0 && std::time::Instant::now() < deadline {
        let (_, _, fitted) = saved_by_key(&x, dir.path(), "fitted.png");
        differing = differing_scene_pixels(w, &first, &fitted);
    }
    quit(&x, &mut viewer);
    assert_eq!(differing, 0, "Home then R still differs from the window opened at frame 0 after a minute");
}

/// Turning the view redraws the scene, not the panel: the panel's strip of the window is put back
/// from the copy kept of it (`KeptPanel`; that its pixels are a full paint's is
/// `tests/egui_kept_panel.rs`), and the screenshot after the turn shows the panel whole.
#[test]
fn turning_the_view_keeps_the_panel_and_paints_only_the_scene() {
    let x = Xvfb::start();
    let dir = temp_dir();
    let (mut viewer, window, _) = open_window_logging(&x, dir.path(), &[GRO], "atomcast::app::egui_layer=trace");
    // the panel scrolled down to its statistics, whose figures change at most every STATS_HELD
    // (each redraw's time in them would make every redraw's panel another)
    xdotool(&x, &["mousemove", "--window", &window, "150", "400", "click", "--repeat", "20", "--delay", "20", "5"]);
    std::thread::sleep(std::time::Duration::from_millis(800));
    let (w, h, before) = saved_by_key(&x, dir.path(), "before.png");
    xdotool(&x, &["mousemove", "--window", &window, "800", "400", "mousedown", "1"]);
    for step in 1..=20 {
        xdotool(&x, &["mousemove", "--window", &window, &(800 + 6 * step).to_string(), "400"]);
        std::thread::sleep(std::time::Duration::from_millis(40));
    }
    xdotool(&x, &["mouseup", "1"]);
    let (_, _, after) = saved_by_key(&x, dir.path(), "after.png");
    quit(&x, &mut viewer);
    let log = std::fs::read_to_string(dir.path().join("viewer.log")).unwrap();
    let kept = log.lines().filter(|l| l.contains("panel kept: its strip put back")).count();
    assert!(kept >= 5, "the panel was painted again at every redraw of the turn ({kept} kept)");
    assert!(differing_scene_pixels(w, &before, &after) > 1000, "the view did not turn");
    // the panel's strip is there after the turn (the window's left fifth lies within it): text,
    // not background
    let light =
        after.chunks(3).enumerate().filter(|&(i, p)| (i as u32 % w) < w / 5 && p.iter().all(|&c| c > 150)).count();
    assert!(light > 500 && h > 0, "no panel text after the turn ({light} light pixels)");
}

/// A key held down repeats (the X server sends it again and again): → scrubs on through the
/// frames, but S saves one screenshot and O turns the projection once, however long they are
/// held.
#[test]
fn a_held_key_acts_once_but_the_frame_steps_scrub_on() {
    let x = Xvfb::start();
    let dir = temp_dir();
    let (mut viewer, window, said) = open_window(&x, dir.path(), &[GRO, XTC]);
    let hold = |key: &str| {
        xdotool(&x, &["mousemove", "--window", &window, "900", "400", "keydown", key]);
        std::thread::sleep(std::time::Duration::from_millis(2000));
        xdotool(&x, &["keyup", key]);
        std::thread::sleep(std::time::Duration::from_millis(500));
    };
    hold("s");
    let saved = screenshots_in(dir.path(), 1);
    std::thread::sleep(std::time::Duration::from_secs(1));
    assert_eq!(screenshots_in(dir.path(), 1).len(), saved.len(), "a held S saved more than one screenshot");
    assert_eq!(saved.len(), 1, "{saved:?}");
    hold("o");
    hold("Right");
    xdotool(&x, &["key", "i"]);
    let line = printed_line(&said, "image ");
    assert!(line.contains(" --ortho "), "a held O turned the projection an even number of times: {line}");
    let frame: usize = line.split_once(" --frame ").and_then(|(_, r)| r.split(' ').next()).unwrap().parse().unwrap();
    assert!(frame > 1, "a held → stepped to frame {frame} only: {line}");
    quit(&x, &mut viewer);
}

/// From the viewer's line `image FILE (1920×1080), drawn again by: atomcast render …` (run in
/// `dir`): the image it saved, of the protein, and the one its command writes by `sh` in its place
/// are the same pixels.
fn assert_the_command_draws_the_image(dir: &Path, line: &str) {
    let (saved, command) = line.split_once(" (1920×1080), drawn again by: ").unwrap_or_else(|| panic!("{line}"));
    let saved = dir.join(saved.trim_start_matches("image "));
    let image = within_a_minute("the image was not written whole", || read_png(&saved));
    assert_eq!((image.0, image.1), (1920, 1080));
    std::fs::rename(&saved, dir.join("viewer.png")).unwrap();
    let binary = env!("CARGO_BIN_EXE_atomcast");
    let command = command.strip_prefix("atomcast ").unwrap_or_else(|| panic!("{command}"));
    let out = Command::new("sh").args(["-c", &format!("'{binary}' {command}")]).current_dir(dir).output().unwrap();
    assert!(out.status.success(), "{command}: {}", String::from_utf8_lossy(&out.stderr));
    let again = read_png(&saved).unwrap();
    assert!(atom_pixels(1920, 1080, &again.2) > 20_000, "the protein drawn");
    let differing = image.2.chunks(3).zip(again.2.chunks(3)).filter(|(a, b)| a != b).count();
    assert_eq!(differing, 0, "pixels differ between the window's image and `{command}`");
}

/// `--eye`, `--target`, `--up` and `--fov` open the viewer at that view (as `atomcast render`
/// takes them): the command its image (I) prints names the same view, to the digit.
#[test]
fn the_view_given_on_the_command_line_is_the_view_the_window_opens_at() {
    let x = Xvfb::start();
    let dir = temp_dir();
    let view = ["--eye", "-30.5,20,-140.25", "--target", "10,-5.5,30", "--up", "0.1,1,-0.2", "--fov", "30"];
    let (mut viewer, _window, said) = open_window(&x, dir.path(), &[&[PDB][..], &view[..]].concat());
    xdotool(&x, &["key", "i"]);
    let line = printed_line(&said, "image ");
    assert!(line.contains(&view.join(" ")), "{line}");
    // O to the orthographic view (an image taken there, so that it was drawn) and back: the
    // perspective of `--fov 30` again, not of 45°
    xdotool(&x, &["key", "o", "i"]);
    let ortho = printed_line_number(&said, "image ", 1);
    assert!(ortho.contains("--ortho") && !ortho.contains("--fov"), "{ortho}");
    xdotool(&x, &["key", "o", "i"]);
    let again = printed_line_number(&said, "image ", 2);
    assert!(again.contains("--fov 30 ") && !again.contains("--ortho"), "{again}");
    quit(&x, &mut viewer);
}

/// The picks follow the trajectory, as VMD's labels do: two atoms of adk picked at frame 0, then
/// → to frame 1, and the distance between them is measured again there (the window's debug log),
/// as the test's own arithmetic on the DCD's frame 1 gives it.
#[test]
fn picked_atoms_are_measured_again_at_each_frame() {
    let x = Xvfb::start();
    let dir = temp_dir();
    let (mut viewer, window, said) = open_window_logging(&x, dir.path(), &[PDB, DCD], "atomcast::app::window=debug");
    for at in [["700", "400"], ["900", "300"]] {
        xdotool(&x, &["mousemove", "--window", &window, at[0], at[1], "click", "--repeat", "2", "--delay", "80", "1"]);
        std::thread::sleep(std::time::Duration::from_millis(300));
    }
    printed_line(&said, "distance atom ");
    let text = std::fs::read_to_string(&said).unwrap();
    let atoms: Vec<usize> = text
        .lines()
        .filter_map(|l| l.strip_prefix("picked atom "))
        .map(|l| l.split_whitespace().next().unwrap().parse().unwrap())
        .collect();
    assert_eq!(atoms.len(), 2, "{text}");
    xdotool(&x, &["key", "Right"]);
    let log = dir.path().join("viewer.log");
    let line = within_a_minute("no distance measured at frame 1", || {
        let text = std::fs::read_to_string(&log).unwrap_or_default();
        text.lines().find(|l| l.contains("distance atom") && l.ends_with("at frame 1")).map(str::to_string)
    });
    let dcd = atomcast::io::open_trajectory(Path::new(DCD)).unwrap();
    let mut frame = atomcast::io::Frame::default();
    dcd.read_frame(1, &mut frame).unwrap();
    let p = |a: usize| glam::DVec3::from_array(frame.positions[a - 1].map(f64::from));
    let (a, b) = (atoms[0], atoms[1]);
    let want = format!("distance atom {a} – atom {b}: {:.3} Å at frame 1", p(a).distance(p(b)));
    assert!(line.ends_with(&want), "{line}, expected {want}");
    // the panel's line on the last pick follows it too (it once kept frame 0's position)
    let [px, py, pz] = frame.positions[b - 1];
    let at = format!("at ({px:.3}, {py:.3}, {pz:.3}) Å at frame 1");
    let picked = within_a_minute("the picked atom's line did not follow frame 1", || {
        let text = std::fs::read_to_string(&log).unwrap_or_default();
        text.lines().find(|l| l.contains(&format!("picked atom {b} ")) && l.ends_with("at frame 1")).map(str::to_string)
    });
    assert!(picked.ends_with(&at), "{picked}, expected it to end {at}");
    quit(&x, &mut viewer);
}

/// Ctrl+O gives the keyboard to the panel's field of files to open, the files shown selected: a
/// path typed (over them: it once went after them) and entered opens that file in the same window,
/// and its scene is, to the pixel, the one the viewer opens with on it. A file that does not exist
/// is refused and the scene stays. A bare trajectory of the system shown opens with its topology,
/// as a dropped one does (it once opened alone, every atom of unknown element).
#[test]
fn ctrl_o_opens_other_files_in_the_same_window() {
    let x = Xvfb::start();
    let dir = temp_dir();
    let hvr = concat!(env!("CARGO_MANIFEST_DIR"), "/../shared/data/1hvr.pdb");
    let (mut viewer, window, _) = open_window(&x, dir.path(), &[GRO, XTC]);
    // the pointer over the scene, where it then stays
    xdotool(&x, &["mousemove", "--window", &window, "700", "300"]);
    let (w, _, adk) = saved_by_key(&x, dir.path(), "adk.png");
    let open = |path: &str| {
        xdotool(&x, &["key", "ctrl+o"]);
        std::thread::sleep(std::time::Duration::from_millis(300));
        xdotool(&x, &["type", "--delay", "10", path]);
        xdotool(&x, &["key", "Return"]);
        std::thread::sleep(std::time::Duration::from_secs(1));
        // a refused file keeps the keyboard in the field (to mend the name); Escape gives it back,
        // or S would go into the field
        xdotool(&x, &["key", "Escape"]);
        std::thread::sleep(std::time::Duration::from_millis(300));
    };
    open(&format!("{}/none.pdb", dir.path().display()));
    let (_, _, refused) = saved_by_key(&x, dir.path(), "refused.png");
    assert_eq!(differing_scene_pixels(w, &adk, &refused), 0, "a missing file changed the scene");
    open(XTC);
    let (_, _, reopened) = saved_by_key(&x, dir.path(), "reopened.png");
    assert_eq!(differing_scene_pixels(w, &adk, &reopened), 0, "the XTC alone did not open with the GRO shown");
    open(hvr);
    let (_, _, opened) = saved_by_key(&x, dir.path(), "opened.png");
    // the wheel zooms the file opened with the pointer where it was (it did nothing until the
    // pointer moved: the new file's window state had the pointer at the corner, over the panel).
    // Before another viewer opens, whose window the pointer would cross
    for _ in 0..3 {
        xdotool(&x, &["click", "4"]);
    }
    std::thread::sleep(std::time::Duration::from_millis(500));
    let (_, _, zoomed) = saved_by_key(&x, dir.path(), "zoomed.png");
    assert!(differing_scene_pixels(w, &opened, &zoomed) > 10_000, "the wheel did not zoom the file opened");
    let (_, _, fresh) = screenshot(&x, "fresh.png", &[hvr]);
    assert!(differing_scene_pixels(w, &adk, &fresh) > 10_000, "1HVR looks like adk");
    assert_eq!(differing_scene_pixels(w, &opened, &fresh), 0, "opened in the window and opened fresh differ");
    quit(&x, &mut viewer);
}

/// Files opened (Ctrl+O) while a trajectory plays go on playing, as the playback settings stay,
/// and the window's title names them: once the title names adk's DIMS trajectory, screenshots a
/// while apart show different frames.
#[test]
fn files_opened_while_playing_go_on_playing_under_their_name() {
    let x = Xvfb::start();
    let dir = temp_dir();
    let (mut viewer, _window, _) = open_window(&x, dir.path(), &[GRO, XTC, "--play", "--fps", "20"]);
    saved_by_key(&x, dir.path(), "playing.png");
    xdotool(&x, &["key", "ctrl+o"]);
    std::thread::sleep(std::time::Duration::from_millis(300));
    xdotool(&x, &["type", "--delay", "10", &format!("{PDB} {DCD}")]);
    xdotool(&x, &["key", "Return"]);
    within_a_minute("the window's title did not name the files opened", || {
        let found =
            Command::new("xdotool").args(["search", "--name", "adk_dims.dcd"]).env("DISPLAY", &x.display).output();
        found.ok().filter(|o| o.status.success() && !o.stdout.is_empty()).map(|_| ())
    });
    let (w, _, first) = saved_by_key(&x, dir.path(), "first.png");
    within_a_minute("the files opened did not play (paused after Ctrl+O?)", || {
        std::thread::sleep(std::time::Duration::from_millis(500));
        let (_, _, later) = saved_by_key(&x, dir.path(), "later.png");
        (differing_scene_pixels(w, &first, &later) > 0).then_some(())
    });
    quit(&x, &mut viewer);
}

/// A selection that measures the frame, made before W makes the molecules whole, is made again
/// with them whole (as `atomcast render --whole --select …` makes it): the command the image
/// prints draws the window's image. Before, the window kept the waters chosen with the molecules
/// as the file has them, and 15,043 pixels differed.
#[test]
fn a_measuring_selection_is_made_again_when_w_makes_the_molecules_whole() {
    let x = Xvfb::start();
    let dir = temp_dir();
    let args = [GRO, "--select", "protein or (water and same residue as within 3 of protein)"];
    let (mut viewer, window, said) = open_window(&x, dir.path(), &args);
    saved_by_key(&x, dir.path(), "before.png");
    xdotool(&x, &["mousemove", "--window", &window, "900", "400", "key", "w"]);
    std::thread::sleep(std::time::Duration::from_secs(1));
    xdotool(&x, &["key", "i"]);
    let line = printed_line(&said, "image ");
    assert!(line.contains(" --whole") && line.contains(" --select "), "{line}");
    assert_the_command_draws_the_image(dir.path(), &line);
    quit(&x, &mut viewer);
}

/// A colouring chosen stays when other files open (Ctrl+O), as the radius and projection do:
/// 1HVR by chain, then adk's PDB opened in the window, is adk's PDB opened by chain.
#[test]
fn a_colouring_chosen_stays_when_other_files_open() {
    let x = Xvfb::start();
    let dir = temp_dir();
    let data = |name: &str| format!("{}/../shared/data/{name}", env!("CARGO_MANIFEST_DIR"));
    let (hvr, adk) = (data("1hvr.pdb"), data("adk_open.pdb"));
    // the fresh images first: a viewer started beside the window would take its keyboard (no
    // window manager gives the focus back)
    let (w, _, by_chain) = screenshot(&x, "chain.png", &[&adk, "--color", "chain"]);
    let (_, _, by_element) = screenshot(&x, "element.png", &[&adk]);
    assert!(differing_scene_pixels(w, &by_chain, &by_element) > 10_000, "adk by chain looks as by element");
    let (mut viewer, _window, _) = open_window(&x, dir.path(), &[&hvr, "--color", "chain"]);
    // a first screenshot: the window is up and takes keys (a Ctrl+O before it was lost)
    saved_by_key(&x, dir.path(), "hvr.png");
    xdotool(&x, &["key", "ctrl+o"]);
    std::thread::sleep(std::time::Duration::from_millis(300));
    xdotool(&x, &["type", "--delay", "10", &adk]);
    xdotool(&x, &["key", "Return"]);
    // the file is open once the window's title names it: the field has then given the keyboard
    // back (an S pressed before Enter was taken went into the field)
    within_a_minute("the window's title does not name adk_open.pdb", || {
        let found = Command::new("xdotool").args(["search", "--name", "adk_open"]).env("DISPLAY", &x.display).output();
        found.ok().filter(|f| !f.stdout.is_empty()).map(|_| ())
    });
    // the window's screenshot, once the file is drawn (a loaded machine takes a while)
    within_a_minute("the window did not show adk by chain (the colouring chosen did not stay?)", || {
        let (_, _, opened) = saved_by_key(&x, dir.path(), "opened.png");
        (differing_scene_pixels(w, &opened, &by_chain) == 0).then_some(())
    });
    quit(&x, &mut viewer);
}

/// `--follow` started before the job wrote a whole frame (here, before its trajectory exists)
/// opens on the topology's own frame, says so, and waits: the image is the structure's, as the
/// structure alone opens.
#[test]
fn following_a_trajectory_not_yet_written_shows_the_topology_meanwhile() {
    let x = Xvfb::start();
    let dir = temp_dir();
    let missing = dir.path().join("traj.xtc");
    let png = dir.path().join("waiting.png");
    let out = Command::new(env!("CARGO_BIN_EXE_atomcast"))
        .args(["view", "--follow", GRO, missing.to_str().unwrap(), "--screenshot", png.to_str().unwrap()])
        .env("DISPLAY", &x.display)
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{err}");
    assert!(err.contains("until it holds a whole frame") && err.contains("traj.xtc"), "{err}");
    let (w, _, waiting) = read_png(&png).unwrap();
    let (_, _, structure) = screenshot(&x, "structure.png", &[GRO]);
    assert_eq!(differing_scene_pixels(w, &waiting, &structure), 0, "not the topology's frame");
    // a selection made at a frame cannot be made before there is one: refused, said why
    let select = Command::new(env!("CARGO_BIN_EXE_atomcast"))
        .args(["view", "--follow", GRO, missing.to_str().unwrap(), "--select", "protein"])
        .env("DISPLAY", &x.display)
        .output()
        .unwrap();
    assert_eq!(select.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&select.stderr).contains("holds none yet"));
    // without --follow, a missing trajectory is an error naming it, as before
    let plain = Command::new(env!("CARGO_BIN_EXE_atomcast"))
        .args(["view", GRO, missing.to_str().unwrap(), "--screenshot", png.to_str().unwrap()])
        .env("DISPLAY", &x.display)
        .output()
        .unwrap();
    assert_eq!(plain.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&plain.stderr).contains("traj.xtc"));
}

/// A trajectory whose last frame is cut (or still being written): opened, the terminal warns of
/// the incomplete frame; followed, it does not (it said the frame was "ignored", and took it a
/// second later), as the panel does not.
#[test]
fn a_followed_files_last_frame_being_written_is_no_warning_on_the_terminal() {
    let x = Xvfb::start();
    let dir = temp_dir();
    let cut = dir.path().join("cut.xtc");
    let bytes = std::fs::read(XTC).unwrap();
    std::fs::write(&cut, &bytes[..bytes.len() - 1000]).unwrap();
    let png = dir.path().join("cut.png");
    let run = |follow: bool| {
        let out = Command::new(env!("CARGO_BIN_EXE_atomcast"))
            .arg("view")
            .args(follow.then_some("--follow"))
            .args([GRO, cut.to_str().unwrap(), "--screenshot", png.to_str().unwrap()])
            .env("DISPLAY", &x.display)
            .env("ATOMCAST_NO_INDEX_CACHE", "1")
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&out.stderr).into_owned();
        assert!(out.status.success(), "{err}");
        err
    };
    let opened = run(false);
    assert!(opened.contains("incomplete frame") && opened.contains("cut.xtc"), "{opened}");
    let followed = run(true);
    assert!(!followed.contains("incomplete frame"), "{followed}");
}

/// With the panel hidden (P), news shows over the scene for a while: "saved …" after S. A second
/// S within that while saves the scene without it, the same pixels as the first.
#[test]
fn a_screenshot_with_the_panel_hidden_holds_no_news() {
    let x = Xvfb::start();
    let dir = temp_dir();
    let (mut viewer, window, _) = open_window(&x, dir.path(), &[GRO]);
    // the window takes keys once its first frames are drawn
    std::thread::sleep(std::time::Duration::from_secs(2));
    xdotool(&x, &["mousemove", "--window", &window, "900", "400"]);
    xdotool(&x, &["key", "p"]);
    std::thread::sleep(std::time::Duration::from_secs(1));
    let (w, h, first) = saved_by_key(&x, dir.path(), "first.png");
    let (_, _, second) = saved_by_key(&x, dir.path(), "second.png");
    // no panel: its left part holds only the scene's background, its text gone
    let background = first.get(..3).unwrap().to_vec();
    let left: Vec<&[u8]> = first.chunks(3).enumerate().filter(|(i, _)| (*i as u32 % w) < 250).map(|(_, p)| p).collect();
    assert!(left.iter().all(|p| *p == background), "the panel is not hidden");
    assert!(atom_pixels(w, h, &first) > 10_000, "the scene shows atoms");
    let differing = first.chunks(3).zip(second.chunks(3)).filter(|(p, q)| p != q).count();
    assert_eq!(differing, 0, "the second screenshot differs from the first (the news of the first in it?)");
    quit(&x, &mut viewer);
}

/// Every frame is shown by default, as VMD, PyMOL and OVITO play: adk played once at 1000 fps,
/// far faster than a frame is read and drawn here, puts each of its 9 frames after the first on
/// screen and ends on the last. With `--skip-frames` playback keeps time instead, so it reaches
/// the last frame having shown fewer (1–3 here): the 9 frames span 9 ms at 1000 fps, and no
/// machine reads and draws each of adk's 47,681 atoms within the millisecond that showing them
/// all would need.
#[test]
fn playing_shows_every_frame_unless_asked_to_skip() {
    let x = Xvfb::start();
    let dir = temp_dir();
    // one view for every run (the window fits the frame it opens at: frame 0 when it plays, frame
    // 9 for the still one)
    let view = ["--eye", "59.8,40.2,280", "--target", "59.8,40.2,28.3", "--up", "0,1,0"];
    let played = |name: &str, extra: &[&str]| {
        let png = dir.path().join(name);
        let out = Command::new(env!("CARGO_BIN_EXE_atomcast"))
            .args([GRO, XTC, "--play", "--mode", "once", "--fps", "1000", "--after-frames", "60"])
            .args(view)
            .args(extra)
            .args(["--size", "640x480", "--screenshot", png.to_str().unwrap()])
            .env("DISPLAY", &x.display)
            .output()
            .unwrap();
        let stdout = String::from_utf8_lossy(&out.stdout).into_owned();
        assert!(out.status.success(), "viewer failed: {}", String::from_utf8_lossy(&out.stderr));
        (frames_shown(&stdout), read_png(&png).unwrap())
    };
    let (every, (w, _, last)) = played("every.png", &[]);
    assert_eq!(every, 9, "frames shown after the first, playing every frame");
    let (_, _, frame9) =
        screenshot(&x, "frame9.png", &[&[GRO, XTC, "--frame", "9", "--size", "640x480"][..], &view].concat());
    assert_eq!(differing_scene_pixels(w, &last, &frame9), 0, "played to the last frame");
    let (skipping, (_, _, last)) = played("skipping.png", &["--skip-frames"]);
    assert!((1..every).contains(&skipping), "{skipping} frames shown after the first, skipping");
    assert_eq!(differing_scene_pixels(w, &last, &frame9), 0, "skipping, played to the last frame too");
}

/// A trajectory whose frames take longer to read than the playback period still plays: playback
/// waits for the frame it wants instead of running ahead of the reader. 200,000 random atoms, 24
/// frames (more than the stream's ring holds), played at 1000 fps: a frame takes ≈ 10 ms to decode
/// here, ten periods. While playing, a scripted screenshot redraws when a frame is due or arrives,
/// so about every second redraw shows a new frame (28–30 of 60 here, however slow the decode).
/// Before the fix the wanted frame was always ahead of the one being decoded: 0–2 of 60.
#[test]
fn playing_faster_than_frames_decode_still_shows_them() {
    let dir = temp_dir();
    let (gro, xtc) = (dir.path().join("random.gro"), dir.path().join("random.xtc"));
    let generated = Command::new(env!("CARGO_BIN_EXE_atomcast"))
        .args(["generate", "random", "--atoms", "200000", "--frames", "24", "-o", xtc.to_str().unwrap()])
        .args(["--write-top", gro.to_str().unwrap()])
        .output()
        .unwrap();
    assert!(generated.status.success(), "generate failed: {}", String::from_utf8_lossy(&generated.stderr));
    let x = Xvfb::start_alone();
    let png_path = dir.path().join("playing.png");
    let out = Command::new(env!("CARGO_BIN_EXE_atomcast"))
        .args([gro.to_str().unwrap(), xtc.to_str().unwrap(), "--play", "--fps", "1000", "--after-frames", "60"])
        .args(["--size", "320x240", "--screenshot", png_path.to_str().unwrap()])
        .env("DISPLAY", &x.display)
        // a file about to be deleted: no entry in the user's index cache
        .env("ATOMCAST_NO_INDEX_CACHE", "1")
        .output()
        .unwrap();
    assert!(out.status.success(), "viewer failed: {}", String::from_utf8_lossy(&out.stderr));
    let stdout = String::from_utf8_lossy(&out.stdout);
    let shown = frames_shown(&stdout);
    // redraws, not time: a count far from the bug's 0–2, and clear of the 14 a heavily loaded
    // machine once gave (a redraw that found its frame not yet decoded shows the one before)
    assert!(shown >= 10, "only {shown} trajectory frames reached the screen in 60 redraws: {stdout}");
}

/// `bench playback` times trajectory frames, not redraws: its playing phase shows every frame it
/// asks for (it used to play at 1000 fps and count redraws, most of which showed no new frame).
#[test]
fn bench_playback_shows_every_frame_it_times() {
    let x = Xvfb::start();
    let out = Command::new(env!("CARGO_BIN_EXE_atomcast"))
        .args(["bench", "playback", GRO, XTC, "--frames", "8", "--idle", "0.2", "--size", "320x240"])
        .env("DISPLAY", &x.display)
        .output()
        .unwrap();
    assert!(out.status.success(), "bench failed: {}", String::from_utf8_lossy(&out.stderr));
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(stdout.contains("frames shown while playing: 8 of 8 asked for"), "{stdout}");
    assert!(stdout.contains("playing / static frame time: "), "{stdout}");
}

#[test]
fn a_bad_file_is_an_error_naming_it_not_a_window() {
    let bad = concat!(env!("CARGO_MANIFEST_DIR"), "/../shared/data/bad/empty.dcd");
    let out = Command::new(env!("CARGO_BIN_EXE_atomcast")).arg(bad).env_remove("DISPLAY").output().unwrap();
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.starts_with("error: ") && err.contains("empty.dcd"), "{err}");
}

/// With no display the viewer says so in its own words (winit's name a line of its source), and
/// what to do instead, after reading the file.
#[test]
fn no_display_is_an_error_that_says_what_to_do() {
    let pdb = concat!(env!("CARGO_MANIFEST_DIR"), "/../shared/data/1hvr.pdb");
    let out = Command::new(env!("CARGO_BIN_EXE_atomcast"))
        .arg(pdb)
        .env_remove("DISPLAY")
        .env_remove("WAYLAND_DISPLAY")
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(1));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("no display") && err.contains("xvfb-run") && !err.contains(".rs:"), "{err}");
}

/// `xdotool` on the test's display (XTest: the X server sees a real pointer and keyboard).
fn xdotool(x: &Xvfb, args: &[&str]) {
    let out = Command::new("xdotool")
        .args(args)
        .env("DISPLAY", &x.display)
        .output()
        .unwrap_or_else(|e| panic!("cannot run xdotool ({e}); install the `xdotool` package (.ci/run does)"));
    assert!(out.status.success(), "xdotool {args:?} failed: {}", String::from_utf8_lossy(&out.stderr));
}

/// A viewer started by a test, killed if the test fails before it exits.
struct Running(Child);

impl Drop for Running {
    fn drop(&mut self) {
        let _ = self.0.kill();
        let _ = self.0.wait();
    }
}

/// What `poll` gives, asked every 50 ms until it gives something; fails the test naming `what` after
/// a minute (a generous bound for a loaded machine: nothing here is timed).
fn within_a_minute<T>(what: &str, mut poll: impl FnMut() -> Option<T>) -> T {
    let deadline = Instant::now() + Duration::from_secs(60);
    loop {
        if let Some(v) = poll() {
            return v;
        }
        assert!(Instant::now() < deadline, "{what} within a minute");
        std::thread::sleep(Duration::from_millis(50));
    }
}

/// The screenshots S saved (`atomcast-….png`, named by the time) that lie whole in the viewer's
/// working directory `dir`, oldest first.
fn whole_screenshots(dir: &Path) -> Option<Vec<PathBuf>> {
    let mut saved: Vec<PathBuf> = std::fs::read_dir(dir)
        .unwrap()
        .filter_map(|e| e.ok())
        .map(|e| e.path())
        .filter(|p| {
            let name = p.file_name().and_then(|n| n.to_str()).unwrap_or_default();
            name.starts_with("atomcast-") && name.ends_with(".png")
        })
        .collect();
    saved.sort();
    saved.iter().all(|p| read_png(p).is_some()).then_some(saved)
}

/// Wait until `count` screenshots that S saved lie whole in the viewer's working directory `dir`;
/// their paths.
fn screenshots_in(dir: &Path, count: usize) -> Vec<PathBuf> {
    within_a_minute(&format!("S did not save {count} screenshots in {}", dir.display()), || {
        whole_screenshots(dir).filter(|saved| saved.len() >= count)
    })
}

/// Press S in the viewer, wait for the PNG it saves, and move it to `name` (so that the next one is
/// looked for alone); its image. A key that a window busy on a loaded machine did not take is
/// pressed again after 20 s, twice at most; a second image that a slow first key then saves too is
/// removed.
fn saved_by_key(x: &Xvfb, dir: &Path, name: &str) -> (u32, u32, Vec<u8>) {
    let mut found = None;
    let mut presses = 0;
    while found.is_none() && presses < 3 {
        xdotool(x, &["key", "s"]);
        presses += 1;
        let deadline = Instant::now() + Duration::from_secs(20);
        while found.is_none() && Instant::now() < deadline {
            found = whole_screenshots(dir).and_then(|saved| saved.into_iter().next());
            std::thread::sleep(Duration::from_millis(50));
        }
    }
    let path = found.unwrap_or_else(|| panic!("S did not save a screenshot in {} within a minute", dir.display()));
    let image = read_png(&path).unwrap();
    std::fs::rename(&path, dir.join(name)).unwrap();
    if presses > 1 {
        std::thread::sleep(Duration::from_secs(2));
        for extra in whole_screenshots(dir).unwrap_or_default() {
            let _ = std::fs::remove_file(extra);
        }
    }
    image
}

/// Scene pixels that differ between two images of one size: right of the panel, which is about 300
/// pixels wide whatever the window's size (its scroll bar, which fades in and out, lies at 290 in a
/// window 640 wide: past 2/5 of it, where [`atom_pixels`] starts).
fn differing_scene_pixels(w: u32, a: &[u8], b: &[u8]) -> usize {
    let left = (w * 2 / 5).max(PANEL_EDGE.min(w / 2));
    a.chunks(3).zip(b.chunks(3)).enumerate().filter(|&(i, (p, q))| (i as u32 % w) >= left && p != q).count()
}

/// Past the panel's right edge (and its scroll bar), pixels.
const PANEL_EDGE: u32 = 310;

/// Press Ctrl+Q in the viewer and wait for it to exit, successfully.
fn quit(x: &Xvfb, viewer: &mut Running) {
    xdotool(x, &["key", "ctrl+q"]);
    let status = within_a_minute("the viewer did not exit on Ctrl+Q", || viewer.0.try_wait().unwrap());
    assert!(status.success(), "the viewer exited with {status}");
}

/// Start the viewer with `args` in `dir` on `x`, and wait for its window, focused (no
/// window manager: the keyboard goes to the window that has the focus): the viewer, the window's
/// id for xdotool, and the file its standard output goes to. Its messages go to files, so that a
/// viewer that stops early says why.
fn open_window(x: &Xvfb, dir: &Path, args: &[&str]) -> (Running, String, PathBuf) {
    open_window_logging(x, dir, args, "warn")
}

/// [`open_window`] with `RUST_LOG` set to `filter` (the log goes to `viewer.log` in `dir`).
fn open_window_logging(x: &Xvfb, dir: &Path, args: &[&str], filter: &str) -> (Running, String, PathBuf) {
    let log = dir.join("viewer.log");
    let said = dir.join("viewer.out");
    let child = Command::new(env!("CARGO_BIN_EXE_atomcast"))
        .args(args)
        .current_dir(dir)
        .env("DISPLAY", &x.display)
        .env("RUST_LOG", filter)
        .stdout(std::fs::File::create(&said).unwrap())
        .stderr(std::fs::File::create(&log).unwrap())
        .spawn()
        .unwrap();
    let mut viewer = Running(child);
    // the window, once mapped (its title names the file; a search that finds none fails)
    let window = within_a_minute("no viewer window", || {
        let found = Command::new("xdotool").args(["search", "--name", "atomcast"]).env("DISPLAY", &x.display).output();
        let found = found.unwrap_or_else(|e| panic!("cannot run xdotool ({e}); install the `xdotool` package"));
        if let Some(status) = viewer.0.try_wait().unwrap() {
            let said = std::fs::read_to_string(&log).unwrap_or_default();
            panic!("the viewer exited ({status}) before its window showed:\n{said}");
        }
        String::from_utf8_lossy(&found.stdout).split_whitespace().next().map(str::to_string)
    });
    xdotool(x, &["windowfocus", "--sync", &window]);
    (viewer, window, said)
}

/// Type `text` and Enter into the panel's field that the viewer's trace log (`open_window_logging`
/// with `atomcast::app::panel=trace`) last placed as "the `name`'s field at [x y]" (points; one
/// pixel each under Xvfb), clicked there first and all it held selected (`text` replaces it);
/// returns where it clicked. The field gives the
/// keyboard back once Enter is taken, so a key typed before that would go into it: this waits.
fn type_into_field(x: &Xvfb, dir: &Path, window: &str, name: &str, text: &str) -> (String, String) {
    let place = || {
        let log = std::fs::read_to_string(dir.join("viewer.log")).unwrap();
        let mark = format!("the {name}'s field at [");
        let at = log.lines().rev().find_map(|l| l.split_once(mark.as_str())).map(|(_, rest)| rest.to_string());
        let at = at.and_then(|r| r.split_once(']').map(|(xy, _)| xy.to_string()));
        let at = at.unwrap_or_else(|| panic!("no {name} field in {log}"));
        let (fx, fy) = at.split_once(' ').unwrap();
        (fx.parse::<f32>().unwrap().round(), fy.parse::<f32>().unwrap().round())
    };
    // a field below the panel's view (the window is 800 high, the status line pinned under the
    // controls) is scrolled up to first, a few notches of the wheel over the panel at a time
    let (mut fx, mut fy) = place();
    for _ in 0..10 {
        if fy < 740.0 {
            break;
        }
        xdotool(x, &["mousemove", "--window", window, "150", "400", "click", "--repeat", "3", "5"]);
        std::thread::sleep(std::time::Duration::from_millis(500));
        (fx, fy) = place();
    }
    let (fx, fy) = (fx.to_string(), fy.to_string());
    xdotool(x, &["mousemove", "--window", window, &fx, &fy, "click", "1"]);
    xdotool(x, &["key", "ctrl+a"]);
    xdotool(x, &["type", "--delay", "30", text]);
    xdotool(x, &["key", "Return"]);
    std::thread::sleep(std::time::Duration::from_secs(1));
    (fx, fy)
}

/// The first line the viewer printed that starts with `start`, waited for.
fn printed_line(said: &Path, start: &str) -> String {
    printed_line_number(said, start, 0)
}

/// The `n`-th (from 0) line the viewer printed that starts with `start`, waited for.
fn printed_line_number(said: &Path, start: &str, n: usize) -> String {
    within_a_minute(&format!("no line `{start}…` printed (number {n})"), || {
        let text = std::fs::read_to_string(said).unwrap_or_default();
        text.lines().filter(|l| l.starts_with(start)).nth(n).map(str::to_string)
    })
}

/// `--select` through the window: one atom of the adk system alone (atom 100, LEU 5's O), in the
/// fitted view of it, on the background `--background` asks for; a double-click on it names atom 100 as the GRO file gives it (the drawn
/// atom's index maps back to the file's), at the file's position.
#[test]
fn a_selected_atom_is_drawn_alone_and_picked_by_its_number_in_the_file() {
    let x = Xvfb::start();
    let dir = temp_dir();
    let args = [GRO, "--size", "800x500", "--select", "serial 100", "--background", "1,1,1"];
    let (mut viewer, window, said) = open_window(&x, dir.path(), &args);
    let (w, h, start) = saved_by_key(&x, dir.path(), "start.png");
    assert_eq!(start[(w as usize - 1) * 3..w as usize * 3], [255, 255, 255], "a white background");
    // one atom fitted: a disc over much of the scene
    let atoms = atom_pixels(w, h, &start);
    assert!(atoms > 10_000, "only {atoms} atom pixels for the one atom selected");
    // the pointer over the panel first, then straight onto the atom: egui still places the pointer
    // over the panel until it runs a frame, and the double-click was lost
    xdotool(&x, &["mousemove", "--window", &window, "150", "480"]);
    std::thread::sleep(std::time::Duration::from_millis(400));
    xdotool(&x, &["mousemove", "--window", &window, "560", "250", "click", "--repeat", "2", "--delay", "80", "1"]);
    let named = printed_line(&said, "picked atom ");
    // the atom's line in the file (two header lines first), its fields by column, nm → Å
    let gro = std::fs::read_to_string(GRO).unwrap();
    let line = gro.lines().nth(2 + 99).unwrap();
    let (resnum, resname, name) = (line[0..5].trim(), line[5..10].trim(), line[10..15].trim());
    let nm = |a: usize| line[20 + 8 * a..28 + 8 * a].trim().parse::<f64>().unwrap() * 10.0;
    let expected =
        format!("picked atom 100 {name} (O), {resname} {resnum} at ({:.3}, {:.3}, {:.3}) Å", nm(0), nm(1), nm(2));
    assert_eq!(named, expected);
    // the same atom again is one pick: no distance of 0 Å from itself
    std::thread::sleep(std::time::Duration::from_millis(600));
    xdotool(&x, &["click", "--repeat", "2", "--delay", "80", "1"]);
    assert_eq!(printed_line_number(&said, "picked atom ", 1), expected);
    std::thread::sleep(std::time::Duration::from_millis(300));
    let text = std::fs::read_to_string(&said).unwrap();
    assert!(!text.contains("distance"), "a distance of the atom from itself: {text}");
    quit(&x, &mut viewer);
}

/// A double-click picks what the version shown draws there, as the image's picking ids name it:
/// one atom of adk fitted, its sphere in best and its unit cube in v1 (side 1 Å, inside the
/// sphere of 1.2 Å). Where best draws the sphere and v1 draws background, v1 picks nothing (a ray
/// test on the spheres picked the atom there); on the cube it picks it. v0, whose cubes all sit at
/// the origin, picks nothing and says why.
#[test]
fn a_double_click_picks_what_the_version_draws() {
    let x = Xvfb::start();
    let dir = temp_dir();
    let args = [GRO, "--size", "800x500", "--select", "serial 100", "--background", "1,1,1"];
    let (mut viewer, window, said) = open_window(&x, dir.path(), &args);
    let (w, h, sphere) = saved_by_key(&x, dir.path(), "best.png");
    xdotool(&x, &["key", "1"]);
    std::thread::sleep(std::time::Duration::from_millis(500));
    let (_, _, cube) = saved_by_key(&x, dir.path(), "v1.png");
    let white = |img: &[u8], x: u32, y: u32| {
        let i = ((y * w + x) * 3) as usize;
        img[i..i + 3].iter().all(|&v| v > 240)
    };
    // along the middle row, right of the panel: where the sphere shows and the cube does not, and
    // where the cube shows
    let y = h / 2;
    let row = (w * 2 / 5)..w;
    let ring: Vec<u32> = row.clone().filter(|&x| !white(&sphere, x, y) && white(&cube, x, y)).collect();
    let on_cube: Vec<u32> = row.filter(|&x| !white(&cube, x, y)).collect();
    assert!(ring.len() > 20 && on_cube.len() > 20, "ring {} px, cube {} px along row {y}", ring.len(), on_cube.len());
    let beside = ring.iter().copied().filter(|&x| x > *on_cube.last().unwrap()).collect::<Vec<_>>();
    assert!(beside.len() > 10, "no sphere right of the cube along row {y}");
    let double_click = |at: u32| {
        let (sx, sy) = (at.to_string(), y.to_string());
        xdotool(&x, &["mousemove", "--window", &window, &sx, &sy, "click", "--repeat", "2", "--delay", "80", "1"]);
        std::thread::sleep(std::time::Duration::from_millis(700));
    };
    double_click(beside[beside.len() / 2]);
    let text = std::fs::read_to_string(&said).unwrap();
    assert!(!text.contains("picked atom"), "v1 picked an atom where it draws none: {text}");
    double_click(on_cube[on_cube.len() / 2]);
    let named = printed_line(&said, "picked atom ");
    assert!(named.starts_with("picked atom 100 O (O)"), "{named}");
    xdotool(&x, &["key", "0"]);
    std::thread::sleep(std::time::Duration::from_millis(500));
    double_click(on_cube[on_cube.len() / 2]);
    printed_line(&said, "v0 draws every atom's cube at the origin");
    assert_eq!(std::fs::read_to_string(&said).unwrap().matches("picked atom").count(), 1);
    quit(&x, &mut viewer);
}

/// The panel's edge is grabbed a few pixels either side of it: a drag that starts just right of
/// it, over the scene, is the panel's (egui resizes it, where it saw the pointer rest on the edge)
/// and leaves the view as it was. It also turned the scene.
#[test]
fn a_drag_from_the_panels_edge_turns_nothing() {
    let x = Xvfb::start();
    let dir = temp_dir();
    let (mut viewer, window, said) = open_window(&x, dir.path(), &[GRO, "--size", "800x500"]);
    // where the scene starts along the bottom row: the first pixel of the scene's background
    let (w, h, rgb) = saved_by_key(&x, dir.path(), "before.png");
    let px = |x: u32, y: u32| rgb[((y * w + x) * 3) as usize..((y * w + x) * 3 + 3) as usize].to_vec();
    let background = px(w - 1, h - 1);
    let edge = (0..w).find(|&x| px(x, h - 3) == background).unwrap();
    assert!((200..400).contains(&edge), "the scene starts at x = {edge}");
    xdotool(&x, &["key", "i"]);
    let view = printed_line(&said, "image ");
    let eye = |line: &str| line.split("--eye ").nth(1).and_then(|r| r.split(' ').next()).unwrap().to_string();
    // resting there first, as a hand does, then a drag to the right in steps
    let start = (edge + 1).to_string();
    xdotool(&x, &["mousemove", "--window", &window, &start, "300"]);
    std::thread::sleep(std::time::Duration::from_millis(300));
    xdotool(&x, &["mousedown", "1"]);
    for step in 1..=6 {
        let at = (edge + 1 + 10 * step).to_string();
        xdotool(&x, &["mousemove", "--window", &window, &at, "300"]);
        std::thread::sleep(std::time::Duration::from_millis(60));
    }
    xdotool(&x, &["mouseup", "1"]);
    std::thread::sleep(std::time::Duration::from_millis(300));
    xdotool(&x, &["key", "i"]);
    let again = printed_line_number(&said, "image ", 1);
    assert_eq!(eye(&again), eye(&view), "the view turned: {view} then {again}");
    quit(&x, &mut viewer);
}

/// The mouse as a user drives it, through the X server and winit: a drag across the scene turns
/// the view (the image changes), the same drag back undoes it (the image returns, to the last bit
/// but for a few pixels); wheel notches toward the scene zoom in (more of the scene is atoms) and
/// as many away zoom back out (over the panel they zoom nothing); two screenshots in one second are two files. Each image is the one S
/// saves, as a user would take it. The maps from pixels and notches to angles and distances are
/// checked in `app/input.rs`; this checks that the window delivers them.
#[test]
fn a_mouse_drag_turns_the_view_and_the_wheel_zooms_it() {
    let x = Xvfb::start();
    let dir = temp_dir();
    let (mut viewer, window, said) = open_window(&x, dir.path(), &[GRO, "--size", "800x500"]);
    xdotool(&x, &["mousemove", "--window", &window, "560", "250"]);
    let (w, h, start) = saved_by_key(&x, dir.path(), "start.png");
    assert_eq!((w, h), (800, 500));
    let atoms = atom_pixels(w, h, &start);
    assert!(atoms > 10_000, "only {atoms} atom pixels at the start");

    // drag with the left button, 120 px to the right in steps, as a hand would
    let drag = |from: i32, to: i32| {
        xdotool(&x, &["mousemove", "--window", &window, &from.to_string(), "250", "mousedown", "1"]);
        for k in 1..=6 {
            let at = from + (to - from) * k / 6;
            xdotool(&x, &["mousemove", "--window", &window, &at.to_string(), "250"]);
        }
        xdotool(&x, &["mouseup", "1"]);
    };
    drag(500, 620);
    let (_, _, turned) = saved_by_key(&x, dir.path(), "turned.png");
    let changed = differing_scene_pixels(w, &start, &turned);
    assert!(changed > atoms / 4, "a 120 px drag changed only {changed} pixels of {atoms} atom pixels");
    assert!(atom_pixels(w, h, &turned) > 10_000, "the turned view shows no molecule");
    drag(620, 500);
    let (_, _, back) = saved_by_key(&x, dir.path(), "back.png");
    let left = differing_scene_pixels(w, &start, &back);
    assert!(left * 100 < atoms, "the drag back left {left} pixels differing (of {atoms} atom pixels)");

    // three wheel notches toward the scene, then three away, over the molecule
    xdotool(&x, &["mousemove", "--window", &window, "560", "250"]);
    for _ in 0..3 {
        xdotool(&x, &["click", "4"]);
    }
    let (_, _, near) = saved_by_key(&x, dir.path(), "near.png");
    let closer = atom_pixels(w, h, &near);
    assert!(closer as f64 > 1.5 * atoms as f64, "three notches in: {closer} atom pixels against {atoms}");
    for _ in 0..3 {
        xdotool(&x, &["click", "5"]);
    }
    let (_, _, out) = saved_by_key(&x, dir.path(), "out.png");
    let again = atom_pixels(w, h, &out);
    assert!(again.abs_diff(atoms) * 20 < atoms, "three notches out: {again} atom pixels against {atoms}");
    // the wheel over the panel scrolls the panel, not the scene: turned at once after the cursor
    // came onto it (before egui ran a frame that placed it there), and after a pause
    xdotool(&x, &["mousemove", "--window", &window, "150", "250", "click", "--repeat", "3", "4"]);
    std::thread::sleep(std::time::Duration::from_millis(300));
    xdotool(&x, &["click", "--repeat", "3", "5"]);
    xdotool(&x, &["mousemove", "--window", &window, "560", "250"]);
    let (_, _, still) = saved_by_key(&x, dir.path(), "still.png");
    assert_eq!(differing_scene_pixels(w, &out, &still), 0, "the wheel over the panel moved the scene");

    // O: the orthographic view of the same camera, and back
    xdotool(&x, &["key", "o"]);
    let (_, _, ortho) = saved_by_key(&x, dir.path(), "ortho.png");
    let changed = differing_scene_pixels(w, &out, &ortho);
    assert!(changed > atoms / 10, "O changed only {changed} pixels of {again} atom pixels");
    xdotool(&x, &["key", "o"]);
    let (_, _, perspective) = saved_by_key(&x, dir.path(), "perspective.png");
    let left = differing_scene_pixels(w, &out, &perspective);
    assert!(left * 100 < again, "O twice left {left} pixels differing (of {again} atom pixels)");

    // C: the periodic cell's edges (the GRO file has a cell), and off again
    xdotool(&x, &["key", "c"]);
    let (_, _, cell) = saved_by_key(&x, dir.path(), "cell.png");
    let edges = differing_scene_pixels(w, &perspective, &cell);
    assert!(edges > 200, "C drew only {edges} pixels of edges");
    xdotool(&x, &["key", "c"]);
    let (_, _, bare) = saved_by_key(&x, dir.path(), "bare.png");
    assert_eq!(differing_scene_pixels(w, &perspective, &bare), 0, "C twice: the same image");

    // D: the depth cue darkens the atoms toward the (dark) background, and off again
    xdotool(&x, &["key", "d"]);
    let (_, _, cued) = saved_by_key(&x, dir.path(), "cued.png");
    let faded = differing_scene_pixels(w, &bare, &cued);
    assert!(faded > again / 2, "D changed only {faded} pixels of {again} atom pixels");
    xdotool(&x, &["key", "d"]);
    let (_, _, uncued) = saved_by_key(&x, dir.path(), "uncued.png");
    assert_eq!(differing_scene_pixels(w, &bare, &uncued), 0, "D twice: the same image");

    // W: the molecules that cross the cell's faces in one piece (the protein's pieces move), and
    // as the file gives them again
    xdotool(&x, &["key", "w"]);
    let (_, _, whole) = saved_by_key(&x, dir.path(), "whole.png");
    let moved = differing_scene_pixels(w, &bare, &whole);
    assert!(moved > 100, "W changed only {moved} pixels");
    xdotool(&x, &["key", "w"]);
    let (_, _, wrapped) = saved_by_key(&x, dir.path(), "wrapped.png");
    assert_eq!(differing_scene_pixels(w, &bare, &wrapped), 0, "W twice: the same image");

    // a double-click on an atom names it (the view stays where it is)
    xdotool(&x, &["mousemove", "--window", &window, "560", "250", "click", "--repeat", "2", "--delay", "80", "1"]);
    let named = printed_line(&said, "picked atom ");
    assert!(named.contains(" at (") && named.contains('Å'), "{named}");
    // a second atom: the distance between the two, as their printed positions give it
    xdotool(&x, &["mousemove", "--window", &window, "600", "290", "click", "--repeat", "2", "--delay", "80", "1"]);
    let distance = printed_line(&said, "distance atom ");
    let text = std::fs::read_to_string(&said).unwrap();
    let picked: Vec<(String, [f64; 3])> = text
        .lines()
        .filter_map(|l| l.strip_prefix("picked atom "))
        .map(|l| {
            let number = l.split_whitespace().next().unwrap().to_string();
            let inside = l.rsplit_once('(').unwrap().1.split_once(')').unwrap().0;
            let v: Vec<f64> = inside.split(", ").map(|c| c.parse().unwrap()).collect();
            (number, [v[0], v[1], v[2]])
        })
        .collect();
    assert_eq!(picked.len(), 2, "{text}");
    let ((a, pa), (b, pb)) = (&picked[0], &picked[1]);
    let d = (0..3).map(|k| (pa[k] - pb[k]).powi(2)).sum::<f64>().sqrt();
    assert_eq!(distance, format!("distance atom {a} – atom {b}: {d:.3} Å"));

    // S twice, the second as soon as the first is saved (within the same second, mostly): two
    // files, the first not written over
    xdotool(&x, &["key", "s"]);
    screenshots_in(dir.path(), 1);
    xdotool(&x, &["key", "s"]);
    assert_eq!(screenshots_in(dir.path(), 2).len(), 2);

    // the picks left the view where it was: the image command I prints has the fitted target;
    // F then centres on the last pick, whose printed position becomes the target
    let target = |line: &str| -> [f64; 3] {
        let words: Vec<&str> = line.split_whitespace().collect();
        let at = words.iter().position(|w| *w == "--target").unwrap();
        let v: Vec<f64> = words[at + 1].split(',').map(|c| c.parse().unwrap()).collect();
        [v[0], v[1], v[2]]
    };
    xdotool(&x, &["key", "i"]);
    let fitted = target(&printed_line_number(&said, "image ", 0));
    let away = (0..3).map(|k| (fitted[k] - pb[k]).abs()).fold(0.0, f64::max);
    assert!(away > 1.0, "the picks moved the view onto the last pick: target {fitted:?}, pick {pb:?}");
    xdotool(&x, &["key", "f", "i"]);
    let centred = target(&printed_line_number(&said, "image ", 1));
    for k in 0..3 {
        assert!((centred[k] - pb[k]).abs() < 1e-3, "F: target {centred:?}, last pick {pb:?}");
    }

    // Escape, pressed to dismiss something, never closes the window (it once quit at once, the
    // view and the picks lost); Ctrl+Q does
    xdotool(&x, &["key", "Escape"]);
    std::thread::sleep(std::time::Duration::from_secs(1));
    assert!(viewer.0.try_wait().unwrap().is_none(), "Escape closed the viewer");
    quit(&x, &mut viewer);
}

/// The viewer started on `x` with `args` and the environment `env`, its output piped, no index
/// cache.
fn spawn_viewer(x: &Xvfb, args: &[&str], env: &[(&str, &str)]) -> std::process::Child {
    Command::new(env!("CARGO_BIN_EXE_atomcast"))
        .args(args)
        .envs(env.iter().copied())
        .env("DISPLAY", &x.display)
        .env("ATOMCAST_NO_INDEX_CACHE", "1")
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap()
}

#[test]
fn a_frame_that_cannot_be_read_is_an_error_not_another_frame() {
    // frame 1 of a copy of adk_oplsaa.xtc damaged inside its compressed positions: the headers
    // index all 10 frames, and only decoding frame 1 finds the damage
    let dir = temp_dir();
    let xtc = dir.path().join("damaged.xtc");
    let mut bytes = std::fs::read(XTC).unwrap();
    bytes[200_000..200_004].copy_from_slice(&[0xff; 4]);
    std::fs::write(&xtc, &bytes).unwrap();
    let x = Xvfb::start();
    let view = |frame: &str, png: &str| {
        let png = dir.path().join(png);
        let xtc = xtc.to_str().unwrap();
        let args = [GRO, xtc, "--frame", frame, "--size", "320x240", "--screenshot", png.to_str().unwrap()];
        let mut child = spawn_viewer(&x, &args, &[]);
        // the viewer once waited for the damaged frame without end: a minute is far past a
        // screenshot (about a second here), and then the test says so instead of hanging
        let mut waited = 0;
        while child.try_wait().unwrap().is_none() {
            if waited > 600 {
                let _ = child.kill();
                panic!("the viewer still waits for frame {frame} after a minute");
            }
            std::thread::sleep(Duration::from_millis(100));
            waited += 1;
        }
        (child.wait_with_output().unwrap(), png)
    };
    // a screenshot of frame 1 fails naming the frame, the file and the byte: it neither waits
    // for ever nor saves the frame shown before as frame 1
    let (out, png) = view("1", "one.png");
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success(), "a screenshot of a damaged frame succeeded: {stderr}");
    assert!(stderr.contains("frame 1 cannot be read") && stderr.contains("damaged.xtc: byte 165188"), "{stderr}");
    assert!(!png.exists(), "an image was saved for frame 1");
    // the frames after it are read as before
    let (out, png) = view("2", "two.png");
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let (w, h, rgb) = read_png(&png).unwrap();
    assert!(atom_pixels(w, h, &rgb) > 1000, "frame 2 shows no atoms");
    // the viewer playing round and round at 60 fps for `seconds`, meanwhile `meanwhile` after 4 s:
    // what it wrote on the terminal
    let played = |args: &[&str], seconds: u64, meanwhile: &dyn Fn()| {
        let mut child = spawn_viewer(
            &x,
            &[args, &["--play", "--fps", "60", "--size", "320x240"]].concat(),
            &[("RUST_LOG", "info")],
        );
        std::thread::sleep(Duration::from_secs(4));
        meanwhile();
        std::thread::sleep(Duration::from_secs(seconds - 4));
        let _ = child.kill();
        String::from_utf8_lossy(&child.wait_with_output().unwrap().stderr).into_owned()
    };
    // played round and round, the damage goes to the terminal once (it went each time playback
    // passed the frame: 12 lines in 12 s); the status line still says it each time
    let stderr = played(&[GRO, xtc.to_str().unwrap()], 6, &|| {});
    assert_eq!(stderr.matches("damaged.xtc: byte 165188").count(), 1, "{stderr}");
    // followed, and written again from its start by a restarted job (the same damage), it is
    // another file's frame 1: its damage goes to the terminal once more, and only once
    let again = dir.path().join("again.xtc");
    let rewrite = || {
        std::fs::write(&again, &bytes).unwrap();
        std::fs::rename(&again, &xtc).unwrap();
    };
    let stderr = played(&["view", "--follow", GRO, xtc.to_str().unwrap()], 10, &rewrite);
    assert!(stderr.contains("read anew"), "the file written again was not seen: {stderr}");
    assert_eq!(stderr.matches("damaged.xtc: byte 165188").count(), 2, "{stderr}");
}
