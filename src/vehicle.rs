//! Vehicle parameters: the complete physical description of one hinged quadcopter.
//!
//! Paper: `tab:vehicleParams`, `tab:vehicleControl`, `sec:sysModel`. Frames and symbols follow
//! the paper: `d_{XY}^F` is the position of point `X` relative to point `Y`, written in frame
//! `F`. `B` is the central body (its centre of mass and its frame), `H_i` the hinge of arm `i`,
//! `A_i` the arm's centre of mass and frame, `P_i` a point on propeller `i`'s thrust axis.
//!
//! Hinges 2, 3, 4 are placed from hinge 1 by the vehicle's symmetry: `d_{BH_i}^B` is
//! `d_{BH_1}^B` with the signs of x and/or y flipped, and the hinge frames are rotated about `z_B`
//! by `ψ_1 = −45° + θ`, `ψ_2 = −135° − θ`, `ψ_3 = −225° + θ`, `ψ_4 = −315° − θ`.
//!
//! The whole-vehicle inertias are measured (or CAD) values for each configuration, not derived:
//! the vehicle file gives each one.
//!
//! [`VehicleParams::experimental`] is the paper's experimental vehicle, available without any
//! file in the `no_std` core.

use nalgebra::{Matrix3, Vector3};

use crate::configuration::{Configuration, FoldPattern};
use crate::geometry::Geometry;
use crate::scalar::{c, to_f64, Real};
use crate::validation::{finite, in_range, non_negative, positive};

/// Propeller and powertrain parameters (`eq:thrustToTorque`, `sec:design`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PropellerParams<T> {
    /// `κ⁺`: reaction torque per unit positive thrust, N m / N (= m).
    pub kappa_forward: T,
    /// `κ⁻`: reaction torque per unit negative thrust, N m / N (= m).
    pub kappa_reverse: T,
    /// `f_min`: most negative thrust of one propeller, N (negative).
    pub thrust_min: T,
    /// `f_max`: largest thrust of one propeller, N (positive).
    pub thrust_max: T,
    /// `f_des`: nominal reverse thrust of a folded arm at two-arms hover, N, used to choose the
    /// arm angle (`eq:armAngleComp`); in `(f_min, 0)`.
    pub thrust_design_reverse: T,
}

/// Where the flight model takes each configuration's whole-vehicle inertia `J_Σ` from.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
pub enum InertiaSource {
    /// The measured (published) values of the file, per configuration. The default.
    #[default]
    Measured,
    /// Derived from the geometry: the central body's inertia `J_B` is what the measured
    /// unfolded `J_{Σ,u}` leaves after the arms (`J_A` rotated, parallel-axis terms) and the
    /// body's own offset from `C`; each configuration is then `J_B` and the arms in its fold
    /// pattern (and the payload as a point mass), about its own centre of mass. The same
    /// bodies the simulator integrates. Unfolded, derived equals measured.
    Derived,
}

impl InertiaSource {
    /// `"measured"` or `"derived"`, as the vehicle file writes it.
    pub const fn name(self) -> &'static str {
        match self {
            InertiaSource::Measured => "measured",
            InertiaSource::Derived => "derived",
        }
    }
}

/// Measured whole-vehicle inertias `J_Σ` at the vehicle's centre of mass `C`, in frame `B`, for
/// the configurations without payload (kg m²), and which ones the flight model uses.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ConfigurationInertias<T> {
    /// Measured values, or the derivation from the geometry (default: measured).
    pub source: InertiaSource,
    /// `J_{Σ,u}`: all arms unfolded.
    pub unfolded: Matrix3<T>,
    /// `J_{Σ,2f}`: arms 2 and 4 folded.
    pub two_arms_folded_24: Matrix3<T>,
    /// Arms 1 and 3 folded (for a mirror-symmetric vehicle: `J_{Σ,2f}` with the xy and yz
    /// products of inertia negated).
    pub two_arms_folded_13: Matrix3<T>,
    /// `J_{Σ,4f}`: all four arms folded.
    pub four_arms_folded: Matrix3<T>,
}

/// The payload held between the folded arms 2 and 4 (`sec:experiments`, grasping).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PayloadParams<T> {
    /// `m_D`: payload mass, kg.
    pub mass: T,
    /// `d_{DB}^B`: payload centre of mass relative to the central body's, frame `B`, m.
    pub com_from_body_com: Vector3<T>,
    /// `J_{Σ,2f+D}`: whole vehicle with arms 2 and 4 folded holding the payload, at its centre of
    /// mass, frame `B`, kg m².
    pub vehicle_inertia: Matrix3<T>,
}

/// Attitude-controller costs (`tab:vehicleControl`, `eq:inputCost`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct AttitudeCosts<T> {
    /// `q_{φθ}`: roll and pitch error cost, rad⁻².
    pub roll_pitch: T,
    /// `q_ψ`: yaw error cost, rad⁻².
    pub yaw: T,
    /// Roll and pitch rate error cost, s² rad⁻².
    pub roll_pitch_rate: T,
    /// Yaw rate error cost, s² rad⁻².
    pub yaw_rate: T,
    /// `r⁺`: cost of forward thrust, N⁻².
    pub thrust_forward: T,
    /// `r⁻`: cost of reverse thrust, N⁻².
    pub thrust_reverse: T,
}

