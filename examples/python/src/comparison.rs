//! `compare` (the closed-loop comparison of allocators in the simulator) and Monte Carlo
//! campaigns (`Campaign`, `run_campaign`, `merge_campaigns`), returning records a
//! DataFrame takes directly.

use std::path::PathBuf;

use numpy::PyArray1;
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};

use crate::convert;
use crate::errors;
use crate::flight::comparison_vehicle;
use crate::rust::{
    campaign_json, comparison_plan, merge_shards, read_shard, run_campaign as run_campaign_rust,
    run_comparison, write_campaign_report, AxisSet, Campaign, CampaignOutput, Flyer, RunResult,
    RunSettings, Sample, Scenario, Shard, ShardFile, TimingRecord,
};
use crate::vehicle::PyVehicle;

/// The samples of a run as columns (equal-length numpy arrays and lists).
fn samples<'py>(py: Python<'py>, r: &RunResult) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    let s = &r.samples;
    let col = |f: &dyn Fn(&Sample) -> f64| -> Bound<'py, PyArray1<f64>> {
        PyArray1::from_vec(py, s.iter().map(f).collect())
    };
    d.set_item("time", col(&|x| x.time))?;
    for (k, a) in ["x", "y", "z"].iter().enumerate() {
        d.set_item(*a, col(&|x| x.position[k]))?;
        d.set_item(format!("reference_{a}"), col(&|x| x.reference[k]))?;
    }
    d.set_item("yaw", col(&|x| x.yaw))?;
    d.set_item("yaw_reference", col(&|x| x.yaw_reference))?;
    for (k, a) in AxisSet::NAMES.iter().enumerate() {
        d.set_item(format!("request_{a}"), col(&|x| x.request[k]))?;
        d.set_item(format!("achieved_{a}"), col(&|x| x.achieved[k]))?;
    }
    for i in 0..4 {
        d.set_item(format!("command_{}", i + 1), col(&|x| x.command[i]))?;
        d.set_item(format!("thrust_{}", i + 1), col(&|x| x.thrust[i]))?;
        d.set_item(format!("hinge_deg_{}", i + 1), col(&|x| x.hinge_deg[i]))?;
    }
    d.set_item("mode", s.iter().map(|x| x.mode).collect::<Vec<_>>())?;
    d.set_item(
        "status",
        s.iter()
            .map(|x| x.status.map(|st| st.to_string()))
            .collect::<Vec<_>>(),
    )?;
    d.set_item("tracked", s.iter().map(|x| x.tracked).collect::<Vec<_>>())?;
    Ok(d)
}

/// Flies `scenarios` with `allocators` (names of `compare --allocator`, `conventional`
/// included) under each of `bounds` (`exact`, `paper`), the QP and the clamp once more at
/// each margin in `margins` (N m), on `jobs` threads with the GIL released. Returns
/// `(summaries, samples)`: a list of per-run dicts (the rows of `summary.json`) and, per
/// run, a dict of columns at 100 Hz (time, position and reference, yaw, request, achieved,
/// commands, thrusts, hinge angles, mode, status).
#[pyfunction]
#[pyo3(signature = (scenarios, allocators = vec!["qp_active_set".to_string()], *, bounds = vec!["exact".to_string()], margins = vec![], vehicle = None, jobs = 1, measured_hinges = true, motor_time_constant = 0.02))]
#[allow(clippy::too_many_arguments)]
pub fn compare<'py>(
    py: Python<'py>,
    scenarios: Vec<String>,
    allocators: Vec<String>,
    bounds: Vec<String>,
    margins: Vec<f64>,
    vehicle: Option<&PyVehicle>,
    jobs: usize,
    measured_hinges: bool,
    motor_time_constant: f64,
) -> PyResult<(Bound<'py, PyList>, Bound<'py, PyList>)> {
    let mut sc = Vec::new();
    for s in &scenarios {
        sc.extend(Scenario::parse(s).map_err(PyValueError::new_err)?);
    }
    let flyers = allocators
        .iter()
        .map(|a| Flyer::parse(a).map_err(PyValueError::new_err))
        .collect::<PyResult<Vec<_>>>()?;
    let b = bounds
        .iter()
        .map(|b| convert::bounds(b))
        .collect::<PyResult<Vec<_>>>()?;
    let cv = comparison_vehicle(py, &PyVehicle::or_experimental(vehicle))?;
    let mut settings = RunSettings::default();
    settings.simulator.motor_time_constant = motor_time_constant;
    settings.measured_hinges = measured_hinges;
    let plan = comparison_plan(&sc, &flyers, &margins, &b);
    let results = py.detach(|| run_comparison(&cv, &plan, &settings, jobs.max(1), &|_, _, _| {}));
    let summaries = PyList::empty(py);
    let series = PyList::empty(py);
    for r in results {
        let r = r.map_err(|e| PyValueError::new_err(e.to_string()))?;
        summaries.append(convert::to_python(py, &r.summary)?)?;
        series.append(samples(py, &r)?)?;
    }
    Ok((summaries, series))
}

