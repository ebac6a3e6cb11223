//! # Jordan network
//!
//! A one-hidden-layer network whose previous output is fed back as context input
//! (Jordan 1986; the paper's controllers for walking 32-10-12, standing 41-20-11 and
//! grasping 35-10-8):
//!
//! ```text
//! x_t = [obs_t, y_{t−1}]          (y_{−1} = 0 at every episode start)
//! h_t = tanh(W₁ x_t + b₁)         W₁: H × (O + A)
//! y_t = act(W₂ h_t + b₂)          W₂: A × H, act = tanh by default
//! ```
//!
//! θ = [W₁ (row-major), b₁, W₂ (row-major), b₂], P = H(O+A) + H + AH + A.
//! The context is the policy's episode state: [`Policy::reset`] zeroes it.
//!
//! Without feedback (`feedback = false`) the input is the observation alone, x_t = obs_t
//! (W₁: H × O, P = HO + H + AH + A): a plain one-hidden-layer network. It is the other
//! reading of the paper's sizes: FlexCube's "32 inputs" count its 12 fed-back outputs
//! (20 sensors + 12), but the biped's "41 inputs" and the grasping arm's "35 inputs"
//! equal their observation vectors (41 and 35 values), so read the same way the biped
//! and arm networks get no fed-back outputs (41-20-11 and 35-10-8 in all), where the
//! default reading feeds them back (52 and 43 inputs).
//!
//! [`Policy::backprop`] is truncated at one step: the fed-back context y_{t−1} is a
//! constant input, so with g = d_y ⊙ act′ and d_h = W₂ᵀg ⊙ (1 − h²):
//!
//! ```text
//! dW₂ += g h_tᵀ,  db₂ += g,  dW₁ += d_h x_tᵀ,  db₁ += d_h
//! ```
//!
//! The exact gradient through time would add the path through y_{t−1}; the truncated one
//! keeps the per-step cost O(P) with no history, and is what REINFORCE and eNAC use here.
//!
//! ## References
//! 1. M. Jordan, "Attractor dynamics and parallelism in a connectionist sequential
//!    machine", Proc. 8th Annual Conf. of the Cognitive Science Society, 1986.

use super::{Activation, Policy};

/// Jordan network with its context and scratch buffers (no allocation per step).
#[derive(Clone, Debug)]
pub struct Jordan {
    obs_dim: usize,
    act_dim: usize,
    /// Fed-back outputs in the input: `act_dim`, or 0 without feedback.
    ctx_dim: usize,
    hidden: usize,
    output: Activation,
    /// `x_t = [obs, previous output]` of the last step (kept for backprop).
    input: Vec<f64>,
    /// The last output y_t, fed back at the next step.
    context: Vec<f64>,
    h: Vec<f64>,
}

impl Jordan {
    /// A network with `obs_dim` sensor inputs, `act_dim` outputs (fed back as inputs when
    /// `feedback`) and `hidden` tanh units.
    pub fn new(
        obs_dim: usize,
        act_dim: usize,
        hidden: usize,
        output: Activation,
        feedback: bool,
    ) -> Self {
        let ctx_dim = if feedback { act_dim } else { 0 };
        Jordan {
            obs_dim,
            act_dim,
            ctx_dim,
            hidden,
            output,
            input: vec![0.0; obs_dim + ctx_dim],
            context: vec![0.0; ctx_dim],
            h: vec![0.0; hidden],
        }
    }
}

impl Policy for Jordan {
    fn num_params(&self) -> usize {
        let n_in = self.obs_dim + self.ctx_dim;
        self.hidden * n_in + self.hidden + self.act_dim * self.hidden + self.act_dim
    }

    fn reset(&mut self) {
        self.context.fill(0.0);
    }