/// Measured durations of the arms' motion during the configuration changes
/// (`sec:tunnel`, `sec:vertGap`), s. Transitions time out after a multiple of these.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TransitionTimes<T> {
    /// Arms 2 and 4 folding while the vehicle hovers (paper: 0.25 s).
    pub fold_two_arms: T,
    /// Arms 2 and 4 unfolding (paper: 0.5 s).
    pub unfold_two_arms: T,
    /// All four arms folding under the constant fold thrust (paper: 0.38 s, t₁ → t₂).
    pub fold_four_arms: T,
    /// All four arms unfolding under the constant unfold thrust (paper: 0.25 s, t₃ → t₄).
    pub unfold_four_arms: T,
}

/// The complete parameter set of one vehicle (SI units throughout).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct VehicleParams<T> {
    /// `g`: magnitude of gravity's acceleration, m/s².
    pub gravity: T,
    /// `m_A`: mass of one arm, kg (the four arms are identical).
    pub arm_mass: T,
    /// `m_B`: mass of the central body, kg.
    pub body_mass: T,
    /// `J_A`: inertia of one arm at its own centre of mass, in its arm frame, kg m².
    pub arm_inertia: Matrix3<T>,
    /// `d_{PA}^A`: propeller thrust axis point relative to the arm's centre of mass, arm frame, m.
    pub propeller_from_arm_com: Vector3<T>,
    /// `d_{HA}^A`: hinge point relative to the arm's centre of mass, arm frame, m.
    pub hinge_from_arm_com: Vector3<T>,
    /// `d_{BH_1}^B`: central body's centre of mass relative to hinge 1, body frame, m.
    pub body_com_from_hinge_1: Vector3<T>,
    /// `θ`: arm angle off the diagonal, rad, in `(−π/4, π/4)`.
    pub arm_angle: T,
    /// Propellers and powertrain.
    pub propeller: PropellerParams<T>,
    /// Measured whole-vehicle inertias per configuration.
    pub inertia: ConfigurationInertias<T>,
    /// The optional payload; without it the payload configuration does not exist.
    pub payload: Option<PayloadParams<T>>,
    /// Attitude-controller costs.
    pub attitude_costs: AttitudeCosts<T>,
    /// Measured arm-motion durations of the configuration changes.
    pub transition_times: TransitionTimes<T>,
}

pub use crate::validation::{ParameterError, Problem};

/// Field paths, shared by validation and the vehicle file.
pub mod field {
    #![allow(missing_docs)]
    pub const GRAVITY: &str = "gravity_m_s2";
    pub const ARM_MASS: &str = "mass.arm_kg";
    pub const BODY_MASS: &str = "mass.body_kg";
    pub const ARM_INERTIA: &str = "arm.inertia_kg_m2";
    pub const PROPELLER_FROM_ARM_COM: &str = "arm.propeller_from_arm_com_m";
    pub const HINGE_FROM_ARM_COM: &str = "arm.hinge_from_arm_com_m";
    pub const BODY_COM_FROM_HINGE_1: &str = "body.com_from_hinge_1_m";
    pub const ARM_ANGLE: &str = "body.arm_angle_rad";
    pub const KAPPA_FORWARD: &str = "propeller.kappa_forward_m";
    pub const KAPPA_REVERSE: &str = "propeller.kappa_reverse_m";
    pub const THRUST_MIN: &str = "propeller.thrust_min_n";
    pub const THRUST_MAX: &str = "propeller.thrust_max_n";
    pub const THRUST_DESIGN_REVERSE: &str = "propeller.thrust_design_reverse_n";
    pub const INERTIA_UNFOLDED: &str = "inertia.unfolded_kg_m2";
    pub const INERTIA_TWO_24: &str = "inertia.two_arms_folded_24_kg_m2";
    pub const INERTIA_TWO_13: &str = "inertia.two_arms_folded_13_kg_m2";
    pub const INERTIA_FOUR: &str = "inertia.four_arms_folded_kg_m2";
    pub const PAYLOAD_MASS: &str = "payload.mass_kg";
    pub const PAYLOAD_COM: &str = "payload.com_from_body_com_m";
    pub const PAYLOAD_INERTIA: &str = "payload.vehicle_inertia_kg_m2";
    pub const COST_ROLL_PITCH: &str = "attitude_costs.roll_pitch_rad2";
    pub const COST_YAW: &str = "attitude_costs.yaw_rad2";
    pub const COST_ROLL_PITCH_RATE: &str = "attitude_costs.roll_pitch_rate_s2_rad2";
    pub const COST_YAW_RATE: &str = "attitude_costs.yaw_rate_s2_rad2";
    pub const COST_THRUST_FORWARD: &str = "attitude_costs.thrust_forward_n2";
    pub const COST_THRUST_REVERSE: &str = "attitude_costs.thrust_reverse_n2";
    pub const FOLD_TWO: &str = "transition_times.fold_two_arms_s";
    pub const UNFOLD_TWO: &str = "transition_times.unfold_two_arms_s";
    pub const FOLD_FOUR: &str = "transition_times.fold_four_arms_s";
    pub const UNFOLD_FOUR: &str = "transition_times.unfold_four_arms_s";
}

/// The physically plausible range of every vehicle parameter ([`VehicleParams::validate`]
/// refuses a value outside it, naming the field). The ranges are wide — from a gram-scale
/// micro air vehicle to a one-tonne passenger multirotor, on any body a rotorcraft could
/// hover on — and exist to refuse what no vehicle has (gravity `1e300` or `5e-324`, a
/// `1e6` kg payload), before the derived model's arithmetic turns it into `NaN` or `inf`.
pub mod plausible {
    use crate::validation::Plausible;

