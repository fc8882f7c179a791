//! Monte Carlo campaigns: `N` draws of flight conditions and scenarios, each flown by every
//! allocator of the campaign on the same draw (the same plant, the same noise sequences:
//! common random numbers), reported as distributions per allocator and as paired differences
//! between allocators with a significance test ([`statistics`]).
//!
//! **Draws.** Draw `i` flies scenario `i mod S` of the campaign's list; its conditions are
//! the campaign's nominal [`FlightConditions`] with the [`Uncertainty`] spreads drawn from a
//! random stream that depends only on `(seed, i)` ([`Campaign::draw`]), so any subset of the
//! draws can be flown anywhere and gives the same records: a shard
//! ([`Shard`], draws `i ≡ K − 1 mod N`) is that subset, and [`merge`] of all shards' outputs
//! is the unsharded output, byte for byte ([`CampaignOutput`] holds no wall time; the
//! allocation times go to a separate [`TimingRecord`] list).
//!
//! **Provenance.** Every output carries its [`Fingerprint`] (the vehicle, gains, run settings
//! and crate version it was flown with, as values) and every draw's record a digest; [`merge`]
//! refuses shards that differ in any recorded field (naming it), checks the counts before it
//! allocates anything, recomputes every draw from `(seed, index)` and checks every record's
//! allocators, metrics and digest; [`fly_again`] flies draws again to verify their metrics.
//!
//! **Metrics** ([`METRICS`], every one smaller-is-better) are the run summary's tracking,
//! hinge and bound-activity figures and the settling time; the indicators `lost_tracking`
//! and `unintended_hinge_motion` (0 or 1 per run) give the shares of runs that lost tracking
//! and that moved an arm off its stop.

pub mod fingerprint;
pub mod report;
pub mod statistics;

use std::collections::BTreeMap;

use serde::{Deserialize, Serialize};

use super::conditions::{splitmix64, FlightConditions, Rng};
use super::{run_in, ComparisonError, ComparisonVehicle, Flyer, RunResult, RunSettings, RunSpec};
use crate::folding_bounds::FoldingBoundSettings;
use crate::scenario::Scenario;
pub use fingerprint::Fingerprint;
use statistics::{signed_rank, summarise, Summary};

/// The spread of one uncertain parameter around its nominal value.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Spread {
    /// No spread: the nominal value.
    #[default]
    Fixed,
    /// Normal with this deviation, truncated at ±3 deviations.
    Normal(f64),
    /// Uniform on `±` this half-width.
    Uniform(f64),
}

impl Spread {
    /// A draw of the offset from the nominal value.
    pub fn draw(&self, rng: &mut Rng) -> f64 {
        match *self {
            Spread::Fixed => 0.0,
            Spread::Normal(s) => (rng.normal() * s).clamp(-3.0 * s, 3.0 * s),
            Spread::Uniform(w) => w * (2.0 * rng.uniform() - 1.0),
        }
    }

    fn width(&self) -> f64 {
        match *self {
            Spread::Fixed => 0.0,
            Spread::Normal(s) => 3.0 * s,
            Spread::Uniform(w) => w,
        }
    }
}

/// What varies from draw to draw, as offsets from the nominal [`FlightConditions`].
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Uncertainty {
    /// Relative error of the central body's mass (added to the nominal model error).
    pub body_mass: Spread,
    /// Relative error of the unfolded inertia.
    pub inertia: Spread,
    /// Relative error of `κ±`.
    pub kappa: Spread,
    /// Error of the arm angle, deg.
    pub arm_angle_deg: Spread,
    /// Relative error of each motor's thrust gain (drawn per motor).
    pub thrust_gain: Spread,
    /// Mean wind speed, m/s (its magnitude, along a uniformly drawn horizontal direction).
    pub mean_wind_speed: Spread,
    /// Peak of a `1 − cos` gust, m/s (its magnitude, along a uniformly drawn horizontal
    /// direction, starting at a uniform time in the first 80 % of the run after 0.5 s,
    /// lasting 0.5 s).
    pub gust_speed: Spread,
    /// Added position latency, s (clamped at zero).
    pub position_latency_s: Spread,
}

impl Default for Uncertainty {
    /// The default campaign's spreads: body mass and thrust gains `N(0, 3 %)`, inertia and
    /// `κ±` `N(0, 10 %)`, arm angle `N(0, 0.5°)` (the [`FlightConditions::paper_lab`]
    /// model errors as deviations), mean wind up to 1 m/s, gusts up to 2 m/s (a draughty
    /// hall), position latency ±5 ms.
    fn default() -> Self {
        Uncertainty {
            body_mass: Spread::Normal(0.03),
            inertia: Spread::Normal(0.10),
            kappa: Spread::Normal(0.10),
            arm_angle_deg: Spread::Normal(0.5),
            thrust_gain: Spread::Normal(0.03),
            mean_wind_speed: Spread::Uniform(1.0),
            gust_speed: Spread::Uniform(2.0),
            position_latency_s: Spread::Uniform(0.005),
        }
    }
}

impl Uncertainty {
    /// No spread at all (every draw differs only in its noise sequences).
    pub const NONE: Uncertainty = Uncertainty {
        body_mass: Spread::Fixed,
        inertia: Spread::Fixed,
        kappa: Spread::Fixed,
        arm_angle_deg: Spread::Fixed,
        thrust_gain: Spread::Fixed,
        mean_wind_speed: Spread::Fixed,
        gust_speed: Spread::Fixed,
        position_latency_s: Spread::Fixed,
    };
}

/// The most draws a campaign may have (its records take about 2 kB each in memory).
pub const MAX_RUNS: usize = 10_000_000;

/// A campaign: what is drawn, what flies, how often. Its TOML file holds these fields (all
/// optional, defaults below) and `[[scenario]]` tables as a [`crate::scenario::ScenarioFile`].
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Campaign {
    /// Name (default `stress`).
    pub name: String,
    /// Number of draws (default 1000).
    pub runs: usize,
    /// Seed of the draws (default 1).
    pub seed: u64,
    /// Allocators, by [`Flyer::parse`] names (default `qp-active-set`, `hierarchical`).
    pub allocators: Vec<String>,
    /// Folding margin `δ`, N m (default 0).
    pub folding_margin_nm: f64,
    /// Folding bounds: `exact` (default) or `paper`.
    pub bounds: String,
    /// The nominal conditions (default: [`FlightConditions::paper_lab`] without its model
    /// error, which the default [`Uncertainty`] draws instead).
    pub conditions: FlightConditions,
    /// What varies per draw (default [`Uncertainty::default`]).
    pub uncertainty: Uncertainty,
    /// The scenarios, flown in turn (default [`Scenario::stress_set`]).
    pub scenario: Vec<Scenario>,
}

