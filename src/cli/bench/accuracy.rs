//! `atomcast bench accuracy`: how far from the eye each pipeline stays exact, and what it costs. A
//! cluster of overlapping spheres (r = 1.5 Å) is drawn at D/r = 10 … 10⁵ with the field narrowed to
//! fit, by v2, v4, `best` and the steps between them (root form, proxy, depth encoding), and compared
//! per pixel with the f64 reference caster: misclassified pixels (a hit where the reference has
//! none or the reverse), pixels that show another atom in front, and the largest depth error where
//! both name the same atom.
//! Frame time is measured on one scene in the same run (a big system, or the cluster). Prints a
//! Markdown table, writes a PNG plot; reads nothing but an optional system and a font, changes nothing.

use std::path::{Path, PathBuf};
use std::time::Instant;

use anyhow::{Context, anyhow};
use glam::DVec3;
use plotters::prelude::*;

use crate::camera::{Camera, Projection};
use crate::intersect::RootForm;
use crate::io::{self, Frame};
use crate::reference::{self, Shape};
use crate::render::best::{BestRenderer, ClipControl, DepthMode, Proxy, Variant, eye_depth_of};
use crate::render::target::{ColorFormat, DepthFormat, RenderTarget};
use crate::render::{DrawParams, Headless, ShaderVersion, SphereRenderer};

/// Arguments of `atomcast bench accuracy`.
#[derive(Debug, clap::Args)]
pub struct AccuracyArgs {
    /// Image size of the accuracy scene, `WIDTHxHEIGHT`.
    #[arg(long, default_value = "256x256", value_parser = crate::cli::render::parse_size)]
    pub size: (u32, u32),
    /// Timed frames per variant (the median is reported), at least 1.
    #[arg(long, default_value = "5", value_parser = clap::builder::RangedU64ValueParser::<usize>::new().range(1..))]
    pub repeats: usize,
    /// A system whose frame 0 is timed (e.g. `adk_oplsaa.gro`) at 640×360; default: the cluster.
    #[arg(long)]
    pub system: Option<PathBuf>,
    /// Where to write the PNG plot.
    #[arg(long, default_value = "accuracy.png")]
    pub plot: PathBuf,
    /// Also write the Markdown table to this file.
    #[arg(long)]
    pub markdown: Option<PathBuf>,
    /// Also write the timing scene as drawn by `best` to this PNG.
    #[arg(long)]
    pub picture: Option<PathBuf>,
    /// TrueType font for the plot's text.
    #[arg(long, default_value = "/usr/share/fonts/truetype/dejavu/DejaVuSans.ttf")]
    pub font: PathBuf,
}

/// D/r values measured.
pub const RATIOS: [f64; 5] = [10.0, 1e2, 1e3, 1e4, 1e5];
/// Sphere radius of the accuracy scene, Å.
const RADIUS: f64 = 1.5;

/// One pipeline under test.
#[derive(Debug, Clone, Copy)]
enum Pipeline {
    Teaching(ShaderVersion),
    Best(Variant),
}

impl Pipeline {
    fn label(&self) -> String {
        match self {
            Pipeline::Teaching(v) => format!("{v} (cube, proxy-start roots, std depth)"),
            Pipeline::Best(v) if *v == Variant::BEST => "best (quad, stable roots, reversed-Z)".into(),
            Pipeline::Best(v) => v.name(),
        }
    }
}

fn pipelines() -> Vec<Pipeline> {
    let b = Variant::BEST;
    vec![
        Pipeline::Teaching(ShaderVersion::V2),
        Pipeline::Teaching(ShaderVersion::V4),
        Pipeline::Best(Variant { roots: RootForm::EyeOrigin, ..b }),
        Pipeline::Best(Variant { roots: RootForm::ProxyStart, ..b }),
        Pipeline::Best(Variant { proxy: Proxy::Cube, ..b }),
        Pipeline::Best(Variant { depth: DepthMode::Standard { near: Some(0.5) }, ..b }),
        Pipeline::Best(Variant { depth: DepthMode::Standard { near: None }, ..b }),
        Pipeline::Best(b),
    ]
}