    /// `g`, m/s²: 0.1 (about Saturn's moon Enceladus, 0.11) to 100 (four times Jupiter's
    /// 24.8).
    pub const GRAVITY: Plausible = Plausible::new(0.1, 100.0);
    /// `m_A`, `m_B`, `m_D`, kg: 0.1 g (an arm of a gram-scale micro air vehicle) to 1 t (a
    /// passenger multirotor's central body).
    pub const MASS: Plausible = Plausible::new(1e-4, 1e3);
    /// Every component of the position vectors `d_{PA}^A`, `d_{HA}^A`, `d_{BH_1}^B`,
    /// `d_{DB}^B`, m: at most 10 (no multirotor arm or offset is longer).
    pub const LENGTH: Plausible = Plausible::magnitude(0.0, 10.0);
    /// The principal moments of every inertia (`J_A`, every `J_Σ`), kg m²: 1e-12 (a 0.1 g
    /// arm of 0.1 mm radius) to 1e5 (a tonne at 10 m).
    pub const INERTIA: Plausible = Plausible::new(1e-12, 1e5);
    /// `κ±`, m: 1e-5 to 1 (the reaction torque per unit thrust is about a tenth of the
    /// propeller's diameter: propellers from 0.1 mm to 10 m).
    pub const KAPPA: Plausible = Plausible::new(1e-5, 1.0);
    /// `|f_min|`, `f_max`, N: 1 mN (a gram-scale propeller) to 100 kN (forty times what
    /// each of four propellers needs to hover a tonne).
    pub const THRUST: Plausible = Plausible::magnitude(1e-3, 1e5);
    /// The state costs `q_{φθ}`, `q_ψ` and the rate costs, rad⁻² and s² rad⁻²: 0 to 1e12
    /// (beyond it the Riccati equation's weights span more than the arithmetic resolves).
    pub const STATE_COST: Plausible = Plausible::new(0.0, 1e12);
    /// The thrust costs `r±`, N⁻²: 1e-12 to 1e12 (as [`STATE_COST`], and positive).
    pub const THRUST_COST: Plausible = Plausible::new(1e-12, 1e12);
    /// The measured transition times, s: 1 ms to 60 s (an arm swinging on its hinge under
    /// thrust, not faster than a motor, not slower than a minute).
    pub const TRANSITION_TIME: Plausible = Plausible::new(1e-3, 60.0);
}

/// The number of entries of [`VehicleParams::fields`].
pub const FIELD_COUNT: usize = 30;

/// The shape of a parameter.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Shape {
    /// One number.
    Scalar,
    /// Three numbers (a vector; the file writes `[x, y, z]`).
    Vector3,
    /// Nine numbers (a 3×3 matrix; the file writes rows, the accessors give columns).
    Matrix3,
}

impl Shape {
    /// How many numbers.
    pub const fn len(self) -> usize {
        match self {
            Shape::Scalar => 1,
            Shape::Vector3 => 3,
            Shape::Matrix3 => 9,
        }
    }

    /// Never empty.
    pub const fn is_empty(self) -> bool {
        false
    }
}

/// One parameter of [`VehicleParams`]: its path in the vehicle file, its shape, and accessors
/// to its numbers (`None` for a payload field of a vehicle without payload).
#[derive(Clone, Copy)]
pub struct Field<T> {
    /// The path in the vehicle file, e.g. `"mass.arm_kg"`.
    pub path: &'static str,
    /// Scalar, vector or matrix.
    pub shape: Shape,
    /// Whether it belongs to the optional `[payload]` table.
    pub payload: bool,
    /// The numbers (matrices in column order).
    pub get: fn(&VehicleParams<T>) -> Option<&[T]>,
    /// The numbers, to write.
    pub get_mut: fn(&mut VehicleParams<T>) -> Option<&mut [T]>,
}

impl<T> core::fmt::Debug for Field<T> {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.debug_struct("Field")
            .field("path", &self.path)
            .field("shape", &self.shape)
            .field("payload", &self.payload)
            .finish()
    }
}

/// Sign flips (x, y) that place hinge `i` from hinge 1 (`experimental-vehicle.md`).
pub(crate) const HINGE_SIGNS: [(f64, f64); 4] =
    [(1.0, 1.0), (-1.0, 1.0), (-1.0, -1.0), (1.0, -1.0)];

