//! # Pictures of learned behaviour
//!
//! What the paper's Figures 3 and 7 show: a learned controller replayed for one seeded
//! episode and drawn as an animated GIF and a PNG strip of frames.
//!
//! * FlexCube: the cube in an oblique (cabinet) projection, viewed from the side of its
//!   walking direction, with the floor and its grid, the trace of the centre of gravity
//!   on the floor and the edge springs (blue, the commanded edges; grey, the fixed
//!   diagonals); vertices touching the floor are green. The camera follows the cube
//!   horizontally, so the floor grid moves under it.
//! * Ship: left, the track on the sea (x east, y north) with the ship drawn at its heading,
//!   green while on course (|h| < 5°, earning reward) and red otherwise, as the cargo
//!   container of Figure 7; right, the heading over time with the ±5° band.
//!
//! A [`SavedController`] (the JSON of `pgpe train --save` and of an experiment's
//! `best_<arm>.json`) holds everything needed: environment, controller, parameters.
//! [`render`] writes `<kind>.gif` and `<kind>_strip.png` into a folder. Frames are a
//! fixed number of evenly spaced steps ([`RenderOptions::frames`], default 60), so
//! rendering takes well under a second whatever the episode length. The same drawing
//! of one frame serves [`crate::live::Live`], which draws a running environment.

use std::path::Path;

use pgpe::output::write_atomic_with;
use plotters::coord::Shift;
use plotters::prelude::*;

use crate::config::EnvConfig;
use crate::flexcube::{EDGES, FlexCube, SPRINGS};
use crate::picture::{FONT, paint, pick, play};
pub use crate::picture::{
    Image, RenderOptions, Rendered, STRIP_COLUMNS, SavedController, strip_grid,
};
use crate::ship::{ON_COURSE, Ship};

/// FlexCube frame size (width, height) in pixels.
pub const CUBE_SIZE: (u32, u32) = (480, 270);
/// Ship frame size (width, height) in pixels (two panels).
pub const SHIP_SIZE: (u32, u32) = (640, 320);
/// One recorded episode (or a running one, [`crate::live`]): per step (state 0 = after
/// reset) what the pictures need.
pub(crate) enum Trace {
    Cube {
        /// Vertex positions per state.
        pos: Vec<[[f64; 3]; 8]>,
        /// Horizontal walking direction (unit vector in x–z) the camera looks across.
        dir: [f64; 2],
    },
    Ship {
        /// (x, y, heading, speed) per state.
        states: Vec<[f64; 4]>,
    },
}

impl Trace {
    fn len(&self) -> usize {
        match self {
            Trace::Cube { pos, .. } => pos.len(),
            Trace::Ship { states } => states.len(),
        }
    }

    fn kind(&self) -> &'static str {
        match self {
            Trace::Cube { .. } => "flexcube",
            Trace::Ship { .. } => "ship",
        }
    }

    /// The frame size in pixels.
    pub(crate) fn size(&self) -> (u32, u32) {
        match self {
            Trace::Cube { .. } => CUBE_SIZE,
            Trace::Ship { .. } => SHIP_SIZE,
        }
    }

    /// The last state drawn as one frame of [`Trace::size`], as the GIF draws it.
    pub(crate) fn last_frame(&self) -> Result<Image, String> {
        paint(self.size(), |area| draw(area, self, self.len() - 1))
    }
}

/// What a FlexCube picture needs of one state: the vertex positions.
pub(crate) fn cube_state(env: &FlexCube) -> [[f64; 3]; 8] {
    *env.positions()
}

/// What a ship picture needs of one state: (x, y, heading, speed).
pub(crate) fn ship_state(env: &Ship) -> [f64; 4] {
    let (p, s) = (env.position(), env.state());
    [p[0], p[1], s.heading, s.speed]
}

/// The horizontal direction (unit vector in x–z) from the first state's centre of
/// gravity to the last one's; +x while they are less than `min_distance` apart.
pub(crate) fn walking_direction(pos: &[[[f64; 3]; 8]], min_distance: f64) -> [f64; 2] {
    let cog = |p: &[[f64; 3]; 8]| {
        let s = p.iter().fold([0.0; 2], |s, v| [s[0] + v[0], s[1] + v[2]]);
        [s[0] / 8.0, s[1] / 8.0]
    };
    let (a, b) = (cog(&pos[0]), cog(&pos[pos.len() - 1]));
    let (dx, dz) = (b[0] - a[0], b[1] - a[1]);
    let n = (dx * dx + dz * dz).sqrt();
    if n > min_distance {
        [dx / n, dz / n]
    } else {
        [1.0, 0.0]
    }
}

