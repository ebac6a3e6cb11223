//! # Measuring cost: the optimiser's own time and environment steps per second
//!
//! Two measurements, both on the current rayon pool (install a pool of the wanted size
//! around the call):
//!
//! * [`time_optimizer`]: ask + tell of the one PGPE strategy ([`Pgpe`]) with the peers'
//!   flavour ([`optimizer_config`]: the `clipup` preset in f32 with counter noise, or
//!   with the shared noise table) on the sphere, the
//!   evaluation timed apart, with the population [materialised](Mode::Materialised) as
//!   one popsize × dim matrix or [streamed](Mode::Streamed) pair by pair. The
//!   repetitions follow [`time_cell`]'s protocol ([`Reps`]); the medians come back as a
//!   [`Timing`]. [`variant`] names the measured variant, [`peak_rss_mb`] and [`load1`]
//!   describe the process and the machine it ran on.
//! * [`RolloutBench`]: episodes of one environment with its controller, played by a
//!   number of workers for a given time, as steps per second.
//!
//! The numbers are wall-clock times and vary from run to run; nothing here touches the
//! seeded results of training.

use std::hint::black_box;
use std::sync::Mutex;
use std::time::Instant;

use rayon::prelude::*;

use crate::env::MakeEnv;
use crate::eval::{Scratch, rollout};
use crate::fast::PARALLEL_MIN;
use crate::policy::PolicySpec;
use crate::rng::{Stream, derive_seed, rng_from_seed, standard_normal};
use crate::strategy::{Noise, Numbers, Pgpe, PgpeConfig, Preset, Strategy};
use crate::{Error, Result};

/// How the population of a timed generation is held.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Mode {
    /// `ask` fills a popsize × dim f32 matrix.
    Materialised,
    /// Candidate pairs generated on demand into one buffer pair per thread.
    Streamed,
}

impl Mode {
    /// Both modes, in the order the peers' protocol measures them.
    pub const ALL: [Mode; 2] = [Mode::Materialised, Mode::Streamed];

    /// The mode's name, as spelled on the command line and in [`variant`].
    pub fn name(self) -> &'static str {
        match self {
            Mode::Materialised => "materialised",
            Mode::Streamed => "streamed",
        }
    }
}

/// The repetition settings of a timed cell (see [`time_cell`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Reps {
    /// Untimed generations first (default: 2).
    pub warmup: usize,
    /// At least this many timed generations (default: 5).
    pub min_reps: usize,
    /// At most this many timed generations (default: 200).
    pub max_reps: usize,
    /// Seconds the timed generations should take together (default: 3).
    pub budget_s: f64,
    /// Timed generations of a large cell, N·P ≥ 5·10⁷ (default: 3).
    pub large_reps: usize,
}

impl Default for Reps {
    fn default() -> Self {
        Reps {
            warmup: 2,
            min_reps: 5,
            max_reps: 200,
            budget_s: 3.0,
            large_reps: 3,
        }
    }
}

/// The seconds one generation spent in each phase.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Generation {
    /// Seconds in `ask`.
    pub ask_s: f64,
    /// Seconds evaluating the candidates.
    pub eval_s: f64,
    /// Seconds in `tell`.
    pub tell_s: f64,
}

/// Median times of a timed cell, in milliseconds, and the generations timed.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Timing {
    /// Median `ask`.
    pub ask_ms: f64,
    /// Median `tell`.
    pub tell_ms: f64,
    /// Median ask + tell of one generation (the evaluation excluded).
    pub gen_ms: f64,
    /// Median evaluation.
    pub eval_ms: f64,
    /// Generations timed.
    pub reps: usize,
}

/// The median of a non-empty sample of seconds, in milliseconds (the mean of the two
/// middle values for an even count). Sorts `xs`.
pub fn median_ms(xs: &mut [f64]) -> f64 {
    xs.sort_unstable_by(f64::total_cmp);
    let n = xs.len();
    1e3 * if n % 2 == 1 {
        xs[n / 2]
    } else {
        0.5 * (xs[n / 2 - 1] + xs[n / 2])
    }
}

