//! # Extended pole balancing
//!
//! The cart-pole regulator of Riedmiller, Peters & Schaal (2007) \[1\] as the PGPE authors
//! ran it in PyBrain's `CartPoleEnvironment` + `BalanceTask` \[4, 5\]: a pole hinged on a
//! cart that moves along a bounded track must be kept upright **and** the cart brought to
//! the centre of the track (the "extended" part). Section 3.1 and Figures 1 and 14 of the
//! PGPE paper \[6\] use it with a linear controller of 4 inputs and 1 output, no bias.
//!
//! ## State, observation, action
//!
//! State s = (θ, θ̇, x, ẋ), in PyBrain's order: pole angle from upright (rad, positive
//! when the pole leans towards +x), its rate (rad/s), cart position (m), cart velocity
//! (m/s). The observation is the raw state, unscaled, as in the paper-era PyBrain code
//! (2008-04 to 2010-04); `observation = "pybrain"` scales it as PyBrain's `BalanceTask`
//! has since 2010-04, 2(s − lo)/(hi − lo) − 1 with limits (±3, ±π, ±π, ±π), i.e.
//! ≈ (θ/3, θ̇/π, x/π, ẋ/π), unclipped (PyBrain discards its clipped copy). With
//! `force_max = 50` (PyBrain's range since 2009-11) and the corrected dynamics this is the
//! authors' cart-pole as their code runs today. The single action a is clipped to [−1, 1] and scaled to the
//! force F = `force_max`·a, i.e. F = clip(`force_max`·a, ±`force_max`) N, held constant
//! over the control period.
//!
//! ## Equations of motion
//!
//! Frictionless cart-pole of Barto et al. (1983) \[2\], as corrected by Florian (2007) \[3\]
//! ([`Dynamics::Correct`]), with M = m_c + m_p:
//!
//! ```text
//! θ̈ = [ M g sinθ − cosθ (F + m_p l θ̇² sinθ) ] / [ (4/3) M l − m_p l cos²θ ]
//! ẍ = [ F + m_p l (θ̇² sinθ − θ̈ cosθ) ] / M
//! ```
//!
//! They are the Euler–Lagrange equations of
//! L = ½ M ẋ² + m_p l ẋ θ̇ cosθ + ½ (4/3) m_p l² θ̇² − m_p g l cosθ
//! (a uniform rod of half-length l, moment of inertia m_p l²/3 about its centre), so with
//! F = 0 the energy E = ½ M ẋ² + m_p l ẋ θ̇ cosθ + ½ (4/3) m_p l² θ̇² + m_p g l cosθ is
//! conserved (tested).
//!
//! [`Dynamics::Pybrain2008`] is the plant the paper's runs very probably used: PyBrain's
//! code from 2008-04 until the 2015 fix (PR #148) had θ² (the angle) instead of θ̇² in
//! the θ̈ numerator, ẋ² instead of θ̇² in ẍ, and `4 / 3`, which Python 2 evaluates to 1:
//!
//! ```text
//! θ̈ = [ M g sinθ − cosθ (F + m_p l θ² sinθ) ] / [ M l − m_p l cos²θ ]
//! ẍ = [ F + m_p l (ẋ² sinθ − θ̈ cosθ) ] / M
//! ```
//!
//! Integration: one classical fourth-order Runge–Kutta step of [`DT`] = 0.02 s per action
//! (50 Hz), as PyBrain; `substeps` > 1 splits the control period into that many RK4
//! steps. Floating-point operations follow PyBrain's order of evaluation.
//!
//! | constant | value |
//! |---|---|
//! | g ([`GRAVITY`]) | 9.81 m/s² |
//! | m_c ([`CART_MASS`]) | 1.0 kg |
//! | m_p ([`POLE_MASS`]) | 0.1 kg |
//! | l ([`HALF_LENGTH`], half the pole length) | 0.5 m |
//! | control period ([`DT`]) | 0.02 s |
//! | friction | none |
//!
//! ## Task
//!
//! A step counter t (t = 0 after [`reset`](Env::reset)) is incremented before each action;
//! with N = `max_steps` the reward after the action is
//!
//! * 0 if |θ| < 0.05 rad and |x| < 0.05 m (the target box),
//! * else −2·(N − t) if |θ| > 0.7 rad or |x| > 2.4 m (failure: a one-off penalty for the
//!   remaining steps; `terminated` is set),
//! * else −1.
//!
//! `truncated` is set when t reaches N without failure. Returns lie in [−2(N − 1), 0]:
//! −398 for N = 200 (failure on the first step); balancing without ever reaching the
//! target box gives −N. As in PyBrain, a failure on the very last step costs nothing
//! extra (−2·(N − N) = 0). A non-finite state (only possible with a non-finite action)
//! counts as a failure, so a diverging episode ends.
//!
//! Start states: θ ~ U(−0.2, 0.2) rad, x ~ U(−0.5, 0.5) m, θ̇ = ẋ = 0 (`random_start`),
//! otherwise PyBrain's fixed θ = −0.2, x = 0.2.
//!
//! ## References
//!
//! 1. M. Riedmiller, J. Peters, S. Schaal (2007). Evaluation of policy gradient methods
//!    and variants on the cart-pole benchmark. *IEEE ADPRL 2007*, 254–261.
//! 2. A. G. Barto, R. S. Sutton, C. W. Anderson (1983). Neuronlike adaptive elements that
//!    can solve difficult learning control problems. *IEEE Trans. SMC* 13(5), 834–846.
//! 3. R. V. Florian (2007). Correct equations for the dynamics of the cart-pole system.
//!    Technical report, Center for Cognitive and Neural Studies (Coneural), Romania.
//! 4. T. Schaul et al. (2010). PyBrain. *JMLR* 11, 743–746;
//!    `pybrain/rl/environments/cartpole/cartpole.py` and `balancetask.py`.
//! 5. PyBrain pull request #148 (2015), "Fix cart-pole equations of motion".
//! 6. F. Sehnke, C. Osendorfer, T. Rückstieß, A. Graves, J. Peters, J. Schmidhuber (2010).
//!    Parameter-exploring policy gradients. *Neural Networks* 23(4), 551–559, Section 3.1.

