//! `atomcast bench render`: frame time on a headless context, printed as tables. Frames are read (or
//! generated) into memory first, so reading never counts; each measured frame is upload + draw +
//! `glFinish`, and every case of a scene runs in the same process. Figures only: nothing here asserts
//! a speed.
//!
//! - The teaching stages v0–v4 ([`cases`]), for a scene given as files.
//! - The `best` pipelines ([`pipelines`]): forward, deferred with each culling step, the final fast
//!   path static and with the trajectory playing, and the FLOOR — the deferred shading pass alone over
//!   a filled G-buffer, full screen, one lighting evaluation per covered pixel. The floor is timed
//!   right after every frame of every row, and each row gives its median over the median of those
//!   floors (same load on a shared machine), atoms submitted against total, and fragment-shader
//!   invocations per covered pixel (`GL_ARB_pipeline_statistics_query`) where the driver has them.
//!   A second floor, the EARLY FLOOR, is the same pass behind an early depth test (the G-buffer's
//!   depth copied into the target first), so that the background costs next to nothing: each row's
//!   "×early" is its median over that one's. A scene whose two floors do not light the same pixels
//!   the same way is an error. Where both the final row and the playing one run, their frames are
//!   drawn in alternation, each row on a renderer of its own, and their ratio is printed under the
//!   table: a shared machine's load then weighs on both alike.
//! - `--plot FILE`: frame time against atom count (random boxes) for forward, final and both floors,
//!   as PNG.

use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use anyhow::{Context, anyhow, bail};
use glam::DVec3;

use crate::camera::Camera;
use crate::camera::ViewChoice;
use crate::cli::render::{choose_camera, parse_size};
use crate::generate;
use crate::io::{self, Frame, Topology};
use crate::reference::{self, Shape};
use crate::render::best::{BestRenderer, Variant};
use crate::render::deferred::{Culling, DeferredRenderer, fragment_invocations, pipeline_statistics};
use crate::render::{DrawParams, Headless, RadiusChoice, ShaderVersion, SphereRenderer, element_colors};
use crate::scene::SharedFrame;

/// The default scene: the 47,681-atom solvated adenylate kinase and its 10-frame XTC.
const DEFAULT_SCENE: [&str; 2] = [
    concat!(env!("CARGO_MANIFEST_DIR"), "/../shared/data/adk_oplsaa.gro"),
    concat!(env!("CARGO_MANIFEST_DIR"), "/../shared/data/adk_oplsaa.xtc"),
];

/// Density of the synthetic random boxes, atoms per Å³ (liquid water ≈ 0.1).
pub const SYNTHETIC_DENSITY: f64 = 0.1;

/// Arguments of `atomcast bench render`.
#[derive(Debug, clap::Args)]
pub struct RenderArgs {
    /// The system: one file, or a topology then a trajectory (default: adk_oplsaa.gro + .xtc);
    /// `synthetic:N` for a random box of N atoms (density 0.1 Å⁻³, jittered frames); `tiled:N` for
    /// the adk system tiled until it has at least N atoms.
    #[arg(long, num_args = 1..=2)]
    pub scene: Vec<PathBuf>,
    /// Tile the scene's files along their cell (or bounding box and 3 Å) until they hold at least
    /// N atoms, every frame alike: `--scene adk_open.pdb adk_dims.dcd --tile 1000000` is a
    /// million-atom trajectory whose frames lie as close as the file's (`tiled:N` is the adk
    /// system so tiled).
    #[arg(long, value_name = "N")]
    pub tile: Option<usize>,
    /// Image size, `WIDTHxHEIGHT`.
    #[arg(long, default_value = "1280x720", value_parser = parse_size)]
    pub size: (u32, u32),
    /// Measured frames per case (the median is reported), after the warm-up.
    #[arg(long, default_value_t = 11, value_parser = clap::builder::TypedValueParser::map(clap::value_parser!(u32).range(1..), |n| n as usize))]
    pub frames: usize,
    /// Unmeasured frames drawn first.
    #[arg(long, default_value_t = 2)]
    pub warmup: usize,
    /// Sphere radius in Å, or `vdw` for element van der Waals radii, `vdw:0.5` for them scaled (VMD's
    /// sphere scale, PyMOL's `sphere_scale`).
    #[arg(long, default_value = "1.2")]
    pub radius: RadiusChoice,
    /// Also time the f64 CPU reference ray caster at this size (`none` to skip; files only).
    #[arg(long, default_value = "512x384")]
    pub reference: String,
    /// Views of the pipeline table: `fitted` (DESIGN.md §3) and/or `inside` (the eye inside the
    /// system, 0.3 of its depth in front of the centre, looking at the centre: in the widest gap
    /// between the atoms within 3 Å of that point, not inside an atom).
    #[arg(long, value_delimiter = ',', default_value = "fitted")]
    pub view: Vec<String>,
    /// The pipeline table's views in an orthographic projection (the height that shows at the
    /// target what the perspective view shows there).
    #[arg(long)]
    pub ortho: bool,
    /// Skip the table of teaching stages.
    #[arg(long)]
    pub skip_stages: bool,
    /// Skip the pipeline table.
    #[arg(long)]
    pub skip_pipelines: bool,
    /// Frames of the trajectory that the "playing" row cycles through (kept in memory), at least 1.
    /// With 1 the same frame is handed over again at every draw: what a new frame costs apart
    /// from what moved in it.
    #[arg(long, default_value_t = 4, value_parser = clap::builder::RangedU64ValueParser::<usize>::new().range(1..))]
    pub trajectory_frames: usize,
    /// Write a PNG plot of frame time against atom count (random boxes of `--sweep` sizes, fitted
    /// view): forward `best`, the final fast path, the floor and the early floor.
    #[arg(long, value_name = "PNG")]
    pub plot: Option<PathBuf>,
    /// Rows of the pipeline table to measure (the floor is always measured): `forward`, `none`,
    /// `frustum`, `front-to-back`, `cold`, `quads`, `final`, `orbiting`, `playing`; default all.
    #[arg(long, value_delimiter = ',')]
    pub rows: Vec<String>,
    /// Atom counts of the plot's random boxes.
    #[arg(long, value_delimiter = ',', default_value = "10000,30000,100000,300000,1000000")]
    pub sweep: Vec<usize>,
}

