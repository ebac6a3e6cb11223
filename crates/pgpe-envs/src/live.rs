//! # Frames of a running environment
//!
//! [`Live`] is one of this crate's environments that also draws its current state as an
//! RGB frame ([`Image`], `height × width × 3` bytes), with the drawing of one frame of
//! the episode pictures ([`crate::render`]); the Python module's `render()` with
//! `render_mode="rgb_array"` returns it.
//!
//! | kind | frame (width × height) | what it shows |
//! |---|---|---|
//! | `flexcube` | 480 × 270 ([`CUBE_SIZE`]) | the cube, its springs and floor contacts, the trace of its centre of gravity |
//! | `ship` | 640 × 320 ([`SHIP_SIZE`]) | the track on the sea with the ship, the heading over time with the ±5° band |
//! | `biped` | 420 × 420 | the robot, feet pressing on the floor, thrown balls |
//! | `grasp` | 420 × 420 | the arm, the table, the object (green while held), a close-up inset |
//!
//! `cartpole` and `rastrigin` have no picture ([`frame_size`] is `None`).
//!
//! The ship's and the cube's pictures show the episode so far (the track, the heading
//! curve, the trace), so a frame depends on the states since the last reset: the same
//! seed and actions give the same frames. Their scales grow with the states visited, as
//! the recorded pictures' scales cover the whole episode. The cube's camera looks across
//! the direction from the start to the current centre of gravity once the cube is one
//! edge length ([`EDGE`]) away from its start, across +x before.
//!
//! Stepping is the wrapped environment's own: observations and rewards are bit for bit
//! those of the environment [`EnvConfig`] makes; [`Live`] only reads the state after
//! each reset and step.

use pgpe::env::{BoxSpace, Env, Metric, Transition};

use crate::config::EnvConfig;
use crate::flexcube::{EDGE, FlexCube};
use crate::picture::Image;
use crate::render::{CUBE_SIZE, SHIP_SIZE, Trace, cube_state, ship_state, walking_direction};
#[cfg(feature = "rigid")]
use crate::render_rigid::{SIZE as RIGID_SIZE, biped_frame, grasp_frame, picture};
#[cfg(feature = "rigid")]
use crate::rigid::{arm::Grasp, biped::Biped};
use crate::ship::Ship;

/// The frame size (width, height) in pixels of the environment `config` makes, or
/// `None` if it has no picture (`cartpole`, `rastrigin`).
pub fn frame_size(config: &EnvConfig) -> Option<(u32, u32)> {
    match config {
        EnvConfig::Flexcube(_) => Some(CUBE_SIZE),
        EnvConfig::Ship(_) => Some(SHIP_SIZE),
        #[cfg(feature = "rigid")]
        EnvConfig::Biped(_) | EnvConfig::Grasp(_) => Some(RIGID_SIZE),
        EnvConfig::Cartpole(_) | EnvConfig::Rastrigin(_) => None,
    }
}

/// An environment that draws its current state ([`Live::frame`]).
pub struct Live {
    task: Task,
    /// Steps since the last reset (the clock of the robots' captions).
    steps: u32,
}

/// The environment and what its picture needs of the episode so far.
enum Task {
    /// The cube and its [`Trace::Cube`].
    Cube(Box<FlexCube>, Trace),
    /// The ship and its [`Trace::Ship`].
    Ship(Box<Ship>, Trace),
    #[cfg(feature = "rigid")]
    Biped(Box<Biped>),
    #[cfg(feature = "rigid")]
    Grasp(Box<Grasp>),
}

impl Live {
    /// The environment of `config` in its initial state (which [`Live::frame`] draws
    /// until the first reset). Errors: [`pgpe::Error::InvalidConfig`] naming the field
    /// of an invalid configuration, or `env.kind` for a task without a picture.
    pub fn new(config: &EnvConfig) -> pgpe::Result<Live> {
        let task = match config {
            EnvConfig::Flexcube(c) => {
                let env = Box::new(FlexCube::new(c.clone())?);
                let trace = Trace::Cube {
                    pos: vec![cube_state(&env)],
                    dir: [1.0, 0.0],
                };
                Task::Cube(env, trace)
            }
            EnvConfig::Ship(c) => {
                let env = Box::new(Ship::new(c.clone())?);
                let trace = Trace::Ship {
                    states: vec![ship_state(&env)],
                };
                Task::Ship(env, trace)
            }
            #[cfg(feature = "rigid")]
            EnvConfig::Biped(c) => Task::Biped(Box::new(Biped::new(c.clone())?)),
            #[cfg(feature = "rigid")]
            EnvConfig::Grasp(c) => Task::Grasp(Box::new(Grasp::new(c.clone())?)),
            EnvConfig::Cartpole(_) | EnvConfig::Rastrigin(_) => {
                return Err(pgpe::Error::invalid(
                    "env.kind",
                    "frames are drawn for `flexcube`, `ship`, `biped` and `grasp`",
                ));
            }
        };
        Ok(Live { task, steps: 0 })
    }