impl Default for Campaign {
    fn default() -> Self {
        Campaign {
            name: "stress".into(),
            runs: 1000,
            seed: 1,
            allocators: vec!["qp_active_set".into(), "hierarchical".into()],
            folding_margin_nm: 0.0,
            bounds: "exact".into(),
            conditions: FlightConditions {
                model_error: Default::default(),
                ..FlightConditions::paper_lab()
            },
            uncertainty: Uncertainty::default(),
            scenario: Scenario::stress_set(),
        }
    }
}

/// One draw: the scenario, the conditions, the noise seed, and the drawn values by name.
#[derive(Clone, Debug, PartialEq)]
pub struct Draw {
    /// Index in the campaign.
    pub index: usize,
    /// The scenario.
    pub scenario: Scenario,
    /// The conditions.
    pub conditions: FlightConditions,
    /// Seed of the run's noise processes.
    pub seed: u64,
    /// The drawn values (`body_mass`, `inertia`, `kappa`, `arm_angle_deg`, `thrust_gain_1`
    /// … `_4`, `mean_wind_speed`, `gust_speed`, `gust_at_s`, `position_latency_s`).
    pub parameters: BTreeMap<String, f64>,
}

/// A deterministic share of a campaign: shard `index` of `count` (1-based) flies the draws
/// `i` with `i mod count = index − 1`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct Shard {
    /// 1-based index.
    pub index: usize,
    /// Number of shards.
    pub count: usize,
}

impl Shard {
    /// Parses `K/N` with `1 ≤ K ≤ N`.
    pub fn parse(text: &str) -> Result<Self, String> {
        let bad = || format!("--shard {text}: expected K/N with 1 ≤ K ≤ N (e.g. 3/8)");
        let (k, n) = text.split_once('/').ok_or_else(bad)?;
        let index: usize = k.trim().parse().map_err(|_| bad())?;
        let count: usize = n.trim().parse().map_err(|_| bad())?;
        if index == 0 || index > count {
            return Err(bad());
        }
        Ok(Shard { index, count })
    }

    /// Whether draw `i` belongs to this shard.
    pub fn includes(&self, i: usize) -> bool {
        self.count > 0 && i % self.count == self.index.wrapping_sub(1)
    }

    /// Checks the shard against a campaign of `runs` draws: `1 ≤ K ≤ N ≤ runs` (every shard
    /// holds at least one draw).
    pub fn check(&self, runs: usize) -> Result<(), String> {
        let Shard { index, count } = *self;
        if index == 0 || index > count {
            return Err(format!(
                "shard {index}/{count}: expected K/N with 1 ≤ K ≤ N"
            ));
        }
        if count > runs {
            return Err(format!(
                "shard {index}/{count}: more shards than the campaign's {runs} draws (shard {} would hold none)",
                runs + 1
            ));
        }
        Ok(())
    }

    /// The number of draws of this shard of a campaign of `runs` draws.
    pub fn len(&self, runs: usize) -> usize {
        let first = self.index.saturating_sub(1);
        if self.count == 0 || first >= runs {
            0
        } else {
            (runs - first).div_ceil(self.count)
        }
    }
}

/// A campaign's metrics: name and meaning. Smaller is better for all but the three bound
/// activities ([`DESCRIPTIVE`]), which describe how an allocator works, not how well.
pub const METRICS: [(&str, &str); 12] = [
    ("position_error_mean_m", "mean position error, m"),
    ("position_error_max_m", "largest position error, m"),
    ("yaw_error_mean_deg", "mean yaw error, deg"),
    ("yaw_error_max_deg", "largest yaw error, deg"),
    (
        "settling_time_s",
        "last time the position error exceeded 0.1 m, s",
    ),
    (
        "unintended_hinge_max_deg",
        "largest angle an arm left its stop, deg",
    ),
    (
        "unintended_hinge_duration_s",
        "time an arm was off its stop, s",
    ),
    (
        "thrust_bound_active_fraction",
        "share of steps with a thrust bound active",
    ),
    (
        "folding_bound_active_fraction",
        "share of steps with a folding bound active",
    ),
    (
        "reduced_fraction",
        "share of steps with the request reduced",
    ),
    ("lost_tracking", "1 if tracking was lost (error > 0.5 m)"),
    (
        "unintended_hinge_motion",
        "1 if any arm left its stop outside a change",
    ),
];

/// The metrics that are neither better nor worse when smaller (bound activity).
pub const DESCRIPTIVE: [&str; 3] = [
    "thrust_bound_active_fraction",
    "folding_bound_active_fraction",
    "reduced_fraction",
];

/// One allocator's metrics on one draw.
pub type RunMetrics = BTreeMap<String, f64>;

/// The record of one draw: what was drawn and every allocator's metrics.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct DrawRecord {
    /// Index of the draw.
    pub draw: usize,
    /// Scenario name.
    pub scenario: String,
    /// The drawn values ([`Draw::parameters`]).
    pub parameters: BTreeMap<String, f64>,
    /// Allocator → metric → value.
    pub results: BTreeMap<String, RunMetrics>,
    /// [`fingerprint::digest`] of the record (without this field) and the campaign's
    /// [`Fingerprint::digest`] ([`DrawRecord::expected_digest`]): [`merge`] recomputes it.
    pub digest: String,
}

impl DrawRecord {
    /// The digest of this record's draw, scenario, parameters and results in the campaign
    /// of `fingerprint` (its [`Fingerprint::digest`]).
    pub fn expected_digest(&self, fingerprint: &str) -> String {
        let value = serde_json::json!({
            "fingerprint": fingerprint,
            "draw": self.draw,
            "scenario": self.scenario,
            "parameters": self.parameters,
            "results": self.results,
        });
        fingerprint::digest(&value)
    }
}

/// One allocator's allocation times on one draw (measured: not part of the deterministic
/// output).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct TimingRecord {
    /// Index of the draw.
    pub draw: usize,
    /// Allocator.
    pub allocator: String,
    /// Median allocation time of the run, µs.
    pub allocation_time_median_us: f64,
    /// Its 99th percentile, µs.
    pub allocation_time_p99_us: f64,
    /// Wall time of the run, s.
    pub wall_time_s: f64,
}

/// One allocator's distributions: runs, shares, and every metric's [`Summary`].
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct AllocatorStatistics {
    /// Runs flown.
    pub runs: usize,
    /// Share of runs that lost tracking.
    pub lost_tracking_share: f64,
    /// Share of runs with unintended hinge motion.
    pub unintended_hinge_motion_share: f64,
    /// Metric → summary.
    #[serde(flatten)]
    pub metrics: BTreeMap<String, Summary>,
}

