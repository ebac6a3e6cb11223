//! # FlexCube walking
//!
//! A mass–spring cube that must learn to walk: paper Section 3.2, Figures 2 and 3 \[1\], as
//! the authors ran it in PyBrain's `FlexCubeEnvironment` and `WalkTask` \[2\] (reference
//! spec §3.2). The controller is a Jordan network 32-10-12 (P = 462).
//!
//! ## The body
//!
//! 8 unit point masses on the vertices of a cube, vertex v = 4i + 2j + k (i, j, k ∈
//! {0, 1}) starting at p_v = (20i − 10, 20j, 20k − 10) at rest (y is up; the bottom face
//! lies on the floor; centre of gravity (0, 10, 0)). **Every pair** is joined by a spring
//! (28 [`SPRINGS`]): the 12 edges, in the order of [`EDGES`], have commanded rest lengths
//! (initially [`EDGE`] = 20); the 12 face diagonals and 4 body diagonals keep their
//! initial lengths (20√2, 20√3).
//!
//! ## One step (PyBrain's `euler`, dt = [`DT`])
//!
//! Given the rest lengths L⁰ and the distances d_ab of the end of the previous step:
//!
//! ```text
//! 1. v_a += dt·D·Σ_{b≠a} (L⁰_ab − d_ab)·(p_a − p_b)/(d_ab + 1e−10)   (Hooke, per unit mass)
//! 2. v   += dt·(0, −G, 0)                                           (gravity)
//! 3. v   −= dt·C·v                                                  (linear damping)
//! 4. p   += dt·v                                                    (semi-implicit Euler)
//! 5. every vertex with y < 0: y = 0, v = (0, −v_y, 0)               (floor: vertical
//!    velocity reflected, horizontal velocity zeroed: the authors' sticking friction)
//! 6. centre of gravity c = mean of the 8 positions; all 28 distances recomputed
//! ```
//!
//! | constant | value |
//! |---|---|
//! | [`EDGE`] (edge rest length) | 20 |
//! | D ([`STIFFNESS`], spring constant per unit mass) | 60 s⁻² |
//! | [`DT`] | 0.02 s (50 Hz, one step per action) |
//! | G ([`GRAVITY`]) | 100 length/s² |
//! | C ([`DAMPING`]) | 0.4 s⁻¹ |
//! | sensor scale ([`SENSOR_SCALE`]) | 30 (PyBrain's `/30`) |
//!
//! The step is allocation-free; the spring forces are accumulated once per spring (equal
//! and opposite on its two ends), so the internal forces sum to zero.
//!
//! ## Actions and observations
//!
//! The action y ∈ [−1, 1]¹² (clipped; the Jordan network's tanh outputs) sets the 12 edge
//! rest lengths, then one step is taken.
//!
//! * [`Variant::Paper`] (default): L = 20·(1 + 0.5 y), i.e. 0.5–1.5 × the rest length as
//!   §3.2 states. Observation (20 values): 12 current edge lengths / 30 and 8 floor
//!   contacts clip(1 − y_v, 0, 1). The "12 previous desired edge lengths" of the paper's
//!   32 inputs are the Jordan network's context (its own previous outputs, 0 at the start
//!   of each episode), so `policy = { kind = "jordan", hidden = 10 }` has 20 + 12 = 32
//!   inputs and P = 462.
//! * [`Variant::Pybrain`]: the authors' code. L* = 20 + 6y (0.7–1.3 × rest), rate-limited
//!   to L_prev ± 0.4 with L_prev the previous rate-limited command (20 at the start; it
//!   is stored before the range clip, a quirk kept), then clipped to [14, 26].
//!   Observation (35 values): 12 desired (clipped) lengths / 30, 12 current lengths / 30,
//!   8 contacts, and sin(k/4), sin(k/8), sin(k/16) with k the steps since the reset.
//!
//! ## Task
//!
//! With pain = Σ_edges (clip(ℓ_e/30, 1, 4) − 1)² (a penalty on edges stretched beyond
//! 1.5 × rest length, at most 9 per edge) and D = √(c_x² + c_z²) the horizontal distance
//! of the centre of gravity from its start (0, ·, 0), the reward of step t of N =
//! `max_steps` is
//!
//! ```text
//! r_t = −w·pain_t            (t < N)
//! r_N = D_N − w·pain_N
//! ```
//!
//! with w = `stretch_penalty` (1, the authors' value), so the return is the distance
//! walked minus the accumulated over-stretch. In the paper variant pain and D are those
//! of the state after the action; the pybrain variant takes them from the state before
//! it (the authors' one-step lag). No failure state: episodes are truncated after N =
//! 2000 steps (40 s). The plant is deterministic: the reset seed is not used.
//!
//! ## References
//!
//! 1. F. Sehnke, C. Osendorfer, T. Rückstieß, A. Graves, J. Peters, J. Schmidhuber (2010).
//!    Parameter-exploring policy gradients. *Neural Networks* 23(4), 551–559, Section 3.2,
//!    Figures 2 and 3.
//! 2. T. Schaul et al. (2010). PyBrain. *JMLR* 11, 743–746;
//!    `pybrain/rl/environments/flexcube/environment.py`, `sensors.py`, `tasks.py`.
//! 3. M. Jordan (1986). Attractor dynamics and parallelism in a connectionist sequential
//!    machine. *Proc. 8th Annual Conf. of the Cognitive Science Society*.

