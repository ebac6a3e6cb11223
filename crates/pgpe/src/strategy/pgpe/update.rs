//! # One update of PGPE from a batch: signals, baseline, steps
//!
//! [`LikelihoodUpdate`] turns the returns of one batch into a step of μ and σ, for every
//! device of [`PgpeConfig`]. The order of work, with K directions (pairs, samples or
//! quadruples):
//!
//! 1. m ← max(m, best return of the batch) (Eq. 15's m includes the current batch);
//! 2. rank-type shaping replaces the returns by utilities u (ranks, z-scores, NES
//!    utilities); the paper's shapings keep them and scale the signals ([`Scale`]);
//! 3. the baseline b: the moving average (its first batch only seeds b), the batch mean,
//!    or the optimal baseline b* = Σ vₙgₙ/Σ gₙ with gₙ the squared norm of sample n's step;
//! 4. per direction the signals, as the kernels form them — symmetric pair:
//!    f_μ = (v⁺ − v⁻)/(2m − v⁺ − v⁻), f_σ = (v̄ − b)/(m − b) (Eq. 15); plain sample:
//!    f = (v − b)/(m − b) for both; quadruple: two pair signals and the radius signal of
//!    [`supersym`](crate::strategy::supersym) — and their accumulation
//!    Δμ += α f_μ ε, Δσ += α_σ f_σ (ε² − σ²)/σ (or the log-σ step), ÷K with `reduction = "mean"`;
//! 5. the optimiser moves μ (plain: μ += Δμ − αλμ; ClipUp or Adam on g = Δμ − λμ) and σ
//!    takes its step within its bounds;
//! 6. the moving average b ← decay·b + (1 − decay)·v̄.
//!
//! With IW-PGPE (`reuse_window` K > 1) step 4 runs over every sample of the last K
//! generations, each weighted by wₙ = p(θₙ|μ, σ)/p(θₙ|μ', σ') (flattened, truncated) and the
//! sum scaled by N/Σw (self-normalised importance sampling, Zhao et al. 2013).
//!
//! The paper's configuration runs exactly Algorithm 1's arithmetic (same operations in the
//! same order as before these devices existed), so its results are bit for bit unchanged.

use super::config::{
    Baseline, Optimizer, PgpeConfig, Reduction, Sampling, Shaping, SigmaUpdate, StepScale,
};
use crate::strategy::kernels::{self, Adam, Scale, SigmaBounds};
use crate::strategy::reuse::{self, ReplayWindow};
use crate::strategy::{shaping, supersym};
use serde::{Deserialize, Serialize};

/// The step coefficients of one direction (pair, sample or quadruple).
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub(crate) struct Coef {
    /// Of ε: Δμ += mu·ε.
    pub(crate) mu: f64,
    /// Of ε* (super-symmetric quadruples only).
    pub(crate) mu_star: f64,
    /// Of the σ step; none when the σ rule lets this direction's step not through.
    pub(crate) sigma: Option<f64>,
}

/// The update of Algorithm 1 and its modern devices as a reusable piece: the baseline b,
/// the best return m, the optimiser's state and the step accumulators. PGPE, SPSA's
/// likelihood variants (Section 4.1) and ES Gradient (Eq. 17) all learn through
/// [`LikelihoodUpdate::tell`], so SPSA LocExp is PGPE by construction.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub(crate) struct LikelihoodUpdate {
    scale: Scale,
    /// Whether σ follows Eq. 14/15 (false: σ is left as it is, set by the caller).
    learn_sigma: bool,
    baseline: Option<f64>,
    best: Option<f64>,
    delta_mu: Vec<f64>,
    delta_sigma: Vec<f64>,
    /// ClipUp's velocity or Adam's first moment; Adam's second moment; steps taken.
    velocity: Vec<f64>,
    second: Vec<f64>,
    steps: u64,
    /// Utilities of the batch, the ranking scratch (not saved: written in full before
    /// it is read), and per-direction scratch.
    values: Vec<f64>,
    #[serde(skip)]
    ranks: shaping::Ranks,
    scratch_v: Vec<f64>,
    scratch_g: Vec<f64>,
    /// The step coefficients of the last batch, one per direction.
    coefs: Vec<Coef>,
    /// IW-PGPE's replay window and the last effective sample size.
    window: Option<ReplayWindow>,
    thetas: Vec<f64>,
    log_w: Vec<f64>,
    weights: Vec<f64>,
    ess: Option<f64>,
}