/// One row of the table: what is drawn and how frames are fed.
#[derive(Debug, Clone)]
pub struct Case {
    /// Row label.
    pub label: String,
    /// The shaders that draw.
    pub version: ShaderVersion,
    /// Whether each frame streams new centres (v3) or redraws the first frame's.
    pub stream: bool,
}

/// The cases measured: every teaching stage (v0–v4); v3 streams the trajectory's frames.
pub fn cases() -> Vec<Case> {
    ShaderVersion::stages()
        .iter()
        .map(|&v| Case { label: v.name().to_owned(), version: v, stream: v == ShaderVersion::V3 })
        .collect()
}

/// What one case measured.
#[derive(Debug, Clone, Copy)]
pub struct Timing {
    /// Median frame time.
    pub median: Duration,
    /// Fastest frame.
    pub min: Duration,
    /// Slowest frame.
    pub max: Duration,
    /// Bytes uploaded for one frame (the last measured one).
    pub bytes_per_frame: u64,
}

impl Timing {
    fn from_times(mut times: Vec<Duration>, bytes_per_frame: u64) -> Timing {
        times.sort();
        Timing {
            median: times.get(times.len() / 2).copied().unwrap_or_default(),
            min: times.first().copied().unwrap_or_default(),
            max: times.last().copied().unwrap_or_default(),
            bytes_per_frame,
        }
    }
}

/// A system held in memory for the benchmark: its topology, colours, radii and a few frames.
#[derive(Debug, Clone)]
pub struct Scene {
    /// What the scene is, for the tables.
    pub label: String,
    /// Atoms.
    pub topology: Topology,
    /// Frames in memory (frame 0 is the static one).
    pub frames: Vec<Frame>,
    /// Whether the scene came from files (the teaching-stage table and the reference run need one).
    pub from_files: bool,
}

/// Memory a scene of `atoms` atoms and `frames` frames needs in all, bytes (an estimate): its
/// topology and frames, and ≈ 128 bytes an atom in the renderer (chunks, slots, GPU tables).
fn scene_bytes(atoms: u128, frames: usize) -> u128 {
    atoms * (std::mem::size_of::<crate::io::Atom>() as u128 + 12 * frames as u128 + 128)
}

impl Scene {
    /// Load or make the scene `spec` names (see [`RenderArgs::scene`]), keeping up to `max_frames`,
    /// and tiled until it has at least `tile` atoms where that is given (files only).
    pub fn load(spec: &[PathBuf], max_frames: usize, tile: Option<usize>) -> anyhow::Result<Scene> {
        let max_frames = max_frames.max(1);
        let text = spec.first().and_then(|p| p.to_str()).unwrap_or_default();
        if spec.len() == 1
            && let Some(n) = text.strip_prefix("synthetic:")
        {
            let n: usize = n.parse().map_err(|_| anyhow!("`{text}`: N of synthetic:N must be a whole number"))?;
            if tile.is_some() {
                bail!("--tile: a random box is made at its size; give synthetic:N the atoms wanted");
            }
            crate::cli::ensure_memory(&format!("`{text}`"), scene_bytes(n as u128, max_frames))?;
            return Ok(Scene::synthetic(n, max_frames));
        }
        if spec.len() == 1
            && let Some(n) = text.strip_prefix("tiled:")
        {
            if tile.is_some() {
                bail!("--tile: tiled:N is tiled already");
            }
            let n: usize = n.parse().map_err(|_| anyhow!("`{text}`: N of tiled:N must be a whole number"))?;
            let adk: Vec<PathBuf> = DEFAULT_SCENE.iter().map(PathBuf::from).collect();
            let adk = Scene { label: "adk".into(), ..Scene::from_files(&adk, max_frames)? };
            return adk.tiled(n);
        }
        let scene = Scene::from_files(spec, max_frames)?;
        match tile {
            Some(n) => scene.tiled(n),
            None => Ok(scene),
        }
    }

    /// This scene repeated along its cell (or its bounding box and 3 Å, without one) until it has
    /// at least `n` atoms; every frame is tiled alike, so the copies move as the original does.
    pub fn tiled(self, n: usize) -> anyhow::Result<Scene> {
        let per = self.topology.len().max(1);
        let copies = n.div_ceil(per).max(1);
        let atoms = copies as u128 * per as u128;
        crate::cli::ensure_memory(&format!("tiling to {n} atoms"), scene_bytes(atoms, self.frames.len()))?;
        let counts = generate::tile_counts(copies);
        let first = self.frames.first().context("no frame")?;
        let lattice = generate::tile_lattice(first);
        let frames = self
            .frames
            .iter()
            .map(|f| {
                let mut out = Frame::default();
                generate::tile_frame(f, &lattice, counts, &mut out);
                out
            })
            .collect();
        let topology = generate::tile_topology(&self.topology, counts);
        let name = self.label.rsplit_once(" (").map_or(self.label.as_str(), |(name, _)| name);
        Ok(Scene {
            label: format!("{name} tiled {}×{}×{} ({} atoms)", counts[0], counts[1], counts[2], topology.len()),
            topology,
            frames,
            from_files: false,
        })
    }

    /// A random box of `n` atoms with `frames` jittered frames.
    pub fn synthetic(n: usize, frames: usize) -> Scene {
        let b = generate::random_box(n, SYNTHETIC_DENSITY, 1);
        Scene {
            label: format!("random box ({n} atoms)"),
            frames: (0..frames.max(1)).map(|k| b.frame(k)).collect(),
            topology: b.topology,
            from_files: false,
        }
    }

    fn from_files(spec: &[PathBuf], max_frames: usize) -> anyhow::Result<Scene> {
        let files: Vec<PathBuf> =
            if spec.is_empty() { DEFAULT_SCENE.iter().map(PathBuf::from).collect() } else { spec.to_vec() };
        let (top, traj) = io::split_files(&files, None).map_err(anyhow::Error::msg)?;
        let system = io::open_system(top, traj)?;
        let reader = system.trajectory.as_ref();
        if reader.frame_count() == 0 {
            bail!("no complete frame ({})", traj.display());
        }
        let frames: Vec<Frame> = (0..reader.frame_count().min(max_frames))
            .map(|i| {
                let mut f = Frame::default();
                reader.read_frame(i, &mut f).map(|()| f)
            })
            .collect::<Result<_, _>>()?;
        Ok(Scene {
            label: format!("{} ({} atoms)", traj.display(), system.topology.len()),
            topology: system.topology,
            frames,
            from_files: true,
        })
    }

