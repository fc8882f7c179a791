//! The vehicle model: every configuration's geometry, mixer and folding bounds, derived from
//! one [`VehicleParams`].
//!
//! Building a [`VehicleModel`] validates the parameters and checks that every mixer that must
//! be invertible is, so a model that exists can be used without further checks. The
//! construction allocates nothing and runs in the `no_std` core: a flight controller can
//! rebuild it (in `f32`) after a payload change.

use nalgebra::{Matrix3, Matrix4, Matrix4x3};

use crate::arm_swing::ArmSwing;
use crate::configuration::Configuration;
use crate::folding_bounds::{FoldingBoundSettings, FoldingBounds};
use crate::geometry::Geometry;
use crate::mixer::Mixer;
use crate::scalar::Real;
use crate::validation::{derived_finite, ParameterError, Problem};
use crate::vehicle::{field, VehicleParams};

/// Why a model could not be built.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum ModelError {
    /// A parameter failed validation.
    Parameter(ParameterError),
    /// The mixer `M` of a configuration that must hover is singular (or numerically so).
    SingularMixer {
        /// The configuration.
        configuration: Configuration,
        /// `|det M|`, to show how singular it is.
        determinant: f64,
    },
    /// The torque rows `M_τ` of a configuration do not have full rank 3: some torque axis
    /// cannot be controlled.
    SingularTorqueMap {
        /// The configuration.
        configuration: Configuration,
    },
}

impl From<ParameterError> for ModelError {
    fn from(e: ParameterError) -> Self {
        ModelError::Parameter(e)
    }
}

impl core::fmt::Display for ModelError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self {
            ModelError::Parameter(e) => e.fmt(f),
            ModelError::SingularMixer {
                configuration,
                determinant,
            } => write!(
                f,
                "configuration {configuration}: mixer M is singular (|det M| = {determinant:e}); \
                 the propellers cannot produce every thrust and torque there"
            ),
            ModelError::SingularTorqueMap { configuration } => write!(
                f,
                "configuration {configuration}: torque rows of the mixer have rank < 3; \
                 some torque axis cannot be controlled"
            ),
        }
    }
}

impl core::error::Error for ModelError {
    fn source(&self) -> Option<&(dyn core::error::Error + 'static)> {
        match self {
            ModelError::Parameter(e) => Some(e),
            _ => None,
        }
    }
}

/// `det M` of a 4×4 matrix by cofactor expansion along the first row (closed form: no LU, no
/// panic path).
fn determinant4<T: Real>(m: &Matrix4<T>) -> T {
    let lower = nalgebra::Matrix3x4::from_fn(|i, j| m[(i + 1, j)]);
    let row = nalgebra::RowVector4::from_fn(|_, j| m[(0, j)]);
    (row * crate::mixer::cofactors(&lower))[0]
}

/// Everything derived for one configuration.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ConfigurationModel<T> {
    /// Which configuration.
    pub configuration: Configuration,
    /// Positions and orientations of the bodies.
    pub geometry: Geometry<T>,
    /// `J_Σ`: the measured whole-vehicle inertia at `C`, frame `B`, kg m².
    pub vehicle_inertia: Matrix3<T>,
    /// `M`.
    pub mixer: Mixer<T>,
    /// `M⁻¹` where `M` is invertible (every configuration but four arms folded).
    pub mixer_inverse: Option<Matrix4<T>>,
    /// `M_τ⁺` (4×3), the minimum-norm thrusts for a torque.
    pub torque_pseudoinverse: Matrix4x3<T>,
    /// `G` (thrust space) and the raw hinge torques.
    pub folding_bounds: FoldingBounds<T>,
}

