//! `atomcast bench …`: benchmarks that print figures. Speed lives here, never in tests.

pub mod accuracy;
pub mod playback;
pub mod read;
pub mod render;

/// Arguments of `atomcast bench`.
#[derive(Debug, clap::Args)]
pub struct BenchArgs {
    /// Which benchmark.
    #[command(subcommand)]
    pub which: Bench,
}

/// The benchmarks.
#[derive(Debug, clap::Subcommand)]
pub enum Bench {
    /// Atom·frames per second reading every frame of each file.
    Read(read::ReadArgs),
    /// Misclassified pixels and depth error against the f64 reference at D/r = 10 … 10⁵, and frame time, per pipeline.
    Accuracy(accuracy::AccuracyArgs),
    /// Frame time of each shader version and bytes uploaded per frame, headless.
    Render(render::RenderArgs),
    /// Frame time playing against static, and CPU used by a paused idle window, in a real window.
    Playback(playback::PlaybackArgs),
}

/// Run the chosen benchmark.
pub fn run(args: BenchArgs) -> anyhow::Result<()> {
    match args.which {
        Bench::Read(a) => read::run(a),
        Bench::Accuracy(a) => accuracy::run(a),
        Bench::Render(a) => render::run(a),
        Bench::Playback(a) => playback::run(a),
    }
}
