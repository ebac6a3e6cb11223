//! # ECDF pictures: one per dimension and function group, arms overlaid
//!
//! x = log₁₀(evaluations / n), y = the fraction of (function, instance, target) triples
//! reached (see [`crate::summary::ecdf`]); one step line per arm, a legend in the upper
//! left. SVG and PNG, text in the library's embedded DejaVu Sans.

use std::path::Path;

use plotters::coord::Shift;
use plotters::prelude::*;

use pgpe::output::{ensure_font, write_atomic, write_atomic_with};
use pgpe::{Error, Result};

/// Figure size in pixels.
const SIZE: (u32, u32) = (760, 520);

/// Line colours (Tableau 10).
const COLORS: [RGBColor; 10] = [
    RGBColor(31, 119, 180),
    RGBColor(214, 39, 40),
    RGBColor(44, 160, 44),
    RGBColor(255, 127, 14),
    RGBColor(148, 103, 189),
    RGBColor(140, 86, 75),
    RGBColor(227, 119, 194),
    RGBColor(127, 127, 127),
    RGBColor(188, 189, 34),
    RGBColor(23, 190, 207),
];

/// One arm's curve.
pub struct Line<'a> {
    /// The legend label.
    pub label: &'a str,
    /// Step points (x, y).
    pub points: &'a [(f64, f64)],
}

fn draw<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    lines: &[Line<'_>],
    title: &str,
    x_max: f64,
) -> std::result::Result<(), String> {
    let e = |e: DrawingAreaErrorKind<DB::ErrorType>| e.to_string();
    root.fill(&WHITE).map_err(e)?;
    let mut chart = ChartBuilder::on(root)
        .caption(title, ("sans-serif", 20))
        .margin(12)
        .x_label_area_size(40)
        .y_label_area_size(50)
        .build_cartesian_2d(0.0..x_max.max(1.0), 0.0..1.0)
        .map_err(e)?;
    chart
        .configure_mesh()
        .x_desc("log10(evaluations / dimension)")
        .y_desc("fraction of (function, instance, target)")
        .label_style(("sans-serif", 13))
        .draw()
        .map_err(e)?;
    for (i, line) in lines.iter().enumerate() {
        let color = COLORS[i % COLORS.len()];
        chart
            .draw_series(LineSeries::new(
                line.points.iter().copied(),
                color.stroke_width(2),
            ))
            .map_err(e)?
            .label(line.label)
            .legend(move |(x, y)| PathElement::new([(x, y), (x + 18, y)], color.stroke_width(2)));
    }
    chart
        .configure_series_labels()
        .position(SeriesLabelPosition::UpperLeft)
        .background_style(WHITE.mix(0.8))
        .border_style(BLACK)
        .label_font(("sans-serif", 13))
        .draw()
        .map_err(e)?;
    root.present().map_err(e)
}

/// Writes the ECDF picture of `lines` to `svg` and `png` (x from 0 to `x_max`).
pub fn plot_ecdf(
    lines: &[Line<'_>],
    title: &str,
    x_max: f64,
    svg: &Path,
    png: &Path,
) -> Result<()> {
    let fail = |path: &Path, message: String| Error::Plot {
        path: path.to_path_buf(),
        message,
    };
    ensure_font().map_err(|m| fail(svg, m))?;
    let mut text = String::new();
    {
        let root = SVGBackend::with_string(&mut text, SIZE).into_drawing_area();
        draw(&root, lines, title, x_max).map_err(|m| fail(svg, m))?;
    }
    write_atomic(svg, text)?;
    write_atomic_with(png, |tmp| {
        let root = BitMapBackend::new(tmp, SIZE).into_drawing_area();
        draw(&root, lines, title, x_max).map_err(|m| fail(png, m))
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn writes_both_files() {
        let dir = tempfile::tempdir().unwrap();
        let (svg, png) = (dir.path().join("e.svg"), dir.path().join("e.png"));
        let pts = [(0.0, 0.0), (1.0, 0.5), (2.0, 0.5)];
        let lines = [Line {
            label: "snes",
            points: &pts,
        }];
        plot_ecdf(&lines, "f1-f5, n = 2", 2.0, &svg, &png).unwrap();
        let text = std::fs::read_to_string(&svg).unwrap();
        assert!(text.contains("snes") && text.contains("f1-f5"));
        assert!(std::fs::read(&png).unwrap().starts_with(b"\x89PNG"));
    }
}
