//! `atomcast render`: draw frames of a system with one teaching stage's shaders on a headless GL
//! context and write them as PNG. It reads the input through [`crate::io`] only and never changes it;
//! with no view options the camera is the fitted default of DESIGN.md §3, so an image is reproducible.

use std::path::{Path, PathBuf};

use anyhow::{Context, bail};
use glam::DVec3;

use crate::app::appearance::{ColorMode, colours_drawn};
use crate::camera::{Camera, ViewChoice};
use crate::cli::{FrameRange, Shown};
use crate::io::{self, Frame};
use crate::render::{
    CellBox, DrawParams, Headless, Light, MoleculeRenderer, RadiusChoice, ShaderVersion, downsample, write_png,
};
use crate::select::Selection;

/// Arguments of `atomcast render`.
#[derive(Debug, clap::Args)]
pub struct RenderArgs {
    /// One file, or a topology then a trajectory (`conf.gro traj.xtc`).
    #[arg(required = true, num_args = 1..=2)]
    pub files: Vec<PathBuf>,
    /// The topology (names, elements) for the trajectory, instead of naming it first.
    #[arg(long)]
    pub top: Option<PathBuf>,
    /// The frame to draw (0-based; `-1` the last, as in Python).
    #[arg(long, conflicts_with = "frames", allow_hyphen_values = true)]
    pub frame: Option<isize>,
    /// Frames to draw, `A:B:S` (start, exclusive end, step) as in Python slices (`-10:` the last
    /// ten, `::-1` backward); OUT is then a folder of numbered PNGs.
    #[arg(long, allow_hyphen_values = true)]
    pub frames: Option<FrameRange>,
    /// Shader version that draws: `best` (exact anywhere), or a teaching stage v0, v1, v2, v3, v4.
    #[arg(long, default_value = "best")]
    pub shader: ShaderVersion,
    /// Image size, `WIDTHxHEIGHT` in pixels: at most 16384 a side as drawn (`--antialias` included).
    #[arg(long, default_value = "1280x720", value_parser = parse_size, allow_hyphen_values = true)]
    pub size: (u32, u32),
    /// Smooth edges by supersampling: draw the image N times wider and higher, then average each
    /// N × N block of pixels into one, N from 1 (off) to 8 (OVITO's antialiasing level, PyMOL's
    /// `antialias`).
    #[arg(long, default_value = "1", value_name = "N", value_parser = clap::value_parser!(u32).range(1..=8))]
    pub antialias: u32,
    /// `--eye`, `--target`, `--up`, `--fov`.
    #[command(flatten)]
    pub camera: super::CameraArgs,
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
    /// Orthographic projection (parallel rays), as high at every depth as the perspective view is
    /// at the target's. Not with `--fov`, which has no angle to set here: to zoom, move `--eye`
    /// nearer the target.
    #[arg(long, conflicts_with = "fov")]
    pub ortho: bool,
    /// Draw the periodic cell's edges over the atoms (where the file gives a cell).
    #[arg(long)]
    pub cell: bool,
    /// Depth cueing of `best` (VMD's depth cue, PyMOL's fog): colours blend toward the background
    /// from the front of the atoms to their back, where they take this share of it (0–1;
    /// `--depth-cue` alone: 0.75).
    #[arg(long, num_args = 0..=1, require_equals = true, default_missing_value = "0.75", value_name = "STRENGTH", value_parser = parse_strength)]
    pub depth_cue: Option<f32>,
    /// The depths the cue spans, `START,END`: distances from the eye along the view (Å) where it
    /// starts and where it reaches its strength, as VMD's `cuestart` and `cueend` [default: the
    /// front and back of the first frame's atoms, grown by the largest radius, for every frame]
    #[arg(long, requires = "depth_cue", value_name = "START,END", value_parser = parse_range, allow_hyphen_values = true)]
    pub depth_cue_range: Option<(f64, f64)>,
    /// `--select`, `--whole`.
    #[command(flatten)]
    pub shown: super::ShownArgs,
    /// Background colour `R,G,B`, each 0–1.
    #[arg(long, default_value = "0,0,0", value_parser = parse_color)]
    pub background: [f32; 3],
    /// Light of v4 and `best`: its direction `X,Y,Z` in eye space (from the scene toward the light;
    /// +Z toward the viewer), and optionally a fourth number, the intensity [default: -0.4,0.6,1,1]
    #[arg(long, value_parser = parse_light, allow_hyphen_values = true)]
    pub light: Option<Light>,
    /// Read the shaders from `DIR/<version>/VertexShader.vert` and `FragmentShader.frag` instead of the
    /// built-in ones (`best` also from `DIR/deferred_geometry/` and `DIR/deferred_shade/`, the cell's
    /// edges from `DIR/cell/`); a folder that `DIR` lacks keeps the built-in files.
    #[arg(long, value_name = "DIR")]
    pub shader_dir: Option<PathBuf>,
    /// Output PNG file, named `.png` (with --frames, a folder of PNGs numbered from 000000.png in the
    /// order drawn, whatever frames --frames takes).
    #[arg(short = 'o', long = "output", value_name = "OUT")]
    pub output: PathBuf,
}

