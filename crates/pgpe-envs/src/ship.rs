//! # Ship steering
//!
//! An ocean-going ship with large inertia in forward motion and rotation, pushed about by
//! wave noise, must hold its course (north) at the highest speed it can: paper Section
//! 3.4, Figure 8 and Table 1 \[1\], as the authors ran it in PyBrain's `ShipSteeringEnvironment`
//! and `GoNorthwardTask` \[2\] (reference spec §3.3). The controller is linear 3 → 2 (with
//! bias and tanh outputs, as PyBrain's `buildNetwork(3, 2, outclass=TanhLayer)`: P = 8).
//!
//! ## State, observation, action
//!
//! State (h, ḣ, v): heading h in degrees (north = 0, wrapped to [−180, 180]), heading
//! rate ḣ (degrees per step), speed v. The observation is PyBrain's sensor scaling of
//! the limits (−180, 180), (−180, 180), (−10, 40):
//!
//! ```text
//! obs = (h/180, ḣ/180, (v − 15)/25)      ∈ [−1, 1]³
//! ```
//!
//! The action y ∈ [−1, 1]² (clipped to it; the tanh outputs of the controller) is
//! mapped to the actuator limits (−1, 2) and (−90, 90) as PyBrain's `denormalize`:
//! thrust = 1.5 y₀ + 0.5, rudder = 90 y₁ (degrees).
//!
//! ## Dynamics (one step of [`DT`] = 4 s)
//!
//! With three fresh standard normals n₀, n₁, n₂ from the environment's seeded generator
//! (all zero when `noise = false`), in this order:
//!
//! ```text
//! drag   = 5 h + rudder² + n₀                    (the signed heading, as PyBrain)
//! force  = 30 thrust − 2 v − 0.02 v drag + 3 n₁
//! v      ← clip(v + DT force / MASS, −10, 40)
//! torque = −v (rudder + h + ḣ + 10 n₂)          (the new v)
//! ḣ'     = clip(ḣ + torque / INERTIA, −180, 180)
//! h      ← h + (ḣ' + ḣ)/2, then h − 360 if h > 180, h + 360 if h < −180
//! ```
//!
//! | constant | value |
//! |---|---|
//! | [`DT`] | 4 s per step |
//! | [`MASS`] | 1000 |
//! | [`INERTIA`] (rotational) | 1000 |
//! | speed limits ([`SPEED_MIN`], [`SPEED_MAX`]) | −10, 40 |
//! | heading-rate limit ([`RATE_MAX`]) | ±180 |
//! | on-course band ([`ON_COURSE`]) | 5° |
//! | start heading ([`START_HEADING`]) | U(−30°, 30°), ḣ = v = 0 |
//!
//! Besides the dynamics the environment integrates the ship's position on the sea for
//! pictures ([`Ship::position`]): x += DT·v·sin h (east), y += DT·v·cos h (north), after
//! each step with the new h and v, starting at (0, 0). It does not feed back.
//!
//! ## Task
//!
//! Reward after each step, on the new state: r = v·100/(N·40) if |h| < 5°, else 0, with
//! N = `max_steps` (500, the authors' example scripts). A ship on course at the speed
//! limit for the whole episode earns 100, the known maximum return
//! ([`Env::max_return`], Table 1 version 4's r_max). No failure state: every episode is
//! truncated after N steps.
//!
//! ## References
//!
//! 1. F. Sehnke, C. Osendorfer, T. Rückstieß, A. Graves, J. Peters, J. Schmidhuber (2010).
//!    Parameter-exploring policy gradients. *Neural Networks* 23(4), 551–559, Section 3.4,
//!    Table 1, Figure 8.
//! 2. T. Schaul et al. (2010). PyBrain. *JMLR* 11, 743–746;
//!    `pybrain/rl/environments/shipsteer/shipsteer.py` and `northwardtask.py`.

use pgpe::env::{BoxSpace, Env, Transition};
use pgpe::rng::{Rng, rng_from_seed, standard_normal};
use rand::RngExt;
use serde::{Deserialize, Serialize};

