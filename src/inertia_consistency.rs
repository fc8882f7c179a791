//! Whether a vehicle's measured whole-vehicle inertias agree with its own parts.
//!
//! A vehicle file gives each configuration's inertia `J_Σ` (at the vehicle's centre of mass
//! `C`, frame `B`) as measured or from CAD, and separately the parts: the arms' mass `m_A`,
//! inertia `J_A` and pose on their stops, the payload's mass and position. The parts predict
//! every folded configuration from the unfolded one (`J_Σ = Σ_bodies J_k + m_k (|r_k|² I −
//! r_k r_kᵀ)` about `C`, the central body's `J_B` being what the measured unfolded inertia
//! leaves, [`VehicleParams::derived_vehicle_inertia`]). The two must agree: the folding bounds
//! (`eq:thrustLimitPerArm`, through `ω̇ = J_Σ⁻¹ τ`) and the attitude gains (`eq:inputCost`) use
//! the measured values, while the multibody plant — and any independent rigid-body engine —
//! integrates the parts.
//!
//! The check compares every entry of every configuration's measured tensor with the derived
//! one:
//!
//! - a **moment** `J_kk` is a finding when `|J_kk − Ĵ_kk| > ε_m Ĵ_kk`;
//! - a **product** `J_kl` (`k ≠ l`) is a finding when `|J_kl − Ĵ_kl| > ε_p max_k Ĵ_kk`; it is
//!   a *wrong sign* when, in addition, both exceed that threshold in magnitude with opposite
//!   signs — the mark of a CAD product of inertia `P_xy = +Σ m x y` written where the tensor
//!   entry `J_xy = −Σ m x y` belongs (the source of the experimental vehicle prints `J_Σ,2f`
//!   that way).
//!
//! The default tolerances ([`InertiaTolerance::default`], 5 % each) are above what the
//! experimental vehicle's measurements leave once the sign is right (moments within 3.4 %,
//! the two-arms product within 0.3 %) and far below a sign error (200 %). A central body whose
//! derived inertia is not physical (the measured unfolded inertia smaller than the arms' own
//! contribution) is a finding of its own.
//!
//! `no_std`, no heap: the findings live in a fixed array.

use nalgebra::Matrix3;

use crate::configuration::Configuration;
use crate::scalar::{c, Real};
use crate::vehicle::{field, VehicleParams};

/// Tolerances of the comparison between measured and derived inertias.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct InertiaTolerance<T> {
    /// `ε_m`: relative tolerance of a principal-axis moment `J_kk` (default 0.05).
    pub moment_relative: T,
    /// `ε_p`: tolerance of a product `J_kl`, relative to the largest derived moment (default
    /// 0.05).
    pub product_relative: T,
}

impl<T: Real> Default for InertiaTolerance<T> {
    fn default() -> Self {
        InertiaTolerance {
            moment_relative: c(0.05),
            product_relative: c(0.05),
        }
    }
}

/// What disagrees.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
#[non_exhaustive]
pub enum InertiaDiscrepancy {
    /// A moment `J_kk` off by more than `ε_m`.
    Moment,
    /// A product `J_kl` off by more than `ε_p`, same sign (or too small to have one).
    ProductMagnitude,
    /// A product `J_kl` of the opposite sign to the parts' (a CAD product of inertia written
    /// where the tensor entry belongs).
    ProductSign,
    /// The central body's inertia the measured unfolded inertia leaves after the arms is not
    /// positive definite: no set of parts has these values (`row`, `col` are 0).
    BodyNotPhysical,
}

impl InertiaDiscrepancy {
    /// `moment`, `product_magnitude`, `product_sign` or `body_not_physical`.
    pub const fn name(self) -> &'static str {
        match self {
            InertiaDiscrepancy::Moment => "moment",
            InertiaDiscrepancy::ProductMagnitude => "product_magnitude",
            InertiaDiscrepancy::ProductSign => "product_sign",
            InertiaDiscrepancy::BodyNotPhysical => "body_not_physical",
        }
    }
}

/// One entry of a measured inertia that its parts contradict.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct InertiaFinding<T> {
    /// The configuration whose inertia it is.
    pub configuration: Configuration,
    /// The vehicle-file field of that inertia (e.g. `inertia.two_arms_folded_24_kg_m2`).
    pub field: &'static str,
    /// Row of the entry (0-based: x, y, z).
    pub row: u8,
    /// Column of the entry (0-based).
    pub col: u8,
    /// The file's value, kg m².
    pub measured: T,
    /// The value derived from the parts, kg m² (for [`InertiaDiscrepancy::BodyNotPhysical`]:
    /// the body inertia's smallest principal moment).
    pub derived: T,
    /// What disagrees.
    pub kind: InertiaDiscrepancy,
}