/// Peak resident set size of this process (VmHWM of `/proc/self/status`), in MB; `None`
/// where that file does not exist.
pub fn peak_rss_mb() -> Option<f64> {
    let status = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = status.lines().find(|l| l.starts_with("VmHWM:"))?;
    let kb: f64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kb / 1024.0)
}

/// The machine's one-minute load average (`/proc/loadavg`); `None` where that file does
/// not exist.
pub fn load1() -> Option<f64> {
    std::fs::read_to_string("/proc/loadavg")
        .ok()?
        .split_whitespace()
        .next()?
        .parse()
        .ok()
}

/// The thread counts a benchmark compares: 1 and `all` (just 1 when `all` ≤ 1).
pub fn thread_counts(all: usize) -> Vec<usize> {
    let mut counts = vec![1];
    if all > 1 {
        counts.push(all);
    }
    counts
}

/// The machine's available parallelism (1 when unknown).
pub fn available_threads() -> usize {
    std::thread::available_parallelism().map_or(1, |n| n.get())
}

/// The name of the optimiser variant measured with `noise` in `mode` on `threads`
/// threads (`"ClipUp f32 streamed, 4 threads"` with counter noise,
/// `"ClipUp f32 table streamed, 4 threads"` with the table).
pub fn variant(mode: Mode, noise: Noise, threads: usize) -> String {
    let t = if threads == 1 {
        "1 thread".to_string()
    } else {
        format!("{threads} threads")
    };
    let source = match noise {
        Noise::Table => "table ",
        Noise::Counter | Noise::Stream => "",
    };
    format!("ClipUp f32 {source}{}, {t}", mode.name())
}

/// Whether an n × p cell counts as large: N·P ≥ 5·10⁷ entries.
fn is_large(n: usize, p: usize) -> bool {
    (n * p) as f64 >= 5e7
}

/// The timing protocol of one n × p cell: `reps.warmup` untimed generations, one
/// calibration generation, then clamp(budget / (ask + tell), min, max) timed ones; a
/// large cell (N·P ≥ 5·10⁷) gets at most one warm-up, no calibration and exactly
/// `reps.large_reps`. At least one generation is timed. `one` plays a generation; its
/// error stops the cell.
pub fn time_cell(
    n: usize,
    p: usize,
    reps: Reps,
    one: &mut dyn FnMut() -> Result<Generation>,
) -> Result<Timing> {
    let large = is_large(n, p);
    let warmup = if large {
        reps.warmup.min(1)
    } else {
        reps.warmup
    };
    for _ in 0..warmup {
        one()?;
    }
    let count = if large {
        reps.large_reps
    } else {
        let g = one()?;
        let per_gen = (g.ask_s + g.tell_s).max(1e-9);
        ((reps.budget_s / per_gen) as usize).clamp(reps.min_reps, reps.max_reps.max(1))
    };
    let (mut asks, mut evals, mut tells, mut gens) = (vec![], vec![], vec![], vec![]);
    for _ in 0..count.max(1) {
        let g = one()?;
        asks.push(g.ask_s);
        evals.push(g.eval_s);
        tells.push(g.tell_s);
        gens.push(g.ask_s + g.tell_s);
    }
    Ok(Timing {
        ask_ms: median_ms(&mut asks),
        tell_ms: median_ms(&mut tells),
        gen_ms: median_ms(&mut gens),
        eval_ms: median_ms(&mut evals),
        reps: gens.len(),
    })
}

/// The sphere's fitness (maximised: −Σx²), in f64.
fn neg_sphere(x: &[f32]) -> f64 {
    -x.iter().map(|&v| f64::from(v * v)).sum::<f64>()
}

/// Seconds from `t0` to `t1`.
fn secs(t0: Instant, t1: Instant) -> f64 {
    (t1 - t0).as_secs_f64()
}

/// The PGPE that [`time_optimizer`] times: the `clipup` preset (the peers' flavour:
/// centred ranks, batch-mean baseline, ClipUp, σ changes ≤ 20 %) in f32 with `noise`
/// (counter, or the table of the default size), σ_init = 0.1 (pgpelib's default), `p`
/// candidates.
pub fn optimizer_config(p: usize, noise: Noise) -> PgpeConfig {
    PgpeConfig {
        samples: p,
        numbers: Numbers::F32,
        noise,
        search_radius: None,
        sigma_init: 0.1,
        sigma_min: 0.0,
        ..Preset::ClipUp.config()
    }
}

