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
//! **Metrics** ([`METRICS`], every one smaller-is-better) are the run summary's tracking,
//! hinge and bound-activity figures and the settling time; the indicators `lost_tracking`
//! and `unintended_hinge_motion` (0 or 1 per run) give the shares of runs that lost tracking
//! and that moved an arm off its stop.

pub mod report;
pub mod statistics;

use std::collections::BTreeMap;

use serde::{Deserialize, Serialize};

use super::conditions::{splitmix64, FlightConditions, Rng};
use super::{run_in, ComparisonError, ComparisonVehicle, Flyer, RunResult, RunSettings, RunSpec};
use crate::folding_bounds::FoldingBoundSettings;
use crate::scenario::Scenario;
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
        i % self.count == self.index - 1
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

/// What [`merge`] reads back from a `campaign.json`.
#[derive(Clone, Debug, Deserialize)]
pub struct ShardFile {
    /// The campaign.
    pub campaign: Campaign,
    /// Vehicle name.
    pub vehicle: String,
    /// The shard.
    pub shard: Option<Shard>,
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

    /// Checks the whole campaign: at least one draw (at most 10⁷), known allocators and
    /// bounds, valid scenarios, finite non-negative margin and spreads, valid nominal
    /// conditions. The error names the field.
    pub fn validate(&self) -> Result<(), String> {
        if self.runs == 0 || self.runs > 10_000_000 {
            return Err(format!("runs = {}: must be in 1..=10000000", self.runs));
        }
        self.flyers()?;
        self.folding_bounds()?;
        if !(self.folding_margin_nm >= 0.0 && self.folding_margin_nm.is_finite()) {
            return Err(format!(
                "folding_margin_nm = {}: must be a finite δ ≥ 0",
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
        Ok(())
    }

    /// Parses and validates a campaign file (TOML). The file is laid over the default
    /// campaign key by key at every depth: whatever it does not set keeps its default (a
    /// `[conditions.air]` table changes the air and leaves the lab's sensing and timing; an
    /// array such as `[[scenario]]` replaces the default's). Unknown keys are errors.
    pub fn parse(text: &str) -> Result<Self, String> {
        let file: toml::Table = toml::from_str(text).map_err(|e| e.to_string())?;
        let mut merged = toml::Table::try_from(Campaign::default()).map_err(|e| e.to_string())?;
        overlay(&mut merged, file);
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

/// Lays `top` over `base`: tables merge recursively, every other value replaces.
fn overlay(base: &mut toml::Table, top: toml::Table) {
    for (k, v) in top {
        match (base.get_mut(&k), v) {
            (Some(toml::Value::Table(b)), toml::Value::Table(t)) => overlay(b, t),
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
/// threads; returns the deterministic output and the measured timings.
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
    let flyers = campaign.flyers().map_err(invalid)?;
    let bounds = campaign.folding_bounds().map_err(invalid)?;
    let draws: Vec<Draw> = (0..campaign.runs)
        .filter(|i| shard.is_none_or(|s| s.includes(*i)))
        .map(|i| campaign.draw(i))
        .collect();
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
    let output = output(campaign.clone(), vehicle.name.clone(), shard, records);
    Ok((output, timing))
}

/// The output of `records` (any order; duplicates are the caller's to refuse).
pub fn output(
    campaign: Campaign,
    vehicle: String,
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
        shard,
        statistics,
        draws: records,
    }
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

/// Why shards could not be merged.
#[derive(Debug, Clone, PartialEq)]
pub enum MergeError {
    /// No input.
    Empty,
    /// An input is not a shard of the first input's campaign (or another vehicle's).
    DifferentCampaign {
        /// The input's position (0-based).
        input: usize,
    },
    /// Two inputs hold the same draw.
    Duplicate {
        /// The draw.
        draw: usize,
    },
    /// A draw is missing.
    Missing {
        /// The first missing draw.
        draw: usize,
    },
}

impl core::fmt::Display for MergeError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self {
            MergeError::Empty => write!(f, "nothing to merge"),
            MergeError::DifferentCampaign { input } => write!(
                f,
                "input {} is another campaign (or vehicle) than input 1",
                input + 1
            ),
            MergeError::Duplicate { draw } => write!(f, "draw {draw} is in two inputs"),
            MergeError::Missing { draw } => write!(
                f,
                "draw {draw} is in no input: a shard is missing (or an input is incomplete)"
            ),
        }
    }
}

impl std::error::Error for MergeError {}

/// Merges the outputs of a campaign's shards into the output of one unsharded run: same
/// campaign and vehicle, every draw exactly once.
pub fn merge(shards: Vec<ShardFile>) -> Result<CampaignOutput, MergeError> {
    let first = shards.first().ok_or(MergeError::Empty)?;
    let (campaign, vehicle) = (first.campaign.clone(), first.vehicle.clone());
    let mut records = Vec::new();
    let mut seen = vec![false; campaign.runs];
    for (k, s) in shards.into_iter().enumerate() {
        if s.campaign != campaign || s.vehicle != vehicle {
            return Err(MergeError::DifferentCampaign { input: k });
        }
        for r in s.draws {
            match seen.get_mut(r.draw) {
                Some(true) | None => return Err(MergeError::Duplicate { draw: r.draw }),
                Some(slot) => *slot = true,
            }
            records.push(r);
        }
    }
    if let Some(draw) = seen.iter().position(|s| !s) {
        return Err(MergeError::Missing { draw });
    }
    Ok(output(campaign, vehicle, None, records))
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