/// A Monte Carlo campaign (`comparison::campaign::Campaign`): a campaign file's TOML
/// (`file` or `text`, laid over the default campaign key by key), with `runs`, `seed`,
/// `allocators` and `scenarios` overriding it as `compare --monte-carlo N --seed S
/// --allocator A --scenario S` do. No argument: the default stress campaign.
#[pyclass(name = "Campaign", module = "hinged_quad", frozen)]
pub struct PyCampaign(pub Campaign);

#[pymethods]
impl PyCampaign {
    #[new]
    #[pyo3(signature = (file = None, *, text = None, runs = None, seed = None, allocators = None, scenarios = None))]
    fn new(
        py: Python<'_>,
        file: Option<PathBuf>,
        text: Option<String>,
        runs: Option<usize>,
        seed: Option<u64>,
        allocators: Option<Vec<String>>,
        scenarios: Option<Vec<String>>,
    ) -> PyResult<Self> {
        let text = match (file, text) {
            (Some(_), Some(_)) => return Err(PyValueError::new_err("give file or text, not both")),
            (Some(p), None) => Some(std::fs::read_to_string(&p).map_err(|e| {
                pyo3::exceptions::PyOSError::new_err(format!("{}: {e}", p.display()))
            })?),
            (None, t) => t,
        };
        let mut c = match text {
            Some(t) => Campaign::parse(&t).map_err(|e| errors::campaign(py, e))?,
            None => Campaign::default(),
        };
        if let Some(n) = runs {
            c.runs = n;
        }
        if let Some(s) = seed {
            c.seed = s;
        }
        if let Some(a) = allocators {
            c.allocators = a;
        }
        if let Some(names) = scenarios {
            let mut v = Vec::new();
            for s in &names {
                v.extend(
                    Scenario::parse(s)
                        .map_err(|e| errors::campaign(py, format!("scenarios: {e}")))?,
                );
            }
            c.scenario = v;
        }
        c.validate()
            .map_err(|e| errors::campaign(py, format!("campaign: {e}")))?;
        Ok(PyCampaign(c))
    }

    /// The campaign's name.
    #[getter]
    fn name(&self) -> &str {
        &self.0.name
    }

    /// Number of draws.
    #[getter]
    fn runs(&self) -> usize {
        self.0.runs
    }

    /// Seed of the draws.
    #[getter]
    fn seed(&self) -> u64 {
        self.0.seed
    }

    /// The allocators flown on every draw.
    #[getter]
    fn allocators(&self) -> Vec<String> {
        self.0.allocators.clone()
    }

    /// The scenarios, flown in turn.
    #[getter]
    fn scenarios(&self) -> Vec<String> {
        self.0.scenario.iter().map(Scenario::name).collect()
    }

    /// The campaign as a dict (every field, as `campaign.json` records it).
    fn to_dict<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        convert::to_python(py, &self.0)
    }
}

/// A campaign's (or a shard's) output: `json` is `campaign.json` exactly as
/// `hinged-quad compare` writes it (deterministic: shards merged give the unsharded text
/// byte for byte); `records()` one row per draw and allocator; `timing` the measured
/// allocation and wall times.
#[pyclass(name = "CampaignResult", module = "hinged_quad", frozen)]
pub struct PyCampaignResult {
    output: CampaignOutput,
    timing: Vec<TimingRecord>,
}

#[pymethods]
impl PyCampaignResult {
    /// `campaign.json` as written (pretty JSON, newline at the end).
    #[getter]
    fn json(&self) -> String {
        campaign_json(&self.output)
    }

    /// Draws in this output.
    #[getter]
    fn runs(&self) -> usize {
        self.output.runs
    }

    /// The shard as `(index, count)`, or `None` for a whole campaign.
    #[getter]
    fn shard(&self) -> Option<(usize, usize)> {
        self.output.shard.map(|s| (s.index, s.count))
    }

