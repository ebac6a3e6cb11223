//! `pgpe plot DIR`: re-draw the figures of an output folder from its curves.csv.

use std::path::Path;

use anyhow::Result;
use pgpe::output::{plot_curves, read_curves};

/// Reads DIR/curves.csv and writes DIR/curves.svg and DIR/curves.png.
pub fn run(dir: &Path) -> Result<()> {
    let curves = read_curves(&dir.join("curves.csv"))?;
    let title = std::fs::read_to_string(dir.join("summary.json"))
        .ok()
        .and_then(|s| serde_json::from_str::<serde_json::Value>(&s).ok())
        .and_then(|v| v["name"].as_str().map(str::to_string))
        .unwrap_or_else(|| dir.display().to_string());
    plot_curves(
        &curves,
        &title,
        &dir.join("curves.svg"),
        &dir.join("curves.png"),
    )?;
    Ok(())
}
