//! # Grasping
//!
//! An arm with 7 joints and a two-finger gripper (8 degrees of freedom) must grasp an
//! object on a table and lift it: paper Section 3.5, Figures 9 and 10 \[1\]. The arm is the
//! learnable (left) arm of the authors' ODE model of the CCRL robot (`ccrlGlas.xode`,
//! reference spec §3.4.3 \[2\]) in its scaled units (1 unit ≈ 1 dm), on rapier3d through
//! [`crate::rigid`]. The paper learns in four phases of object placement
//! (`phase` = 1…4), each continuing from the previous phase's controller.
//!
//! ## Model
//!
//! The torso (box 7 × 16 × 10, centre (0, 0, 2)) is bolted down; from its shoulder at
//! (−2.5, 7, −3.5) hang six capsule links (radius 0.5, length 3, centres 2 apart from
//! y = 6 down to y = −2, mass 0.1429 each), the palm (box 1.5 × 0.25 × 0.5 at y = −3)
//! with a fixed finger at x = −4 and a hinged finger at x = −3 (boxes 0.25 × 1 × 0.5,
//! 0.75 apart inside). The table top (box 15 × 1 × 8, top at y = 1, x ∈ [−20, −5],
//! z ∈ [−18, −10]) stands in front. The object is the file's glass: a cylinder of radius
//! 0.2 and height 1 between two flat discs 0.45 × 0.02 × 0.45, mass 0.07, standing on the
//! table.
//!
//! | # | joint | axis | stops = target range (rad) | τ_max |
//! |---|---|---|---|---|
//! | 0 | shoulder pitch | x | [−1, 0] | 100 |
//! | 1 | shoulder roll | z | [0, 1] | 100 |
//! | 2 | upper-arm twist | y | [−1, 1] | 80 |
//! | 3 | elbow | x | [−1.5, 0] | 80 |
//! | 4 | forearm twist | y | [−1, 1] | 80 |
//! | 5 | wrist pitch | x | [−1, 0] | 50 |
//! | 6 | wrist twist | y | [−1, 1] | 50 |
//! | 7 | gripper (closes as q grows) | z | [0, 0.9] | 10 |
//!
//! Actions y ∈ [−1, 1]⁸ set servo targets across each range as for the biped
//! ([`super::biped`]); the controller learns the gripper too (default, the paper's 8
//! learned degrees of freedom). The authors' HEAD code replaced the gripper output by a
//! reflex; `gripper = "reflex"` restores that ([`Gripper::Reflex`]: close when the grip
//! point is within `reflex_distance` of the object). One physics step of `dt` per action.
//! The servos use the authors' rate coefficient D = 0.9·τ_max/100 ([`Servo`]): each joint
//! approaches its target with a time constant of D seconds, 0.9 s at the shoulder, 0.45 s
//! at the wrist and 0.09 s at the gripper.
//!
//! ## Observation (35, the paper's)
//!
//! | entries | value |
//! |---|---|
//! | 0–7 | joint angles scaled by the stops: 2(q − lo)/(hi − lo) − 1 |
//! | 8–15 | joint rates q̇/20 |
//! | 16–23 | joint forces: servo torques τ/τ_max ∈ [−1, 1] |
//! | 24, 25 | hand pressure: contact normal force on the fixed and on the hinged finger / 10 |
//! | 26–28 | hand orientation ([`Scene::orientation`] of the palm) / π |
//! | 29–31 | hand position: the grip point (between the finger centres) − shoulder, / 10 |
//! | 32–34 | object position: its centre − shoulder, / 10 (`object_observation = "region"`: x and z scaled to ±1 over the placement region, y its rise) |
//!
//! ## Reward, success, phases (ours: the paper gives none of them)
//!
//! Per step, with d the distance from the grip point to the object's centre, c₁, c₂ = 1
//! when the fixed / the hinged finger touches the object (else 0) and ℓ the object's rise
//! above its start ([`reward`]):
//!
//! ```text
//! r = (1 − min(d, 10)/10 + (c₁ + c₂)/2 + 2·clamp(ℓ, 0, 1)·[d < 1]) / N,      N = max_steps
//! ```
//!
//! so the return is at most 4 ([`Env::max_return`]): approach, touch with both fingers,
//! lift by one unit. The lift counts only while the object is in the hand (d < [`CARRY`]):
//! without that condition the arm learns to fling the object upwards. Each finger's touch
//! counts separately, so a touch with one finger is a step on the way to a grip (with a
//! reward for the grip alone, PGPE rarely finds one within 10⁴ episodes). An episode is a
//! **success** when at its end both fingers touch the object and it is at least
//! [`LIFT_SUCCESS`] above its start ([`Grasp::success`]). It terminates early when the
//! object falls off the table.
//!
//! Object placement (x, z) on the table by `phase`: 1 at the table's near edge,
//! [`EDGE`]; 2 fixed away from the edge, [`CENTRE`] (the file's position); 3 normal
//! around [`CENTRE`] with σ = 1 unit (the paper's 10 cm), clamped to the reachable region
//! [`REGION`]; 4 uniform over [`REGION`]. The region, x ∈ [−7.5, −5.5], z ∈ [−11.5,
//! −10.3], is where the grip point can reach the object (ours; the spec's reading of the
//! authors' `CCRLGlasVarRandTask` ranges is similar).
//!
//! Further choices of ours: the passive right arm is left out; Coulomb friction 1.0; no
//! table-contact penalty; episodes of 300 steps of 0.01 s (3 s; the authors used
//! 0.002 s × 1001).
//!
//! ## References
//!
//! 1. F. Sehnke, C. Osendorfer, T. Rückstieß, A. Graves, J. Peters, J. Schmidhuber (2010).
//!    Parameter-exploring policy gradients. *Neural Networks* 23(4), 551–559, Section 3.5,
//!    Figures 9 and 10.
//! 2. PyBrain, `rl/environments/ode/models/ccrlGlas.xode`, `tasks/ccrl.py` (reference
//!    spec §3.4.3); M. Buss, S. Hirche (2008), CCRL, TU München.

