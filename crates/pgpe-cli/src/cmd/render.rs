//! `pgpe render FILE --out DIR [--seed S]`: replay a saved controller
//! ([`pgpe_envs::render::SavedController`], written by `pgpe train --save FILE` and as an
//! experiment's `best_<arm>.json`) for one episode and draw it (an animated GIF and a PNG
//! strip of frames).

use std::path::PathBuf;

use anyhow::{Context, Result};
use clap::Args;
use pgpe_envs::render::{RenderOptions, SavedController, render};

/// Arguments of `pgpe render`.
#[derive(Args, Debug)]
pub struct RenderArgs {
    /// A saved controller (JSON of `pgpe train --save` or an experiment's best_*.json).
    file: PathBuf,
    /// Output folder for `<kind>.gif` and `<kind>_strip.png`.
    #[arg(long)]
    out: PathBuf,
    /// Episode seed of the replay (default: the saved seed).
    #[arg(long)]
    seed: Option<u64>,
    /// Frames of the GIF, evenly spaced over the episode.
    #[arg(long, default_value_t = 60)]
    frames: usize,
    /// Panels of the PNG strip.
    #[arg(long, default_value_t = 6)]
    strip: usize,
}

/// Replays and draws.
pub fn run(args: RenderArgs) -> Result<()> {
    let saved = SavedController::load(&args.file)?;
    let seed = args.seed.unwrap_or(saved.seed);
    let options = RenderOptions {
        frames: args.frames,
        strip: args.strip,
        ..RenderOptions::default()
    };
    let out = render(&saved, seed, &args.out, &options)
        .with_context(|| format!("{}", args.file.display()))?;
    println!(
        "episode of {} steps from seed {seed}, return {:.3}: {} ({} frames), {} ({} panels)",
        out.steps,
        out.episode_return,
        out.gif.display(),
        out.frames,
        out.strip.display(),
        out.panels
    );
    Ok(())
}