/// Parse a strength between 0 and 1.
pub fn parse_strength(s: &str) -> Result<f32, String> {
    match s.trim().parse::<f32>() {
        Ok(v) if (0.0..=1.0).contains(&v) => Ok(v),
        _ => Err(format!("strength `{s}` is not a number from 0 to 1")),
    }
}

/// Parse `START,END`: two numbers, the second larger.
pub fn parse_range(s: &str) -> Result<(f64, f64), String> {
    let parts: Vec<Result<f64, _>> = s.split(',').map(|p| p.trim().parse::<f64>()).collect();
    match parts.as_slice() {
        [Ok(a), Ok(b)] if a.is_finite() && b.is_finite() && a < b => Ok((*a, *b)),
        _ => Err(format!("`{s}` is not two numbers START,END with START below END")),
    }
}

/// The largest side of an image, in pixels, as drawn (antialiasing included).
pub const MAX_SIDE: u32 = 16384;

/// Memory a drawn pixel costs, all buffers together (an estimate for [`super::ensure_memory`]).
const BYTES_PER_PIXEL: u128 = 40;

/// Parse `WIDTHxHEIGHT`.
pub fn parse_size(s: &str) -> Result<(u32, u32), String> {
    let (w, h) = s.split_once(['x', 'X', '×']).ok_or_else(|| format!("size `{s}` is not WIDTHxHEIGHT"))?;
    let num = |p: &str| p.trim().parse::<u32>().ok().filter(|&v| (1..=MAX_SIDE).contains(&v));
    match (num(w), num(h)) {
        (Some(w), Some(h)) => Ok((w, h)),
        _ => Err(format!("size `{s}` needs two whole numbers of pixels from 1 to {MAX_SIDE}")),
    }
}

/// Parse `x,y,z`.
pub fn parse_vec3(s: &str) -> Result<DVec3, String> {
    let parts: Vec<Result<f64, _>> = s.split(',').map(|p| p.trim().parse::<f64>()).collect();
    match parts.as_slice() {
        [Ok(x), Ok(y), Ok(z)] if x.is_finite() && y.is_finite() && z.is_finite() => Ok(DVec3::new(*x, *y, *z)),
        _ => Err(format!("`{s}` is not three numbers x,y,z")),
    }
}

/// Parse `R,G,B` with each part in 0–1.
pub fn parse_color(s: &str) -> Result<[f32; 3], String> {
    let wrong = || format!("colour `{s}` needs three numbers R,G,B from 0 to 1");
    let v = parse_vec3(s).map_err(|_| wrong())?;
    if [v.x, v.y, v.z].iter().any(|c| !(0.0..=1.0).contains(c)) {
        return Err(wrong());
    }
    Ok([v.x as f32, v.y as f32, v.z as f32])
}