use pgpe::env::{BoxSpace, Env, Metric, Transition};
use pgpe::rng::{Rng, rng_from_seed, standard_normal};
use rand::RngExt;
use serde::{Deserialize, Serialize};

use super::{Material, Motion, Part, Scene, Servo, Shape};

/// Joints (actions, sensors).
pub const JOINTS: usize = 8;
/// Observation dimension (the paper's 35).
pub const OBS_DIM: usize = 35;
/// Stops (= target range) per joint.
pub const LIMITS: [[f64; 2]; JOINTS] = [
    [-1.0, 0.0],
    [0.0, 1.0],
    [-1.0, 1.0],
    [-1.5, 0.0],
    [-1.0, 1.0],
    [-1.0, 0.0],
    [-1.0, 1.0],
    [0.0, 0.9],
];
/// Servo strengths τ_max.
pub const TAU_MAX: [f64; JOINTS] = [100.0, 100.0, 80.0, 80.0, 80.0, 50.0, 50.0, 10.0];
/// The shoulder joint's anchor: the origin of the hand and object observations.
pub const SHOULDER: [f64; 3] = [-2.5, 7.0, -3.5];
/// Height of the table top.
pub const TABLE_TOP: f64 = 1.0;
/// Phase 1: the object at the table's near edge (x, z).
pub const EDGE: [f64; 2] = [-6.5, -10.3];
/// Phase 2: fixed away from the edge; the centre of phase 3's distribution (x, z).
pub const CENTRE: [f64; 2] = [-6.5, -11.0];
/// The reachable region: [[x_lo, x_hi], [z_lo, z_hi]].
pub const REGION: [[f64; 2]; 2] = [[-7.5, -5.5], [-11.5, -10.3]];
/// Phase 3's standard deviation (1 unit = the paper's 10 cm).
pub const SIGMA: f64 = 1.0;
/// The lift term counts while the object's centre is this near the grip point.
pub const CARRY: f64 = 1.0;
/// A success lifts the object at least this far.
pub const LIFT_SUCCESS: f64 = 0.5;
/// The glass's half height, from the table to the top of its upper disc.
const GLASS_HALF_HEIGHT: f64 = 0.51;
/// The glass (`objectP00`–`P02` of the authors' file): a cylinder of radius 0.2 and
/// height 1 between two flat square discs 0.45 × 0.02 × 0.45; 0.07 in all. The lower
/// disc gives it a flat foot to stand on (a capsule balances on its round end).
const GLASS: [Part; 3] = [
    Part {
        shape: Shape::CylinderY(0.5, 0.2),
        offset: [0.0; 3],
        mass: 0.05,
    },
    Part {
        shape: Shape::Cuboid([0.225, 0.01, 0.225]),
        offset: [0.0, -0.5, 0.0],
        mass: 0.01,
    },
    Part {
        shape: Shape::Cuboid([0.225, 0.01, 0.225]),
        offset: [0.0, 0.5, 0.0],
        mass: 0.01,
    },
];

