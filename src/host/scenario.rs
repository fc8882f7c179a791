//! The experiments of `sec:experiments` as scenarios: a reference for the vehicle's centre of
//! mass and yaw, the configuration it starts in, and the configuration changes it commands.
//! Host only (`std`); [`crate::comparison`] flies them in the [`crate::simulation`].
//!
//! | scenario | paper | what happens |
//! |---|---|---|
//! | [`Scenario::FigureEight`] | `sec:figEight`, `eq:figEight` | ten cycles of the eight, yaw along the path |
//! | [`Scenario::Tunnel`] | `sec:tunnel` | hover, fold arms 2 and 4, fly 2 m, unfold |
//! | [`Scenario::VerticalGap`] | `sec:vertGap` | climb, fold all four arms (−1 N each), fall, unfold (+1 N), stop |
//! | [`Scenario::Payload`] | `sec:experiments` (grasping) | carry the box between folded arms 2 and 4 |
//! | [`Scenario::AttitudeRecovery`] | stress | start tilted (e.g. 60°) in a hovering configuration, recover, hold position |
//! | [`Scenario::YawSpinUp`] | stress | two arms folded, spin up to a fast yaw rate, hold it, stop |
//! | [`Scenario::PayloadDrop`] | stress | the payload falls out of folded arms 2 and 4 unannounced |
//! | [`Scenario::ClimbAndStop`] | stress | an aggressive minimum-jerk climb and stop |
//!
//! The paper's four are the deterministic reproduction runs; the stress manoeuvres load roll,
//! pitch and collective thrust (not only `τ_z`) and are what the campaigns
//! ([`crate::comparison::campaign`]) fly. Every scenario is also data: [`Scenario`] reads
//! from and writes to TOML/JSON with a `kind` tag (see [`ScenarioFile`]).
//!
//! Frames: positions and velocities in `E` (`z_E` up), m and m/s; yaw is the heading of
//! `x_B` about `z_E`, rad.

use nalgebra::{UnitQuaternion, Vector3};
use serde::{Deserialize, Serialize};

use crate::configuration::Configuration;
use crate::control::PositionSetpoint;

/// One experiment. In a file (TOML or JSON) it is a table with its `kind` and exactly the
/// parameters of that kind: a key the kind does not have is an error, also for the kinds
/// without parameters (`tunnel`, `vertical_gap`, `payload`, `payload_drop`).
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum Scenario {
    /// `eq:figEight`: `x = 0.75 sin ωt`, `y = 1.5 sin(ωt/2)`, `z = 1.5`, `ψ = atan2(ẏ, ẋ)`,
    /// flown for `cycles` periods `4π/ω` in the unfolded configuration.
    FigureEight {
        /// `ω`, rad/s.
        omega: f64,
        /// Number of cycles of the eight.
        cycles: u32,
    },
    /// `sec:tunnel`: hover at 1 m, fold arms 2 and 4 at [`TUNNEL_FOLD_AT`], fly 2 m along
    /// `x_E` (minimum-jerk, 3 s), hover, unfold at [`TUNNEL_UNFOLD_AT`], hover.
    Tunnel,
    /// `sec:vertGap`: hover at [`GAP_START_HEIGHT`], accelerate upward at [`GAP_CLIMB_ACCELERATION`] from
    /// [`GAP_CLIMB_AT`], fold all four arms at [`GAP_FOLD_AT`] (constant reverse thrust),
    /// hold the four-arms attitude controller for [`GAP_FOLDED_HOLD`] after the arms have
    /// folded, unfold (constant forward thrust), then stop at the point where the arms are
    /// unfolded again.
    VerticalGap,
    /// Grasping (`sec:experiments`): holding the payload between the folded arms 2 and 4,
    /// hover, carry it 1.1 m diagonally and 0.5 m up (minimum-jerk, 3 s), hover, bring it
    /// back.
    Payload,
    /// Stress: hovering in `configuration` at 1 m, the vehicle starts tilted by `tilt_deg`
    /// about the horizontal axis at `axis_deg` from `x_E` (at rest), recovers and holds its
    /// position to `duration_s` (default [`RECOVERY_DURATION`]). Large tilts saturate roll
    /// and pitch; with no tilt it is a plain hover.
    AttitudeRecovery {
        /// A hovering configuration (not four arms folded).
        #[serde(with = "configuration_name")]
        configuration: Configuration,
        /// Initial tilt, deg, in `[0, 120]`.
        tilt_deg: f64,
        /// Direction of the tilt axis in the horizontal plane, deg from `x_E`.
        #[serde(default = "default_axis_deg")]
        axis_deg: f64,
        /// Length of the run, s, in `[0.5, 600]`.
        #[serde(default = "default_recovery_duration")]
        duration_s: f64,
    },
    /// Stress: arms 2 and 4 folded, hovering at 1 m; from [`SPIN_START`] the yaw rate ramps
    /// (minimum-jerk, [`SPIN_RAMP`]) to `yaw_rate`, holds it [`SPIN_HOLD`], ramps back to
    /// zero, and the vehicle hovers to the end ([`SPIN_DURATION`]).
    YawSpinUp {
        /// Peak yaw rate, rad/s, in `(0, 30]`.
        yaw_rate: f64,
    },
    /// Stress: hovering at 1.5 m holding the payload between the folded arms 2 and 4; at
    /// [`PAYLOAD_DROP_AT`] it falls away without the controller being told (its model keeps
    /// the payload: the worst case of a drop).
    PayloadDrop,
    /// Stress: unfolded, hovering at 1 m; at 1 s a minimum-jerk climb of `height` m over
    /// `duration` s, then hold for 3 s (a negative height descends).
    ClimbAndStop {
        /// Height change, m, in `[-10, 10]`, not zero.
        height: f64,
        /// Time of the climb, s, in `[0.2, 60]`.
        duration: f64,
    },
}

