//! What every picture of an episode shares: the saved controller it replays, the
//! options, what was written, the episode played through the one episode loop, the
//! choice of frames, and one frame drawn into memory.

use std::path::PathBuf;

use pgpe::env::Env;
use pgpe::eval::{Scratch, rollout};
use plotters::coord::Shift;
use plotters::prelude::*;

use crate::config::EnvConfig;

/// A trained controller of one of this crate's environments: what `pgpe train --save
/// FILE` writes as JSON ([`pgpe::output::SavedController`]).
pub type SavedController = pgpe::output::SavedController<EnvConfig>;

/// How many frames and how large.
#[derive(Clone, Debug, PartialEq)]
pub struct RenderOptions {
    /// Frames of the GIF, evenly spaced over the episode including its first and last
    /// state (fewer if the episode is shorter) (default: 60).
    pub frames: usize,
    /// Panels of the PNG strip, evenly spaced like the frames (default: 6).
    pub strip: usize,
    /// Delay between GIF frames in milliseconds (default: 100).
    pub delay_ms: u32,
}

impl Default for RenderOptions {
    fn default() -> Self {
        RenderOptions {
            frames: 60,
            strip: 6,
            delay_ms: 100,
        }
    }
}

/// What [`render`](crate::render::render) wrote.
#[derive(Clone, Debug, PartialEq)]
pub struct Rendered {
    /// The animated GIF.
    pub gif: PathBuf,
    /// The PNG strip.
    pub strip: PathBuf,
    /// Frames in the GIF.
    pub frames: usize,
    /// Panels in the strip.
    pub panels: usize,
    /// Size of one frame (and one strip panel) in pixels.
    pub frame_size: (u32, u32),
    /// The replayed episode's return.
    pub episode_return: f64,
    /// The replayed episode's length in steps.
    pub steps: u32,
}

/// One frame in memory: RGB pixels row by row, top row first (`height × width × 3`
/// bytes, the layout of a NumPy array of shape (height, width, 3)).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Image {
    /// Width in pixels.
    pub width: u32,
    /// Height in pixels.
    pub height: u32,
    /// The pixels, `3 · width · height` bytes.
    pub rgb: Vec<u8>,
}

/// Draws one frame of `size` pixels with `draw` (which fills the area itself) into an
/// [`Image`]; an error is the drawing's message.
pub(crate) fn paint(
    size: (u32, u32),
    draw: impl FnOnce(&DrawingArea<BitMapBackend<'_>, Shift>) -> Result<(), String>,
) -> Result<Image, String> {
    pgpe::output::ensure_font()?;
    let mut rgb = vec![0; 3 * size.0 as usize * size.1 as usize];
    {
        let root = BitMapBackend::with_buffer_and_format(&mut rgb, size)
            .map_err(|e| e.to_string())?
            .into_drawing_area();
        draw(&root)?;
        root.present().map_err(|e| e.to_string())?;
    }
    Ok(Image {
        width: size.0,
        height: size.1,
        rgb,
    })
}

/// Panels per row of the PNG strip.
pub const STRIP_COLUMNS: usize = 3;
/// Font family registered by [`pgpe::output::ensure_font`].
pub(crate) const FONT: &str = "sans-serif";

/// Plays one episode of `env` with `saved`'s controller from `env.reset(seed)` through
/// [`rollout`], calling `record(env)` after the reset and after every step; returns
/// (return, steps).
pub(crate) fn play<E: Env>(
    env: &mut E,
    saved: &SavedController,
    seed: u64,
    record: impl FnMut(&E),
) -> (f64, u32) {
    let (o, a) = (env.observation_space().dim(), env.action_space().dim());
    let mut policy = saved.policy.build(o, a);
    let mut scratch = Scratch::for_env(env);
    let episode = rollout(
        env,
        policy.as_mut(),
        &saved.center,
        seed,
        None,
        &mut scratch,
        record,
    );
    (episode.ret, episode.steps)
}

/// `n` indices spread evenly over `0..len`, first and last included (all if fewer).
pub(crate) fn pick(len: usize, n: usize) -> Vec<usize> {
    if len <= n {
        return (0..len).collect();
    }
    if n <= 1 {
        return vec![len - 1];
    }
    (0..n).map(|i| i * (len - 1) / (n - 1)).collect()
}

/// Rows and columns of a strip of `n` panels: at most [`STRIP_COLUMNS`] per row.
pub fn strip_grid(n: usize) -> (usize, usize) {
    let cols = n.clamp(1, STRIP_COLUMNS);
    (n.div_ceil(cols), cols)
}
