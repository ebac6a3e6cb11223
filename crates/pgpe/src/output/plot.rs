//! `curves.svg` and `curves.png`: learning curves in the paper's style, a line of the
//! mean per arm over a translucent band of mean ± ½ std, with a legend.
//!
//! Text is laid out (SVG) and rasterised (PNG) with DejaVu Sans, embedded in the library
//! (`assets/DejaVuSans.ttf`, Bitstream Vera license in `assets/DejaVuSans-LICENSE.txt`)
//! and registered with plotters' `ab_glyph` support, so no system font or fontconfig is
//! needed.

use std::path::Path;
use std::sync::OnceLock;

use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::register_font;

use super::{write_atomic, write_atomic_with};
use crate::experiment::Curve;
use crate::{Error, Result};

/// Label of the x axis.
pub const X_LABEL: &str = "training episodes";
/// Label of the x axis per strategy update ([`Curve::per_update`]).
pub const UPDATES_X_LABEL: &str = "strategy updates";
/// Label of the y axis used by [`plot_curves`].
pub const DEFAULT_Y_LABEL: &str = "return (mean of last episodes)";
/// Label of the y axis of the evaluated curves (`eval_every`).
pub const EVALUATED_Y_LABEL: &str = "return of the centre (held-out starts)";

/// Figure size in pixels (SVG user units).
const SIZE: (u32, u32) = (900, 560);
/// The family name the embedded font is registered under.
const FONT: &str = "sans-serif";
/// DejaVu Sans (see `assets/DejaVuSans-LICENSE.txt`).
const FONT_BYTES: &[u8] = include_bytes!("../../assets/DejaVuSans.ttf");

/// Registers the embedded DejaVu Sans with plotters under the family name `"sans-serif"`,
/// once; later calls return the first outcome. Other drawing code (the environments'
/// pictures) calls it before writing text.
pub fn ensure_font() -> std::result::Result<(), String> {
    static REGISTERED: OnceLock<std::result::Result<(), String>> = OnceLock::new();
    REGISTERED
        .get_or_init(|| {
            register_font(FONT, FontStyle::Normal, FONT_BYTES)
                .map_err(|_| "the embedded DejaVu Sans font could not be loaded".to_string())
        })
        .clone()
}

/// Line colours: the Tableau 10 palette (matplotlib's default cycle), readable on white.
struct PaperPalette;

impl Palette for PaperPalette {
    const COLORS: &'static [(u8, u8, u8)] = &[
        (31, 119, 180),
        (214, 39, 40),
        (44, 160, 44),
        (255, 127, 14),
        (148, 103, 189),
        (140, 86, 75),
        (227, 119, 194),
        (127, 127, 127),
        (188, 189, 34),
        (23, 190, 207),
    ];
}

/// Draws `curves` to `svg` and `png` (900 × 560) with the y axis labelled
/// [`DEFAULT_Y_LABEL`]; see [`plot_curves_with`].
pub fn plot_curves(curves: &[Curve], title: &str, svg: &Path, png: &Path) -> Result<()> {
    plot_curves_with(curves, title, DEFAULT_Y_LABEL, svg, png)
}

/// Draws `curves` to `svg` and `png` (900 × 560) with the x axis labelled [`X_LABEL`];
/// see [`plot_curves_on`].
pub fn plot_curves_with(
    curves: &[Curve],
    title: &str,
    y_label: &str,
    svg: &Path,
    png: &Path,
) -> Result<()> {
    plot_curves_on(curves, title, (X_LABEL, y_label), svg, png)
}

