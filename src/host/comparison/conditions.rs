//! Flight conditions beyond the paper's exact-state runs: what the controller sees (an
//! estimate with noise, bias, sampling and latency), how fast it acts, what its model gets
//! wrong about the plant, and the air the vehicle flies in. Every part is optional; the
//! default, [`FlightConditions::default`], switches all of them off and reproduces the
//! deterministic paper runs bit for bit. [`FlightConditions::paper_lab`] is the documented
//! realistic setting: the paper's own experimental setup (`sec:experiments`, "Experimental
//! setup") with stated assumptions where the paper gives no number.
//!
//! **Estimate.** The paper's vehicle measures position and attitude by motion capture at
//! 200 Hz, fused by an EKF; its angular velocity comes from the rate gyro (500 Hz) through a
//! low-pass filter; the position controller runs offboard at 50 Hz and reaches the vehicle by
//! radio. Modelled here:
//!
//! - rate: `ω̂ = LPF(ω + b + n)`, `n` white with density [`Sensing::gyro_noise_density`]
//!   (discrete `σ = N/√h` per step), `b` a constant bias per run (each axis
//!   `N(0, gyro_bias²)`), a first-order low-pass of time constant
//!   [`Sensing::gyro_filter_s`];
//! - attitude: `R̂ = R exp(e×)`, `e` (frame `B`) a first-order Gauss–Markov process per axis
//!   with stationary deviation [`Sensing::attitude_error_tilt`] (roll, pitch) and
//!   [`Sensing::attitude_error_yaw`], correlation time [`Sensing::attitude_error_correlation_s`]
//!   (spectrum `S(f) = 2σ²τ / (1 + (2πfτ)²)`): the EKF's error, not its internals;
//! - position and velocity (frame `E`): the same process with [`Sensing::position_error`],
//!   [`Sensing::velocity_error`] and [`Sensing::position_error_correlation_s`];
//! - angular acceleration: the filtered difference of successive rate estimates (time constant
//!   [`Sensing::angular_acceleration_filter_s`]).
//!
//! **Timing.** The position and velocity the cascade uses are sampled at
//! [`Timing::position_loop_hz`] and are [`Timing::position_latency_s`] old (with a position
//! loop that only reads them, holding them is the same as running the loop at that rate);
//! the whole command is recomputed at [`Timing::attitude_loop_hz`] (zero-order hold) and
//! reaches the motors [`Timing::actuation_latency_s`] later.
//!
//! **Model error.** The plant is built from perturbed parameters, the controller keeps the
//! nominal ones: central body mass, the central body's inertia (and so every
//! configuration's), the
//! reaction-torque coefficients `κ±`, the arm angle `θ`, and a per-motor thrust gain (the
//! propeller constant: thrust = `(1 + e_i)` × command, saturating at the same `f_max`).
//!
//! **Air.** Wind `w` (frame `E`) = mean + turbulence + a discrete gust; the turbulence is the
//! Dryden form with first-order shaping filters per axis (the low-altitude model of
//! MIL-HDBK-1797 uses a second-order filter for the vertical component; first order is the
//! stated simplification), time constant `L/V` with `V = max(‖mean‖, 1 m/s)`; the gust is the
//! standard `1 − cos` shape. The air acts through linear rotor drag (Faessler, Franchi,
//! Scaramuzza, "Differential flatness of quadrotor dynamics subject to rotor drag", RA-L 2018):
//! `F_B = −D R^{BE} (v − w)` at the vehicle's centre of mass (with `v` its velocity; the
//! model has no drag moment), `D = diag(d_h, d_h, d_v)`.

use nalgebra::{UnitQuaternion, Vector3, Vector4};
use serde::{Deserialize, Serialize};

use crate::control::VehicleState;
use crate::simulation::MultibodyModel;
use crate::validation::ParameterError;

/// A deterministic random stream: xoshiro256++ seeded by SplitMix64 (the generators of
/// Blackman and Vigna), with Box–Muller normals. A run's stream depends only on its seed.
#[derive(Clone, Debug)]
pub struct Rng {
    s: [u64; 4],
    spare: Option<f64>,
}