impl<T: Real> core::fmt::Display for InertiaFinding<T> {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        let (m, d) = (
            crate::scalar::to_f64(self.measured),
            crate::scalar::to_f64(self.derived),
        );
        let at = |f: &mut core::fmt::Formatter<'_>| {
            write!(
                f,
                "{}[{}][{}] = {m:.4e} kg m², the parts give {d:.4e}",
                self.field, self.row, self.col
            )
        };
        match self.kind {
            InertiaDiscrepancy::Moment => {
                at(f)?;
                write!(f, ": the moment differs by {:.1} %", 100.0 * (m - d) / d)
            }
            InertiaDiscrepancy::ProductMagnitude => {
                at(f)?;
                write!(f, ": the product of inertia differs")
            }
            InertiaDiscrepancy::ProductSign => {
                at(f)?;
                write!(
                    f,
                    ": the product of inertia has the wrong sign (the tensor entry is \
                     J_xy = -sum m x y; a CAD product P_xy = +sum m x y?)"
                )
            }
            InertiaDiscrepancy::BodyNotPhysical => write!(
                f,
                "{}: the central body's inertia it leaves after the arms has a principal moment \
                 {d:.4e} kg m² <= 0",
                self.field
            ),
        }
    }
}

/// At most this many findings: six distinct entries of five configurations, and the body.
pub const MAX_INERTIA_FINDINGS: usize = 31;

/// The findings of one vehicle, in [`Configuration::ALL`] order, entries row by row.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct InertiaFindings<T> {
    items: [Option<InertiaFinding<T>>; MAX_INERTIA_FINDINGS],
    len: usize,
}

impl<T: Real> InertiaFindings<T> {
    /// No findings.
    pub fn empty() -> Self {
        InertiaFindings {
            items: [None; MAX_INERTIA_FINDINGS],
            len: 0,
        }
    }

    fn push(&mut self, finding: InertiaFinding<T>) {
        if let Some(slot) = self.items.get_mut(self.len) {
            *slot = Some(finding);
            self.len += 1;
        }
    }

    /// Every finding.
    pub fn iter(&self) -> impl Iterator<Item = &InertiaFinding<T>> {
        self.items.iter().take(self.len).flatten()
    }

    /// How many findings.
    pub fn len(&self) -> usize {
        self.len
    }

    /// Whether the measured inertias agree with the parts.
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    /// The first finding, if any.
    pub fn first(&self) -> Option<&InertiaFinding<T>> {
        self.iter().next()
    }
}

/// Compares every measured inertia of `params` with the one its parts give (see the module
/// docs). Valid parameters are expected ([`VehicleParams::validate`]); for others the findings
/// may be incomplete, never a panic.
pub fn inertia_findings<T: Real>(
    params: &VehicleParams<T>,
    tolerance: &InertiaTolerance<T>,
) -> InertiaFindings<T> {
    let mut out = InertiaFindings::empty();
    let (body_lo, _, _) = crate::vehicle::principal_moments(&params.derived_body_inertia());
    if !(body_lo > T::zero()) {
        out.push(InertiaFinding {
            configuration: Configuration::Unfolded,
            field: field::INERTIA_UNFOLDED,
            row: 0,
            col: 0,
            measured: params.inertia.unfolded[(0, 0)],
            derived: body_lo,
            kind: InertiaDiscrepancy::BodyNotPhysical,
        });
        return out;
    }
    for cfg in Configuration::ALL {
        let (Some(measured), Some(derived)) = (
            params.measured_vehicle_inertia(cfg),
            params.derived_vehicle_inertia(cfg),
        ) else {
            continue;
        };
        let fld = VehicleParams::<T>::inertia_field(cfg);
        compare(&mut out, cfg, fld, &measured, &derived, tolerance);
    }
    out
}