    /// The camera of a named view (`fitted` or `inside`) at `aspect`.
    pub fn camera(&self, view: &str, max_radius: f64, aspect: f64) -> anyhow::Result<Camera> {
        let first = self.frames.first().context("no frame")?;
        let fitted = choose_camera(first, max_radius, aspect, &ViewChoice::default()).map_err(anyhow::Error::msg)?;
        match view {
            "fitted" => Ok(fitted),
            "inside" => {
                let (lo, hi) = first.bounding_box().context("no atoms")?;
                let (lo, hi) = (DVec3::from(lo.map(f64::from)), DVec3::from(hi.map(f64::from)));
                let centre = (lo + hi) * 0.5;
                let mut c = fitted;
                c.target = centre;
                c.eye = clearing(&first.positions, centre + DVec3::new(0.0, 0.0, (hi.z - lo.z) * 0.3));
                Ok(c)
            }
            other => bail!("unknown view `{other}` (fitted or inside)"),
        }
    }
}

/// Within [`CLEARING_REACH`] of `near`, the point (on a grid of [`CLEARING_STEP`]) whose nearest
/// atom centre lies farthest: an eye among the atoms of a dense system, in the widest gap there,
/// not inside an atom. A point taken anywhere in a liquid lies within a radius of some atom's
/// centre about half the time, and the view from it is that atom's inside, the whole screen one
/// sphere: no view from inside, and nothing for the culling to do.
fn clearing(positions: &[[f32; 3]], near: DVec3) -> DVec3 {
    // the atoms that can be nearest to a point of the grid, within the gap sought
    let reach = CLEARING_REACH * 3f64.sqrt() + CLEARING_GAP;
    let around: Vec<DVec3> = positions
        .iter()
        .map(|p| DVec3::from(p.map(f64::from)))
        .filter(|p| p.is_finite() && p.distance_squared(near) <= reach * reach)
        .collect();
    let steps = (CLEARING_REACH / CLEARING_STEP).round() as i32;
    let mut best = (f64::NEG_INFINITY, near);
    for i in -steps..=steps {
        for j in -steps..=steps {
            for k in -steps..=steps {
                let q = near + DVec3::new(f64::from(i), f64::from(j), f64::from(k)) * CLEARING_STEP;
                let gap = around.iter().map(|p| p.distance_squared(q)).fold(CLEARING_GAP * CLEARING_GAP, f64::min);
                if gap > best.0 {
                    best = (gap, q);
                }
            }
        }
    }
    best.1
}

/// How far from the nominal eye [`clearing`] looks, Å.
const CLEARING_REACH: f64 = 3.0;
/// Its grid's step, Å.
const CLEARING_STEP: f64 = 0.25;
/// A gap wider than this is as good as any, Å.
const CLEARING_GAP: f64 = 4.0;

/// Run the benchmark.
pub fn run(args: RenderArgs) -> anyhow::Result<()> {
    let (width, height) = args.size;
    let headless = Headless::new(width, height).map_err(|e| anyhow!("cannot render headless: {e}"))?;
    let result = run_on(&headless, &args);
    headless.destroy();
    result
}

fn run_on(headless: &Headless, args: &RenderArgs) -> anyhow::Result<()> {
    // the table's rows, views and reference size checked before the stages' table is measured
    chosen_rows(args)?;
    if args.reference != "none" {
        parse_size(&args.reference).map_err(|e| anyhow!("--reference: {e}"))?;
    }
    if let Some(bad) = args.view.iter().find(|v| !VIEWS.contains(&v.as_str())) {
        bail!("--view: unknown view `{bad}` ({})", VIEWS.join(" or "));
    }
    // allowed (a quick look), but not figures to quote
    if args.frames < 10 {
        eprintln!("warning: --frames {}: a median of fewer than 10 frames is no figure to quote", args.frames);
    }
    if args.warmup == 0 {
        eprintln!(
            "warning: --warmup 0: the first frame measured is cold, and the playing row's first frame is the one \
             the renderer already holds"
        );
    }
    let (width, height) = args.size;
    let need_frames = if args.skip_pipelines { 16 } else { args.trajectory_frames.max(16) };
    if !(args.skip_stages && args.skip_pipelines) || args.plot.is_none() {
        let scene = Scene::load(&args.scene, need_frames, args.tile)?;
        println!(
            "bench render: {}, {} frames in memory (the playing row cycles through {}), {width}×{height}, {}",
            scene.label,
            scene.frames.len(),
            args.trajectory_frames.min(scene.frames.len()),
            headless.description()
        );
        if scene.from_files && !args.skip_stages {
            stage_table(headless, &scene, args)?;
        }
        if !args.skip_pipelines {
            for view in &args.view {
                let rows = pipelines(headless, &scene, view, args)?;
                print_pipelines(&scene, &format!("{view}{}", if args.ortho { " (orthographic)" } else { "" }), &rows);
            }
        }
        if scene.from_files && args.reference != "none" {
            reference_timing(&scene, args)?;
        }
    }
    if let Some(path) = &args.plot {
        sweep_plot(headless, path, args)?;
    }
    Ok(())
}