impl<T: Real> ConfigurationModel<T> {
    /// Derives one configuration's model. The parameters must already be valid
    /// ([`VehicleParams::validate`]); `None` is returned for the payload configuration of a
    /// vehicle without payload.
    pub fn new(
        params: &VehicleParams<T>,
        configuration: Configuration,
        settings: &FoldingBoundSettings,
    ) -> Result<Option<Self>, ModelError> {
        let pattern = configuration.fold_pattern();
        let geometry = if configuration.holds_payload() {
            match &params.payload {
                Some(p) => Geometry::with_payload(params, pattern, p),
                None => return Ok(None),
            }
        } else {
            Geometry::new(params, pattern)
        };
        // Validated parameters have a positive-definite inertia for every configuration.
        let Some(vehicle_inertia) = params.vehicle_inertia(configuration) else {
            return Ok(None);
        };
        let mixer = Mixer::from_geometry(&geometry, &params.propeller);
        let mixer_inverse = mixer.inverse();
        if configuration.requires_invertible_mixer() && mixer_inverse.is_none() {
            return Err(ModelError::SingularMixer {
                configuration,
                determinant: crate::scalar::to_f64(determinant4(&mixer.matrix).abs()),
            });
        }
        let torque_pseudoinverse = mixer
            .torque_pseudoinverse()
            .ok_or(ModelError::SingularTorqueMap { configuration })?;
        let inertia_field = VehicleParams::<T>::inertia_field(configuration);
        let folding_bounds =
            FoldingBounds::new(params, &geometry, &mixer, &vehicle_inertia, settings).ok_or(
                ModelError::Parameter(ParameterError::new(
                    inertia_field,
                    vehicle_inertia.determinant(),
                    Problem::NotPositiveDefinite,
                )),
            )?;
        // Inputs of valid-looking magnitudes can still overflow on the way (an inertia of
        // 1e300 kg m², a mass of 1e308 kg): every derived quantity must be finite.
        derived_finite(field::PROPELLER_FROM_ARM_COM, mixer.matrix.iter())?;
        derived_finite(inertia_field, folding_bounds.thrust_space.iter())?;
        derived_finite(inertia_field, folding_bounds.hinge_torque.iter())?;
        derived_finite(inertia_field, torque_pseudoinverse.iter())?;
        derived_finite(
            field::BODY_MASS,
            [geometry.total_mass * params.gravity].iter(),
        )?;
        if let Some(inv) = &mixer_inverse {
            derived_finite(field::PROPELLER_FROM_ARM_COM, inv.iter())?;
            derived_finite(inertia_field, folding_bounds.command_space(inv).iter())?;
        }
        Ok(Some(ConfigurationModel {
            configuration,
            geometry,
            vehicle_inertia,
            mixer,
            mixer_inverse,
            torque_pseudoinverse,
            folding_bounds,
        }))
    }

    /// `W = G M⁻¹` (`eq:foldingLimitIneqs`) where `M` is invertible.
    pub fn command_space_folding_bounds(&self) -> Option<Matrix4<T>> {
        self.mixer_inverse
            .map(|inv| self.folding_bounds.command_space(&inv))
    }
}

/// The model of every configuration of one vehicle.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct VehicleModel<T> {
    /// The parameters the model was derived from (validated).
    pub params: VehicleParams<T>,
    /// Settings used for the folding bounds.
    pub settings: FoldingBoundSettings,
    configurations: [Option<ConfigurationModel<T>>; 5],
    /// One arm's swing about its hinge (the approach law of a two-arms unfold), derived once.
    pub arm_swing: ArmSwing<T>,
}

impl<T: Real> VehicleModel<T> {
    /// Validates `params` and derives every configuration with the paper's folding-bound model.
    pub fn new(params: VehicleParams<T>) -> Result<Self, ModelError> {
        Self::with_settings(params, FoldingBoundSettings::default())
    }

    /// Validates `params` and derives every configuration.
    pub fn with_settings(
        params: VehicleParams<T>,
        settings: FoldingBoundSettings,
    ) -> Result<Self, ModelError> {
        params.validate()?;
        let arm_swing = ArmSwing::new(&params)?;
        let mut configurations = [None; 5];
        for cfg in Configuration::ALL {
            configurations[cfg.index()] = ConfigurationModel::new(&params, cfg, &settings)?;
        }
        Ok(VehicleModel {
            params,
            settings,
            arm_swing,
            configurations,
        })
    }

    /// The paper's experimental vehicle.
    pub fn experimental() -> Self {
        // The embedded parameters are valid; this is covered by a unit test.
        match Self::new(VehicleParams::experimental()) {
            Ok(m) => m,
            Err(_) => unreachable!("the embedded experimental vehicle is valid"),
        }
    }

    /// One configuration's model; `None` only for the payload configuration of a vehicle
    /// without payload.
    pub fn configuration(&self, configuration: Configuration) -> Option<&ConfigurationModel<T>> {
        self.configurations[configuration.index()].as_ref()
    }