impl<T: Real> VehicleParams<T> {
    /// The paper's experimental vehicle (Bucki, Tang, Mueller), with the complete parameter
    /// set of `experimental-vehicle.md`. The same content ships as `vehicles/experimental.toml`.
    pub fn experimental() -> Self {
        let m3 = |r: [[f64; 3]; 3]| Matrix3::from_fn(|i, j| c::<T>(r[i][j]));
        let v3 = |x: f64, y: f64, z: f64| Vector3::new(c::<T>(x), c(y), c(z));
        // The whole-vehicle inertia tensors, `J = Σ m (|r|² I − r rᵀ)`: the products of inertia
        // are `J_xy = −Σ m x y`. The source prints `J_Σ,2f` with `−1.07e-3` off the diagonal:
        // its CAD convention, the product `P_xy = +Σ m x y`. Folding arms 2 and 4 (the
        // quadrants with `x y > 0`) moves mass inward there, so the tensor entry is `+1.07e-3`
        // (from the parts: `+1.068e-3`, see `inertia_consistency`); the 1-3 pair mirrors it.
        let two_24 = [
            [4.12e-3, 1.07e-3, 0.0],
            [1.07e-3, 3.33e-3, 0.0],
            [0.0, 0.0, 5.68e-3],
        ];
        let two_13 = [
            [4.12e-3, -1.07e-3, 0.0],
            [-1.07e-3, 3.33e-3, 0.0],
            [0.0, 0.0, 5.68e-3],
        ];
        // `J_Σ,2f+D`: `J_Σ,2f` plus the 83 g payload as a point mass by the parallel-axis
        // theorem about the combined centre of mass (`+1.531e-3` on x and y). The authors used
        // `J_Σ,2f + diag(1e-3, 1e-3, 0)`, 9–12 % below the parallel-axis moments.
        let with_payload = [
            [5.651e-3, 1.07e-3, 0.0],
            [1.07e-3, 4.861e-3, 0.0],
            [0.0, 0.0, 5.68e-3],
        ];
        VehicleParams {
            gravity: c(9.81),
            arm_mass: c(0.067),
            body_mass: c(0.356),
            arm_inertia: Matrix3::from_diagonal(&v3(3.3e-5, 6.8e-5, 7.6e-5)),
            propeller_from_arm_com: v3(0.0144, 0.0, 0.0),
            hinge_from_arm_com: v3(-0.0756, 0.0, -0.0143),
            body_com_from_hinge_1: v3(-0.045, 0.071, -0.0017),
            arm_angle: c(0.20717058),
            propeller: PropellerParams {
                kappa_forward: c(0.0172),
                kappa_reverse: c(0.038),
                thrust_min: c(-3.4),
                thrust_max: c(7.8),
                thrust_design_reverse: c(-1.5),
            },
            inertia: ConfigurationInertias {
                source: InertiaSource::Measured,
                unfolded: Matrix3::from_diagonal(&v3(4.21e-3, 3.79e-3, 7.79e-3)),
                two_arms_folded_24: m3(two_24),
                two_arms_folded_13: m3(two_13),
                four_arms_folded: Matrix3::from_diagonal(&v3(3.53e-3, 2.37e-3, 3.52e-3)),
            },
            payload: Some(PayloadParams {
                mass: c(0.083),
                com_from_body_com: v3(0.0, 0.0, -0.157),
                vehicle_inertia: m3(with_payload),
            }),
            attitude_costs: AttitudeCosts {
                roll_pitch: c(1.0 / (15.0f64.to_radians() * 15.0f64.to_radians())),
                yaw: c(1.0 / (30.0f64.to_radians() * 30.0f64.to_radians())),
                roll_pitch_rate: c(0.0),
                yaw_rate: c(0.0),
                thrust_forward: c(1.0),
                thrust_reverse: c(2.25),
            },
            transition_times: TransitionTimes {
                fold_two_arms: c(0.25),
                unfold_two_arms: c(0.5),
                fold_four_arms: c(0.38),
                unfold_four_arms: c(0.25),
            },
        }
    }

    /// `m_Σ = m_B + 4 m_A`, plus the payload's mass when it is held (kg).
    pub fn total_mass(&self, holds_payload: bool) -> T {
        let base = self.body_mass + self.arm_mass * c(4.0);
        match (&self.payload, holds_payload) {
            (Some(p), true) => base + p.mass,
            _ => base,
        }
    }

    /// The whole-vehicle inertia `J_Σ` (at `C`, frame `B`) the flight model uses for a
    /// configuration, from [`ConfigurationInertias::source`]; `None` for the payload
    /// configuration when the vehicle has no payload.
    pub fn vehicle_inertia(&self, configuration: Configuration) -> Option<Matrix3<T>> {
        match self.inertia.source {
            InertiaSource::Measured => self.measured_vehicle_inertia(configuration),
            InertiaSource::Derived => self.derived_vehicle_inertia(configuration),
        }
    }

    /// `J_B`: the central body's inertia at its own centre of mass, frame `B`, that the
    /// measured unfolded `J_{Σ,u}` implies (see [`InertiaSource::Derived`]).
    pub fn derived_body_inertia(&self) -> Matrix3<T> {
        let g = Geometry::new(self, FoldPattern::UNFOLDED);
        let arms_and_offset = g.composite_inertia(self, &Matrix3::zeros());
        self.inertia.unfolded - arms_and_offset
    }

    /// `J_Σ` of a configuration derived from the geometry and [`Self::derived_body_inertia`];
    /// `None` for the payload configuration without a payload.
    pub fn derived_vehicle_inertia(&self, configuration: Configuration) -> Option<Matrix3<T>> {
        let pattern = configuration.fold_pattern();
        let g = if configuration.holds_payload() {
            Geometry::with_payload(self, pattern, self.payload.as_ref()?)
        } else {
            Geometry::new(self, pattern)
        };
        Some(g.composite_inertia(self, &self.derived_body_inertia()))
    }

    /// The measured (file) inertia of a configuration; `None` for the payload configuration
    /// when the vehicle has no payload.
    pub fn measured_vehicle_inertia(&self, configuration: Configuration) -> Option<Matrix3<T>> {
        Some(match configuration {
            Configuration::Unfolded => self.inertia.unfolded,
            Configuration::TwoArmsFolded24 => self.inertia.two_arms_folded_24,
            Configuration::TwoArmsFolded13 => self.inertia.two_arms_folded_13,
            Configuration::FourArmsFolded => self.inertia.four_arms_folded,
            Configuration::TwoArmsFolded24Payload => self.payload.as_ref()?.vehicle_inertia,
        })
    }

