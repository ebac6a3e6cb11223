//! # Candidates: the population a strategy asks to be played
//!
//! A [`Population`] is what crosses from a strategy to whatever plays the episodes: a
//! `len × dim` row-major matrix of parameter vectors and, for the action-space strategies
//! (REINFORCE, eNAC), the [`ActionNoise`] every candidate is played with. It knows no
//! strategy and no environment, and it is plain serde data (a JSON object
//! `{"dim": …, "params": […], "action_noise": null | {"std": […], "prob": …}}`), so a
//! population can be written to a file or sent to another process and read back bit for
//! bit (serde_json with `float_roundtrip`).

use serde::{Deserialize, Serialize};

use crate::fast::StreamedCandidates;

/// Gaussian action noise of one population: a_t = μ(s_t) + n_t, n_t,j ~ N(0, `std[j]`²)
/// independently per action dimension, drawn at each step with probability `prob`.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ActionNoise {
    /// Standard deviation σ_j of each action dimension.
    pub std: Vec<f64>,
    /// Probability p ∈ (0, 1] that a step is perturbed.
    pub prob: f64,
    /// What a step without a new draw plays (only matters when p < 1).
    #[serde(default, skip_serializing_if = "Unperturbed::is_mean")]
    pub unperturbed: Unperturbed,
}

/// The action of a step that draws no new noise (perturbation probability p < 1).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Unperturbed {
    /// a_t = μ(s_t): the controller's own action (the default).
    #[default]
    Mean,
    /// a_t = μ(s_t) + n_k, the noise of the last perturbed step k held (zero before the
    /// first): exploration keeps its size and becomes correlated in time.
    Hold,
}

impl Unperturbed {
    /// Whether this is the default, [`Unperturbed::Mean`] (then it is not written).
    pub fn is_mean(&self) -> bool {
        *self == Unperturbed::Mean
    }
}

/// The candidates of one generation: a `len × dim` row-major matrix of parameter vectors,
/// owned by the caller and reused across generations (no allocation once sized), and,
/// for the action-space strategies (REINFORCE, eNAC), the [`ActionNoise`] every candidate
/// is played with.
#[derive(Clone, Debug, Default, Serialize, Deserialize)]
#[serde(try_from = "Wire", into = "Wire")]
pub struct Population {
    dim: usize,
    params: Vec<f64>,
    noise: ActionNoise,
    noisy: bool,
    /// The candidates as a generator instead of `params` (PGPE with
    /// `population = "streamed"`).
    streamed: Option<Box<StreamedCandidates>>,
}

impl Population {
    /// An empty population; [`Strategy::ask`](crate::strategy::Strategy::ask) sizes it.
    pub fn new() -> Self {
        Population::default()
    }

    /// Resizes to `len` candidates of dimension `dim` (contents unspecified afterwards)
    /// and clears the action noise.
    pub fn resize(&mut self, len: usize, dim: usize) {
        self.dim = dim;
        self.params.resize(len * dim, 0.0);
        self.noisy = false;
        self.streamed = None;
    }

    /// Holds the candidates as a generator ([`StreamedCandidates`]): no matrix is stored
    /// (memory O(dim)); [`candidate`](Population::candidate) writes each on demand, and
    /// [`row`](Population::row), [`rows`](Population::rows) and
    /// [`as_slice`](Population::as_slice) see no rows.
    pub fn set_streamed(&mut self, candidates: StreamedCandidates) {
        self.dim = candidates.dim();
        self.params.clear();
        self.noisy = false;
        self.streamed = Some(Box::new(candidates));
    }

    /// The generator of a streamed population.
    pub fn streamed(&self) -> Option<&StreamedCandidates> {
        self.streamed.as_deref()
    }

    /// Candidate `i`, materialised or streamed: a streamed candidate is written to `buf`.
    ///
    /// # Panics
    /// If `i ≥ len()`.
    pub fn candidate<'a>(&'a self, i: usize, buf: &'a mut Vec<f64>) -> &'a [f64] {
        match &self.streamed {
            Some(s) => {
                buf.resize(self.dim, 0.0);
                s.fill(i, buf);
                buf
            }
            None => self.row(i),
        }
    }

