//! `atomcast bench read FILE…`: how fast every frame of a file is read — open (the index scan) plus
//! decoding each frame — in atom·frames per second, in parallel (rayon, one reused [`Frame`] per
//! worker) and sequentially in the same process, with the peak resident memory of each file.
//!
//! `atomcast bench read --generate DIR` writes the standard inputs (adk_oplsaa tiled to 95,362 and
//! 1,001,301 atoms, in XYZ, GRO, XTC, DCD and TRR) into DIR, which must lie outside the repository.
//! Figures only: nothing here asserts a time.

use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use anyhow::Context;
use rayon::prelude::*;

use crate::cli::generate::tile_to_file;
use crate::io::{self, Frame, TrajectoryReader};

/// Arguments of `atomcast bench read`.
#[derive(Debug, clap::Args)]
pub struct ReadArgs {
    /// Trajectory files to read.
    pub files: Vec<PathBuf>,
    /// Timed runs per file and mode; the table shows their median and the first.
    #[arg(long, default_value_t = 3, value_parser = clap::builder::TypedValueParser::map(clap::value_parser!(u32).range(1..), |n| n as usize))]
    pub repeat: usize,
    /// Decode only the first N atoms of each frame, as a selection of them does (XTC's decoder
    /// stops there, GRO, PDB and XYZ parse only their lines, DCD and TRR read only those atoms'
    /// values; LAMMPS dumps read the whole frame). Rates count the atoms asked for.
    #[arg(long, value_name = "N", value_parser = clap::builder::TypedValueParser::map(clap::value_parser!(u64).range(1..), |n| n as usize))]
    pub atoms: Option<usize>,
    /// Worker threads of the parallel runs (default: one per core).
    #[arg(long, value_parser = clap::builder::TypedValueParser::map(clap::value_parser!(u32).range(1..), |n| n as usize))]
    pub threads: Option<usize>,
    /// Instead of reading, write the standard inputs into this folder (keep it outside the repository).
    #[arg(long, value_name = "DIR")]
    pub generate: Option<PathBuf>,
    /// Where adk_oplsaa.gro and adk_oplsaa.xtc are, for --generate.
    #[arg(long, default_value = concat!(env!("CARGO_MANIFEST_DIR"), "/../shared/data"))]
    pub source: PathBuf,
}

/// Run the benchmark.
pub fn run(args: ReadArgs) -> anyhow::Result<()> {
    if let Some(dir) = &args.generate {
        return generate_inputs(dir, &args.source);
    }
    anyhow::ensure!(!args.files.is_empty(), "give files to read, or --generate DIR to make the standard inputs");
    let repeat = args.repeat.max(1);
    let threads = args.threads.unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get()));
    let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().context("cannot start worker threads")?;
    // Readers may parallelise inside a frame (text formats do): the sequential runs get a pool of one.
    let single = rayon::ThreadPoolBuilder::new().num_threads(1).build().context("cannot start a worker thread")?;
    let cache = if std::env::var_os("ATOMCAST_NO_INDEX_CACHE").is_some_and(|v| v == "1") {
        "off (every open scans the file)"
    } else {
        "on (set ATOMCAST_NO_INDEX_CACHE=1 to make every open scan the file)"
    };
    let prefix = args.atoms.unwrap_or(usize::MAX);
    if let Some(n) = args.atoms {
        println!("decoding the first {n} atoms of each frame only (every atom of a file that holds fewer)");
    }
    println!(
        "reading every frame (open + decode), {repeat} run{} per mode; rates in atom·frames/s, median (first run); \
         parallel on {threads} thread{}, sequential on 1; frame-index cache {cache}",
        if repeat == 1 { "" } else { "s" },
        if threads == 1 { "" } else { "s" }
    );
    // the file column as wide as the longest name, the format's as "LAMMPS dump"
    let name_of = |path: &std::path::Path| {
        path.file_name().map_or_else(|| path.display().to_string(), |n| n.to_string_lossy().into_owned())
    };
    let width = args.files.iter().map(|p| name_of(p).chars().count()).max().unwrap_or(0).max(28);
    println!(
        "{:<width$} {:>11} {:>10} {:>6} {:>9} {:>9} {:>18} {:>18} {:>7} {:>9}",
        "file", "format", "atoms", "frames", "open ms", "read ms", "parallel", "sequential", "speedup", "peak RSS"
    );
    for path in &args.files {
        reset_peak_rss();
        let mut parallel = Vec::with_capacity(repeat);
        let mut sequential = Vec::with_capacity(repeat);
        let mut shape = None;
        let mut checksums = Vec::new();
        for _ in 0..repeat {
            let p = pool.install(|| read_all(path, prefix, true))?;
            let s = single.install(|| read_all(path, prefix, false))?;
            shape = Some((p.format, p.atoms, p.frames));
            checksums.push(p.checksum);
            checksums.push(s.checksum);
            parallel.push(p);
            sequential.push(s);
        }
        let Some((format, atoms, frames)) = shape else { continue };
        // The same numbers must come out however the frames are read.
        let first_sum = checksums.first().copied().unwrap_or(0.0);
        anyhow::ensure!(
            checksums.iter().all(|c| c.to_bits() == first_sum.to_bits()),
            "{}: parallel and sequential reads gave different coordinates",
            path.display()
        );
        let work = (atoms.min(prefix) * frames) as f64;
        let rate = |runs: &[Run]| -> (f64, f64) {
            let mut totals: Vec<f64> = runs.iter().map(|r| (r.open + r.read).as_secs_f64()).collect();
            let first = totals.first().copied().unwrap_or(f64::NAN);
            totals.sort_by(f64::total_cmp);
            let median = totals.get(totals.len() / 2).copied().unwrap_or(f64::NAN);
            (work / median, work / first)
        };
        let median_of = |f: &dyn Fn(&Run) -> Duration| -> f64 {
            let mut v: Vec<f64> = parallel.iter().map(|r| f(r).as_secs_f64() * 1e3).collect();
            v.sort_by(f64::total_cmp);
            v.get(v.len() / 2).copied().unwrap_or(f64::NAN)
        };
        let (par_median, par_first) = rate(&parallel);
        let (seq_median, seq_first) = rate(&sequential);
        println!(
            "{:<width$} {:>11} {:>10} {:>6} {:>9.1} {:>9.1} {:>18} {:>18} {:>6.2}× {:>9}",
            name_of(path),
            format.to_string(),
            // the atoms decoded, which the rates count
            atoms.min(prefix),
            frames,
            median_of(&|r| r.open),
            median_of(&|r| r.read),
            format!("{} ({})", mega(par_median), mega(par_first)),
            format!("{} ({})", mega(seq_median), mega(seq_first)),
            par_median / seq_median,
            peak_rss().map_or_else(|| "?".into(), |kb| format!("{:.0} MB", kb as f64 / 1024.0)),
        );
    }
    Ok(())
}

