//! # REINFORCE: episodic likelihood-ratio policy gradient in action space
//!
//! Williams' (1992) episodic REINFORCE with Gaussian action exploration, as the paper's
//! comparison method (§3, §4.3): every episode of a batch plays the same controller
//! parameters w with action noise n_t ~ N(0, diag σ²), applied at each step with the
//! **perturbation probability** p ([`explore`](super::explore) has the policy, the expln
//! parametrisation σ = expln(s) and the score). Per batch of N episodes with returns Rₙ
//! and scores Gₙ = Σ_t ∇_θ log π(a_t|s_t), θ = [w, s] (K = P + A components):
//!
//! ```text
//! b_k = mean_n(G²_{n,k} R_n) / mean_n(G²_{n,k})     (per-component optimal baseline;
//!                                                    b_k = 0 when every G_{n,k} = 0)
//! g_k = mean_n(G_{n,k} (R_n − b_k))
//! θ  ← θ + α g/‖g‖   (normalize = true, default)    or   θ ← θ + α g
//! ```
//!
//! The normalised step (length α in θ-space, no step when g = 0) makes one learning rate
//! serve tasks whose returns differ by orders of magnitude; the plain step is PyBrain's
//! (which also caps max_k g_k at 1000, not done here). Defaults (the best point of the
//! pole-balancing grid `experiments/tuning/cartpole_reinforce.toml`): α = 0.15, N = 10
//! episodes per update, σ_init = 2 (PyBrain 2008's e^{−2} ≈ 0.135 explores too little on
//! pole balancing: −336 vs −170 after 4000 episodes), p = 1.
//!
//! Candidate order of [`Strategy::ask`]: `batch_size` copies of w (the centre), every one
//! played with the population's [`ActionNoise`](super::ActionNoise).
//!
//! ## References
//! 1. R. J. Williams, "Simple statistical gradient-following algorithms for
//!    connectionist reinforcement learning", Machine Learning 8:229–256, 1992.
//! 2. J. Peters, S. Schaal, "Reinforcement learning of motor skills with policy
//!    gradients", Neural Networks 21(4):682–697, 2008 (the optimal baseline, Eq. 16).
//! 3. F. Sehnke et al., "Parameter-exploring policy gradients", Neural Networks
//!    23(4):551–559, 2010, §3 and §4.3 (perturbation probability, Fig. 14).
//! 4. PyBrain, `pybrain/rl/learners/directsearch/reinforce.py`.

use serde::{Deserialize, Serialize};

use super::explore::{ActionSearch, validate_common};
use super::{Population, SearchSpace, Strategy, StrategyStats, Unperturbed};

use crate::{Error, Result};

/// Settings of [`Reinforce`]. `Default` is the tuned pole-balancing configuration.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ReinforceConfig {
    /// α, the step size (default: 0.15; the step length in θ-space when `normalize`).
    pub learning_rate: f64,
    /// N, episodes per update (default: 10).
    pub batch_size: usize,
    /// Initial exploration standard deviation σ of every action dimension (default: 2;
    /// PyBrain 2008 used e^{−2} ≈ 0.135).
    pub sigma_init: f64,
    /// p ∈ (0, 1], the probability that a step is perturbed (default: 1).
    pub perturb_prob: f64,
    /// What the other steps play when p < 1: `"mean"`, the controller's action (default),
    /// or `"hold"`, the last perturbed step's noise held.
    #[serde(skip_serializing_if = "Unperturbed::is_mean")]
    pub unperturbed: Unperturbed,
    /// Normalise the gradient to unit length before the step (default: true).
    pub normalize: bool,
}

impl Default for ReinforceConfig {
    fn default() -> Self {
        ReinforceConfig {
            learning_rate: 0.15,
            batch_size: 10,
            sigma_init: 2.0,
            perturb_prob: 1.0,
            unperturbed: Unperturbed::Mean,
            normalize: true,
        }
    }
}

impl ReinforceConfig {
    /// Checks every field; errors name the field (`perturb_prob`).
    pub fn validate(&self) -> Result<()> {
        validate_common(
            self.learning_rate,
            self.batch_size,
            self.sigma_init,
            self.perturb_prob,
        )
    }
}

/// REINFORCE state: θ = [w, s] and the update buffers.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct Reinforce {
    config: ReinforceConfig,
    search: ActionSearch,
    scores: Vec<f64>,
    grad: Vec<f64>,
}