use pgpe::env::{BoxSpace, Env, Transition};
use pgpe::rng::{Rng, rng_from_seed};
use rand::RngExt;
use serde::{Deserialize, Serialize};

/// Gravitational acceleration g (m/s²).
pub const GRAVITY: f64 = 9.81;
/// Cart mass m_c (kg).
pub const CART_MASS: f64 = 1.0;
/// Pole mass m_p (kg).
pub const POLE_MASS: f64 = 0.1;
/// Half the pole length l (m): the distance from the hinge to the pole's centre of mass.
pub const HALF_LENGTH: f64 = 0.5;
/// Control period (s): one action every 20 ms (50 Hz).
pub const DT: f64 = 0.02;
/// The target box: reward 0 when |θ| is below this (rad) …
pub const TARGET_ANGLE: f64 = 0.05;
/// … and |x| below this (m).
pub const TARGET_POSITION: f64 = 0.05;
/// Failure when |θ| exceeds this (rad).
pub const FAIL_ANGLE: f64 = 0.7;
/// Failure when |x| exceeds this (m): the end of the track.
pub const FAIL_POSITION: f64 = 2.4;
/// Random starts draw θ from U(−`START_ANGLE`, `START_ANGLE`) (rad).
pub const START_ANGLE: f64 = 0.2;
/// Random starts draw x from U(−`START_POSITION`, `START_POSITION`) (m).
pub const START_POSITION: f64 = 0.5;
/// PyBrain's fixed start (θ, θ̇, x, ẋ) when `random_start` is off.
pub const FIXED_START: [f64; 4] = [-0.2, 0.0, 0.2, 0.0];

/// Total mass M = m_c + m_p (computed as PyBrain does, `mc + mp`).
const TOTAL_MASS: f64 = CART_MASS + POLE_MASS;

/// Which equations of motion the plant integrates.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Dynamics {
    /// The standard frictionless cart-pole (Barto et al. 1983; Florian 2007) with the 4/3
    /// factor: PyBrain after the 2015 fix.
    #[default]
    Correct,
    /// PyBrain's plant of 2008–2015, which the paper's runs very probably used: θ² instead
    /// of θ̇² in the θ̈ numerator, ẋ² instead of θ̇² in ẍ, and 4/3 evaluated as the integer
    /// division 1.
    Pybrain2008,
}

/// What the controller sees of the state.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Observation {
    /// The raw state (θ, θ̇, x, ẋ), as PyBrain's task of 2008-04 to 2010-04 (the paper's).
    #[default]
    Raw,
    /// PyBrain's sensor scaling since 2010-04: 2(s − lo)/(hi − lo) − 1 with limits
    /// [`PYBRAIN_SENSOR_LIMITS`], not clipped.
    Pybrain,
}

impl Observation {
    /// Whether this is the default (left out of written settings, so that the files of
    /// experiments that do not set it keep their bytes and older folders resume).
    fn is_raw(&self) -> bool {
        *self == Observation::Raw
    }
}