/// Configuration of the grasping task; `Default` is phase 1.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct GraspConfig {
    /// Curriculum phase 1–4: where the object is placed (default: 1).
    pub phase: u8,
    /// Episode length N in steps (default: 300, 3 s).
    pub max_steps: u32,
    /// Physics step = control step in seconds (default: 0.01).
    pub dt: f64,
    /// Coulomb friction coefficient of every contact (default: 1.0).
    pub friction: f64,
    /// Who drives the gripper (default: the controller, [`Gripper::Learned`]).
    pub gripper: Gripper,
    /// [`Gripper::Reflex`] closes when the grip point is nearer than this to the object's
    /// centre (default: 0.75 units).
    pub reflex_distance: f64,
    /// How observations 32–34 give the object's position (default: from the shoulder /
    /// 10, [`ObjectObservation::Shoulder`]).
    #[serde(skip_serializing_if = "ObjectObservation::is_shoulder")]
    pub object_observation: ObjectObservation,
}

/// How observations 32–34 give the object's position.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ObjectObservation {
    /// (centre − [`SHOULDER`]) / 10, as the hand's position (default). Over the placement
    /// [`REGION`] (2 × 1.2 units) x and z then vary by only 0.2 and 0.12.
    #[default]
    Shoulder,
    /// Scaled to the placement region: 2(p − lo)/(hi − lo) − 1 for x and z, so ±1 at the
    /// [`REGION`]'s edges, and for y the rise above the object's start (0 on the table).
    Region,
}

impl ObjectObservation {
    /// Whether this is the default (left out of written settings, so that the files of
    /// experiments that do not set it keep their bytes and older folders resume).
    fn is_shoulder(&self) -> bool {
        *self == ObjectObservation::Shoulder
    }

    /// Observations 32–34 for the object's centre `p`, which started at `start`.
    fn read(self, p: [f64; 3], start: [f64; 3]) -> [f64; 3] {
        match self {
            ObjectObservation::Shoulder => [0, 1, 2].map(|k| (p[k] - SHOULDER[k]) / 10.0),
            ObjectObservation::Region => {
                let scaled = |x: f64, [lo, hi]: [f64; 2]| 2.0 * (x - lo) / (hi - lo) - 1.0;
                [
                    scaled(p[0], REGION[0]),
                    p[1] - start[1],
                    scaled(p[2], REGION[1]),
                ]
            }
        }
    }
}

/// Who drives the gripper joint.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Gripper {
    /// The controller's 8th output sets the gripper's target like any joint's.
    Learned,
    /// The authors' reflex (reference spec §3.4.3): the 8th output is overwritten by
    /// +1 (close) when the grip point is within `reflex_distance` of the object, else −1.
    Reflex,
}

impl Default for GraspConfig {
    fn default() -> Self {
        GraspConfig {
            phase: 1,
            max_steps: 300,
            dt: 0.01,
            friction: 1.0,
            gripper: Gripper::Learned,
            reflex_distance: 0.75,
            object_observation: ObjectObservation::Shoulder,
        }
    }
}

impl GraspConfig {
    /// Checks the configuration; errors name `env.FIELD`.
    pub fn validate(&self) -> pgpe::Result<()> {
        if !(1..=4).contains(&self.phase) {
            return Err(pgpe::Error::invalid("env.phase", "must be 1, 2, 3 or 4"));
        }
        if self.max_steps == 0 {
            return Err(pgpe::Error::invalid("env.max_steps", "must be at least 1"));
        }
        if !(self.dt > 0.0 && self.dt <= 0.05) {
            return Err(pgpe::Error::invalid("env.dt", "must be in (0, 0.05]"));
        }
        if !(self.friction >= 0.0 && self.friction.is_finite()) {
            return Err(pgpe::Error::invalid("env.friction", "must be ≥ 0"));
        }
        if !(self.reflex_distance > 0.0 && self.reflex_distance.is_finite()) {
            return Err(pgpe::Error::invalid("env.reflex_distance", "must be > 0"));
        }
        Ok(())
    }
}