impl LikelihoodUpdate {
    /// A learner for `dim` parameters with no baseline and no best return yet.
    pub(crate) fn new(dim: usize, scale: Scale, learn_sigma: bool) -> Self {
        LikelihoodUpdate {
            scale,
            learn_sigma,
            baseline: None,
            best: None,
            delta_mu: vec![0.0; dim],
            delta_sigma: vec![0.0; dim],
            velocity: Vec::new(),
            second: Vec::new(),
            steps: 0,
            values: Vec::new(),
            ranks: Default::default(),
            scratch_v: Vec::new(),
            scratch_g: Vec::new(),
            coefs: Vec::new(),
            window: None,
            thetas: Vec::new(),
            log_w: Vec::new(),
            weights: Vec::new(),
            ess: None,
        }
    }

    /// The baseline b of the last update (the moving average once seeded).
    pub(crate) fn baseline(&self) -> Option<f64> {
        self.baseline
    }

    /// The best single return m so far, once set.
    pub(crate) fn best(&self) -> Option<f64> {
        self.best
    }

    /// The effective sample size (Σw)²/Σw² of the last IW-PGPE update.
    pub(crate) fn ess(&self) -> Option<f64> {
        self.ess
    }

    /// One update of μ (and σ if learned) from the perturbations `eps` of the last ask (one
    /// row per sample or pair; two rows ε, ε* per super-symmetric quadruple) and their
    /// `returns` (already checked).
    pub(crate) fn tell(
        &mut self,
        config: &PgpeConfig,
        eps: &[f64],
        returns: &[f64],
        mu: &mut [f64],
        sigma: &mut [f64],
    ) {
        if config.reuse_window > 1 {
            self.track_best(returns);
            return self.tell_reuse(config, eps, returns, mu, sigma);
        }
        if !self.coefficients(config, Some(eps), returns, sigma) {
            return;
        }
        let dim = mu.len().max(1);
        let row = |i: usize| &eps[i * dim..(i + 1) * dim];
        let log = config.sigma_update == SigmaUpdate::Multiplicative;
        let coefs = std::mem::take(&mut self.coefs);
        for (k, c) in coefs.iter().enumerate() {
            match config.sampling {
                Sampling::Symmetric | Sampling::Plain => {
                    kernels::add_mu_step(&mut self.delta_mu, row(k), 1.0, c.mu);
                    if let Some(cs) = c.sigma {
                        add_sigma(&mut self.delta_sigma, row(k), sigma, cs, log);
                    }
                }
                Sampling::SuperSymmetric => {
                    let (e, es) = (row(2 * k), row(2 * k + 1));
                    kernels::add_mu_step(&mut self.delta_mu, e, 1.0, c.mu);
                    kernels::add_mu_step(&mut self.delta_mu, es, 1.0, c.mu_star);
                    if let Some(cs) = c.sigma {
                        kernels::add_radius_step(
                            &mut self.delta_sigma,
                            e,
                            es,
                            sigma,
                            (1.0, cs),
                            log,
                        );
                    }
                }
            }
        }
        self.coefs = coefs;
        self.apply(config, mu, sigma);
    }

    /// m ← max(m, the best return of the batch).
    fn track_best(&mut self, returns: &[f64]) -> f64 {
        // m includes the current batch before the signals are formed (authors' code).
        let batch_best = returns.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        let best = self.best.map_or(batch_best, |m| m.max(batch_best));
        self.best = Some(best);
        best
    }