/// Parse `X,Y,Z` or `X,Y,Z,INTENSITY`: a light direction in eye space (not all zero) and its
/// intensity (0 or more; 1 where left out).
pub fn parse_light(s: &str) -> Result<Light, String> {
    let numbers: Vec<f32> = s
        .split(',')
        .map(|t| t.trim().parse::<f32>())
        .collect::<Result<_, _>>()
        .map_err(|_| format!("light `{s}` needs a direction X,Y,Z and optionally an intensity, as numbers"))?;
    let (direction, intensity) = match *numbers.as_slice() {
        [x, y, z] => ([x, y, z], 1.0),
        [x, y, z, i] => ([x, y, z], i),
        _ => return Err(format!("light `{s}` needs 3 numbers (a direction) or 4 (and an intensity)")),
    };
    if direction.iter().chain([&intensity]).any(|v| !v.is_finite()) {
        return Err(format!("light `{s}`: every number must be finite (one is not, or overflows a 32-bit float)"));
    }
    if direction == [0.0; 3] || intensity < 0.0 {
        return Err(format!("light `{s}`: the direction must not be zero, and the intensity not negative"));
    }
    Ok(Light { direction, intensity })
}

/// The view the options ask for: the fitted camera of `frame0`, the first frame drawn (bounding box,
/// largest radius, aspect), with any of eye, target, up and field of view replaced; an error where
/// that view has no direction to look in or no way up ([`ViewChoice::applied_to`]).
pub fn choose_camera(frame0: &Frame, max_radius: f64, aspect: f64, view: &ViewChoice) -> Result<Camera, String> {
    let (lo, hi) = frame0
        .bounding_box()
        .map(|(lo, hi)| (DVec3::from(lo.map(f64::from)), DVec3::from(hi.map(f64::from))))
        .unwrap_or((DVec3::ZERO, DVec3::ZERO));
    let fitted = match view.fov {
        Some(f) => Camera::fit_with_fov(lo, hi, max_radius, aspect, f),
        None => Camera::fit(lo, hi, max_radius, aspect),
    };
    view.applied_to(fitted)
}

/// The atoms `text` selects in `topology` (the atoms of `file`) at `frame` (frame `at.0` of the
/// trajectory `at.1`): an error where the expression makes no sense or matches no atom (at that
/// frame, where it measures the frame).
pub fn shown_atoms(
    text: &str,
    topology: &io::Topology,
    frame: &Frame,
    file: &Path,
    at: (usize, &Path),
) -> anyhow::Result<Selection> {
    shown_atoms_made_again(text, topology, frame, file, at, false)
}

/// [`shown_atoms`], where `again` says the selection is made again at every frame
/// (`--update-selection`): then one that measures the frame (`within`, `x > 120`) may match no atom
/// at this frame, as at any later one.
pub fn shown_atoms_made_again(
    text: &str,
    topology: &io::Topology,
    frame: &Frame,
    file: &Path,
    (index, trajectory): (usize, &Path),
    again: bool,
) -> anyhow::Result<Selection> {
    let selection = Selection::parse(text, topology, &frame.positions, frame.cell).map_err(anyhow::Error::msg)?;
    if selection.is_empty() && !(again && selection.moves()) {
        let (text, atoms) = (selection.text(), topology.len());
        if selection.moves() && trajectory == file {
            bail!("selection `{text}` matches none of the {atoms} atoms of {} at frame {index}", file.display());
        }
        if selection.moves() {
            bail!(
                "selection `{text}` matches none of the {atoms} atoms of {} at frame {index} of {}",
                file.display(),
                trajectory.display()
            );
        }
        bail!("selection `{text}` matches none of the {atoms} atoms of {}", file.display());
    }
    Ok(selection)
}

/// An error where `--depth-cue` was given and one of `files` is no file but a number: the strength
/// written after a space (`--depth-cue 0.5`, as VMD's `display depthcue` reads), which the option
/// takes only after `=`.
pub fn strength_taken_for_a_file(files: &[PathBuf], depth_cue: Option<f32>) -> anyhow::Result<()> {
    let number = files.iter().find(|f| !f.exists() && f.to_str().is_some_and(|s| s.parse::<f32>().is_ok()));
    if let (Some(n), Some(_)) = (number, depth_cue) {
        bail!("no file {}: a depth cue's strength is written `--depth-cue={}`", n.display(), n.display());
    }
    Ok(())
}

