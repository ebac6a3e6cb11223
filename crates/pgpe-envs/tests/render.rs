//! Rendering: the GIF and the PNG strip exist, have the expected frame count and size,
//! and consecutive frames differ while the body moves.

use std::path::Path;

use pgpe::policy::{Activation, PolicySpec};
use pgpe_envs::render::{RenderOptions, SavedController, render, strip_grid};
use pgpe_envs::{CartPoleConfig, EnvConfig, FlexCubeConfig, ShipConfig};

/// Decodes every frame of a GIF: (width, height, RGBA frames).
fn gif_frames(path: &Path) -> (u16, u16, Vec<Vec<u8>>) {
    let mut options = gif::DecodeOptions::new();
    options.set_color_output(gif::ColorOutput::RGBA);
    let mut decoder = options
        .read_info(std::fs::File::open(path).unwrap())
        .unwrap();
    let (w, h) = (decoder.width(), decoder.height());
    let mut frames = Vec::new();
    while let Some(frame) = decoder.read_next_frame().unwrap() {
        assert_eq!((frame.width, frame.height), (w, h), "partial frame");
        frames.push(frame.buffer.to_vec());
    }
    (w, h, frames)
}

/// Width and height from a PNG's IHDR chunk.
fn png_size(path: &Path) -> (u32, u32) {
    let bytes = std::fs::read(path).unwrap();
    assert_eq!(&bytes[..8], b"\x89PNG\r\n\x1a\n");
    assert_eq!(&bytes[12..16], b"IHDR");
    let be = |b: &[u8]| u32::from_be_bytes([b[0], b[1], b[2], b[3]]);
    (be(&bytes[16..20]), be(&bytes[20..24]))
}

fn check(saved: &SavedController, frames: usize, strip: usize, kind: &str, size: (u32, u32)) {
    let dir = tempfile::tempdir().unwrap();
    let options = RenderOptions {
        frames,
        strip,
        ..RenderOptions::default()
    };
    let out = render(saved, 3, dir.path(), &options).unwrap();
    assert_eq!(out.gif, dir.path().join(format!("{kind}.gif")));
    assert_eq!(out.strip, dir.path().join(format!("{kind}_strip.png")));
    assert_eq!(
        (out.frames, out.panels, out.frame_size),
        (frames, strip, size)
    );
    let (w, h, decoded) = gif_frames(&out.gif);
    assert_eq!((u32::from(w), u32::from(h)), size);
    assert_eq!(decoded.len(), frames);
    for (i, pair) in decoded.windows(2).enumerate() {
        assert_ne!(pair[0], pair[1], "{kind}: frame {i} equals frame {}", i + 1);
    }
    let (rows, cols) = strip_grid(strip);
    assert_eq!(
        png_size(&out.strip),
        (size.0 * cols as u32, size.1 * rows as u32)
    );
    // Replaying is deterministic.
    let again = render(saved, 3, dir.path(), &options).unwrap();
    assert_eq!(again.episode_return, out.episode_return);
}

#[test]
fn ship_pictures() {
    // Full thrust, rudder damping the heading: the ship moves every step.
    let saved = SavedController {
        env: EnvConfig::Ship(ShipConfig {
            max_steps: 40,
            noise: true,
        }),
        policy: PolicySpec::Linear {
            bias: true,
            output: Activation::Tanh,
        },
        seed: 1,
        run: 0,
        center: vec![0.0, 0.0, 0.0, 2.0, 4.0, 0.0, 3.0, 0.0],
        final_mean: Some(1.0),
        episodes: 10,
    };
    check(&saved, 12, 3, "ship", (640, 320));
}

#[test]
fn flexcube_pictures() {
    let env = EnvConfig::Flexcube(FlexCubeConfig {
        max_steps: 120,
        ..FlexCubeConfig::default()
    });
    let policy = env.default_policy();
    let n = policy.num_params(20, 12);
    // A fixed pseudo-random Jordan network: its commands keep the cube moving.
    let center = (0..n)
        .map(|i| ((i * 7919 % 1000) as f64 / 500.0 - 1.0) * 2.0)
        .collect();
    let saved = SavedController {
        env,
        policy,
        seed: 0,
        run: 0,
        center,
        final_mean: None,
        episodes: 0,
    };
    check(&saved, 10, 4, "flexcube", (480, 270));
}

#[test]
fn saved_controller_json_and_errors() {
    let saved = SavedController {
        env: EnvConfig::Cartpole(CartPoleConfig::default()),
        policy: PolicySpec::default(),
        seed: 5,
        run: 2,
        center: vec![0.1, -0.2, 1.0 / 3.0, 4.0],
        final_mean: Some(-123.25),
        episodes: 4000,
    };
    let text = serde_json_like(&saved);
    assert!(text.contains("kind = \"cartpole\""), "{text}");
    // Cart-pole has no picture; a wrong parameter count is named.
    let dir = tempfile::tempdir().unwrap();
    let err = render(&saved, 0, dir.path(), &RenderOptions::default()).unwrap_err();
    assert!(err.to_string().contains("env.kind"), "{err}");
    let short = SavedController {
        center: vec![0.0; 3],
        ..saved
    };
    let err = render(&short, 0, dir.path(), &RenderOptions::default()).unwrap_err();
    assert!(err.to_string().contains("center"), "{err}");
}

/// The saved controller through TOML (the crate has no JSON dependency; the CLI's tests
/// check the JSON round trip).
fn serde_json_like(saved: &SavedController) -> String {
    let text = toml::to_string(saved).unwrap();
    assert_eq!(&toml::from_str::<SavedController>(&text).unwrap(), saved);
    text
}