fn stage_table(headless: &Headless, scene: &Scene, args: &RenderArgs) -> anyhow::Result<()> {
    let gl = headless.gl();
    let (width, height) = args.size;
    let topology = &scene.topology;
    let first = scene.frames.first().context("no frame")?;
    let max_radius = f64::from(args.radius.max_radius(topology));
    let aspect = f64::from(width) / f64::from(height);
    let camera = choose_camera(first, max_radius, aspect, &ViewChoice::default()).map_err(anyhow::Error::msg)?;
    let mut renderer = SphereRenderer::new(gl).map_err(anyhow::Error::msg)?;
    renderer.set_colors(gl, &element_colors(topology));
    args.radius.apply(gl, &mut renderer, topology);
    println!("teaching stages:");
    println!(
        "{:<6} {:>10} {:>10} {:>10} {:>14} {:>8} {:>20}",
        "case", "median ms", "min ms", "max ms", "bytes/frame", "B/atom", "tutorial bytes/frame"
    );
    let result = (|| -> anyhow::Result<()> {
        for case in cases() {
            let t = measure(headless, &mut renderer, &case, &scene.frames, &camera, args)?;
            // the exercise's layout re-sends the centre once per proxy vertex (8 per cube)
            let tutorial = if case.stream { topology.len() as u64 * 8 * 12 } else { 0 };
            println!(
                "{:<6} {:>10.2} {:>10.2} {:>10.2} {:>14} {:>8.1} {:>20}",
                case.label,
                t.median.as_secs_f64() * 1e3,
                t.min.as_secs_f64() * 1e3,
                t.max.as_secs_f64() * 1e3,
                t.bytes_per_frame,
                t.bytes_per_frame as f64 / topology.len().max(1) as f64,
                tutorial
            );
        }
        Ok(())
    })();
    renderer.destroy(gl);
    result
}

fn reference_timing(scene: &Scene, args: &RenderArgs) -> anyhow::Result<()> {
    let (rw, rh) = parse_size(&args.reference).map_err(anyhow::Error::msg)?;
    let first = scene.frames.first().context("no frame")?;
    let topology = &scene.topology;
    let max_radius = f64::from(args.radius.max_radius(topology));
    let aspect = f64::from(rw) / f64::from(rh);
    let cam = choose_camera(first, max_radius, aspect, &ViewChoice::default()).map_err(anyhow::Error::msg)?;
    let centres = reference::centres_of(&first.positions);
    let radii: Vec<f64> = args.radius.radii(topology).into_iter().map(f64::from).collect();
    let start = Instant::now();
    let image = reference::cast(&cam, rw, rh, &centres, Shape::Spheres(&radii));
    println!(
        "reference ray caster (f64 CPU, {} threads): {rw}×{rh} in {:.3} s, {} pixels covered",
        rayon::current_num_threads(),
        start.elapsed().as_secs_f64(),
        image.covered_count()
    );
    Ok(())
}

/// One row of the pipeline table.
#[derive(Debug, Clone)]
pub struct PipelineRow {
    /// Row label.
    pub label: String,
    /// Frame times.
    pub timing: Timing,
    /// Atoms handed to the GPU per frame.
    pub atoms_submitted: usize,
    /// Atoms in the scene.
    pub atoms: usize,
    /// Fragment-shader invocations of one frame, where the driver counts them.
    pub fragment_invocations: Option<u64>,
    /// Pixels covered by an atom in the final image.
    pub covered: usize,
    /// Whether this row is the floor.
    pub is_floor: bool,
    /// Median of the floor pass timed right after each of this row's frames.
    pub floor: Duration,
    /// Median of the early-depth floor, timed right after that.
    pub early_floor: Duration,
    /// The playing row's frame times over the static row's frame drawn just before each (the two
    /// drawn in alternation): their quartiles and median, `[q1, median, q3]`.
    pub paired_ratios: Option<[f64; 3]>,
    /// The fast path's rows (static and playing): per frame, the medians of the atoms the image
    /// shows and of those the seed did not draw (what the frame added to the last one's).
    pub shown: Option<[usize; 2]>,
    /// The static row's image against no culling's (that row only).
    pub culling_check: Option<CullingCheck>,
}

/// The fast path's image against the image of a renderer that culls nothing, both drawn once in
/// the same run at the first frame: the issue's "0 differing pixels against no culling in a static
/// view". A tie is a pixel two atoms reach at bit-identical depth: the depth test keeps the one
/// drawn first, and culling draws in another order, so either may show (counted apart).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct CullingCheck {
    /// Pixels whose colour differs, ties left out.
    pub colour: usize,
    /// Pixels whose atom differs, ties left out.
    pub ids: usize,
    /// Ties.
    pub ties: usize,
}

impl CullingCheck {
    /// Compare two images, each (RGBA8, ids, depth) of the same size.
    fn of(culled: (&[u8], &[u32], &[f32]), unculled: (&[u8], &[u32], &[f32])) -> CullingCheck {
        let (mut colour, mut ids, mut ties) = (0, 0, 0);
        let pixels =
            culled.0.chunks(4).zip(culled.1).zip(culled.2).zip(unculled.0.chunks(4).zip(unculled.1).zip(unculled.2));
        for (((c, i), d), ((uc, ui), ud)) in pixels {
            if i != ui && d == ud {
                ties += 1;
                continue;
            }
            colour += usize::from(c != uc);
            ids += usize::from(i != ui);
        }
        CullingCheck { colour, ids, ties }
    }
}

/// The fast path's static frame: the row the playing one is a ratio to.
const FINAL: Pipeline = Pipeline::Deferred(Culling::ALL);

/// One row's timings while it is measured.
struct Measured {
    times: Vec<Duration>,
    floor_times: Vec<Duration>,
    early_times: Vec<Duration>,
    /// Atoms submitted and bytes uploaded by the last frame.
    last: (usize, u64),
    /// Per frame of the fast path's static and playing rows: atoms shown, and of those not drawn
    /// by the seed.
    shown: Vec<[usize; 2]>,
}

impl Measured {
    fn with_capacity(n: usize) -> Self {
        Measured {
            times: Vec::with_capacity(n),
            floor_times: Vec::with_capacity(n),
            early_times: Vec::with_capacity(n),
            last: (0, 0),
            shown: Vec::with_capacity(n),
        }
    }
}

/// The renderer row `p` draws with: the static twin of the playing row, where there is one (see
/// `measure_pipelines`), for the static frame; `fast` for every other row.
fn renderer_of<'a>(
    p: Pipeline,
    fast: &'a mut DeferredRenderer,
    twin: &'a mut Option<DeferredRenderer>,
) -> &'a mut DeferredRenderer {
    match twin {
        Some(twin) if p == FINAL => twin,
        _ => fast,
    }
}

/// What a pipeline row draws.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Pipeline {
    Forward,
    Deferred(Culling),
    /// Everything on, but every atom a quad (no points).
    QuadsOnly,
    /// Everything on, the camera orbiting 1° per frame (the seed is always one frame old).
    Orbiting,
    Playing(Culling),
    Floor,
    /// The floor behind an early depth test: the background skipped before the shader runs.
    EarlyFloor,
}