/// Seconds per step.
pub const DT: f64 = 4.0;
/// The ship's mass.
pub const MASS: f64 = 1000.0;
/// The ship's rotational inertia.
pub const INERTIA: f64 = 1000.0;
/// Lowest speed (going astern).
pub const SPEED_MIN: f64 = -10.0;
/// Highest speed.
pub const SPEED_MAX: f64 = 40.0;
/// Largest heading-rate magnitude (degrees per step).
pub const RATE_MAX: f64 = 180.0;
/// Reward is earned while |h| is below this (degrees).
pub const ON_COURSE: f64 = 5.0;
/// Episodes start with h ~ U(−`START_HEADING`, `START_HEADING`) (degrees).
pub const START_HEADING: f64 = 30.0;
/// The known maximum return: on course at [`SPEED_MAX`] for the whole episode.
pub const MAX_RETURN: f64 = 100.0;

/// Configuration of the ship-steering task; `Default` is the authors' setting.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ShipConfig {
    /// Episode length N in steps of 4 s (default: 500, the authors' example scripts).
    pub max_steps: u32,
    /// The wave noise n₀, n₁, n₂; switched off, the ship is deterministic after its
    /// random start heading (default: true).
    pub noise: bool,
}

impl Default for ShipConfig {
    fn default() -> Self {
        ShipConfig {
            max_steps: 500,
            noise: true,
        }
    }
}

impl ShipConfig {
    /// Checks the configuration; the error names `env.max_steps`.
    pub fn validate(&self) -> pgpe::Result<()> {
        if self.max_steps == 0 {
            return Err(pgpe::Error::invalid("env.max_steps", "must be at least 1"));
        }
        Ok(())
    }
}

/// The ship's state (see the [module docs](self)).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct ShipState {
    /// Heading h (degrees, north = 0, in [−180, 180]).
    pub heading: f64,
    /// Heading rate ḣ (degrees per step).
    pub rate: f64,
    /// Speed v.
    pub speed: f64,
}

/// The ship-steering environment (see the [module docs](self)).
#[derive(Clone, Debug)]
pub struct Ship {
    config: ShipConfig,
    state: ShipState,
    position: [f64; 2],
    t: u32,
    rng: Rng,
    observation_space: BoxSpace,
    action_space: BoxSpace,
}

impl Ship {
    /// A new environment; fails if `config` does not [validate](ShipConfig::validate).
    pub fn new(config: ShipConfig) -> pgpe::Result<Self> {
        config.validate()?;
        Ok(Ship {
            config,
            state: ShipState::default(),
            position: [0.0; 2],
            t: 0,
            rng: rng_from_seed(0),
            observation_space: BoxSpace::uniform(3, -1.0, 1.0),
            action_space: BoxSpace::uniform(2, -1.0, 1.0),
        })
    }

    /// The configuration.
    pub fn config(&self) -> &ShipConfig {
        &self.config
    }

    /// The state (h, ḣ, v).
    pub fn state(&self) -> ShipState {
        self.state
    }

    /// Overwrites the state; the step counter and position are left alone.
    pub fn set_state(&mut self, state: ShipState) {
        self.state = state;
    }

    /// The position (x east, y north) integrated from speed and heading since the reset.
    pub fn position(&self) -> [f64; 2] {
        self.position
    }

    /// The step counter: steps since the last reset.
    pub fn steps(&self) -> u32 {
        self.t
    }

    fn observe(&self, obs: &mut [f64]) {
        obs[0] = self.state.heading / 180.0;
        obs[1] = self.state.rate / 180.0;
        obs[2] = (self.state.speed - 15.0) / 25.0;
    }
}

/// One step of the dynamics from `s` with `thrust` and `rudder` (already in their
/// ranges) and the noise draws `n` (see the [module docs](self)).
#[inline]
pub fn dynamics(s: ShipState, thrust: f64, rudder: f64, n: [f64; 3]) -> ShipState {
    let drag = 5.0 * s.heading + rudder * rudder + n[0];
    let force = 30.0 * thrust - 2.0 * s.speed - 0.02 * s.speed * drag + 3.0 * n[1];
    let speed = (s.speed + DT * force / MASS).clamp(SPEED_MIN, SPEED_MAX);
    let torque = -speed * (rudder + s.heading + s.rate + 10.0 * n[2]);
    let rate = (s.rate + torque / INERTIA).clamp(-RATE_MAX, RATE_MAX);
    let mut heading = s.heading + (rate + s.rate) / 2.0;
    if heading > 180.0 {
        heading -= 360.0;
    } else if heading < -180.0 {
        heading += 360.0;
    }
    ShipState {
        heading,
        rate,
        speed,
    }
}

impl Env for Ship {
    /// [−1, 1]³: (h/180, ḣ/180, (v − 15)/25).
    fn observation_space(&self) -> &BoxSpace {
        &self.observation_space
    }