    /// Plays every candidate with Gaussian action noise of standard deviations `std` (one
    /// per action dimension), drawn at each step with probability `prob`, the other steps
    /// playing as `unperturbed` says; call after [`resize`](Population::resize). Reuses
    /// the buffer.
    pub fn set_action_noise(&mut self, std: &[f64], prob: f64, unperturbed: Unperturbed) {
        self.noise.std.clear();
        self.noise.std.extend_from_slice(std);
        self.noise.prob = prob;
        self.noise.unperturbed = unperturbed;
        self.noisy = true;
    }

    /// The action noise, if the candidates are played with one.
    pub fn action_noise(&self) -> Option<&ActionNoise> {
        self.noisy.then_some(&self.noise)
    }

    /// Length of each candidate's score row: `dim + A` with action noise (the scores with
    /// respect to θ, then to the A standard deviations), 0 without.
    pub fn score_dim(&self) -> usize {
        self.action_noise().map_or(0, |n| self.dim + n.std.len())
    }

    /// Number of candidates.
    pub fn len(&self) -> usize {
        match &self.streamed {
            Some(s) => s.len(),
            None => self.params.len().checked_div(self.dim).unwrap_or(0),
        }
    }

    /// Whether there are no candidates.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Length of each parameter vector.
    pub fn dim(&self) -> usize {
        self.dim
    }

    /// Candidate `i` of a materialised population (see [`candidate`](Population::candidate)
    /// for either kind).
    pub fn row(&self, i: usize) -> &[f64] {
        &self.params[i * self.dim..(i + 1) * self.dim]
    }

    /// Candidate `i`, writable.
    pub fn row_mut(&mut self, i: usize) -> &mut [f64] {
        &mut self.params[i * self.dim..(i + 1) * self.dim]
    }

    /// The candidates in order.
    pub fn rows(&self) -> std::slice::ChunksExact<'_, f64> {
        self.params.chunks_exact(self.dim.max(1))
    }

    /// The whole matrix, row-major.
    pub fn as_slice(&self) -> &[f64] {
        &self.params
    }

    /// The whole `len × dim` matrix, row-major, to write.
    pub fn as_mut_slice(&mut self) -> &mut [f64] {
        &mut self.params
    }
}

/// Two populations are equal when their candidates and their action noise are (a
/// buffer kept for reuse after the noise was cleared does not count).
impl PartialEq for Population {
    fn eq(&self, other: &Self) -> bool {
        self.dim == other.dim
            && self.params == other.params
            && self.action_noise() == other.action_noise()
            && self.streamed == other.streamed
    }
}

/// The serde form of a [`Population`]: checked when read back; non-finite parameters as
/// `"NaN"`, `"inf"`, `"-inf"`, as in the run files.
#[derive(Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct Wire {
    dim: usize,
    #[serde(with = "crate::serde_float::vec")]
    params: Vec<f64>,
    action_noise: Option<ActionNoise>,
    /// A streamed population's generator (absent for a materialised one).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    streamed: Option<StreamedCandidates>,
}

impl From<Population> for Wire {
    fn from(p: Population) -> Self {
        Wire {
            dim: p.dim,
            action_noise: p.noisy.then_some(p.noise),
            params: p.params,
            streamed: p.streamed.map(|s| *s),
        }
    }
}

impl TryFrom<Wire> for Population {
    type Error = String;

