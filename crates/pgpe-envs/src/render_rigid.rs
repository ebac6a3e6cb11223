//! # Pictures of the rigid-body robots
//!
//! What the paper's Figures 6 and 10 show: the biped (`biped.gif`, `biped_strip.png`)
//! or the grasping arm (`grasp.gif`, `grasp_strip.png`) replayed with a saved
//! controller, drawn in an oblique (cabinet) projection: every capsule as a thick line
//! between its end centres, every box by its edges, balls as discs. Biped: robot blue,
//! feet green while they press on the floor, thrown balls red; the clock and head
//! height are printed. Grasp: arm blue, table brown, the object red, green while
//! held; the clock and the object's lift are printed, and an inset in the top right
//! corner shows the hand and the object close up (as the paper's Figure 10 does). Frame selection, the strip layout
//! and the replay are those of [`crate::render`].

use std::path::Path;

use pgpe::output::write_atomic_with;
use plotters::coord::Shift;
use plotters::prelude::*;

use crate::config::EnvConfig;
use crate::picture::{
    FONT, Image, RenderOptions, Rendered, SavedController, paint, pick, play, strip_grid,
};
use crate::rigid::arm::Grasp;
use crate::rigid::biped::{Biped, FLOOR_Y};
use crate::rigid::{Part, Scene, Shape};

/// Frame size (width, height) in pixels.
pub(crate) const SIZE: (u32, u32) = (420, 420);

/// One drawn solid: its colour class and outline segments (3D) with stroke widths.
#[derive(Clone, Copy)]
enum Ink {
    Robot,
    Contact,
    Thing,
    Held,
    Table,
}

impl Ink {
    fn colour(self) -> RGBColor {
        match self {
            Ink::Robot => RGBColor(31, 119, 180),
            Ink::Contact => RGBColor(44, 160, 44),
            Ink::Thing => RGBColor(214, 39, 40),
            Ink::Held => RGBColor(44, 160, 44),
            Ink::Table => RGBColor(140, 100, 60),
        }
    }
}

/// One state of an episode: solids as (ink, part, centre, quaternion), a caption and the
/// point a close-up inset is centred on (grasp: the object), if any.
pub(crate) struct Frame {
    solids: Vec<(Ink, Part, [f64; 3], [f64; 4])>,
    caption: String,
    focus: Option<[f64; 3]>,
}

fn rotate(q: [f64; 4], v: [f64; 3]) -> [f64; 3] {
    let [x, y, z, w] = q;
    let u = [x, y, z];
    let cross = |a: [f64; 3], b: [f64; 3]| {
        [
            a[1] * b[2] - a[2] * b[1],
            a[2] * b[0] - a[0] * b[2],
            a[0] * b[1] - a[1] * b[0],
        ]
    };
    let t = cross(u, v).map(|c| 2.0 * c);
    let c = cross(u, t);
    std::array::from_fn(|k| v[k] + w * t[k] + c[k])
}

/// The parts of every body that `ink` gives a colour (`None`: not drawn).
fn solids(
    scene: &Scene,
    ink: impl Fn(usize) -> Option<Ink>,
) -> Vec<(Ink, Part, [f64; 3], [f64; 4])> {
    (0..scene.num_bodies())
        .filter_map(|b| ink(b).map(|i| (b, i)))
        .flat_map(|(b, i)| {
            scene
                .parts(b)
                .into_iter()
                .map(move |(p, c, q)| (i, p, c, q))
        })
        .collect()
}

/// One state of the biped, `t` seconds into the episode.
pub(crate) fn biped_frame(e: &Biped, t: f64) -> Frame {
    let s = e.scene();
    Frame {
        // The floor is a line; parked balls (far away) are not drawn.
        solids: solids(s, |b| match b {
            0 => None,
            b if b >= s.num_bodies() - 3 => (s.position(b)[0].abs() < 50.0).then_some(Ink::Thing),
            b if s.contact_force(b) > 0.0 && s.position(b)[1] < FLOOR_Y + 1.0 => Some(Ink::Contact),
            _ => Some(Ink::Robot),
        }),
        caption: format!(
            "t = {t:.2} s   head {:.1}   balls {}",
            e.head_height(),
            e.throws()
        ),
        focus: None,
    }
}