fn default_axis_deg() -> f64 {
    30.0
}

fn default_recovery_duration() -> f64 {
    RECOVERY_DURATION
}

/// Serde of a [`Configuration`] by its [`Configuration::name`].
mod configuration_name {
    use crate::configuration::Configuration;
    use serde::{Deserialize, Deserializer, Serializer};

    pub fn serialize<S: Serializer>(c: &Configuration, s: S) -> Result<S::Ok, S::Error> {
        s.serialize_str(c.name())
    }

    pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<Configuration, D::Error> {
        let name = String::deserialize(d)?;
        Configuration::from_name(&name).ok_or_else(|| {
            serde::de::Error::custom(format!(
                "unknown configuration `{name}` (expected unfolded, two_arms_folded_24, two_arms_folded_13 or two_arms_folded_24_payload)"
            ))
        })
    }
}

/// The file form of a [`Scenario`], read before it becomes one: the same kinds and fields,
/// the kinds without parameters as empty tables. serde ignores stray keys beside the tag of
/// an internally tagged unit variant even with `deny_unknown_fields` (`payload_drop` with a
/// `mass_kg` read as a plain payload drop); as a struct variant every kind refuses them.
#[derive(Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
enum ScenarioTable {
    FigureEight {
        omega: f64,
        cycles: u32,
    },
    Tunnel {},
    VerticalGap {},
    Payload {},
    AttitudeRecovery {
        #[serde(with = "configuration_name")]
        configuration: Configuration,
        tilt_deg: f64,
        #[serde(default = "default_axis_deg")]
        axis_deg: f64,
        #[serde(default = "default_recovery_duration")]
        duration_s: f64,
    },
    YawSpinUp {
        yaw_rate: f64,
    },
    PayloadDrop {},
    ClimbAndStop {
        height: f64,
        duration: f64,
    },
}

impl From<ScenarioTable> for Scenario {
    fn from(t: ScenarioTable) -> Self {
        match t {
            ScenarioTable::FigureEight { omega, cycles } => Scenario::FigureEight { omega, cycles },
            ScenarioTable::Tunnel {} => Scenario::Tunnel,
            ScenarioTable::VerticalGap {} => Scenario::VerticalGap,
            ScenarioTable::Payload {} => Scenario::Payload,
            ScenarioTable::AttitudeRecovery {
                configuration,
                tilt_deg,
                axis_deg,
                duration_s,
            } => Scenario::AttitudeRecovery {
                configuration,
                tilt_deg,
                axis_deg,
                duration_s,
            },
            ScenarioTable::YawSpinUp { yaw_rate } => Scenario::YawSpinUp { yaw_rate },
            ScenarioTable::PayloadDrop {} => Scenario::PayloadDrop,
            ScenarioTable::ClimbAndStop { height, duration } => {
                Scenario::ClimbAndStop { height, duration }
            }
        }
    }
}

impl<'de> Deserialize<'de> for Scenario {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        ScenarioTable::deserialize(d).map(Scenario::from)
    }
}

/// A scenario file: `[[scenario]]` tables, each with its `kind` and parameters, e.g.
///
/// ```toml
/// [[scenario]]
/// kind = "attitude_recovery"
/// configuration = "two_arms_folded_24"
/// tilt_deg = 60
///
/// [[scenario]]
/// kind = "figure_eight"
/// omega = 2.75
/// cycles = 2
/// ```
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ScenarioFile {
    /// The scenarios, in order.
    pub scenario: Vec<Scenario>,
}

