//! `shsdem scene SCENE.json --out DIR`: run a DEM scene (format in
//! the README, "Scene format").

use clap::Args;
use std::path::PathBuf;

#[derive(Args)]
pub struct SceneArgs {
    /// Scene description (JSON).
    pub scene: PathBuf,
    /// Output directory (trajectory.csv, final.json).
    #[arg(long)]
    pub out: PathBuf,
}

pub fn run(a: SceneArgs) -> anyhow::Result<()> {
    let s = shsdem::dem::scene::run_scene(&a.scene, &a.out)?;
    println!(
        "scene {}: {} steps of dt = {:.4e} s, {} bonds ({} broken); outputs in {}",
        a.scene.display(),
        s.steps,
        s.dt,
        s.bonds,
        s.broken,
        a.out.display()
    );
    Ok(())
}