    /// The per-direction step coefficients of one batch (steps 1–4 and 6 of the module
    /// doc), in [`coefs`](LikelihoodUpdate::coefs): Δμ = Σₖ cₖ.mu·εₖ (+ cₖ.mu_star·εₖ*),
    /// Δσ = Σₖ cₖ.sigma·(εₖ² − σ²)/σ (or the log-σ or radius form), the step sizes, the
    /// reduction and the σ rule's gate folded in (the ClipUp / Adam α apart). `eps` and
    /// `sigma` are needed only by the optimal baseline. Returns false when the batch only
    /// seeded the moving-average baseline (no step).
    pub(crate) fn coefficients(
        &mut self,
        config: &PgpeConfig,
        eps: Option<&[f64]>,
        returns: &[f64],
        sigma: &[f64],
    ) -> bool {
        let best = self.track_best(returns);
        let mut values = std::mem::take(&mut self.values);
        let utility = config.shaping.is_utility();
        if utility {
            shape(config.shaping, returns, &mut self.ranks, &mut values);
        }
        let v: &[f64] = if utility { &values } else { returns };
        let v_mean = v.iter().sum::<f64>() / v.len() as f64;
        let supersym = config.sampling == Sampling::SuperSymmetric;
        let b = if supersym {
            // The σ step of a quadruple needs no baseline.
            0.0
        } else {
            match config.baseline {
                Baseline::MovingAverage => match self.baseline {
                    Some(b) => b,
                    None => {
                        // The first batch only seeds the baseline.
                        self.baseline = Some(v_mean);
                        self.values = values;
                        return false;
                    }
                },
                Baseline::BatchMean => v_mean,
                Baseline::Optimal => eps
                    .and_then(|eps| self.optimal_baseline(config, eps, v, sigma))
                    .unwrap_or(v_mean),
            }
        };
        let scale = if utility { Scale::None } else { self.scale };
        let directions = returns.len() / config.group();
        let red = reduction(config.reduction, directions);
        let (a_mu, a_sigma) = (mu_alpha(config), config.sigma_learning_rate);
        let learn_sigma = self.learn_sigma;
        let gate = |f: f64| learn_sigma && lets_sigma_through(config.sigma_update, f);
        let mut coefs = std::mem::take(&mut self.coefs);
        coefs.clear();
        for k in 0..directions {
            coefs.push(match config.sampling {
                Sampling::Symmetric => {
                    let (rp, rm) = (v[2 * k], v[2 * k + 1]);
                    let f_mu = kernels::pair_mu_signal(rp, rm, best, scale) * red;
                    let f_sigma = kernels::baseline_signal(0.5 * (rp + rm), b, best, scale);
                    Coef {
                        mu: a_mu * f_mu,
                        mu_star: 0.0,
                        sigma: gate(f_sigma).then_some(a_sigma * (f_sigma * red)),
                    }
                }
                Sampling::Plain => {
                    let f = kernels::baseline_signal(v[k], b, best, scale);
                    Coef {
                        mu: a_mu * (f * red),
                        mu_star: 0.0,
                        sigma: gate(f).then_some(a_sigma * (f * red)),
                    }
                }
                Sampling::SuperSymmetric => {
                    let quad = [v[4 * k], v[4 * k + 1], v[4 * k + 2], v[4 * k + 3]];
                    let [f1, f2] = supersym::quad_mu_signals(&quad, best, scale);
                    let f_sigma = supersym::quad_sigma_signal(&quad, best, scale);
                    Coef {
                        mu: a_mu * (f1 * red),
                        mu_star: a_mu * (f2 * red),
                        sigma: learn_sigma.then_some(a_sigma * (f_sigma * red)),
                    }
                }
            });
        }
        self.coefs = coefs;
        self.baseline = Some(match config.baseline {
            Baseline::MovingAverage if !supersym => kernels::ema(b, v_mean, config.baseline_decay),
            _ => b,
        });
        self.values = values;
        true
    }

    /// The coefficients of the last [`coefficients`](LikelihoodUpdate::coefficients) call,
    /// one per direction.
    pub(crate) fn coefs(&self) -> &[Coef] {
        &self.coefs
    }

    /// The optimal baseline on the current batch's values `v`: per pair v̄ₖ weighted by the
    /// squared norm of its σ step, per plain sample by that of its μ and σ step.
    fn optimal_baseline(
        &mut self,
        config: &PgpeConfig,
        eps: &[f64],
        v: &[f64],
        sigma: &[f64],
    ) -> Option<f64> {
        let dim = sigma.len().max(1);
        self.scratch_v.clear();
        self.scratch_g.clear();
        let symmetric = config.sampling == Sampling::Symmetric;
        for (k, e) in eps.chunks_exact(dim).enumerate() {
            let value = if symmetric {
                0.5 * (v[2 * k] + v[2 * k + 1])
            } else {
                v[k]
            };
            self.scratch_v.push(value);
            self.scratch_g
                .push(shaping::step_norm_sq(e, sigma, !symmetric));
        }
        shaping::optimal_baseline(&self.scratch_v, &self.scratch_g)
    }