    /// Field path of the inertia a configuration uses.
    pub fn inertia_field(configuration: Configuration) -> &'static str {
        match configuration {
            Configuration::Unfolded => field::INERTIA_UNFOLDED,
            Configuration::TwoArmsFolded24 => field::INERTIA_TWO_24,
            Configuration::TwoArmsFolded13 => field::INERTIA_TWO_13,
            Configuration::FourArmsFolded => field::INERTIA_FOUR,
            Configuration::TwoArmsFolded24Payload => field::PAYLOAD_INERTIA,
        }
    }

    /// `d_{BH_i}^B` for arm `i` (0-based): hinge 1's vector with the signs of x and/or y flipped.
    pub fn body_com_from_hinge(&self, i: usize) -> Vector3<T> {
        let (sx, sy) = HINGE_SIGNS[i];
        let d = self.body_com_from_hinge_1;
        Vector3::new(d.x * c(sx), d.y * c(sy), d.z)
    }

    /// `ψ_i`: rotation of hinge frame `H_i` about `z_B` (rad), arm `i` 0-based.
    pub fn hinge_yaw(&self, i: usize) -> T {
        let deg = |d: f64| c::<T>(d.to_radians());
        let th = self.arm_angle;
        match i {
            0 => deg(-45.0) + th,
            1 => deg(-135.0) - th,
            2 => deg(-225.0) + th,
            _ => deg(-315.0) - th,
        }
    }

    /// Converts every parameter to another scalar type (e.g. `f64` → `f32` for a target),
    /// field by field through [`VehicleParams::fields`].
    pub fn cast<U: Real>(&self) -> VehicleParams<U> {
        let mut out = VehicleParams::<U>::experimental();
        if self.payload.is_none() {
            out.payload = None;
        }
        out.inertia.source = self.inertia.source;
        for (from, to) in Self::fields()
            .iter()
            .zip(VehicleParams::<U>::fields().iter())
        {
            if let (Some(a), Some(b)) = ((from.get)(self), (to.get_mut)(&mut out)) {
                for (x, y) in a.iter().zip(b.iter_mut()) {
                    *y = c(to_f64(*x));
                }
            }
        }
        out
    }

    /// Every parameter, as the vehicle file names it, with accessors to its numbers (a scalar,
    /// the three entries of a vector, the nine of a matrix in column order). The file mapping
    /// ([`crate::vehicle_file`]) and [`VehicleParams::cast`] both follow this one table.
    pub fn fields() -> [Field<T>; FIELD_COUNT] {
        macro_rules! entry {
            (Scalar, $path:expr, $($f:ident).+) => {
                Field {
                    path: $path,
                    shape: Shape::Scalar,
                    payload: false,
                    get: |p| Some(core::slice::from_ref(&p.$($f).+)),
                    get_mut: |p| Some(core::slice::from_mut(&mut p.$($f).+)),
                }
            };
            ($shape:ident, $path:expr, $($f:ident).+) => {
                Field {
                    path: $path,
                    shape: Shape::$shape,
                    payload: false,
                    get: |p| Some(p.$($f).+.as_slice()),
                    get_mut: |p| Some(p.$($f).+.as_mut_slice()),
                }
            };
        }
        macro_rules! payload {
            (Scalar, $path:expr, $f:ident) => {
                Field {
                    path: $path,
                    shape: Shape::Scalar,
                    payload: true,
                    get: |p| p.payload.as_ref().map(|pl| core::slice::from_ref(&pl.$f)),
                    get_mut: |p| {
                        p.payload
                            .as_mut()
                            .map(|pl| core::slice::from_mut(&mut pl.$f))
                    },
                }
            };
            ($shape:ident, $path:expr, $f:ident) => {
                Field {
                    path: $path,
                    shape: Shape::$shape,
                    payload: true,
                    get: |p| p.payload.as_ref().map(|pl| pl.$f.as_slice()),
                    get_mut: |p| p.payload.as_mut().map(|pl| pl.$f.as_mut_slice()),
                }
            };
        }
        [
            entry!(Scalar, field::GRAVITY, gravity),
            entry!(Scalar, field::ARM_MASS, arm_mass),
            entry!(Scalar, field::BODY_MASS, body_mass),
            entry!(Matrix3, field::ARM_INERTIA, arm_inertia),
            entry!(
                Vector3,
                field::PROPELLER_FROM_ARM_COM,
                propeller_from_arm_com
            ),
            entry!(Vector3, field::HINGE_FROM_ARM_COM, hinge_from_arm_com),
            entry!(Vector3, field::BODY_COM_FROM_HINGE_1, body_com_from_hinge_1),
            entry!(Scalar, field::ARM_ANGLE, arm_angle),
            entry!(Scalar, field::KAPPA_FORWARD, propeller.kappa_forward),
            entry!(Scalar, field::KAPPA_REVERSE, propeller.kappa_reverse),
            entry!(Scalar, field::THRUST_MIN, propeller.thrust_min),
            entry!(Scalar, field::THRUST_MAX, propeller.thrust_max),
            entry!(
                Scalar,
                field::THRUST_DESIGN_REVERSE,
                propeller.thrust_design_reverse
            ),
            entry!(Matrix3, field::INERTIA_UNFOLDED, inertia.unfolded),
            entry!(Matrix3, field::INERTIA_TWO_24, inertia.two_arms_folded_24),
            entry!(Matrix3, field::INERTIA_TWO_13, inertia.two_arms_folded_13),
            entry!(Matrix3, field::INERTIA_FOUR, inertia.four_arms_folded),
            payload!(Scalar, field::PAYLOAD_MASS, mass),
            payload!(Vector3, field::PAYLOAD_COM, com_from_body_com),
            payload!(Matrix3, field::PAYLOAD_INERTIA, vehicle_inertia),
            entry!(Scalar, field::COST_ROLL_PITCH, attitude_costs.roll_pitch),
            entry!(Scalar, field::COST_YAW, attitude_costs.yaw),
            entry!(
                Scalar,
                field::COST_ROLL_PITCH_RATE,
                attitude_costs.roll_pitch_rate
            ),
            entry!(Scalar, field::COST_YAW_RATE, attitude_costs.yaw_rate),
            entry!(
                Scalar,
                field::COST_THRUST_FORWARD,
                attitude_costs.thrust_forward
            ),
            entry!(
                Scalar,
                field::COST_THRUST_REVERSE,
                attitude_costs.thrust_reverse
            ),
            entry!(Scalar, field::FOLD_TWO, transition_times.fold_two_arms),
            entry!(Scalar, field::UNFOLD_TWO, transition_times.unfold_two_arms),
            entry!(Scalar, field::FOLD_FOUR, transition_times.fold_four_arms),
            entry!(
                Scalar,
                field::UNFOLD_FOUR,
                transition_times.unfold_four_arms
            ),
        ]
    }

    /// Checks every parameter; the first problem found is returned, naming its field.
    ///
    /// Checks: finite values everywhere; every value in its physically plausible range
    /// ([`plausible`]: gravity, masses, lengths, inertias, `κ±`, thrusts, costs, transition
    /// times); `f_min < 0 < f_max` and `f_des ∈ (f_min, 0)`; `θ ∈ (−45°, 45°)`; every
    /// inertia symmetric, positive definite and physical (triangle inequality of the
    /// principal moments); a propeller that is not on the hinge axis; non-negative state
    /// costs and positive thrust costs; positive transition times.
    pub fn validate(&self) -> Result<(), ParameterError> {
        use plausible as r;
        positive(field::GRAVITY, self.gravity)?;
        r::GRAVITY.check(field::GRAVITY, self.gravity)?;
        positive(field::ARM_MASS, self.arm_mass)?;
        r::MASS.check(field::ARM_MASS, self.arm_mass)?;
        positive(field::BODY_MASS, self.body_mass)?;
        r::MASS.check(field::BODY_MASS, self.body_mass)?;
        inertia(field::ARM_INERTIA, &self.arm_inertia)?;
        length(field::PROPELLER_FROM_ARM_COM, &self.propeller_from_arm_com)?;
        length(field::HINGE_FROM_ARM_COM, &self.hinge_from_arm_com)?;
        length(field::BODY_COM_FROM_HINGE_1, &self.body_com_from_hinge_1)?;
        let quarter = core::f64::consts::FRAC_PI_4;
        in_range(field::ARM_ANGLE, self.arm_angle, -quarter, quarter)?;
        let p = &self.propeller;
        positive(field::KAPPA_FORWARD, p.kappa_forward)?;
        r::KAPPA.check(field::KAPPA_FORWARD, p.kappa_forward)?;
        positive(field::KAPPA_REVERSE, p.kappa_reverse)?;
        r::KAPPA.check(field::KAPPA_REVERSE, p.kappa_reverse)?;
        finite(field::THRUST_MIN, p.thrust_min)?;
        if p.thrust_min >= T::zero() {
            return Err(ParameterError::new(
                field::THRUST_MIN,
                p.thrust_min,
                Problem::NotNegative,
            ));
        }
        r::THRUST.check(field::THRUST_MIN, p.thrust_min)?;
        positive(field::THRUST_MAX, p.thrust_max)?;
        r::THRUST.check(field::THRUST_MAX, p.thrust_max)?;
        in_range(
            field::THRUST_DESIGN_REVERSE,
            p.thrust_design_reverse,
            to_f64(p.thrust_min),
            0.0,
        )?;
        // The propeller's thrust axis must not pass through the hinge axis: otherwise thrust
        // has no lever arm about the hinge and can neither fold nor hold the arm.
        let lever = self.propeller_from_arm_com - self.hinge_from_arm_com;
        let lever_x = lever.x;
        finite(field::PROPELLER_FROM_ARM_COM, lever_x)?;
        if lever_x.abs() <= c(1e-6) {
            return Err(ParameterError::new(
                field::PROPELLER_FROM_ARM_COM,
                lever_x,
                Problem::Degenerate,
            ));
        }
        for cfg in Configuration::ALL {
            if let Some(j) = self.measured_vehicle_inertia(cfg) {
                inertia(Self::inertia_field(cfg), &j)?;
            }
        }
        if self.inertia.source == InertiaSource::Derived {
            // The body inertia the unfolded measurement leaves must itself be physical; then
            // every derived configuration is (a sum of physical inertias).
            inertia(field::INERTIA_UNFOLDED, &self.derived_body_inertia())?;
        }
        if let Some(pl) = &self.payload {
            positive(field::PAYLOAD_MASS, pl.mass)?;
            r::MASS.check(field::PAYLOAD_MASS, pl.mass)?;
            length(field::PAYLOAD_COM, &pl.com_from_body_com)?;
        }
        let a = &self.attitude_costs;
        let state_costs = [
            (field::COST_ROLL_PITCH, a.roll_pitch),
            (field::COST_YAW, a.yaw),
            (field::COST_ROLL_PITCH_RATE, a.roll_pitch_rate),
            (field::COST_YAW_RATE, a.yaw_rate),
        ];
        for (f, q) in state_costs {
            non_negative(f, q)?;
            r::STATE_COST.check(f, q)?;
        }
        for (f, cost) in [
            (field::COST_THRUST_FORWARD, a.thrust_forward),
            (field::COST_THRUST_REVERSE, a.thrust_reverse),
        ] {
            positive(f, cost)?;
            r::THRUST_COST.check(f, cost)?;
        }
        let t = &self.transition_times;
        for (f, time) in [
            (field::FOLD_TWO, t.fold_two_arms),
            (field::UNFOLD_TWO, t.unfold_two_arms),
            (field::FOLD_FOUR, t.fold_four_arms),
            (field::UNFOLD_FOUR, t.unfold_four_arms),
        ] {
            positive(f, time)?;
            r::TRANSITION_TIME.check(f, time)?;
        }
        Ok(())
    }
}

