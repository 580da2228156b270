//! `atomcast bench render`: frame time of each teaching stage on a headless context, and the bytes
//! uploaded per frame, printed as a table. Frames are read into memory first, so reading never counts;
//! each measured frame is upload + draw + `glFinish`. Figures only: nothing here asserts a speed.
//!
//! To add a variant (a culling scheme, another pipeline), add a [`Case`] to [`cases`]; every case is
//! measured the same way.

use std::path::PathBuf;
use std::time::{Duration, Instant};

use anyhow::{Context, bail};

use crate::cli::render::{choose_camera, parse_size};
use crate::io::{self, Frame};
use crate::reference::{self, Shape};
use crate::render::{DrawParams, Headless, RadiusChoice, ShaderVersion, SphereRenderer, element_colors};

/// The default scene: the 47,681-atom solvated adenylate kinase and its 10-frame XTC.
const DEFAULT_SCENE: [&str; 2] = [
    concat!(env!("CARGO_MANIFEST_DIR"), "/../shared/data/adk_oplsaa.gro"),
    concat!(env!("CARGO_MANIFEST_DIR"), "/../shared/data/adk_oplsaa.xtc"),
];

/// Arguments of `atomcast bench render`.
#[derive(Debug, clap::Args)]
pub struct RenderArgs {
    /// The system: one file, or a topology then a trajectory (default: adk_oplsaa.gro + .xtc).
    #[arg(long, num_args = 1..=2)]
    pub scene: Vec<PathBuf>,
    /// Image size, `WIDTHxHEIGHT`.
    #[arg(long, default_value = "1280x720", value_parser = parse_size)]
    pub size: (u32, u32),
    /// Measured frames per case (the median is reported), after the warm-up.
    #[arg(long, default_value_t = 7)]
    pub frames: usize,
    /// Unmeasured frames drawn first.
    #[arg(long, default_value_t = 2)]
    pub warmup: usize,
    /// Sphere radius in Å, or `vdw`.
    #[arg(long, default_value = "1.2")]
    pub radius: RadiusChoice,
    /// Also time the f64 CPU reference ray caster at this size (`none` to skip).
    #[arg(long, default_value = "512x384")]
    pub reference: String,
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

/// The cases measured: every teaching stage; v3 streams the trajectory's frames.
pub fn cases() -> Vec<Case> {
    ShaderVersion::all()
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

/// Run the benchmark.
pub fn run(args: RenderArgs) -> anyhow::Result<()> {
    let files: Vec<PathBuf> =
        if args.scene.is_empty() { DEFAULT_SCENE.iter().map(PathBuf::from).collect() } else { args.scene.clone() };
    let (top, traj) = io::split_files(&files, None).map_err(anyhow::Error::msg)?;
    let system = io::open_system(top, traj)?;
    let reader = system.trajectory.as_ref();
    if reader.frame_count() == 0 {
        bail!("no complete frame ({})", traj.display());
    }
    let frames: Vec<Frame> = (0..reader.frame_count().min(16))
        .map(|i| {
            let mut f = Frame::default();
            reader.read_frame(i, &mut f).map(|()| f)
        })
        .collect::<Result<_, _>>()?;
    let first = frames.first().context("no frame read")?;
    let topology = &system.topology;
    let (width, height) = args.size;
    let max_radius = f64::from(args.radius.max_radius(topology));
    let camera = choose_camera(first, max_radius, f64::from(width) / f64::from(height), None, None, None, None);

    let headless = Headless::new(width, height).map_err(|e| anyhow::anyhow!("cannot render headless: {e}"))?;
    let gl = headless.gl();
    let mut renderer = SphereRenderer::new(gl).map_err(anyhow::Error::msg)?;
    renderer.set_colors(gl, &element_colors(topology));
    args.radius.apply(gl, &mut renderer, topology);
    println!(
        "bench render: {} atoms, {} frames in memory, {width}×{height}, {} ({})",
        topology.len(),
        frames.len(),
        headless.description(),
        traj.display()
    );
    println!(
        "{:<6} {:>10} {:>10} {:>10} {:>14} {:>8} {:>20}",
        "case", "median ms", "min ms", "max ms", "bytes/frame", "B/atom", "tutorial bytes/frame"
    );
    let result = (|| -> anyhow::Result<()> {
        for case in cases() {
            let t = measure(&headless, &mut renderer, &case, &frames, &camera, &args)?;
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
    headless.destroy();
    result?;

    if args.reference != "none" {
        let (rw, rh) = parse_size(&args.reference).map_err(anyhow::Error::msg)?;
        let cam = choose_camera(first, max_radius, f64::from(rw) / f64::from(rh), None, None, None, None);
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
    }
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
