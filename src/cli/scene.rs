//! `shsdem scene` (in progress).

use clap::Args;
use std::path::PathBuf;

#[derive(Args)]
pub struct SceneArgs {
    /// Scene description (JSON).
    pub scene: PathBuf,
    /// Output directory.
    #[arg(long)]
    pub out: PathBuf,
}

pub fn run(_a: SceneArgs) -> anyhow::Result<()> {
    anyhow::bail!("the scene runner is not implemented yet")
}