/// The sensor limits (lo, hi) of PyBrain's `BalanceTask` since 2010-04, for θ, θ̇, x, ẋ.
pub const PYBRAIN_SENSOR_LIMITS: [(f64, f64); 4] = [
    (-3.0, 3.0),
    (-std::f64::consts::PI, std::f64::consts::PI),
    (-std::f64::consts::PI, std::f64::consts::PI),
    (-std::f64::consts::PI, std::f64::consts::PI),
];

/// Writes what the controller sees of `state` into `obs` (PyBrain's order of operations
/// for the scaling).
#[inline]
fn observe(observation: Observation, state: &[f64; 4], obs: &mut [f64]) {
    match observation {
        Observation::Raw => obs.copy_from_slice(state),
        Observation::Pybrain => {
            for ((o, &s), &(lo, hi)) in obs.iter_mut().zip(state).zip(&PYBRAIN_SENSOR_LIMITS) {
                *o = 2.0 * (s - lo) / (hi - lo) - 1.0;
            }
        }
    }
}

/// Configuration of the extended pole-balancing task; `Default` is the paper-era PyBrain
/// setting (±10 N, 200 steps, random start) with the corrected plant.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct CartPoleConfig {
    /// Largest force magnitude (N); the action a gives F = clip(`force_max`·a,
    /// ±`force_max`). PyBrain used 10 N until 2009-10, 50 N afterwards (default: 10.0).
    pub force_max: f64,
    /// Episode length N in control steps; 200 steps = 4 s in all of the authors'
    /// cart-pole scripts (default: 200).
    pub max_steps: u32,
    /// Equations of motion (default: `correct`).
    pub dynamics: Dynamics,
    /// Random start θ ~ U(−0.2, 0.2), x ~ U(−0.5, 0.5), velocities 0; if false, PyBrain's
    /// fixed start θ = −0.2, x = 0.2 (default: true).
    pub random_start: bool,
    /// RK4 steps per 20 ms control period; 1 is PyBrain's single step of 0.02 s, more
    /// integrate more finely (default: 1).
    pub substeps: u32,
    /// The raw state, or PyBrain's scaled sensors of 2010-04 on (default: `raw`, not
    /// written).
    #[serde(skip_serializing_if = "Observation::is_raw")]
    pub observation: Observation,
}

impl Default for CartPoleConfig {
    fn default() -> Self {
        CartPoleConfig {
            force_max: 10.0,
            max_steps: 200,
            dynamics: Dynamics::Correct,
            random_start: true,
            substeps: 1,
            observation: Observation::Raw,
        }
    }
}

impl CartPoleConfig {
    /// Checks the configuration; errors name the field as `env.force_max`, `env.max_steps`
    /// or `env.substeps`.
    pub fn validate(&self) -> pgpe::Result<()> {
        pgpe::error::check_positive("env.force_max", self.force_max)?;
        if self.max_steps == 0 {
            return Err(pgpe::Error::invalid("env.max_steps", "must be at least 1"));
        }
        if self.substeps == 0 {
            return Err(pgpe::Error::invalid("env.substeps", "must be at least 1"));
        }
        Ok(())
    }
}

/// Time derivatives (θ̇, θ̈, ẋ, ẍ) of the state (θ, θ̇, x, ẋ) under the force `force` (N),
/// for the chosen equations of motion (see the [module docs](self)).
#[inline]
pub fn derivatives(dynamics: Dynamics, state: [f64; 4], force: f64) -> [f64; 4] {
    let [theta, theta_dot, _, x_dot] = state;
    let (sin, cos) = theta.sin_cos();
    // The squared terms of the two numerators and the inertia factor of the denominator.
    let (sq_theta_eq, sq_x_eq, inertia) = match dynamics {
        Dynamics::Correct => (theta_dot * theta_dot, theta_dot * theta_dot, 4.0 / 3.0),
        Dynamics::Pybrain2008 => (theta * theta, x_dot * x_dot, 1.0),
    };
    let theta_acc = (GRAVITY * sin * TOTAL_MASS
        - (force + POLE_MASS * HALF_LENGTH * sq_theta_eq * sin) * cos)
        / (inertia * HALF_LENGTH * TOTAL_MASS - POLE_MASS * HALF_LENGTH * (cos * cos));
    let x_acc = (force - POLE_MASS * HALF_LENGTH * (theta_acc * cos - sq_x_eq * sin)) / TOTAL_MASS;
    [theta_dot, theta_acc, x_dot, x_acc]
}

/// `y + c·k`, element-wise.
#[inline]
fn axpy(y: [f64; 4], c: f64, k: [f64; 4]) -> [f64; 4] {
    [
        y[0] + c * k[0],
        y[1] + c * k[1],
        y[2] + c * k[2],
        y[3] + c * k[3],
    ]
}