    /// The current state drawn as one frame of [`frame_size`] pixels. Errors:
    /// [`pgpe::Error::Plot`] with the drawing's message (the embedded font could not be
    /// loaded).
    pub fn frame(&self) -> pgpe::Result<Image> {
        let drawn = match &self.task {
            Task::Cube(_, trace) | Task::Ship(_, trace) => trace.last_frame(),
            #[cfg(feature = "rigid")]
            Task::Biped(env) => picture("biped", &biped_frame(env, self.seconds(env.config().dt))),
            #[cfg(feature = "rigid")]
            Task::Grasp(env) => picture("grasp", &grasp_frame(env, self.seconds(env.config().dt))),
        };
        drawn.map_err(|message| pgpe::Error::Plot {
            path: "frame".into(),
            message,
        })
    }

    #[cfg(feature = "rigid")]
    fn seconds(&self, dt: f64) -> f64 {
        f64::from(self.steps) * dt
    }

    fn env(&self) -> &dyn Env {
        match &self.task {
            Task::Cube(env, _) => env.as_ref(),
            Task::Ship(env, _) => env.as_ref(),
            #[cfg(feature = "rigid")]
            Task::Biped(env) => env.as_ref(),
            #[cfg(feature = "rigid")]
            Task::Grasp(env) => env.as_ref(),
        }
    }

    fn env_mut(&mut self) -> &mut dyn Env {
        match &mut self.task {
            Task::Cube(env, _) => env.as_mut(),
            Task::Ship(env, _) => env.as_mut(),
            #[cfg(feature = "rigid")]
            Task::Biped(env) => env.as_mut(),
            #[cfg(feature = "rigid")]
            Task::Grasp(env) => env.as_mut(),
        }
    }

    /// Appends the current state to the trace (after clearing it on a reset).
    fn record(&mut self, reset: bool) {
        match &mut self.task {
            Task::Cube(env, Trace::Cube { pos, dir }) => {
                if reset {
                    pos.clear();
                }
                pos.push(cube_state(env));
                *dir = walking_direction(pos, EDGE);
            }
            Task::Ship(env, Trace::Ship { states }) => {
                if reset {
                    states.clear();
                }
                states.push(ship_state(env));
            }
            _ => {}
        }
    }
}

impl Env for Live {
    fn observation_space(&self) -> &BoxSpace {
        self.env().observation_space()
    }

    fn action_space(&self) -> &BoxSpace {
        self.env().action_space()
    }

    fn reset(&mut self, seed: Option<u64>, obs: &mut [f64]) {
        self.env_mut().reset(seed, obs);
        self.steps = 0;
        self.record(true);
    }

    fn step(&mut self, action: &[f64], obs: &mut [f64]) -> Transition {
        let t = self.env_mut().step(action, obs);
        self.steps += 1;
        self.record(false);
        t
    }

    fn max_steps(&self) -> u32 {
        self.env().max_steps()
    }

    fn max_return(&self) -> Option<f64> {
        self.env().max_return()
    }

    fn episode_metrics(&self) -> Vec<Metric> {
        self.env().episode_metrics()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::all_defaults;
    use pgpe::env::MakeEnv;

    /// Plays `steps` steps with a fixed action pattern from `reset(seed)`.
    fn play(live: &mut Live, seed: u64, steps: usize) -> Vec<f64> {
        let mut obs = vec![0.0; live.observation_space().dim()];
        live.reset(Some(seed), &mut obs);
        let dim = live.action_space().dim();
        for k in 0..steps {
            let a: Vec<f64> = (0..dim)
                .map(|j| ((k * 7 + j * 3) % 5) as f64 / 2.0 - 1.0)
                .collect();
            if live.step(&a, &mut obs).done() {
                break;
            }
        }
        obs
    }

    #[test]
    fn frames_have_the_size_are_not_blank_and_follow_the_state() {
        for config in all_defaults() {
            let Some((w, h)) = frame_size(&config) else {
                assert!(Live::new(&config).is_err(), "{config:?}");
                continue;
            };
            let mut live = Live::new(&config).unwrap();
            let first = live.frame().unwrap();
            assert_eq!((first.width, first.height), (w, h));
            assert_eq!(first.rgb.len(), 3 * (w * h) as usize);
            let distinct = |img: &Image| {
                let mut c: Vec<&[u8]> = img.rgb.chunks(3).collect();
                c.sort();
                c.dedup();
                c.len()
            };
            assert!(distinct(&first) > 3, "{config:?}: a blank frame");
            play(&mut live, 3, 0);
            let start = live.frame().unwrap();
            play(&mut live, 3, 40);
            let later = live.frame().unwrap();
            assert_ne!(start, later, "{config:?}: the frame ignores the state");
            play(&mut live, 3, 40);
            assert_eq!(live.frame().unwrap(), later, "{config:?}: not repeatable");
        }
    }

    #[test]
    fn stepping_is_the_wrapped_environments() {
        for config in all_defaults() {
            if frame_size(&config).is_none() {
                continue;
            }
            let mut live = Live::new(&config).unwrap();
            let mut plain = config.make().unwrap();
            let mut o1 = vec![0.0; plain.observation_space().dim()];
            let mut o2 = o1.clone();
            live.reset(Some(9), &mut o1);
            plain.reset(Some(9), &mut o2);
            let a = vec![0.3; plain.action_space().dim()];
            for _ in 0..20 {
                let (t1, t2) = (live.step(&a, &mut o1), plain.step(&a, &mut o2));
                assert_eq!(t1.reward.to_bits(), t2.reward.to_bits());
                assert_eq!(o1, o2);
            }
        }
    }
}