/// Draws `curves` to `svg` and `png` (900 × 560): for each arm, in its own colour, a line
/// of the mean over a translucent band of mean ± ½ std, a legend of the labels in the
/// lower right, `title` above, the axes labelled `(x_label, y_label)` (x is each curve's
/// `episodes`, whatever they count).
///
/// Non-finite points are left out (the line breaks there); a curve with a single point
/// is drawn as a dot; flat or empty data get a unit-wide y range. Each file is written
/// atomically ([`write_atomic`]). Errors are [`Error::Plot`] naming the figure.
pub fn plot_curves_on(
    curves: &[Curve],
    title: &str,
    (x_label, y_label): (&str, &str),
    svg: &Path,
    png: &Path,
) -> Result<()> {
    let fail = |path: &Path, message: String| Error::Plot {
        path: path.to_path_buf(),
        message,
    };
    // a failed write of a figure is a failed figure
    let as_plot = |path: &Path, e: Error| match e {
        Error::Io { source, .. } => fail(path, source.to_string()),
        e => e,
    };
    ensure_font().map_err(|m| fail(svg, m))?;
    let mut text = String::new();
    {
        let root = SVGBackend::with_string(&mut text, SIZE).into_drawing_area();
        draw(&root, curves, title, (x_label, y_label)).map_err(|m| fail(svg, m))?;
    }
    write_atomic(svg, text).map_err(|e| as_plot(svg, e))?;
    // plotters writes the PNG itself and picks the format by the extension, which the
    // temporary name keeps
    write_atomic_with(png, |tmp| {
        let root = BitMapBackend::new(tmp, SIZE).into_drawing_area();
        draw(&root, curves, title, (x_label, y_label)).map_err(|m| fail(png, m))
    })
    .map_err(|e| as_plot(png, e))
}

/// Maximal runs of consecutive indices `i < n` with `keep(i)`.
fn segments(n: usize, keep: impl Fn(usize) -> bool) -> Vec<std::ops::Range<usize>> {
    let mut out = Vec::new();
    let mut start = None;
    for i in 0..=n {
        match (i < n && keep(i), start) {
            (true, None) => start = Some(i),
            (false, Some(s)) => {
                out.push(s..i);
                start = None;
            }
            _ => {}
        }
    }
    out
}

/// The band's lower and upper edge at point `i`, if both are finite.
fn band(c: &Curve, i: usize) -> Option<(f64, f64)> {
    let (m, s) = (*c.mean.get(i)?, *c.std.get(i)?);
    let (lo, hi) = (m - 0.5 * s, m + 0.5 * s);
    (lo.is_finite() && hi.is_finite()).then_some((lo, hi))
}

/// Number of points of `c` (the shortest of its columns).
fn len(c: &Curve) -> usize {
    c.episodes.len().min(c.mean.len())
}

/// The x range: from 0 to the last episode (at least 1).
fn x_range(curves: &[Curve]) -> (f64, f64) {
    let hi = curves
        .iter()
        .flat_map(|c| c.episodes.iter().copied())
        .max()
        .unwrap_or(0);
    (0.0, (hi as f64).max(1.0))
}

/// The y range: every finite mean and band edge, padded by 5%; a unit-wide range
/// around flat data, and [0, 1] without data.
fn y_range(curves: &[Curve]) -> (f64, f64) {
    let values = curves.iter().flat_map(|c| {
        (0..len(c)).flat_map(move |i| {
            let (lo, hi) = band(c, i).unwrap_or((c.mean[i], c.mean[i]));
            [c.mean[i], lo, hi]
        })
    });
    let (lo, hi) = values
        .filter(|v| v.is_finite())
        // Keep the span finite even for values near ±f64::MAX.
        .map(|v| v.clamp(-1e300, 1e300))
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), v| {
            (lo.min(v), hi.max(v))
        });
    if lo > hi {
        return (0.0, 1.0);
    }
    let span = hi - lo;
    if span <= 1e-12 * lo.abs().max(hi.abs()) || span == 0.0 {
        let mid = 0.5 * (lo + hi);
        let half = (0.05 * mid.abs()).max(0.5);
        return (mid - half, mid + half);
    }
    (lo - 0.05 * span, hi + 0.05 * span)
}