    /// [−1, 1]²: thrust = 1.5 y₀ + 0.5, rudder = 90 y₁.
    fn action_space(&self) -> &BoxSpace {
        &self.action_space
    }

    fn reset(&mut self, seed: Option<u64>, obs: &mut [f64]) {
        if let Some(seed) = seed {
            self.rng = rng_from_seed(seed);
        }
        self.state = ShipState {
            heading: self.rng.random_range(-START_HEADING..START_HEADING),
            rate: 0.0,
            speed: 0.0,
        };
        self.position = [0.0; 2];
        self.t = 0;
        self.observe(obs);
    }

    fn step(&mut self, action: &[f64], obs: &mut [f64]) -> Transition {
        debug_assert_eq!(action.len(), 2, "the ship takes [thrust, rudder]");
        self.t += 1;
        let thrust = (1.5 * action[0].clamp(-1.0, 1.0) + 0.5).clamp(-1.0, 2.0);
        let rudder = (90.0 * action[1].clamp(-1.0, 1.0)).clamp(-90.0, 90.0);
        let n = if self.config.noise {
            let n0 = standard_normal(&mut self.rng);
            let n1 = standard_normal(&mut self.rng);
            [n0, n1, standard_normal(&mut self.rng)]
        } else {
            [0.0; 3]
        };
        self.state = dynamics(self.state, thrust, rudder, n);
        let (sin, cos) = self.state.heading.to_radians().sin_cos();
        self.position[0] += DT * self.state.speed * sin;
        self.position[1] += DT * self.state.speed * cos;
        self.observe(obs);
        let reward = if self.state.heading.abs() < ON_COURSE {
            self.state.speed * MAX_RETURN / (f64::from(self.config.max_steps) * SPEED_MAX)
        } else {
            0.0
        };
        Transition {
            reward,
            terminated: false,
            truncated: self.t >= self.config.max_steps,
        }
    }

    fn max_steps(&self) -> u32 {
        self.config.max_steps
    }