/// One state of the grasping arm, `t` seconds into the episode.
pub(crate) fn grasp_frame(e: &Grasp, t: f64) -> Frame {
    let s = e.scene();
    let object = e.object();
    let held = e.holding();
    Frame {
        solids: solids(s, |b| {
            Some(match b {
                0 | 1 => Ink::Table,
                b if b == object && held => Ink::Held,
                b if b == object => Ink::Thing,
                _ => Ink::Robot,
            })
        }),
        caption: format!("t = {t:.2} s   lift {:+.2}", e.lift()),
        focus: Some(s.position(object)),
    }
}

/// `frame` drawn as one picture of [`SIZE`] with the camera of `kind` (`biped` or
/// `grasp`), as the GIF draws it.
pub(crate) fn picture(kind: &str, frame: &Frame) -> Result<Image, String> {
    paint(SIZE, |area| {
        draw(area, &View::of(kind), frame).map_err(|e| e.to_string())
    })
}

fn record(
    saved: &SavedController,
    seed: u64,
) -> pgpe::Result<(&'static str, Vec<Frame>, f64, u32)> {
    let mut frames = Vec::new();
    match &saved.env {
        EnvConfig::Biped(c) => {
            let (mut env, dt) = (Biped::new(c.clone())?, c.dt);
            let (ret, steps) = play(&mut env, saved, seed, |e| {
                frames.push(biped_frame(e, frames.len() as f64 * dt));
            });
            Ok(("biped", frames, ret, steps))
        }
        EnvConfig::Grasp(c) => {
            let (mut env, dt) = (Grasp::new(c.clone())?, c.dt);
            let (ret, steps) = play(&mut env, saved, seed, |e| {
                frames.push(grasp_frame(e, frames.len() as f64 * dt));
            });
            Ok(("grasp", frames, ret, steps))
        }
        _ => Err(pgpe::Error::invalid("env.kind", "not a rigid-body task")),
    }
}

/// Replays `saved` (a `biped` or `grasp` controller) and writes `<kind>.gif` and
/// `<kind>_strip.png` into `dir`, as [`crate::render::render`] does for the other tasks.
pub(crate) fn render(
    saved: &SavedController,
    seed: u64,
    dir: &Path,
    options: &RenderOptions,
) -> pgpe::Result<Rendered> {
    let (kind, frames, episode_return, steps) = record(saved, seed)?;
    std::fs::create_dir_all(dir).map_err(|e| pgpe::Error::io(dir, e))?;
    let gif = dir.join(format!("{kind}.gif"));
    let strip = dir.join(format!("{kind}_strip.png"));
    let err = |path: &Path, message: String| pgpe::Error::Plot {
        path: path.to_path_buf(),
        message,
    };
    pgpe::output::ensure_font().map_err(|m| err(&gif, m))?;
    let view = View::of(kind);
    let picked = pick(frames.len(), options.frames);
    write_atomic_with(&gif, |tmp| {
        let root = BitMapBackend::gif(tmp, SIZE, options.delay_ms)
            .map_err(|e| err(&gif, e.to_string()))?
            .into_drawing_area();
        for &k in &picked {
            draw(&root, &view, &frames[k]).map_err(|e| err(&gif, e.to_string()))?;
            root.present().map_err(|e| err(&gif, e.to_string()))?;
        }
        Ok(())
    })?;
    let panels = pick(frames.len(), options.strip);
    {
        let (rows, cols) = strip_grid(panels.len());
        let pixels = (SIZE.0 * cols as u32, SIZE.1 * rows as u32);
        write_atomic_with(&strip, |tmp| {
            let root = BitMapBackend::new(tmp, pixels).into_drawing_area();
            root.fill(&WHITE).map_err(|e| err(&strip, e.to_string()))?;
            for (area, &k) in root.split_evenly((rows, cols)).iter().zip(&panels) {
                draw(area, &view, &frames[k]).map_err(|e| err(&strip, e.to_string()))?;
            }
            root.present().map_err(|e| err(&strip, e.to_string()))?;
            Ok(())
        })?;
    }
    Ok(Rendered {
        gif,
        strip,
        frames: picked.len(),
        panels: panels.len(),
        frame_size: SIZE,
        episode_return,
        steps,
    })
}