/// The paired difference `a − b` of one metric over the draws both flew.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct PairedDifference {
    /// First allocator.
    pub a: String,
    /// Second allocator.
    pub b: String,
    /// Metric.
    pub metric: String,
    /// `all`, or one scenario's name.
    pub scenario: String,
    /// Pairs.
    pub pairs: usize,
    /// Pairs with a non-zero difference.
    pub nonzero: usize,
    /// Median of `a − b`.
    pub median_difference: f64,
    /// Mean of `a − b`.
    pub mean_difference: f64,
    /// Two-sided p-value of the signed-rank test.
    pub p_value: f64,
    /// `p_value` below the Bonferroni-corrected level of [`Statistics::alpha`].
    pub significant: bool,
    /// The allocator with the smaller values, when significant.
    pub lower: Option<String>,
    /// The better allocator: [`PairedDifference::lower`] unless the metric is
    /// [`DESCRIPTIVE`].
    pub better: Option<String>,
}

/// Everything computed from the records.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Statistics {
    /// Allocator → pooled over every scenario.
    pub allocators: BTreeMap<String, AllocatorStatistics>,
    /// Scenario → allocator → statistics.
    pub by_scenario: BTreeMap<String, BTreeMap<String, AllocatorStatistics>>,
    /// Every pair of allocators, every metric, pooled and per scenario.
    pub paired: Vec<PairedDifference>,
    /// Family-wise level 0.05 divided by the number of paired tests (Bonferroni).
    pub alpha: f64,
    /// How to read `paired`.
    pub significance: String,
}

/// The deterministic output of a campaign (or a shard of one): `campaign.json`.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct CampaignOutput {
    /// The campaign as flown.
    pub campaign: Campaign,
    /// Vehicle name.
    pub vehicle: String,
    /// What else the results depend on (vehicle, gains, settings, crate version) and the
    /// digest of it all with the campaign.
    pub fingerprint: Fingerprint,
    /// The shard, if this is one.
    pub shard: Option<Shard>,
    /// Number of draws in this output.
    pub runs: usize,
    /// The statistics.
    #[serde(flatten)]
    pub statistics: Statistics,
    /// Every draw's record, by index.
    pub draws: Vec<DrawRecord>,
}

/// What [`merge`] reads back from a `campaign.json` (the statistics are recomputed).
#[derive(Clone, Debug, Deserialize)]
pub struct ShardFile {
    /// The campaign.
    pub campaign: Campaign,
    /// Vehicle name.
    pub vehicle: String,
    /// The fingerprint.
    pub fingerprint: Fingerprint,
    /// The shard.
    pub shard: Option<Shard>,
    /// Number of draws it holds.
    pub runs: usize,
    /// Its records.
    pub draws: Vec<DrawRecord>,
}

impl Campaign {
    /// The allocators as flyers.
    pub fn flyers(&self) -> Result<Vec<Flyer>, String> {
        let mut v = Vec::new();
        for a in &self.allocators {
            let f = Flyer::parse(a)?;
            if !v.contains(&f) {
                v.push(f);
            }
        }
        if v.is_empty() {
            return Err("allocators: at least one is needed".into());
        }
        Ok(v)
    }

    /// The folding bounds.
    pub fn folding_bounds(&self) -> Result<FoldingBoundSettings, String> {
        match self.bounds.as_str() {
            "exact" => Ok(FoldingBoundSettings::EXACT),
            "paper" => Ok(FoldingBoundSettings::PAPER),
            other => Err(format!(
                "bounds = {other:?}: expected \"exact\" or \"paper\""
            )),
        }
    }

    /// Checks the whole campaign: at least one draw, at most [`MAX_RUNS`], known allocators
    /// and bounds, valid scenarios with distinct names, a margin from 0 to
    /// [`super::MAX_FOLDING_MARGIN_NM`], spreads in their ranges, valid nominal conditions
    /// and valid conditions at the farthest a draw reaches (nominal ± every spread). The error names the field. Nothing is allocated for the draws before this
    /// passes.
    pub fn validate(&self) -> Result<(), String> {
        if self.runs == 0 || self.runs > MAX_RUNS {
            return Err(format!("runs = {}: must be in 1..={MAX_RUNS}", self.runs));
        }
        self.flyers()?;
        self.folding_bounds()?;
        let most = super::MAX_FOLDING_MARGIN_NM;
        if !(self.folding_margin_nm >= 0.0 && self.folding_margin_nm <= most) {
            return Err(format!(
                "folding_margin_nm = {}: must be a δ in [0, {most}] N m",
                self.folding_margin_nm
            ));
        }
        crate::scenario::ScenarioFile {
            scenario: self.scenario.clone(),
        }
        .validate()?;
        self.conditions
            .validate()
            .map_err(|e| format!("conditions.{e}"))?;
        let u = &self.uncertainty;
        let spreads = [
            ("uncertainty.body_mass", u.body_mass, 0.5),
            ("uncertainty.inertia", u.inertia, 0.5),
            ("uncertainty.kappa", u.kappa, 0.9),
            ("uncertainty.arm_angle_deg", u.arm_angle_deg, 10.0),
            ("uncertainty.thrust_gain", u.thrust_gain, 0.5),
            ("uncertainty.mean_wind_speed", u.mean_wind_speed, 30.0),
            ("uncertainty.gust_speed", u.gust_speed, 30.0),
            ("uncertainty.position_latency_s", u.position_latency_s, 0.5),
        ];
        for (field, spread, most) in spreads {
            let w = spread.width();
            if !(w >= 0.0 && w <= most) {
                return Err(format!(
                    "{field}: spread {w} (3σ or half-width) must be in [0, {most}]"
                ));
            }
        }
        // Every draw must be valid conditions: so are the farthest a draw can reach.
        for (way, c) in [("+", 1.0), ("−", -1.0)].map(|(w, s)| (w, self.extreme_conditions(s))) {
            c.validate().map_err(|e| {
                format!("uncertainty: a draw at the nominal conditions {way} every spread's width leaves the conditions' range: conditions.{e}")
            })?;
        }
        Ok(())
    }

    /// The nominal conditions with every spread at its width in direction `sign` (±1): the
    /// farthest any draw reaches ([`Campaign::draw`]; the mean wind on both horizontal axes
    /// at once, the gust on both and at its latest start).
    fn extreme_conditions(&self, sign: f64) -> FlightConditions {
        let u = &self.uncertainty;
        let mut c = self.conditions;
        let m = &mut c.model_error;
        m.body_mass += sign * u.body_mass.width();
        m.inertia += sign * u.inertia.width();
        m.kappa += sign * u.kappa.width();
        m.arm_angle_deg += sign * u.arm_angle_deg.width();
        for g in &mut m.thrust_gain {
            *g += sign * u.thrust_gain.width();
        }
        let wind = u.mean_wind_speed.width();
        c.air.mean_wind_e[0] += sign * wind;
        c.air.mean_wind_e[1] += sign * wind;
        let gust = u.gust_speed.width();
        if gust > 0.0 {
            c.air.gust_e = [sign * gust, sign * gust, 0.0];
            let longest = self
                .scenario
                .iter()
                .map(Scenario::duration)
                .fold(0.0, f64::max);
            c.air.gust_at_s = 0.5 + (0.8 * longest - 0.5).max(0.0);
            c.air.gust_duration_s = 0.5;
        }
        c.timing.position_latency_s =
            (c.timing.position_latency_s + sign * u.position_latency_s.width()).max(0.0);
        c
    }