use pgpe::env::{BoxSpace, Env, Transition};
use serde::{Deserialize, Serialize};

/// Edge rest length at the start.
pub const EDGE: f64 = 20.0;
/// Spring constant D per unit mass (s⁻²).
pub const STIFFNESS: f64 = 60.0;
/// Time step (s): one physics step per action.
pub const DT: f64 = 0.02;
/// Gravitational acceleration G (length/s², along −y).
pub const GRAVITY: f64 = 100.0;
/// Linear velocity damping C (s⁻¹).
pub const DAMPING: f64 = 0.4;
/// Edge lengths are divided by this in the observation (PyBrain's `/30`).
pub const SENSOR_SCALE: f64 = 30.0;
/// Edges longer than this (1.5 × [`EDGE`]) are penalised.
pub const STRETCH_LIMIT: f64 = 30.0;
/// The pybrain variant's command range: [0.7, 1.3] × [`EDGE`] …
pub const PYBRAIN_RANGE: (f64, f64) = (14.0, 26.0);
/// … and its rate limit per step: (26 − 14)/30.
pub const PYBRAIN_RATE: f64 = 0.4;
/// All 28 springs: the 12 cube edges ([`EDGES`]) first, then the 12 face and 4 body diagonals.
pub const SPRINGS: [(usize, usize); 28] = [
    (0, 1),
    (0, 2),
    (0, 4),
    (1, 3),
    (1, 5),
    (2, 3),
    (2, 6),
    (3, 7),
    (4, 5),
    (4, 6),
    (5, 7),
    (6, 7),
    (0, 3),
    (0, 5),
    (0, 6),
    (1, 2),
    (1, 4),
    (2, 4),
    (3, 5),
    (3, 6),
    (5, 6),
    (1, 7),
    (2, 7),
    (4, 7),
    (0, 7),
    (1, 6),
    (2, 5),
    (3, 4),
];
/// The 12 edges, as vertex pairs, in the order of actions and sensors: the first 12
/// [`SPRINGS`].
pub const EDGES: &[(usize, usize)] = SPRINGS.split_at(12).0;

/// Which action mapping, observation and reward timing (see the [module docs](self)).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Variant {
    /// The paper: commands 0.5–1.5 × rest length, 20 observations (with the Jordan
    /// context: 32 inputs).
    #[default]
    Paper,
    /// The authors' PyBrain code: 0.7–1.3 × rest length, ±0.4 per step, 35 observations
    /// (desired lengths and time features), reward from the state before the action.
    Pybrain,
}