/// One classical RK4 step of length `h` with the force held constant (the operation
/// order of matplotlib's `rk4`, which PyBrain called).
#[inline]
fn rk4(dynamics: Dynamics, y: [f64; 4], force: f64, h: f64) -> [f64; 4] {
    let h2 = h / 2.0;
    let k1 = derivatives(dynamics, y, force);
    let k2 = derivatives(dynamics, axpy(y, h2, k1), force);
    let k3 = derivatives(dynamics, axpy(y, h2, k2), force);
    let k4 = derivatives(dynamics, axpy(y, h, k3), force);
    let c = h / 6.0;
    let mut out = y;
    for i in 0..4 {
        out[i] += c * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
    }
    out
}

/// The reward after step `t` of `max_steps` in state (θ, x), and whether the task failed.
#[inline]
fn reward(theta: f64, x: f64, t: u32, max_steps: u32) -> (f64, bool) {
    if theta.abs() < TARGET_ANGLE && x.abs() < TARGET_POSITION {
        (0.0, false)
    } else if !(theta.abs() <= FAIL_ANGLE && x.abs() <= FAIL_POSITION) {
        // Written as "not inside" so that a NaN state counts as a failure.
        (-2.0 * (f64::from(max_steps) - f64::from(t)), true)
    } else {
        (-1.0, false)
    }
}

/// The extended pole-balancing environment (see the [module docs](self)).
///
/// A new environment's generator is seeded with 0 and its state is upright and centred;
/// call [`Env::reset`] before the first step, as in Gymnasium.
#[derive(Clone, Debug)]
pub struct CartPole {
    config: CartPoleConfig,
    /// RK4 step length `DT / substeps`.
    h: f64,
    state: [f64; 4],
    t: u32,
    rng: Rng,
    observation_space: BoxSpace,
    action_space: BoxSpace,
}

impl CartPole {
    /// A new environment; fails if `config` does not [validate](CartPoleConfig::validate).
    pub fn new(config: CartPoleConfig) -> pgpe::Result<Self> {
        config.validate()?;
        Ok(CartPole {
            h: DT / f64::from(config.substeps),
            config,
            state: [0.0; 4],
            t: 0,
            rng: rng_from_seed(0),
            observation_space: BoxSpace::unbounded(4),
            action_space: BoxSpace::uniform(1, -1.0, 1.0),
        })
    }

    /// The configuration.
    pub fn config(&self) -> &CartPoleConfig {
        &self.config
    }

    /// The state (θ, θ̇, x, ẋ).
    pub fn state(&self) -> [f64; 4] {
        self.state
    }

    /// Overwrites the state (θ, θ̇, x, ẋ); the step counter is left alone.
    pub fn set_state(&mut self, s: [f64; 4]) {
        self.state = s;
    }

    /// The step counter t: the number of steps since the last reset.
    pub fn steps(&self) -> u32 {
        self.t
    }
}

impl Env for CartPole {
    /// The unbounded box of dimension 4: the raw state (θ, θ̇, x, ẋ) or its PyBrain scaling.
    fn observation_space(&self) -> &BoxSpace {
        &self.observation_space
    }

    /// [−1, 1]: the action is clipped to it and multiplied by `force_max`.
    fn action_space(&self) -> &BoxSpace {
        &self.action_space
    }

    fn reset(&mut self, seed: Option<u64>, obs: &mut [f64]) {
        if let Some(seed) = seed {
            self.rng = rng_from_seed(seed);
        }
        self.state = if self.config.random_start {
            let theta = self.rng.random_range(-START_ANGLE..START_ANGLE);
            let x = self.rng.random_range(-START_POSITION..START_POSITION);
            [theta, 0.0, x, 0.0]
        } else {
            FIXED_START
        };
        self.t = 0;
        observe(self.config.observation, &self.state, obs);
    }

    fn step(&mut self, action: &[f64], obs: &mut [f64]) -> Transition {
        debug_assert_eq!(action.len(), 1, "cart-pole takes one action");
        self.t += 1;
        let force = self.config.force_max * action[0].clamp(-1.0, 1.0);
        for _ in 0..self.config.substeps {
            self.state = rk4(self.config.dynamics, self.state, force, self.h);
        }
        observe(self.config.observation, &self.state, obs);
        let (reward, terminated) =
            reward(self.state[0], self.state[2], self.t, self.config.max_steps);
        Transition {
            reward,
            terminated,
            truncated: !terminated && self.t >= self.config.max_steps,
        }
    }

