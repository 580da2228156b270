//! `atomcast bench …`: benchmarks that print figures. Speed lives here, never in tests.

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
    /// Frame time of each shader version and bytes uploaded per frame, headless.
    Render(render::RenderArgs),
}

/// Run the chosen benchmark.
pub fn run(args: BenchArgs) -> anyhow::Result<()> {
    match args.which {
        Bench::Read(a) => read::run(a),
        Bench::Render(a) => render::run(a),
    }
}
