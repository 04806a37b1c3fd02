//! The parts of the double-DQN update that both backends compute, as scalar functions (SPEC §6):
//! the target `y = r + γ^k (1 − terminal) · Q_next`, the Huber loss of `Q(s, a) − y` and its
//! gradient, DQfD's large-margin loss on a demonstration's Q-values, and the scale of global
//! gradient-norm clipping. The native backend calls them; the
//! libtorch backend computes the same in tensor form (it runs on CUDA too), and the tests check
//! both backends' steps against a reference built from these functions.
//!
//! A truncated episode (step 320) is not terminal: its target bootstraps like any other step.

/// The TD target of one transition: `reward + (1 − terminal) · next · discount`, where `next`
/// is the mixed target value of the next state's greedy actions and `discount = γ^k`.
pub fn target(reward: f32, terminal: f32, discount: f32, next: f32) -> f32 {
    reward + (1.0 - terminal) * next * discount
}

/// The Huber loss of a TD error `d`: `½ d²` within `δ`, `δ (|d| − ½ δ)` beyond.
pub fn huber(d: f32, delta: f32) -> f32 {
    if d.abs() < delta { 0.5 * d * d } else { delta * (d.abs() - 0.5 * delta) }
}

/// The Huber loss's derivative at `d`: `d` clamped to `[−δ, δ]`.
pub fn huber_grad(d: f32, delta: f32) -> f32 {
    d.clamp(-delta, delta)
}

/// DQfD's large-margin loss of one UAV's Q-values `row` on a demonstration whose action is
/// `a_e`: `max_a [Q(a) + margin · (a ≠ a_E)] − Q(a_E)`, ≥ 0 and 0 once `Q(a_E)` leads every
/// other action by the margin; with the action that attains the max (the first, as
/// libtorch's `max`). Its gradient is +1 on that action's Q-value and −1 on `Q(a_E)`.
pub fn margin_loss(row: &[f32], a_e: usize, margin: f32) -> (f32, usize) {
    let lifted = |a: usize| row[a] + if a == a_e { 0.0 } else { margin };
    let best = (1..row.len()).fold(0, |k, j| if lifted(j) > lifted(k) { j } else { k });
    (lifted(best) - row[a_e], best)
}

/// The factor that global-norm clipping multiplies the gradient by: `clip / norm` when the
/// norm exceeds `clip`, else 1 (and always 1 for `clip = 0`, no clipping).
pub fn clip_scale(norm: f64, clip: f64) -> f64 {
    if clip > 0.0 && norm > clip { clip / norm } else { 1.0 }
}

/// The index of the first maximum of `row` (libtorch's `argmax`): the greedy action.
pub fn first_argmax(row: &[f32]) -> usize {
    (1..row.len()).fold(0, |k, j| if row[j] > row[k] { j } else { k })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn huber_is_quadratic_then_linear_and_its_gradient_clamps() {
        assert_eq!(huber(0.5, 1.0), 0.125);
        assert_eq!(huber(-3.0, 1.0), 2.5);
        assert_eq!(huber_grad(0.5, 1.0), 0.5);
        assert_eq!(huber_grad(-3.0, 1.0), -1.0);
        assert_eq!(target(1.0, 0.0, 0.9, 20.0), 19.0);
        assert_eq!(target(2.0, 1.0, 0.9, 20.0), 2.0);
        assert_eq!(clip_scale(20.0, 10.0), 0.5);
        assert_eq!(clip_scale(5.0, 10.0), 1.0);
        assert_eq!(clip_scale(5.0, 0.0), 1.0);
        assert_eq!(first_argmax(&[1.0, 3.0, 3.0, 2.0]), 1);
        // The demonstration's action 0 trails action 1 by 2, plus the margin 0.5.
        assert_eq!(margin_loss(&[1.0, 3.0, 2.0], 0, 0.5), (2.5, 1));
        // Leading by more than the margin: no loss, the max is the demonstration's own action.
        assert_eq!(margin_loss(&[4.0, 3.0, 2.0], 0, 0.5), (0.0, 0));
        // Leading by less than the margin: the loss is what is missing.
        assert_eq!(margin_loss(&[3.25, 3.0, 2.0], 0, 0.5), (0.25, 1));
    }
}