    /// Where the measured inertias the model uses disagree with the vehicle's parts, at the
    /// default tolerances ([`crate::inertia_consistency`]); empty for a consistent vehicle.
    /// Derived on demand (the model does not store it).
    pub fn inertia_findings(&self) -> crate::inertia_consistency::InertiaFindings<T> {
        crate::inertia_consistency::inertia_findings(
            &self.params,
            &crate::inertia_consistency::InertiaTolerance::default(),
        )
    }

    /// Adopts changed parameters (a payload's mass and offset, an estimated inertia) and
    /// re-derives `configuration`'s model (geometry, inertia, mixer, folding bounds) and the
    /// arm swing from them; the other configurations keep their derivation (re-derive each
    /// one a change touches). Validates `params` first; on an error nothing changes.
    pub fn rederive(
        &mut self,
        params: VehicleParams<T>,
        configuration: Configuration,
    ) -> Result<(), ModelError> {
        params.validate()?;
        let arm_swing = ArmSwing::new(&params)?;
        let derived = ConfigurationModel::new(&params, configuration, &self.settings)?;
        self.params = params;
        self.arm_swing = arm_swing;
        self.configurations[configuration.index()] = derived;
        Ok(())
    }

    /// Every configuration the vehicle has, in [`Configuration::ALL`] order.
    pub fn configurations(&self) -> impl Iterator<Item = &ConfigurationModel<T>> {
        self.configurations.iter().flatten()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn experimental_model_has_all_five_configurations() {
        let m = VehicleModel::<f64>::experimental();
        assert_eq!(m.configurations().count(), 5);
        assert!(m
            .configuration(Configuration::FourArmsFolded)
            .unwrap()
            .mixer_inverse
            .is_none());
    }

    #[test]
    fn experimental_model_builds_in_f32() {
        let m = VehicleModel::<f32>::new(VehicleParams::experimental()).expect("valid in f32");
        let w = m
            .configuration(Configuration::Unfolded)
            .unwrap()
            .command_space_folding_bounds();
        assert!((w.unwrap()[(0, 0)] - 0.01438).abs() < 1e-4);
    }

    #[test]
    fn without_payload_the_payload_configuration_is_absent() {
        let mut p = VehicleParams::<f64>::experimental();
        p.payload = None;
        let m = VehicleModel::new(p).unwrap();
        assert!(m
            .configuration(Configuration::TwoArmsFolded24Payload)
            .is_none());
        assert_eq!(m.configurations().count(), 4);
    }

    #[test]
    fn a_propeller_inboard_of_its_hinge_is_an_error_naming_the_field() {
        // Its thrust would fold the arm instead of holding it unfolded: no swing model (the
        // approach law of a two-arms unfold needs one), so no vehicle model.
        let mut p = VehicleParams::<f64>::experimental();
        p.propeller_from_arm_com.x = p.hinge_from_arm_com.x - 0.01;
        match VehicleModel::new(p) {
            Err(ModelError::Parameter(e)) => assert_eq!(e.field, field::PROPELLER_FROM_ARM_COM),
            other => panic!("expected a parameter error, got {other:?}"),
        }
        let m = VehicleModel::<f64>::experimental();
        assert!(m.arm_swing.thrust_lever > 0.0);
        assert_eq!(
            m.arm_swing,
            ArmSwing::new(&VehicleParams::experimental()).unwrap()
        );
    }

    #[test]
    fn a_singular_unfolded_mixer_is_an_error_naming_the_configuration() {
        // Hinge 1 moved to x = −(the arm's reach along x): every propeller on the y axis, so
        // no thrust makes a pitch torque (a plausible vehicle, unlike κ⁺ = 1e-18).
        let mut p = VehicleParams::<f64>::experimental();
        let g = Geometry::new(&p, crate::configuration::FoldPattern::UNFOLDED);
        p.body_com_from_hinge_1.x = g.propeller_from_body_com[0].x - g.hinge_from_body_com[0].x;
        match VehicleModel::new(p) {
            Err(ModelError::SingularMixer { configuration, .. }) => {
                assert_eq!(configuration, Configuration::Unfolded)
            }
            other => panic!("expected a singular mixer, got {other:?}"),
        }
    }
}
