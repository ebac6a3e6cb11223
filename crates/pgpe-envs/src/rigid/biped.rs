//! # Biped robust standing
//!
//! The biped Johnnie must keep its head up while heavy balls are thrown at it from
//! random directions at random times: paper Section 3.3, Figures 5 and 6 \[1\]. Bodies,
//! joints, stops and torques are the authors' ODE model (`johnnie.xode`, reference spec
//! §3.4.2 \[2\]), in its scaled units (≈ 17 units tall, 1 unit ≈ 1 dm, total mass 17.62),
//! simulated on rapier3d through [`crate::rigid`].
//!
//! ## Model
//!
//! Twelve rigid bodies, the fixed joints of the file merged into one body each:
//! torso (palm box 4.12 × 3 × 2, neck capsule, head box 3 × 1.2 × 1.5), two arms,
//! hip + pelvis, and per leg a hip block, thigh, shank and foot (box 2.2 × 0.4 × 2.6).
//! The masses are the file's. The floor is at y = −12.7; the feet start 0.3 above it,
//! so every episode begins with a short drop. Eleven hinges (action and sensor order):
//!
//! | # | joint | axis | stops = target range (rad) | τ_max |
//! |---|---|---|---|---|
//! | 0, 1 | shoulder L, R | x | [−0.5, 1.0] | 20 |
//! | 2 | torso yaw | y | [−0.5, 0.5] | 20 |
//! | 3, 4 | hip roll L, R | −z, z | [0, 0.5] | 50 |
//! | 5, 6 | hip pitch L, R | x | [0, 1.5] | 200 |
//! | 7, 8 | knee L, R | −x | [0, 1.5] | 200 |
//! | 9, 10 | ankle L, R | x | [−0.25, 0.25] | 50 |
//!
//! ("L" is at +x; the toes point to +z.)
//!
//! ## Action
//!
//! y ∈ [−1, 1]¹¹ (the controller's tanh outputs) sets the servo targets
//! q*ⱼ = loⱼ + (yⱼ + 1)/2 · (hiⱼ − loⱼ); each servo applies
//! τ = τ_max·clamp(16·(q* − q − q̇), ±1) ([`crate::rigid`]); one physics step of
//! `dt` per action (the authors': 0.01 s, one step per action).
//!
//! ## Observation (41, the paper's)
//!
//! | entries | value |
//! |---|---|
//! | 0–10 | joint angles scaled by the stops: 2(q − lo)/(hi − lo) − 1 |
//! | 11–21 | joint rates q̇/20 |
//! | 22–32 | joint forces: the servo torques τ/τ_max ∈ [−1, 1] |
//! | 33, 34 | foot pressure L, R: summed contact normal force over the robot's weight (a body's contact forces balance its weight at rest; with zero targets the robot crouches onto its shanks, so its feet then read ≈ 0.2 each) |
//! | 35–37 | head orientation ([`Scene::orientation`] of the torso, which carries the head) / π |
//! | 38–40 | head acceleration: finite difference of the head centre's velocity / 100 |
//!
//! The space is unbounded; the values are of order 1.
//!
//! ## Reward and perturbation
//!
//! Per step r = min(h/h_up, 1)/N, with h the head centre's height above the floor,
//! h_up = [`UPRIGHT_HEIGHT`] its height standing upright in the start pose and N =
//! `max_steps`: the return is the mean head height as a fraction of upright, 1 at best
//! ([`Env::max_return`]). The episode terminates when h < [`FALLEN`]·h_up (the robot has
//! fallen and cannot get up: the remaining steps earn 0), else it is truncated after N
//! steps.
//!
//! The robot is continually perturbed: balls of mass `projectile_mass` (radius
//! [`PROJECTILE_RADIUS`]) are thrown at it, the first after a delay and then one every
//! U(`throw_interval`) seconds, each from a random horizontal direction 10 units away,
//! aimed at a random height of the torso or pelvis and launched at `projectile_speed`
//! on a ballistic arc that hits that point. All draws come from the episode's seed.
//!
//! ## Our choices (UNKNOWN in paper and spec)
//!
//! The paper's 11 joint forces, sensors' scaling, projectile sizes, masses, speeds and
//! rates, episode length, reward scaling and friction are not given. Ours: the forces
//! are the servo torques; friction is Coulomb with coefficient `friction` (1.0; ODE's
//! μ = 20 was a force cap); no restitution; the servo is a clamp, not tanh; a ball of
//! mass 2 (about 11 % of the robot) at 12 units/s every 1–2 s; episodes of 1000 steps
//! (10 s, the authors' standing task); termination on falling.
//!
//! ## References
//!
//! 1. F. Sehnke, C. Osendorfer, T. Rückstieß, A. Graves, J. Peters, J. Schmidhuber (2010).
//!    Parameter-exploring policy gradients. *Neural Networks* 23(4), 551–559, Section 3.3,
//!    Figures 5 and 6.
//! 2. PyBrain, `rl/environments/ode/models/johnnie.xode`, `tasks/johnnie.py`
//!    (reference spec §3.4.2). 3. M. Gienger, K. Löffler, F. Pfeiffer (2001). Towards the
//!    design of a biped jogging robot. *ICRA* (Johnnie).