impl Pipeline {
    /// The name `--rows` picks this row by.
    fn key(self) -> &'static str {
        match self {
            Pipeline::Forward => "forward",
            Pipeline::Deferred(c) if c == Culling::ALL => "final",
            Pipeline::Deferred(c) if c.occlusion => "cold",
            Pipeline::Deferred(c) if c.front_to_back => "front-to-back",
            Pipeline::Deferred(c) if c.frustum => "frustum",
            Pipeline::Deferred(_) => "none",
            Pipeline::QuadsOnly => "quads",
            Pipeline::Orbiting => "orbiting",
            Pipeline::Playing(_) => "playing",
            Pipeline::Floor => "floor",
            Pipeline::EarlyFloor => "early-floor",
        }
    }

    /// Both floors are measured whatever `--rows` asks for.
    fn is_floor(self) -> bool {
        matches!(self, Pipeline::Floor | Pipeline::EarlyFloor)
    }

    fn label(self) -> String {
        match self {
            Pipeline::Forward => "best forward".into(),
            Pipeline::Deferred(c) if c == Culling::ALL => "final: deferred, all culling, points".into(),
            Pipeline::Deferred(c) => format!("deferred, culling {}", c.name()),
            Pipeline::QuadsOnly => "final but quads only".into(),
            Pipeline::Orbiting => "final, orbiting 1°/frame".into(),
            Pipeline::Playing(_) => "final, trajectory playing".into(),
            Pipeline::Floor => "FLOOR: shading pass alone".into(),
            Pipeline::EarlyFloor => "EARLY FLOOR: covered pixels only".into(),
        }
    }
}

/// Every pipeline row for `scene` in `view`, all measured on one context.
pub fn pipelines(
    headless: &Headless,
    scene: &Scene,
    view: &str,
    args: &RenderArgs,
) -> anyhow::Result<Vec<PipelineRow>> {
    measure_pipelines(headless, scene, view, args, &chosen_rows(args)?)
}

/// The views a pipeline table can be measured in.
const VIEWS: [&str; 2] = ["fitted", "inside"];

/// The rows `--rows` asks for (all where it is not given), the floors always; an error for a row
/// that does not exist.
fn chosen_rows(args: &RenderArgs) -> anyhow::Result<Vec<Pipeline>> {
    let list = [
        Pipeline::Forward,
        Pipeline::Deferred(Culling::NONE),
        Pipeline::Deferred(Culling { frustum: true, ..Culling::NONE }),
        Pipeline::Deferred(Culling { frustum: true, front_to_back: true, ..Culling::NONE }),
        Pipeline::Deferred(Culling { temporal: false, ..Culling::ALL }),
        Pipeline::QuadsOnly,
        Pipeline::Deferred(Culling::ALL),
        Pipeline::Orbiting,
        Pipeline::Playing(Culling::ALL),
        Pipeline::Floor,
        Pipeline::EarlyFloor,
    ];
    let known: Vec<&str> = list.iter().map(|p| p.key()).collect();
    if let Some(bad) = args.rows.iter().find(|r| !known.contains(&r.as_str())) {
        anyhow::bail!("--rows: unknown row `{bad}` (rows: {})", known.join(", "));
    }
    Ok(list
        .into_iter()
        .filter(|p| p.is_floor() || args.rows.is_empty() || args.rows.iter().any(|r| r == p.key()))
        .collect())
}

