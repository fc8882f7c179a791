//! The report of a campaign: `campaign.json` (deterministic: the campaign, the statistics,
//! every draw's record), `timing.json` (measured allocation and wall times), `campaign.md`
//! (the summary: distributions per allocator, per scenario, and the significant paired
//! differences in words) and the figures under `plots/` (per-metric CDFs per allocator, and
//! the CDFs of the paired differences).

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use super::{CampaignOutput, PairedDifference, ShardFile, TimingRecord, METRICS};
use crate::svg::{figure_svg, line, Panel};

/// Colours of the allocators in the figures, in campaign order.
const COLORS: [&str; 6] = [
    "#1f77b4", "#d62728", "#2ca02c", "#9467bd", "#ff7f0e", "#8c564b",
];

/// The metrics the figures and the summary table show.
const SHOWN: [&str; 8] = [
    "position_error_mean_m",
    "position_error_max_m",
    "yaw_error_mean_deg",
    "yaw_error_max_deg",
    "settling_time_s",
    "unintended_hinge_max_deg",
    "thrust_bound_active_fraction",
    "folding_bound_active_fraction",
];

/// `campaign.json` as written (pretty JSON, newline at the end).
pub fn campaign_json(output: &CampaignOutput) -> String {
    let mut s =
        serde_json::to_string_pretty(output).unwrap_or_else(|e| format!("{{\"error\": \"{e}\"}}"));
    s.push('\n');
    s
}

/// Reads a `campaign.json` (and the `timing.json` beside it, if any) for [`super::merge`].
pub fn read_shard(path: &Path) -> Result<(ShardFile, Vec<TimingRecord>), String> {
    let text = std::fs::read_to_string(path).map_err(|e| format!("{}: {e}", path.display()))?;
    let shard: ShardFile =
        serde_json::from_str(&text).map_err(|e| format!("{}: {e}", path.display()))?;
    let timing_path = path.with_file_name("timing.json");
    let timing = match std::fs::read_to_string(&timing_path) {
        Ok(t) => {
            serde_json::from_str::<TimingFile>(&t)
                .map_err(|e| format!("{}: {e}", timing_path.display()))?
                .runs
        }
        Err(_) => Vec::new(),
    };
    Ok((shard, timing))
}

#[derive(serde::Serialize, serde::Deserialize)]
struct TimingFile {
    /// Per allocator: median of the runs' median allocation times, µs, and total wall time.
    allocators: std::collections::BTreeMap<String, (f64, f64)>,
    runs: Vec<TimingRecord>,
}

fn fmt(v: f64) -> String {
    if v == 0.0 {
        "0".into()
    } else if v.abs() >= 100.0 {
        format!("{v:.0}")
    } else if v.abs() >= 1.0 {
        format!("{v:.2}")
    } else {
        format!("{v:.3}")
    }
}

fn finding(p: &PairedDifference) -> String {
    let lower = p.lower.as_deref().unwrap_or("neither");
    let other = if lower == p.a { &p.b } else { &p.a };
    let verdict = if p.better.is_some() {
        format!("{lower} better than {other}")
    } else {
        format!("lower for {lower} than for {other}")
    };
    format!(
        "- **{}** ({}): {verdict}; median of {} − {} = {}, mean {}, {} of {} pairs differ, p = {:.1e}",
        p.metric,
        p.scenario,
        p.a,
        p.b,
        fmt(p.median_difference),
        fmt(p.mean_difference),
        p.nonzero,
        p.pairs,
        p.p_value
    )
}