use pgpe::env::{BoxSpace, Env, Transition};
use pgpe::rng::{Rng, rng_from_seed};
use rand::RngExt;
use serde::{Deserialize, Serialize};

use super::{Material, Motion, Part, Scene, Servo, Shape};

/// Joints (actions, sensors).
pub const JOINTS: usize = 11;
/// Observation dimension (the paper's 41).
pub const OBS_DIM: usize = 41;
/// Height of the floor surface.
pub const FLOOR_Y: f64 = -12.7;
/// Head centre above the floor when standing upright in the start pose (4.0 + 12.7 −
/// the 0.3 drop).
pub const UPRIGHT_HEIGHT: f64 = 16.4;
/// The episode ends when the head is below this fraction of [`UPRIGHT_HEIGHT`].
pub const FALLEN: f64 = 0.5;
/// Radius of a thrown ball.
pub const PROJECTILE_RADIUS: f64 = 0.5;
/// Balls in flight at most (reused round robin).
const BALLS: usize = 3;
/// Distance from the aim point at launch.
const THROW_DISTANCE: f64 = 10.0;
/// Total mass of the robot (the file's masses).
pub const ROBOT_MASS: f64 = 17.62;
/// Head centre in the torso's frame.
const HEAD: [f64; 3] = [0.0, 4.0, 0.0];

/// Stops (= target range) per joint.
pub const LIMITS: [[f64; 2]; JOINTS] = [
    [-0.5, 1.0],
    [-0.5, 1.0],
    [-0.5, 0.5],
    [0.0, 0.5],
    [0.0, 0.5],
    [0.0, 1.5],
    [0.0, 1.5],
    [0.0, 1.5],
    [0.0, 1.5],
    [-0.25, 0.25],
    [-0.25, 0.25],
];
/// Servo strengths τ_max (100 × the file's relative torques).
pub const TAU_MAX: [f64; JOINTS] = [
    20.0, 20.0, 20.0, 50.0, 50.0, 200.0, 200.0, 200.0, 200.0, 50.0, 50.0,
];

/// Configuration of the biped task; `Default` is our reading of the paper.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct BipedConfig {
    /// Episode length N in steps (default: 1000, 10 s).
    pub max_steps: u32,
    /// Physics step = control step in seconds (default: 0.01, the authors').
    pub dt: f64,
    /// Coulomb friction coefficient of every contact (default: 1.0).
    pub friction: f64,
    /// Throw balls at the robot (default: true).
    pub perturb: bool,
    /// Seconds between throws, drawn uniformly from this range; also the delay before the
    /// first (default: [1.0, 2.0]).
    pub throw_interval: [f64; 2],
    /// Mass of a ball (default: 2.0).
    pub projectile_mass: f64,
    /// Launch speed of a ball (default: 12.0 units/s).
    pub projectile_speed: f64,
}

impl Default for BipedConfig {
    fn default() -> Self {
        BipedConfig {
            max_steps: 1000,
            dt: 0.01,
            friction: 1.0,
            perturb: true,
            throw_interval: [1.0, 2.0],
            projectile_mass: 2.0,
            projectile_speed: 12.0,
        }
    }
}

