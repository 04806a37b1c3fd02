//! Adam (Kingma & Ba 2015) over a network's named parameters, with its state exposed so that a
//! checkpoint can save and restore it exactly (libtorch's optimisers through tch cannot).
//!
//! `m ← β₁ m + (1 − β₁) g`, `v ← β₂ v + (1 − β₂) g²`,
//! `p ← p − lr · (m / (1 − β₁ᵗ)) / (√(v / (1 − β₂ᵗ)) + ε)`, as in `torch.optim.Adam`.

use tch::{Kind, Tensor};

/// Adam state: first and second moments per parameter (same order as the parameters given).
#[derive(Debug)]
pub struct Adam {
    /// Learning rate.
    pub lr: f64,
    beta1: f64,
    beta2: f64,
    eps: f64,
    /// Updates taken.
    pub step: i64,
    names: Vec<String>,
    m: Vec<Tensor>,
    v: Vec<Tensor>,
}

impl Adam {
    /// Zero moments for `params` (name, tensor), in that order.
    pub fn new(params: &[(String, Tensor)], lr: f64, beta1: f64, beta2: f64, eps: f64) -> Self {
        let names = params.iter().map(|(n, _)| n.clone()).collect();
        let m = params.iter().map(|(_, p)| p.zeros_like().detach()).collect();
        let v = params.iter().map(|(_, p)| p.zeros_like().detach()).collect();
        Self { lr, beta1, beta2, eps, step: 0, names, m, v }
    }

    /// Global L2 norm of the gradients of `params`.
    pub fn grad_norm(params: &[(String, Tensor)]) -> f64 {
        let mut total = 0.0;
        for (_, p) in params {
            let g = p.grad();
            if g.defined() {
                total += g.pow_tensor_scalar(2).sum(Kind::Double).double_value(&[]);
            }
        }
        total.sqrt()
    }

    /// One update of `params` from their gradients, scaled by `grad_scale` (for clipping).
    pub fn update(&mut self, params: &[(String, Tensor)], grad_scale: f64) {
        self.step += 1;
        tch::no_grad(|| {
            let t = self.step.min(i32::MAX as i64) as i32;
            for ((_, p), (m, v)) in params.iter().zip(self.m.iter_mut().zip(self.v.iter_mut())) {
                let g = p.grad();
                if !g.defined() {
                    continue;
                }
                let (bc1, bc2) = (1.0 - self.beta1.powi(t), 1.0 - self.beta2.powi(t));
                let g = if grad_scale != 1.0 { g * grad_scale } else { g };
                let _ = m.g_mul_scalar_(self.beta1);
                let _ = m.g_add_(&(&g * (1.0 - self.beta1)));
                let _ = v.g_mul_scalar_(self.beta2);
                let _ = v.g_add_(&(&g * &g * (1.0 - self.beta2)));
                let denom = (&*v / bc2).sqrt() + self.eps;
                let mut p = p.shallow_clone();
                let _ = p.g_sub_(&(&*m / &denom * (self.lr / bc1)));
            }
        });
    }

    /// The moments as named tensors (`m.<param>`, `v.<param>`), for a checkpoint.
    pub fn state(&self) -> Vec<(String, Tensor)> {
        let mut out = Vec::new();
        for (n, (m, v)) in self.names.iter().zip(self.m.iter().zip(&self.v)) {
            out.push((format!("m.{n}"), m.shallow_clone()));
            out.push((format!("v.{n}"), v.shallow_clone()));
        }
        out
    }

    /// Restores the moments from [`Self::state`]'s tensors; `Err` names a missing or misshapen one.
    pub fn load_state(&mut self, tensors: &[(String, Tensor)], step: i64) -> Result<(), String> {
        let find = |k: &str| tensors.iter().find(|(n, _)| n == k).map(|(_, t)| t);
        for (n, (m, v)) in self.names.iter().zip(self.m.iter_mut().zip(self.v.iter_mut())) {
            for (prefix, dst) in [("m", m), ("v", v)] {
                let key = format!("{prefix}.{n}");
                let src = find(&key).ok_or_else(|| format!("optimiser state lacks `{key}`"))?;
                if src.size() != dst.size() {
                    return Err(format!(
                        "optimiser state `{key}` has shape {:?}, expected {:?}",
                        src.size(),
                        dst.size()
                    ));
                }
                tch::no_grad(|| dst.copy_(src));
            }
        }
        self.step = step;
        Ok(())
    }

    /// Zeroes the gradients of `params`.
    pub fn zero_grad(params: &mut [(String, Tensor)]) {
        for (_, p) in params.iter_mut() {
            p.zero_grad();
        }
    }
}