/// The camera: a world point at the picture's centre, pixels per unit, and the
/// cabinet projection of the depth axis (z towards the viewer, drawn down-left).
struct View {
    centre: [f64; 3],
    scale: f64,
    /// Screen offset of one unit of +z (x, y in pixels per pixel of scale).
    depth: [f64; 2],
    /// Height of a floor drawn as a band, if any.
    floor: Option<f64>,
}

impl View {
    /// The camera of `kind`: `biped`, else the grasping arm's.
    fn of(kind: &str) -> Self {
        if kind == "biped" {
            View::biped()
        } else {
            View::grasp()
        }
    }

    fn biped() -> Self {
        View {
            centre: [0.0, -4.0, 0.0],
            scale: 14.0,
            depth: [-0.35, 0.2],
            floor: Some(FLOOR_Y),
        }
    }

    fn grasp() -> Self {
        View {
            centre: [-6.0, 1.0, -7.0],
            scale: 17.0,
            depth: [0.55, 0.3],
            floor: None,
        }
    }

    /// The close-up of the grasp inset: [`INSET`] pixels, centred on `focus`.
    fn closeup(focus: [f64; 3]) -> Self {
        View {
            centre: focus,
            scale: 50.0,
            ..View::grasp()
        }
    }

    /// Where the world point `p` lands in a picture of `size` pixels.
    fn screen(&self, p: [f64; 3], size: (u32, u32)) -> (i32, i32) {
        let d = [
            p[0] - self.centre[0],
            p[1] - self.centre[1],
            p[2] - self.centre[2],
        ];
        let x = f64::from(size.0) / 2.0 + self.scale * (d[0] + self.depth[0] * d[2]);
        let y = f64::from(size.1) / 2.0 - self.scale * (d[1] - self.depth[1] * d[2]);
        (x.round() as i32, y.round() as i32)
    }
}

type DrawResult =
    Result<(), DrawingAreaErrorKind<<BitMapBackend<'static> as DrawingBackend>::ErrorType>>;

/// Side of the square close-up inset in the grasp pictures' top right corner, in pixels.
const INSET: u32 = 170;

fn draw(area: &DrawingArea<BitMapBackend<'_>, Shift>, view: &View, frame: &Frame) -> DrawResult {
    draw_solids(area, view, frame)?;
    if let Some(focus) = frame.focus {
        let (w, _) = area.dim_in_pixel();
        let inset = area.clone().shrink((w - INSET - 4, 4), (INSET, INSET));
        draw_solids(&inset, &View::closeup(focus), frame)?;
        inset.draw(&Rectangle::new(
            [(0, 0), (INSET as i32 - 1, INSET as i32 - 1)],
            BLACK.stroke_width(1),
        ))?;
    }
    area.draw(&Text::new(
        frame.caption.clone(),
        (8, 6),
        (FONT, 15).into_font().color(&BLACK),
    ))?;
    Ok(())
}

/// Draws the line from `a` to `b`, `width` pixels wide, clipped so that the stroke stays
/// inside `area` (plotters does not clip wide strokes to a sub-area, which the close-up
/// inset needs).
fn segment(
    area: &DrawingArea<BitMapBackend<'_>, Shift>,
    a: (i32, i32),
    b: (i32, i32),
    colour: RGBColor,
    width: u32,
) -> DrawResult {
    let (w, h) = area.dim_in_pixel();
    let m = f64::from(width) / 2.0;
    let point = |p: (i32, i32)| [f64::from(p.0), f64::from(p.1)];
    let Some((p, q)) = clip(
        point(a),
        point(b),
        [m, m],
        [f64::from(w) - m, f64::from(h) - m],
    ) else {
        return Ok(());
    };
    let pixel = |p: [f64; 2]| (p[0].round() as i32, p[1].round() as i32);
    area.draw(&PathElement::new(
        vec![pixel(p), pixel(q)],
        colour.stroke_width(width),
    ))
}