    /// Parses and validates a campaign file (TOML). The file is laid over the default
    /// campaign key by key at every depth: whatever it does not set keeps its default (a
    /// `[conditions.air]` table changes the air and leaves the lab's sensing and timing; an
    /// array such as `[[scenario]]` replaces the default's; an `[uncertainty]` entry replaces
    /// the default's spread whole, so it may change its kind). Unknown keys are errors.
    ///
    /// An entry point for fuzzing: any text gives `Ok` or an `Err` naming what was wrong,
    /// never a panic.
    pub fn parse(text: &str) -> Result<Self, String> {
        let file: toml::Table = toml::from_str(text).map_err(|e| e.to_string())?;
        let mut merged = toml::Table::try_from(Campaign::default()).map_err(|e| e.to_string())?;
        overlay(&mut merged, file, "");
        let c: Campaign = toml::Value::Table(merged)
            .try_into()
            .map_err(|e: toml::de::Error| e.to_string())?;
        c.validate()?;
        Ok(c)
    }

    /// Draw `index`: scenario `index mod S`, the spreads drawn from the stream of
    /// `(seed, index)`.
    pub fn draw(&self, index: usize) -> Draw {
        let mut rng = Rng::new(splitmix64(self.seed) ^ index as u64);
        let u = &self.uncertainty;
        let mut c = self.conditions;
        let mut p = BTreeMap::new();
        let mut record = |name: &str, v: f64| {
            p.insert(name.to_string(), v);
            v
        };
        let m = &mut c.model_error;
        m.body_mass += record("body_mass", u.body_mass.draw(&mut rng));
        m.inertia += record("inertia", u.inertia.draw(&mut rng));
        m.kappa += record("kappa", u.kappa.draw(&mut rng));
        m.arm_angle_deg += record("arm_angle_deg", u.arm_angle_deg.draw(&mut rng));
        for (k, g) in m.thrust_gain.iter_mut().enumerate() {
            *g += record(
                &format!("thrust_gain_{}", k + 1),
                u.thrust_gain.draw(&mut rng),
            );
        }
        let scenario = self.scenario[index % self.scenario.len()];
        let wind = u.mean_wind_speed.draw(&mut rng).abs();
        let heading = core::f64::consts::TAU * rng.uniform();
        if wind > 0.0 {
            c.air.mean_wind_e[0] += record("mean_wind_speed", wind) * heading.cos();
            c.air.mean_wind_e[1] += wind * heading.sin();
        }
        let gust = u.gust_speed.draw(&mut rng).abs();
        let gust_heading = core::f64::consts::TAU * rng.uniform();
        let gust_at = 0.5 + rng.uniform() * (0.8 * scenario.duration() - 0.5).max(0.0);
        if gust > 0.0 {
            c.air.gust_e = [
                record("gust_speed", gust) * gust_heading.cos(),
                gust * gust_heading.sin(),
                0.0,
            ];
            c.air.gust_at_s = record("gust_at_s", gust_at);
            c.air.gust_duration_s = 0.5;
        }
        let latency = u.position_latency_s.draw(&mut rng);
        if latency != 0.0 {
            c.timing.position_latency_s =
                (c.timing.position_latency_s + record("position_latency_s", latency)).max(0.0);
        }
        let seed = rng.next_u64();
        Draw {
            index,
            scenario,
            conditions: c,
            seed,
            parameters: p,
        }
    }
}

/// The tables of a campaign file whose entries are replaced whole, not merged key by key:
/// every entry of `[uncertainty]` is a [`Spread`], one kind with its width
/// (`{ normal = σ }`, `{ uniform = w }`, `"fixed"`), so `body_mass = { uniform = 0.05 }` over
/// the default `{ normal = 0.03 }` is a uniform spread, not a table holding both.
const REPLACED_ENTRIES: [&str; 1] = ["uncertainty"];

/// Lays `top` over `base`: tables merge recursively (`path` is the dotted path of `base`),
/// every other value replaces, and so does every entry of a table in [`REPLACED_ENTRIES`].
fn overlay(base: &mut toml::Table, top: toml::Table, path: &str) {
    let replace = REPLACED_ENTRIES.contains(&path);
    for (k, v) in top {
        match (base.get_mut(&k), v) {
            (Some(toml::Value::Table(b)), toml::Value::Table(t)) if !replace => {
                let inner = if path.is_empty() {
                    k.clone()
                } else {
                    format!("{path}.{k}")
                };
                overlay(b, t, &inner)
            }
            (_, v) => {
                base.insert(k, v);
            }
        }
    }
}

/// The metrics of a run ([`METRICS`]).
pub fn metrics_of(run: &RunResult) -> RunMetrics {
    let s = &run.summary;
    let settling = run
        .samples
        .iter()
        .filter(|x| x.tracked && (x.position - x.reference).norm() > 0.1)
        .map(|x| x.time)
        .fold(0.0, f64::max);
    let values = [
        s.position_error_mean_m,
        s.position_error_max_m,
        s.yaw_error_mean_deg,
        s.yaw_error_max_deg,
        if s.failed { s.duration_s } else { settling },
        s.unintended_hinge_max_deg,
        s.unintended_hinge_duration_s,
        s.thrust_bound_active_fraction,
        s.folding_bound_active_fraction,
        s.reduced_fraction,
        f64::from(u8::from(s.failed)),
        f64::from(u8::from(s.unintended_hinge_events > 0)),
    ];
    METRICS
        .iter()
        .zip(values)
        .filter(|(_, v)| v.is_finite())
        .map(|((name, _), v)| (name.to_string(), v))
        .collect()
}

/// Called as runs finish: `(finished, total, the run's label)`.
pub type CampaignProgress<'a> = dyn Fn(usize, usize, &str) + Sync + 'a;

/// Flies the campaign's draws (those of `shard`, or all) with every allocator on `jobs`
/// threads; returns the deterministic output and the measured timings. The campaign and the
/// shard are checked ([`Campaign::validate`], [`Shard::check`]) before anything is drawn.
pub fn run_campaign(
    vehicle: &ComparisonVehicle,
    campaign: &Campaign,
    shard: Option<Shard>,
    settings: &RunSettings,
    jobs: usize,
    progress: &CampaignProgress<'_>,
) -> Result<(CampaignOutput, Vec<TimingRecord>), ComparisonError> {
    let invalid = ComparisonError::Campaign;
    campaign.validate().map_err(invalid)?;
    if let Some(s) = shard {
        s.check(campaign.runs).map_err(invalid)?;
    }
    settings.validate()?;
    let fingerprint = Fingerprint::new(campaign, vehicle, settings).map_err(invalid)?;
    let indices: Vec<usize> = (0..campaign.runs)
        .filter(|i| shard.is_none_or(|s| s.includes(*i)))
        .collect();
    let (records, timing) = fly_draws(
        vehicle,
        campaign,
        &fingerprint.digest,
        &indices,
        settings,
        jobs,
        progress,
    )?;
    let output = output(
        campaign.clone(),
        vehicle.name.clone(),
        fingerprint,
        shard,
        records,
    );
    Ok((output, timing))
}

