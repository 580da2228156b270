//! `atomcast view FILES` (also plain `atomcast FILES`): open the viewer window. Reads the first frame
//! before the window opens, so a bad file is reported as `error: …` without a window flashing up.

use std::path::{Path, PathBuf};

use anyhow::bail;

use crate::app::appearance::{ColorMode, RadiusMode};
use crate::app::{ViewerOptions, playback::PlayMode};
use crate::io::{Frame, System};
use crate::render::{RadiusChoice, ShaderVersion};

/// The bundled sample opened when no file is given.
pub const SAMPLE_TOPOLOGY: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/data/droplet.gro");
/// The bundled sample's trajectory.
pub const SAMPLE_TRAJECTORY: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/data/droplet.xtc");

/// Arguments of `atomcast view`.
#[derive(Debug, Clone, clap::Args)]
pub struct ViewArgs {
    /// A structure or trajectory, or a topology followed by a trajectory; none opens the bundled
    /// sample.
    pub files: Vec<PathBuf>,
    /// The topology (names and elements), when FILES is a bare trajectory.
    #[arg(long)]
    pub top: Option<PathBuf>,
    /// Shader version to start with: best, or a teaching stage v0 … v4.
    #[arg(long, default_value = "best", value_parser = parse_version)]
    pub shader: ShaderVersion,
    /// Load shaders from `DIR/<version>/` and reload them when they change (`best` also reads its fast
    /// path's passes from `DIR/deferred_geometry/` and `DIR/deferred_shade/`, and the cell's edges
    /// come from `DIR/cell/`); a folder that `DIR` lacks keeps the built-in files.
    #[arg(long, value_name = "DIR")]
    pub shader_dir: Option<PathBuf>,
    /// Start playing.
    #[arg(long)]
    pub play: bool,
    /// Frame to start at (0-based; `-1` the last, as in Python).
    #[arg(long, default_value_t = 0, allow_hyphen_values = true)]
    pub frame: isize,
    /// Playback rate, frames per second: a ceiling. Every frame is shown (as VMD, PyMOL and OVITO
    /// play), and one that takes longer to read and draw delays the next
    #[arg(long, default_value_t = crate::app::playback::DEFAULT_FPS, value_parser = parse_fps)]
    pub fps: f64,
    /// Keep the rate by skipping the frames whose time passed while a slow one was read and drawn,
    /// as a video player does. The panel has the same toggle
    #[arg(long)]
    pub skip_frames: bool,
    /// Frames each step of playback (and each step key) moves: 10 plays every tenth frame, as
    /// VMD's step does. The panel sets it too
    #[arg(long, default_value_t = 1, value_parser = clap::value_parser!(u32).range(1..))]
    pub stride: u32,
    /// What playback does at the end: loop, once or bounce.
    #[arg(long, default_value = "loop", value_parser = parse_mode)]
    pub mode: PlayMode,
    /// `--eye`, `--target`, `--up`, `--fov`: the view to start with (R fits again).
    #[command(flatten)]
    pub camera: super::CameraArgs,
    /// Window size in pixels, WxH.
    #[arg(long, default_value = "1280x800", value_parser = parse_size, allow_hyphen_values = true)]
    pub size: (u32, u32),
    /// Sphere radius in Å, or `vdw` for element van der Waals radii, `vdw:0.5` for them scaled (VMD's
    /// sphere scale, PyMOL's `sphere_scale`).
    #[arg(long, default_value = "1.2", allow_hyphen_values = true)]
    pub radius: RadiusChoice,
    /// Colour by element, uniform, residue, chain, type (the atom name: a LAMMPS type), spectrum
    /// (blue to red along the residues drawn, as PyMOL's `spectrum`) or beta (blue to red from the
    /// lowest temperature factor drawn to the highest, as VMD's Beta) [default: element, or type
    /// when the file names no element]
    #[arg(long, value_parser = ColorMode::parse)]
    pub color: Option<ColorMode>,
    /// Save the window's image to PATH after `--after-frames` redraws and exit.
    #[arg(long, value_name = "PATH")]
    pub screenshot: Option<PathBuf>,
    /// Redraws before `--screenshot` is taken.
    #[arg(long, default_value_t = 3)]
    pub after_frames: u32,
    /// Follow a trajectory that a running simulation is still writing: frames it appends are picked
    /// up (once a second) without reading the file again from the start. Given a topology, it may
    /// start before the trajectory holds a whole frame (the topology's frame shows meanwhile). The
    /// panel has the same toggle.
    #[arg(long)]
    pub follow: bool,
    /// Start in an orthographic projection (parallel rays). The panel and the O key toggle it.
    #[arg(long)]
    pub ortho: bool,
    /// Draw the periodic cell's edges (where the file gives a cell). The panel and the C key toggle
    /// them.
    #[arg(long)]
    pub cell: bool,
    /// Depth cueing of `best` (VMD's depth cue, PyMOL's fog): colours blend toward the background
    /// from the front of the atoms to their back, where they take this share of it (0–1;
    /// `--depth-cue` alone: 0.75). The panel and the D key toggle it.
    #[arg(long, num_args = 0..=1, require_equals = true, default_missing_value = "0.75", value_name = "STRENGTH", value_parser = super::render::parse_strength)]
    pub depth_cue: Option<f32>,
    /// `--select`, `--whole` (the panel, and the W key for `--whole`, change them).
    #[command(flatten)]
    pub shown: super::ShownArgs,
    /// Background colour `R,G,B`, each 0–1 (white for a figure: `1,1,1`); the panel changes it
    /// [default: 0.08,0.09,0.11, where `atomcast render` draws on black; the image command, I, says
    /// the colour]
    #[arg(long, value_parser = super::render::parse_color)]
    pub background: Option<[f32; 3]>,
}

