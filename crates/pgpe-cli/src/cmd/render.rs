//! `pgpe render FILE --out DIR [--seed S]`: replay a saved controller for one episode and
//! draw it (an animated GIF and a PNG strip of frames), and the saving side of it
//! (`pgpe train --save FILE`, an experiment's `best_<arm>.json`).

use std::path::{Path, PathBuf};

use anyhow::{Context, Result, anyhow};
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

/// Writes `saved` to `path` as pretty JSON (floats read back bit for bit).
pub fn save(path: &Path, saved: &SavedController) -> Result<()> {
    let text = serde_json::to_string_pretty(saved)?;
    std::fs::write(path, text + "\n").with_context(|| format!("{}", path.display()))
}

/// Reads a saved controller; errors name the file (and line).
pub fn load(path: &Path) -> Result<SavedController> {
    let text = std::fs::read_to_string(path).with_context(|| format!("{}", path.display()))?;
    serde_json::from_str(&text).map_err(|e| anyhow!("{}: {e}", path.display()))
}

/// Replays and draws.
pub fn run(args: RenderArgs) -> Result<()> {
    let saved = load(&args.file)?;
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

/// The file-name form of an arm label: lower case, runs of other characters as one `-`
/// (`"PGPE (SyS)"` → `pgpe-sys`).
pub fn slug(label: &str) -> String {
    let mut s = String::new();
    for c in label.chars() {
        if c.is_ascii_alphanumeric() {
            s.push(c.to_ascii_lowercase());
        } else if !s.is_empty() && !s.ends_with('-') {
            s.push('-');
        }
    }
    while s.ends_with('-') {
        s.pop();
    }
    if s.is_empty() { "arm".into() } else { s }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn slugs() {
        assert_eq!(slug("PGPE (SyS)"), "pgpe-sys");
        assert_eq!(slug("v1 SyS norm 2"), "v1-sys-norm-2");
        assert_eq!(slug("  ES!"), "es");
        assert_eq!(slug("()"), "arm");
    }
}