/// Times generations of the one PGPE strategy with [`optimizer_config`] (popsize `p`,
/// centre 1 in all `n` dimensions) on the sphere, on the current rayon pool, by
/// [`time_cell`]'s protocol, through the strategy's f32 calls: [`Pgpe::ask_f32`] and
/// [`Pgpe::tell_f32`] (materialised) or [`Pgpe::ask_streamed`] and
/// [`Strategy::tell`] (streamed); the tell time includes the ranking. Streamed
/// candidates are generated on the calling thread below [`PARALLEL_MIN`] population
/// entries (a rayon hand-off costs more), like the optimiser's own loops.
///
/// With the table the first generation (a warm-up, untimed unless `reps.warmup` is 0)
/// also draws the table.
///
/// Errors: [`Error::InvalidConfig`] for `dim` 0, a popsize the strategy refuses, or
/// `noise = stream` (the f32 engine needs counter or table noise).
pub fn time_optimizer(n: usize, p: usize, mode: Mode, noise: Noise, reps: Reps) -> Result<Timing> {
    if n == 0 {
        return Err(Error::invalid("dim", "must be at least 1"));
    }
    let config = optimizer_config(p, noise);
    let mut es = Pgpe::new(config, vec![1.0; n], None).map_err(|e| match e {
        Error::InvalidConfig { field, reason } if field == "samples" => {
            Error::invalid("popsize", reason)
        }
        e => e,
    })?;
    let mut rng = rng_from_seed(0);
    let mut fitness = vec![0.0; p];
    match mode {
        Mode::Materialised => {
            let mut pop = vec![0f32; n * p];
            time_cell(n, p, reps, &mut || {
                let t0 = Instant::now();
                es.ask_f32(&mut rng, &mut pop)?;
                let t1 = Instant::now();
                fitness
                    .par_iter_mut()
                    .zip(pop.par_chunks(n))
                    .for_each(|(f, x)| *f = neg_sphere(x));
                let t2 = Instant::now();
                es.tell_f32(&pop, &fitness)?;
                let t3 = Instant::now();
                Ok(Generation {
                    ask_s: secs(t0, t1),
                    eval_s: secs(t1, t2),
                    tell_s: secs(t2, t3),
                })
            })
        }
        Mode::Streamed => {
            // One pair of candidate buffers per pool thread (plus one for an outside
            // caller): memory O(threads · dim).
            let slots: Vec<Mutex<Vec<f32>>> = (0..=rayon::current_num_threads())
                .map(|_| Mutex::new(vec![0.0; 2 * n]))
                .collect();
            let slot = || {
                let i = rayon::current_thread_index().unwrap_or(slots.len() - 1);
                slots[i].lock().unwrap_or_else(|e| e.into_inner())
            };
            // The calling thread's own pair buffer (no lock) below PARALLEL_MIN.
            let mut own = vec![0.0; 2 * n];
            time_cell(n, p, reps, &mut || {
                let t0 = Instant::now();
                let cands = es.ask_streamed(&mut rng)?;
                if n * p >= PARALLEL_MIN {
                    (0..p / 2).into_par_iter().for_each(|k| {
                        let mut buf = slot();
                        let (plus, minus) = buf.split_at_mut(n);
                        cands.fill_pair(k, plus, minus);
                        black_box(&*buf);
                    });
                } else {
                    let (plus, minus) = own.split_at_mut(n);
                    for k in 0..p / 2 {
                        cands.fill_pair(k, plus, minus);
                        black_box((&*plus, &*minus));
                    }
                }
                let t1 = Instant::now();
                // The evaluation regenerates each candidate (untimed, like the sphere).
                fitness.par_chunks_mut(2).enumerate().for_each(|(k, f)| {
                    let mut buf = slot();
                    let (plus, minus) = buf.split_at_mut(n);
                    cands.fill_pair(k, plus, minus);
                    f[0] = neg_sphere(plus);
                    f[1] = neg_sphere(minus);
                });
                let t2 = Instant::now();
                es.tell(&fitness)?;
                let t3 = Instant::now();
                Ok(Generation {
                    ask_s: secs(t0, t1),
                    eval_s: secs(t1, t2),
                    tell_s: secs(t2, t3),
                })
            })
        }
    }
}