fn parse_version(s: &str) -> Result<ShaderVersion, String> {
    ShaderVersion::all()
        .iter()
        .copied()
        .find(|v| v.name().eq_ignore_ascii_case(s.trim()))
        .ok_or_else(|| format!("`{s}` is not a shader version (v0 … v4, best)"))
}

fn parse_mode(s: &str) -> Result<PlayMode, String> {
    PlayMode::all()
        .into_iter()
        .find(|m| m.name() == s.trim())
        .ok_or_else(|| format!("`{s}` is not loop, once or bounce"))
}

/// Parse `WxH` (both at least 1).
pub fn parse_size(s: &str) -> Result<(u32, u32), String> {
    let (w, h) = s.split_once(['x', 'X']).ok_or_else(|| format!("size `{s}` is not WxH"))?;
    let w: u32 = w.trim().parse().map_err(|_| format!("width in `{s}` is not a number"))?;
    let h: u32 = h.trim().parse().map_err(|_| format!("height in `{s}` is not a number"))?;
    if w == 0 || h == 0 || w > 16384 || h > 16384 {
        return Err(format!("size `{s}` must be between 1x1 and 16384x16384"));
    }
    Ok((w, h))
}

/// Open the system FILES names (or the bundled sample) and read its first frame.
pub fn open(files: &[PathBuf], top: Option<&Path>) -> anyhow::Result<(Vec<PathBuf>, System, Frame)> {
    let files: Vec<PathBuf> = if files.is_empty() && top.is_none() {
        for f in [SAMPLE_TOPOLOGY, SAMPLE_TRAJECTORY] {
            if !Path::new(f).exists() {
                bail!("no file given and the bundled sample is missing ({f}); make it with `atomcast generate sample`")
            }
        }
        vec![PathBuf::from(SAMPLE_TOPOLOGY), PathBuf::from(SAMPLE_TRAJECTORY)]
    } else {
        files.to_vec()
    };
    let (system, first) = crate::app::open_files(&files, top)?;
    Ok((files, system, first))
}

/// [`open`] for `--follow`: where the trajectory cannot be opened or holds no whole frame yet (a
/// job that has only begun: the file missing, empty, or its first frame being written) but the
/// topology opens, the topology's own frame is shown and the trajectory waited for
/// ([`crate::io::waiting::Waiting`]), the reason said on the terminal. A trajectory that opens
/// with frames gets [`open`]'s answer (atom counts that differ, say).
fn open_following(files: &[PathBuf], top: Option<&Path>) -> anyhow::Result<(Vec<PathBuf>, System, Frame)> {
    let e = match open(files, top) {
        Ok((files, mut system, first)) => {
            // a last frame still being written (its last line not ended: `-3` of `-30.374`) waits
            // for a refresh, as refresh leaves a new one; the first frame, the structure, stays
            if system.trajectory.frame_count() > 1 {
                system.trajectory.hold_unfinished_last_frame();
            }
            return Ok((files, system, first));
        }
        Err(e) => e,
    };
    let Ok((Some(topology), trajectory)) = crate::io::split_files(files, top) else { return Err(e) };
    // a topology that names its atoms (a bare trajectory as the first file is refused as `open`
    // refuses it)
    if !crate::io::detect_format(topology).is_ok_and(|f| f.has_topology()) {
        return Err(e);
    }
    let why = match crate::io::open_trajectory(trajectory) {
        Ok(r) if r.frame_count() > 0 => return Err(e),
        Ok(_) => "no whole frame".to_string(),
        Err(why) => why.to_string(),
    };
    let Ok((mut system, first)) = crate::app::open_files(&[topology.to_path_buf()], None) else { return Err(e) };
    let Ok(waiting) = crate::io::waiting::Waiting::new(trajectory, system.topology.len()) else { return Err(e) };
    system.trajectory = Box::new(waiting);
    system.topology_path = Some(topology.to_path_buf());
    eprintln!(
        "following {} until it holds a whole frame ({why}); showing {} meanwhile",
        trajectory.display(),
        topology.display()
    );
    Ok((files.to_vec(), system, first))
}