impl ScenarioFile {
    /// Parses and validates a scenario file's text; the error names the scenario (1-based),
    /// the field and the value.
    ///
    /// An entry point for fuzzing: any text gives `Ok` or an `Err`, never a panic.
    pub fn parse(text: &str) -> Result<Self, String> {
        let file: ScenarioFile = toml::from_str(text).map_err(|e| e.to_string())?;
        file.validate()?;
        Ok(file)
    }

    /// Validates every scenario ([`Scenario::validate`]).
    pub fn validate(&self) -> Result<(), String> {
        if self.scenario.is_empty() {
            return Err("no [[scenario]]: at least one is needed".into());
        }
        for (k, s) in self.scenario.iter().enumerate() {
            s.validate().map_err(|(field, value)| {
                if field.ends_with(".configuration") {
                    format!(
                        "scenario {}: {field} = {}: not a hovering configuration (expected unfolded, two_arms_folded_24, two_arms_folded_13 or two_arms_folded_24_payload)",
                        k + 1,
                        s.start_configuration().name()
                    )
                } else {
                    format!("scenario {} ({}): {field} = {value} is out of range", k + 1, s.name())
                }
            })?;
        }
        unique_names(&self.scenario)
    }
}

/// Attitude recovery: length of the run, s.
pub const RECOVERY_DURATION: f64 = 4.0;
/// Yaw spin-up: start of the ramp, s.
pub const SPIN_START: f64 = 1.0;
/// Yaw spin-up: duration of each ramp, s.
pub const SPIN_RAMP: f64 = 0.5;
/// Yaw spin-up: time at the peak rate, s.
pub const SPIN_HOLD: f64 = 2.0;
/// Yaw spin-up: length of the run, s.
pub const SPIN_DURATION: f64 = 6.0;
/// Payload drop: when the payload falls away, s.
pub const PAYLOAD_DROP_AT: f64 = 2.0;
/// Payload drop: length of the run, s.
pub const PAYLOAD_DROP_DURATION: f64 = 5.0;
/// Climb and stop: start of the climb, s.
pub const CLIMB_AT: f64 = 1.0;
/// Climb and stop: hold after the climb, s.
pub const CLIMB_HOLD: f64 = 3.0;

/// `∫₀^τ s(σ) dσ` of the minimum-jerk blend `s = 10σ³ − 15σ⁴ + 6σ⁵`: `2.5τ⁴ − 3τ⁵ + τ⁶`.
fn min_jerk_integral(tau: f64) -> f64 {
    let t = tau.clamp(0.0, 1.0);
    t * t * t * t * (2.5 - 3.0 * t + t * t)
}

/// Tunnel: time of the fold to two arms, s.
pub const TUNNEL_FOLD_AT: f64 = 2.0;
/// Tunnel: time of the unfold, s.
pub const TUNNEL_UNFOLD_AT: f64 = 9.0;
/// Gap: hover height before the climb, m (the fall and the stop take about 3.5 m).
pub const GAP_START_HEIGHT: f64 = 4.0;
/// Gap: start of the climb, s.
pub const GAP_CLIMB_AT: f64 = 2.0;
/// Gap: commanded upward acceleration of the climb, m/s².
pub const GAP_CLIMB_ACCELERATION: f64 = 4.0;
/// Gap: start of the fold to four arms, s.
pub const GAP_FOLD_AT: f64 = 2.6;
/// Gap: how long the folded vehicle flies ballistically before unfolding, s.
pub const GAP_FOLDED_HOLD: f64 = 0.3;
/// Gap: how long the run continues after the arms have unfolded, s.
pub const GAP_RECOVERY: f64 = 3.0;

/// A configuration change a scenario commands.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Action {
    /// Switch from unfolded to two arms folded (the given pair) at once.
    FoldTwoArms(Configuration),
    /// Switch from two arms folded back to unfolded at once.
    UnfoldTwoArms,
    /// Fold all four arms under constant reverse thrust; once they are folded hold the
    /// four-arms attitude controller for `hold` s, then unfold under constant forward thrust
    /// and stop (hold position) where the arms are unfolded again.
    FoldFourArmsAndBack {
        /// Time with four arms folded, s.
        hold: f64,
    },
}