    /// IW-PGPE: the update over every sample of the replay window (plain sampling only).
    /// A batch the window refuses (a non-finite μ or σ) changes nothing but m.
    fn tell_reuse(
        &mut self,
        config: &PgpeConfig,
        eps: &[f64],
        returns: &[f64],
        mu: &mut [f64],
        sigma: &mut [f64],
    ) {
        let dim = mu.len();
        let mut thetas = std::mem::take(&mut self.thetas);
        thetas.clear();
        for e in eps.chunks_exact(dim.max(1)) {
            thetas.extend(mu.iter().zip(e).map(|(m, e)| m + e));
        }
        let window = self.window.get_or_insert_with(|| {
            ReplayWindow::new(config.reuse_window).expect("reuse_window ≥ 1 (validated)")
        });
        if window.push(mu, sigma, &thetas, returns).is_err() {
            self.thetas = thetas;
            return;
        }
        // Every held sample: θ, its return and its weight under the current (μ, σ).
        let held = window.len();
        self.log_w.resize(held, 0.0);
        window.log_weights(mu, sigma, &mut self.log_w);
        thetas.clear();
        self.scratch_v.clear();
        for sample in window.samples() {
            thetas.extend_from_slice(sample.theta);
            self.scratch_v.push(sample.ret);
        }
        let mut weights = std::mem::take(&mut self.weights);
        weights.resize(held, 0.0);
        reuse::importance_weights(
            &self.log_w,
            config.reuse_power,
            config.reuse_max_weight,
            &mut weights,
        );
        self.ess = Some(reuse::effective_sample_size(&weights));
        let mut values = std::mem::take(&mut self.values);
        let utility = config.shaping.is_utility();
        if utility {
            shape(
                config.shaping,
                &self.scratch_v,
                &mut self.ranks,
                &mut values,
            );
        } else {
            values.clear();
            values.extend_from_slice(&self.scratch_v);
        }
        let w_sum: f64 = weights.iter().sum();
        let v_mean = values.iter().zip(&weights).map(|(v, w)| v * w).sum::<f64>() / w_sum;
        let mut e = vec![0.0; dim];
        let b = match config.baseline {
            Baseline::MovingAverage => self.baseline,
            Baseline::BatchMean => Some(v_mean),
            Baseline::Optimal => {
                self.scratch_g.clear();
                for (theta, w) in thetas.chunks_exact(dim.max(1)).zip(&weights) {
                    for ((e, t), m) in e.iter_mut().zip(theta).zip(&*mu) {
                        *e = t - m;
                    }
                    self.scratch_g
                        .push(w * w * shaping::step_norm_sq(&e, sigma, true));
                }
                Some(shaping::optimal_baseline(&values, &self.scratch_g).unwrap_or(v_mean))
            }
        };
        if let Some(b) = b {
            let scale = if utility { Scale::None } else { self.scale };
            let best = self.best.unwrap_or(b);
            // Self-normalised: the weights sum to the current batch size.
            let norm = returns.len() as f64 / w_sum;
            let red = reduction(config.reduction, returns.len());
            let (a_mu, a_sigma) = (mu_alpha(config), config.sigma_learning_rate);
            let log = config.sigma_update == SigmaUpdate::Multiplicative;
            for ((theta, &w), &value) in thetas.chunks_exact(dim.max(1)).zip(&weights).zip(&values)
            {
                for ((e, t), m) in e.iter_mut().zip(theta).zip(&*mu) {
                    *e = t - m;
                }
                let f = kernels::baseline_signal(value, b, best, scale) * w * norm;
                kernels::add_mu_step(&mut self.delta_mu, &e, a_mu, f * red);
                if self.learn_sigma && lets_sigma_through(config.sigma_update, f) {
                    add_sigma(&mut self.delta_sigma, &e, sigma, a_sigma * (f * red), log);
                }
            }
            self.apply(config, mu, sigma);
        }
        // The moving average follows the current batch (its first batch only seeds it).
        let current = if utility {
            values[held - returns.len()..].iter().sum::<f64>() / returns.len() as f64
        } else {
            returns.iter().sum::<f64>() / returns.len() as f64
        };
        self.baseline = Some(match (config.baseline, b) {
            (Baseline::MovingAverage, Some(b)) => kernels::ema(b, current, config.baseline_decay),
            (Baseline::MovingAverage, None) => current,
            (_, b) => b.unwrap_or(v_mean),
        });
        self.thetas = thetas;
        self.weights = weights;
        self.values = values;
    }