/// What one pipeline got at one distance.
#[derive(Debug, Clone, Copy, Default)]
struct Score {
    misclassified: usize,
    wrong_front: usize,
    max_depth_error: f64,
}

struct Row {
    label: String,
    scores: Vec<Score>,
    frame_ms: f64,
}

/// A drawn image: ids, window depth, and how to turn depth into −z.
struct Drawn {
    ids: Vec<u32>,
    depth: Vec<f32>,
    near: f64,
    far: Option<f64>,
    ms: f64,
}

/// The accuracy scene: spheres packed in a ball of about 6 Å, in f64.
fn cluster() -> Vec<DVec3> {
    (0..40)
        .map(|i| {
            let f = f64::from(i);
            let u = (f * 0.618_034).fract() * 2.0 - 1.0;
            let phi = f * 2.399_963;
            let rho = 5.0 * (f / 40.0).cbrt();
            let s = (1.0 - u * u).sqrt();
            DVec3::new(rho * s * phi.cos(), rho * s * phi.sin(), rho * u)
        })
        .collect()
}

fn camera_at(ratio: f64, aspect: f64) -> Camera {
    let distance = ratio * RADIUS;
    let dir = DVec3::new(0.3, 0.2, 1.0).normalize();
    let extent = 6.5 + RADIUS;
    let fov_y_deg = 2.0 * (extent / distance).asin().to_degrees() / aspect.min(1.0);
    Camera { eye: dir * distance, target: DVec3::ZERO, up: DVec3::Y, projection: Projection::Perspective { fov_y_deg } }
}

/// Atoms to draw: f64 centres, radii, colours.
#[derive(Clone, Copy)]
struct Scene<'a> {
    centres: &'a [DVec3],
    radii: &'a [f32],
    colors: &'a [[f32; 3]],
}

struct Bench<'a> {
    headless: &'a Headless,
    clip: Option<ClipControl>,
}

impl Bench<'_> {
    /// Draw `centres` with `pipeline` (`repeats` times, timed) and read back.
    fn draw(
        &self,
        pipeline: Pipeline,
        cam: &Camera,
        scene: &Scene<'_>,
        (w, h): (u32, u32),
        repeats: usize,
    ) -> anyhow::Result<Drawn> {
        let gl = self.headless.gl();
        let Scene { centres, radii, colors } = *scene;
        let params = DrawParams::new(*cam, w, h, ShaderVersion::V4);
        let mut times = Vec::new();
        let drawn = match pipeline {
            Pipeline::Teaching(version) => {
                // the teaching stages take f32 world positions, as a frame holds them
                let positions: Vec<[f32; 3]> = centres.iter().map(|p| [p.x as f32, p.y as f32, p.z as f32]).collect();
                let mut s = SphereRenderer::new(gl).map_err(|e| anyhow!(e))?;
                s.set_colors(gl, colors);
                s.set_radii(gl, radii);
                s.set_positions(gl, &positions);
                let target =
                    RenderTarget::new(gl, w, h, ColorFormat::Rgba8, DepthFormat::Float32).map_err(|e| anyhow!(e))?;
                let params = DrawParams { version, ..params };
                for _ in 0..repeats.max(1) {
                    target.bind(gl);
                    let t = Instant::now();
                    s.draw(gl, &params).map_err(|e| anyhow!(e))?;
                    self.headless.finish();
                    times.push(t.elapsed().as_secs_f64() * 1e3);
                }
                let (near, far) = s.fitted_clip_planes(cam, version);
                let d = Drawn { ids: target.read_ids(gl), depth: target.read_depth(gl), near, far: Some(far), ms: 0.0 };
                s.destroy(gl);
                target.destroy(gl);
                d
            }
            Pipeline::Best(variant) => {
                let mut r = BestRenderer::new(gl, variant, self.clip).map_err(|e| anyhow!(e))?;
                r.set_colors(gl, colors);
                r.set_radii(gl, radii);
                r.set_positions_f64(gl, centres);
                let depth_format = match r.variant().depth {
                    DepthMode::Standard { near: Some(_) } => DepthFormat::Fixed24,
                    _ => DepthFormat::Float32,
                };
                let target = RenderTarget::new(gl, w, h, ColorFormat::Rgba8, depth_format).map_err(|e| anyhow!(e))?;
                for _ in 0..repeats.max(1) {
                    target.bind(gl);
                    let t = Instant::now();
                    r.draw(gl, &params).map_err(|e| anyhow!(e))?;
                    self.headless.finish();
                    times.push(t.elapsed().as_secs_f64() * 1e3);
                }
                let (near, far) = r.depth_planes(&params);
                let d = Drawn { ids: target.read_ids(gl), depth: target.read_depth(gl), near, far, ms: 0.0 };
                r.destroy(gl);
                target.destroy(gl);
                d
            }
        };
        times.sort_by(f64::total_cmp);
        Ok(Drawn { ms: times.get(times.len() / 2).copied().unwrap_or(0.0), ..drawn })
    }
}