/// Controllers a [`RolloutBench`] cycles over.
const ROLLOUT_CONTROLLERS: usize = 64;
/// Seed of the controllers' draw.
const ROLLOUT_SEED: u64 = 7;
/// Episodes a worker plays between looks at the clock.
const ROLLOUT_BATCH: usize = 64;

/// Environment steps per second of one environment and controller structure: each
/// worker plays episodes with its own environment and policy, cycling over 64
/// parameter vectors drawn as an experiment draws μ_init by default (N(0, 1)).
pub struct RolloutBench<'a> {
    env: &'a dyn MakeEnv,
    spec: &'a PolicySpec,
    params: Vec<Vec<f64>>,
}

impl<'a> RolloutBench<'a> {
    /// A benchmark of `env` played by controllers of `spec`.
    ///
    /// Errors: the environment's or the controller's [`Error::InvalidConfig`].
    pub fn new(env: &'a dyn MakeEnv, spec: &'a PolicySpec) -> Result<Self> {
        env.validate()?;
        spec.validate()?;
        let dim = spec.num_params_for(env.make()?.as_ref());
        let mut rng = rng_from_seed(ROLLOUT_SEED);
        let params = (0..ROLLOUT_CONTROLLERS)
            .map(|_| (0..dim).map(|_| standard_normal(&mut rng)).collect())
            .collect();
        Ok(RolloutBench { env, spec, params })
    }

    /// The parameter vectors the workers cycle over.
    pub fn params(&self) -> &[Vec<f64>] {
        &self.params
    }

    /// Steps per second of `threads` workers on the current rayon pool, each playing
    /// batches of 64 episodes while fewer than `seconds` have passed.
    /// Worker w resets episode e with `derive_seed(w, Episode, e)`.
    /// Errors: the environment's, if a worker cannot make one.
    pub fn steps_per_second(&self, threads: usize, seconds: f64) -> Result<f64> {
        let start = Instant::now();
        let steps: u64 = (0..threads)
            .into_par_iter()
            .map(|w| self.worker(w as u64, start, seconds))
            .sum::<Result<u64>>()?;
        Ok(steps as f64 / start.elapsed().as_secs_f64())
    }

    /// The steps worker `w` plays until `seconds` after `start`.
    fn worker(&self, w: u64, start: Instant, seconds: f64) -> Result<u64> {
        let mut e = self.env.make()?;
        let mut policy = self
            .spec
            .build(e.observation_space().dim(), e.action_space().dim());
        let mut scratch = Scratch::for_env(e.as_ref());
        let (mut steps, mut episode) = (0u64, 0u64);
        while start.elapsed().as_secs_f64() < seconds {
            for _ in 0..ROLLOUT_BATCH {
                let seed = derive_seed(w, Stream::Episode, episode);
                let theta = &self.params[(episode % self.params.len() as u64) as usize];
                let played = rollout(
                    e.as_mut(),
                    policy.as_mut(),
                    theta,
                    seed,
                    None,
                    &mut scratch,
                    |_| (),
                );
                steps += u64::from(played.steps);
                episode += 1;
            }
        }
        Ok(steps)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::testing::Quadratic;

    #[test]
    fn medians_in_milliseconds() {
        assert_eq!(median_ms(&mut [3.0, 1.0, 2.0]), 2000.0);
        assert_eq!(median_ms(&mut [0.004, 0.001, 0.003, 0.002]), 2.5);
        assert_eq!(median_ms(&mut [0.5]), 500.0);
    }

    #[test]
    fn variants_and_thread_counts() {
        assert_eq!(
            variant(Mode::Materialised, Noise::Counter, 1),
            "ClipUp f32 materialised, 1 thread"
        );
        assert_eq!(
            variant(Mode::Streamed, Noise::Counter, 4),
            "ClipUp f32 streamed, 4 threads"
        );
        assert_eq!(
            variant(Mode::Streamed, Noise::Table, 2),
            "ClipUp f32 table streamed, 2 threads"
        );
        assert_eq!(thread_counts(1), [1]);
        assert_eq!(thread_counts(0), [1]);
        assert_eq!(thread_counts(8), [1, 8]);
    }

    /// A generation taking `ask` + `tell` seconds, counted.
    fn fixed(calls: &mut usize, ask: f64, tell: f64) -> impl FnMut() -> Result<Generation> + '_ {
        move || {
            *calls += 1;
            Ok(Generation {
                ask_s: ask,
                eval_s: 0.5,
                tell_s: tell,
            })
        }
    }