/// Flies draws `indices` of a validated campaign with every allocator that applies; the
/// records (in `indices` order, with their digests in the campaign of `fingerprint`) and
/// the timings.
fn fly_draws(
    vehicle: &ComparisonVehicle,
    campaign: &Campaign,
    fingerprint: &str,
    indices: &[usize],
    settings: &RunSettings,
    jobs: usize,
    progress: &CampaignProgress<'_>,
) -> Result<(Vec<DrawRecord>, Vec<TimingRecord>), ComparisonError> {
    let invalid = ComparisonError::Campaign;
    let flyers = campaign.flyers().map_err(invalid)?;
    let bounds = campaign.folding_bounds().map_err(invalid)?;
    let draws: Vec<Draw> = indices.iter().map(|i| campaign.draw(*i)).collect();
    let mut work = Vec::new();
    for (d, draw) in draws.iter().enumerate() {
        for &flyer in &flyers {
            if flyer.applies_to(&draw.scenario) {
                work.push((d, flyer));
            }
        }
    }
    let results = super::parallel_map(
        &work,
        jobs,
        |&(d, flyer)| {
            let draw = &draws[d];
            let spec = RunSpec {
                scenario: draw.scenario,
                flyer,
                folding_margin: campaign.folding_margin_nm,
                folding_bounds: bounds,
            };
            run_in(vehicle, &spec, settings, &draw.conditions, draw.seed)
        },
        &|done, total, r: &Result<RunResult, ComparisonError>| {
            let what = match r {
                Ok(r) => format!("{} / {}", r.summary.scenario, r.summary.label()),
                Err(e) => format!("error: {e}"),
            };
            progress(done, total, &what);
        },
    );
    let mut records: Vec<DrawRecord> = draws
        .iter()
        .map(|d| DrawRecord {
            draw: d.index,
            scenario: d.scenario.name(),
            parameters: d.parameters.clone(),
            results: BTreeMap::new(),
            digest: String::new(),
        })
        .collect();
    let mut timing = Vec::new();
    for (&(d, _), r) in work.iter().zip(results) {
        let r = r?;
        let label = r.summary.label();
        timing.push(TimingRecord {
            draw: draws[d].index,
            allocator: label.clone(),
            allocation_time_median_us: r.summary.allocation_time_median_us,
            allocation_time_p99_us: r.summary.allocation_time_p99_us,
            wall_time_s: r.summary.wall_time_s,
        });
        records[d].results.insert(label, metrics_of(&r));
    }
    for r in &mut records {
        r.digest = r.expected_digest(fingerprint);
    }
    Ok((records, timing))
}

/// The output of `records` (any order; duplicates are the caller's to refuse).
pub fn output(
    campaign: Campaign,
    vehicle: String,
    fingerprint: Fingerprint,
    shard: Option<Shard>,
    mut records: Vec<DrawRecord>,
) -> CampaignOutput {
    records.sort_by_key(|r| r.draw);
    let labels = allocator_labels(&campaign, &records);
    let statistics = statistics(&labels, &records);
    CampaignOutput {
        runs: records.len(),
        campaign,
        vehicle,
        fingerprint,
        shard,
        statistics,
        draws: records,
    }
}

/// The labels of the campaign's allocators that fly `scenario`, in campaign order (as the
/// records name them).
pub fn labels_for(campaign: &Campaign, scenario: &Scenario) -> Vec<String> {
    let bounds = campaign
        .folding_bounds()
        .unwrap_or(FoldingBoundSettings::EXACT);
    campaign
        .flyers()
        .unwrap_or_default()
        .into_iter()
        .filter(|f| f.applies_to(scenario))
        .map(|flyer| {
            RunSpec {
                scenario: *scenario,
                flyer,
                folding_margin: campaign.folding_margin_nm,
                folding_bounds: bounds,
            }
            .label()
        })
        .collect()
}

/// The allocators' labels in campaign order (as the records name them).
pub fn allocator_labels(campaign: &Campaign, records: &[DrawRecord]) -> Vec<String> {
    let mut seen: Vec<String> = Vec::new();
    let flyers = campaign.flyers().unwrap_or_default();
    let bounds = campaign
        .folding_bounds()
        .unwrap_or(FoldingBoundSettings::EXACT);
    for f in flyers {
        let label = RunSpec {
            scenario: Scenario::Tunnel,
            flyer: f,
            folding_margin: campaign.folding_margin_nm,
            folding_bounds: bounds,
        }
        .label();
        seen.push(label);
    }
    for r in records {
        for k in r.results.keys() {
            if !seen.contains(k) {
                seen.push(k.clone());
            }
        }
    }
    seen
}

fn allocator_statistics(rows: &[&RunMetrics]) -> AllocatorStatistics {
    let mut metrics = BTreeMap::new();
    for (name, _) in METRICS {
        let values: Vec<f64> = rows.iter().filter_map(|m| m.get(name).copied()).collect();
        if !values.is_empty() {
            metrics.insert(name.to_string(), summarise(&values));
        }
    }
    let share = |name: &str| {
        let n = rows.len().max(1) as f64;
        rows.iter()
            .filter(|m| m.get(name).is_some_and(|v| *v > 0.0))
            .count() as f64
            / n
    };
    AllocatorStatistics {
        runs: rows.len(),
        lost_tracking_share: share("lost_tracking"),
        unintended_hinge_motion_share: share("unintended_hinge_motion"),
        metrics,
    }
}