/// SplitMix64's output function of `x` (also the seed sequence of [`Rng`]).
pub fn splitmix64(x: u64) -> u64 {
    let mut z = x.wrapping_add(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

impl Rng {
    /// The stream of `seed`.
    pub fn new(seed: u64) -> Self {
        let mut x = seed;
        let s = core::array::from_fn(|_| {
            x = x.wrapping_add(0x9E37_79B9_7F4A_7C15);
            splitmix64(x)
        });
        Rng { s, spare: None }
    }

    /// The next 64 random bits.
    pub fn next_u64(&mut self) -> u64 {
        let s = &mut self.s;
        let out = s[0].wrapping_add(s[3]).rotate_left(23).wrapping_add(s[0]);
        let t = s[1] << 17;
        s[2] ^= s[0];
        s[3] ^= s[1];
        s[1] ^= s[2];
        s[0] ^= s[3];
        s[2] ^= t;
        s[3] = s[3].rotate_left(45);
        out
    }

    /// Uniform in `[0, 1)` (53 bits).
    pub fn uniform(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
    }

    /// Standard normal (Box–Muller, both values used).
    pub fn normal(&mut self) -> f64 {
        if let Some(z) = self.spare.take() {
            return z;
        }
        let u1 = 1.0 - self.uniform();
        let u2 = self.uniform();
        let r = (-2.0 * u1.ln()).sqrt();
        let (s, c) = (core::f64::consts::TAU * u2).sin_cos();
        self.spare = Some(r * s);
        r * c
    }

    /// A vector of three independent standard normals.
    pub fn normal3(&mut self) -> Vector3<f64> {
        Vector3::new(self.normal(), self.normal(), self.normal())
    }
}

/// The estimate's errors (see the module docs). Zero everywhere: the exact state.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Sensing {
    /// Rate-gyro white-noise density, rad/s/√Hz.
    pub gyro_noise_density: f64,
    /// Deviation of the constant gyro bias per axis (drawn per run), rad/s.
    pub gyro_bias: f64,
    /// Time constant of the rate estimate's first-order low-pass, s (0: none).
    pub gyro_filter_s: f64,
    /// Stationary deviation of the attitude estimate's roll and pitch error, rad.
    pub attitude_error_tilt: f64,
    /// Stationary deviation of its yaw error, rad.
    pub attitude_error_yaw: f64,
    /// Correlation time of the attitude error, s.
    pub attitude_error_correlation_s: f64,
    /// Stationary deviation of the position estimate's error per axis, m.
    pub position_error: f64,
    /// Stationary deviation of the velocity estimate's error per axis, m/s.
    pub velocity_error: f64,
    /// Correlation time of the position and velocity errors, s.
    pub position_error_correlation_s: f64,
    /// Time constant of the angular-acceleration estimate's low-pass, s (0: the plain
    /// difference of successive rate estimates).
    pub angular_acceleration_filter_s: f64,
}

impl Default for Sensing {
    fn default() -> Self {
        Sensing {
            gyro_noise_density: 0.0,
            gyro_bias: 0.0,
            gyro_filter_s: 0.0,
            attitude_error_tilt: 0.0,
            attitude_error_yaw: 0.0,
            attitude_error_correlation_s: 0.1,
            position_error: 0.0,
            velocity_error: 0.0,
            position_error_correlation_s: 0.05,
            angular_acceleration_filter_s: 0.0,
        }
    }
}

/// Loop rates and latencies. The default: every step, no delay.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Timing {
    /// Rate of the position and velocity the cascade sees, Hz (`None`: every step).
    pub position_loop_hz: Option<f64>,
    /// Age of the position and velocity when used, s.
    pub position_latency_s: f64,
    /// Rate at which the command is recomputed (held in between), Hz (`None`: every step).
    pub attitude_loop_hz: Option<f64>,
    /// Delay from the command to the motors, s.
    pub actuation_latency_s: f64,
}

impl Default for Timing {
    fn default() -> Self {
        Timing {
            position_loop_hz: None,
            position_latency_s: 0.0,
            attitude_loop_hz: None,
            actuation_latency_s: 0.0,
        }
    }
}

/// The plant's parameters relative to the controller's model (zero: identical).
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ModelError {
    /// Relative error of the central body's mass (plant = `(1 + e)` × nominal).
    pub body_mass: f64,
    /// Relative error of the central body's own inertia `J_B` (every configuration's
    /// whole-vehicle inertia follows).
    pub inertia: f64,
    /// Relative error of the reaction-torque coefficients `κ±`.
    pub kappa: f64,
    /// Error of the arm angle `θ`, deg.
    pub arm_angle_deg: f64,
    /// Relative error of each motor's thrust gain (the propeller constant).
    pub thrust_gain: [f64; 4],
}

/// Wind, gusts and rotor drag. The default: still air, no drag.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Air {
    /// Mean wind, frame `E`, m/s.
    pub mean_wind_e: [f64; 3],
    /// Dryden turbulence deviations `(σ_u, σ_v, σ_w)` along `x_E, y_E, z_E`, m/s.
    pub turbulence_sigma: [f64; 3],
    /// Dryden length scales `(L_u, L_v, L_w)`, m.
    pub turbulence_length: [f64; 3],
    /// Peak of the `1 − cos` gust, frame `E`, m/s (zero: no gust).
    pub gust_e: [f64; 3],
    /// Start of the gust, s.
    pub gust_at_s: f64,
    /// Length of the gust, s.
    pub gust_duration_s: f64,
    /// Horizontal rotor-drag coefficient `d_h`, N s/m.
    pub drag_horizontal: f64,
    /// Vertical rotor-drag coefficient `d_v`, N s/m.
    pub drag_vertical: f64,
}

impl Default for Air {
    fn default() -> Self {
        Air {
            mean_wind_e: [0.0; 3],
            turbulence_sigma: [0.0; 3],
            turbulence_length: [11.9, 11.9, 1.5],
            gust_e: [0.0; 3],
            gust_at_s: 0.0,
            gust_duration_s: 1.0,
            drag_horizontal: 0.0,
            drag_vertical: 0.0,
        }
    }
}

/// The plausible range of every flight condition ([`FlightConditions::validate`] refuses a
/// value outside it, naming the field). Wide: from the lab to a stormy field, with
/// estimators from a motion-capture EKF to a poor GPS.
pub mod plausible {
    use crate::validation::Plausible;

