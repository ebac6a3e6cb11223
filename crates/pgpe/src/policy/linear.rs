//! # Linear controller
//!
//! `y = act(W·obs + b)` with `W` an A×O matrix stored row-major in θ, followed by the A
//! biases when `bias` is on: θ = [W₀₀ … W₀,O−1, W₁₀ …, b₀ … b_A−1]. The paper's
//! pole-balancing controller is 4→1 without bias (P = 4), its ship controller 3→2.

use super::{Activation, Policy};

/// Affine controller; stateless.
#[derive(Clone, Debug)]
pub struct Linear {
    obs_dim: usize,
    act_dim: usize,
    bias: bool,
    output: Activation,
}

impl Linear {
    /// A controller from `obs_dim` inputs to `act_dim` outputs.
    pub fn new(obs_dim: usize, act_dim: usize, bias: bool, output: Activation) -> Self {
        Linear {
            obs_dim,
            act_dim,
            bias,
            output,
        }
    }
}

impl Policy for Linear {
    fn num_params(&self) -> usize {
        self.act_dim * self.obs_dim + if self.bias { self.act_dim } else { 0 }
    }

    fn reset(&mut self) {}

    #[inline]
    fn act(&mut self, params: &[f64], obs: &[f64], action: &mut [f64]) {
        debug_assert_eq!(params.len(), self.num_params());
        debug_assert_eq!(obs.len(), self.obs_dim);
        let (w, b) = params.split_at(self.act_dim * self.obs_dim);
        for (j, a) in action.iter_mut().enumerate() {
            let row = &w[j * self.obs_dim..(j + 1) * self.obs_dim];
            let mut s: f64 = row.iter().zip(obs).map(|(w, x)| w * x).sum();
            if self.bias {
                s += b[j];
            }
            *a = self.output.apply(s);
        }
    }

    /// ∂y_j/∂W_ji = act′·obs_i, ∂y_j/∂b_j = act′ (act′ = 1, or 1 − y_j² for tanh).
    fn backprop(
        &mut self,
        _params: &[f64],
        obs: &[f64],
        action: &[f64],
        d_action: &[f64],
        d_params: &mut [f64],
    ) {
        debug_assert_eq!(d_params.len(), self.num_params());
        let (dw, db) = d_params.split_at_mut(self.act_dim * self.obs_dim);
        for (j, (&y, &d)) in action.iter().zip(d_action).enumerate() {
            let g = d * self.output.derivative_from_output(y);
            let row = &mut dw[j * self.obs_dim..(j + 1) * self.obs_dim];
            for (w, x) in row.iter_mut().zip(obs) {
                *w += g * x;
            }
            if self.bias {
                db[j] += g;
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn hand_computed_outputs() {
        let mut p = Linear::new(2, 2, true, Activation::Linear);
        let theta = [1.0, 2.0, -1.0, 0.5, 0.25, -0.5];
        let mut y = [0.0; 2];
        p.act(&theta, &[3.0, 4.0], &mut y);
        assert_eq!(y, [1.0 * 3.0 + 2.0 * 4.0 + 0.25, -3.0 + 2.0 - 0.5]);
        let mut t = Linear::new(2, 1, false, Activation::Tanh);
        let mut y1 = [0.0];
        t.act(&[0.5, -0.25], &[1.0, 2.0], &mut y1);
        assert_eq!(y1[0], 0.0f64.tanh());
    }
}