/// Body indices in the scene.
#[derive(Clone, Copy, Debug)]
struct Bodies {
    palm: usize,
    finger2: usize,
    object: usize,
}

/// The grasping environment (see the [module docs](self)).
pub struct Grasp {
    config: GraspConfig,
    scene: Scene,
    bodies: Bodies,
    object_start: [f64; 3],
    rng: Rng,
    t: u32,
    observation_space: BoxSpace,
    action_space: BoxSpace,
}

fn link(y: f64) -> (f64, Part) {
    (
        y,
        Part {
            shape: Shape::CapsuleY(1.0, 0.5),
            offset: [0.0; 3],
            mass: 0.1429,
        },
    )
}

/// Fixed finger (in the palm's frame) and hinged finger geometry.
const FINGER: Part = Part {
    shape: Shape::Cuboid([0.125, 0.5, 0.25]),
    offset: [0.0; 3],
    mass: 0.1,
};
const FINGER1_OFFSET: [f64; 3] = [-0.5, -0.5, 0.0];

fn build(config: &GraspConfig, object: [f64; 2]) -> (Scene, Bodies) {
    let mut s = Scene::new(config.dt);
    let m = Material {
        friction: config.friction,
    };
    let torso = s.add_body(
        Motion::Fixed,
        [0.0, 0.0, 2.0],
        &[Part {
            shape: Shape::Cuboid([3.5, 8.0, 5.0]),
            offset: [0.0; 3],
            mass: 15.0,
        }],
        m,
    );
    s.add_body(
        Motion::Fixed,
        [-12.5, TABLE_TOP - 0.5, -14.0],
        &[Part {
            shape: Shape::Cuboid([7.5, 0.5, 4.0]),
            offset: [0.0; 3],
            mass: 2.0,
        }],
        m,
    );
    let shoulder_up = s.add_body(
        Motion::Dynamic,
        SHOULDER,
        &[Part {
            shape: Shape::CapsuleX(1.0, 0.5),
            offset: [0.0; 3],
            mass: 0.1429,
        }],
        m,
    );
    let links: Vec<usize> = [6.0, 4.0, 2.0, 0.0, -2.0]
        .into_iter()
        .map(|y| {
            let (y, part) = link(y);
            s.add_body(Motion::Dynamic, [-3.5, y, -3.5], &[part], m)
        })
        .collect();
    let palm = s.add_body(
        Motion::Dynamic,
        [-3.5, -3.0, -3.5],
        &[
            Part {
                shape: Shape::Cuboid([0.75, 0.125, 0.25]),
                offset: [0.0; 3],
                mass: 0.1,
            },
            Part {
                offset: FINGER1_OFFSET,
                ..FINGER
            },
        ],
        m,
    );
    let finger2 = s.add_body(Motion::Dynamic, [-3.0, -3.5, -3.5], &[FINGER], m);
    let chain = [
        (torso, shoulder_up, SHOULDER, [1.0, 0.0, 0.0]),
        (shoulder_up, links[0], [-3.5, 7.0, -3.5], [0.0, 0.0, 1.0]),
        (links[0], links[1], [-3.5, 5.0, -3.5], [0.0, 1.0, 0.0]),
        (links[1], links[2], [-3.5, 3.0, -3.5], [1.0, 0.0, 0.0]),
        (links[2], links[3], [-3.5, 1.0, -3.5], [0.0, 1.0, 0.0]),
        (links[3], links[4], [-3.5, -1.0, -3.5], [1.0, 0.0, 0.0]),
        (links[4], palm, [-3.5, -3.0, -3.5], [0.0, 1.0, 0.0]),
        (palm, finger2, [-3.0, -3.0, -3.5], [0.0, 0.0, 1.0]),
    ];
    for (j, (a, b, anchor, axis)) in chain.into_iter().enumerate() {
        s.add_hinge(
            a,
            b,
            anchor,
            axis,
            LIMITS[j],
            Servo {
                tau_max: TAU_MAX[j],
                rate: 0.9 * TAU_MAX[j] / 100.0,
            },
        );
    }
    let object = s.add_body(
        Motion::Dynamic,
        [object[0], TABLE_TOP + GLASS_HALF_HEIGHT, object[1]],
        &GLASS,
        m,
    );
    (
        s,
        Bodies {
            palm,
            finger2,
            object,
        },
    )
}