/// The part of the segment from `p` to `q` inside the box [`lo`, `hi`], if any
/// (Liang–Barsky: each side is a bound den·t ≤ num on p + t·(q − p), t ∈ [0, 1]).
fn clip(p: [f64; 2], q: [f64; 2], lo: [f64; 2], hi: [f64; 2]) -> Option<([f64; 2], [f64; 2])> {
    let (mut t0, mut t1) = (0.0f64, 1.0f64);
    for k in 0..2 {
        let d = q[k] - p[k];
        for (num, den) in [(p[k] - lo[k], -d), (hi[k] - p[k], d)] {
            if den == 0.0 {
                if num < 0.0 {
                    return None;
                }
            } else if den < 0.0 {
                t0 = t0.max(num / den);
            } else {
                t1 = t1.min(num / den);
            }
        }
    }
    let at = |t: f64| [p[0] + t * (q[0] - p[0]), p[1] + t * (q[1] - p[1])];
    (t0 <= t1).then(|| (at(t0), at(t1)))
}

/// Fills `area` white and draws the floor and the solids of `frame` as `view` sees them.
fn draw_solids(
    area: &DrawingArea<BitMapBackend<'_>, Shift>,
    view: &View,
    frame: &Frame,
) -> DrawResult {
    area.fill(&WHITE)?;
    let size = area.dim_in_pixel();
    if let Some(y) = view.floor {
        let (_, top) = view.screen([0.0, y, -12.0], size);
        area.draw(&Rectangle::new(
            [(0, top), (size.0 as i32, size.1 as i32)],
            RGBColor(236, 236, 228).filled(),
        ))?;
    }
    for &(ink, part, c, q) in &frame.solids {
        let colour = ink.colour();
        let at = |v: [f64; 3]| {
            let r = rotate(q, v);
            view.screen([c[0] + r[0], c[1] + r[1], c[2] + r[2]], size)
        };
        match part.shape {
            Shape::Cuboid(h) => {
                let corner = |i: usize| {
                    at([
                        if i & 1 == 0 { -h[0] } else { h[0] },
                        if i & 2 == 0 { -h[1] } else { h[1] },
                        if i & 4 == 0 { -h[2] } else { h[2] },
                    ])
                };
                for i in 0..8 {
                    for bit in [1, 2, 4] {
                        if i & bit == 0 {
                            segment(area, corner(i), corner(i | bit), colour, 2)?;
                        }
                    }
                }
            }
            Shape::CapsuleY(h, r) | Shape::CapsuleX(h, r) | Shape::CylinderY(h, r) => {
                let e = if matches!(part.shape, Shape::CapsuleX(..)) {
                    [h, 0.0, 0.0]
                } else {
                    [0.0, h, 0.0]
                };
                let width = ((2.0 * r * view.scale).round() as u32).max(2);
                segment(area, at(e), at(e.map(|v| -v)), colour, width)?;
            }
            Shape::Ball(r) => {
                let radius = ((r * view.scale).round() as i32).max(2);
                area.draw(&Circle::new(at([0.0; 3]), radius, colour.filled()))?;
            }
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::clip;

    #[test]
    fn segments_are_clipped_to_the_box_by_hand() {
        let (lo, hi) = ([0.0, 0.0], [10.0, 10.0]);
        // inside: unchanged
        assert_eq!(
            clip([1.0, 2.0], [3.0, 4.0], lo, hi),
            Some(([1.0, 2.0], [3.0, 4.0]))
        );
        // crossing the right side at x = 10, y = 5
        assert_eq!(
            clip([5.0, 5.0], [15.0, 5.0], lo, hi),
            Some(([5.0, 5.0], [10.0, 5.0]))
        );
        // through both corners' sides: from (−5, 5) to (5, −5) leaves (0, 0) only
        assert_eq!(
            clip([-5.0, 5.0], [5.0, -5.0], lo, hi),
            Some(([0.0, 0.0], [0.0, 0.0]))
        );
        // diagonal across the whole box, ends outside
        assert_eq!(
            clip([-2.0, -2.0], [12.0, 12.0], lo, hi),
            Some(([0.0, 0.0], [10.0, 10.0]))
        );
        // outside: parallel to a side, and missing a corner
        assert_eq!(clip([-1.0, 0.0], [-1.0, 10.0], lo, hi), None);
        assert_eq!(clip([9.0, 12.0], [12.0, 9.0], lo, hi), None);
    }
}