/// Minimum-jerk blend `s(τ) = 10τ³ − 15τ⁴ + 6τ⁵` of `τ = (t − t0)/T` and its first two
/// derivatives with respect to `t`.
fn min_jerk(t: f64, t0: f64, duration: f64) -> (f64, f64, f64) {
    let tau = ((t - t0) / duration).clamp(0.0, 1.0);
    if !(t > t0 && t < t0 + duration) {
        return (if t >= t0 + duration { 1.0 } else { 0.0 }, 0.0, 0.0);
    }
    let s = tau * tau * tau * (10.0 - 15.0 * tau + 6.0 * tau * tau);
    let ds = 30.0 * tau * tau * (1.0 - tau) * (1.0 - tau) / duration;
    let dds = 60.0 * tau * (1.0 - tau) * (1.0 - 2.0 * tau) / (duration * duration);
    (s, ds, dds)
}

/// A straight minimum-jerk move from `a` to `b` over `[t0, t0 + duration]`.
fn move_between(
    t: f64,
    a: Vector3<f64>,
    b: Vector3<f64>,
    t0: f64,
    duration: f64,
) -> (Vector3<f64>, Vector3<f64>, Vector3<f64>) {
    let (s, ds, dds) = min_jerk(t, t0, duration);
    let d = b - a;
    (a + d * s, d * ds, d * dds)
}

fn setpoint(p: (Vector3<f64>, Vector3<f64>, Vector3<f64>), yaw: f64) -> PositionSetpoint<f64> {
    PositionSetpoint {
        position_e: p.0,
        velocity_e: p.1,
        acceleration_e: p.2,
        yaw,
        yaw_rate: 0.0,
        yaw_acceleration: 0.0,
    }
}

impl Scenario {
    /// The paper's two figure eights (`ω` = 2.25 and 2.75 rad/s), ten cycles each.
    pub const PAPER_FIGURE_EIGHTS: [Scenario; 2] = [
        Scenario::FigureEight {
            omega: 2.25,
            cycles: 10,
        },
        Scenario::FigureEight {
            omega: 2.75,
            cycles: 10,
        },
    ];

    /// The figure-eight sweep: `ω` from 2.0 to 4.5 rad/s in steps of 0.25, ten cycles each
    /// (the harness reports where tracking fails).
    pub fn sweep() -> Vec<Scenario> {
        (0..=10)
            .map(|k| Scenario::FigureEight {
                omega: 2.0 + 0.25 * k as f64,
                cycles: 10,
            })
            .collect()
    }

    /// Every scenario of the default comparison: the sweep (which contains the paper's two
    /// eights), the tunnel, the gap and the payload.
    pub fn default_set() -> Vec<Scenario> {
        let mut all = Self::sweep();
        for s in Self::PAPER_FIGURE_EIGHTS {
            if !all.contains(&s) {
                all.push(s);
            }
        }
        all.extend([Scenario::Tunnel, Scenario::VerticalGap, Scenario::Payload]);
        all
    }

    /// The stress manoeuvres of a campaign: 60° attitude recovery in each hovering
    /// configuration (unfolded, arms 2 and 4 folded, arms 1 and 3 folded, holding the
    /// payload), a 6 rad/s yaw spin-up with two arms folded, the payload drop, a 2 m climb in
    /// 1 s and stop, and two cycles of the figure eight at `ω` = 2.75 (the campaign adds the
    /// gusts).
    pub fn stress_set() -> Vec<Scenario> {
        let mut v: Vec<Scenario> = [
            Configuration::Unfolded,
            Configuration::TwoArmsFolded24,
            Configuration::TwoArmsFolded13,
            Configuration::TwoArmsFolded24Payload,
        ]
        .into_iter()
        .map(|configuration| Scenario::AttitudeRecovery {
            configuration,
            tilt_deg: 60.0,
            axis_deg: default_axis_deg(),
            duration_s: RECOVERY_DURATION,
        })
        .collect();
        v.extend([
            Scenario::YawSpinUp { yaw_rate: 6.0 },
            Scenario::PayloadDrop,
            Scenario::ClimbAndStop {
                height: 2.0,
                duration: 1.0,
            },
            Scenario::FigureEight {
                omega: 2.75,
                cycles: 2,
            },
        ]);
        v
    }