fn record(saved: &SavedController, seed: u64) -> pgpe::Result<(Trace, f64, u32)> {
    match &saved.env {
        EnvConfig::Flexcube(c) => {
            let mut env = FlexCube::new(c.clone())?;
            let mut pos = Vec::new();
            let (ret, steps) = play(&mut env, saved, seed, |e| pos.push(cube_state(e)));
            let dir = walking_direction(&pos, 1e-9);
            Ok((Trace::Cube { pos, dir }, ret, steps))
        }
        EnvConfig::Ship(c) => {
            let mut env = Ship::new(c.clone())?;
            let mut states = Vec::new();
            let (ret, steps) = play(&mut env, saved, seed, |e| states.push(ship_state(e)));
            Ok((Trace::Ship { states }, ret, steps))
        }
        _ => Err(pgpe::Error::invalid(
            "env.kind",
            "pictures are drawn for `flexcube`, `ship`, `biped` and `grasp`",
        )),
    }
}

/// Replays `saved` for one episode from `env.reset(seed)` and writes `<kind>.gif`
/// (animated, `options.frames` frames) and `<kind>_strip.png` (`options.strip` panels,
/// [`STRIP_COLUMNS`] per row, see [`strip_grid`]) into `dir`, creating it if needed.
///
/// Errors: [`pgpe::Error::InvalidConfig`] for an invalid or unsupported saved controller
/// (cart-pole has no picture), [`pgpe::Error::Io`] naming the folder,
/// [`pgpe::Error::Plot`] naming the image that could not be written.
pub fn render(
    saved: &SavedController,
    seed: u64,
    dir: &Path,
    options: &RenderOptions,
) -> pgpe::Result<Rendered> {
    saved.validate()?;
    if options.frames == 0 || options.strip == 0 {
        return Err(pgpe::Error::invalid(
            "frames",
            "at least one frame and one strip panel are needed",
        ));
    }
    #[cfg(feature = "rigid")]
    if matches!(saved.env, EnvConfig::Biped(_) | EnvConfig::Grasp(_)) {
        return crate::render_rigid::render(saved, seed, dir, options);
    }
    let (trace, episode_return, steps) = record(saved, seed)?;
    std::fs::create_dir_all(dir).map_err(|e| pgpe::Error::io(dir, e))?;
    let (kind, size) = (trace.kind(), trace.size());
    let gif = dir.join(format!("{kind}.gif"));
    let strip = dir.join(format!("{kind}_strip.png"));
    let plot_err = |path: &Path| {
        let path = path.to_path_buf();
        move |message: String| pgpe::Error::Plot { path, message }
    };
    pgpe::output::ensure_font().map_err(plot_err(&gif))?;

    let frames = pick(trace.len(), options.frames);
    write_atomic_with(&gif, |tmp| {
        let root = BitMapBackend::gif(tmp, size, options.delay_ms)
            .map_err(|e| plot_err(&gif)(e.to_string()))?
            .into_drawing_area();
        for &k in &frames {
            draw(&root, &trace, k).map_err(plot_err(&gif))?;
            root.present().map_err(|e| plot_err(&gif)(e.to_string()))?;
        }
        Ok(())
    })?;
    let panels = pick(trace.len(), options.strip);
    {
        let (rows, cols) = strip_grid(panels.len());
        let pixels = (size.0 * cols as u32, size.1 * rows as u32);
        write_atomic_with(&strip, |tmp| {
            let root = BitMapBackend::new(tmp, pixels).into_drawing_area();
            root.fill(&WHITE)
                .map_err(|e| plot_err(&strip)(e.to_string()))?;
            for (area, &k) in root.split_evenly((rows, cols)).iter().zip(&panels) {
                draw(area, &trace, k).map_err(plot_err(&strip))?;
            }
            root.present()
                .map_err(|e| plot_err(&strip)(e.to_string()))?;
            Ok(())
        })?;
    }
    Ok(Rendered {
        gif,
        strip,
        frames: frames.len(),
        panels: panels.len(),
        frame_size: size,
        episode_return,
        steps,
    })
}

type Area<'a> = DrawingArea<BitMapBackend<'a>, Shift>;

fn draw(area: &Area<'_>, trace: &Trace, k: usize) -> Result<(), String> {
    area.fill(&WHITE).map_err(|e| e.to_string())?;
    match trace {
        Trace::Cube { pos, dir } => draw_cube(area, pos, *dir, k),
        Trace::Ship { states } => draw_ship(area, states, k),
    }
    .map_err(|e| e.to_string())
}

type DrawResult =
    Result<(), DrawingAreaErrorKind<<BitMapBackend<'static> as DrawingBackend>::ErrorType>>;

