//! The mixer `M`: propeller thrusts to total thrust along `z_B` and body torque
//! (`eq:mappingDef`, columns as in `sec:indivThrustComp`).
//!
//! ```text
//! [f_Σ; τ^B] = M u,   u = (f_1, f_2, f_3, f_4)
//! M_{f_Σ}[i] = z_{A_i}^B · z_B^B
//! M_τ[i]     = S(d_{P_iC}^B) z_{A_i}^B + κ_i z_{A_i}^B,   κ_i = (−1)^i κ^{±}
//! ```
//!
//! with `κ⁺` for a forward (unfolded-arm) propeller and `κ⁻` for a reversed (folded-arm) one
//! (`eq:thrustToTorque`). Unfolded this is `eq:unfoldedMmixer`, arms 2 and 4 folded
//! `eq:twoArmsFoldedMixer`, all folded `eq:fourArmsFoldedMixer` (whose first row is zero).

use nalgebra::{Matrix3, Matrix3x4, Matrix4, Matrix4x3, RowVector4, SMatrix};

use crate::geometry::Geometry;
use crate::scalar::{c, Real};
use crate::vehicle::PropellerParams;

/// The mixer of one configuration and the per-propeller torque coefficients it was built with.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Mixer<T> {
    /// `M` (4×4): rows `f_Σ` (N), `τ_x, τ_y, τ_z` (N m, frame `B`, about `C`); columns are the
    /// propellers.
    pub matrix: Matrix4<T>,
    /// `κ_i = (−1)^i κ^±`: signed reaction-torque coefficient of each propeller, m.
    pub kappa: [T; 4],
}

impl<T: Real> Mixer<T> {
    /// Builds `M` from the geometry; folded arms' propellers spin in reverse (`κ⁻`).
    pub fn from_geometry(geometry: &Geometry<T>, propeller: &PropellerParams<T>) -> Self {
        let mut matrix = Matrix4::zeros();
        let mut kappa = [T::zero(); 4];
        for i in 0..4 {
            let magnitude = if geometry.fold_pattern.is_folded(i) {
                propeller.kappa_reverse
            } else {
                propeller.kappa_forward
            };
            // (−1)^i with the paper's 1-based i: negative for propellers 1 and 3.
            kappa[i] = if i % 2 == 0 { -magnitude } else { magnitude };
            let z = geometry.thrust_axis(i);
            let torque = geometry.propeller_from_vehicle_com(i).cross(&z) + z * kappa[i];
            matrix[(0, i)] = z.z;
            for r in 0..3 {
                matrix[(r + 1, i)] = torque[r];
            }
        }
        Mixer { matrix, kappa }
    }

    /// `M_{f_Σ}` (1×4).
    pub fn thrust_row(&self) -> RowVector4<T> {
        self.matrix.row(0).into_owned()
    }

    /// `M_τ` (3×4), the torque rows.
    pub fn torque_rows(&self) -> Matrix3x4<T> {
        self.matrix.fixed_rows::<3>(1).into_owned()
    }

    /// `M⁻¹`, or `None` when `M` is singular or so ill-conditioned that its inverse is
    /// meaningless in `T` (reciprocal 1-norm condition number below `100 ε`).
    pub fn inverse(&self) -> Option<Matrix4<T>> {
        let inv = self.matrix.try_inverse()?;
        well_conditioned(norm1(&self.matrix) * norm1(&inv)).then_some(inv)
    }

    /// `M_τ⁺ = M_τᵀ (M_τ M_τᵀ)⁻¹` (4×3): the minimum-norm thrusts for a torque; `None` when the
    /// torque rows are rank deficient.
    pub fn torque_pseudoinverse(&self) -> Option<Matrix4x3<T>> {
        let mt = self.torque_rows();
        let gram: Matrix3<T> = mt * mt.transpose();
        let gram_inv = gram.try_inverse()?;
        let scale = mt.iter().fold(T::zero(), |m, x| m.max(x.abs()));
        // cond(M_τ) ≈ cond(M_τ M_τᵀ)^{1/2}: the same threshold as for the full inverse.
        let cond = norm1(&gram) * norm1(&gram_inv);
        (scale > T::zero() && well_conditioned(cond.sqrt())).then(|| mt.transpose() * gram_inv)
    }
}