/// A position vector: finite, every component within [`plausible::LENGTH`].
fn length<T: Real>(field: &'static str, v: &Vector3<T>) -> Result<(), ParameterError> {
    v.iter()
        .try_for_each(|x| plausible::LENGTH.check(field, *x))
}

/// The eigenvalues of a symmetric 3×3 matrix in ascending order, in closed form (the
/// trigonometric solution of the characteristic cubic; no iteration and no panic path, unlike
/// a general eigensolver). Only the symmetric part of `j` is used.
pub(crate) fn principal_moments<T: Real>(j: &Matrix3<T>) -> (T, T, T) {
    let half = c::<T>(0.5);
    let (a, b, cc) = (j[(0, 0)], j[(1, 1)], j[(2, 2)]);
    let (d, e, f) = (
        (j[(0, 1)] + j[(1, 0)]) * half,
        (j[(0, 2)] + j[(2, 0)]) * half,
        (j[(1, 2)] + j[(2, 1)]) * half,
    );
    let off = d * d + e * e + f * f;
    let q = (a + b + cc) / c(3.0);
    let p2 = (a - q) * (a - q) + (b - q) * (b - q) + (cc - q) * (cc - q) + off * c(2.0);
    let p = (p2 / c(6.0)).sqrt();
    let (mut lo, mut mid, mut hi) = if !(p > T::zero()) || off == T::zero() {
        // Diagonal (or a multiple of the identity): the eigenvalues are the diagonal, exactly.
        (a, b, cc)
    } else {
        // B = (J − q I) / p; det B / 2 = cos 3φ.
        let (ba, bb, bc) = ((a - q) / p, (b - q) / p, (cc - q) / p);
        let (bd, be, bf) = (d / p, e / p, f / p);
        let det = ba * (bb * bc - bf * bf) - bd * (bd * bc - bf * be) + be * (bd * bf - bb * be);
        let r = (det * half).max(-T::one()).min(T::one());
        let phi = r.acos() / c(3.0);
        let top = q + p * c::<T>(2.0) * phi.cos();
        let bottom = q + p * c::<T>(2.0) * (phi + c(2.0 * core::f64::consts::FRAC_PI_3)).cos();
        (bottom, q * c(3.0) - top - bottom, top)
    };
    if lo > mid {
        core::mem::swap(&mut lo, &mut mid);
    }
    if mid > hi {
        core::mem::swap(&mut mid, &mut hi);
    }
    if lo > mid {
        core::mem::swap(&mut lo, &mut mid);
    }
    (lo, mid, hi)
}

