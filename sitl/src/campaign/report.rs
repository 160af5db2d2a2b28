//! `summary.json` and `summary.md`, computed from the rows of `runs.csv` alone (so a local run
//! and a merge of shards give the same summary, `wall_s` aside).

use std::collections::BTreeMap;
use std::fmt::Write as _;

use serde_json::json;

use super::rows::{Table, METRICS};

/// The metrics summarised with percentiles (every metric column but the list of durations).
pub fn summarised() -> impl Iterator<Item = &'static str> {
    METRICS
        .iter()
        .copied()
        .filter(|m| *m != "crossing_durations_s")
}

/// The 95 % Wilson score interval of `k` successes in `n` trials.
pub fn wilson95(k: u64, n: u64) -> (f64, f64) {
    if n == 0 {
        return (0.0, 1.0);
    }
    let z = 1.959_963_984_540_054;
    let (n, p) = (n as f64, k as f64 / n as f64);
    let denom = 1.0 + z * z / n;
    let centre = (p + z * z / (2.0 * n)) / denom;
    let half = z * ((p * (1.0 - p) / n) + z * z / (4.0 * n * n)).sqrt() / denom;
    ((centre - half).max(0.0), (centre + half).min(1.0))
}

/// The nearest-rank percentile `p` (0..100] of sorted values.
pub fn percentile(sorted: &[f64], p: f64) -> Option<f64> {
    if sorted.is_empty() {
        return None;
    }
    let rank = ((p / 100.0) * sorted.len() as f64).ceil().max(1.0) as usize;
    sorted.get(rank.min(sorted.len()) - 1).copied()
}

/// Facts of the campaign the rows do not hold.
#[derive(Debug, Clone)]
pub struct Meta {
    /// Name.
    pub name: String,
    /// The base for people.
    pub base: String,
    /// Runs the campaign (or shard) asked for.
    pub planned: u64,
    /// Seed.
    pub seed: u64,
    /// `nominal` or `plant`.
    pub firmware_model: String,
    /// Wall-clock time [s].
    pub wall_s: f64,
    /// The output directory as the user named it (for the rerun commands).
    pub dir: String,
}

/// Failure code: the text before the first ':'.
fn code(failure: &str) -> String {
    failure.split(':').next().unwrap_or("").trim().to_string()
}

/// The runs to look at: failures first (lowest run first), then the largest hold errors.
fn worst(t: &Table) -> Vec<(u64, String)> {
    let mut out: Vec<(u64, String)> = t
        .column("failure")
        .into_iter()
        .filter(|(_, f)| !f.is_empty())
        .take(10)
        .collect();
    let key = if t.numbers("hold_error_m").iter().any(|(_, v)| v.is_some()) {
        "hold_error_m"
    } else {
        "tracking_rms_m"
    };
    let mut by: Vec<(u64, f64)> = t
        .numbers(key)
        .into_iter()
        .filter_map(|(r, v)| v.map(|v| (r, v)))
        .collect();
    by.sort_by(|a, b| b.1.total_cmp(&a.1).then(a.0.cmp(&b.0)));
    for (r, v) in by.into_iter().take(5) {
        if !out.iter().any(|(o, _)| *o == r) {
            out.push((r, format!("{key} = {v:.4}")));
        }
    }
    out
}

/// summary.json.
pub fn json(t: &Table, meta: &Meta) -> serde_json::Value {
    let runs = t.rows.len() as u64;
    let successes = t.column("success").iter().filter(|(_, s)| s == "1").count() as u64;
    let (lo, hi) = wilson95(successes, runs);
    let simulated: f64 = t.numbers("simulated_s").iter().filter_map(|x| x.1).sum();
    let mut failures = BTreeMap::new();
    for (_, f) in t.column("failure") {
        if !f.is_empty() {
            *failures.entry(code(&f)).or_insert(0u64) += 1;
        }
    }
    let mut metrics = serde_json::Map::new();
    for m in summarised() {
        let mut v: Vec<f64> = t.numbers(m).into_iter().filter_map(|x| x.1).collect();
        v.sort_by(f64::total_cmp);
        let mean = (!v.is_empty()).then(|| v.iter().sum::<f64>() / v.len() as f64);
        metrics.insert(
            m.to_string(),
            json!({
                "n": v.len(),
                "min": v.first(),
                "mean": mean,
                "p50": percentile(&v, 50.0),
                "p95": percentile(&v, 95.0),
                "p99": percentile(&v, 99.0),
                "max": v.last(),
            }),
        );
    }
    let worst: Vec<serde_json::Value> = worst(t)
        .into_iter()
        .map(|(r, why)| json!({ "run": r, "why": why, "rerun": rerun(meta, r) }))
        .collect();
    json!({
        "campaign": meta.name,
        "base": meta.base,
        "runs": runs,
        "runs_planned": meta.planned,
        "successes": successes,
        "success_rate": if runs > 0 { successes as f64 / runs as f64 } else { 0.0 },
        "success_rate_wilson95": [lo, hi],
        "seed": meta.seed,
        "firmware_model": meta.firmware_model,
        "simulated_s": simulated,
        "wall_s": meta.wall_s,
        "failures": failures,
        "metrics": metrics,
        "worst": worst,
    })
}