/// The generalised cross product of the three rows of a 3×4 matrix: the vector of signed 3×3
/// minors `n_j = (−1)^j det(m without column j)`, orthogonal to every row (`m n = 0`), and
/// with `r · n = det [r; m]` for any row `r`. Closed form (no LU, no panic path).
pub(crate) fn cofactors<T: Real>(m: &nalgebra::Matrix3x4<T>) -> nalgebra::Vector4<T> {
    let minor = |skip: usize| {
        let cols: [usize; 3] = match skip {
            0 => [1, 2, 3],
            1 => [0, 2, 3],
            2 => [0, 1, 3],
            _ => [0, 1, 2],
        };
        Matrix3::from_fn(|i, j| m[(i, cols[j])]).determinant()
    };
    nalgebra::Vector4::new(minor(0), -minor(1), minor(2), -minor(3))
}

fn well_conditioned<T: Real>(condition: T) -> bool {
    condition.is_finite() && condition * T::default_epsilon() * c(100.0) < T::one()
}

/// Induced 1-norm (largest column sum of magnitudes).
fn norm1<T: Real, const N: usize>(m: &SMatrix<T, N, N>) -> T {
    m.column_iter().fold(T::zero(), |acc, col| {
        acc.max(col.iter().fold(T::zero(), |s, x| s + x.abs()))
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::configuration::{Configuration, FoldPattern};
    use crate::vehicle::VehicleParams;

    fn mixer(cfg: Configuration) -> Mixer<f64> {
        let p = VehicleParams::experimental();
        Mixer::from_geometry(&Geometry::new(&p, cfg.fold_pattern()), &p.propeller)
    }

    #[test]
    fn unfolded_mixer_has_the_structure_of_eq_unfolded_mixer() {
        // eq:unfoldedMmixer with l/2 = 0.1202 (roll) and 0.1204 (pitch), κ⁺ = 0.0172.
        let m = mixer(Configuration::Unfolded).matrix;
        let expected = Matrix4::new(
            1.0, 1.0, 1.0, 1.0, //
            -0.1202, -0.1202, 0.1202, 0.1202, //
            -0.1204, 0.1204, 0.1204, -0.1204, //
            -0.0172, 0.0172, -0.0172, 0.0172,
        );
        assert!((m - expected).abs().max() < 5e-5, "{m}");
    }

    #[test]
    fn four_arms_mixer_has_a_zero_thrust_row_and_the_sign_pattern_of_eq_four_arms() {
        let m = mixer(Configuration::FourArmsFolded);
        assert!(m.thrust_row().abs().max() < 1e-15);
        assert!(m.inverse().is_none());
        let t = m.torque_rows();
        // eq:fourArmsFoldedMixer: rows (p_x, p_x, −p_x, −p_x), (p_y, −p_y, −p_y, p_y),
        // (p_z, −p_z, p_z, −p_z).
        let (px, py, pz) = (t[(0, 0)], t[(1, 0)], t[(2, 0)]);
        let expected = Matrix3x4::new(
            px, px, -px, -px, //
            py, -py, -py, py, //
            pz, -pz, pz, -pz,
        );
        assert!((t - expected).abs().max() < 1e-12, "{t}");
        assert!(px.abs() > 1e-3 && py.abs() > 1e-3 && pz.abs() > 1e-3);
        let pinv = m.torque_pseudoinverse().expect("torque rows have rank 3");
        assert!((t * pinv - Matrix3::identity()).abs().max() < 1e-12);
    }

    #[test]
    fn cofactors_are_orthogonal_to_the_rows_and_give_the_determinant() {
        let m = Matrix4::<f64>::new(
            2.0, -1.0, 0.5, 3.0, 1.0, 4.0, -2.0, 0.0, 0.0, 1.0, 1.0, -1.0, 3.0, 0.0, 2.0, 1.0,
        );
        let lower = nalgebra::Matrix3x4::from_fn(|i, j| m[(i + 1, j)]);
        let n = cofactors(&lower);
        assert!((lower * n).amax() < 1e-12);
        assert!(((m.row(0) * n)[0] - m.determinant()).abs() < 1e-12);
    }

    #[test]
    fn mirrored_two_arms_mixer_is_invertible() {
        let m = mixer(Configuration::TwoArmsFolded13);
        assert_eq!(m.thrust_row(), RowVector4::new(0.0, 1.0, 0.0, 1.0));
        let inv = m.inverse().expect("invertible");
        assert!((m.matrix * inv - Matrix4::identity()).abs().max() < 1e-12);
    }

    #[test]
    fn a_vehicle_whose_propellers_cannot_yaw_has_a_singular_unfolded_mixer() {
        let mut p = VehicleParams::<f64>::experimental();
        p.propeller.kappa_forward = 1e-18;
        let m = Mixer::from_geometry(&Geometry::new(&p, FoldPattern::UNFOLDED), &p.propeller);
        assert!(m.inverse().is_none());
    }
}