impl BipedConfig {
    /// Checks the configuration; errors name `env.FIELD`.
    pub fn validate(&self) -> pgpe::Result<()> {
        if self.max_steps == 0 {
            return Err(pgpe::Error::invalid("env.max_steps", "must be at least 1"));
        }
        if !(self.dt > 0.0 && self.dt <= 0.05) {
            return Err(pgpe::Error::invalid("env.dt", "must be in (0, 0.05]"));
        }
        if !(self.friction >= 0.0 && self.friction.is_finite()) {
            return Err(pgpe::Error::invalid("env.friction", "must be ≥ 0"));
        }
        let [a, b] = self.throw_interval;
        if !(a > 0.0 && b >= a && b.is_finite()) {
            return Err(pgpe::Error::invalid(
                "env.throw_interval",
                "must be [lo, hi] with 0 < lo ≤ hi",
            ));
        }
        if !(self.projectile_mass > 0.0 && self.projectile_mass.is_finite()) {
            return Err(pgpe::Error::invalid("env.projectile_mass", "must be > 0"));
        }
        if !(self.projectile_speed > 0.0 && self.projectile_speed.is_finite()) {
            return Err(pgpe::Error::invalid("env.projectile_speed", "must be > 0"));
        }
        Ok(())
    }
}

/// Body indices in the scene.
#[derive(Clone, Copy, Debug)]
struct Bodies {
    torso: usize,
    feet: [usize; 2],
    balls: [usize; BALLS],
}

/// The biped environment (see the [module docs](self)).
pub struct Biped {
    config: BipedConfig,
    scene: Scene,
    bodies: Bodies,
    rng: Rng,
    t: u32,
    next_throw: u32,
    throws: usize,
    head_velocity: [f64; 3],
    observation_space: BoxSpace,
    action_space: BoxSpace,
}

fn capsule_y(len: f64, mass: f64) -> Part {
    Part {
        shape: Shape::CapsuleY(len / 2.0, 0.25),
        offset: [0.0; 3],
        mass,
    }
}

/// Joint `j`'s servo: the authors' rate coefficient D = 1 (reference spec §3.4.2).
fn servo(j: usize) -> Servo {
    Servo {
        tau_max: TAU_MAX[j],
        rate: 1.0,
    }
}