/// A physical inertia tensor: finite, symmetric, positive definite, triangle inequality.
fn inertia<T: Real>(field: &'static str, j: &Matrix3<T>) -> Result<(), ParameterError> {
    j.iter().try_for_each(|x| finite(field, *x))?;
    let scale = j.iter().fold(T::zero(), |m, x| m.max(x.abs()));
    let asym = (j - j.transpose())
        .iter()
        .fold(T::zero(), |m, x| m.max(x.abs()));
    if asym > scale * c(1e-9) {
        return Err(ParameterError::new(field, asym, Problem::NotSymmetric));
    }
    let (lo, mid, hi) = principal_moments(j);
    if lo <= T::zero() {
        return Err(ParameterError::new(field, lo, Problem::NotPositiveDefinite));
    }
    let excess = hi - lo - mid;
    if excess > hi * c(1e-9) {
        return Err(ParameterError::new(
            field,
            excess,
            Problem::NotPhysicalInertia,
        ));
    }
    plausible::INERTIA.check(field, lo)?;
    plausible::INERTIA.check(field, hi)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn experimental_vehicle_is_valid_and_weighs_624_grams() {
        let p = VehicleParams::<f64>::experimental();
        assert_eq!(p.validate(), Ok(()));
        // tab:vehicleParams: m_Σ = 624 g.
        assert!((p.total_mass(false) - 0.624).abs() < 1e-12);
        assert!((p.total_mass(true) - 0.707).abs() < 1e-12);
    }

    #[test]
    fn hinges_follow_the_sign_flips_of_the_note() {
        let p = VehicleParams::<f64>::experimental();
        assert_eq!(
            p.body_com_from_hinge(1),
            Vector3::new(0.045, 0.071, -0.0017)
        );
        assert_eq!(
            p.body_com_from_hinge(2),
            Vector3::new(0.045, -0.071, -0.0017)
        );
        assert_eq!(
            p.body_com_from_hinge(3),
            Vector3::new(-0.045, -0.071, -0.0017)
        );
    }

    #[test]
    fn negative_arm_mass_is_rejected_naming_the_field() {
        let mut p = VehicleParams::<f64>::experimental();
        p.arm_mass = -0.1;
        let e = p.validate().unwrap_err();
        assert_eq!(e.field, field::ARM_MASS);
        assert_eq!(e.value, -0.1);
        assert_eq!(e.problem, Problem::NotPositive);
    }

    #[test]
    fn indefinite_inertia_reports_its_smallest_eigenvalue() {
        let mut p = VehicleParams::<f64>::experimental();
        p.inertia.unfolded[(2, 2)] = -1e-3;
        let e = p.validate().unwrap_err();
        assert_eq!(e.field, field::INERTIA_UNFOLDED);
        assert_eq!(e.problem, Problem::NotPositiveDefinite);
        assert!((e.value + 1e-3).abs() < 1e-12);
    }

    #[test]
    fn flat_inertia_violating_the_triangle_inequality_is_not_physical() {
        let mut p = VehicleParams::<f64>::experimental();
        p.arm_inertia = Matrix3::from_diagonal(&Vector3::new(1e-5, 1e-5, 3e-5));
        let e = p.validate().unwrap_err();
        assert_eq!(e.problem, Problem::NotPhysicalInertia);
        assert!((e.value - 1e-5).abs() < 1e-12);
    }

    #[test]
    fn principal_moments_of_a_rotated_diagonal_inertia_are_its_diagonal() {
        let r = nalgebra::Rotation3::from_euler_angles(0.3, -0.7, 1.1).into_inner();
        let d = Matrix3::from_diagonal(&Vector3::new(2.0e-3, 5.0e-3, 3.0e-3));
        let (lo, mid, hi): (f64, f64, f64) = principal_moments(&(r * d * r.transpose()));
        assert!((lo - 2.0e-3).abs() < 1e-15 && (mid - 3.0e-3).abs() < 1e-15);
        assert!((hi - 5.0e-3).abs() < 1e-15);
        // A diagonal matrix (p = 0 branch for equal entries) and an indefinite one.
        assert_eq!(
            principal_moments(&Matrix3::<f64>::identity()),
            (1.0, 1.0, 1.0)
        );
        let (lo, _, _): (f64, f64, f64) =
            principal_moments(&Matrix3::new(1.0, 2.0, 0.0, 2.0, 1.0, 0.0, 0.0, 0.0, 1.0));
        assert!((lo + 1.0).abs() < 1e-12);
    }

    #[test]
    fn derived_inertias_reproduce_the_unfolded_measurement_and_flip_the_two_arms_product() {
        let mut p = VehicleParams::<f64>::experimental();
        p.inertia.source = InertiaSource::Derived;
        p.validate().unwrap();
        let unfolded = p.vehicle_inertia(Configuration::Unfolded).unwrap();
        assert!((unfolded - p.inertia.unfolded).amax() < 1e-15, "{unfolded}");
        // The bodies give +I_xy for arms 2 and 4 folded, as the embedded tensor has it.
        let two = p.vehicle_inertia(Configuration::TwoArmsFolded24).unwrap();
        assert!(two[(0, 1)] > 0.0 && two[(0, 1)] == two[(1, 0)], "{two}");
        let mirror = p.vehicle_inertia(Configuration::TwoArmsFolded13).unwrap();
        assert!((mirror[(0, 1)] + two[(0, 1)]).abs() < 1e-12);
        // Folding moves mass towards the axis: every derived folded inertia has less yaw inertia.
        let four = p.vehicle_inertia(Configuration::FourArmsFolded).unwrap();
        assert!(four[(2, 2)] < two[(2, 2)] && two[(2, 2)] < unfolded[(2, 2)]);
        // Measured stays the default and untouched.
        let measured = VehicleParams::<f64>::experimental();
        assert_eq!(
            measured
                .vehicle_inertia(Configuration::TwoArmsFolded24)
                .unwrap(),
            measured.inertia.two_arms_folded_24
        );
    }

    #[test]
    fn a_derived_body_inertia_that_is_not_physical_is_refused() {
        let mut p = VehicleParams::<f64>::experimental();
        p.inertia.source = InertiaSource::Derived;
        // An unfolded inertia smaller than the arms' own contribution leaves a negative body.
        p.inertia.unfolded = Matrix3::from_diagonal(&Vector3::new(1e-4, 1e-4, 2e-4));
        let e = p.validate().unwrap_err();
        assert_eq!(e.field, field::INERTIA_UNFOLDED);
    }

    #[test]
    fn the_field_table_covers_every_parameter_once() {
        // Write a distinct number into every field, cast twice: every number survives, so no
        // parameter is missing from the table (a missing one would keep the template's value).
        let mut p = VehicleParams::<f64>::experimental();
        let fields = VehicleParams::<f64>::fields();
        let mut k = 1.0;
        for f in &fields {
            for x in (f.get_mut)(&mut p).unwrap() {
                *x = k;
                k += 1.0;
            }
        }
        let back: VehicleParams<f64> = p.cast::<f64>();
        assert_eq!(back, p);
        let total: usize = fields.iter().map(|f| f.shape.len()).sum();
        assert_eq!(k as usize - 1, total);
        let mut paths: Vec<&str> = fields.iter().map(|f| f.path).collect();
        paths.sort();
        paths.dedup();
        assert_eq!(paths.len(), FIELD_COUNT);
    }

    #[test]
    fn f32_cast_keeps_the_values() {
        let p = VehicleParams::<f64>::experimental();
        let q: VehicleParams<f32> = p.cast();
        assert_eq!(q.validate(), Ok(()));
        assert!((q.arm_angle - 0.207_170_58).abs() < 1e-7);
        assert_eq!(q.propeller.thrust_max, 7.8f32);
    }
}
