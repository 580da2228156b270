//! `atomcast view` (being written).

/// Arguments of `atomcast view`.
#[derive(Debug, clap::Args)]
pub struct ViewArgs {
    /// A structure or trajectory, or a topology followed by a trajectory.
    pub files: Vec<std::path::PathBuf>,
}

/// Run the command.
pub fn run(_args: ViewArgs) -> anyhow::Result<()> {
    anyhow::bail!("atomcast view is not written yet")
}
