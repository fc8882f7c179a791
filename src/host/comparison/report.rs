//! The comparison's report: a CSV time series per run, the summary as JSON and Markdown,
//! and the figures ([`super::plots`]).
//!
//! Layout of the report directory:
//!
//! ```text
//! summary.md            the table (one row per run), the sweep, how to read it
//! summary.json          a list, one object per run (RunSummary)
//! runs/<scenario>__<allocator>.csv
//! plots/<scenario>__<allocator>_trajectory.svg, _hinges.svg, _commands.svg (figure eights)
//! plots/sweep.svg
//! ```

use std::fmt::Write as _;
use std::io;
use std::path::{Path, PathBuf};

use crate::allocation::{AllocationProblem, AllocationSettings};
use crate::configuration::Configuration;
use crate::model::VehicleModel;

use super::{margin_text, plots, Flyer, RunResult, RunSpec, RunSummary};

/// File stem of a run: `<scenario>__<allocator>[__paper][__delta<δ>]`
/// ([`crate::scenario::Scenario::name`], [`super::margin_text`]).
pub fn spec_stem(spec: &RunSpec) -> String {
    let mut stem = format!("{}__{}", spec.scenario.name(), spec.flyer.name());
    let bounds = spec.bounds_name();
    if bounds == "paper" || bounds == "mixed" {
        stem.push_str("__");
        stem.push_str(bounds);
    }
    if spec.folding_margin > 0.0 {
        stem.push_str(&format!("__delta{}", margin_text(spec.folding_margin)));
    }
    stem
}

/// File stem of a run ([`spec_stem`] of its spec).
pub fn run_stem(r: &RunResult) -> String {
    spec_stem(&r.spec)
}

/// The longest file stem accepted: with the longest suffix (`_trajectory.svg`) a name stays
/// well below the 255 bytes file systems allow.
pub const MAX_STEM_BYTES: usize = 200;

/// Refuses a plan whose runs would not each write their own files: two runs with the same
/// stem (their CSV and figures would be one), or a stem longer than [`MAX_STEM_BYTES`].
/// Checked before anything flies; the error names the runs (1-based in `plan`).
pub fn check_unique_stems(plan: &[RunSpec]) -> Result<(), String> {
    let mut seen: std::collections::BTreeMap<String, usize> = Default::default();
    for (k, spec) in plan.iter().enumerate() {
        let stem = spec_stem(spec);
        if stem.len() > MAX_STEM_BYTES {
            return Err(format!(
                "run {} would write {stem}.csv: a file name of {} bytes (at most {MAX_STEM_BYTES})",
                k + 1,
                stem.len()
            ));
        }
        if let Some(first) = seen.insert(stem.clone(), k) {
            return Err(format!(
                "runs {} and {} would both write runs/{stem}.csv: {} and {} (a figure eight's cycles are not in its name)",
                first + 1,
                k + 1,
                describe(&plan[first]),
                describe(spec)
            ));
        }
    }
    Ok(())
}

fn describe(spec: &RunSpec) -> String {
    format!("{:?} with {}", spec.scenario, spec.label())
}

/// The run's time series as CSV (header line, one row per sample; SI units, angles in deg).
pub fn run_csv(r: &RunResult) -> String {
    let mut s = String::from(
        "time_s,x_m,y_m,z_m,x_ref_m,y_ref_m,z_ref_m,yaw_deg,yaw_ref_deg,\
f_sigma_req_n,tau_x_req_nm,tau_y_req_nm,tau_z_req_nm,\
f_sigma_n,tau_x_nm,tau_y_nm,tau_z_nm,\
u1_cmd_n,u2_cmd_n,u3_cmd_n,u4_cmd_n,f1_n,f2_n,f3_n,f4_n,\
beta1_deg,beta2_deg,beta3_deg,beta4_deg,mode,status,tracked\n",
    );
    for p in &r.samples {
        let _ = write!(
            s,
            "{:.3},{:.5},{:.5},{:.5},{:.5},{:.5},{:.5},{:.3},{:.3}",
            p.time,
            p.position.x,
            p.position.y,
            p.position.z,
            p.reference.x,
            p.reference.y,
            p.reference.z,
            p.yaw.to_degrees(),
            p.yaw_reference.to_degrees()
        );
        for v in p
            .request
            .iter()
            .chain(p.achieved.iter())
            .chain(p.command.iter())
            .chain(p.thrust.iter())
        {
            let _ = write!(s, ",{v:.6}");
        }
        for b in p.hinge_deg {
            let _ = write!(s, ",{b:.4}");
        }
        // The status label lists axes with commas: joined with `+` to keep one CSV field.
        let status = p
            .status
            .map_or("none".to_string(), |s| s.to_string())
            .replace(',', "+");
        let _ = writeln!(s, ",{},{status},{}", p.mode, p.tracked as u8);
    }
    s
}