fn statistics(labels: &[String], records: &[DrawRecord]) -> Statistics {
    let mut scenarios: Vec<&str> = records.iter().map(|r| r.scenario.as_str()).collect();
    scenarios.sort_unstable();
    scenarios.dedup();
    let group = |scenario: Option<&str>| -> BTreeMap<String, AllocatorStatistics> {
        labels
            .iter()
            .filter_map(|a| {
                let rows: Vec<&RunMetrics> = records
                    .iter()
                    .filter(|r| scenario.is_none_or(|s| r.scenario == s))
                    .filter_map(|r| r.results.get(a))
                    .collect();
                (!rows.is_empty()).then(|| (a.clone(), allocator_statistics(&rows)))
            })
            .collect()
    };
    let allocators = group(None);
    let by_scenario = scenarios
        .iter()
        .map(|s| (s.to_string(), group(Some(s))))
        .collect();
    let mut paired = Vec::new();
    for (i, a) in labels.iter().enumerate() {
        for b in labels.iter().skip(i + 1) {
            // Per scenario only when there is more than one (else it repeats `all`).
            let per_scenario = if scenarios.len() > 1 {
                &scenarios[..]
            } else {
                &[]
            };
            for scope in std::iter::once(None).chain(per_scenario.iter().map(|s| Some(*s))) {
                for (metric, _) in METRICS {
                    let pairs: Vec<(f64, f64)> = records
                        .iter()
                        .filter(|r| scope.is_none_or(|s| r.scenario == s))
                        .filter_map(|r| {
                            Some((
                                *r.results.get(a)?.get(metric)?,
                                *r.results.get(b)?.get(metric)?,
                            ))
                        })
                        .collect();
                    if pairs.is_empty() {
                        continue;
                    }
                    let test = signed_rank(&pairs);
                    let diffs: Vec<f64> = pairs.iter().map(|(x, y)| x - y).collect();
                    let d = summarise(&diffs);
                    paired.push(PairedDifference {
                        a: a.clone(),
                        b: b.clone(),
                        metric: metric.to_string(),
                        scenario: scope.unwrap_or("all").to_string(),
                        pairs: pairs.len(),
                        nonzero: test.n,
                        median_difference: d.median,
                        mean_difference: d.mean,
                        p_value: test.p_value,
                        significant: false,
                        lower: None,
                        better: None,
                    });
                }
            }
        }
    }
    let alpha = 0.05 / paired.len().max(1) as f64;
    for p in &mut paired {
        p.significant = p.p_value < alpha;
        if p.significant {
            // The sign of the shift: the median difference, or the mean when the median is
            // zero (most pairs equal).
            let shift = if p.median_difference != 0.0 {
                p.median_difference
            } else {
                p.mean_difference
            };
            p.lower = Some(if shift < 0.0 {
                p.a.clone()
            } else {
                p.b.clone()
            });
            if !DESCRIPTIVE.contains(&p.metric.as_str()) {
                p.better = p.lower.clone();
            }
        }
    }
    Statistics {
        allocators,
        by_scenario,
        significance: format!(
            "Wilcoxon signed-rank test on the paired differences a − b over the draws both flew (two-sided; exact for ≤ 30 untied non-zero differences, else normal with tie correction); significant: p < {alpha:.3e}, the family-wise level 0.05 divided by the {} tests (Bonferroni)",
            paired.len()
        ),
        alpha,
        paired,
    }
}

/// Why shards could not be merged (positions of inputs are 0-based here, 1-based in the
/// messages).
#[derive(Debug, Clone, PartialEq)]
pub enum MergeError {
    /// No input.
    Empty,
    /// An input is not a `campaign.json` (not JSON, or a field missing or mistyped).
    Unreadable {
        /// The input.
        input: usize,
        /// What the parser said.
        message: String,
    },
    /// An input's campaign is invalid ([`Campaign::validate`]: `runs` out of range, …) or its
    /// shard does not fit it ([`Shard::check`]); the message names the field.
    Invalid {
        /// The input.
        input: usize,
        /// What is wrong, naming the field.
        message: String,
    },
    /// An input's fingerprint digest is not the digest of its recorded inputs.
    Fingerprint {
        /// The input.
        input: usize,
        /// What is wrong.
        message: String,
    },
    /// An input was flown with another campaign, vehicle, setting or crate version than the
    /// first input: the first field that differs.
    DifferentCampaign {
        /// The input.
        input: usize,
        /// The field (`campaign.seed`, `fingerprint.settings.simulator.motor_time_constant`,
        /// `fingerprint.vehicle.mass.arm_kg`, …).
        field: String,
        /// Its value in the first input.
        first: String,
        /// Its value in this one.
        this: String,
    },
    /// The inputs split the campaign differently (a whole campaign with a shard, shards of
    /// two different counts), or one shard is given twice.
    Sharding {
        /// The input.
        input: usize,
        /// How.
        message: String,
    },
    /// A draw that does not belong to its input's shard (or beyond the campaign's runs).
    WrongShard {
        /// The input.
        input: usize,
        /// The draw.
        draw: usize,
    },
    /// Two records hold the same draw.
    Duplicate {
        /// The draw.
        draw: usize,
    },
    /// A draw is missing.
    Missing {
        /// The first missing draw.
        draw: usize,
    },
    /// A draw's record is not what the campaign gives: another scenario or drawn parameter
    /// than `(seed, index)` give, another set of allocators than the campaign's, a metric out
    /// of its range, or a digest that does not match the record.
    Record {
        /// The draw.
        draw: usize,
        /// What differs, naming the field.
        message: String,
    },
    /// A draw flown again ([`fly_again`]) gives other metrics than its record.
    Reflown {
        /// The draw.
        draw: usize,
        /// The first difference.
        message: String,
    },
    /// The draws could not be flown again (another build, a vehicle that does not rebuild).
    CannotFly {
        /// Why.
        message: String,
    },
}

impl core::fmt::Display for MergeError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self {
            MergeError::Empty => write!(f, "nothing to merge"),
            MergeError::Unreadable { input, message } => {
                write!(f, "input {} is not a campaign.json: {message}", input + 1)
            }
            MergeError::Invalid { input, message } => {
                write!(f, "input {}: {message}", input + 1)
            }
            MergeError::Fingerprint { input, message } => {
                write!(f, "input {}: {message}", input + 1)
            }
            MergeError::DifferentCampaign {
                input,
                field,
                first,
                this,
            } => write!(
                f,
                "input {} is another campaign than input 1: {field} = {this} (input 1: {first})",
                input + 1
            ),
            MergeError::Sharding { input, message } => {
                write!(f, "input {}: {message}", input + 1)
            }
            MergeError::WrongShard { input, draw } => write!(
                f,
                "input {} holds draw {draw}, which is not one of its shard's",
                input + 1
            ),
            MergeError::Duplicate { draw } => write!(f, "draw {draw} is in two inputs"),
            MergeError::Missing { draw } => write!(
                f,
                "draw {draw} is in no input: a shard is missing (or an input is incomplete)"
            ),
            MergeError::Record { draw, message } => write!(f, "draw {draw}: {message}"),
            MergeError::Reflown { draw, message } => write!(
                f,
                "draw {draw} flown again differs from its record: {message}"
            ),
            MergeError::CannotFly { message } => {
                write!(f, "cannot fly the draws again: {message}")
            }
        }
    }
}

impl std::error::Error for MergeError {}

/// How a single text holds several shard texts (a `merge` input of the fuzzing corpus,
/// `fuzz/corpus/merge/`): joined by a line holding only `%%`.
pub const SHARD_TEXT_SEPARATOR: &str = "\n%%\n";