/// Configuration of the walking task; `Default` is the paper's setting.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct FlexCubeConfig {
    /// Episode length N in steps of 0.02 s (default: 2000, i.e. 40 s, the authors').
    pub max_steps: u32,
    /// Weight w of the over-stretch penalty in the reward (default: 1.0, the authors').
    pub stretch_penalty: f64,
    /// Action mapping and observation (default: `paper`).
    pub variant: Variant,
}

impl Default for FlexCubeConfig {
    fn default() -> Self {
        FlexCubeConfig {
            max_steps: 2000,
            stretch_penalty: 1.0,
            variant: Variant::Paper,
        }
    }
}

impl FlexCubeConfig {
    /// Checks the configuration; errors name `env.max_steps` or `env.stretch_penalty`.
    pub fn validate(&self) -> pgpe::Result<()> {
        if self.max_steps == 0 {
            return Err(pgpe::Error::invalid("env.max_steps", "must be at least 1"));
        }
        if !(self.stretch_penalty.is_finite() && self.stretch_penalty >= 0.0) {
            return Err(pgpe::Error::invalid(
                "env.stretch_penalty",
                format!("must be finite and ≥ 0, got {}", self.stretch_penalty),
            ));
        }
        Ok(())
    }

    /// The observation dimension: 20 (paper) or 35 (pybrain).
    pub fn obs_dim(&self) -> usize {
        match self.variant {
            Variant::Paper => 20,
            Variant::Pybrain => 35,
        }
    }
}

/// The initial positions p_v = (20i − 10, 20j, 20k − 10), v = 4i + 2j + k.
pub fn initial_positions() -> [[f64; 3]; 8] {
    let mut p = [[0.0; 3]; 8];
    for (v, pv) in p.iter_mut().enumerate() {
        let (i, j, k) = ((v >> 2) & 1, (v >> 1) & 1, v & 1);
        *pv = [
            EDGE * i as f64 - 10.0,
            EDGE * j as f64 - 10.0 + 10.0,
            EDGE * k as f64 - 10.0,
        ];
    }
    p
}