/// Where `phase` puts the object (x, z), drawing from `rng` in phases 3 and 4.
pub fn placement(phase: u8, rng: &mut Rng) -> [f64; 2] {
    let clamp = |v: [f64; 2]| {
        [
            v[0].clamp(REGION[0][0], REGION[0][1]),
            v[1].clamp(REGION[1][0], REGION[1][1]),
        ]
    };
    match phase {
        1 => EDGE,
        2 => CENTRE,
        3 => {
            let dx = SIGMA * standard_normal(rng);
            let dz = SIGMA * standard_normal(rng);
            clamp([CENTRE[0] + dx, CENTRE[1] + dz])
        }
        _ => [
            rng.random_range(REGION[0][0]..REGION[0][1]),
            rng.random_range(REGION[1][0]..REGION[1][1]),
        ],
    }
}

impl Grasp {
    /// A new environment; fails if `config` does not [validate](GraspConfig::validate).
    pub fn new(config: GraspConfig) -> pgpe::Result<Self> {
        config.validate()?;
        let (scene, bodies) = build(&config, EDGE);
        let object_start = scene.position(bodies.object);
        Ok(Grasp {
            config,
            scene,
            bodies,
            object_start,
            rng: rng_from_seed(0),
            t: 0,
            observation_space: BoxSpace::unbounded(OBS_DIM),
            action_space: BoxSpace::uniform(JOINTS, -1.0, 1.0),
        })
    }

    /// The configuration.
    pub fn config(&self) -> &GraspConfig {
        &self.config
    }

    /// The physics scene (for drawing and tests).
    pub fn scene(&self) -> &Scene {
        &self.scene
    }

    /// The object's body index.
    pub fn object(&self) -> usize {
        self.bodies.object
    }

    /// The grip point: midway between the two finger centres.
    pub fn grip_point(&self) -> [f64; 3] {
        let f1 = self.scene.point(self.bodies.palm, FINGER1_OFFSET);
        let f2 = self.scene.position(self.bodies.finger2);
        std::array::from_fn(|k| 0.5 * (f1[k] + f2[k]))
    }

    /// The object's rise above its start position.
    pub fn lift(&self) -> f64 {
        self.scene.position(self.bodies.object)[1] - self.object_start[1]
    }

    /// Distance from the grip point to the object's centre.
    pub fn distance(&self) -> f64 {
        let g = self.grip_point();
        let p = self.scene.position(self.bodies.object);
        ((g[0] - p[0]).powi(2) + (g[1] - p[1]).powi(2) + (g[2] - p[2]).powi(2)).sqrt()
    }

    /// Whether both fingers touch the object.
    pub fn holding(&self) -> bool {
        self.touching() == [true, true]
    }

    /// Whether the fixed and the hinged finger touch the object.
    pub fn touching(&self) -> [bool; 2] {
        let o = Some(self.bodies.object);
        [self.bodies.palm, self.bodies.finger2].map(|f| self.scene.contact_force_with(f, o) > 0.0)
    }

    /// Whether the object is held and lifted by at least [`LIFT_SUCCESS`] now (at an
    /// episode's end: whether the episode succeeded).
    pub fn success(&self) -> bool {
        self.holding() && self.lift() >= LIFT_SUCCESS
    }

    fn observe(&self, obs: &mut [f64]) {
        let s = &self.scene;
        for j in 0..JOINTS {
            let [lo, hi] = LIMITS[j];
            obs[j] = 2.0 * (s.joint_angle(j) - lo) / (hi - lo) - 1.0;
            obs[JOINTS + j] = s.joint_velocity(j) / 20.0;
            obs[2 * JOINTS + j] = s.joint_torque(j);
        }
        obs[24] = s.contact_force(self.bodies.palm) / 10.0;
        obs[25] = s.contact_force(self.bodies.finger2) / 10.0;
        let o = s.orientation(self.bodies.palm);
        let g = self.grip_point();
        let p = s.position(self.bodies.object);
        for k in 0..3 {
            obs[26 + k] = o[k] / std::f64::consts::PI;
            obs[29 + k] = (g[k] - SHOULDER[k]) / 10.0;
        }
        let object = self.config.object_observation.read(p, self.object_start);
        obs[32..35].copy_from_slice(&object);
    }
}