    /// Parses one `--scenario` value: `figure-eight` (the paper's two), `figure-eight:Ω`
    /// (one `ω`, rad/s), `sweep`, `tunnel`, `gap`, `payload`, `all`.
    pub fn parse(text: &str) -> Result<Vec<Scenario>, String> {
        let text = text.trim();
        if let Some(w) = text.strip_prefix("figure-eight:") {
            let omega: f64 = w
                .parse()
                .map_err(|_| format!("figure-eight:{w}: ω must be a number (rad/s)"))?;
            let s = Scenario::FigureEight { omega, cycles: 10 };
            return match s.validate() {
                Ok(()) => Ok(vec![s]),
                Err(("duration_s", d)) => Err(format!(
                    "figure-eight:{w}: ten cycles would take {d:.0} s (at most 3600)"
                )),
                Err(_) => Err(format!("figure-eight:{w}: ω must be in (0, 20] rad/s")),
            };
        }
        match text {
            "figure-eight" => Ok(Self::PAPER_FIGURE_EIGHTS.to_vec()),
            "sweep" => Ok(Self::sweep()),
            "tunnel" => Ok(vec![Scenario::Tunnel]),
            "gap" => Ok(vec![Scenario::VerticalGap]),
            "payload" => Ok(vec![Scenario::Payload]),
            "all" => Ok(Self::default_set()),
            "stress" => Ok(Self::stress_set()),
            other => Err(format!(
                "unknown scenario `{other}` (expected figure-eight, figure-eight:Ω, sweep, tunnel, gap, payload, stress or all)"
            )),
        }
    }

    /// Checks a scenario built by hand: a figure eight needs `0 < ω ≤ 20` rad/s and at least
    /// one cycle; the stress manoeuvres' parameters their stated ranges (an attitude recovery
    /// a hovering configuration); no run may be longer than an hour. `Err((field, value))`.
    pub fn validate(&self) -> Result<(), (&'static str, f64)> {
        let within = |field, v: f64, lo: f64, hi: f64| {
            if v >= lo && v <= hi {
                Ok(())
            } else {
                Err((field, v))
            }
        };
        match *self {
            Scenario::FigureEight { omega, cycles } => {
                if !(omega > 0.0 && omega <= 20.0) {
                    return Err(("figure_eight.omega", omega));
                }
                if cycles == 0 {
                    return Err(("figure_eight.cycles", 0.0));
                }
            }
            Scenario::AttitudeRecovery {
                configuration,
                tilt_deg,
                axis_deg,
                duration_s,
            } => {
                if !configuration.requires_invertible_mixer() {
                    // The value: the configuration's index in `Configuration::ALL`.
                    return Err((
                        "attitude_recovery.configuration",
                        configuration.index() as f64,
                    ));
                }
                within("attitude_recovery.tilt_deg", tilt_deg, 0.0, 120.0)?;
                within("attitude_recovery.axis_deg", axis_deg, -360.0, 360.0)?;
                within("attitude_recovery.duration_s", duration_s, 0.5, 600.0)?;
            }
            Scenario::YawSpinUp { yaw_rate } => {
                if !(yaw_rate > 0.0 && yaw_rate <= 30.0) {
                    return Err(("yaw_spin_up.yaw_rate", yaw_rate));
                }
            }
            Scenario::ClimbAndStop { height, duration } => {
                if height == 0.0 {
                    return Err(("climb_and_stop.height", height));
                }
                within("climb_and_stop.height", height, -10.0, 10.0)?;
                within("climb_and_stop.duration", duration, 0.2, 60.0)?;
            }
            Scenario::Tunnel | Scenario::VerticalGap | Scenario::Payload => {}
            Scenario::PayloadDrop => {}
        }
        let d = self.duration();
        if !(d > 0.0 && d <= 3600.0) {
            return Err(("duration_s", d));
        }
        Ok(())
    }

    /// File-name-safe name, e.g. `figure_eight_w2.75`, `tunnel`. Every number is written
    /// rounded (`ω` to two decimals, a yaw rate, height or climb time to one, angles and the
    /// recovery's length to none) when the rounded text is the value, else exactly (its
    /// shortest round-trip decimal: `figure_eight_w2.751`), so that two scenarios that differ
    /// in a parameter the name shows never share a name. The figure eight's number of cycles
    /// is not in the name: [`unique_names`] refuses two eights that differ only in it.
    pub fn name(&self) -> String {
        match self {
            Scenario::FigureEight { omega, .. } => format!("figure_eight_w{}", number(*omega, 2)),
            Scenario::Tunnel => "tunnel".into(),
            Scenario::VerticalGap => "vertical_gap".into(),
            Scenario::Payload => "payload".into(),
            Scenario::AttitudeRecovery {
                configuration,
                tilt_deg,
                axis_deg,
                duration_s,
            } => {
                let mut axis = if *axis_deg == default_axis_deg() {
                    String::new()
                } else {
                    format!("_a{}", number(*axis_deg, 0))
                };
                if *duration_s != RECOVERY_DURATION {
                    axis.push_str(&format!("_d{}", number(*duration_s, 0)));
                }
                format!(
                    "attitude_recovery_{}_t{}{axis}",
                    configuration.name(),
                    number(*tilt_deg, 0)
                )
            }
            Scenario::YawSpinUp { yaw_rate } => format!("yaw_spin_up_r{}", number(*yaw_rate, 1)),
            Scenario::PayloadDrop => "payload_drop".into(),
            Scenario::ClimbAndStop { height, duration } => {
                format!(
                    "climb_and_stop_h{}_d{}",
                    number(*height, 1),
                    number(*duration, 1)
                )
            }
        }
    }