fn rerun(meta: &Meta, run: u64) -> String {
    // As it runs from the repository, built or not.
    format!(
        "cargo run --release -q -p sitl -- campaign --rerun {} --run {run}",
        meta.dir
    )
}

fn fmt(v: &serde_json::Value) -> String {
    v.as_f64().map_or("-".into(), |x| format!("{x:.4}"))
}

/// summary.md.
pub fn markdown(t: &Table, meta: &Meta, summary: &serde_json::Value, plots: &[String]) -> String {
    let mut o = String::new();
    let runs = summary["runs"].as_u64().unwrap_or(0);
    let k = summary["successes"].as_u64().unwrap_or(0);
    let w = &summary["success_rate_wilson95"];
    let _ = writeln!(o, "# Campaign {}\n", meta.name);
    let _ = writeln!(
        o,
        "{}; {runs} runs (of {}), seed {}, firmware model {}.\n",
        meta.base, meta.planned, meta.seed, meta.firmware_model
    );
    let _ = writeln!(
        o,
        "**Success: {k} of {runs} = {:.1} %** (95 % Wilson interval {:.1} - {:.1} %). \
         Simulated {:.0} s in {:.1} s wall.\n",
        summary["success_rate"].as_f64().unwrap_or(0.0) * 100.0,
        w[0].as_f64().unwrap_or(0.0) * 100.0,
        w[1].as_f64().unwrap_or(1.0) * 100.0,
        summary["simulated_s"].as_f64().unwrap_or(0.0),
        meta.wall_s
    );
    if let Some(f) = summary["failures"].as_object().filter(|f| !f.is_empty()) {
        let _ = writeln!(o, "| failure | runs |\n|---|---|");
        for (c, n) in f {
            let _ = writeln!(o, "| {c} | {n} |");
        }
        o.push('\n');
    }
    let _ = writeln!(
        o,
        "| metric | n | min | p50 | p95 | p99 | max |\n|---|---|---|---|---|---|---|"
    );
    for m in summarised() {
        let s = &summary["metrics"][m];
        let _ = writeln!(
            o,
            "| {m} | {} | {} | {} | {} | {} | {} |",
            s["n"],
            fmt(&s["min"]),
            fmt(&s["p50"]),
            fmt(&s["p95"]),
            fmt(&s["p99"]),
            fmt(&s["max"])
        );
    }
    let _ = writeln!(o, "\n## Worst runs\n");
    let worst = worst(t);
    if worst.is_empty() {
        let _ = writeln!(o, "None.");
    }
    for (r, why) in worst {
        let _ = writeln!(o, "- run {r}: {why}  \n  `{}`", rerun(meta, r));
    }
    if !plots.is_empty() {
        let _ = writeln!(o, "\n## Plots\n");
        for p in plots {
            let _ = writeln!(o, "- [{p}]({p})");
        }
    }
    o
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn wilson_and_percentiles() {
        // 95 of 100: 88.8 % - 97.8 % (the textbook value).
        let (lo, hi) = wilson95(95, 100);
        assert!(
            (lo - 0.8883).abs() < 1e-4 && (hi - 0.9785).abs() < 1e-4,
            "{lo} {hi}"
        );
        assert_eq!(wilson95(0, 0), (0.0, 1.0));
        let (lo, hi) = wilson95(20, 20);
        assert!(lo > 0.83 && hi == 1.0);
        let v: Vec<f64> = (1..=100).map(f64::from).collect();
        assert_eq!(percentile(&v, 50.0), Some(50.0));
        assert_eq!(percentile(&v, 99.0), Some(99.0));
        assert_eq!(percentile(&v, 100.0), Some(100.0));
        assert_eq!(percentile(&[3.0], 95.0), Some(3.0));
        assert_eq!(percentile(&[], 95.0), None);
    }
}