impl Env for Grasp {
    /// Unbounded, 35 entries of order 1 (see the [module docs](self)).
    fn observation_space(&self) -> &BoxSpace {
        &self.observation_space
    }

    /// [−1, 1]⁸: servo targets across each joint's range.
    fn action_space(&self) -> &BoxSpace {
        &self.action_space
    }

    fn reset(&mut self, seed: Option<u64>, obs: &mut [f64]) {
        if let Some(seed) = seed {
            self.rng = rng_from_seed(seed);
        }
        let at = placement(self.config.phase, &mut self.rng);
        let (scene, bodies) = build(&self.config, at);
        self.object_start = scene.position(bodies.object);
        self.scene = scene;
        self.bodies = bodies;
        self.t = 0;
        self.observe(obs);
    }

    fn step(&mut self, action: &[f64], obs: &mut [f64]) -> Transition {
        debug_assert_eq!(action.len(), JOINTS);
        self.t += 1;
        let mut targets = [0.0; JOINTS];
        for j in 0..JOINTS {
            let [lo, hi] = LIMITS[j];
            targets[j] = lo + (action[j].clamp(-1.0, 1.0) + 1.0) / 2.0 * (hi - lo);
        }
        if self.config.gripper == Gripper::Reflex {
            let [lo, hi] = LIMITS[JOINTS - 1];
            let near = self.distance() < self.config.reflex_distance;
            targets[JOINTS - 1] = if near { hi } else { lo };
        }
        self.scene.set_targets(&targets);
        self.scene.step();
        self.observe(obs);
        let d = self.distance();
        let p = self.scene.position(self.bodies.object);
        let r = reward(d, self.touching(), self.lift());
        let terminated = p[1] < TABLE_TOP - 0.5;
        Transition {
            reward: r / f64::from(self.config.max_steps),
            terminated,
            truncated: !terminated && self.t >= self.config.max_steps,
        }
    }

    fn max_steps(&self) -> u32 {
        self.config.max_steps
    }

    /// 4: at the object, holding it and lifted by one unit for the whole episode.
    fn max_return(&self) -> Option<f64> {
        Some(4.0)
    }

    /// `success` ([`Grasp::success`]) and `held` ([`Grasp::holding`]) at the end of the
    /// episode, 1 or 0.
    fn episode_metrics(&self) -> Vec<Metric> {
        let flag = |b: bool| if b { 1.0 } else { 0.0 };
        vec![
            Metric {
                name: SUCCESS,
                value: flag(self.success()),
            },
            Metric {
                name: HELD,
                value: flag(self.holding()),
            },
        ]
    }
}

/// The name of the success flag among a grasping episode's metrics.
pub const SUCCESS: &str = "success";
/// The name of the held-at-the-end flag among a grasping episode's metrics.
pub const HELD: &str = "held";