impl ViewArgs {
    /// The viewer options these arguments ask for, the window starting at frame `start` with the
    /// positions of frame `first_frame` (`start`, or 0 where `start` could not be read).
    pub fn options(&self, files: Vec<PathBuf>, start: usize, first_frame: usize) -> ViewerOptions {
        let (radius_mode, radius) = match self.radius {
            RadiusChoice::Fixed(r) => (RadiusMode::Fixed, r),
            RadiusChoice::Vdw(k) => (RadiusMode::VanDerWaals, crate::app::appearance::DEFAULT_RADIUS * k),
        };
        ViewerOptions {
            files,
            size: self.size,
            version: self.shader,
            play: self.play,
            frame: start,
            first_frame,
            fps: self.fps,
            skip_frames: self.skip_frames,
            view: self.camera.choice(),
            stride: self.stride as usize,
            mode: self.mode,
            radius,
            radius_mode,
            color_mode: self.color,
            shader_dir: self.shader_dir.clone(),
            screenshot: self.screenshot.clone(),
            after_frames: self.after_frames,
            bench: None,
            follow: self.follow,
            cell: self.cell,
            depth_cue: self.depth_cue,
            ortho: self.ortho,
            selection: None,
            selection_frame: start,
            center: None,
            fit: None,
            update_selection: self.shown.update_selection,
            background: self.background,
            whole: self.shown.makes_whole(),
        }
    }
}

/// Parse a playback rate: frames per second from [`MIN_FPS`](crate::app::playback::MIN_FPS) to
/// [`MAX_FPS`](crate::app::playback::MAX_FPS), as the panel's slider spans.
fn parse_fps(s: &str) -> Result<f64, String> {
    use crate::app::playback::{MAX_FPS, MIN_FPS};
    match s.trim().parse::<f64>() {
        Ok(f) if (MIN_FPS..=MAX_FPS).contains(&f) => Ok(f),
        _ => Err(format!("rate `{s}` needs a number of frames per second from {MIN_FPS} to {MAX_FPS}")),
    }
}

/// Run the command.
pub fn run(args: ViewArgs) -> anyhow::Result<()> {
    super::render::strength_taken_for_a_file(&args.files, args.depth_cue)?;
    if let Some(path) = &args.screenshot
        && !path.extension().is_some_and(|e| e.eq_ignore_ascii_case("png"))
    {
        bail!("--screenshot writes a PNG image: name it .png ({})", path.display());
    }
    if let Some(path) = &args.screenshot {
        let inputs: Vec<&Path> = args.files.iter().chain(args.top.iter()).map(PathBuf::as_path).collect();
        super::refuse_writing_over(path, &inputs)?;
    }
    let (files, system, mut first) = if args.follow {
        open_following(&args.files, args.top.as_deref())?
    } else {
        open(&args.files, args.top.as_deref())?
    };
    let count = system.trajectory.frame_count();
    let shown = &args.shown;
    if count == 0 && (shown.select.is_some() || shown.center.is_some() || shown.fit.is_some()) {
        bail!(
            "--select, --center and --fit are made at a frame, and {} holds none yet: start without them (the \
             panel makes them once a frame is there)",
            system.trajectory.path().display()
        );
    }
    // a followed trajectory with no frame yet starts at its first, once there is one
    let start = if count == 0 { Ok(vec![0]) } else { super::FrameRange::one(args.frame).indices(count) };
    let start = start
        .map_err(|e| anyhow::anyhow!("--frame: {e} ({})", system.trajectory.path().display()))?
        .first()
        .copied()
        .unwrap_or(0);
    if let Some(dir) = &args.shader_dir {
        crate::render::shaders::check_shader_dir(dir).map_err(anyhow::Error::msg)?;
    }
    // the window opens on the frame it starts at, fitted to it (where that frame cannot be read,
    // on frame 0, and the panel says why)
    let mut first_frame = 0;
    if start > 0 {
        let mut shown_first = Frame::default();
        if system.trajectory.read_frame(start, &mut shown_first).is_ok() {
            (first, first_frame) = (shown_first, start);
        }
    }
    if args.cell && crate::render::CellBox::of_frame(&first).is_none() {
        // as `render --cell` says it: the option draws nothing until a frame gives a cell (not
        // said again for a file opened later in the window, the setting kept from before)
        let file = system.trajectory.path().display();
        eprintln!("warning: --cell: frame {start} of {file} has no periodic cell (none given, or one of no volume)");
    }
    let mut options = args.options(files, start, first_frame);
    // the selection made at the frame the viewer starts at, as it is shown
    let shown = super::Shown::new(&args.shown, &system, start)?;
    options.selection_frame = args.shown.select_frame_in(system.trajectory.as_ref())?.unwrap_or(start);
    options.fit = shown.fit().cloned();
    (options.selection, options.center) = shown.into_selections();
    let screenshot = options.screenshot.clone();
    let report = crate::app::run(system, first, options)?;
    if let Some(path) = screenshot {
        println!(
            "saved {} at redraw {} ({} shown after the first)",
            path.display(),
            report.redraws,
            crate::io::frame_count_words(report.frames_shown as usize)
        );
    }
    Ok(())
}