    fn max_steps(&self) -> u32 {
        self.config.max_steps
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn env(config: CartPoleConfig) -> CartPole {
        CartPole::new(config).unwrap()
    }

    /// Total mechanical energy of cart and pole (see the module docs).
    fn energy(s: [f64; 4]) -> f64 {
        let [theta, theta_dot, _, x_dot] = s;
        0.5 * TOTAL_MASS * x_dot * x_dot
            + POLE_MASS * HALF_LENGTH * x_dot * theta_dot * theta.cos()
            + 0.5 * (4.0 / 3.0) * POLE_MASS * HALF_LENGTH * HALF_LENGTH * theta_dot * theta_dot
            + POLE_MASS * GRAVITY * HALF_LENGTH * theta.cos()
    }

    #[test]
    fn pybrain_observations_are_scaled_by_hand() {
        // (θ, θ̇, x, ẋ) = (0.3, π/2, −π, 0): 2(0.3 + 3)/6 − 1 = 0.1, 2(π/2 + π)/2π − 1 = 0.5,
        // 2(−π + π)/2π − 1 = −1, 2π/2π − 1 = 0; not clipped beyond ±1 (θ̇ = 2π gives 2)
        let pi = std::f64::consts::PI;
        let mut obs = [0.0; 4];
        observe(Observation::Pybrain, &[0.3, pi / 2.0, -pi, 0.0], &mut obs);
        for (o, want) in obs.iter().zip([0.1, 0.5, -1.0, 0.0]) {
            assert!((o - want).abs() < 1e-15, "{obs:?}");
        }
        observe(Observation::Pybrain, &[0.0, 2.0 * pi, 0.0, 0.0], &mut obs);
        assert!((obs[1] - 2.0).abs() < 1e-15, "{obs:?}");
        // the default is not written (older settings files keep their bytes)
        let raw = serde_json::to_string(&CartPoleConfig::default()).unwrap();
        assert!(!raw.contains("observation"), "{raw}");
        // the environment's reset and step write the scaled state; the dynamics are unchanged
        let cfg = |observation| CartPoleConfig {
            observation,
            ..CartPoleConfig::default()
        };
        let (mut raw, mut scaled) = (env(cfg(Observation::Raw)), env(cfg(Observation::Pybrain)));
        let (mut a, mut b) = ([0.0; 4], [0.0; 4]);
        raw.reset(Some(5), &mut a);
        scaled.reset(Some(5), &mut b);
        for _ in 0..3 {
            let mut want = [0.0; 4];
            observe(Observation::Pybrain, &raw.state(), &mut want);
            assert_eq!(b, want);
            assert_eq!(raw.state(), scaled.state());
            raw.step(&[0.4], &mut a);
            scaled.step(&[0.4], &mut b);
        }
    }

    #[test]
    fn energy_is_conserved_without_force() {
        // A large swing: the pole falls from 0.3 rad through the horizontal and beyond.
        let start = [0.3, 1.0, 0.1, 0.5];
        let e0 = energy(start);
        let substeps = 100;
        let h = DT / f64::from(substeps);
        let mut s = start;
        let mut max_drift: f64 = 0.0;
        for _ in 0..50 * substeps {
            s = rk4(Dynamics::Correct, s, 0.0, h);
            max_drift = max_drift.max(((energy(s) - e0) / e0).abs());
        }
        assert!(s[0] > 1.5, "the pole should have fallen, θ = {}", s[0]);
        assert!(max_drift < 1e-9, "relative energy drift {max_drift:e}");
        // Momentum along the track is conserved too: p = M ẋ + m_p l θ̇ cosθ.
        let p = |s: [f64; 4]| TOTAL_MASS * s[3] + POLE_MASS * HALF_LENGTH * s[1] * s[0].cos();
        assert!((p(s) - p(start)).abs() < 1e-9);

        // The environment with fine substeps integrates the same way.
        let mut e = env(CartPoleConfig {
            substeps,
            ..CartPoleConfig::default()
        });
        e.set_state(start);
        let mut obs = [0.0; 4];
        for _ in 0..50 {
            e.step(&[0.0], &mut obs);
        }
        assert_eq!(e.state(), s);
        // One PyBrain step of 20 ms per action drifts more, but still little over 1 s.
        let mut coarse = start;
        for _ in 0..50 {
            coarse = rk4(Dynamics::Correct, coarse, 0.0, DT);
        }
        assert!(((energy(coarse) - e0) / e0).abs() < 1e-3);
    }

    #[test]
    fn small_angles_match_the_linearised_model() {
        let den = HALF_LENGTH * (4.0 / 3.0 * TOTAL_MASS - POLE_MASS);
        for eps in [1e-1, 1e-2, 1e-3] {
            for (theta, theta_dot, force) in [
                (eps, 0.0, 0.0),
                (-eps, eps, 0.5 * eps),
                (0.3 * eps, -eps, -eps),
            ] {
                let s = [theta, theta_dot, 0.7, -0.2];
                let d = derivatives(Dynamics::Correct, s, force);
                let theta_acc = (GRAVITY * TOTAL_MASS * theta - force) / den;
                let x_acc = (force - POLE_MASS * HALF_LENGTH * theta_acc) / TOTAL_MASS;
                // The neglected terms are of third order in (θ, θ̇, F).
                let tol = 20.0 * eps.powi(3);
                assert_eq!(d[0], theta_dot);
                assert_eq!(d[2], -0.2);
                assert!((d[1] - theta_acc).abs() < tol, "θ̈ at ε = {eps}");
                assert!((d[3] - x_acc).abs() < tol, "ẍ at ε = {eps}");
            }
        }
    }

    #[test]
    fn pybrain2008_plant_has_the_old_errors() {
        let s = [0.1, 0.3, 0.2, -0.5];
        let f = 2.0;
        // The listed formulas with the numbers filled in, and their values from a separate
        // calculation (Python, PyBrain's expressions).
        let (sin, cos) = (0.1f64.sin(), 0.1f64.cos());
        let old_theta_acc = (9.81 * sin * 1.1 - (2.0 + 0.1 * 0.5 * 0.01 * sin) * cos)
            / (0.5 * 1.1 - 0.1 * 0.5 * cos * cos);
        let old_x_acc = (2.0 - 0.05 * (old_theta_acc * cos - 0.25 * sin)) / 1.1;
        let new_theta_acc = (9.81 * sin * 1.1 - (2.0 + 0.05 * 0.09 * sin) * cos)
            / (4.0 / 3.0 * 0.5 * 1.1 - 0.05 * cos * cos);
        let new_x_acc = (2.0 - 0.05 * (new_theta_acc * cos - 0.09 * sin)) / 1.1;
        let old = derivatives(Dynamics::Pybrain2008, s, f);
        let new = derivatives(Dynamics::Correct, s, f);
        let close = |a: f64, b: f64| (a - b).abs() < 1e-12;
        assert!(close(old[1], old_theta_acc) && close(old[1], -1.823693575009711));
        assert!(close(old[3], old_x_acc) && close(old[3], 1.9017973207948702));
        assert!(close(new[1], new_theta_acc) && close(new[1], -1.335347541011454));
        assert!(close(new[3], new_x_acc) && close(new[3], 1.878984607859017));
        assert_eq!([old[0], old[2]], [0.3, -0.5]);
        assert_eq!([new[0], new[2]], [0.3, -0.5]);
        assert!((old[1] - new[1]).abs() > 0.1);
    }

    #[test]
    fn reward_cases() {
        let n = 200;
        let mut e = env(CartPoleConfig::default());
        let mut obs = [0.0; 4];
        e.reset(Some(1), &mut obs);
        // Upright and centred is an equilibrium inside the target box.
        e.set_state([0.0; 4]);
        let t = e.step(&[0.0], &mut obs);
        assert_eq!((t.reward, t.terminated, t.truncated), (0.0, false, false));
        // Balanced but off-centre: −1.
        e.set_state([0.0, 0.0, 0.5, 0.0]);
        let t = e.step(&[0.0], &mut obs);
        assert_eq!((t.reward, t.terminated), (-1.0, false));
        e.set_state([0.3, 0.0, 0.0, 0.0]);
        assert_eq!(e.step(&[0.0], &mut obs).reward, -1.0);
        // Failure on step 4: −2 (N − 4), terminated.
        e.set_state([1.0, 0.0, 0.0, 0.0]);
        let t = e.step(&[0.0], &mut obs);
        assert_eq!(e.steps(), 4);
        assert_eq!(
            (t.reward, t.terminated, t.truncated),
            (-2.0 * f64::from(n - 4), true, false)
        );
        e.set_state([0.0, 0.0, -2.5, 0.0]);
        let t = e.step(&[0.0], &mut obs);
        assert_eq!((t.reward, t.terminated), (-2.0 * f64::from(n - 5), true));

        assert_eq!(reward(0.049, -0.049, 7, n), (0.0, false));
        assert_eq!(reward(0.05, 0.0, 7, n), (-1.0, false));
        assert_eq!(reward(0.7, 2.4, 7, n), (-1.0, false));
        assert_eq!(reward(-0.71, 0.0, 1, n), (-398.0, true));
        assert_eq!(reward(0.0, 2.41, n, n), (0.0, true));
        assert_eq!(reward(f64::NAN, 0.0, 1, n), (-398.0, true));
    }

    #[test]
    fn stabilising_controller_is_truncated_at_max_steps() {
        // Hand-tuned from the discrete LQR gains of the linearised plant (action units,
        // F = 10 a), with more weight on centring the cart.
        let w = [4.0, 1.0, 0.5, 0.6];
        for dynamics in [Dynamics::Correct, Dynamics::Pybrain2008] {
            let mut e = env(CartPoleConfig {
                dynamics,
                ..CartPoleConfig::default()
            });
            for seed in 0..20 {
                let mut obs = [0.0; 4];
                e.reset(Some(seed), &mut obs);
                let mut ret = 0.0;
                for step in 1..=200 {
                    let a: f64 = w.iter().zip(&obs).map(|(w, o)| w * o).sum();
                    let t = e.step(&[a], &mut obs);
                    ret += t.reward;
                    assert!(!t.terminated, "{dynamics:?} seed {seed} failed at {step}");
                    assert_eq!(t.truncated, step == 200);
                }
                assert!(ret > -150.0, "{dynamics:?} seed {seed}: return {ret}");
            }
        }
    }

    #[test]
    fn worst_return_is_failing_on_the_first_step() {
        let mut e = env(CartPoleConfig::default());
        let mut obs = [0.0; 4];
        e.reset(Some(3), &mut obs);
        e.set_state([0.69, 10.0, 0.0, 0.0]);
        let t = e.step(&[1.0], &mut obs);
        assert!(t.terminated);
        assert_eq!(t.reward, -398.0);
    }

    #[test]
    fn action_is_clipped() {
        let mut a = env(CartPoleConfig::default());
        let mut b = a.clone();
        let mut obs = [0.0; 4];
        a.reset(Some(5), &mut obs);
        b.reset(Some(5), &mut obs);
        a.step(&[7.0], &mut obs);
        b.step(&[1.0], &mut obs);
        assert_eq!(a.state(), b.state());
        a.step(&[-3.0], &mut obs);
        b.step(&[-1.0], &mut obs);
        assert_eq!(a.state(), b.state());
    }

    #[test]
    fn reset_ranges_and_seeding() {
        let mut e = env(CartPoleConfig::default());
        let mut obs = [0.0; 4];
        let (mut min_theta, mut max_theta, mut min_x, mut max_x) =
            (1.0f64, -1.0f64, 1.0f64, -1.0f64);
        for seed in 0..2000 {
            e.reset(Some(seed), &mut obs);
            assert_eq!(obs, e.state());
            assert_eq!(e.steps(), 0);
            let [theta, theta_dot, x, x_dot] = obs;
            assert!((-START_ANGLE..START_ANGLE).contains(&theta));
            assert!((-START_POSITION..START_POSITION).contains(&x));
            assert_eq!((theta_dot, x_dot), (0.0, 0.0));
            min_theta = min_theta.min(theta);
            max_theta = max_theta.max(theta);
            min_x = min_x.min(x);
            max_x = max_x.max(x);
        }
        // The draws cover the ranges.
        assert!(min_theta < -0.19 && max_theta > 0.19);
        assert!(min_x < -0.49 && max_x > 0.49);

        // Same seed, same start; `None` continues the generator.
        e.reset(Some(9), &mut obs);
        let first = obs;
        e.reset(None, &mut obs);
        let second = obs;
        assert_ne!(first, second);
        e.reset(Some(9), &mut obs);
        assert_eq!(obs, first);
        e.reset(None, &mut obs);
        assert_eq!(obs, second);

        let mut fixed = env(CartPoleConfig {
            random_start: false,
            ..CartPoleConfig::default()
        });
        fixed.reset(Some(4), &mut obs);
        assert_eq!(obs, FIXED_START);
        fixed.reset(None, &mut obs);
        assert_eq!(obs, [-0.2, 0.0, 0.2, 0.0]);
    }

    /// Final state (bits), return (bits) and length of a golden episode.
    type Golden = ([u64; 4], u64, u32);

    /// A fixed action sequence from a fixed seed ends in a fixed state: guards against
    /// accidental changes of the plant, the integrator, the reward or the start-state
    /// draws. Open loop (the pole falls: the failure path) and, added to a stabilising
    /// controller, closed loop (a full episode: the target box and truncation). The
    /// values were computed once with this code (x86-64, glibc `sin`/`cos`).
    #[test]
    fn golden_trajectory() {
        // Returns: −367, −372 (failure at steps 32 and 27), −77, −87 (full episodes).
        let golden: [(Dynamics, f64, Golden); 4] = [
            (
                Dynamics::Correct,
                0.0,
                (
                    [
                        4604759634442506066,
                        4613233876265784806,
                        4584083855049457637,
                        13811398575967329156,
                    ],
                    13868535985324687360,
                    32,
                ),
            ),
            (
                Dynamics::Pybrain2008,
                0.0,
                (
                    [
                        4604850479783371186,
                        4614323710549229026,
                        4583228430804947109,
                        13814958385009756244,
                    ],
                    13868623946254909440,
                    27,
                ),
            ),
            (
                Dynamics::Correct,
                1.0,
                (
                    [
                        4561182109082215978,
                        4585246646130853908,
                        4554083116141654410,
                        13806433118368829642,
                    ],
                    13858490847093325824,
                    200,
                ),
            ),
            (
                Dynamics::Pybrain2008,
                1.0,
                (
                    [
                        4561229390391496660,
                        4586488979814384754,
                        4565168283262001829,
                        13806124115491706752,
                    ],
                    13859194534535102464,
                    200,
                ),
            ),
        ];
        let w = [4.0, 1.0, 0.5, 0.6];
        for (dynamics, feedback, expected) in golden {
            let mut e = env(CartPoleConfig {
                dynamics,
                ..CartPoleConfig::default()
            });
            let mut obs = [0.0; 4];
            e.reset(Some(2010), &mut obs);
            let mut ret = 0.0;
            for k in 0..200u32 {
                let sequence = f64::from((k * 7) % 11) / 5.0 - 1.0;
                let control: f64 = w.iter().zip(&obs).map(|(w, o)| w * o).sum();
                let a = feedback * control + (1.0 - 0.7 * feedback) * sequence;
                let t = e.step(&[a], &mut obs);
                ret += t.reward;
                if t.done() {
                    break;
                }
            }
            let got = (e.state().map(f64::to_bits), ret.to_bits(), e.steps());
            assert_eq!(
                got,
                expected,
                "{dynamics:?}, feedback {feedback}: state {:?}, return {ret}",
                e.state()
            );
        }
    }

    #[test]
    fn validation_names_the_field() {
        let ok = CartPoleConfig::default();
        assert!(ok.validate().is_ok());
        let cases = [
            (
                "env.force_max",
                CartPoleConfig {
                    force_max: 0.0,
                    ..ok.clone()
                },
            ),
            (
                "env.force_max",
                CartPoleConfig {
                    force_max: -1.0,
                    ..ok.clone()
                },
            ),
            (
                "env.force_max",
                CartPoleConfig {
                    force_max: f64::NAN,
                    ..ok.clone()
                },
            ),
            (
                "env.force_max",
                CartPoleConfig {
                    force_max: f64::INFINITY,
                    ..ok.clone()
                },
            ),
            (
                "env.max_steps",
                CartPoleConfig {
                    max_steps: 0,
                    ..ok.clone()
                },
            ),
            (
                "env.substeps",
                CartPoleConfig {
                    substeps: 0,
                    ..ok.clone()
                },
            ),
        ];
        for (field, config) in cases {
            match config.validate() {
                Err(pgpe::Error::InvalidConfig { field: f, .. }) => assert_eq!(f, field),
                other => panic!("{config:?}: expected an error for {field}, got {other:?}"),
            }
            assert!(CartPole::new(config).is_err());
        }
        for valid in [
            CartPoleConfig {
                force_max: 50.0,
                ..ok.clone()
            },
            CartPoleConfig {
                max_steps: 1,
                substeps: 1000,
                ..ok.clone()
            },
        ] {
            assert!(valid.validate().is_ok());
        }
    }

    #[test]
    fn config_toml() {
        let c: CartPoleConfig =
            toml::from_str("force_max = 50\ndynamics = \"pybrain2008\"").unwrap();
        assert_eq!(
            c,
            CartPoleConfig {
                force_max: 50.0,
                dynamics: Dynamics::Pybrain2008,
                ..CartPoleConfig::default()
            }
        );
        let err = toml::from_str::<CartPoleConfig>("foo = 1")
            .unwrap_err()
            .to_string();
        assert!(err.contains("foo"), "{err}");
        let err = toml::from_str::<CartPoleConfig>("dynamics = \"pybrain\"").unwrap_err();
        assert!(err.to_string().contains("pybrain2008"), "{err}");
    }

    #[test]
    fn traits() {
        fn send<T: Send>() {}
        fn send_sync_clone<T: Send + Sync + Clone>() {}
        send::<CartPole>();
        send_sync_clone::<CartPoleConfig>();
        send_sync_clone::<Dynamics>();
    }
}