/// Tick label of `v` on an axis spanning `[lo, hi]`: as many decimals as the tick spacing
/// needs (trailing zeros dropped), scientific notation when the axis reaches 10⁷ or stays
/// below 10⁻³ in magnitude.
fn tick(v: f64, lo: f64, hi: f64) -> String {
    if v == 0.0 || !v.is_finite() {
        return if v == 0.0 { "0".into() } else { v.to_string() };
    }
    let magnitude = lo.abs().max(hi.abs());
    let span = (hi - lo).abs().max(f64::MIN_POSITIVE);
    let trim = |s: String, exponent: &str| {
        let s = if s.contains('.') {
            s.trim_end_matches('0').trim_end_matches('.').to_string()
        } else {
            s
        };
        format!("{s}{exponent}")
    };
    let s = if !(1e-3..1e7).contains(&magnitude) {
        let digits = ((magnitude / span).log10().ceil() as i64 + 1).clamp(1, 8) as usize;
        let sci = format!("{v:.digits$e}");
        let (mantissa, exponent) = sci.split_at(sci.find('e').unwrap_or(sci.len()));
        trim(mantissa.to_string(), exponent)
    } else {
        let decimals = (1 - span.log10().floor() as i64).clamp(0, 12) as usize;
        trim(format!("{v:.decimals$}"), "")
    };
    if s == "-0" { "0".into() } else { s }
}

