//! `pgpe render FILE --out DIR [--seed S]`: replay a saved controller
//! ([`pgpe_envs::render::SavedController`], written by `pgpe train --save FILE` and as an
//! experiment's `best_<arm>.json`) for one episode and draw it (an animated GIF and a PNG
//! strip of frames).

use std::path::PathBuf;

use anyhow::{Context, Result, bail};
use clap::Args;
use pgpe::env::MakeEnv as _;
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

/// The longest episode `pgpe render` records (every step is kept until the frames are
/// picked): 10⁶ steps, far above the paper's time limits (at most 2000).
pub const MAX_RENDER_STEPS: u32 = 1_000_000;

/// Replays and draws.
pub fn run(args: RenderArgs) -> Result<()> {
    let saved = SavedController::load(&args.file)?;
    let max_steps = saved
        .env
        .make()
        .with_context(|| format!("{}", args.file.display()))?
        .max_steps();
    if max_steps > MAX_RENDER_STEPS {
        bail!(
            "{}: invalid value for `env.max_steps`: {max_steps} steps are too many to \
             render (at most {MAX_RENDER_STEPS})",
            args.file.display()
        );
    }
    let seed = args.seed.unwrap_or(saved.seed);
    let options = RenderOptions {
        frames: args.frames,
        strip: args.strip,
        ..RenderOptions::default()
    };
    let out = render(&saved, seed, &args.out, &options)
        .with_context(|| format!("{}", args.file.display()))?;
    outln!(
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