fn measure_pipelines(
    headless: &Headless,
    scene: &Scene,
    view: &str,
    args: &RenderArgs,
    list: &[Pipeline],
) -> anyhow::Result<Vec<PipelineRow>> {
    let gl = headless.gl();
    let (width, height) = (headless.width(), headless.height());
    let topology = &scene.topology;
    let max_radius = f64::from(args.radius.max_radius(topology));
    let camera = scene.camera(view, max_radius, f64::from(width) / f64::from(height))?;
    let camera = if args.ortho { camera.toggled_projection() } else { camera };
    let params = DrawParams::new(camera, width, height, ShaderVersion::V4);
    let colors = element_colors(topology);
    let radii = args.radius.radii(topology);
    let clip = headless.clip_control();
    let stats = pipeline_statistics(gl);
    let first = scene.frames.first().context("no frame")?;
    // the playing frames as a reader hands them over (the viewer's stream: nothing is copied)
    let playing: Vec<SharedFrame> =
        scene.frames.iter().take(args.trajectory_frames).map(|f| SharedFrame::new(f.positions.clone())).collect();
    let mut rows = Vec::new();
    let mut forward = BestRenderer::new(gl, Variant::BEST, clip).map_err(anyhow::Error::msg)?;
    let mut fast = match DeferredRenderer::new(gl, clip, Culling::ALL) {
        Ok(f) => f,
        Err(e) => {
            forward.destroy(gl);
            bail!(e);
        }
    };
    let mut static_twin: Option<DeferredRenderer> = None;
    let result = (|| -> anyhow::Result<()> {
        forward.set_fast_path(gl, false).map_err(anyhow::Error::msg)?;
        forward.set_colors(gl, &colors);
        fast.set_colors(&colors);
        match args.radius {
            RadiusChoice::Fixed(r) => {
                forward.set_radius(r);
                fast.set_radius(r);
            }
            RadiusChoice::Vdw(_) => {
                forward.set_radii(gl, &radii);
                fast.set_radii(&radii);
            }
        }
        // the floor, timed after every frame of every row, runs over the fast path's G-buffer
        fast.set_culling(Culling::ALL);
        fast.set_positions(gl, &first.positions);
        headless.bind();
        fast.draw(gl, &params).map_err(anyhow::Error::msg)?;
        // the pixels the final image covers (whichever rows were asked for), and their colours
        let (frame_colours, frame_ids) = (headless.read_rgba(), headless.read_ids());
        let covered = frame_ids.iter().filter(|&&i| i != 0).count();
        // the same frame drawn by a renderer that culls nothing
        let culling_check = if list.contains(&FINAL) {
            let frame_depth = headless.read_depth();
            let mut unculled = DeferredRenderer::new(gl, clip, Culling::NONE).map_err(anyhow::Error::msg)?;
            unculled.set_colors(&colors);
            match args.radius {
                RadiusChoice::Fixed(r) => unculled.set_radius(r),
                RadiusChoice::Vdw(_) => unculled.set_radii(&radii),
            }
            unculled.set_positions(gl, &first.positions);
            headless.bind();
            let drawn = unculled.draw(gl, &params).map_err(anyhow::Error::msg);
            let image = (headless.read_rgba(), headless.read_ids(), headless.read_depth());
            unculled.destroy(gl);
            drawn?;
            Some(CullingCheck::of((&frame_colours, &frame_ids, &frame_depth), (&image.0, &image.1, &image.2)))
        } else {
            None
        };
        // each floor must light what the frame shows, or its time says nothing: drawn over a
        // target cleared to a colour no frame has (and no id), so that a floor that drew nothing
        // leaves that colour, not the frame's image
        const UNLIT: [f32; 4] = [1.0, 0.0, 1.0, 0.5];
        let image = |shade: &mut dyn FnMut() -> Result<(), String>| -> anyhow::Result<Vec<u8>> {
            headless.clear(UNLIT, 1.0);
            shade().map_err(anyhow::Error::msg)?;
            Ok(headless.read_rgba())
        };
        for (name, floor) in [
            ("floor", image(&mut || fast.shade_only(gl, &params))?),
            ("early-depth floor", image(&mut || fast.shade_only_early_depth(gl, &params))?),
        ] {
            let covered_pixels =
                frame_colours.chunks(4).zip(floor.chunks(4)).zip(&frame_ids).filter(|(_, id)| **id != 0);
            let differ = covered_pixels.filter(|((a, b), _)| a != b).count();
            if differ > 0 {
                bail!("the {name}'s image differs from the frame's in {differ} of its {covered} covered pixels");
            }
        }
        // the static frame of the fast path and the playing one are measured in alternation,
        // frame by frame, each on a renderer of its own (its seed is its own last frame): the
        // ratio of the two then sees the same load on a shared machine
        let paired = list.contains(&FINAL) && list.iter().any(|p| matches!(p, Pipeline::Playing(_)));
        if paired {
            let mut twin = DeferredRenderer::new(gl, clip, Culling::ALL).map_err(anyhow::Error::msg)?;
            twin.set_colors(&colors);
            match args.radius {
                RadiusChoice::Fixed(r) => twin.set_radius(r),
                RadiusChoice::Vdw(_) => twin.set_radii(&radii),
            }
            static_twin = Some(twin);
        }
        for &p in list {
            if paired && p == FINAL {
                continue;
            }
            let group: Vec<Pipeline> =
                if paired && matches!(p, Pipeline::Playing(_)) { vec![FINAL, p] } else { vec![p] };
            for &q in &group {
                let r = renderer_of(q, &mut fast, &mut static_twin);
                match q {
                    Pipeline::Forward => forward.set_positions(gl, &first.positions),
                    Pipeline::Deferred(_) | Pipeline::QuadsOnly | Pipeline::Orbiting => {
                        r.set_positions(gl, &first.positions)
                    }
                    Pipeline::Floor | Pipeline::EarlyFloor => {
                        r.set_culling(Culling::ALL);
                        r.set_positions(gl, &first.positions);
                        headless.bind();
                        r.draw(gl, &params).map_err(anyhow::Error::msg)?;
                    }
                    Pipeline::Playing(_) => {}
                }
            }
            let draw = |p: Pipeline,
                        i: usize,
                        fast: &mut DeferredRenderer,
                        forward: &mut BestRenderer|
             -> anyhow::Result<(usize, u64)> {
                headless.bind();
                match p {
                    Pipeline::Forward => {
                        forward.draw(gl, &params).map_err(anyhow::Error::msg)?;
                        Ok((topology.len(), forward.stats().bytes_last_frame))
                    }
                    Pipeline::Deferred(c) => {
                        fast.set_culling(c);
                        fast.draw(gl, &params).map_err(anyhow::Error::msg)?;
                        Ok((fast.report().atoms_submitted, fast.report().bytes_uploaded))
                    }
                    Pipeline::QuadsOnly => {
                        fast.set_culling(Culling::ALL);
                        fast.set_points(false);
                        let drawn = fast.draw(gl, &params).map_err(anyhow::Error::msg);
                        fast.set_points(true);
                        drawn?;
                        Ok((fast.report().atoms_submitted, fast.report().bytes_uploaded))
                    }
                    Pipeline::Orbiting => {
                        fast.set_culling(Culling::ALL);
                        let mut orbiting = params;
                        orbiting.camera.orbit((i as f64).to_radians(), 0.0);
                        fast.draw(gl, &orbiting).map_err(anyhow::Error::msg)?;
                        Ok((fast.report().atoms_submitted, fast.report().bytes_uploaded))
                    }
                    Pipeline::Playing(c) => {
                        fast.set_culling(c);
                        match playing.get(i % playing.len()) {
                            Some(f) => fast.set_shared_positions(gl, f),
                            None => fast.set_positions(gl, &first.positions),
                        }
                        fast.draw(gl, &params).map_err(anyhow::Error::msg)?;
                        Ok((fast.report().atoms_submitted, fast.report().bytes_uploaded))
                    }
                    Pipeline::Floor => {
                        fast.shade_only(gl, &params).map_err(anyhow::Error::msg)?;
                        Ok((0, 0))
                    }
                    Pipeline::EarlyFloor => {
                        fast.shade_only_early_depth(gl, &params).map_err(anyhow::Error::msg)?;
                        Ok((0, 0))
                    }
                }
            };
            let frames = args.frames.max(1);
            let mut measured: Vec<Measured> = group.iter().map(|_| Measured::with_capacity(frames)).collect();
            let timed = |work: &mut dyn FnMut() -> anyhow::Result<(usize, u64)>| {
                headless.finish();
                let start = Instant::now();
                let out = work();
                headless.finish();
                out.map(|o| (o, start.elapsed()))
            };
            for i in 0..args.warmup + frames {
                for (&q, m) in group.iter().zip(&mut measured) {
                    let r = renderer_of(q, &mut fast, &mut static_twin);
                    let (out, t) = timed(&mut || draw(q, i, r, &mut forward))?;
                    m.last = out;
                    if i >= args.warmup && (q == FINAL || matches!(q, Pipeline::Playing(_))) {
                        let report = r.report();
                        m.shown.push([report.atoms_shown, report.atoms_shown_unseeded]);
                    }
                    // the floor right after each frame, so that the ratio sees the same load on
                    // a shared machine (it draws over the G-buffer the fast path left: the same
                    // image)
                    let (_, floor) = timed(&mut || draw(Pipeline::Floor, 0, r, &mut forward))?;
                    let (_, early) = timed(&mut || draw(Pipeline::EarlyFloor, 0, r, &mut forward))?;
                    if i >= args.warmup {
                        m.times.push(t);
                        m.floor_times.push(floor);
                        m.early_times.push(early);
                    }
                }
            }
            // each playing frame over the static frame drawn just before it: the two saw the same
            // load, where the medians of the rows may have seen different moments of it
            let paired_ratios = match measured.as_slice() {
                [still, played] if paired => Some(quartiles(
                    still.times.iter().zip(&played.times).map(|(s, p)| p.as_secs_f64() / s.as_secs_f64()).collect(),
                )),
                _ => None,
            };
            for (&q, m) in group.iter().zip(measured) {
                let r = renderer_of(q, &mut fast, &mut static_twin);
                let fragment_invocations = if stats {
                    let (drawn, n) = fragment_invocations(gl, || draw(q, args.warmup + frames, r, &mut forward));
                    drawn?;
                    n
                } else {
                    None
                };
                rows.push(PipelineRow {
                    label: q.label(),
                    floor: Timing::from_times(m.floor_times, 0).median,
                    early_floor: Timing::from_times(m.early_times, 0).median,
                    timing: Timing::from_times(m.times, m.last.1),
                    atoms_submitted: m.last.0,
                    atoms: topology.len(),
                    fragment_invocations,
                    covered: 0,
                    is_floor: q.is_floor(),
                    paired_ratios: paired_ratios.filter(|_| matches!(q, Pipeline::Playing(_))),
                    shown: medians(m.shown),
                    culling_check: culling_check.filter(|_| q == FINAL),
                });
            }
        }
        // in the order of the list (a paired static row was measured beside the playing one)
        rows.sort_by_key(|r| list.iter().position(|p| p.label() == r.label));
        for r in &mut rows {
            r.covered = covered;
        }
        Ok(())
    })();
    forward.destroy(gl);
    fast.destroy(gl);
    if let Some(twin) = static_twin {
        twin.destroy(gl);
    }
    result.map(|()| rows)
}