/// Parses shard texts (`campaign.json` files) and merges them ([`merge`]).
///
/// An entry point for fuzzing: any list of texts gives the merged output or a
/// [`MergeError`] naming the input and the field, never a panic. Nothing is allocated for
/// the campaign's draws before its counts are checked ([`Campaign::validate`],
/// [`Shard::check`]): the memory is bounded by the texts'.
pub fn merge_texts(texts: &[&str]) -> Result<CampaignOutput, MergeError> {
    let mut shards = Vec::with_capacity(texts.len());
    for (input, t) in texts.iter().enumerate() {
        shards.push(
            serde_json::from_str::<ShardFile>(t).map_err(|e| MergeError::Unreadable {
                input,
                message: e.to_string(),
            })?,
        );
    }
    merge(shards)
}

/// The fields two inputs must agree on, in the order they are compared (what was chosen
/// before what follows from it): the campaign, the vehicle's name, the crate version, the
/// vehicle's parameters, the run settings, the gains, the derived settings and bodies.
fn agreed_fields(s: &ShardFile) -> [(&'static str, serde_json::Value); 7] {
    let f = &s.fingerprint;
    let value = |v: serde_json::Result<serde_json::Value>| v.unwrap_or_default();
    [
        ("campaign", value(serde_json::to_value(&s.campaign))),
        ("vehicle", serde_json::Value::String(s.vehicle.clone())),
        (
            "fingerprint.crate_version",
            serde_json::Value::String(f.crate_version.clone()),
        ),
        ("fingerprint.vehicle", f.vehicle.clone()),
        (
            "fingerprint.settings",
            value(serde_json::to_value(f.settings)),
        ),
        ("fingerprint.gains", value(serde_json::to_value(&f.gains))),
        (
            "fingerprint.derived",
            value(serde_json::to_value(&f.derived)),
        ),
    ]
}

/// The first field in which an input differs from the first input's [`agreed_fields`].
fn first_disagreement(
    first: &[(&'static str, serde_json::Value); 7],
    b: &ShardFile,
) -> Option<fingerprint::Difference> {
    first
        .iter()
        .zip(agreed_fields(b))
        .find_map(|((prefix, x), (_, y))| fingerprint::first_difference(x, &y, prefix))
}

/// Checks one record against the campaign: its draw recomputed from `(seed, index)` (the
/// scenario and every drawn parameter), the allocators (exactly the campaign's that fly the
/// scenario), every metric (a known one, finite, in its range) and the digest.
fn check_record(c: &Campaign, fingerprint: &str, r: &DrawRecord) -> Result<(), String> {
    let draw = c.draw(r.draw);
    let scenario = draw.scenario.name();
    if r.scenario != scenario {
        return Err(format!(
            "scenario = {:?}: the campaign's draw {} flies {scenario:?}",
            r.scenario, r.draw
        ));
    }
    let keys: Vec<&String> = draw.parameters.keys().chain(r.parameters.keys()).collect();
    for k in keys {
        let (want, got) = (draw.parameters.get(k), r.parameters.get(k));
        if want != got {
            let show = |v: Option<&f64>| v.map_or("absent".to_string(), |x| x.to_string());
            return Err(format!(
                "parameters.{k} = {}: (seed, index) draw {}",
                show(got),
                show(want)
            ));
        }
    }
    let mut want = labels_for(c, &draw.scenario);
    want.sort();
    let got: Vec<&String> = r.results.keys().collect();
    if got.len() != want.len() || got.iter().zip(&want).any(|(a, b)| *a != b) {
        return Err(format!(
            "results hold the allocators {got:?}: the campaign flies {want:?} on {scenario}"
        ));
    }
    for (a, m) in &r.results {
        for (name, v) in m {
            let Some(k) = METRICS.iter().position(|(n, _)| n == name) else {
                return Err(format!("results.{a}.{name}: not a campaign metric"));
            };
            let share = DESCRIPTIVE.contains(&name.as_str())
                || name == "lost_tracking"
                || name == "unintended_hinge_motion";
            let indicator = k >= METRICS.len() - 2;
            let ok = v.is_finite()
                && *v >= 0.0
                && (!share || *v <= 1.0)
                && (!indicator || *v == 0.0 || *v == 1.0);
            if !ok {
                return Err(format!(
                    "results.{a}.{name} = {v}: out of the metric's range"
                ));
            }
        }
    }
    let expected = r.expected_digest(fingerprint);
    if r.digest != expected {
        return Err(format!(
            "digest = {:?}: the record gives {expected} (edited after the run?)",
            r.digest
        ));
    }
    Ok(())
}

/// Merges the outputs of a campaign's shards into the output of one unsharded run. Refused,
/// with the input and the field named: an input whose campaign or shard is invalid (counts
/// are checked before anything is allocated), whose fingerprint digest does not match its
/// recorded inputs, or that differs from the first input in any field of the campaign, the
/// vehicle, the settings or the crate version; inputs that split the campaign differently or
/// repeat a shard; a draw outside its input's shard, duplicated or missing; a record whose
/// scenario or drawn parameters are not what `(seed, index)` give, whose allocators are not
/// the campaign's, whose metrics are out of range or whose digest does not match. The
/// digests detect accidental corruption and edits that do not recompute them; a forger with
/// this code can recompute them, which [`fly_again`] (`merge --verify K`) catches.
pub fn merge(shards: Vec<ShardFile>) -> Result<CampaignOutput, MergeError> {
    let first = shards.first().ok_or(MergeError::Empty)?;
    let agreed = agreed_fields(first);
    let (campaign, vehicle, fingerprint) = (
        first.campaign.clone(),
        first.vehicle.clone(),
        first.fingerprint.clone(),
    );
    let whole = Shard { index: 1, count: 1 };
    let count = first.shard.unwrap_or(whole).count;
    let mut present = std::collections::BTreeSet::new();
    let mut records = Vec::new();
    for (input, s) in shards.into_iter().enumerate() {
        let invalid = |message: String| MergeError::Invalid { input, message };
        s.campaign
            .validate()
            .map_err(|e| invalid(format!("campaign.{e}")))?;
        let shard = s.shard.unwrap_or(whole);
        shard.check(s.campaign.runs).map_err(invalid)?;
        if s.runs != s.draws.len() {
            return Err(invalid(format!(
                "runs = {}: it holds {} draws",
                s.runs,
                s.draws.len()
            )));
        }
        s.fingerprint
            .check(&s.campaign)
            .map_err(|message| MergeError::Fingerprint { input, message })?;
        if input > 0 {
            if let Some(d) = first_disagreement(&agreed, &s) {
                return Err(MergeError::DifferentCampaign {
                    input,
                    field: d.field,
                    first: d.first,
                    this: d.other,
                });
            }
        }
        if shard.count != count {
            let name = |s: Shard| {
                if s.count == 1 {
                    "a whole campaign".to_string()
                } else {
                    format!("a shard of {}", s.count)
                }
            };
            return Err(MergeError::Sharding {
                input,
                message: format!(
                    "it is {}, input 1 {}",
                    name(shard),
                    name(Shard { index: 1, count })
                ),
            });
        }
        if !present.insert(shard.index) {
            return Err(MergeError::Sharding {
                input,
                message: format!("shard {}/{} is given twice", shard.index, shard.count),
            });
        }
        let mut draws: Vec<usize> = s.draws.iter().map(|r| r.draw).collect();
        if let Some(&draw) = draws
            .iter()
            .find(|d| **d >= campaign.runs || !shard.includes(**d))
        {
            return Err(MergeError::WrongShard { input, draw });
        }
        draws.sort_unstable();
        if let Some(w) = draws.windows(2).find(|w| w[0] == w[1]) {
            return Err(MergeError::Duplicate { draw: w[0] });
        }
        // Complete: the shard's draws are index − 1, index − 1 + N, … below runs.
        let expected = (shard.index - 1..campaign.runs).step_by(shard.count);
        if let Some(draw) = expected
            .zip(draws.iter())
            .find(|(e, d)| e != *d)
            .map(|(e, _)| e)
        {
            return Err(MergeError::Missing { draw });
        }
        if draws.len() < shard.len(campaign.runs) {
            let draw = shard.index - 1 + draws.len() * shard.count;
            return Err(MergeError::Missing { draw });
        }
        for r in &s.draws {
            check_record(&campaign, &fingerprint.digest, r).map_err(|message| {
                MergeError::Record {
                    draw: r.draw,
                    message,
                }
            })?;
        }
        records.extend(s.draws);
    }
    if let Some(k) = (1..=count).find(|k| !present.contains(k)) {
        return Err(MergeError::Missing { draw: k - 1 });
    }
    Ok(output(campaign, vehicle, fingerprint, None, records))
}

/// Flies draws `draws` of a campaign's output again — the vehicle and settings rebuilt from
/// its fingerprint, in this build (the crate version must be the recorded one) — and
/// compares each draw's record with the output's, every metric bit for bit. What the
/// digests cannot (a forger who recomputes them), this verifies: a tampered share `f` of
/// the draws survives `K` random draws flown again with probability `(1 − f)^K`.
pub fn fly_again(
    output: &CampaignOutput,
    draws: &[usize],
    jobs: usize,
    progress: &CampaignProgress<'_>,
) -> Result<(), MergeError> {
    let cannot = |message: String| MergeError::CannotFly { message };
    let f = &output.fingerprint;
    if f.crate_version != fingerprint::CRATE_VERSION {
        return Err(cannot(format!(
            "fingerprint.crate_version = {}: this is {}",
            f.crate_version,
            fingerprint::CRATE_VERSION
        )));
    }
    output.campaign.validate().map_err(cannot)?;
    f.check(&output.campaign).map_err(cannot)?;
    let vehicle = f.comparison_vehicle().map_err(cannot)?;
    let settings = f.run_settings();
    let mut chosen = Vec::with_capacity(draws.len());
    for &d in draws {
        let Ok(k) = output.draws.binary_search_by_key(&d, |r| r.draw) else {
            return Err(cannot(format!("draw {d} is not in the output")));
        };
        chosen.push(k);
    }
    let indices: Vec<usize> = chosen.iter().map(|k| output.draws[*k].draw).collect();
    let (flown, _) = fly_draws(
        &vehicle,
        &output.campaign,
        &f.digest,
        &indices,
        &settings,
        jobs,
        progress,
    )
    .map_err(|e| cannot(e.to_string()))?;
    for (k, again) in chosen.into_iter().zip(flown) {
        let recorded = &output.draws[k];
        if *recorded != again {
            // The digest last: it differs whenever anything else does.
            let value = |r: &DrawRecord| {
                let mut v = serde_json::to_value(r).unwrap_or_default();
                if let serde_json::Value::Object(m) = &mut v {
                    m.remove("digest");
                }
                serde_json::json!({"record": v, "digest": r.digest})
            };
            let (a, b) = (value(recorded), value(&again));
            let message = fingerprint::first_difference(&a["record"], &b["record"], "")
                .or_else(|| fingerprint::first_difference(&a, &b, ""))
                .map_or_else(
                    || "the records differ".to_string(),
                    |d| format!("{} = {} recorded, {} flown", d.field, d.first, d.other),
                );
            return Err(MergeError::Reflown {
                draw: again.draw,
                message,
            });
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shards_partition_the_draws() {
        let shards: Vec<Shard> = (1..=3).map(|k| Shard { index: k, count: 3 }).collect();
        for i in 0..20 {
            assert_eq!(shards.iter().filter(|s| s.includes(i)).count(), 1);
        }
        assert_eq!(Shard::parse("2/5"), Ok(Shard { index: 2, count: 5 }));
        for bad in ["0/3", "4/3", "3", "a/b", "1/0"] {
            assert!(Shard::parse(bad).is_err(), "{bad}");
        }
    }

    #[test]
    fn a_draw_depends_only_on_the_seed_and_its_index() {
        let c = Campaign::default();
        assert_eq!(c.draw(17), c.draw(17));
        assert_ne!(c.draw(17).seed, c.draw(18).seed);
        let other = Campaign {
            seed: 2,
            ..Campaign::default()
        };
        assert_ne!(c.draw(17).parameters, other.draw(17).parameters);
        // Every drawn spread stays within its truncation.
        for i in 0..500 {
            let d = c.draw(i);
            assert!(d.parameters["body_mass"].abs() <= 0.09 + 1e-15);
            assert!(d.parameters["inertia"].abs() <= 0.30 + 1e-15);
            assert!(d
                .parameters
                .get("mean_wind_speed")
                .is_none_or(|w| *w <= 1.0));
            assert!(d.conditions.validate().is_ok());
            assert_eq!(d.scenario, c.scenario[i % c.scenario.len()]);
        }
    }

    #[test]
    fn the_default_campaign_validates_and_bad_fields_are_named() {
        assert!(Campaign::default().validate().is_ok());
        let bad = Campaign {
            allocators: vec!["simplex".into()],
            ..Campaign::default()
        };
        assert!(bad.validate().unwrap_err().contains("simplex"));
        let bad = Campaign {
            runs: 0,
            ..Campaign::default()
        };
        assert!(bad.validate().unwrap_err().contains("runs"));
        let mut bad = Campaign::default();
        bad.uncertainty.inertia = Spread::Normal(f64::NAN);
        assert!(bad.validate().unwrap_err().contains("uncertainty.inertia"));
        let mut bad = Campaign::default();
        bad.conditions.sensing.gyro_bias = -1.0;
        assert!(bad.validate().unwrap_err().contains("sensing.gyro_bias"));
    }
}