impl Reinforce {
    /// REINFORCE starting at w = `init` with `act_dim` action dimensions (one
    /// exploration parameter each); errors name the field.
    pub fn new(config: ReinforceConfig, init: Vec<f64>, act_dim: usize) -> Result<Self> {
        config.validate()?;
        if act_dim == 0 {
            return Err(Error::invalid(
                "act_dim",
                "action-space exploration needs at least one action",
            ));
        }
        let search = ActionSearch::new(
            init,
            act_dim,
            config.sigma_init,
            (config.perturb_prob, config.unperturbed),
            config.batch_size,
        );
        Ok(Reinforce {
            grad: vec![0.0; search.num_params()],
            search,
            scores: Vec::new(),
            config,
        })
    }

    /// The exploration standard deviations σ = expln(s).
    pub fn sigma(&self) -> &[f64] {
        self.search.sigma()
    }

    /// The settings.
    pub fn config(&self) -> &ReinforceConfig {
        &self.config
    }
}

/// g_k = mean_n(G_{n,k}(R_n − b_k)) with the per-component optimal baseline
/// b_k = Σ_n G²_{n,k} R_n / Σ_n G²_{n,k} (0 when the column is zero); `scores` is N × K
/// row-major, `grad` has K entries.
pub fn reinforce_gradient(returns: &[f64], scores: &[f64], grad: &mut [f64]) {
    let n = returns.len();
    let k = grad.len();
    for (c, g) in grad.iter_mut().enumerate() {
        let column = || scores[c..].iter().step_by(k).take(n);
        let (num, den) = column()
            .zip(returns)
            .fold((0.0, 0.0), |(num, den), (s, r)| {
                (num + s * s * r, den + s * s)
            });
        let b = if den > 0.0 { num / den } else { 0.0 };
        *g = column().zip(returns).map(|(s, r)| s * (r - b)).sum::<f64>() / n as f64;
    }
}

impl Strategy for Reinforce {
    fn save(&self) -> super::SavedStrategy {
        super::SavedStrategy::Reinforce(self.clone())
    }
    fn name(&self) -> &'static str {
        "reinforce"
    }

    fn dim(&self) -> usize {
        self.search.center().len()
    }

    fn popsize(&self) -> usize {
        self.config.batch_size
    }

    fn ask(&mut self, _rng: &mut dyn rand::Rng, pop: &mut Population) {
        self.search.ask(pop);
    }

    fn tell(&mut self, returns: &[f64]) -> Result<()> {
        self.tell_scored(returns, &[])
    }

    fn tell_scored(&mut self, returns: &[f64], scores: &[f64]) -> Result<()> {
        self.search.take_scores(returns, scores, &mut self.scores)?;
        reinforce_gradient(returns, &self.scores, &mut self.grad);
        self.search
            .step(&self.grad, self.config.learning_rate, self.config.normalize);
        Ok(())
    }

    fn search_space(&self) -> SearchSpace {
        SearchSpace::Actions
    }

    fn center(&self) -> &[f64] {
        self.search.center()
    }

    fn stats(&self) -> StrategyStats {
        let sigma = self.search.sigma();
        StrategyStats {
            mean_sigma: Some(sigma.iter().sum::<f64>() / sigma.len().max(1) as f64),
            ..StrategyStats::default()
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn unperturbed_is_written_only_when_it_holds() {
        let default = toml::to_string(&ReinforceConfig::default()).unwrap();
        assert!(!default.contains("unperturbed"), "{default}");
        let held: ReinforceConfig = toml::from_str("unperturbed = \"hold\"").unwrap();
        assert_eq!(held.unperturbed, Unperturbed::Hold);
        assert!(
            toml::to_string(&held)
                .unwrap()
                .contains("unperturbed = \"hold\"")
        );
        let bad = toml::from_str::<ReinforceConfig>("unperturbed = \"zero\"").unwrap_err();
        assert!(bad.to_string().contains("unperturbed"), "{bad}");
    }

    #[test]
    fn gradient_with_optimal_baseline_by_hand() {
        // N = 2 episodes, K = 2: G = [[1, 2], [3, 0]], R = [10, 20].
        let returns = [10.0, 20.0];
        let scores = [1.0, 2.0, 3.0, 0.0];
        let mut g = [0.0; 2];
        reinforce_gradient(&returns, &scores, &mut g);
        // b₀ = (1·10 + 9·20)/(1 + 9) = 19; g₀ = (1·(10 − 19) + 3·(20 − 19))/2 = −3
        // b₁ = (4·10)/4 = 10;               g₁ = (2·(10 − 10) + 0)/2 = 0
        assert_eq!(g, [-3.0, 0.0]);
        // a zero column has no baseline and no gradient
        reinforce_gradient(&returns, &[0.0, 1.0, 0.0, -1.0], &mut g);
        assert_eq!(g[0], 0.0);
    }
}