    /// One dict per draw and allocator: `draw`, `scenario`, `allocator`, every drawn
    /// parameter (`param_*`) and every metric (`pandas.DataFrame(result.records())`).
    fn records<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyList>> {
        let out = PyList::empty(py);
        for d in &self.output.draws {
            for (allocator, metrics) in &d.results {
                let row = PyDict::new(py);
                row.set_item("draw", d.draw)?;
                row.set_item("scenario", &d.scenario)?;
                row.set_item("allocator", allocator)?;
                for (k, v) in &d.parameters {
                    row.set_item(format!("param_{k}"), v)?;
                }
                for (k, v) in metrics {
                    row.set_item(k, v)?;
                }
                out.append(row)?;
            }
        }
        Ok(out)
    }

    /// The statistics (per allocator, per scenario, the paired tests) as dicts.
    fn statistics<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        convert::to_python(py, &self.output.statistics)
    }

    /// The measured allocation times and wall times, one dict per draw and allocator.
    #[getter]
    fn timing<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        convert::to_python(py, &self.timing)
    }

    /// Writes the report as `hinged-quad compare` does (`campaign.json`, `timing.json`,
    /// `campaign.md`, with `plots` the figures); returns the files written.
    #[pyo3(signature = (directory, plots = false))]
    fn write(&self, directory: PathBuf, plots: bool) -> PyResult<Vec<PathBuf>> {
        write_campaign_report(&directory, &self.output, &self.timing, plots)
            .map_err(|e| pyo3::exceptions::PyOSError::new_err(e.to_string()))
    }
}

/// Flies a campaign's draws (those of `shard`, `(k, n)` 1-based or `"k/n"`, or all) with
/// every allocator on `jobs` threads, the GIL released.
#[pyfunction]
#[pyo3(signature = (campaign, shard = None, *, jobs = 1, vehicle = None, motor_time_constant = 0.02, measured_hinges = true))]
pub fn run_campaign(
    py: Python<'_>,
    campaign: &PyCampaign,
    shard: Option<&Bound<'_, PyAny>>,
    jobs: usize,
    vehicle: Option<&PyVehicle>,
    motor_time_constant: f64,
    measured_hinges: bool,
) -> PyResult<PyCampaignResult> {
    let shard = match shard {
        None => None,
        Some(s) => Some(
            match s.extract::<(usize, usize)>() {
                Ok((index, count)) => Shard::parse(&format!("{index}/{count}")),
                Err(_) => Shard::parse(&s.extract::<String>()?),
            }
            .map_err(|e| errors::campaign(py, e))?,
        ),
    };
    let cv = comparison_vehicle(py, &PyVehicle::or_experimental(vehicle))?;
    let mut settings = RunSettings::default();
    settings.simulator.motor_time_constant = motor_time_constant;
    settings.measured_hinges = measured_hinges;
    let c = &campaign.0;
    let (output, timing) = py
        .detach(|| run_campaign_rust(&cv, c, shard, &settings, jobs.max(1), &|_, _, _| {}))
        .map_err(|e| errors::campaign(py, e.to_string()))?;
    Ok(PyCampaignResult { output, timing })
}

/// Merges shards' outputs (`CampaignResult`s, `campaign.json` texts, or paths of
/// `campaign.json` files) into the unsharded campaign's output; refuses missing, duplicate
/// or foreign shards.
#[pyfunction]
pub fn merge_campaigns(
    py: Python<'_>,
    shards: Vec<Bound<'_, PyAny>>,
) -> PyResult<PyCampaignResult> {
    let mut files = Vec::new();
    let mut timing = Vec::new();
    for (k, s) in shards.iter().enumerate() {
        let text = if let Ok(r) = s.cast::<PyCampaignResult>() {
            timing.extend(r.get().timing.iter().cloned());
            campaign_json(&r.get().output)
        } else if let Some(p) = s.extract::<PathBuf>().ok().filter(|p| p.is_file()) {
            let (f, t) = read_shard(&p).map_err(|e| errors::campaign(py, e))?;
            files.push(f);
            timing.extend(t);
            continue;
        } else {
            s.extract::<String>()?
        };
        let f: ShardFile = serde_json::from_str(&text).map_err(|e| {
            errors::campaign(py, format!("input {}: not a campaign.json: {e}", k + 1))
        })?;
        files.push(f);
    }
    let output =
        merge_shards(files).map_err(|e| errors::campaign(py, format!("cannot merge: {e}")))?;
    Ok(PyCampaignResult { output, timing })
}