/// Draws the figure on `root` and presents it.
fn draw<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    curves: &[Curve],
    title: &str,
    (x_label, y_label): (&str, &str),
) -> std::result::Result<(), String> {
    let e = |e: DrawingAreaErrorKind<DB::ErrorType>| e.to_string();
    root.fill(&WHITE).map_err(e)?;
    let (x0, x1) = x_range(curves);
    let (y0, y1) = y_range(curves);
    let mut chart = ChartBuilder::on(root)
        .caption(title, (FONT, 24))
        .margin(18)
        .x_label_area_size(50)
        .y_label_area_size(72)
        .build_cartesian_2d(x0..x1, y0..y1)
        .map_err(e)?;
    chart
        .configure_mesh()
        .x_desc(x_label)
        .y_desc(y_label)
        .axis_desc_style((FONT, 18))
        .label_style((FONT, 15))
        .x_labels(10)
        .y_labels(8)
        .x_label_formatter(&|x| tick(*x, x0, x1))
        .y_label_formatter(&|y| tick(*y, y0, y1))
        .max_light_lines(1)
        .bold_line_style(BLACK.mix(0.1))
        .light_line_style(BLACK.mix(0.03))
        .axis_style(BLACK.mix(0.8))
        .draw()
        .map_err(e)?;

    // Every finite value lies in [y0, y1] unless clamped to ±1e300 by `y_range`; clamping
    // here keeps plotters' pixel arithmetic from overflowing on such values.
    let cy = |v: f64| v.clamp(y0, y1);
    let colour = |k: usize| PaperPalette::pick(k).to_rgba();
    // Bands first, so that every line is drawn over every band.
    for (k, c) in curves.iter().enumerate() {
        let fill = colour(k).mix(0.18).filled();
        let polygons = segments(len(c), |i| band(c, i).is_some())
            .into_iter()
            .filter(|r| r.len() >= 2)
            .map(|r| {
                let edge = |i: usize| band(c, i).unwrap_or((0.0, 0.0));
                let x = |i: usize| c.episodes[i] as f64;
                let upper = r.clone().map(|i| (x(i), cy(edge(i).1)));
                let lower = r.clone().rev().map(|i| (x(i), cy(edge(i).0)));
                Polygon::new(upper.chain(lower).collect::<Vec<_>>(), fill)
            });
        chart.draw_series(polygons).map_err(e)?;
        // An isolated point's band: a short translucent bar.
        let bars = segments(len(c), |i| band(c, i).is_some())
            .into_iter()
            .filter(|r| r.len() == 1)
            .map(|r| {
                let (lo, hi) = band(c, r.start).unwrap_or((0.0, 0.0));
                let x = c.episodes[r.start] as f64;
                PathElement::new(
                    vec![(x, cy(lo)), (x, cy(hi))],
                    colour(k).mix(0.3).stroke_width(8),
                )
            });
        chart.draw_series(bars).map_err(e)?;
    }
    for (k, c) in curves.iter().enumerate() {
        let col = colour(k);
        let line = col.stroke_width(2);
        let runs = segments(len(c), |i| c.mean[i].is_finite());
        let point = |i: usize| (c.episodes[i] as f64, cy(c.mean[i]));
        chart
            .draw_series(
                runs.iter()
                    .filter(|r| r.len() >= 2)
                    .map(|r| PathElement::new(r.clone().map(point).collect::<Vec<_>>(), line)),
            )
            .map_err(e)?
            .label(c.label.as_str())
            .legend(move |(x, y)| {
                EmptyElement::at((x, y))
                    + Rectangle::new([(0, -6), (26, 6)], col.mix(0.18).filled())
                    + PathElement::new(vec![(0, 0), (26, 0)], col.stroke_width(3))
            });
        chart
            .draw_series(
                runs.iter()
                    .filter(|r| r.len() == 1)
                    .map(|r| Circle::new(point(r.start), 4, col.filled())),
            )
            .map_err(e)?;
    }
    if curves.iter().any(|c| !c.label.is_empty()) {
        chart
            .configure_series_labels()
            .position(SeriesLabelPosition::LowerRight)
            .margin(14)
            .legend_area_size(34)
            .label_font((FONT, 16))
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK.mix(0.35))
            .draw()
            .map_err(e)?;
    }
    root.present().map_err(e)?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn curve(label: &str, mean: Vec<f64>, std: Vec<f64>) -> Curve {
        Curve {
            label: label.into(),
            episodes: (1..=mean.len() as u64).map(|k| 50 * k).collect(),
            mean,
            std,
            runs: 4,
        }
    }

    #[test]
    fn segments_split_at_gaps() {
        let keep = [true, true, false, true, false, false, true, true, true];
        let s = segments(keep.len(), |i| keep[i]);
        assert_eq!(s, vec![0..2, 3..4, 6..9]);
        assert!(segments(0, |_| true).is_empty());
    }

    #[test]
    fn ranges_are_sane() {
        assert_eq!(y_range(&[]), (0.0, 1.0));
        assert_eq!(x_range(&[]), (0.0, 1.0));
        let flat = curve("f", vec![2.0; 5], vec![0.0; 5]);
        assert_eq!(y_range(&[flat]), (1.5, 2.5));
        let nan = curve("n", vec![f64::NAN; 3], vec![f64::NAN; 3]);
        assert_eq!(y_range(&[nan]), (0.0, 1.0));
        let c = curve("c", vec![0.0, 10.0], vec![2.0, 2.0]);
        let (lo, hi) = y_range(&[c]);
        assert!((lo - (-1.0 - 0.6)).abs() < 1e-12 && (hi - (11.0 + 0.6)).abs() < 1e-12);
        let huge = curve("h", vec![-f64::MAX, f64::MAX], vec![f64::MAX, 0.0]);
        let (lo, hi) = y_range(&[huge]);
        assert!(lo.is_finite() && hi.is_finite() && (hi - lo).is_finite() && lo < hi);
    }

    #[test]
    fn tick_labels() {
        assert_eq!(tick(0.0, -1.0, 1.0), "0");
        assert_eq!(tick(-1e-17, -1.0, 1.0), "0");
        assert_eq!(tick(1000.0, 0.0, 4000.0), "1000");
        assert_eq!(tick(-2.5, -3.0, 0.0), "-2.5");
        assert_eq!(tick(0.1 + 0.2, 0.0, 1.0), "0.3");
        assert_eq!(tick(0.35, 0.3, 0.4), "0.35");
        assert_eq!(tick(-500000.0, -3.2e6, 0.0), "-500000");
        assert_eq!(tick(-1.5e7, -3e7, 0.0), "-1.5e7");
        assert_eq!(tick(2e7, 0.0, 1e8), "2e7");
        assert_eq!(tick(2.5e-5, 0.0, 1e-4), "2.5e-5");
    }

    #[test]
    fn degenerate_curves_do_not_panic() {
        let dir = tempfile::tempdir().unwrap();
        let cases: Vec<Vec<Curve>> = vec![
            vec![],
            vec![Curve::from_runs("empty", &[])],
            vec![curve("one point", vec![-3.0], vec![1.0])],
            vec![curve("flat", vec![5.0; 4], vec![0.0; 4])],
            vec![curve("nan", vec![f64::NAN; 4], vec![f64::NAN; 4])],
            vec![curve(
                "gaps",
                vec![1.0, f64::NAN, 2.0, 3.0, f64::INFINITY, 4.0],
                vec![0.5, 0.5, f64::NAN, 0.5, 0.5, 0.5],
            )],
            vec![curve(
                "huge",
                vec![-f64::MAX, f64::MAX],
                vec![f64::MAX, 0.0],
            )],
            vec![curve("tiny", vec![1.0, 1.0 + 1e-15], vec![0.0, 0.0])],
            vec![curve("", vec![1.0, 2.0], vec![0.1, 0.1])],
        ];
        for (k, curves) in cases.iter().enumerate() {
            let svg = dir.path().join(format!("{k}.svg"));
            let png = dir.path().join(format!("{k}.png"));
            plot_curves(curves, "degenerate", &svg, &png).unwrap();
            assert!(std::fs::metadata(&png).unwrap().len() > 1000);
        }
    }

    #[test]
    fn errors_name_the_figure() {
        let dir = tempfile::tempdir().unwrap();
        let svg = dir.path().join("missing-dir").join("c.svg");
        let png = dir.path().join("c.png");
        let curves = [curve("a", vec![1.0, 2.0], vec![0.1, 0.1])];
        match plot_curves(&curves, "t", &svg, &png).unwrap_err() {
            Error::Plot { path, message } => {
                assert_eq!(path, svg);
                assert!(!message.is_empty());
            }
            other => panic!("expected Error::Plot, got {other:?}"),
        }
        let svg = dir.path().join("c.svg");
        let png = dir.path().join("missing-dir").join("c.png");
        match plot_curves(&curves, "t", &svg, &png).unwrap_err() {
            Error::Plot { path, .. } => assert_eq!(path, png),
            other => panic!("expected Error::Plot, got {other:?}"),
        }
        // no temporary figure is left behind
        let mut names: Vec<String> = std::fs::read_dir(dir.path())
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .collect();
        names.sort();
        assert_eq!(names, ["c.svg"]);
    }

    #[test]
    fn figures_replace_older_ones_whole() {
        let dir = tempfile::tempdir().unwrap();
        let (svg, png) = (dir.path().join("c.svg"), dir.path().join("c.png"));
        let curves = [curve("a", vec![1.0, 2.0], vec![0.1, 0.1])];
        plot_curves(&curves, "t", &svg, &png).unwrap();
        let first = (std::fs::read(&svg).unwrap(), std::fs::read(&png).unwrap());
        assert!(first.0.ends_with(b"</svg>\n") || first.0.ends_with(b"</svg>"));
        assert_eq!(&first.1[1..4], b"PNG");
        std::fs::write(&svg, "x".repeat(1_000_000)).unwrap();
        std::fs::write(&png, "x").unwrap();
        plot_curves(&curves, "t", &svg, &png).unwrap();
        assert_eq!(
            (std::fs::read(&svg).unwrap(), std::fs::read(&png).unwrap()),
            first
        );
    }
}