    #[test]
    fn the_budget_sets_the_repetitions_within_min_and_max() {
        let reps = Reps::default();
        // 0.1 s per generation: 30 within [5, 200], after 2 warm-ups and 1 calibration
        let mut calls = 0;
        let t = time_cell(10, 10, reps, &mut fixed(&mut calls, 0.06, 0.04)).unwrap();
        assert_eq!((t.reps, calls), (30, 33));
        assert!((t.gen_ms - 100.0).abs() < 1e-9);
        assert!((t.ask_ms - 60.0).abs() < 1e-9 && (t.eval_ms - 500.0).abs() < 1e-9);
        // very fast generations are capped at max_reps, slow ones raised to min_reps
        let mut calls = 0;
        assert_eq!(
            time_cell(10, 10, reps, &mut fixed(&mut calls, 0.0, 0.0))
                .unwrap()
                .reps,
            200
        );
        let mut calls = 0;
        assert_eq!(
            time_cell(10, 10, reps, &mut fixed(&mut calls, 10.0, 0.0))
                .unwrap()
                .reps,
            5
        );
    }

    #[test]
    fn large_cells_get_one_warmup_and_exactly_large_reps() {
        let mut calls = 0;
        let t = time_cell(
            1_000_000,
            50,
            Reps::default(),
            &mut fixed(&mut calls, 0.0, 0.0),
        )
        .unwrap();
        assert_eq!((t.reps, calls), (3, 4));
    }

    #[test]
    fn an_error_stops_the_cell() {
        let mut calls = 0;
        let mut failing = || {
            calls += 1;
            Err(Error::TellBeforeAsk)
        };
        assert!(time_cell(10, 10, Reps::default(), &mut failing).is_err());
        assert_eq!(calls, 1);
    }

    #[test]
    fn optimizer_cells_run_in_both_modes_and_reject_bad_sizes() {
        let reps = Reps {
            warmup: 0,
            min_reps: 1,
            max_reps: 2,
            budget_s: 0.0,
            large_reps: 1,
        };
        for mode in Mode::ALL {
            let t = time_optimizer(16, 8, mode, Noise::Counter, reps).unwrap();
            assert_eq!(t.reps, 1, "{mode:?}");
            assert!(t.ask_ms >= 0.0 && t.tell_ms >= 0.0 && t.gen_ms >= t.ask_ms);
        }
        let err = time_optimizer(0, 8, Mode::Materialised, Noise::Counter, reps).unwrap_err();
        assert!(matches!(&err, Error::InvalidConfig { field, .. } if field == "dim"));
        assert!(time_optimizer(4, 3, Mode::Streamed, Noise::Counter, reps).is_err());
        let err = time_optimizer(4, 4, Mode::Streamed, Noise::Stream, reps).unwrap_err();
        assert!(matches!(&err, Error::InvalidConfig { field, .. } if field == "numbers"));
    }

    #[test]
    fn rollout_bench_counts_steps() {
        let env = Quadratic::new(vec![0.0, 1.0]);
        let spec = PolicySpec::default();
        let bench = RolloutBench::new(&env, &spec).unwrap();
        assert_eq!(bench.params().len(), 64);
        assert!(bench.params().iter().all(|p| p.len() == 2));
        assert!(bench.steps_per_second(1, 0.01).unwrap() > 0.0);
        assert_eq!(bench.steps_per_second(2, 0.0).unwrap(), 0.0);
        assert_eq!(
            RolloutBench::new(&env, &spec).unwrap().params(),
            bench.params()
        );
    }
}