fn print_pipelines(scene: &Scene, view: &str, rows: &[PipelineRow]) {
    let covered = rows.first().map_or(0, |r| r.covered);
    println!("pipelines: {}, view {view}, {covered} pixels covered", scene.label);
    println!(
        "{:<36} {:>10} {:>9} {:>9} {:>8} {:>8} {:>20} {:>11} {:>12}",
        "case", "median ms", "min ms", "max ms", "×floor", "×early", "atoms submitted", "FS inv/px", "bytes/frame"
    );
    let over = |t: Duration, floor: Duration| {
        if floor > Duration::ZERO { t.as_secs_f64() / floor.as_secs_f64() } else { f64::NAN }
    };
    for r in rows {
        let inv = match r.fragment_invocations {
            Some(n) if r.covered > 0 => format!("{:.2}", n as f64 / r.covered as f64),
            _ => "n/a".into(),
        };
        println!(
            "{:<36} {:>10.2} {:>9.2} {:>9.2} {:>8.2} {:>8.2} {:>20} {:>11} {:>12}",
            r.label,
            r.timing.median.as_secs_f64() * 1e3,
            r.timing.min.as_secs_f64() * 1e3,
            r.timing.max.as_secs_f64() * 1e3,
            over(r.timing.median, r.floor),
            over(r.timing.median, r.early_floor),
            if r.is_floor { "—".to_string() } else { format!("{}/{}", r.atoms_submitted, r.atoms) },
            inv,
            r.timing.bytes_per_frame
        );
    }
    let row = |p: Pipeline| rows.iter().find(|r| r.label == p.label());
    if let Some(CullingCheck { colour, ids, ties }) = row(FINAL).and_then(|r| r.culling_check) {
        println!(
            "final image against no culling (frame 0): {colour} pixels differ in colour, {ids} in atom ({ties} where two \
             atoms meet at one depth and draw order picks)"
        );
    }
    if let (Some(still), Some(played)) = (row(FINAL), row(Pipeline::Playing(Culling::ALL))) {
        println!(
            "playing / static: {:.2}× (their frames measured in alternation, each on a renderer of its own)",
            over(played.timing.median, still.timing.median)
        );
        if let Some([q1, median, q3]) = played.paired_ratios {
            println!("playing / static, frame by frame: median {median:.2}×, quartiles {q1:.2}–{q3:.2}×");
        }
        // what a new frame adds: the atoms it shows that the last frame's seed did not draw, each
        // found by the rounds' tests and drawn after the seed
        if let (Some([shown, unseeded]), Some([still_shown, still_unseeded])) = (played.shown, still.shown) {
            println!(
                "atoms shown a frame (medians): playing {shown}, {unseeded} of them ({:.1} %) not drawn by the seed; \
                 static {still_shown}, {still_unseeded} not drawn by the seed",
                100.0 * unseeded as f64 / shown.max(1) as f64
            );
        }
    }
}

/// The medians of each column of `rows` (each the value at that rank, as the table's are); `None`
/// where there are no rows.
fn medians(mut rows: Vec<[usize; 2]>) -> Option<[usize; 2]> {
    let mut column = |k: usize| {
        rows.sort_by_key(|r| r[k]);
        rows.get(rows.len() / 2).map(|r| r[k])
    };
    Some([column(0)?, column(1)?])
}

/// The first quartile, median and third quartile of `values` (NaN where there are none), each the
/// value at that rank, as the medians of the table are.
fn quartiles(mut values: Vec<f64>) -> [f64; 3] {
    values.sort_by(f64::total_cmp);
    let at = |k: usize| values.get(k).copied().unwrap_or(f64::NAN);
    let n = values.len();
    [at(n / 4), at(n / 2), at((3 * n) / 4)]
}