    /// Gyro white-noise density, rad/s/√Hz: up to 0.1 (four hundred times the BMI088's).
    pub const GYRO_NOISE_DENSITY: Plausible = Plausible::new(0.0, 0.1);
    /// Gyro bias deviation, rad/s: up to 1 (57 °/s, an uncalibrated consumer gyro is 100
    /// times better).
    pub const GYRO_BIAS: Plausible = Plausible::new(0.0, 1.0);
    /// Filter time constants, s: up to 1.
    pub const FILTER_S: Plausible = Plausible::new(0.0, 1.0);
    /// Attitude estimate error deviations, rad: up to 0.5 (29°).
    pub const ATTITUDE_ERROR: Plausible = Plausible::new(0.0, 0.5);
    /// Correlation times of the estimate errors, s: 1 ms to 100 s.
    pub const CORRELATION_S: Plausible = Plausible::new(1e-3, 100.0);
    /// Position estimate error deviation, m: up to 10 (a poor GPS).
    pub const POSITION_ERROR: Plausible = Plausible::new(0.0, 10.0);
    /// Velocity estimate error deviation, m/s: up to 10.
    pub const VELOCITY_ERROR: Plausible = Plausible::new(0.0, 10.0);
    /// Loop rates, Hz: 1 to 100 kHz.
    pub const LOOP_HZ: Plausible = Plausible::new(1.0, 1e5);
    /// Relative model errors (body mass, inertia, `κ±`): up to +1000 % (their lower limits
    /// are the stated ones, where the plant's value stays positive).
    pub const RELATIVE_ERROR: Plausible = Plausible::magnitude(0.0, 10.0);
    /// Arm-angle error, deg: at most 10 in magnitude.
    pub const ARM_ANGLE_ERROR_DEG: Plausible = Plausible::magnitude(0.0, 10.0);
    /// Every component of the mean wind and of the gust peak, m/s: at most 50 in magnitude
    /// (a storm: no multirotor of the library's range flies in more).
    pub const WIND: Plausible = Plausible::magnitude(0.0, 50.0);
    /// Turbulence deviations, m/s: up to 20 (severe turbulence).
    pub const TURBULENCE: Plausible = Plausible::new(0.0, 20.0);
    /// Turbulence length scales, m: 0.1 to 10 km.
    pub const TURBULENCE_LENGTH: Plausible = Plausible::new(0.1, 1e4);
    /// Gust start and length, s: up to an hour (the longest run).
    pub const GUST_TIME_S: Plausible = Plausible::new(0.0, 3600.0);
    /// Rotor-drag coefficients, N s/m: up to 1000 (a tonne's vehicle has ≈ 250).
    pub const DRAG: Plausible = Plausible::new(0.0, 1e3);
}

/// Everything a run adds to the paper's exact-state flight (see the module docs).
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct FlightConditions {
    /// The estimate's errors.
    pub sensing: Sensing,
    /// Loop rates and latencies.
    pub timing: Timing,
    /// Plant vs model.
    pub model_error: ModelError,
    /// Wind and drag.
    pub air: Air,
    /// Largest rate of change of a motor's thrust, N/s (`None`: no slew limit).
    pub thrust_rate_limit: Option<f64>,
}

impl FlightConditions {
    /// The paper's laboratory (`sec:experiments`, experimental setup), indoors, with these
    /// values and reasons:
    ///
    /// | part | value | source or reasoning |
    /// |---|---|---|
    /// | gyro noise density | 0.014 °/s/√Hz | BMI088 data sheet (the Crazyflie 2.1's IMU; the 2.0's MPU-9250: 0.01) |
    /// | gyro bias | 0.1 °/s per axis | residual after the at-rest calibration every Crazyflie start does |
    /// | gyro low-pass | 2 ms (80 Hz) | the Crazyflie firmware's default gyro low-pass cut-off |
    /// | attitude error | 0.3° tilt, 0.5° yaw, 0.1 s | an EKF on 200 Hz motion capture: marker noise of ≈ 0.1 mm over a 0.24 m frame, plus marker-model misalignment |
    /// | position, velocity error | 1 mm, 1 cm/s, 0.05 s | the same EKF's position (sub-mm capture) and its differentiated velocity |
    /// | angular acceleration filter | 20 ms | a rate derivative filtered to the motor time constant |
    /// | position loop | 50 Hz, 15 ms old | offboard position controller at 50 Hz over radio (paper); 5 ms capture/EKF + 10 ms radio, assumed |
    /// | attitude loop | 500 Hz, 2 ms to the motors | Crazyflie attitude controller and ESC commands at 500 Hz (paper) |
    /// | thrust slew | 40 N/s | ≈ full forward range (3.9 N) in 0.1 s, the order of small brushless rotors |
    /// | model error | body mass +3 %, inertia +10 %, κ −10 %, θ +0.5°, thrust gains (+4, −3, +2, −4) % | typical of hand-measured inertias and static thrust-stand propeller fits; in campaigns these are distributions |
    /// | air | still; rotor drag `d_h` = 0.15, `d_v` = 0.05 N s/m | indoors; drag ≈ 0.25 `m_Σ` per second, the order Faessler et al. identify |
    pub fn paper_lab() -> Self {
        FlightConditions {
            sensing: Sensing {
                gyro_noise_density: 0.014f64.to_radians(),
                gyro_bias: 0.1f64.to_radians(),
                gyro_filter_s: 0.002,
                attitude_error_tilt: 0.3f64.to_radians(),
                attitude_error_yaw: 0.5f64.to_radians(),
                attitude_error_correlation_s: 0.1,
                position_error: 0.001,
                velocity_error: 0.01,
                position_error_correlation_s: 0.05,
                angular_acceleration_filter_s: 0.02,
            },
            timing: Timing {
                position_loop_hz: Some(50.0),
                position_latency_s: 0.015,
                attitude_loop_hz: Some(500.0),
                actuation_latency_s: 0.002,
            },
            model_error: ModelError {
                body_mass: 0.03,
                inertia: 0.10,
                kappa: -0.10,
                arm_angle_deg: 0.5,
                thrust_gain: [0.04, -0.03, 0.02, -0.04],
            },
            air: Air {
                drag_horizontal: 0.15,
                drag_vertical: 0.05,
                ..Air::default()
            },
            thrust_rate_limit: Some(40.0),
        }
    }