/// One timed read of a whole file.
struct Run {
    format: io::Format,
    atoms: usize,
    frames: usize,
    open: Duration,
    read: Duration,
    /// Sum of every coordinate read, in f64 (also keeps the decoding from being optimised away).
    checksum: f64,
}

/// The sum of the first `atoms` atoms' coordinates (a reader may give more than asked for).
fn frame_sum(frame: &Frame, atoms: usize) -> f64 {
    frame.positions.iter().take(atoms).map(|p| f64::from(p[0]) + f64::from(p[1]) + f64::from(p[2])).sum()
}

/// Open `path` and decode the first `atoms` atoms of every frame, on the current rayon pool when
/// `parallel`.
fn read_all(path: &Path, atoms: usize, parallel: bool) -> anyhow::Result<Run> {
    let start = Instant::now();
    let reader = io::open_trajectory(path)?;
    let open = start.elapsed();
    let n = reader.frame_count();
    let start = Instant::now();
    let sums: Vec<f64> = if parallel {
        let reader: &dyn TrajectoryReader = reader.as_ref();
        (0..n)
            .into_par_iter()
            .map_init(Frame::default, |frame, i| {
                reader.read_frame_atoms(i, atoms, frame).map(|()| frame_sum(frame, atoms))
            })
            .collect::<io::Result<Vec<f64>>>()?
    } else {
        let mut frame = Frame::default();
        let mut sums = Vec::with_capacity(n);
        for i in 0..n {
            reader.read_frame_atoms(i, atoms, &mut frame)?;
            sums.push(frame_sum(&frame, atoms));
        }
        sums
    };
    let read = start.elapsed();
    Ok(Run {
        format: reader.format(),
        atoms: reader.atom_count(),
        frames: n,
        open,
        read,
        // Summed in frame order, so parallel and sequential runs agree to the bit.
        checksum: sums.iter().sum(),
    })
}

/// `x` in millions, `12.3 M`.
fn mega(x: f64) -> String {
    format!("{:.1} M", x / 1e6)
}

/// Peak resident set size of this process so far, in kB (Linux `VmHWM`).
fn peak_rss() -> Option<u64> {
    let status = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = status.lines().find(|l| l.starts_with("VmHWM:"))?;
    line.split_whitespace().nth(1)?.parse().ok()
}

/// Reset the peak resident set size to the current one (Linux ≥ 4.0: `5` into `clear_refs`), so each
/// file's figure is its own. Where that is refused the figure is the process's peak so far.
fn reset_peak_rss() {
    let _ = std::fs::write("/proc/self/clear_refs", "5");
}

/// Write the standard benchmark inputs into `dir` from adk_oplsaa.gro + .xtc in `source`.
fn generate_inputs(dir: &Path, source: &Path) -> anyhow::Result<()> {
    std::fs::create_dir_all(dir).with_context(|| format!("cannot create {}", dir.display()))?;
    let gro = source.join("adk_oplsaa.gro");
    let xtc = source.join("adk_oplsaa.xtc");
    // 2 copies = 95,362 atoms; 21 copies = 1,001,301 atoms (DESIGN.md §5).
    let jobs: [(usize, usize, &str); 10] = [
        (2, 1, "adk_95k.gro"),
        (2, 100, "adk_95k_100f.xyz"),
        (2, 100, "adk_95k_100f.xtc"),
        (2, 100, "adk_95k_100f.trr"),
        (2, 100, "adk_95k_100f.dcd"),
        (21, 5, "adk_1m_5f.gro"),
        (21, 5, "adk_1m_5f.xyz"),
        (21, 20, "adk_1m_20f.xtc"),
        (21, 20, "adk_1m_20f.trr"),
        (21, 20, "adk_1m_20f.dcd"),
    ];
    let mut failed = Vec::new();
    for (copies, frames, name) in jobs {
        let path = dir.join(name);
        if path.exists() {
            eprintln!("{} exists: kept (delete it to write it again)", path.display());
            continue;
        }
        // tile_to_file writes beside the name and renames once whole: an interrupted run leaves
        // no truncated input under it
        if let Err(e) = tile_to_file(&gro, Some(&xtc), copies, Some(frames), &path, None) {
            eprintln!("error: {e:#}");
            failed.push(name);
        }
    }
    anyhow::ensure!(failed.is_empty(), "could not write {}", failed.join(", "));
    println!("inputs written to {}; now run: atomcast bench read {}/*", dir.display(), dir.display());
    Ok(())
}