fn sweep_plot(headless: &Headless, path: &Path, args: &RenderArgs) -> anyhow::Result<()> {
    let list = [Pipeline::Forward, Pipeline::Deferred(Culling::ALL), Pipeline::Floor];
    let mut series: Vec<(usize, [f64; 4])> = Vec::new();
    println!(
        "sweep (random boxes, fitted view, {}×{}): atoms, forward ms, final ms, floor ms, early floor ms",
        headless.width(),
        headless.height()
    );
    for &n in &args.sweep {
        let scene = Scene::synthetic(n, 1);
        let rows = measure_pipelines(headless, &scene, "fitted", args, &list)?;
        let ms = |k: usize| rows.get(k).map_or(f64::NAN, |r| r.timing.median.as_secs_f64() * 1e3);
        // the early floor as timed after each of the floor row's frames
        let early = rows.get(2).map_or(f64::NAN, |r| r.early_floor.as_secs_f64() * 1e3);
        let v = [ms(0), ms(1), ms(2), early];
        println!("{n:>9} {:>10.2} {:>10.2} {:>10.2} {:>10.2}", v[0], v[1], v[2], v[3]);
        series.push((n, v));
    }
    plot_frame_times(path, &series, headless.width(), headless.height(), headless.description())?;
    println!("plot written to {}", path.display());
    Ok(())
}

/// Font the plot's text is drawn with (loaded at run time).
const PLOT_FONT: &str = "/usr/share/fonts/truetype/dejavu/DejaVuSans.ttf";

fn plot_frame_times(
    path: &Path,
    series: &[(usize, [f64; 4])],
    width: u32,
    height: u32,
    device: &str,
) -> anyhow::Result<()> {
    use plotters::prelude::*;
    let bytes = std::fs::read(PLOT_FONT).with_context(|| format!("the plot needs a TrueType font ({PLOT_FONT})"))?;
    let bytes: &'static [u8] = Box::leak(bytes.into_boxed_slice());
    plotters::style::register_font("sans-serif", FontStyle::Normal, bytes)
        .map_err(|_| anyhow!("not a usable TrueType font ({PLOT_FONT})"))?;
    let e = |e: &dyn std::fmt::Display| anyhow!("cannot draw the plot: {e} ({})", path.display());
    let root = BitMapBackend::new(path, (900, 600)).into_drawing_area();
    root.fill(&WHITE).map_err(|x| e(&x))?;
    let lo_n = series.iter().map(|s| s.0).min().unwrap_or(1).max(1) as f64;
    let hi_n = series.iter().map(|s| s.0).max().unwrap_or(10).max(2) as f64;
    let finite = || series.iter().flat_map(|s| s.1).filter(|v| v.is_finite() && *v > 0.0);
    let lo_t = finite().fold(f64::INFINITY, f64::min).min(1.0) * 0.7;
    let hi_t = finite().fold(0.0, f64::max).max(2.0) * 1.4;
    let caption = format!("frame time vs atoms, random boxes, fitted view, {width}×{height}");
    let mut chart = ChartBuilder::on(&root)
        .caption(caption, ("sans-serif", 20))
        .margin(14)
        .x_label_area_size(44)
        .y_label_area_size(64)
        .build_cartesian_2d((lo_n * 0.8..hi_n * 1.25).log_scale(), (lo_t..hi_t).log_scale())
        .map_err(|x| e(&x))?;
    chart
        .configure_mesh()
        .x_desc(format!("atoms ({})", device.split(" / ").nth(1).and_then(|d| d.split(" (").next()).unwrap_or(device)))
        .y_desc("median frame time, ms (log)")
        .draw()
        .map_err(|x| e(&x))?;
    let names = [
        "forward best",
        "final: deferred + frustum + occlusion culling",
        "floor: shading pass alone",
        "early floor: the same, background skipped",
    ];
    for (k, name) in names.iter().enumerate() {
        let colour = Palette99::pick(k).to_rgba();
        let points: Vec<(f64, f64)> = series
            .iter()
            .filter_map(|(n, v)| v.get(k).filter(|t| t.is_finite() && **t > 0.0).map(|&t| (*n as f64, t)))
            .collect();
        chart
            .draw_series(LineSeries::new(points.clone(), colour.stroke_width(2)))
            .map_err(|x| e(&x))?
            .label(*name)
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], colour.stroke_width(2)));
        chart.draw_series(points.iter().map(|&p| Circle::new(p, 4, colour.filled()))).map_err(|x| e(&x))?;
    }
    chart
        .configure_series_labels()
        .position(SeriesLabelPosition::UpperLeft)
        .label_font(("sans-serif", 14))
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .draw()
        .map_err(|x| e(&x))?;
    root.present().map_err(|x| e(&x))?;
    Ok(())
}

/// Time one case: `args.warmup` unmeasured frames, then `args.frames` measured ones, each ending in
/// `glFinish`.
pub fn measure(
    headless: &Headless,
    renderer: &mut SphereRenderer,
    case: &Case,
    frames: &[Frame],
    camera: &crate::camera::Camera,
    args: &RenderArgs,
) -> anyhow::Result<Timing> {
    let gl = headless.gl();
    let params = DrawParams::new(*camera, headless.width(), headless.height(), case.version);
    let first = frames.first().context("no frame")?;
    renderer.set_positions(gl, &first.positions);
    let mut times = Vec::with_capacity(args.frames);
    let mut bytes = 0;
    for i in 0..args.warmup + args.frames.max(1) {
        headless.finish();
        let start = Instant::now();
        if case.stream {
            let f = frames.get((i + 1) % frames.len()).unwrap_or(first);
            renderer.set_positions(gl, &f.positions);
        }
        headless.bind();
        renderer.draw(gl, &params).map_err(anyhow::Error::msg)?;
        headless.finish();
        let elapsed = start.elapsed();
        if i >= args.warmup {
            times.push(elapsed);
            bytes = renderer.stats().bytes_last_frame;
        }
    }
    times.sort();
    let median = times.get(times.len() / 2).copied().unwrap_or_default();
    Ok(Timing {
        median,
        min: times.first().copied().unwrap_or_default(),
        max: times.last().copied().unwrap_or_default(),
        bytes_per_frame: bytes,
    })
}