fn score(drawn: &Drawn, reference: &reference::ReferenceImage, cam: &Camera) -> Score {
    let (w, h) = (reference.width, reference.height);
    let forward = cam.forward();
    let mut s = Score::default();
    for y in 0..h {
        for x in 0..w {
            let k = (y * w + x) as usize;
            let want = reference.at(x, y);
            let got = drawn.ids.get(k).copied().unwrap_or(0);
            match want {
                Some(hit) if got == hit.atom + 1 => {
                    let (_, d) = cam.pixel_ray(x, y, w, h);
                    let z_ref = hit.t * d.dot(forward);
                    let z = eye_depth_of(f64::from(drawn.depth.get(k).copied().unwrap_or(0.0)), drawn.near, drawn.far);
                    s.max_depth_error = s.max_depth_error.max((z - z_ref).abs());
                }
                None if got == 0 => {}
                Some(_) if got != 0 => s.wrong_front += 1,
                _ => s.misclassified += 1,
            }
        }
    }
    s
}

/// Run the benchmark: print the table, write the plot (and the Markdown file).
pub fn run(args: AccuracyArgs) -> anyhow::Result<()> {
    // what the end writes, checked before the minutes of measuring
    let png = args.plot.extension().is_some_and(|e| e.eq_ignore_ascii_case("png"));
    anyhow::ensure!(png, "--plot writes a PNG image: name it .png ({})", args.plot.display());
    for out in std::iter::once(&args.plot).chain(&args.markdown).chain(&args.picture) {
        let folder = out.parent().filter(|p| !p.as_os_str().is_empty()).unwrap_or(Path::new("."));
        anyhow::ensure!(folder.is_dir(), "cannot write {}: no folder {}", out.display(), folder.display());
    }
    anyhow::ensure!(
        args.font.is_file(),
        "the plot needs a TrueType font, and {} is none (--font)",
        args.font.display()
    );
    let headless = Headless::new(64, 64).map_err(|e| anyhow!("no headless OpenGL context: {e}"))?;
    let clip = headless.clip_control();
    let bench = Bench { headless: &headless, clip };
    let (w, h) = args.size;
    let centres = cluster();
    let radii = vec![RADIUS as f32; centres.len()];
    let colors: Vec<[f32; 3]> = (0..centres.len()).map(|i| [0.2 + 0.02 * i as f32, 0.6, 0.9]).collect();
    let aspect = f64::from(w) / f64::from(h);
    let references: Vec<_> = RATIOS
        .iter()
        .map(|&ratio| {
            let cam = camera_at(ratio, aspect);
            let radii64 = vec![RADIUS; centres.len()];
            (cam, reference::cast(&cam, w, h, &centres, Shape::Spheres(&radii64)))
        })
        .collect();
    // the timing scene
    let (t_centres, t_radii, t_colors, t_cam, t_size, t_name) = match &args.system {
        Some(path) => {
            let system = io::open_system(None, path)?;
            let mut f = Frame::default();
            system.trajectory.read_frame(0, &mut f)?;
            let c = crate::scene::widen(&f.positions);
            let (lo, hi) = f.bounding_box().context("the system has no atoms")?;
            let v = |p: [f32; 3]| DVec3::new(f64::from(p[0]), f64::from(p[1]), f64::from(p[2]));
            let cam = Camera::fit(v(lo), v(hi), 1.2, 640.0 / 360.0);
            let name = format!("{} ({} atoms, 640×360)", file_name(path), c.len());
            let colors = crate::render::element_colors(&system.topology);
            (c, vec![1.2f32; f.positions.len()], colors, cam, (640, 360), name)
        }
        None => {
            let cam = camera_at(10.0, aspect);
            (centres.clone(), radii.clone(), colors.clone(), cam, (w, h), format!("the cluster at D/r = 10, {w}×{h}"))
        }
    };
    println!("# atomcast bench accuracy — {}", headless.description());
    println!(
        "depth path: {}",
        if clip.is_some() {
            "reversed-Z available (glClipControl)"
        } else {
            "no glClipControl: reversed-Z variants fall back to standard depth"
        }
    );
    let mut rows = Vec::new();
    for pipeline in pipelines() {
        let mut scores = Vec::new();
        for (cam, reference) in &references {
            let drawn =
                bench.draw(pipeline, cam, &Scene { centres: &centres, radii: &radii, colors: &colors }, (w, h), 1)?;
            scores.push(score(&drawn, reference, cam));
        }
        let timed = bench.draw(
            pipeline,
            &t_cam,
            &Scene { centres: &t_centres, radii: &t_radii, colors: &t_colors },
            t_size,
            args.repeats,
        )?;
        let row = Row { label: pipeline.label(), scores, frame_ms: timed.ms };
        eprintln!("measured {}", row.label);
        rows.push(row);
    }
    if let Some(path) = &args.picture {
        let gl = headless.gl();
        let (pw, ph) = t_size;
        let mut r = BestRenderer::new(gl, Variant::BEST, clip).map_err(|e| anyhow!(e))?;
        r.set_colors(gl, &t_colors);
        r.set_radii(gl, &t_radii);
        r.set_positions_f64(gl, &t_centres);
        let target = RenderTarget::new(gl, pw, ph, ColorFormat::Rgba8, DepthFormat::Float32).map_err(|e| anyhow!(e))?;
        let mut params = DrawParams::new(t_cam, pw, ph, ShaderVersion::V4);
        params.background = Some([1.0, 1.0, 1.0]);
        r.draw(gl, &params).map_err(|e| anyhow!(e))?;
        let pixels = target.read_rgba8(gl);
        r.destroy(gl);
        target.destroy(gl);
        crate::render::write_png(path, pw, ph, &pixels)?;
        println!("picture written to {}", path.display());
    }
    let covered = references.first().map_or(0, |(_, r)| r.covered_count());
    let table = markdown(&rows, &t_name, covered, (w, h));
    println!("{table}");
    if let Some(path) = &args.markdown {
        std::fs::write(path, &table).with_context(|| format!("cannot write the table ({})", path.display()))?;
    }
    plot(&rows, &args.plot, &args.font, (w * h) as f64, &t_name)?;
    println!("plot written to {}", args.plot.display());
    headless.destroy();
    Ok(())
}