/// Cabinet projection factors of the depth axis (half length at 30°).
const DEPTH_X: f64 = 0.5 * 0.866_025_403_784_438_6;
const DEPTH_Y: f64 = 0.5 * 0.5;
/// FlexCube view width in length units.
const CUBE_VIEW: f64 = 110.0;
/// Seconds per FlexCube step, for the clock.
const CUBE_DT: f64 = crate::flexcube::DT;

fn draw_cube(area: &Area<'_>, pos: &[[[f64; 3]; 8]], dir: [f64; 2], k: usize) -> DrawResult {
    let (w, h) = area.dim_in_pixel();
    let scale = f64::from(w) / CUBE_VIEW;
    // Walking direction u and depth d in the floor plane.
    let ud = |p: &[f64; 3]| {
        (
            p[0] * dir[0] + p[2] * dir[1],
            -p[0] * dir[1] + p[2] * dir[0],
        )
    };
    let cog = |p: &[[f64; 3]; 8]| {
        let s = p
            .iter()
            .fold([0.0; 3], |s, v| [s[0] + v[0], s[1] + v[1], s[2] + v[2]]);
        s.map(|x| x / 8.0)
    };
    // Floor: a band over the depths the cube visits (at least −25 to 25), with grid
    // lines every 20 units.
    let (d0, d1) = pos
        .iter()
        .flatten()
        .fold((-25.0f64, 25.0f64), |(lo, hi), v| {
            let d = ud(v).1;
            (lo.min(d - 5.0), hi.max(d + 5.0))
        });
    // The floor line, raised so that the nearest depth stays in the picture.
    let ground =
        (f64::from(h) - 8.0 + scale * DEPTH_Y * d0).clamp(0.55 * f64::from(h), 0.78 * f64::from(h));
    let centre = ud(&cog(&pos[k])).0;
    let screen = |u: f64, y: f64, d: f64| -> (i32, i32) {
        let x = f64::from(w) / 2.0 + scale * (u - centre + DEPTH_X * d);
        let y = ground - scale * (y + DEPTH_Y * d);
        (x.round() as i32, y.round() as i32)
    };
    let half = CUBE_VIEW;
    area.draw(&Polygon::new(
        vec![
            screen(centre - half, 0.0, d0),
            screen(centre + half, 0.0, d0),
            screen(centre + half, 0.0, d1),
            screen(centre - half, 0.0, d1),
        ],
        RGBColor(236, 236, 228).filled(),
    ))?;
    let first = ((centre - half) / 20.0).floor() as i64;
    for g in first..=first + (2.0 * half / 20.0) as i64 + 1 {
        let u = g as f64 * 20.0;
        area.draw(&PathElement::new(
            vec![screen(u, 0.0, d0), screen(u, 0.0, d1)],
            RGBColor(190, 190, 180),
        ))?;
    }
    // Start mark and the trace of the centre of gravity on the floor.
    area.draw(&PathElement::new(
        vec![screen(0.0, 0.0, d0), screen(0.0, 0.0, d1)],
        RGBColor(120, 120, 120).stroke_width(2),
    ))?;
    let trace: Vec<(i32, i32)> = pos[..=k]
        .iter()
        .map(|p| {
            let (u, d) = ud(&cog(p));
            screen(u, 0.0, d)
        })
        .collect();
    area.draw(&PathElement::new(trace, RED.stroke_width(2)))?;
    let p = &pos[k];
    let pts: Vec<(i32, i32)> = p
        .iter()
        .map(|v| {
            let (u, d) = ud(v);
            screen(u, v[1], d)
        })
        .collect();
    // Shadow of the centre of gravity and the springs: diagonals light, edges blue.
    for &(a, b) in &SPRINGS[EDGES.len()..] {
        area.draw(&PathElement::new(
            vec![pts[a], pts[b]],
            RGBColor(200, 200, 210),
        ))?;
    }
    for &(a, b) in EDGES {
        area.draw(&PathElement::new(
            vec![pts[a], pts[b]],
            RGBColor(31, 119, 180).stroke_width(3),
        ))?;
    }
    for (v, &pt) in p.iter().zip(&pts) {
        let colour = if v[1] < 1.0 {
            RGBColor(44, 160, 44)
        } else {
            RGBColor(40, 40, 40)
        };
        area.draw(&Circle::new(pt, 4, colour.filled()))?;
    }
    let c = cog(p);
    let (cu, cd) = ud(&c);
    area.draw(&Circle::new(screen(cu, c[1], cd), 3, RED.filled()))?;
    let walked = (c[0] * c[0] + c[2] * c[2]).sqrt();
    area.draw(&Text::new(
        format!("t = {:.1} s   distance {:.1}", k as f64 * CUBE_DT, walked),
        (8, 6),
        (FONT, 16).into_font().color(&BLACK),
    ))?;
    Ok(())
}