fn cm(m: f64) -> String {
    format!("{:.1}", m * 100.0)
}

/// The summary table in Markdown (one row per run).
pub fn summary_markdown_table(summaries: &[&RunSummary]) -> String {
    let mut s = String::from(
        "| scenario | allocator | pos. err. mean / max (cm) | yaw err. mean / max (deg) | thrust / folding bound active | unintended hinge: events, time, max | alloc. median / p99 (µs) | result |\n|---|---|---|---|---|---|---|---|\n",
    );
    for r in summaries {
        let _ = writeln!(
            s,
            "| {} | {} | {} / {} | {:.1} / {:.1} | {:.1} % / {:.1} % | {}, {:.2} s, {:.2}° | {:.2} / {:.2} | {} |",
            r.scenario,
            r.label(),
            cm(r.position_error_mean_m),
            cm(r.position_error_max_m),
            r.yaw_error_mean_deg,
            r.yaw_error_max_deg,
            100.0 * r.thrust_bound_active_fraction,
            100.0 * r.folding_bound_active_fraction,
            r.unintended_hinge_events,
            r.unintended_hinge_duration_s,
            r.unintended_hinge_max_deg,
            r.allocation_time_median_us,
            r.allocation_time_p99_us,
            match &r.failure {
                None => "ok".to_string(),
                Some(f) => format!("**failed**: {f}"),
            }
        );
    }
    s
}

/// Per allocator, the largest swept `ω` up to which every figure eight was tracked.
pub fn sweep_limits(summaries: &[&RunSummary]) -> Vec<(String, Option<f64>, Option<f64>)> {
    let mut labels: Vec<String> = Vec::new();
    for kind in Flyer::ALL {
        for r in summaries.iter().filter(|r| r.allocator == kind.name()) {
            if !labels.contains(&r.label()) {
                labels.push(r.label());
            }
        }
    }
    let mut out = Vec::new();
    for label in labels {
        let mut pts: Vec<(f64, bool)> = summaries
            .iter()
            .filter(|r| r.label() == label)
            .filter_map(|r| r.omega_rad_s.map(|w| (w, r.failed)))
            .collect();
        if pts.is_empty() {
            continue;
        }
        pts.sort_by(|a, b| a.0.total_cmp(&b.0));
        let mut last_ok = None;
        let mut first_fail = None;
        for (w, failed) in pts {
            if failed {
                first_fail = Some(w);
                break;
            }
            last_ok = Some(w);
        }
        out.push((label, last_ok, first_fail));
    }
    out
}