    /// [`FlightConditions::paper_lab`] outdoors in light turbulence: Dryden low-altitude
    /// model of MIL-HDBK-1797 at 1.5 m with `W₂₀` = 15 kn (`σ_w = 0.1 W₂₀` = 0.77 m/s,
    /// `σ_u = σ_v` = 1.52 m/s, `L_u = L_v` = 11.9 m, `L_w` = 1.5 m), a 2 m/s mean wind
    /// along `x_E` and a 2 m/s `1 − cos` gust along `y_E` at 3 s lasting 0.5 s.
    pub fn outdoor() -> Self {
        FlightConditions {
            air: Air {
                mean_wind_e: [2.0, 0.0, 0.0],
                turbulence_sigma: [1.52, 1.52, 0.77],
                turbulence_length: [11.9, 11.9, 1.5],
                gust_e: [0.0, 2.0, 0.0],
                gust_at_s: 3.0,
                gust_duration_s: 0.5,
                ..Self::paper_lab().air
            },
            ..Self::paper_lab()
        }
    }

    /// Whether anything is switched on (the default run is the exact one).
    pub fn is_exact(&self) -> bool {
        *self == FlightConditions::default()
    }

    /// Checks every field, naming it and its value: finite everywhere; non-negative where it
    /// is a deviation, delay or coefficient, latencies at most 1 s; rates, correlation times,
    /// lengths and the slew limit positive; relative errors above −1 (inertia −0.5, mass
    /// −0.9), thrust gains in (−1, 1); and every field within its plausible range
    /// ([`plausible`]: e.g. wind at most 50 m/s, a gyro no worse than 0.1 rad/s/√Hz).
    pub fn validate(&self) -> Result<(), ParameterError> {
        use crate::validation::{at_most, finite, in_range, non_negative, positive};
        let (s, t, m, a) = (&self.sensing, &self.timing, &self.model_error, &self.air);
        let non_negative_fields: [(&'static str, f64); 16] = [
            ("sensing.gyro_noise_density", s.gyro_noise_density),
            ("sensing.gyro_bias", s.gyro_bias),
            ("sensing.gyro_filter_s", s.gyro_filter_s),
            ("sensing.attitude_error_tilt", s.attitude_error_tilt),
            ("sensing.attitude_error_yaw", s.attitude_error_yaw),
            ("sensing.position_error", s.position_error),
            ("sensing.velocity_error", s.velocity_error),
            (
                "sensing.angular_acceleration_filter_s",
                s.angular_acceleration_filter_s,
            ),
            ("timing.position_latency_s", t.position_latency_s),
            ("timing.actuation_latency_s", t.actuation_latency_s),
            ("air.turbulence_sigma[0]", a.turbulence_sigma[0]),
            ("air.turbulence_sigma[1]", a.turbulence_sigma[1]),
            ("air.turbulence_sigma[2]", a.turbulence_sigma[2]),
            ("air.gust_at_s", a.gust_at_s),
            ("air.drag_horizontal", a.drag_horizontal),
            ("air.drag_vertical", a.drag_vertical),
        ];
        for (field, value) in non_negative_fields {
            non_negative(field, value)?;
        }
        at_most("timing.position_latency_s", t.position_latency_s, 1.0)?;
        at_most("timing.actuation_latency_s", t.actuation_latency_s, 1.0)?;
        let finite_fields: [(&'static str, f64); 7] = [
            ("air.mean_wind_e[0]", a.mean_wind_e[0]),
            ("air.mean_wind_e[1]", a.mean_wind_e[1]),
            ("air.mean_wind_e[2]", a.mean_wind_e[2]),
            ("air.gust_e[0]", a.gust_e[0]),
            ("air.gust_e[1]", a.gust_e[1]),
            ("air.gust_e[2]", a.gust_e[2]),
            ("model_error.arm_angle_deg", m.arm_angle_deg),
        ];
        for (field, value) in finite_fields {
            finite(field, value)?;
        }
        // Relative errors: the plant's value (1 + e) × nominal must stay positive.
        in_range("model_error.kappa", m.kappa, -1.0, f64::MAX)?;
        in_range("model_error.inertia", m.inertia, -0.5, f64::MAX)?;
        in_range("model_error.body_mass", m.body_mass, -0.9, f64::MAX)?;
        const GAINS: [&str; 4] = [
            "model_error.thrust_gain[0]",
            "model_error.thrust_gain[1]",
            "model_error.thrust_gain[2]",
            "model_error.thrust_gain[3]",
        ];
        for (field, g) in GAINS.into_iter().zip(m.thrust_gain) {
            in_range(field, g, -1.0, 1.0)?;
        }
        let positive_fields: [(&'static str, f64); 9] = [
            (
                "sensing.attitude_error_correlation_s",
                s.attitude_error_correlation_s,
            ),
            (
                "sensing.position_error_correlation_s",
                s.position_error_correlation_s,
            ),
            ("timing.position_loop_hz", t.position_loop_hz.unwrap_or(1.0)),
            ("timing.attitude_loop_hz", t.attitude_loop_hz.unwrap_or(1.0)),
            ("air.turbulence_length[0]", a.turbulence_length[0]),
            ("air.turbulence_length[1]", a.turbulence_length[1]),
            ("air.turbulence_length[2]", a.turbulence_length[2]),
            ("air.gust_duration_s", a.gust_duration_s),
            ("thrust_rate_limit", self.thrust_rate_limit.unwrap_or(1.0)),
        ];
        for (field, value) in positive_fields {
            positive(field, value)?;
        }
        use plausible as r;
        let ranges = [
            (
                "sensing.gyro_noise_density",
                s.gyro_noise_density,
                r::GYRO_NOISE_DENSITY,
            ),
            ("sensing.gyro_bias", s.gyro_bias, r::GYRO_BIAS),
            ("sensing.gyro_filter_s", s.gyro_filter_s, r::FILTER_S),
            (
                "sensing.attitude_error_tilt",
                s.attitude_error_tilt,
                r::ATTITUDE_ERROR,
            ),
            (
                "sensing.attitude_error_yaw",
                s.attitude_error_yaw,
                r::ATTITUDE_ERROR,
            ),
            (
                "sensing.attitude_error_correlation_s",
                s.attitude_error_correlation_s,
                r::CORRELATION_S,
            ),
            (
                "sensing.position_error",
                s.position_error,
                r::POSITION_ERROR,
            ),
            (
                "sensing.velocity_error",
                s.velocity_error,
                r::VELOCITY_ERROR,
            ),
            (
                "sensing.position_error_correlation_s",
                s.position_error_correlation_s,
                r::CORRELATION_S,
            ),
            (
                "sensing.angular_acceleration_filter_s",
                s.angular_acceleration_filter_s,
                r::FILTER_S,
            ),
            (
                "timing.position_loop_hz",
                t.position_loop_hz.unwrap_or(50.0),
                r::LOOP_HZ,
            ),
            (
                "timing.attitude_loop_hz",
                t.attitude_loop_hz.unwrap_or(50.0),
                r::LOOP_HZ,
            ),
            ("model_error.body_mass", m.body_mass, r::RELATIVE_ERROR),
            ("model_error.inertia", m.inertia, r::RELATIVE_ERROR),
            ("model_error.kappa", m.kappa, r::RELATIVE_ERROR),
            (
                "model_error.arm_angle_deg",
                m.arm_angle_deg,
                r::ARM_ANGLE_ERROR_DEG,
            ),
            ("air.mean_wind_e[0]", a.mean_wind_e[0], r::WIND),
            ("air.mean_wind_e[1]", a.mean_wind_e[1], r::WIND),
            ("air.mean_wind_e[2]", a.mean_wind_e[2], r::WIND),
            ("air.gust_e[0]", a.gust_e[0], r::WIND),
            ("air.gust_e[1]", a.gust_e[1], r::WIND),
            ("air.gust_e[2]", a.gust_e[2], r::WIND),
            (
                "air.turbulence_sigma[0]",
                a.turbulence_sigma[0],
                r::TURBULENCE,
            ),
            (
                "air.turbulence_sigma[1]",
                a.turbulence_sigma[1],
                r::TURBULENCE,
            ),
            (
                "air.turbulence_sigma[2]",
                a.turbulence_sigma[2],
                r::TURBULENCE,
            ),
            (
                "air.turbulence_length[0]",
                a.turbulence_length[0],
                r::TURBULENCE_LENGTH,
            ),
            (
                "air.turbulence_length[1]",
                a.turbulence_length[1],
                r::TURBULENCE_LENGTH,
            ),
            (
                "air.turbulence_length[2]",
                a.turbulence_length[2],
                r::TURBULENCE_LENGTH,
            ),
            ("air.gust_at_s", a.gust_at_s, r::GUST_TIME_S),
            ("air.gust_duration_s", a.gust_duration_s, r::GUST_TIME_S),
            ("air.drag_horizontal", a.drag_horizontal, r::DRAG),
            ("air.drag_vertical", a.drag_vertical, r::DRAG),
            (
                "thrust_rate_limit",
                self.thrust_rate_limit.unwrap_or(40.0),
                crate::comparison::plausible::THRUST_RATE_LIMIT,
            ),
        ];
        for (field, value, range) in ranges {
            range.check(field, value)?;
        }
        Ok(())
    }

    /// The plant: `nominal`'s bodies with [`ModelError`] applied — arm angle and `κ±` in
    /// its parameters, the central body's mass and inertia `J_B` scaled after its inertia
    /// is derived (so no error makes it non-physical); `with_payload` holds the payload.
    /// The thrust gains act on the commands ([`ConditionsState::actuate`]). `None` if the
    /// perturbed geometry leaves no positive-definite body.
    pub fn plant(&self, nominal: &MultibodyModel, with_payload: bool) -> Option<MultibodyModel> {
        let m = &self.model_error;
        let mut p = nominal.params;
        p.propeller.kappa_forward *= 1.0 + m.kappa;
        p.propeller.kappa_reverse *= 1.0 + m.kappa;
        p.arm_angle += m.arm_angle_deg.to_radians();
        let mut model = if with_payload {
            MultibodyModel::with_payload(&p)?
        } else {
            MultibodyModel::new(&p)?
        };
        model.body_inertia = nominal.body_inertia * (1.0 + m.inertia);
        model.params.body_mass *= 1.0 + m.body_mass;
        Some(model)
    }
}

/// A first-order Gauss–Markov process per axis, exact discretisation:
/// `x ← φ x + σ √(1 − φ²) n`, `φ = e^{−h/τ}`; starts in its stationary distribution.
#[derive(Clone, Copy, Debug)]
struct GaussMarkov {
    x: Vector3<f64>,
    phi: Vector3<f64>,
    sigma: Vector3<f64>,
}

impl GaussMarkov {
    fn new(sigma: Vector3<f64>, tau: Vector3<f64>, h: f64, rng: &mut Rng) -> Self {
        let phi = tau.map(|t| (-h / t).exp());
        GaussMarkov {
            x: rng.normal3().component_mul(&sigma),
            phi,
            sigma,
        }
    }

    fn step(&mut self, rng: &mut Rng) -> Vector3<f64> {
        let n = rng.normal3();
        for k in 0..3 {
            let drive = self.sigma[k] * (1.0 - self.phi[k] * self.phi[k]).sqrt();
            self.x[k] = self.phi[k] * self.x[k] + drive * n[k];
        }
        self.x
    }
}

/// A first-order low-pass `y ← y + a (x − y)`, `a = h / (τ + h)` (τ = 0: pass-through).
fn low_pass(y: &mut Vector3<f64>, x: &Vector3<f64>, tau: f64, h: f64) {
    let a = h / (tau + h);
    *y += (x - *y) * a;
}

/// A run's conditions as they evolve: the random processes, the filters, the delay lines.
#[derive(Clone, Debug)]
pub struct ConditionsState {
    conditions: FlightConditions,
    h: f64,
    rng: Rng,
    gyro_bias: Vector3<f64>,
    rate: Option<Vector3<f64>>,
    acceleration: Vector3<f64>,
    attitude_error: GaussMarkov,
    position_error: GaussMarkov,
    velocity_error: GaussMarkov,
    turbulence: GaussMarkov,
    /// True `(p, v)` of the past steps, newest last.
    history: std::collections::VecDeque<(Vector3<f64>, Vector3<f64>)>,
    held_position: Option<(Vector3<f64>, Vector3<f64>)>,
    position_every: usize,
    attitude_every: usize,
    commands: std::collections::VecDeque<Vector4<f64>>,
    step: usize,
}

fn steps(seconds: f64, h: f64) -> usize {
    (seconds / h).round().max(0.0) as usize
}

fn every(hz: Option<f64>, h: f64) -> usize {
    hz.map_or(1, |hz| ((1.0 / hz) / h).round().max(1.0) as usize)
}

impl ConditionsState {
    /// The conditions of one run with step `h` (s), its random stream from `seed`, the
    /// motors starting at `initial_command` (N).
    pub fn new(
        conditions: &FlightConditions,
        h: f64,
        seed: u64,
        initial_command: Vector4<f64>,
    ) -> Self {
        let mut rng = Rng::new(seed);
        let s = &conditions.sensing;
        let a = &conditions.air;
        let gyro_bias = rng.normal3() * s.gyro_bias;
        let attitude_error = GaussMarkov::new(
            Vector3::new(
                s.attitude_error_tilt,
                s.attitude_error_tilt,
                s.attitude_error_yaw,
            ),
            Vector3::repeat(s.attitude_error_correlation_s),
            h,
            &mut rng,
        );
        let position_error = GaussMarkov::new(
            Vector3::repeat(s.position_error),
            Vector3::repeat(s.position_error_correlation_s),
            h,
            &mut rng,
        );
        let velocity_error = GaussMarkov::new(
            Vector3::repeat(s.velocity_error),
            Vector3::repeat(s.position_error_correlation_s),
            h,
            &mut rng,
        );
        let speed = Vector3::from(a.mean_wind_e).norm().max(1.0);
        let turbulence = GaussMarkov::new(
            Vector3::from(a.turbulence_sigma),
            Vector3::from(a.turbulence_length) / speed,
            h,
            &mut rng,
        );
        let latency_steps = steps(conditions.timing.actuation_latency_s, h);
        ConditionsState {
            conditions: *conditions,
            h,
            rng,
            gyro_bias,
            rate: None,
            acceleration: Vector3::zeros(),
            attitude_error,
            position_error,
            velocity_error,
            turbulence,
            history: std::collections::VecDeque::new(),
            held_position: None,
            position_every: every(conditions.timing.position_loop_hz, h),
            attitude_every: every(conditions.timing.attitude_loop_hz, h),
            commands: std::iter::repeat_n(initial_command, latency_steps).collect(),
            step: 0,
        }
    }

    /// Whether the command is recomputed at this step (else the last one is held).
    pub fn computes_command(&self) -> bool {
        self.step.is_multiple_of(self.attitude_every)
    }

    /// The estimate of `truth` the controller sees at this step.
    pub fn estimate(&mut self, truth: &VehicleState<f64>) -> VehicleState<f64> {
        let s = self.conditions.sensing;
        let h = self.h;
        // Position and velocity: delayed, sampled, noisy.
        let age = steps(self.conditions.timing.position_latency_s, h);
        self.history.push_back((truth.position_e, truth.velocity_e));
        while self.history.len() > age + 1 {
            self.history.pop_front();
        }
        let (p_err, v_err) = (
            self.position_error.step(&mut self.rng),
            self.velocity_error.step(&mut self.rng),
        );
        if self.step.is_multiple_of(self.position_every) || self.held_position.is_none() {
            let (p, v) = self
                .history
                .front()
                .copied()
                .unwrap_or((truth.position_e, truth.velocity_e));
            self.held_position = Some((p + p_err, v + v_err));
        }
        let (position_e, velocity_e) = self
            .held_position
            .unwrap_or((truth.position_e, truth.velocity_e));
        // Attitude: the EKF's error as a rotation in B.
        let e = self.attitude_error.step(&mut self.rng);
        let attitude = truth.attitude * UnitQuaternion::from_scaled_axis(e);
        // Rate: bias, white noise, low-pass; acceleration from its differences.
        let measured = truth.angular_velocity_b
            + self.gyro_bias
            + self.rng.normal3() * (s.gyro_noise_density / h.sqrt());
        let previous = self.rate;
        let rate = match previous {
            Some(mut r) => {
                low_pass(&mut r, &measured, s.gyro_filter_s, h);
                r
            }
            None => measured,
        };
        if let Some(p) = previous {
            let raw = (rate - p) / h;
            low_pass(
                &mut self.acceleration,
                &raw,
                s.angular_acceleration_filter_s,
                h,
            );
        }
        self.rate = Some(rate);
        VehicleState {
            position_e,
            velocity_e,
            attitude,
            angular_velocity_b: rate,
            angular_acceleration_b: self.acceleration,
        }
    }

    /// The thrusts the motors are commanded this step: `command` delayed by the actuation
    /// latency, times each motor's thrust gain (N). Advances the step counter.
    pub fn actuate(&mut self, command: &Vector4<f64>) -> [f64; 4] {
        self.commands.push_back(*command);
        let out = self.commands.pop_front().unwrap_or(*command);
        self.step += 1;
        let g = self.conditions.model_error.thrust_gain;
        core::array::from_fn(|i| out[i] * (1.0 + g[i]))
    }

    /// The wind at time `t` (frame `E`, m/s): mean, turbulence (advanced one step), gust.
    pub fn wind(&mut self, t: f64) -> Vector3<f64> {
        let a = self.conditions.air;
        let turbulence = self.turbulence.step(&mut self.rng);
        let tau = (t - a.gust_at_s) / a.gust_duration_s;
        let gust = if (0.0..=1.0).contains(&tau) {
            Vector3::from(a.gust_e) * (0.5 * (1.0 - (core::f64::consts::TAU * tau).cos()))
        } else {
            Vector3::zeros()
        };
        Vector3::from(a.mean_wind_e) + turbulence + gust
    }

    /// Rotor drag on the central body for body velocity `v_e` in `wind_e` (frame `E`, N):
    /// `−R D Rᵀ (v − w)`.
    pub fn drag(
        &self,
        attitude: &UnitQuaternion<f64>,
        velocity_e: &Vector3<f64>,
        wind_e: &Vector3<f64>,
    ) -> Vector3<f64> {
        let a = &self.conditions.air;
        let rel_b = attitude.inverse() * (velocity_e - wind_e);
        let d = Vector3::new(a.drag_horizontal, a.drag_horizontal, a.drag_vertical);
        -(attitude * rel_b.component_mul(&d))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_random_stream_is_deterministic_and_its_normals_have_unit_variance() {
        let mut a = Rng::new(7);
        let mut b = Rng::new(7);
        assert_eq!(a.next_u64(), b.next_u64());
        assert_ne!(Rng::new(7).next_u64(), Rng::new(8).next_u64());
        let n = 200_000;
        let (mut sum, mut sq) = (0.0, 0.0);
        for _ in 0..n {
            let z = a.normal();
            sum += z;
            sq += z * z;
        }
        let mean = sum / n as f64;
        let var = sq / n as f64 - mean * mean;
        // Standard errors: 1/√n = 0.0022 for the mean, √(2/n) = 0.0032 for the variance.
        assert!(mean.abs() < 0.01, "{mean}");
        assert!((var - 1.0).abs() < 0.015, "{var}");
    }

    #[test]
    fn a_gauss_markov_process_keeps_its_stationary_deviation_and_correlation() {
        let mut rng = Rng::new(3);
        let (h, tau, sigma) = (1e-3, 0.05, 0.2);
        let mut p = GaussMarkov::new(Vector3::repeat(sigma), Vector3::repeat(tau), h, &mut rng);
        let lag = steps(tau, h);
        let xs: Vec<f64> = (0..400_000).map(|_| p.step(&mut rng).x).collect();
        let var = xs.iter().map(|x| x * x).sum::<f64>() / xs.len() as f64;
        let cov = xs.windows(lag + 1).map(|w| w[0] * w[lag]).sum::<f64>() / (xs.len() - lag) as f64;
        assert!(
            (var.sqrt() - sigma).abs() < 0.02 * sigma * 5.0,
            "{}",
            var.sqrt()
        );
        // Correlation at one correlation time: e^{-1}.
        assert!((cov / var - (-1.0f64).exp()).abs() < 0.05, "{}", cov / var);
    }

    #[test]
    fn default_conditions_are_exact_and_the_lab_validates() {
        assert!(FlightConditions::default().is_exact());
        assert!(FlightConditions::default().validate().is_ok());
        assert!(FlightConditions::paper_lab().validate().is_ok());
        assert!(FlightConditions::outdoor().validate().is_ok());
        let mut bad = FlightConditions::paper_lab();
        bad.sensing.gyro_bias = f64::NAN;
        assert_eq!(bad.validate().unwrap_err().field, "sensing.gyro_bias");
        let mut bad = FlightConditions::paper_lab();
        bad.model_error.thrust_gain[2] = -1.5;
        assert_eq!(
            bad.validate().unwrap_err().field,
            "model_error.thrust_gain[2]"
        );
        let mut bad = FlightConditions::paper_lab();
        bad.model_error.kappa = -2.0;
        let e = bad.validate().unwrap_err();
        assert_eq!(
            (e.field, e.value),
            ("model_error.kappa", -2.0),
            "the value as given"
        );
        let mut bad = FlightConditions::paper_lab();
        bad.air.mean_wind_e[1] = f64::INFINITY;
        assert_eq!(bad.validate().unwrap_err().field, "air.mean_wind_e[1]");
        let mut bad = FlightConditions::paper_lab();
        bad.timing.attitude_loop_hz = Some(0.0);
        assert_eq!(bad.validate().unwrap_err().field, "timing.attitude_loop_hz");
    }

    #[test]
    fn the_actuation_delay_holds_commands_for_the_stated_steps_and_applies_the_gains() {
        let mut c = FlightConditions::default();
        c.timing.actuation_latency_s = 0.003;
        c.model_error.thrust_gain = [0.1, 0.0, -0.1, 0.0];
        let mut s = ConditionsState::new(&c, 1e-3, 1, Vector4::repeat(1.0));
        let outs: Vec<[f64; 4]> = (0..5)
            .map(|k| s.actuate(&Vector4::repeat(2.0 + k as f64)))
            .collect();
        assert_eq!(outs[0], [1.1, 1.0, 0.9, 1.0]);
        assert_eq!(outs[2][1], 1.0);
        assert_eq!(outs[3][1], 2.0, "the command of step 0 arrives at step 3");
        assert_eq!(outs[4][1], 3.0);
    }

    #[test]
    fn the_position_estimate_is_sampled_and_as_old_as_the_latency() {
        let mut c = FlightConditions::default();
        c.timing.position_loop_hz = Some(100.0);
        c.timing.position_latency_s = 0.002;
        let mut s = ConditionsState::new(&c, 1e-3, 1, Vector4::zeros());
        let mut seen = Vec::new();
        for k in 0..25 {
            let truth = VehicleState {
                position_e: Vector3::new(k as f64, 0.0, 0.0),
                velocity_e: Vector3::zeros(),
                attitude: UnitQuaternion::identity(),
                angular_velocity_b: Vector3::zeros(),
                angular_acceleration_b: Vector3::zeros(),
            };
            seen.push(s.estimate(&truth).position_e.x);
            s.actuate(&Vector4::zeros());
        }
        // Sampled at steps 0, 10, 20 with the value of two steps before (clamped at 0).
        assert_eq!(&seen[..3], &[0.0, 0.0, 0.0]);
        assert_eq!(seen[9], 0.0);
        assert_eq!(seen[10], 8.0);
        assert_eq!(seen[19], 8.0);
        assert_eq!(seen[20], 18.0);
    }

    #[test]
    fn rotor_drag_opposes_the_airspeed_and_vanishes_moving_with_the_wind() {
        let c = FlightConditions::paper_lab();
        let s = ConditionsState::new(&c, 1e-3, 1, Vector4::zeros());
        let q = UnitQuaternion::from_euler_angles(0.0, 0.0, 0.7);
        let v = Vector3::new(1.0, 0.0, 0.0);
        let f = s.drag(&q, &v, &Vector3::zeros());
        assert!((f + v * 0.15).norm() < 1e-12, "level: horizontal drag {f}");
        assert!(s.drag(&q, &v, &v).norm() < 1e-15);
        let up = Vector3::new(0.0, 0.0, 2.0);
        assert!((s.drag(&q, &up, &Vector3::zeros()) + up * 0.05).norm() < 1e-12);
    }
}