/// A film's `k`-th image in `folder`: numbered in the order drawn from 0 (`000000.png`,
/// `000001.png`, …), as VMD's movie maker and PyMOL's `mpng` number theirs, so that an image
/// sequence (`ffmpeg -i folder/%06d.png`) runs through them whatever frames `--frames` took.
fn film_name(folder: &Path, k: usize) -> PathBuf {
    folder.join(format!("{k:06}.png"))
}

/// Say where `folder` holds numbered PNGs past the `written` of this film (an earlier, longer film's):
/// an image sequence read from it would run on into them. They are left as they are.
fn note_older_film_images(folder: &Path, written: usize) {
    let Ok(entries) = std::fs::read_dir(folder) else { return };
    let mut older: Vec<usize> = entries
        .filter_map(|e| e.ok())
        .filter_map(|e| {
            let name = e.file_name();
            let stem = name.to_str()?.strip_suffix(".png")?.to_string();
            (stem.len() == 6 && stem.bytes().all(|b| b.is_ascii_digit())).then(|| stem.parse().ok()).flatten()
        })
        .filter(|&k| k >= written)
        .collect();
    older.sort_unstable();
    if let (Some(first), Some(last)) = (older.first(), older.last()) {
        eprintln!(
            "note: {} also holds {} numbered PNG{} that this film did not write ({} to {}): an image sequence \
             read from the folder runs on into them",
            folder.display(),
            older.len(),
            if older.len() == 1 { "" } else { "s" },
            film_name(Path::new(""), *first).display(),
            film_name(Path::new(""), *last).display()
        );
    }
}

/// A film's frame `i`, its `k`-th image, that cannot be read: the error, naming the frame and the
/// images written before it (and any older ones the folder holds).
fn film_failure(folder: &Path, i: usize, k: usize, e: anyhow::Error) -> anyhow::Error {
    note_older_film_images(folder, k);
    let (first, last) = (film_name(folder, 0), film_name(folder, k.saturating_sub(1)));
    match k {
        0 => anyhow::anyhow!("frame {i}: {e:#}\n(no image was written)"),
        1 => anyhow::anyhow!("frame {i}: {e:#}\n(the frame before it is {})", first.display()),
        k => anyhow::anyhow!(
            "frame {i}: {e:#}\n(the {k} frames before it are {} to {})",
            first.display(),
            last.display()
        ),
    }
}