    /// The attitude the vehicle starts in, `R^{EB}`: level at the reference's yaw, or the
    /// attitude recovery's tilt.
    pub fn initial_attitude(&self) -> UnitQuaternion<f64> {
        let yaw = UnitQuaternion::from_axis_angle(&Vector3::z_axis(), self.reference(0.0).yaw);
        match *self {
            Scenario::AttitudeRecovery {
                tilt_deg, axis_deg, ..
            } => {
                let a = axis_deg.to_radians();
                let axis = nalgebra::Unit::new_normalize(Vector3::new(a.cos(), a.sin(), 0.0));
                UnitQuaternion::from_axis_angle(&axis, tilt_deg.to_radians()) * yaw
            }
            _ => yaw,
        }
    }

    /// When the payload falls away, s (the payload drop only).
    pub fn payload_drop_time(&self) -> Option<f64> {
        matches!(self, Scenario::PayloadDrop).then_some(PAYLOAD_DROP_AT)
    }

    /// `ω` of a figure eight.
    pub fn omega(&self) -> Option<f64> {
        match self {
            Scenario::FigureEight { omega, .. } => Some(*omega),
            _ => None,
        }
    }

    /// The configuration the vehicle starts (and, for the figure eight, stays) in.
    pub fn start_configuration(&self) -> Configuration {
        match self {
            Scenario::Payload | Scenario::PayloadDrop => Configuration::TwoArmsFolded24Payload,
            Scenario::AttitudeRecovery { configuration, .. } => *configuration,
            Scenario::YawSpinUp { .. } => Configuration::TwoArmsFolded24,
            _ => Configuration::Unfolded,
        }
    }

    /// Whether the scenario needs folding arms: it changes configuration or flies folded (a
    /// conventional quadcopter cannot fly it).
    pub fn changes_shape(&self) -> bool {
        !self.actions().is_empty() || self.start_configuration() != Configuration::Unfolded
    }

    /// Length of the run, s (the gap's is the longest it may take; the harness ends it
    /// [`GAP_RECOVERY`] after the arms unfold).
    pub fn duration(&self) -> f64 {
        match self {
            Scenario::FigureEight { omega, cycles } => {
                *cycles as f64 * 4.0 * core::f64::consts::PI / omega
            }
            Scenario::Tunnel => 12.0,
            Scenario::VerticalGap => GAP_FOLD_AT + 3.0 + GAP_RECOVERY,
            Scenario::Payload => 12.0,
            Scenario::AttitudeRecovery { duration_s, .. } => *duration_s,
            Scenario::YawSpinUp { .. } => SPIN_DURATION,
            Scenario::PayloadDrop => PAYLOAD_DROP_DURATION,
            Scenario::ClimbAndStop { duration, .. } => CLIMB_AT + duration + CLIMB_HOLD,
        }
    }

    /// One period of the trajectory, s (the figure eight's `4π/ω`; the whole run otherwise).
    pub fn period(&self) -> f64 {
        match self {
            Scenario::FigureEight { omega, .. } => 4.0 * core::f64::consts::PI / omega,
            _ => self.duration(),
        }
    }

    /// The configuration changes, with the times they are commanded at, s.
    pub fn actions(&self) -> Vec<(f64, Action)> {
        match self {
            Scenario::Tunnel => vec![
                (
                    TUNNEL_FOLD_AT,
                    Action::FoldTwoArms(Configuration::TwoArmsFolded24),
                ),
                (TUNNEL_UNFOLD_AT, Action::UnfoldTwoArms),
            ],
            Scenario::VerticalGap => vec![(
                GAP_FOLD_AT,
                Action::FoldFourArmsAndBack {
                    hold: GAP_FOLDED_HOLD,
                },
            )],
            _ => Vec::new(),
        }
    }