/// `campaign.md`: the campaign, the distributions per allocator (pooled and per scenario)
/// and the significant paired differences.
pub fn campaign_markdown(output: &CampaignOutput, timing: &[TimingRecord]) -> String {
    let c = &output.campaign;
    let st = &output.statistics;
    let mut s = String::new();
    let _ = writeln!(s, "# Campaign `{}` on {}\n", c.name, output.vehicle);
    let _ = writeln!(
        s,
        "{} draws (seed {}), {} scenarios flown in turn, allocators {}; bounds {}, δ = {} N m.{}\n",
        output.runs,
        c.seed,
        c.scenario.len(),
        c.allocators.join(", "),
        c.bounds,
        c.folding_margin_nm,
        output.shard.map_or(String::new(), |sh| format!(
            " **Shard {}/{}** (merge the shards for the campaign).",
            sh.index, sh.count
        ))
    );
    let _ = writeln!(s, "## Pooled over every scenario (median / p95 / worst)\n");
    let _ = write!(s, "| allocator | runs | lost tracking | hinge motion |");
    for m in SHOWN {
        let _ = write!(s, " {m} |");
    }
    let _ = writeln!(s);
    let _ = writeln!(s, "|---|---|---|---|{}", "---|".repeat(SHOWN.len()));
    let table_rows = |s: &mut String,
                      stats: &std::collections::BTreeMap<String, super::AllocatorStatistics>,
                      first: &str| {
        for (a, x) in stats {
            let _ = write!(
                s,
                "| {first}{a} | {} | {:.1} % | {:.1} % |",
                x.runs,
                100.0 * x.lost_tracking_share,
                100.0 * x.unintended_hinge_motion_share
            );
            for m in SHOWN {
                match x.metrics.get(m) {
                    Some(q) => {
                        let _ = write!(
                            s,
                            " {} / {} / {} |",
                            fmt(q.median),
                            fmt(q.p95),
                            fmt(q.worst)
                        );
                    }
                    None => s.push_str(" – |"),
                }
            }
            let _ = writeln!(s);
        }
    };
    table_rows(&mut s, &st.allocators, "");
    let _ = writeln!(s, "\n## Per scenario\n");
    let _ = write!(
        s,
        "| scenario / allocator | runs | lost tracking | hinge motion |"
    );
    for m in SHOWN {
        let _ = write!(s, " {m} |");
    }
    let _ = writeln!(s);
    let _ = writeln!(s, "|---|---|---|---|{}", "---|".repeat(SHOWN.len()));
    for (sc, stats) in &st.by_scenario {
        table_rows(&mut s, stats, &format!("{sc} / "));
    }
    let _ = writeln!(s, "\n## Where the allocators differ\n");
    let _ = writeln!(s, "{}.\n", st.significance);
    let mut significant: Vec<&PairedDifference> =
        st.paired.iter().filter(|p| p.significant).collect();
    significant.sort_by(|x, y| x.p_value.total_cmp(&y.p_value));
    if significant.is_empty() {
        let _ = writeln!(
            s,
            "No metric differs significantly between the allocators on these draws."
        );
    }
    let (pooled, per): (Vec<&PairedDifference>, Vec<&PairedDifference>) =
        significant.iter().partition(|p| p.scenario == "all");
    if !pooled.is_empty() {
        let _ = writeln!(
            s,
            "Pooled over the scenarios:
"
        );
        for p in &pooled {
            let _ = writeln!(s, "{}", finding(p));
        }
    }
    if !per.is_empty() {
        let _ = writeln!(
            s,
            "
Per scenario:
"
        );
        for p in &per {
            let _ = writeln!(s, "{}", finding(p));
        }
    }
    if !timing.is_empty() {
        let _ = writeln!(
            s,
            "\n## Allocation time (measured, not part of `campaign.json`)\n"
        );
        let _ = writeln!(
            s,
            "| allocator | median of the runs' medians (µs) | median of the runs' p99 (µs) |"
        );
        let _ = writeln!(s, "|---|---|---|");
        for (a, (med, p99)) in timing_summary(timing) {
            let _ = writeln!(s, "| {a} | {med:.3} | {p99:.3} |");
        }
    }
    let _ = writeln!(s, "\nMetrics:\n");
    for (m, what) in METRICS {
        let _ = writeln!(s, "- `{m}`: {what}");
    }
    s
}

fn timing_summary(timing: &[TimingRecord]) -> std::collections::BTreeMap<String, (f64, f64)> {
    let mut by: std::collections::BTreeMap<String, (Vec<f64>, Vec<f64>)> = Default::default();
    for t in timing {
        let e = by.entry(t.allocator.clone()).or_default();
        e.0.push(t.allocation_time_median_us);
        e.1.push(t.allocation_time_p99_us);
    }
    by.into_iter()
        .map(|(a, (m, p))| {
            (
                a,
                (
                    super::statistics::summarise(&m).median,
                    super::statistics::summarise(&p).median,
                ),
            )
        })
        .collect()
}