#[inline]
fn distance(a: [f64; 3], b: [f64; 3]) -> f64 {
    let d = [a[0] - b[0], a[1] - b[1], a[2] - b[2]];
    (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt()
}

/// The FlexCube walking environment (see the [module docs](self)).
#[derive(Clone, Debug)]
pub struct FlexCube {
    config: FlexCubeConfig,
    pos: [[f64; 3]; 8],
    vel: [[f64; 3]; 8],
    /// Rest lengths of the 28 springs (the first 12 commanded).
    rest: [f64; 28],
    /// Current lengths of the 28 springs (end of the last step).
    dist: [f64; 28],
    /// Pybrain variant: the previous rate-limited command (before the range clip).
    previous_command: [f64; 12],
    t: u32,
    observation_space: BoxSpace,
    action_space: BoxSpace,
}

impl FlexCube {
    /// A new environment in the start state; fails if `config` does not
    /// [validate](FlexCubeConfig::validate).
    pub fn new(config: FlexCubeConfig) -> pgpe::Result<Self> {
        config.validate()?;
        let dim = config.obs_dim();
        let mut cube = FlexCube {
            config,
            pos: [[0.0; 3]; 8],
            vel: [[0.0; 3]; 8],
            rest: [0.0; 28],
            dist: [0.0; 28],
            previous_command: [EDGE; 12],
            t: 0,
            observation_space: BoxSpace::unbounded(dim),
            action_space: BoxSpace::uniform(12, -1.0, 1.0),
        };
        cube.restart();
        Ok(cube)
    }

    /// The configuration.
    pub fn config(&self) -> &FlexCubeConfig {
        &self.config
    }

    /// The 8 vertex positions (x, y up, z).
    pub fn positions(&self) -> &[[f64; 3]; 8] {
        &self.pos
    }

    /// The 8 vertex velocities.
    pub fn velocities(&self) -> &[[f64; 3]; 8] {
        &self.vel
    }

    /// The centre of gravity: the mean of the 8 positions.
    pub fn centre_of_gravity(&self) -> [f64; 3] {
        let mut c = [0.0; 3];
        for p in &self.pos {
            for (ci, pi) in c.iter_mut().zip(p) {
                *ci += pi;
            }
        }
        c.map(|ci| ci / 8.0)
    }

    /// The horizontal distance D of the centre of gravity from its start (0, ·, 0).
    pub fn distance_walked(&self) -> f64 {
        let c = self.centre_of_gravity();
        (c[0] * c[0] + c[2] * c[2]).sqrt()
    }

    /// The current lengths of the 12 edges, in [`EDGES`] order.
    pub fn edge_lengths(&self) -> [f64; 12] {
        std::array::from_fn(|e| self.dist[e])
    }

    /// The current rest lengths of the 12 edges (the last clipped command).
    pub fn edge_commands(&self) -> [f64; 12] {
        std::array::from_fn(|e| self.rest[e])
    }

    /// The 8 floor-contact sensors clip(1 − y_v, 0, 1).
    pub fn contacts(&self) -> [f64; 8] {
        std::array::from_fn(|v| (1.0 - self.pos[v][1]).clamp(0.0, 1.0))
    }

    /// The over-stretch penalty Σ_edges (clip(ℓ_e/30, 1, 4) − 1)².
    pub fn pain(&self) -> f64 {
        self.dist[..12]
            .iter()
            .map(|l| {
                let s = (l / STRETCH_LIMIT).clamp(1.0, 4.0) - 1.0;
                s * s
            })
            .sum()
    }

    /// Overwrites positions and velocities (tests, pictures); distances are recomputed.
    pub fn set_state(&mut self, pos: [[f64; 3]; 8], vel: [[f64; 3]; 8]) {
        self.pos = pos;
        self.vel = vel;
        self.update_distances();
    }

    /// The steps since the last reset.
    pub fn steps(&self) -> u32 {
        self.t
    }

    /// The internal spring force on each vertex (per unit mass: accelerations), from the
    /// current positions, rest lengths and distances (step 1 of the module docs).
    pub fn spring_forces(&self, out: &mut [[f64; 3]; 8]) {
        *out = [[0.0; 3]; 8];
        for (s, &(a, b)) in SPRINGS.iter().enumerate() {
            let k = STIFFNESS * (self.rest[s] - self.dist[s]) / (self.dist[s] + 1e-10);
            let f: [f64; 3] = std::array::from_fn(|i| k * (self.pos[a][i] - self.pos[b][i]));
            for (o, fi) in out[a].iter_mut().zip(&f) {
                *o += fi;
            }
            for (o, fi) in out[b].iter_mut().zip(&f) {
                *o -= fi;
            }
        }
    }

    fn restart(&mut self) {
        self.pos = initial_positions();
        self.vel = [[0.0; 3]; 8];
        self.update_distances();
        // Rest lengths of the fixed diagonals: their initial lengths; edges: EDGE.
        self.rest = self.dist;
        self.rest[..12].fill(EDGE);
        self.previous_command = [EDGE; 12];
        self.t = 0;
    }

    fn update_distances(&mut self) {
        for (d, &(a, b)) in self.dist.iter_mut().zip(&SPRINGS) {
            *d = distance(self.pos[a], self.pos[b]);
        }
    }

    /// One physics step (steps 1–6 of the module docs).
    fn euler(&mut self) {
        let mut acc = [[0.0; 3]; 8];
        self.spring_forces(&mut acc);
        for (v, a) in self.vel.iter_mut().zip(&acc) {
            for i in 0..3 {
                v[i] += DT * a[i];
            }
            v[1] -= DT * GRAVITY;
            for vi in v.iter_mut() {
                *vi -= DT * DAMPING * *vi;
            }
        }
        for (p, v) in self.pos.iter_mut().zip(self.vel.iter_mut()) {
            for i in 0..3 {
                p[i] += DT * v[i];
            }
            if p[1] < 0.0 {
                p[1] = 0.0;
                *v = [0.0, -v[1], 0.0];
            }
        }
        self.update_distances();
    }

    /// Sets the edge rest lengths from the action (see the [module docs](self)).
    fn command(&mut self, action: &[f64]) {
        for (e, &y) in action.iter().enumerate().take(12) {
            let y = y.clamp(-1.0, 1.0);
            self.rest[e] = match self.config.variant {
                Variant::Paper => EDGE * (1.0 + 0.5 * y),
                Variant::Pybrain => {
                    let prev = self.previous_command[e];
                    let target = ((y + 1.0) / 2.0 * (PYBRAIN_RANGE.1 - PYBRAIN_RANGE.0)
                        + PYBRAIN_RANGE.0)
                        .clamp(prev - PYBRAIN_RATE, prev + PYBRAIN_RATE);
                    self.previous_command[e] = target;
                    target.clamp(PYBRAIN_RANGE.0, PYBRAIN_RANGE.1)
                }
            };
        }
    }

    fn observe(&self, obs: &mut [f64]) {
        let (desired, rest) = match self.config.variant {
            Variant::Paper => obs.split_at_mut(0),
            Variant::Pybrain => obs.split_at_mut(12),
        };
        for (o, r) in desired.iter_mut().zip(&self.rest) {
            *o = r / SENSOR_SCALE;
        }
        for (o, d) in rest[..12].iter_mut().zip(&self.dist) {
            *o = d / SENSOR_SCALE;
        }
        for (o, p) in rest[12..20].iter_mut().zip(&self.pos) {
            *o = (1.0 - p[1]).clamp(0.0, 1.0);
        }
        if self.config.variant == Variant::Pybrain {
            let k = f64::from(self.t);
            rest[20] = (k / 4.0).sin();
            rest[21] = (k / 8.0).sin();
            rest[22] = (k / 16.0).sin();
        }
    }
}

impl Env for FlexCube {
    /// Unbounded, of dimension 20 (paper) or 35 (pybrain).
    fn observation_space(&self) -> &BoxSpace {
        &self.observation_space
    }

    /// [−1, 1]¹²: one command per edge.
    fn action_space(&self) -> &BoxSpace {
        &self.action_space
    }

    /// The start state; the plant is deterministic, so the seed is not used.
    fn reset(&mut self, _seed: Option<u64>, obs: &mut [f64]) {
        self.restart();
        self.observe(obs);
    }

    fn step(&mut self, action: &[f64], obs: &mut [f64]) -> Transition {
        debug_assert_eq!(action.len(), 12, "FlexCube takes 12 edge commands");
        self.t += 1;
        let last = self.t >= self.config.max_steps;
        let lagged = self.config.variant == Variant::Pybrain;
        let before = if lagged {
            (self.pain(), self.distance_walked())
        } else {
            (0.0, 0.0)
        };
        self.command(action);
        self.euler();
        self.observe(obs);
        let (pain, walked) = if lagged {
            before
        } else {
            (self.pain(), self.distance_walked())
        };
        let mut reward = -self.config.stretch_penalty * pain;
        if last {
            reward += walked;
        }
        Transition {
            reward,
            terminated: false,
            truncated: last,
        }
    }

    fn max_steps(&self) -> u32 {
        self.config.max_steps
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn cube(config: FlexCubeConfig) -> FlexCube {
        FlexCube::new(config).unwrap()
    }

    #[test]
    fn geometry_at_the_start() {
        let c = cube(FlexCubeConfig::default());
        assert_eq!(c.centre_of_gravity(), [0.0, 10.0, 0.0]);
        assert_eq!(c.edge_lengths(), [EDGE; 12]);
        let d = c.dist;
        assert!(
            d[12..24]
                .iter()
                .all(|l| (l - EDGE * 2f64.sqrt()).abs() < 1e-12)
        );
        assert!(
            d[24..]
                .iter()
                .all(|l| (l - EDGE * 3f64.sqrt()).abs() < 1e-12)
        );
        // Every pair exactly once; edges are the pairs differing in one coordinate bit.
        let mut seen = std::collections::BTreeSet::new();
        for (s, &(a, b)) in SPRINGS.iter().enumerate() {
            assert!(a < b && seen.insert((a, b)));
            assert_eq!(s < 12, (a ^ b).count_ones() == 1);
        }
        assert_eq!(seen.len(), 28);
        assert_eq!(c.contacts(), [1.0, 1.0, 0.0, 0.0, 1.0, 1.0, 0.0, 0.0]);
    }

    /// Constant commands (rest lengths 20): the cube sags under gravity onto its bottom
    /// face, comes to rest and stays finite and in place.
    #[test]
    fn settles_on_the_floor_with_constant_commands() {
        let mut c = cube(FlexCubeConfig::default());
        let mut obs = [0.0; 20];
        c.reset(None, &mut obs);
        let mut ret = 0.0;
        let mut earlier = *c.positions();
        for step in 0..2000 {
            let t = c.step(&[0.0; 12], &mut obs);
            ret += t.reward;
            assert!(obs.iter().all(|o| o.is_finite()), "step {step}");
            assert!(c.positions().iter().all(|p| p[1] >= 0.0));
            if step == 1899 {
                earlier = *c.positions();
            }
        }
        // At rest: over the last 100 steps nothing moved by more than the floor contact's
        // jitter (gravity pulls a resting vertex dt²·G = 0.04 below the floor each step,
        // which the contact sets back to 0), and the top vertices are still.
        let moved = c
            .positions()
            .iter()
            .zip(&earlier)
            .flat_map(|(p, q)| p.iter().zip(q).map(|(a, b)| (a - b).abs()))
            .fold(0.0, f64::max);
        assert!(moved < 0.05, "still moving: {moved}");
        for v in [2, 3, 6, 7] {
            let speed = c.velocities()[v]
                .iter()
                .map(|x| x.abs())
                .fold(0.0, f64::max);
            assert!(speed < 1e-3, "top vertex {v} moves at {speed}");
        }
        let cog = c.centre_of_gravity();
        assert!(cog[0].abs() < 1e-9 && cog[2].abs() < 1e-9, "{cog:?}");
        assert!(cog[1] > 4.0 && cog[1] < 10.0, "{cog:?}");
        // Bottom on the floor, top above it; no walking, no over-stretch.
        assert_eq!(c.contacts(), [1.0, 1.0, 0.0, 0.0, 1.0, 1.0, 0.0, 0.0]);
        assert!(ret.abs() < 1e-6, "return {ret}");
    }

    #[test]
    fn internal_forces_sum_to_zero() {
        let mut c = cube(FlexCubeConfig::default());
        let mut obs = [0.0; 20];
        c.reset(None, &mut obs);
        let mut f = [[0.0; 3]; 8];
        for k in 0..300 {
            let y = f64::from(k % 13) / 6.0 - 1.0;
            let action: [f64; 12] =
                std::array::from_fn(|e| if e % 3 == (k % 3) as usize { y } else { -y });
            c.step(&action, &mut obs);
            c.spring_forces(&mut f);
            let scale: f64 = f.iter().flatten().map(|x| x.abs()).sum();
            assert!(scale > 1.0, "the springs should be working");
            for i in 0..3 {
                let total: f64 = f.iter().map(|fv| fv[i]).sum();
                assert!(total.abs() <= 1e-12 * scale, "axis {i}: {total} of {scale}");
            }
        }
    }

    #[test]
    fn contact_sensors() {
        let mut c = cube(FlexCubeConfig::default());
        let mut pos = initial_positions();
        for p in &mut pos {
            p[1] += 5.0;
        }
        pos[3][1] = 0.0;
        pos[6][1] = 0.25;
        pos[7][1] = 1.0;
        c.set_state(pos, [[0.0; 3]; 8]);
        assert_eq!(c.contacts(), [0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.75, 0.0]);
        let mut obs = [0.0; 20];
        c.observe(&mut obs);
        assert_eq!(&obs[12..], &c.contacts());
        assert_eq!(obs[0], c.edge_lengths()[0] / SENSOR_SCALE);
    }

    #[test]
    fn command_mappings() {
        let mut c = cube(FlexCubeConfig::default());
        let mut obs = [0.0; 20];
        c.reset(None, &mut obs);
        let mut action = [0.0; 12];
        action[0] = 1.0;
        action[1] = -1.0;
        action[2] = 7.0;
        action[3] = 0.5;
        c.step(&action, &mut obs);
        assert_eq!(&c.edge_commands()[..5], &[30.0, 10.0, 30.0, 25.0, 20.0]);

        let mut p = cube(FlexCubeConfig {
            variant: Variant::Pybrain,
            ..FlexCubeConfig::default()
        });
        let mut obs = [0.0; 35];
        p.reset(None, &mut obs);
        assert_eq!(&obs[24..28], &[1.0, 1.0, 0.0, 0.0]);
        assert_eq!(&obs[32..], &[0.0, 0.0, 0.0]);
        // Rate limit ±0.4 per step from 20; the range clip to [14, 26] afterwards.
        for k in 1..=40 {
            p.step(
                &[1.0, -1.0, 0.0, 0.05, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0],
                &mut obs,
            );
            let cmd = p.edge_commands();
            let up = (20.0 + 0.4 * f64::from(k)).min(26.0);
            assert!((cmd[0] - up).abs() < 1e-12, "{k}: {}", cmd[0]);
            assert!((cmd[1] - (40.0 - up)).abs() < 1e-12);
            assert_eq!(cmd[2], 20.0);
            assert!((cmd[3] - 20.3).abs() < 1e-12 || k == 1);
            assert!((obs[0] - cmd[0] / 30.0).abs() < 1e-15);
        }
        assert_eq!(obs[32], (40.0f64 / 4.0).sin());
        assert_eq!(obs[34], (40.0f64 / 16.0).sin());
    }

    #[test]
    fn distance_is_paid_on_the_last_step() {
        let mut c = cube(FlexCubeConfig {
            max_steps: 3,
            ..FlexCubeConfig::default()
        });
        let mut obs = [0.0; 20];
        c.reset(None, &mut obs);
        let mut pos = initial_positions();
        for p in &mut pos {
            p[0] += 3.0;
            p[2] -= 4.0;
            p[1] += 1.0;
        }
        c.set_state(pos, [[0.0; 3]; 8]);
        assert!((c.distance_walked() - 5.0).abs() < 1e-12);
        assert_eq!(c.step(&[0.0; 12], &mut obs).reward, 0.0);
        assert_eq!(c.step(&[0.0; 12], &mut obs).reward, 0.0);
        let t = c.step(&[0.0; 12], &mut obs);
        assert!(t.truncated && (t.reward - c.distance_walked()).abs() < 1e-12);
        assert!((t.reward - 5.0).abs() < 1e-9, "{}", t.reward);
        // Over-stretch: an edge of 45 = 1.5 × 30 costs (1.5 − 1)² = 0.25.
        // Stretching the cube along z to 45 = 1.5 × 30: four edges cost (1.5 − 1)² each.
        let mut pos = initial_positions();
        for v in [1, 3, 5, 7] {
            pos[v][2] += 25.0;
        }
        c.set_state(pos, [[0.0; 3]; 8]);
        assert!((c.pain() - 1.0).abs() < 1e-12, "{}", c.pain());
    }

    /// Final positions (bits) after a fixed open-loop command sequence, and the return
    /// (bits): guards the plant, the integrator, the commands and the reward. Computed
    /// once with this code.
    #[test]
    fn golden_trajectory() {
        for (variant, golden_pos, golden_ret) in GOLDEN {
            let mut c = cube(FlexCubeConfig {
                variant,
                max_steps: 400,
                ..FlexCubeConfig::default()
            });
            let mut obs = vec![0.0; c.config().obs_dim()];
            c.reset(Some(1), &mut obs);
            let mut ret = 0.0;
            for k in 0..400u32 {
                let action: [f64; 12] =
                    std::array::from_fn(|e| (f64::from(k) / 10.0 + e as f64).sin());
                ret += c.step(&action, &mut obs).reward;
            }
            let got: Vec<u64> = c
                .positions()
                .iter()
                .flatten()
                .map(|v| v.to_bits())
                .collect();
            assert_eq!(
                (got.as_slice(), ret.to_bits()),
                (golden_pos.as_slice(), golden_ret),
                "{variant:?}: positions {:?}, return {ret}",
                c.positions()
            );
        }
    }

    const GOLDEN: [(Variant, [u64; 24], u64); 2] = [
        (
            Variant::Paper,
            [
                4618540949319144273,
                4625373262632259811,
                4631398771249008077,
                4593673841870789840,
                4629961415303412084,
                4631111500680526795,
                4626428252734291881,
                4630041947940788053,
                4626583747318543156,
                13839937023135061635,
                4631589076856383141,
                4630079936446493221,
                4625381924412752699,
                4627187409801697921,
                4630371284082285959,
                13840699350510128992,
                4627163713251423620,
                4630390284086044435,
                4627714758791340269,
                4624659988397340033,
                4630681883214145737,
                13847802938345552916,
                4625825872823610690,
                4627994452796523707,
            ],
            4614581028949244560,
        ),
        (
            Variant::Pybrain,
            [
                13848558548977844160,
                4590878578082439004,
                4629037243482555915,
                4621398395754859791,
                4604815551821030518,
                4630502367332450213,
                13846712366037694834,
                4626212239127772518,
                4630412813999065534,
                4618733973906061332,
                4624993393422277968,
                4630515739103382996,
                13845470416371515070,
                4613839480278005954,
                4623733517904177852,
                4621043718372554010,
                4613658059575115025,
                4625463813279573080,
                13842022828553355105,
                4625788002786073190,
                4622772057049218344,
                4623732469722619891,
                4625650341341948907,
                4627482014442928718,
            ],
            4627968067512923230,
        ),
    ];

    #[test]
    fn validation_names_the_field() {
        for (field, config) in [
            (
                "env.max_steps",
                FlexCubeConfig {
                    max_steps: 0,
                    ..FlexCubeConfig::default()
                },
            ),
            (
                "env.stretch_penalty",
                FlexCubeConfig {
                    stretch_penalty: -1.0,
                    ..FlexCubeConfig::default()
                },
            ),
            (
                "env.stretch_penalty",
                FlexCubeConfig {
                    stretch_penalty: f64::NAN,
                    ..FlexCubeConfig::default()
                },
            ),
        ] {
            assert!(matches!(
                config.validate(),
                Err(pgpe::Error::InvalidConfig { field: f, .. }) if f == field
            ));
            assert!(FlexCube::new(config).is_err());
        }
        let c: FlexCubeConfig = toml::from_str("variant = \"pybrain\"").unwrap();
        assert_eq!(c.variant, Variant::Pybrain);
        assert!(toml::from_str::<FlexCubeConfig>("variant = \"paper2\"").is_err());
        assert!(toml::from_str::<FlexCubeConfig>("steps = 2").is_err());
    }
}