/// The whole `summary.md`.
pub fn summary_markdown(vehicle: &str, summaries: &[&RunSummary], wall_s: f64) -> String {
    let mut s = format!(
        "# hinged-quad comparison: {vehicle}\n\n{} runs in {wall_s:.1} s (wall). Simulator: five bodies, free hinges with stops, 1 ms RK4; controller at 1 kHz on the exact state.\n\n",
        summaries.len()
    );
    s.push_str(&summary_markdown_table(summaries));
    s.push_str("\nThe columns: position error of the centre of mass (cm), yaw error (deg), share of control steps with a thrust / folding bound active, unintended hinge motion (events, time off the stop, largest angle), allocation time per call (µs; measured while runs share the cores).\n");
    let limits = sweep_limits(summaries);
    if !limits.is_empty() {
        s.push_str("\n## Figure-eight sweep\n\n| allocator | tracked up to ω (rad/s) | first failure at ω |\n|---|---|---|\n");
        for (a, ok, fail) in limits {
            let f = |v: Option<f64>| v.map_or("–".to_string(), |w| format!("{w:.2}"));
            let _ = writeln!(s, "| {a} | {} | {} |", f(ok), f(fail));
        }
    }
    let transitions: Vec<_> = summaries
        .iter()
        .filter(|r| !r.transitions.is_empty())
        .collect();
    if !transitions.is_empty() {
        s.push_str("\n## Transitions (time until every arm rests on its new stop)\n\n| scenario | allocator | transitions |\n|---|---|---|\n");
        for r in transitions {
            let list: Vec<String> = r
                .transitions
                .iter()
                .map(|t| {
                    let settled = match t.arms_settled_after_s {
                        Some(d) => format!("{d:.2} s"),
                        None => "not settled in its window".into(),
                    };
                    let staying = if t.staying_arms_max_deg > 0.0 {
                        format!(
                            " (arms meant to stay moved up to {:.1}°)",
                            t.staying_arms_max_deg
                        )
                    } else {
                        String::new()
                    };
                    format!(
                        "{} at {:.2} s: {settled}{staying}",
                        t.name, t.commanded_at_s
                    )
                })
                .collect();
            let _ = writeln!(
                s,
                "| {} | {} | {} |",
                r.scenario,
                r.label(),
                list.join("; ")
            );
        }
    }
    s.push_str(
        "\n## How to read it\n\n\
- Position error: centre of mass to reference; yaw error: heading to target (wrapped). Both over the tracked part of a run (sustained configurations outside transitions; the gap only before the fold).\n\
- Bound active: fraction of control steps where a thrust bound (resp. folding bound) is active at the allocator's output; for `pinv` where it clips (resp. violates a folding bound).\n\
- Unintended hinge motion: an arm more than 0.01° off the stop its configuration puts it on, outside a transition. With the bounds enforced there should be none; `pinv` shows what happens without them.\n\
- `conventional`: hinges welded, hierarchical clamp without folding bounds — the paper's baseline (figure eights only).\n\
- The paper's figure-eight errors (sec:figEight): ω = 2.25: 16.6 / 24.6 cm and 8.7 / 23.2° hinged, 16.7 / 25.3 cm and 9.1 / 23.5° conventional; ω = 2.75: 19.2 / 27.7 cm, 10.3 / 29.4° vs 19.1 / 28.2 cm, 10.0 / 26.9°.\n",
    );
    s
}

/// What was written.
#[derive(Clone, Debug, Default)]
pub struct ReportFiles {
    /// Every file written.
    pub files: Vec<PathBuf>,
}

fn write(files: &mut ReportFiles, path: PathBuf, text: &str) -> io::Result<()> {
    std::fs::write(&path, text)
        .map_err(|e| io::Error::new(e.kind(), format!("{}: {e}", path.display())))?;
    files.files.push(path);
    Ok(())
}

/// Writes the report of `results` into `dir` (created if needed).
pub fn write_report(
    dir: &Path,
    vehicle: &str,
    model: &VehicleModel<f64>,
    results: &[RunResult],
    wall_s: f64,
    with_plots: bool,
) -> io::Result<ReportFiles> {
    let mut files = ReportFiles::default();
    let runs_dir = dir.join("runs");
    let plots_dir = dir.join("plots");
    std::fs::create_dir_all(&runs_dir)?;
    if with_plots {
        std::fs::create_dir_all(&plots_dir)?;
    }
    let summaries: Vec<&RunSummary> = results.iter().map(|r| &r.summary).collect();
    let json = serde_json::to_string_pretty(&summaries).map_err(io::Error::other)?;
    write(&mut files, dir.join("summary.json"), &json)?;
    write(
        &mut files,
        dir.join("summary.md"),
        &summary_markdown(vehicle, &summaries, wall_s),
    )?;
    let unfolded = AllocationProblem::new(
        model,
        Configuration::Unfolded,
        &AllocationSettings::default(),
    )
    .ok();
    for r in results {
        let stem = run_stem(r);
        write(
            &mut files,
            runs_dir.join(format!("{stem}.csv")),
            &run_csv(r),
        )?;
        if with_plots {
            write(
                &mut files,
                plots_dir.join(format!("{stem}_trajectory.svg")),
                &plots::trajectory_svg(r),
            )?;
            write(
                &mut files,
                plots_dir.join(format!("{stem}_hinges.svg")),
                &plots::hinges_svg(r),
            )?;
            if let (Some(p), true) = (&unfolded, r.spec.scenario.omega().is_some()) {
                write(
                    &mut files,
                    plots_dir.join(format!("{stem}_commands.svg")),
                    &plots::commands_svg(r, p),
                )?;
            }
        }
    }
    if with_plots {
        let sweep: Vec<&RunResult> = results
            .iter()
            .filter(|r| r.spec.scenario.omega().is_some())
            .collect();
        if !sweep.is_empty() {
            write(
                &mut files,
                plots_dir.join("sweep.svg"),
                &plots::sweep_svg(&sweep),
            )?;
        }
    }
    Ok(files)
}