    /// 100: on course at the speed limit for the whole episode.
    fn max_return(&self) -> Option<f64> {
        Some(MAX_RETURN)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn quiet() -> Ship {
        Ship::new(ShipConfig {
            noise: false,
            ..ShipConfig::default()
        })
        .unwrap()
    }

    /// Noise off, rudder 0: the torque is −v (h + ḣ), so the heading is a damped
    /// oscillator, ḣ' = ḣ − v (h + ḣ)/1000: the rate follows the equations step by step,
    /// shrinks while h is small, and the heading and its rate die out.
    #[test]
    fn heading_rate_decays_with_zero_rudder() {
        let mut e = quiet();
        let mut obs = [0.0; 3];
        e.reset(Some(1), &mut obs);
        let start = ShipState {
            heading: 0.0,
            rate: 0.5,
            speed: 20.0,
        };
        e.set_state(start);
        // thrust 1 (y₀ = 1/3): force = 30 − 2v − 0.1 v h.
        let action = [1.0 / 3.0, 0.0];
        let mut s = start;
        for step in 0..40 {
            e.step(&action, &mut obs);
            let got = e.state();
            let speed = s.speed + DT * (30.0 - 2.0 * s.speed - 0.1 * s.speed * s.heading) / MASS;
            let rate = s.rate - speed * (s.heading + s.rate) / INERTIA;
            let heading = s.heading + (rate + s.rate) / 2.0;
            assert!((got.speed - speed).abs() < 1e-12, "step {step}: {got:?}");
            assert!((got.rate - rate).abs() < 1e-12, "step {step}: {got:?}");
            assert!(
                (got.heading - heading).abs() < 1e-12,
                "step {step}: {got:?}"
            );
            if step < 5 {
                assert!(
                    got.rate.abs() < s.rate.abs(),
                    "step {step}: |ḣ| must shrink"
                );
            }
            s = got;
        }
        // Lightly damped (v → 15: ω² ≈ 0.015, ζ ≈ 0.06): after 2000 more steps the rate
        // has fallen from 0.5 by four orders of magnitude.
        for _ in 0..2000 {
            s = dynamics(s, 1.0, 0.0, [0.0; 3]);
        }
        assert!(s.rate.abs() < 1e-4 && s.heading.abs() < 5e-3, "{s:?}");
        assert!((s.speed - 15.0).abs() < 1e-3, "{s:?}");
    }

    #[test]
    fn rewards_never_exceed_the_maximum() {
        for noise in [true, false] {
            let mut e = Ship::new(ShipConfig {
                noise,
                max_steps: 50,
            })
            .unwrap();
            assert_eq!(e.max_return(), Some(100.0));
            let mut obs = [0.0; 3];
            for seed in 0..20 {
                e.reset(Some(seed), &mut obs);
                // Start at the speed limit on course; full thrust, small rudder kicks.
                e.set_state(ShipState {
                    heading: 0.0,
                    rate: 0.0,
                    speed: SPEED_MAX,
                });
                let mut ret = 0.0;
                for k in 0..50 {
                    let rudder = if k % 7 == 0 { 0.02 } else { -obs[0] - obs[1] };
                    let t = e.step(&[1.0, rudder], &mut obs);
                    assert!(t.reward <= MAX_RETURN / 50.0, "{}", t.reward);
                    ret += t.reward;
                    assert_eq!(t.truncated, k == 49);
                    assert!(!t.terminated);
                }
                assert!(ret <= MAX_RETURN && ret > 0.0, "return {ret}");
            }
        }
    }

    #[test]
    fn reward_is_speed_on_course() {
        let mut e = quiet();
        let mut obs = [0.0; 3];
        e.reset(Some(2), &mut obs);
        e.set_state(ShipState {
            heading: 2.0,
            rate: 0.0,
            speed: 20.0,
        });
        let t = e.step(&[1.0 / 3.0, 0.0], &mut obs);
        let s = e.state();
        assert!(s.heading.abs() < ON_COURSE);
        assert_eq!(t.reward, s.speed * 100.0 / (500.0 * 40.0));
        e.set_state(ShipState {
            heading: 40.0,
            rate: 0.0,
            speed: 20.0,
        });
        assert_eq!(e.step(&[1.0, 0.0], &mut obs).reward, 0.0);
        assert_eq!(obs[0], e.state().heading / 180.0);
        assert_eq!(obs[2], (e.state().speed - 15.0) / 25.0);
    }

    #[test]
    fn reset_and_position() {
        let mut e = quiet();
        let mut obs = [0.0; 3];
        let mut seen = (0.0f64, 0.0f64);
        for seed in 0..500 {
            e.reset(Some(seed), &mut obs);
            let h = e.state().heading;
            assert!((-30.0..30.0).contains(&h));
            assert_eq!(obs, [h / 180.0, 0.0, -15.0 / 25.0]);
            seen = (seen.0.min(h), seen.1.max(h));
        }
        assert!(seen.0 < -29.0 && seen.1 > 29.0);
        e.reset(Some(3), &mut obs);
        e.set_state(ShipState {
            heading: 0.0,
            rate: 0.0,
            speed: 10.0,
        });
        e.step(&[-1.0 / 3.0, 0.0], &mut obs);
        // thrust 0: v = 10 + 4 (−20)/1000 = 9.92, straight north.
        let v = e.state().speed;
        assert!((v - 9.92).abs() < 1e-12);
        assert_eq!(e.position(), [0.0, DT * v]);
    }

    #[test]
    fn heading_wraps_and_limits_hold() {
        let s = dynamics(
            ShipState {
                heading: 179.0,
                rate: 170.0,
                speed: 40.0,
            },
            2.0,
            -90.0,
            [0.0; 3],
        );
        assert!((-180.0..=180.0).contains(&s.heading), "{s:?}");
        let s = dynamics(
            ShipState {
                heading: -170.0,
                rate: -180.0,
                speed: 40.0,
            },
            -1.0,
            90.0,
            [0.0, 0.0, 100.0],
        );
        assert!((-180.0..=180.0).contains(&s.heading), "{s:?}");
        assert!(s.rate.abs() <= RATE_MAX && (SPEED_MIN..=SPEED_MAX).contains(&s.speed));
    }

    #[test]
    fn validation_names_the_field() {
        let bad = ShipConfig {
            max_steps: 0,
            ..ShipConfig::default()
        };
        assert!(matches!(
            bad.validate(),
            Err(pgpe::Error::InvalidConfig { field, .. }) if field == "env.max_steps"
        ));
        assert!(Ship::new(bad).is_err());
        let c: ShipConfig = toml::from_str("noise = false").unwrap();
        assert!(!c.noise && c.max_steps == 500);
        assert!(toml::from_str::<ShipConfig>("nois = false").is_err());
    }
}
