//! The attitude's step on the rotation group: Runge–Kutta–Munthe-Kaas of order 4 (RKMK4;
//! H. Munthe-Kaas, "High order Runge–Kutta methods on manifolds", Appl. Numer. Math. 29
//! (1999) 115–127; Hairer, Lubich, Wanner, *Geometric Numerical Integration*, 2nd ed.,
//! Springer 2006, §IV.8.2).
//!
//! **The chart.** Over one step from `R_0 = R^{EB}(t_0)` the attitude is written
//! `R(t) = R_0 exp([θ(t)]×)`, `θ(t_0) = 0`, and the body rate `ω` (frame `B`, the kinematics
//! `Ṙ = R [ω]×`) becomes an equation in the vector space of `θ`:
//!
//! ```text
//! θ̇ = dexp⁻¹_{−θ}(ω) = J_r(θ)⁻¹ ω = ω + ½ θ × ω + (1/12) θ × (θ × ω) + O(|θ|⁴ |ω|)
//! ```
//!
//! (`J_r` the right Jacobian of `exp`, the series `Σ_k (−1)^k B_k / k! ad_θ^k` with the
//! Bernoulli numbers `B_0 = 1`, `B_1 = −½`, `B_2 = 1/6`, `B_3 = 0`). Classical RK4 on
//! `(θ, p, v, ω, β, β̇)` — every other coordinate lives in a vector space, where RKMK is the
//! classical method — is RKMK4: stage `j` evaluates the dynamics at `R_0 exp([θ_j]×)` with
//! `θ_1 = 0`, `θ_2 = (h/2) k_1`, `θ_3 = (h/2) k_2`, `θ_4 = h k_3`, its `θ`-slope is
//! `k_j = dexp⁻¹(θ_j, ω_j)`, and the step ends at `R_0 exp([h (k_1 + 2 k_2 + 2 k_3 + k_4)/6]×)`.
//! Truncating `dexp⁻¹` after the `ad^q` term keeps order `p` when `q ≥ p − 2` (HLW IV.8.2):
//! for order 4 the series above, through `B_2`, is enough (the next term, `B_4`, is
//! `O(|θ|⁴ |ω|)`). It is also needed: without it the observed order is 3.00
//! (`tests/simulation.rs`, `the_attitude_converges_at_fourth_order_in_the_step`, measured with
//! the term removed).
//!
//! **Why this scheme.** What the simulator did before was the same four stages with
//! `k_j = ω_j`, dropping the commutator `½ θ × ω`: RKMK with `q = 0`, second order in the
//! attitude: with free hinges at `|ω| = 5 rad/s`, h = 1 ms, energy drifted 1.2e-9 and
//! angular momentum 8.2e-7 relative in 1 s (now 9.2e-13 and 9.0e-13; `tests/simulation.rs`).
//! RKMK4 adds two cross products per stage to the four
//! evaluations of the multibody dynamics (1–7 µs per step, `benches/README.md`), so it costs
//! nothing measurable; its stages stay exactly where they were, so the stop logic inside each
//! evaluation and the impact resolution at the end of the step are untouched. It stays on the
//! group: every stage attitude and the result are exact unit quaternions (`exp` of a vector),
//! with no normalisation. The alternatives: RK4 on the quaternion's four components is also
//! fourth order, but its stages leave the unit sphere (the dynamics would see a rotation
//! matrix that is not orthogonal unless each stage is projected) and the end needs a
//! normalisation, a projection that is not part of the method; Crouch–Grossman methods need
//! five stages for order 4 (Owren, Marthinsen, "Runge–Kutta methods adapted to manifolds and
//! based on rigid frames", BIT 39 (1999) 116–142), one more evaluation of the dynamics per
//! step. None of them is symplectic: energy and angular momentum are conserved only to the
//! method's `O(h⁴)` (measured in `tests/simulation.rs`).

use nalgebra::Vector3;

/// `θ̇ = J_r(θ)⁻¹ ω ≈ ω + ½ θ × ω + (1/12) θ × (θ × ω)`: the rate of the chart coordinate
/// `θ` of `R = R_0 exp([θ]×)` for the body rate `ω` (frame `B`), the `dexp⁻¹` series through
/// the `B_2` term (see the module docs; exact to `O(|θ|⁴ |ω|)`).
pub(super) fn chart_rate(theta: &Vector3<f64>, omega: &Vector3<f64>) -> Vector3<f64> {
    let once = theta.cross(omega);
    omega + once * 0.5 + theta.cross(&once) / 12.0
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Rotation3;

    /// The body rate of `t ↦ exp([θ + t θ̇]×)` at `t = 0`, by central differences.
    fn body_rate(theta: &Vector3<f64>, theta_dot: &Vector3<f64>) -> Vector3<f64> {
        let eps = 1e-6;
        let r = |t: f64| Rotation3::from_scaled_axis(theta + theta_dot * t).into_inner();
        let r_dot = (r(eps) - r(-eps)) / (2.0 * eps);
        let w = r(0.0).transpose() * r_dot;
        Vector3::new(
            w[(2, 1)] - w[(1, 2)],
            w[(0, 2)] - w[(2, 0)],
            w[(1, 0)] - w[(0, 1)],
        ) / 2.0
    }

    #[test]
    fn the_chart_rate_reproduces_the_body_rate_to_fourth_order_in_the_angle() {
        let omega = Vector3::new(0.3, -1.1, 0.7);
        let dir = Vector3::new(-0.6, 0.2, 0.9).normalize();
        let mut last = f64::NAN;
        for k in 0..4 {
            let size = 0.2 / 2f64.powi(k);
            let theta = dir * size;
            let err = (body_rate(&theta, &chart_rate(&theta, &omega)) - omega).norm();
            // The B_4 term is (−1/720) |θ|⁴ ω⊥-sized: a ratio of 16 per halving.
            assert!(err < 2e-3 * size.powi(4) + 1e-9, "|θ| = {size}: {err:e}");
            if k > 0 && k < 3 {
                let ratio = last / err;
                assert!((12.0..20.0).contains(&ratio), "ratio {ratio}");
            }
            last = err;
        }
        // Without the commutators (the old step) the error is first order in |θ|.
        let theta = dir * 0.1;
        let err = (body_rate(&theta, &omega) - omega).norm();
        assert!(err > 1e-2, "{err:e}");
    }
}