    fn try_from(w: Wire) -> std::result::Result<Self, String> {
        let whole = w.params.len().checked_rem(w.dim).unwrap_or(w.params.len());
        if whole != 0 {
            return Err(format!(
                "params has {} values, not a whole number of rows of dim = {}",
                w.params.len(),
                w.dim
            ));
        }
        if let Some(n) = &w.action_noise {
            if !(n.prob > 0.0 && n.prob <= 1.0) {
                return Err(format!(
                    "action_noise.prob must lie in (0, 1], got {}",
                    n.prob
                ));
            }
            if n.std.iter().any(|s| !(s.is_finite() && *s > 0.0)) {
                return Err("action_noise.std must be finite and positive".into());
            }
        }
        if let Some(s) = &w.streamed
            && (s.dim() != w.dim || !w.params.is_empty() || w.action_noise.is_some())
        {
            return Err(
                "a streamed population has dim = its centre's length, no params and no action noise"
                    .into(),
            );
        }
        Ok(Population {
            dim: w.dim,
            params: w.params,
            noisy: w.action_noise.is_some(),
            noise: w.action_noise.unwrap_or_default(),
            streamed: w.streamed.map(Box::new),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn serde_round_trip_bit_for_bit_and_checked() {
        let mut p = Population::new();
        p.resize(2, 3);
        for (i, v) in [0.1, -2.5e-300, 1.0 / 3.0, 7.0, f64::MIN_POSITIVE, -0.0]
            .iter()
            .enumerate()
        {
            p.row_mut(i / 3)[i % 3] = *v;
        }
        let text = serde_json::to_string(&p).unwrap();
        let back: Population = serde_json::from_str(&text).unwrap();
        assert_eq!(back, p);
        assert!(back.action_noise().is_none());
        let bits = |p: &Population| p.as_slice().iter().map(|v| v.to_bits()).collect::<Vec<_>>();
        assert_eq!(bits(&back), bits(&p));

        p.set_action_noise(&[0.5, 2.0], 0.25, Unperturbed::Mean);
        let text = serde_json::to_string(&p).unwrap();
        assert!(
            !text.contains("unperturbed"),
            "the default is not written: {text}"
        );
        let back: Population = serde_json::from_str(&text).unwrap();
        assert_eq!(back.action_noise(), p.action_noise());
        p.set_action_noise(&[0.5, 2.0], 0.25, Unperturbed::Hold);
        let text = serde_json::to_string(&p).unwrap();
        assert!(text.contains(r#""unperturbed":"hold""#), "{text}");
        let back: Population = serde_json::from_str(&text).unwrap();
        assert_eq!(back.action_noise(), p.action_noise());
        assert_eq!(back.score_dim(), 3 + 2);

        for bad in [
            r#"{"dim":2,"params":[1.0,2.0,3.0],"action_noise":null}"#,
            r#"{"dim":1,"params":[1.0],"action_noise":{"std":[1.0],"prob":0.0}}"#,
            r#"{"dim":1,"params":[1.0],"action_noise":{"std":[-1.0],"prob":1.0}}"#,
            r#"{"dim":1,"params":[1.0],"action_noise":null,"extra":1}"#,
        ] {
            assert!(serde_json::from_str::<Population>(bad).is_err(), "{bad}");
        }
        // a resized population forgets its noise, and non-finite candidates read back
        p.resize(2, 3);
        p.row_mut(1)[2] = f64::INFINITY;
        let back: Population = serde_json::from_str(&serde_json::to_string(&p).unwrap()).unwrap();
        assert_eq!(back, p);
        assert!(back.action_noise().is_none());
        // a streamed population of table noise travels as μ, σ, the key and the table's
        // key and size; the reader rebuilds the table and writes the same candidates
        let settings = crate::fast::EngineSettings {
            noise: crate::fast::EngineNoise::Table { size: 1 << 13 },
            ..crate::fast::EngineSettings::default()
        };
        let mut engine = crate::fast::Engine::new(settings, &[0.5; 7], 0.1, 3).unwrap();
        let mut streamed = Population::new();
        streamed.set_streamed(engine.ask_streamed(11).to_owned());
        let text = serde_json::to_string(&streamed).unwrap();
        assert!(text.len() < 1000, "{text}");
        let back: Population = serde_json::from_str(&text).unwrap();
        assert_eq!(back, streamed);
        let (mut a, mut b) = (Vec::new(), Vec::new());
        for i in 0..6 {
            assert_eq!(back.candidate(i, &mut a), streamed.candidate(i, &mut b));
        }
        // an empty population of dimension 0 is fine
        let empty: Population =
            serde_json::from_str(r#"{"dim":0,"params":[],"action_noise":null}"#).unwrap();
        assert!(empty.is_empty());
    }
}