/// Run the command.
pub fn run(args: RenderArgs) -> anyhow::Result<()> {
    strength_taken_for_a_file(&args.files, args.depth_cue)?;
    let one_image = !(args.frames.is_some() && args.frame.is_none());
    let png = args.output.extension().is_some_and(|e| e.eq_ignore_ascii_case("png"));
    if one_image && !png {
        bail!("render writes PNG images: name the output .png ({})", args.output.display());
    }
    if !one_image && png && !args.output.is_dir() {
        bail!(
            "--frames writes a folder of numbered PNGs: name the folder without .png, or draw one frame with \
             `--frame N` ({})",
            args.output.display()
        );
    }
    // an input read as a PDB or XYZ may be named .png too: the image must not replace it
    let inputs: Vec<&Path> = args.files.iter().chain(args.top.iter()).map(PathBuf::as_path).collect();
    if one_image {
        super::refuse_writing_over(&args.output, &inputs)?;
    }
    let (top, traj) = io::split_files(&args.files, args.top.as_deref()).map_err(anyhow::Error::msg)?;
    let system = io::open_system(top, traj)?;
    for w in &system.warnings {
        log::warn!("{w}");
    }
    let reader = system.trajectory.as_ref();
    let count = reader.frame_count();
    if count == 0 {
        bail!("no complete frame to draw ({})", traj.display());
    }
    // the frames asked for, and the option that asks: `--frame`, `--frames`, or frame 0
    let (asked, option) = match (args.frame, args.frames) {
        (Some(f), _) => (FrameRange::one(f), "--frame"),
        (None, Some(r)) => (r, "--frames"),
        (None, None) => (FrameRange::one(0), "--frame"),
    };
    if asked.counts_from_the_end(count) {
        let what = args.frame.map_or_else(|| option.to_string(), |f| format!("{option} {f}"));
        crate::cli::refuse_counting_from_a_damaged_end(reader, &what)?;
    }
    let indices = asked.indices(count).map_err(|e| anyhow::anyhow!("{option}: {e} ({})", traj.display()))?;
    if let Some(&bad) = indices.iter().find(|&&i| i >= count) {
        bail!(
            "frame {bad} does not exist: the trajectory has {} ({})",
            crate::io::frame_count_words(count),
            traj.display()
        );
    }
    if indices.is_empty() {
        bail!("the frame range selects no frame of {count} ({})", traj.display());
    }
    // the selection made at the first frame drawn, which, as shown, fits the camera of every frame
    // drawn (as the window's R fits the frame it shows)
    let first_drawn = indices.first().copied().unwrap_or(0);
    let mut shown = Shown::new(&args.shown, &system, first_drawn)?;
    let mut frame = Frame::default();
    shown.read(reader, &system.topology, first_drawn, &mut frame).map_err(|e| match one_image {
        true => e,
        false => film_failure(&args.output, first_drawn, 0, e),
    })?;
    // a selection made again at every frame may hold no atom at the first: the view then frames
    // every atom
    let mut all = Frame::default();
    let (fitted_on, radii_of) = if frame.positions.is_empty() {
        reader.read_frame(first_drawn, &mut all)?;
        (&all, std::borrow::Cow::Borrowed(&system.topology))
    } else {
        (&frame, shown.topology(&system.topology))
    };
    let (width, height) = args.size;
    let view = args.camera.choice();
    let camera = choose_camera(
        fitted_on,
        f64::from(args.radius.max_radius(&radii_of)),
        f64::from(width) / f64::from(height),
        &view,
    )
    .map_err(anyhow::Error::msg)?;
    // the orthographic view that shows at the target what the perspective one shows there
    let camera = if args.ortho { camera.toggled_projection() } else { camera };

    if args.depth_cue.is_some() && args.shader != crate::render::ShaderVersion::Best {
        eprintln!("warning: --depth-cue: only best draws the depth cue; {} draws without it", args.shader.name());
    }
    let lit = matches!(args.shader, crate::render::ShaderVersion::V4 | crate::render::ShaderVersion::Best);
    if args.light.is_some() && !lit {
        eprintln!("warning: --light: only v4 and best are lit; {} draws without it", args.shader.name());
    }
    // drawn `antialias` times larger, then averaged down
    let n = args.antialias.max(1);
    let mut params = DrawParams::new(camera, width, height, args.shader).supersampled(n);
    let (drawn_width, drawn_height) = (params.width, params.height);
    if drawn_width > MAX_SIDE || drawn_height > MAX_SIDE {
        bail!(
            "--size {width}x{height} with --antialias {n} draws {drawn_width}x{drawn_height} pixels: at most {MAX_SIDE} a side"
        );
    }
    // the target's colour, id and depth, the G-buffer, the read-backs and llvmpipe's own copies:
    // 10.6 GB were measured for 16384 × 16384, ≈ 40 bytes a pixel drawn
    let pixels = u128::from(drawn_width) * u128::from(drawn_height);
    super::ensure_memory(&format!("an image drawn at {drawn_width}x{drawn_height}"), pixels * BYTES_PER_PIXEL)?;
    let headless =
        Headless::new(drawn_width, drawn_height).map_err(|e| anyhow::anyhow!("cannot render headless: {e}"))?;
    let gl = headless.gl();
    let mut renderer = MoleculeRenderer::new(gl, headless.clip_control()).map_err(anyhow::Error::msg)?;
    let result = (|| -> anyhow::Result<()> {
        if let Some(dir) = &args.shader_dir {
            crate::render::shaders::check_shader_dir(dir).map_err(anyhow::Error::msg)?;
            // only what this image draws: another version's broken file does not stop it
            renderer.reload_shaders_for(gl, dir, args.shader, args.cell).map_err(anyhow::Error::msg)?;
        }
        // colours of the whole system, so that a residue or type keeps its colour in any selection
        // (the spectrum spans the atoms drawn)
        let mode = args.color.unwrap_or_else(|| ColorMode::for_topology(&system.topology));
        params.background = Some(args.background);
        params.light = args.light.unwrap_or_default();
        if let (Some(strength), Some((start, end))) = (args.depth_cue, args.depth_cue_range) {
            let colour = args.background;
            params.depth_cue = Some(crate::render::DepthCue { start, end, strength, colour });
        }
        let many = args.frames.is_some() && args.frame.is_none();
        if many {
            if args.output.exists() && !args.output.is_dir() {
                bail!("{} is a file, not a folder: --frames writes a folder of numbered PNGs", args.output.display());
            }
            std::fs::create_dir_all(&args.output)
                .with_context(|| format!("cannot create the folder {}", args.output.display()))?;
        }
        for (k, &i) in indices.iter().enumerate() {
            // the colours and radii of the atoms shown: once, or again where the selection took
            // other atoms at this frame (`--update-selection`). The first frame drawn was read
            // to fit the camera, and is read once
            let read = k > 0
                && shown
                    .read(reader, &system.topology, i, &mut frame)
                    .map_err(|e| if many { film_failure(&args.output, i, k, e) } else { e })?;
            if read || k == 0 {
                let drawn = shown.topology(&system.topology);
                let drawn_topology = || std::borrow::Cow::Borrowed(&*drawn);
                renderer.set_colors(&colours_drawn(&system.topology, mode, drawn_topology, |all| shown.per_atom(all)));
                args.radius.apply_to(&mut renderer, &drawn);
            }
            // the first frame's box for every frame, so that a film's cue holds still
            let over = (k == 0 && args.depth_cue.is_some())
                .then(|| frame.bounding_box().map(|(lo, hi)| (lo.map(f64::from).into(), hi.map(f64::from).into())))
                .flatten();
            // handed over, not copied: the next frame is read into the allocation given back
            renderer.swap_positions(&mut frame.positions);
            if let (0, Some(strength)) = (k, args.depth_cue) {
                renderer.set_depth_cue(strength, over);
                if let Some(cue) = renderer.depth_cue(&params) {
                    log::info!("depth cue from {} to {} Å along the view", cue.start, cue.end);
                }
            }
            params.cell = CellBox::of_frame(&frame).filter(|_| args.cell);
            if args.cell && k == 0 && params.cell.is_none() {
                eprintln!(
                    "warning: --cell: frame {i} of {} has no periodic cell (none given, or one of no volume)",
                    reader.path().display()
                );
            }
            headless.bind();
            renderer.draw(gl, &params).map_err(anyhow::Error::msg)?;
            let pixels = headless.read_rgba();
            let pixels = if n > 1 { downsample(&pixels, drawn_width, drawn_height, n) } else { pixels };
            let out = if many { film_name(&args.output, k) } else { args.output.clone() };
            write_png(&out, width, height, &pixels)?;
            log::info!("frame {i} → {}", out.display());
        }
        if many {
            // damage that ended the frames the reader kept took frames the film asked for (as
            // export fails there): said as a frame that cannot be read, after the images before it
            if let Some(d) = reader.damaged_tail().filter(|_| asked.goes_on_past(&indices)) {
                return Err(film_failure(&args.output, count, indices.len(), anyhow::anyhow!("{d}")));
            }
            note_older_film_images(&args.output, indices.len());
        }
        Ok(())
    })();
    renderer.destroy(gl);
    headless.destroy();
    result
}