fn file_name(path: &Path) -> String {
    path.file_name().map_or_else(|| path.display().to_string(), |n| n.to_string_lossy().into_owned())
}

fn markdown(rows: &[Row], timing: &str, covered: usize, (w, h): (u32, u32)) -> String {
    let mut s = format!(
        "Per cell: misclassified pixels (hit where the f64 reference misses or the reverse) / pixels \
         showing another atom in front / largest depth error (Å) where both show the same atom; \
         {w}×{h} image, {covered} pixels covered at D/r = 10. Frame time on {timing} (median).\n\n| pipeline |"
    );
    for r in RATIOS {
        s.push_str(&format!(" D/r = {r:.0e} |"));
    }
    s.push_str(" frame (ms) |\n|---|");
    for _ in RATIOS {
        s.push_str("---:|");
    }
    s.push_str("---:|\n");
    for row in rows {
        s.push_str(&format!("| {} |", row.label));
        for sc in &row.scores {
            s.push_str(&format!(" {} / {} / {:.1e} |", sc.misclassified, sc.wrong_front, sc.max_depth_error));
        }
        s.push_str(&format!(" {:.1} |\n", row.frame_ms));
    }
    s
}

fn plot(rows: &[Row], path: &Path, font: &Path, pixels: f64, timing: &str) -> anyhow::Result<()> {
    let bytes = std::fs::read(font).with_context(|| format!("the plot needs a TrueType font ({})", font.display()))?;
    let bytes: &'static [u8] = Box::leak(bytes.into_boxed_slice());
    plotters::style::register_font("sans-serif", FontStyle::Normal, bytes)
        .map_err(|_| anyhow!("not a usable TrueType font ({})", font.display()))?;
    let e = |e: &dyn std::fmt::Display| anyhow!("cannot draw the plot: {e} ({})", path.display());
    let root = BitMapBackend::new(path, (1400, 560)).into_drawing_area();
    root.fill(&WHITE).map_err(|x| e(&x))?;
    let (left, right) = root.split_horizontally(760);
    let floor = 0.5;
    let y_of = |m: usize| if m == 0 { floor } else { m as f64 };
    let mut chart = ChartBuilder::on(&left)
        .caption("wrong pixels vs D/r (0 drawn at 0.5)", ("sans-serif", 20))
        .margin(12)
        .x_label_area_size(40)
        .y_label_area_size(60)
        .build_cartesian_2d((5.0f64..2e5).log_scale(), (0.3f64..pixels).log_scale())
        .map_err(|x| e(&x))?;
    chart
        .configure_mesh()
        .x_desc("D/r (distance over radius)")
        .y_desc("pixels with another atom or none (misclassified + wrong front)")
        .draw()
        .map_err(|x| e(&x))?;
    for (i, row) in rows.iter().enumerate() {
        let colour = Palette99::pick(i).to_rgba();
        let points: Vec<(f64, f64)> =
            RATIOS.iter().zip(&row.scores).map(|(&r, s)| (r, y_of(s.misclassified + s.wrong_front))).collect();
        chart
            .draw_series(LineSeries::new(points.clone(), colour.stroke_width(2)))
            .map_err(|x| e(&x))?
            .label(row.label.clone())
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], colour.stroke_width(2)));
        chart.draw_series(points.iter().map(|&p| Circle::new(p, 4, colour.filled()))).map_err(|x| e(&x))?;
    }
    chart
        .configure_series_labels()
        .position(SeriesLabelPosition::UpperLeft)
        .label_font(("sans-serif", 13))
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .draw()
        .map_err(|x| e(&x))?;
    // right: frame time against the error at D/r = 10³
    let at = RATIOS.iter().position(|&r| r == 1e3).unwrap_or(0);
    let max_ms = rows.iter().map(|r| r.frame_ms).fold(1e-3, f64::max) * 1.3;
    let mut chart = ChartBuilder::on(&right)
        .caption("frame time vs wrong pixels at D/r = 1000 (colours as left)", ("sans-serif", 20))
        .margin(12)
        .x_label_area_size(40)
        .y_label_area_size(60)
        .build_cartesian_2d(0.0..max_ms, (0.3f64..pixels).log_scale())
        .map_err(|x| e(&x))?;
    let x_desc = format!("frame time, ms ({timing})");
    chart.configure_mesh().x_desc(x_desc).y_desc("wrong pixels").draw().map_err(|x| e(&x))?;
    for (i, row) in rows.iter().enumerate() {
        let colour = Palette99::pick(i).to_rgba();
        let y = y_of(row.scores.get(at).map_or(0, |s| s.misclassified + s.wrong_front));
        chart.draw_series(std::iter::once(Circle::new((row.frame_ms, y), 7, colour.filled()))).map_err(|x| e(&x))?;
    }
    root.present().map_err(|x| e(&x))?;
    Ok(())
}