/// Builds the robot, the floor and the parked balls.
fn build(config: &BipedConfig) -> (Scene, Bodies) {
    let mut s = Scene::new(config.dt);
    let m = Material {
        friction: config.friction,
    };
    s.add_body(
        Motion::Fixed,
        [0.0, FLOOR_Y - 0.5, 0.0],
        &[Part {
            shape: Shape::Cuboid([60.0, 0.5, 60.0]),
            offset: [0.0; 3],
            mass: 1.0,
        }],
        m,
    );
    let torso = s.add_body(
        Motion::Dynamic,
        [0.0; 3],
        &[
            Part {
                shape: Shape::Cuboid([2.06, 1.5, 1.0]),
                offset: [0.0; 3],
                mass: 3.356,
            },
            Part {
                shape: Shape::CapsuleY(2.8, 0.25),
                offset: [0.0, 2.8, 0.0],
                mass: 0.0286,
            },
            Part {
                shape: Shape::Cuboid([1.5, 0.6, 0.75]),
                offset: HEAD,
                mass: 0.100,
            },
        ],
        m,
    );
    let arm_l = s.add_body(
        Motion::Dynamic,
        [2.06, -2.89, 0.0],
        &[capsule_y(7.5, 0.684)],
        m,
    );
    let arm_r = s.add_body(
        Motion::Dynamic,
        [-2.06, -2.89, 0.0],
        &[capsule_y(7.5, 0.684)],
        m,
    );
    let hip = s.add_body(
        Motion::Dynamic,
        [0.0, -1.6, 0.0],
        &[
            capsule_y(3.2, 0.0609),
            Part {
                shape: Shape::CapsuleX(1.2, 0.25),
                offset: [0.0, -1.6, 0.0],
                mass: 0.3445,
            },
        ],
        m,
    );
    s.add_hinge(
        torso,
        arm_l,
        [2.06, 0.86, 0.0],
        [1.0, 0.0, 0.0],
        LIMITS[0],
        servo(0),
    );
    s.add_hinge(
        torso,
        arm_r,
        [-2.06, 0.86, 0.0],
        [1.0, 0.0, 0.0],
        LIMITS[1],
        servo(1),
    );
    s.add_hinge(
        torso,
        hip,
        [0.0, -1.6, 0.0],
        [0.0, 1.0, 0.0],
        LIMITS[2],
        servo(2),
    );
    let mut legs = [[0usize; 4]; 2];
    for (side, x) in [1.2f64, -1.2].into_iter().enumerate() {
        let pel = s.add_body(Motion::Dynamic, [x, -3.6, 0.0], &[capsule_y(0.8, 1.897)], m);
        let thigh = s.add_body(
            Motion::Dynamic,
            [x, -6.2, 0.0],
            &[capsule_y(4.4, 1.4925)],
            m,
        );
        let shank = s.add_body(
            Motion::Dynamic,
            [x, -10.3, 0.0],
            &[capsule_y(3.8, 0.988)],
            m,
        );
        let foot = s.add_body(
            Motion::Dynamic,
            [x, -12.2, 0.75],
            &[Part {
                shape: Shape::Cuboid([1.1, 0.2, 1.3]),
                offset: [0.0; 3],
                mass: 1.801,
            }],
            m,
        );
        legs[side] = [pel, thigh, shank, foot];
    }
    // Hinges in the authors' order: both hip rolls, both hip pitches, knees, ankles:
    // (parent, child) as positions in a leg [hip block, thigh, shank, foot], anchor
    // height, axis of the left leg (the right one's roll axis is mirrored).
    let hinges = [
        (None, 0, -3.2, [0.0, 0.0, -1.0], 3),
        (Some(0), 1, -4.0, [1.0, 0.0, 0.0], 5),
        (Some(1), 2, -8.4, [-1.0, 0.0, 0.0], 7),
        (Some(2), 3, -12.2, [1.0, 0.0, 0.0], 9),
    ];
    for (parent, child, y, axis, j) in hinges {
        for (leg, x) in legs.iter().zip([1.2, -1.2]) {
            let p = parent.map_or(hip, |k| leg[k]);
            let axis = if j == 3 && x < 0.0 {
                [0.0, 0.0, 1.0]
            } else {
                axis
            };
            s.add_hinge(p, leg[child], [x, y, 0.0], axis, LIMITS[j], servo(j));
        }
    }
    let balls = std::array::from_fn(|i| {
        s.add_body(
            Motion::Dynamic,
            [200.0 + 10.0 * i as f64, FLOOR_Y + PROJECTILE_RADIUS, 200.0],
            &[Part {
                shape: Shape::Ball(PROJECTILE_RADIUS),
                offset: [0.0; 3],
                mass: config.projectile_mass,
            }],
            m,
        )
    });
    (
        s,
        Bodies {
            torso,
            feet: [legs[0][3], legs[1][3]],
            balls,
        },
    )
}

impl Biped {
    /// A new environment; fails if `config` does not [validate](BipedConfig::validate).
    pub fn new(config: BipedConfig) -> pgpe::Result<Self> {
        config.validate()?;
        let (scene, bodies) = build(&config);
        Ok(Biped {
            config,
            scene,
            bodies,
            rng: rng_from_seed(0),
            t: 0,
            next_throw: u32::MAX,
            throws: 0,
            head_velocity: [0.0; 3],
            observation_space: BoxSpace::unbounded(OBS_DIM),
            action_space: BoxSpace::uniform(JOINTS, -1.0, 1.0),
        })
    }

    /// The configuration.
    pub fn config(&self) -> &BipedConfig {
        &self.config
    }

    /// The physics scene (for drawing and tests).
    pub fn scene(&self) -> &Scene {
        &self.scene
    }

    /// Height of the head centre above the floor.
    pub fn head_height(&self) -> f64 {
        self.scene.point(self.bodies.torso, HEAD)[1] - FLOOR_Y
    }

    /// The torso's body index (it carries the neck and head).
    pub fn torso(&self) -> usize {
        self.bodies.torso
    }

    /// Balls thrown so far in this episode.
    pub fn throws(&self) -> usize {
        self.throws
    }