fn compare<T: Real>(
    out: &mut InertiaFindings<T>,
    configuration: Configuration,
    field: &'static str,
    measured: &Matrix3<T>,
    derived: &Matrix3<T>,
    tolerance: &InertiaTolerance<T>,
) {
    let largest = (0..3).fold(T::zero(), |m, k| m.larger(derived[(k, k)].abs()));
    let product_threshold = tolerance.product_relative * largest;
    for row in 0..3 {
        for col in row..3 {
            let (m, d) = (measured[(row, col)], derived[(row, col)]);
            let off = (m - d).abs();
            let kind = if row == col {
                if !(off <= tolerance.moment_relative * d.abs()) {
                    Some(InertiaDiscrepancy::Moment)
                } else {
                    None
                }
            } else if !(off <= product_threshold) {
                let opposite =
                    m * d < T::zero() && m.abs() > product_threshold && d.abs() > product_threshold;
                Some(if opposite {
                    InertiaDiscrepancy::ProductSign
                } else {
                    InertiaDiscrepancy::ProductMagnitude
                })
            } else {
                None
            };
            if let Some(kind) = kind {
                out.push(InertiaFinding {
                    configuration,
                    field,
                    row: row as u8,
                    col: col as u8,
                    measured: m,
                    derived: d,
                    kind,
                });
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn findings(p: &VehicleParams<f64>) -> InertiaFindings<f64> {
        inertia_findings(p, &InertiaTolerance::default())
    }

    #[test]
    fn the_embedded_vehicle_agrees_with_its_parts() {
        let f = findings(&VehicleParams::experimental());
        assert!(f.is_empty(), "{:?}", f.first());
    }

    #[test]
    fn the_source_s_cad_product_of_inertia_is_a_wrong_sign_in_both_pairs() {
        // The two-arms inertia as the source prints it: I_xy = −1.07e-3 for arms 2 and 4.
        let mut p = VehicleParams::<f64>::experimental();
        for j in [
            &mut p.inertia.two_arms_folded_24,
            &mut p.inertia.two_arms_folded_13,
        ] {
            j[(0, 1)] = -j[(0, 1)];
            j[(1, 0)] = -j[(1, 0)];
        }
        let f = findings(&p);
        let found: Vec<_> = f.iter().collect();
        assert_eq!(found.len(), 2, "{found:?}");
        for (x, cfg) in found.iter().zip([
            Configuration::TwoArmsFolded24,
            Configuration::TwoArmsFolded13,
        ]) {
            assert_eq!(x.configuration, cfg);
            assert_eq!(x.kind, InertiaDiscrepancy::ProductSign);
            assert_eq!((x.row, x.col), (0, 1));
            assert_eq!(x.field, VehicleParams::<f64>::inertia_field(cfg));
            // The parts give ±1.068e-3, the file the opposite.
            assert!((x.derived.abs() - 1.068e-3).abs() < 1e-6, "{}", x.derived);
            assert!((x.measured + x.derived).abs() < 1e-5);
        }
    }

    #[test]
    fn a_moment_beyond_the_tolerance_is_named_with_both_values() {
        let mut p = VehicleParams::<f64>::experimental();
        // J_4f,zz is 3.0 % below the parts (3.52e-3 vs 3.628e-3): within 5 %, out at 2 %.
        let tight = InertiaTolerance {
            moment_relative: 0.02,
            ..InertiaTolerance::default()
        };
        let f = inertia_findings(&p, &tight);
        let zz = f
            .iter()
            .find(|x| x.configuration == Configuration::FourArmsFolded && x.row == 2)
            .expect("J_4f,zz outside 2 %");
        assert_eq!(zz.kind, InertiaDiscrepancy::Moment);
        assert_eq!((zz.measured, zz.col), (3.52e-3, 2));
        assert!((zz.derived - 3.628e-3).abs() < 1e-6, "{}", zz.derived);
        // A 10 % error in a measured moment is found at the default tolerance.
        p.inertia.four_arms_folded[(1, 1)] *= 1.1;
        let f = findings(&p);
        assert_eq!(f.len(), 1);
        let x = f.first().unwrap();
        assert_eq!((x.kind, x.row, x.col), (InertiaDiscrepancy::Moment, 1, 1));
        assert!(format!("{x}").contains("inertia.four_arms_folded_kg_m2[1][1]"));
    }

    #[test]
    fn the_authors_payload_approximation_is_below_the_parallel_axis_moments() {
        let mut p = VehicleParams::<f64>::experimental();
        let pl = p.payload.as_mut().unwrap();
        pl.vehicle_inertia = p.inertia.two_arms_folded_24
            + Matrix3::from_diagonal(&nalgebra::Vector3::new(1e-3, 1e-3, 0.0));
        let f = findings(&p);
        let moments: Vec<_> = f
            .iter()
            .filter(|x| x.configuration == Configuration::TwoArmsFolded24Payload)
            .map(|x| (x.row, x.kind, (x.measured - x.derived) / x.derived))
            .collect();
        assert_eq!(moments.len(), 2, "{moments:?}");
        for (_, kind, rel) in moments {
            assert_eq!(kind, InertiaDiscrepancy::Moment);
            assert!((-0.13..-0.08).contains(&rel), "{rel}");
        }
    }

    #[test]
    fn a_body_left_without_inertia_is_one_finding() {
        let mut p = VehicleParams::<f64>::experimental();
        p.inertia.unfolded = Matrix3::from_diagonal(&nalgebra::Vector3::new(1e-4, 1e-4, 2e-4));
        let f = findings(&p);
        assert_eq!(f.len(), 1);
        assert_eq!(f.first().unwrap().kind, InertiaDiscrepancy::BodyNotPhysical);
    }
}