/// Reward of one step before the 1/N scaling: approach 1 − min(d, 10)/10, ½ per finger
/// touching the object, and 2·clamp(ℓ, 0, 1) while the object is within [`CARRY`] of
/// the grip point (see the [module docs](self)).
pub fn reward(d: f64, touching: [bool; 2], lift: f64) -> f64 {
    let touch = 0.5 * touching.iter().filter(|&&t| t).count() as f64;
    let carried = if d < CARRY {
        2.0 * lift.clamp(0.0, 1.0)
    } else {
        0.0
    };
    1.0 - d.min(10.0) / 10.0 + touch + carried
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reward_terms_by_hand() {
        // Far away: approach only, clamped at d = 10.
        assert_eq!(reward(12.0, [false, false], 0.0), 0.0);
        assert_eq!(reward(2.5, [false, false], 0.0), 0.75);
        // Each finger's touch is worth ½.
        assert_eq!(reward(0.5, [true, false], 0.0), 0.95 + 0.5);
        assert_eq!(reward(0.5, [true, true], 0.0), 0.95 + 1.0);
        // The lift counts only while the object is in the hand, and at most one unit.
        assert_eq!(reward(0.5, [true, true], 0.25), 0.95 + 1.0 + 0.5);
        assert_eq!(reward(0.5, [true, true], 3.0), 0.95 + 1.0 + 2.0);
        assert_eq!(reward(1.5, [false, false], 3.0), 0.85);
        assert_eq!(reward(0.0, [true, true], -1.0), 2.0);
        // The bound behind `max_return` = 4.
        assert_eq!(reward(0.0, [true, true], 1.0), 4.0);
    }

    #[test]
    fn the_reflex_keeps_the_gripper_open_away_from_the_object() {
        let run = |gripper| {
            let mut env = Grasp::new(GraspConfig {
                gripper,
                max_steps: 40,
                ..GraspConfig::default()
            })
            .unwrap();
            let mut obs = [0.0; OBS_DIM];
            env.reset(Some(1), &mut obs);
            let mut action = [0.0; JOINTS];
            action[JOINTS - 1] = 1.0;
            for _ in 0..40 {
                env.step(&action, &mut obs);
            }
            assert!(env.distance() > 1.0);
            env.scene().joint_angle(JOINTS - 1)
        };
        assert!(run(Gripper::Learned) > 0.2);
        assert!(run(Gripper::Reflex).abs() < 0.05);
    }

    #[test]
    fn the_light_gripper_servo_is_fast() {
        // The authors' rate coefficient D = 0.9·τ_max/100 (0.09 s for the gripper): the
        // gripper closes most of the way in 0.2 s, the shoulder (D = 0.9 s) less than a third.
        let mut env = Grasp::new(GraspConfig::default()).unwrap();
        let mut obs = [0.0; OBS_DIM];
        env.reset(Some(1), &mut obs);
        let mut action = [0.0; JOINTS];
        action[0] = -1.0;
        action[JOINTS - 1] = 1.0;
        for _ in 0..20 {
            env.step(&action, &mut obs);
        }
        let s = env.scene();
        let moved = |j: usize, from: f64, to: f64| (s.joint_angle(j) - from) / (to - from);
        assert!(
            moved(JOINTS - 1, 0.0, 0.9) > 0.8,
            "gripper {}",
            s.joint_angle(7)
        );
        assert!(moved(0, 0.0, -1.0) < 0.3, "shoulder {}", s.joint_angle(0));
    }

    #[test]
    fn bad_reflex_distance_is_named() {
        let bad = GraspConfig {
            reflex_distance: 0.0,
            ..GraspConfig::default()
        };
        assert!(
            bad.validate()
                .unwrap_err()
                .to_string()
                .contains("env.reflex_distance")
        );
    }

    #[test]
    fn the_region_scaling_spans_the_placement_region_and_changes_nothing_else() {
        let make = |object_observation| {
            Grasp::new(GraspConfig {
                phase: 4,
                object_observation,
                ..GraspConfig::default()
            })
            .unwrap()
        };
        let (mut paper, mut region) = (
            make(ObjectObservation::Shoulder),
            make(ObjectObservation::Region),
        );
        let (mut a, mut b) = ([0.0; OBS_DIM], [0.0; OBS_DIM]);
        let (mut lo, mut hi) = ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]);
        for seed in 0..200 {
            paper.reset(Some(seed), &mut a);
            region.reset(Some(seed), &mut b);
            assert_eq!(a[..32], b[..32], "seed {seed}");
            assert_eq!(b[33], 0.0, "the object rests where it started");
            for (i, k) in [32, 34].into_iter().enumerate() {
                assert!((-1.0..=1.0).contains(&b[k]), "seed {seed}: {}", b[k]);
                lo[i] = lo[i].min(b[k]);
                hi[i] = hi[i].max(b[k]);
                // the same position: the shoulder reading, mapped by hand
                let [l, h] = REGION[i];
                let x = a[k] * 10.0 + SHOULDER[k - 32];
                assert!((b[k] - (2.0 * (x - l) / (h - l) - 1.0)).abs() < 1e-12);
            }
        }
        // uniform over the region: 200 draws come near both edges on both axes, where the
        // shoulder reading moves by only 0.2 (x) and 0.12 (z)
        for i in 0..2 {
            assert!(
                lo[i] < -0.9 && hi[i] > 0.9,
                "axis {i}: {} to {}",
                lo[i],
                hi[i]
            );
        }
        assert_eq!(ObjectObservation::default(), ObjectObservation::Shoulder);
        let toml = toml::to_string(&GraspConfig::default()).unwrap();
        assert!(
            !toml.contains("object_observation"),
            "the default is not written"
        );
    }
}