    /// Throws the next ball of the pool at the robot now (from the environment's
    /// generator), as the perturbation schedule does.
    pub fn throw_ball(&mut self) {
        let phi = self.rng.random_range(0.0..std::f64::consts::TAU);
        let height = self.rng.random_range(-4.0..2.0);
        let c = self.scene.position(self.bodies.torso);
        let aim = [c[0], c[1] + height, c[2]];
        let from = [
            aim[0] + THROW_DISTANCE * phi.cos(),
            aim[1],
            aim[2] + THROW_DISTANCE * phi.sin(),
        ];
        let v = self.config.projectile_speed;
        let flight = THROW_DISTANCE / v;
        let velocity = [-v * phi.cos(), 0.5 * 9.81 * flight, -v * phi.sin()];
        let ball = self.bodies.balls[self.throws % BALLS];
        self.scene.throw(ball, from, velocity);
        self.throws += 1;
    }

    /// Steps until the next throw, drawn from `throw_interval`.
    fn draw_interval(&mut self) -> u32 {
        let [a, b] = self.config.throw_interval;
        let s = if a < b {
            self.rng.random_range(a..b)
        } else {
            a
        };
        ((s / self.config.dt).round() as u32).max(1)
    }

    fn observe(&self, obs: &mut [f64]) {
        let s = &self.scene;
        for j in 0..JOINTS {
            let [lo, hi] = LIMITS[j];
            obs[j] = 2.0 * (s.joint_angle(j) - lo) / (hi - lo) - 1.0;
            obs[JOINTS + j] = s.joint_velocity(j) / 20.0;
            obs[2 * JOINTS + j] = s.joint_torque(j);
        }
        let weight = ROBOT_MASS * 9.81;
        for (k, &foot) in self.bodies.feet.iter().enumerate() {
            obs[33 + k] = s.contact_force(foot) / weight;
        }
        let o = s.orientation(self.bodies.torso);
        for k in 0..3 {
            obs[35 + k] = o[k] / std::f64::consts::PI;
        }
        let v = s.point_velocity(self.bodies.torso, HEAD);
        for k in 0..3 {
            obs[38 + k] = (v[k] - self.head_velocity[k]) / s.dt() / 100.0;
        }
    }
}

impl Env for Biped {
    /// Unbounded, 41 entries of order 1 (see the [module docs](self)).
    fn observation_space(&self) -> &BoxSpace {
        &self.observation_space
    }

    /// [−1, 1]¹¹: servo targets across each joint's range.
    fn action_space(&self) -> &BoxSpace {
        &self.action_space
    }

    fn reset(&mut self, seed: Option<u64>, obs: &mut [f64]) {
        if let Some(seed) = seed {
            self.rng = rng_from_seed(seed);
        }
        let (scene, bodies) = build(&self.config);
        self.scene = scene;
        self.bodies = bodies;
        self.t = 0;
        self.throws = 0;
        self.next_throw = if self.config.perturb {
            self.draw_interval()
        } else {
            u32::MAX
        };
        self.head_velocity = [0.0; 3];
        self.observe(obs);
    }

    fn step(&mut self, action: &[f64], obs: &mut [f64]) -> Transition {
        debug_assert_eq!(action.len(), JOINTS);
        self.t += 1;
        if self.t == self.next_throw {
            self.throw_ball();
            self.next_throw = self.t + self.draw_interval();
        }
        let mut targets = [0.0; JOINTS];
        for j in 0..JOINTS {
            let [lo, hi] = LIMITS[j];
            targets[j] = lo + (action[j].clamp(-1.0, 1.0) + 1.0) / 2.0 * (hi - lo);
        }
        self.scene.set_targets(&targets);
        self.head_velocity = self.scene.point_velocity(self.bodies.torso, HEAD);
        self.scene.step();
        self.observe(obs);
        let h = self.head_height() / UPRIGHT_HEIGHT;
        let n = f64::from(self.config.max_steps);
        let terminated = h < FALLEN;
        Transition {
            reward: h.clamp(0.0, 1.0) / n,
            terminated,
            truncated: !terminated && self.t >= self.config.max_steps,
        }
    }

    fn max_steps(&self) -> u32 {
        self.config.max_steps
    }

    /// 1: the head upright for the whole episode.
    fn max_return(&self) -> Option<f64> {
        Some(1.0)
    }
}