    /// Rate of the reference yaw `ψ̇` and its acceleration `ψ̈` at `t` (rad/s, rad/s²), by
    /// central differences of the (wrapped) yaw with a 0.1 ms step.
    pub fn yaw_rate_and_acceleration(&self, t: f64) -> (f64, f64) {
        let h = 1e-4;
        let wrap = crate::control::wrap_angle::<f64>;
        let (y0, y1, y2) = (
            self.reference(t - h).yaw,
            self.reference(t).yaw,
            self.reference(t + h).yaw,
        );
        let rate = wrap(y2 - y0) / (2.0 * h);
        let acc = (wrap(y2 - y1) - wrap(y1 - y0)) / (h * h);
        (rate, acc)
    }

    /// The reference at time `t` (s): position, velocity and feed-forward acceleration of the
    /// vehicle's centre of mass, frame `E`, and the yaw (its rate and acceleration are left
    /// at zero here: [`Scenario::yaw_rate_and_acceleration`] gives them).
    pub fn reference(&self, t: f64) -> PositionSetpoint<f64> {
        match self {
            Scenario::FigureEight { omega, .. } => {
                let w = *omega;
                let (sx, cx) = (w * t).sin_cos();
                let (sy, cy) = (0.5 * w * t).sin_cos();
                let p = Vector3::new(0.75 * sx, 1.5 * sy, 1.5);
                let v = Vector3::new(0.75 * w * cx, 0.75 * w * cy, 0.0);
                let a = Vector3::new(-0.75 * w * w * sx, -0.375 * w * w * sy, 0.0);
                setpoint((p, v, a), v.y.atan2(v.x))
            }
            Scenario::Tunnel => {
                let a = Vector3::new(0.0, 0.0, 1.0);
                let b = Vector3::new(2.0, 0.0, 1.0);
                setpoint(move_between(t, a, b, 4.0, 3.0), 0.0)
            }
            Scenario::VerticalGap => {
                let z0 = GAP_START_HEIGHT;
                if t <= GAP_CLIMB_AT {
                    setpoint(
                        (
                            Vector3::new(0.0, 0.0, z0),
                            Vector3::zeros(),
                            Vector3::zeros(),
                        ),
                        0.0,
                    )
                } else {
                    let dt = t - GAP_CLIMB_AT;
                    let acc = GAP_CLIMB_ACCELERATION;
                    setpoint(
                        (
                            Vector3::new(0.0, 0.0, z0 + 0.5 * acc * dt * dt),
                            Vector3::new(0.0, 0.0, acc * dt),
                            Vector3::new(0.0, 0.0, acc),
                        ),
                        0.0,
                    )
                }
            }
            Scenario::Payload => {
                let a = Vector3::new(0.0, 0.0, 1.0);
                let b = Vector3::new(0.8, 0.75, 1.5);
                let p = if t < 7.0 {
                    move_between(t, a, b, 2.0, 3.0)
                } else {
                    move_between(t, b, a, 7.0, 3.0)
                };
                setpoint(p, 0.0)
            }
            Scenario::AttitudeRecovery { .. } | Scenario::YawSpinUp { .. } => {
                let yaw = match *self {
                    Scenario::YawSpinUp { yaw_rate } => spin_yaw(t, yaw_rate),
                    _ => 0.0,
                };
                let p = Vector3::new(0.0, 0.0, 1.0);
                setpoint((p, Vector3::zeros(), Vector3::zeros()), yaw)
            }
            Scenario::PayloadDrop => {
                let p = Vector3::new(0.0, 0.0, 1.5);
                setpoint((p, Vector3::zeros(), Vector3::zeros()), 0.0)
            }
            Scenario::ClimbAndStop { height, duration } => {
                let a = Vector3::new(0.0, 0.0, 1.0);
                let b = Vector3::new(0.0, 0.0, 1.0 + height);
                setpoint(move_between(t, a, b, CLIMB_AT, *duration), 0.0)
            }
        }
    }
}

/// `x` with `decimals` decimals when that text reads back as `x`, else its shortest
/// round-trip decimal (exact).
fn number(x: f64, decimals: usize) -> String {
    let rounded = format!("{x:.decimals$}");
    if rounded.parse::<f64>() == Ok(x) {
        rounded
    } else {
        format!("{x}")
    }
}

/// Refuses two different scenarios with the same [`Scenario::name`] (their report files and
/// their rows in a campaign's per-scenario statistics would be one); the error names both
/// (1-based positions in `scenarios`) and the name. The same scenario listed twice is one
/// scenario and passes.
pub fn unique_names(scenarios: &[Scenario]) -> Result<(), String> {
    let mut seen: Vec<(String, usize, &Scenario)> = Vec::with_capacity(scenarios.len());
    for (k, s) in scenarios.iter().enumerate() {
        let name = s.name();
        if let Some((_, first, other)) = seen.iter().find(|(n, _, _)| *n == name) {
            if *other != s {
                return Err(format!(
                    "scenarios {} and {} are different but both are named `{name}` (their reports would be one): change a parameter the name shows (a figure eight's cycles are not in its name)",
                    first + 1,
                    k + 1
                ));
            }
            continue;
        }
        seen.push((name, k, s));
    }
    Ok(())
}