fn draw_ship(area: &Area<'_>, states: &[[f64; 4]], k: usize) -> DrawResult {
    let (w, h) = area.dim_in_pixel();
    let (left, right) = area.split_horizontally(w / 2);
    let (pw, ph) = (f64::from(w / 2), f64::from(h));
    let margin = 24.0;
    // Left: the track, at one scale for the whole episode (equal axes).
    let (mut x0, mut x1, mut y0, mut y1) = (-50.0f64, 50.0f64, -50.0f64, 50.0f64);
    for s in states {
        x0 = x0.min(s[0]);
        x1 = x1.max(s[0]);
        y0 = y0.min(s[1]);
        y1 = y1.max(s[1]);
    }
    let scale = ((pw - 2.0 * margin) / (x1 - x0)).min((ph - 2.0 * margin - 14.0) / (y1 - y0));
    let (cx, cy) = ((x0 + x1) / 2.0, (y0 + y1) / 2.0);
    let sea = |x: f64, y: f64| -> (i32, i32) {
        (
            (pw / 2.0 + scale * (x - cx)).round() as i32,
            (ph / 2.0 + 7.0 - scale * (y - cy)).round() as i32,
        )
    };
    left.fill(&RGBColor(225, 238, 250))?;
    left.draw(&PathElement::new(
        states.iter().map(|s| sea(s[0], s[1])).collect::<Vec<_>>(),
        RGBColor(170, 190, 215),
    ))?;
    left.draw(&PathElement::new(
        states[..=k]
            .iter()
            .map(|s| sea(s[0], s[1]))
            .collect::<Vec<_>>(),
        RGBColor(31, 119, 180).stroke_width(2),
    ))?;
    let s = states[k];
    let on_course = s[2].abs() < ON_COURSE;
    let colour = if on_course {
        RGBColor(44, 160, 44)
    } else {
        RGBColor(214, 39, 40)
    };
    // The ship: a triangle pointing along the heading (north = up), 12 px long.
    let (sin, cos) = s[2].to_radians().sin_cos();
    let (px, py) = sea(s[0], s[1]);
    let tip = |f: f64, sdw: f64| {
        (
            px + (f * sin + sdw * cos).round() as i32,
            py - (f * cos - sdw * sin).round() as i32,
        )
    };
    left.draw(&Polygon::new(
        vec![tip(12.0, 0.0), tip(-8.0, 6.0), tip(-8.0, -6.0)],
        colour.filled(),
    ))?;
    left.draw(&Text::new(
        format!("t = {:.0} s   v = {:.1}", k as f64 * crate::ship::DT, s[3]),
        (8, 6),
        (FONT, 15).into_font().color(&BLACK),
    ))?;
    // Right: heading over time with the ±5° band.
    let n = states.len().max(2) - 1;
    let hmax = states
        .iter()
        .map(|s| s[2].abs())
        .fold(30.0f64, f64::max)
        .min(180.0);
    let plot = |t: usize, hd: f64| -> (i32, i32) {
        (
            (margin + (pw - 2.0 * margin) * t as f64 / n as f64).round() as i32,
            (ph / 2.0 - (ph / 2.0 - margin) * hd / hmax).round() as i32,
        )
    };
    right.draw(&Rectangle::new(
        [plot(0, ON_COURSE), plot(n, -ON_COURSE)],
        RGBColor(210, 240, 210).filled(),
    ))?;
    right.draw(&PathElement::new(
        vec![plot(0, 0.0), plot(n, 0.0)],
        RGBColor(150, 150, 150),
    ))?;
    right.draw(&PathElement::new(
        states[..=k]
            .iter()
            .enumerate()
            .map(|(t, s)| plot(t, s[2]))
            .collect::<Vec<_>>(),
        RGBColor(31, 119, 180).stroke_width(2),
    ))?;
    right.draw(&Circle::new(plot(k, s[2]), 4, colour.filled()))?;
    right.draw(&Text::new(
        format!("heading {:+.1}° (axis ±{hmax:.0}°)", s[2]),
        (8, 6),
        (FONT, 15).into_font().color(&BLACK),
    ))?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn picks_are_even_and_include_the_ends() {
        assert_eq!(pick(5, 10), vec![0, 1, 2, 3, 4]);
        assert_eq!(pick(2001, 3), vec![0, 1000, 2000]);
        assert_eq!(pick(2001, 1), vec![2000]);
        let p = pick(501, 60);
        assert_eq!((p.len(), p[0], p[59]), (60, 0, 500));
        assert!(p.windows(2).all(|w| w[0] < w[1]));
        assert_eq!(strip_grid(1), (1, 1));
        assert_eq!(strip_grid(3), (1, 3));
        assert_eq!(strip_grid(4), (2, 3));
        assert_eq!(strip_grid(6), (2, 3));
    }
}