fn cdf(mut values: Vec<f64>) -> Vec<(f64, f64)> {
    values.retain(|v| v.is_finite());
    values.sort_by(f64::total_cmp);
    let n = values.len().max(1) as f64;
    values
        .iter()
        .enumerate()
        .map(|(k, v)| (*v, (k + 1) as f64 / n))
        .collect()
}

/// The distributions: one panel per shown metric, the CDF of each allocator's values
/// pooled over the draws.
pub fn distributions_svg(output: &CampaignOutput) -> String {
    let order = super::allocator_labels(&output.campaign, &output.draws);
    let labels: Vec<&String> = order.iter().collect();
    let panels: Vec<Panel> = SHOWN
        .iter()
        .map(|m| Panel {
            title: (*m).into(),
            x_label: (*m).into(),
            y_label: "share of runs ≤ x".into(),
            series: labels
                .iter()
                .enumerate()
                .map(|(k, a)| {
                    let values = output
                        .draws
                        .iter()
                        .filter_map(|d| d.results.get(*a)?.get(*m).copied())
                        .collect();
                    line(cdf(values), COLORS[k % COLORS.len()], None, a)
                })
                .collect(),
            legend_at_left: false,
            ..Panel::default()
        })
        .collect();
    figure_svg(
        &format!(
            "campaign {}: distributions per allocator ({} draws)",
            output.campaign.name, output.runs
        ),
        &panels,
        2,
    )
}

/// The paired differences: per shown metric, the CDF of `a − b` over the draws for every
/// pair.
pub fn paired_svg(output: &CampaignOutput) -> String {
    let order = super::allocator_labels(&output.campaign, &output.draws);
    let labels: Vec<&String> = order.iter().collect();
    let mut pairs = Vec::new();
    for (i, a) in labels.iter().enumerate() {
        for b in labels.iter().skip(i + 1) {
            pairs.push((*a, *b));
        }
    }
    let panels: Vec<Panel> = SHOWN
        .iter()
        .map(|m| Panel {
            title: format!("{m}: a − b on the same draw"),
            x_label: "difference".into(),
            y_label: "share of draws ≤ x".into(),
            series: pairs
                .iter()
                .enumerate()
                .map(|(k, (a, b))| {
                    let values = output
                        .draws
                        .iter()
                        .filter_map(|d| {
                            Some(d.results.get(*a)?.get(*m)? - d.results.get(*b)?.get(*m)?)
                        })
                        .collect();
                    line(
                        cdf(values),
                        COLORS[k % COLORS.len()],
                        None,
                        &format!("{a} − {b}"),
                    )
                })
                .collect(),
            ..Panel::default()
        })
        .collect();
    figure_svg(
        &format!("campaign {}: paired differences", output.campaign.name),
        &panels,
        2,
    )
}

/// Writes the report into `dir` (created); returns the files written.
pub fn write_campaign_report(
    dir: &Path,
    output: &CampaignOutput,
    timing: &[TimingRecord],
    plots: bool,
) -> std::io::Result<Vec<PathBuf>> {
    std::fs::create_dir_all(dir)?;
    let mut files = Vec::new();
    let mut write = |name: &str, text: String| -> std::io::Result<()> {
        let p = dir.join(name);
        if let Some(parent) = p.parent() {
            std::fs::create_dir_all(parent)?;
        }
        std::fs::write(&p, text)?;
        files.push(p);
        Ok(())
    };
    write("campaign.json", campaign_json(output))?;
    let mut sorted = timing.to_vec();
    sorted.sort_by(|a, b| (a.draw, &a.allocator).cmp(&(b.draw, &b.allocator)));
    let timing_file = TimingFile {
        allocators: timing_summary(&sorted),
        runs: sorted.clone(),
    };
    write(
        "timing.json",
        serde_json::to_string_pretty(&timing_file).unwrap_or_default() + "\n",
    )?;
    write("campaign.md", campaign_markdown(output, &sorted))?;
    if plots {
        write(
            "plots/campaign_distributions.svg",
            distributions_svg(output),
        )?;
        write("plots/campaign_paired.svg", paired_svg(output))?;
    }
    Ok(files)
}