/// The spin-up's yaw at `t` (wrapped), rad: the integral of the rate profile `r s(τ)` up,
/// `r` held, `r (1 − s(τ))` down.
fn spin_yaw(t: f64, rate: f64) -> f64 {
    let up = ((t - SPIN_START) / SPIN_RAMP).clamp(0.0, 1.0);
    let hold_from = SPIN_START + SPIN_RAMP;
    let held = (t - hold_from).clamp(0.0, SPIN_HOLD);
    let down_from = hold_from + SPIN_HOLD;
    let down = ((t - down_from) / SPIN_RAMP).clamp(0.0, 1.0);
    let angle = rate
        * (SPIN_RAMP * min_jerk_integral(up) + held + SPIN_RAMP * (down - min_jerk_integral(down)));
    crate::control::wrap_angle(angle)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_figure_eight_is_eq_fig_eight_and_its_derivatives_are_consistent() {
        let s = Scenario::FigureEight {
            omega: 2.75,
            cycles: 10,
        };
        let t = 0.37;
        let r = s.reference(t);
        assert!((r.position_e.x - 0.75 * (2.75f64 * t).sin()).abs() < 1e-15);
        assert!((r.position_e.y - 1.5 * (1.375f64 * t).sin()).abs() < 1e-15);
        assert_eq!(r.position_e.z, 1.5);
        let h = 1e-6;
        let d = (s.reference(t + h).position_e - s.reference(t - h).position_e) / (2.0 * h);
        assert!((d - r.velocity_e).norm() < 1e-8);
        let dd = (s.reference(t + h).velocity_e - s.reference(t - h).velocity_e) / (2.0 * h);
        assert!((dd - r.acceleration_e).norm() < 1e-6);
        assert!((r.yaw - r.velocity_e.y.atan2(r.velocity_e.x)).abs() < 1e-15);
        assert!((s.duration() - 10.0 * 4.0 * core::f64::consts::PI / 2.75).abs() < 1e-12);
        // ψ̇ = (ẋ ÿ − ẏ ẍ) / (ẋ² + ẏ²).
        let (v, a) = (r.velocity_e, r.acceleration_e);
        let rate = (v.x * a.y - v.y * a.x) / (v.x * v.x + v.y * v.y);
        let (num_rate, _) = s.yaw_rate_and_acceleration(t);
        assert!((num_rate - rate).abs() < 1e-6, "{num_rate} vs {rate}");
    }

    #[test]
    fn minimum_jerk_moves_start_and_end_at_rest() {
        for t0 in [0.0, 4.0] {
            let (s0, v0, a0) = min_jerk(t0, t0, 3.0);
            let (s1, v1, a1) = min_jerk(t0 + 3.0, t0, 3.0);
            assert_eq!((s0, v0, a0), (0.0, 0.0, 0.0));
            assert_eq!((s1, v1, a1), (1.0, 0.0, 0.0));
            let (sm, vm, _) = min_jerk(t0 + 1.5, t0, 3.0);
            assert!((sm - 0.5).abs() < 1e-15 && (vm - 1.875 / 3.0).abs() < 1e-12);
        }
        let r = Scenario::Tunnel.reference(7.5);
        assert!((r.position_e - Vector3::new(2.0, 0.0, 1.0)).norm() < 1e-15);
    }

    #[test]
    fn scenario_names_parse_and_bad_ones_say_what_was_wrong() {
        assert_eq!(Scenario::parse("figure-eight").unwrap().len(), 2);
        assert_eq!(
            Scenario::parse("figure-eight:3.5").unwrap(),
            vec![Scenario::FigureEight {
                omega: 3.5,
                cycles: 10
            }]
        );
        assert_eq!(Scenario::parse("gap").unwrap(), vec![Scenario::VerticalGap]);
        assert!(Scenario::parse("figure-eight:fast")
            .unwrap_err()
            .contains("number"));
        assert!(Scenario::parse("figure-eight:-1")
            .unwrap_err()
            .contains("(0, 20]"));
        assert!(Scenario::parse("loop")
            .unwrap_err()
            .contains("unknown scenario `loop`"));
        let all = Scenario::default_set();
        assert_eq!(
            all.len(),
            11 + 3,
            "the sweep contains the paper's 2.25 and 2.75"
        );
    }
}