    fn act(&mut self, params: &[f64], obs: &[f64], action: &mut [f64]) {
        debug_assert_eq!(params.len(), self.num_params());
        let n_in = self.obs_dim + self.ctx_dim;
        self.input[..self.obs_dim].copy_from_slice(obs);
        self.input[self.obs_dim..].copy_from_slice(&self.context);
        let (w1, rest) = params.split_at(self.hidden * n_in);
        let (b1, rest) = rest.split_at(self.hidden);
        let (w2, b2) = rest.split_at(self.act_dim * self.hidden);
        for (k, h) in self.h.iter_mut().enumerate() {
            let row = &w1[k * n_in..(k + 1) * n_in];
            let s: f64 = row.iter().zip(&self.input).map(|(w, x)| w * x).sum();
            *h = (s + b1[k]).tanh();
        }
        for (j, a) in action.iter_mut().enumerate() {
            let row = &w2[j * self.hidden..(j + 1) * self.hidden];
            let s: f64 = row.iter().zip(&self.h).map(|(w, x)| w * x).sum();
            *a = self.output.apply(s + b2[j]);
        }
        if self.ctx_dim > 0 {
            self.context.copy_from_slice(action);
        }
    }

    /// One-step truncated back-propagation (module doc); `obs` is already in the stored
    /// input x_t of the last step.
    fn backprop(
        &mut self,
        params: &[f64],
        _obs: &[f64],
        action: &[f64],
        d_action: &[f64],
        d_params: &mut [f64],
    ) {
        debug_assert_eq!(d_params.len(), self.num_params());
        let (n_in, hid) = (self.obs_dim + self.ctx_dim, self.hidden);
        let w2 = &params[hid * n_in + hid..hid * n_in + hid + self.act_dim * hid];
        let (dw1, rest) = d_params.split_at_mut(hid * n_in);
        let (db1, rest) = rest.split_at_mut(hid);
        let (dw2, db2) = rest.split_at_mut(self.act_dim * hid);
        let out = self.output;
        let g = |j: usize| d_action[j] * out.derivative_from_output(action[j]);
        for j in 0..self.act_dim {
            let gj = g(j);
            db2[j] += gj;
            for (d, h) in dw2[j * hid..(j + 1) * hid].iter_mut().zip(&self.h) {
                *d += gj * h;
            }
        }
        for (k, &h) in self.h.iter().enumerate() {
            let dh: f64 = (0..self.act_dim).map(|j| g(j) * w2[j * hid + k]).sum();
            let gk = dh * (1.0 - h * h);
            db1[k] += gk;
            for (d, x) in dw1[k * n_in..(k + 1) * n_in].iter_mut().zip(&self.input) {
                *d += gk * x;
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn hand_computed_two_steps_with_context() {
        // O = 1, A = 1, H = 1: θ = [w_obs, w_ctx, b1, w2, b2].
        let mut net = Jordan::new(1, 1, 1, Activation::Linear, true);
        let theta = [0.5, 2.0, 0.1, 3.0, -0.2];
        let mut y = [0.0];
        net.act(&theta, &[1.0], &mut y);
        let y0 = 3.0 * (0.5f64 + 0.1).tanh() - 0.2;
        assert_eq!(y[0], y0);
        net.act(&theta, &[1.0], &mut y);
        let y1 = 3.0 * (0.5 + 2.0 * y0 + 0.1).tanh() - 0.2;
        assert_eq!(y[0], y1);
        // reset clears the context: the first output repeats
        net.reset();
        net.act(&theta, &[1.0], &mut y);
        assert_eq!(y[0], y0);
    }

    #[test]
    fn hand_computed_without_feedback() {
        // O = 1, A = 1, H = 1 without feedback: θ = [w_obs, b1, w2, b2]; the output does
        // not come back, so the same observation gives the same output at every step
        let mut net = Jordan::new(1, 1, 1, Activation::Linear, false);
        assert_eq!(net.num_params(), 4);
        let theta = [0.5, 0.1, 3.0, -0.2];
        let y0 = 3.0 * (0.5f64 + 0.1).tanh() - 0.2;
        let mut y = [0.0];
        for _ in 0..3 {
            net.act(&theta, &[1.0], &mut y);
            assert_eq!(y[0], y0);
        }
        // its gradient: dy/dw_obs = w2 (1 − h²) obs, dy/db1 = w2 (1 − h²), dy/dw2 = h, dy/db2 = 1
        let h = (0.6f64).tanh();
        let mut d = [0.0; 4];
        net.backprop(&theta, &[1.0], &y, &[1.0], &mut d);
        let want = [3.0 * (1.0 - h * h), 3.0 * (1.0 - h * h), h, 1.0];
        for (g, w) in d.iter().zip(want) {
            assert!((g - w).abs() < 1e-15, "{d:?}");
        }
    }
}