    /// Moves μ with the optimiser and σ within its bounds; clears the accumulators.
    fn apply(&mut self, config: &PgpeConfig, mu: &mut [f64], sigma: &mut [f64]) {
        let wd = config.weight_decay;
        match config.optimizer {
            Optimizer::Plain => {
                if wd > 0.0 {
                    let c = config.learning_rate * wd;
                    for (d, m) in self.delta_mu.iter_mut().zip(&*mu) {
                        *d -= c * m;
                    }
                }
                kernels::apply_step(mu, &mut self.delta_mu);
            }
            Optimizer::ClipUp | Optimizer::Adam => {
                if wd > 0.0 {
                    for (d, m) in self.delta_mu.iter_mut().zip(&*mu) {
                        *d -= wd * m;
                    }
                }
                self.velocity.resize(mu.len(), 0.0);
                self.steps += 1;
                let scale = match config.step_scale {
                    StepScale::Absolute => 1.0,
                    StepScale::Sigma => {
                        kernels::sigma_scale(sigma, config.sigma_init_for(mu.len()))
                    }
                };
                if config.optimizer == Optimizer::ClipUp {
                    kernels::clipup_step(
                        mu,
                        &mut self.velocity,
                        &self.delta_mu,
                        scale * config.learning_rate,
                        scale * config.clipup_max_speed(),
                        config.momentum,
                    );
                } else {
                    self.second.resize(mu.len(), 0.0);
                    let adam = Adam {
                        alpha: scale * config.learning_rate,
                        beta1: config.adam_beta1,
                        beta2: config.adam_beta2,
                        epsilon: config.adam_epsilon,
                    };
                    kernels::adam_step(
                        mu,
                        &mut self.velocity,
                        &mut self.second,
                        &self.delta_mu,
                        self.steps,
                        adam,
                    );
                }
                self.delta_mu.fill(0.0);
            }
        }
        if !self.learn_sigma {
            return;
        }
        let log = config.sigma_update == SigmaUpdate::Multiplicative;
        if !log && config.sigma_max.is_none() && config.sigma_max_change.is_none() {
            kernels::apply_sigma_step(sigma, &mut self.delta_sigma, config.sigma_min);
        } else {
            let bounds = SigmaBounds {
                min: config.sigma_min,
                max: config.sigma_max.unwrap_or(f64::INFINITY),
                max_change: config.sigma_max_change,
            };
            kernels::apply_sigma_bounded(sigma, &mut self.delta_sigma, log, bounds);
        }
    }
}

/// Whether the σ rule lets a direction's σ step of signal `f` through (the authors'
/// positive-only gate; the printed and the multiplicative rules always do).
fn lets_sigma_through(rule: SigmaUpdate, f: f64) -> bool {
    match rule {
        SigmaUpdate::PositiveOnly => f > 0.0,
        SigmaUpdate::Always | SigmaUpdate::Multiplicative => true,
    }
}

/// Accumulates the σ step of coefficient `c` along `eps`: additive, or log-σ with `log`.
fn add_sigma(delta: &mut [f64], eps: &[f64], sigma: &[f64], c: f64, log: bool) {
    if log {
        kernels::add_log_sigma_step(delta, eps, sigma, 1.0, c);
    } else {
        kernels::add_sigma_step(delta, eps, sigma, 1.0, c);
    }
}

/// The multiplier of the μ signals: α for the plain step (the paper's Δμ = α f ε), 1 for
/// ClipUp and Adam (they apply their own α to the accumulated direction).
fn mu_alpha(config: &PgpeConfig) -> f64 {
    match config.optimizer {
        Optimizer::Plain => config.learning_rate,
        Optimizer::ClipUp | Optimizer::Adam => 1.0,
    }
}

/// 1 for sums, 1/K for means over K directions (multiplying by 1 is exact).
fn reduction(reduction: Reduction, directions: usize) -> f64 {
    match reduction {
        Reduction::Sum => 1.0,
        Reduction::Mean => 1.0 / directions.max(1) as f64,
    }
}

/// The utilities of a rank-type shaping.
fn shape(shaping: Shaping, returns: &[f64], ranks: &mut shaping::Ranks, out: &mut Vec<f64>) {
    out.resize(returns.len(), 0.0);
    match shaping {
        Shaping::CentredRanks => shaping::centred_ranks(returns, ranks, out),
        Shaping::ZScore => shaping::z_scores(returns, out),
        Shaping::NesUtilities => shaping::nes_utilities(returns, ranks, out),
        Shaping::Adaptive | Shaping::KnownMax | Shaping::None => out.copy_from_slice(returns),
    }
}
