//! The campaign's PNGs, from the rows of runs.csv, in the style of [`crate::plot`] (plotters'
//! bitmap backend, the bundled DejaVu Sans): a histogram of each key metric, the success rate
//! against each dispersed value (ten equal-width bins), and the dispersed values ranked by their
//! Spearman rank correlation with the hold error (the tracking RMS when no run has a hold).

use std::path::{Path, PathBuf};

use anyhow::anyhow;
use plotters::prelude::*;

use super::rows::Table;
use crate::plot::{ensure_font, C, FAMILY};

/// The metrics drawn as histograms.
pub const HISTOGRAMS: [&str; 8] = [
    "time_to_complete_s",
    "peak_tilt_deg",
    "hold_error_m",
    "tracking_rms_m",
    "z_min_m",
    "crossing_max_s",
    "saturated_s",
    "energy_j",
];

const SIZE: (u32, u32) = (800, 500);

fn err<E: std::fmt::Display>(e: E) -> anyhow::Error {
    anyhow!("plot: {e}")
}

/// Ranks with ties averaged (1-based).
fn ranks(v: &[f64]) -> Vec<f64> {
    let mut idx: Vec<usize> = (0..v.len()).collect();
    idx.sort_by(|a, b| v[*a].total_cmp(&v[*b]));
    let mut r = vec![0.0; v.len()];
    let mut i = 0;
    while i < idx.len() {
        let mut j = i;
        while j + 1 < idx.len() && v[idx[j + 1]] == v[idx[i]] {
            j += 1;
        }
        let avg = (i + j) as f64 / 2.0 + 1.0;
        for k in &idx[i..=j] {
            r[*k] = avg;
        }
        i = j + 1;
    }
    r
}

/// Spearman's rank correlation of paired values (None if either is constant or < 3 pairs).
pub fn spearman(x: &[f64], y: &[f64]) -> Option<f64> {
    if x.len() < 3 || x.len() != y.len() {
        return None;
    }
    let (rx, ry) = (ranks(x), ranks(y));
    let n = rx.len() as f64;
    let (mx, my) = (rx.iter().sum::<f64>() / n, ry.iter().sum::<f64>() / n);
    let (mut sxy, mut sxx, mut syy) = (0.0, 0.0, 0.0);
    for (a, b) in rx.iter().zip(&ry) {
        sxy += (a - mx) * (b - my);
        sxx += (a - mx).powi(2);
        syy += (b - my).powi(2);
    }
    (sxx > 0.0 && syy > 0.0).then(|| sxy / (sxx * syy).sqrt())
}

/// The correlation plot's metric: hold error, or tracking RMS when no run has one.
pub fn correlated_metric(t: &Table) -> &'static str {
    if t.numbers("hold_error_m").iter().any(|(_, v)| v.is_some()) {
        "hold_error_m"
    } else {
        "tracking_rms_m"
    }
}

/// The dispersed columns by |rho| with `metric`, largest first.
pub fn correlations(t: &Table, metric: &str) -> Vec<(String, f64)> {
    let m = t.numbers(metric);
    let mut out = Vec::new();
    for c in t.drawn_columns() {
        let (mut x, mut y) = (Vec::new(), Vec::new());
        for ((_, a), (_, b)) in t.numbers(&c).iter().zip(&m) {
            if let (Some(a), Some(b)) = (a, b) {
                x.push(*a);
                y.push(*b);
            }
        }
        if let Some(rho) = spearman(&x, &y) {
            out.push((c, rho));
        }
    }
    out.sort_by(|a, b| b.1.abs().total_cmp(&a.1.abs()).then(a.0.cmp(&b.0)));
    out
}

fn file_name(s: &str) -> String {
    s.chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || c == '_' || c == '.' {
                c
            } else {
                '-'
            }
        })
        .collect::<String>()
        .replace("--", "-")
        .trim_matches('-')
        .to_string()
}

fn bounds(v: &[f64]) -> (f64, f64) {
    let lo = v.iter().copied().fold(f64::INFINITY, f64::min);
    let hi = v.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    if hi > lo {
        (lo, hi)
    } else {
        (lo - 0.5, lo + 0.5)
    }
}

/// A column's name as an axis label: words and its unit, `time_to_complete_s` -> "time to
/// complete [s]", `plant.vehicle.mass_kg` -> "vehicle mass [kg]",
/// `plant.environment.current_enu_m_s.speed` -> "environment current speed [m/s]",
/// `params.SMC_WZ_LAM` -> "parameter SMC_WZ_LAM" (firmware names are kept as they are).
pub fn axis_label(column: &str) -> String {
    if let Some(name) = column.strip_prefix("params.") {
        return format!("parameter {name}");
    }
    let column = column.strip_prefix("plant.").unwrap_or(column);
    // A drawn vector's part: the vector's unit goes with its speed, the part's own otherwise.
    if let Some((vector, part)) = column.rsplit_once('.') {
        if !vector.contains('[') && (part == "speed" || unit_of(part).is_some()) {
            let (stem, unit) = unit_of(vector).unwrap_or((vector, ""));
            let stem = stem.strip_suffix("_enu").unwrap_or(stem);
            let (part, unit) = match unit_of(part) {
                Some((p, u)) => (p, u),
                None => (part, unit),
            };
            let words = format!("{stem} {part}").replace(['_', '.'], " ");
            return match unit {
                "" => words,
                u => format!("{words} [{u}]"),
            };
        }
    }
    let (base, index) = match column.find('[') {
        Some(i) => (&column[..i], &column[i..]),
        None => (column, ""),
    };
    match unit_of(base) {
        Some((stem, unit)) => format!("{}{index} [{unit}]", stem.replace(['_', '.'], " ")),
        None => format!("{}{index}", base.replace(['_', '.'], " ")),
    }
}

/// A name's unit suffix: `mass_kg` -> ("mass", "kg").
fn unit_of(name: &str) -> Option<(&str, &'static str)> {
    const UNITS: [(&str, &str); 12] = [
        ("_kg_m3", "kg/m^3"),
        ("_m_s2", "m/s^2"),
        ("_m_s", "m/s"),
        ("_rad_s", "rad/s"),
        ("_m3", "m^3"),
        ("_deg", "deg"),
        ("_rad", "rad"),
        ("_kg", "kg"),
        ("_hz", "Hz"),
        ("_j", "J"),
        ("_m", "m"),
        ("_s", "s"),
    ];
    UNITS
        .iter()
        .find_map(|(suffix, unit)| name.strip_suffix(suffix).map(|stem| (stem, *unit)))
}

/// Counts of `v` in `bins` equal-width bins over its bounds.
pub fn histogram_counts(v: &[f64], bins: usize) -> (f64, f64, Vec<u32>) {
    let (lo, hi) = bounds(v);
    let w = (hi - lo) / bins as f64;
    let mut counts = vec![0u32; bins];
    for x in v {
        let i = (((x - lo) / w) as usize).min(bins - 1);
        counts[i] += 1;
    }
    (lo, hi, counts)
}

/// Success rate per bin of `x` (None for a bin no run fell in: no data, not 0 %).
pub fn success_bins(x: &[f64], ok: &[bool], bins: usize) -> (f64, f64, Vec<Option<f64>>) {
    let (lo, hi) = bounds(x);
    let w = (hi - lo) / bins as f64;
    let mut n = vec![(0u32, 0u32); bins];
    for (v, s) in x.iter().zip(ok) {
        let i = (((v - lo) / w) as usize).min(bins - 1);
        n[i].0 += 1;
        n[i].1 += u32::from(*s);
    }
    let rates = n
        .iter()
        .map(|&(all, good)| (all > 0).then(|| f64::from(good) / f64::from(all)))
        .collect();
    (lo, hi, rates)
}

/// Top of a count axis and how many labels it takes: whole numbers only, at most 10.
fn count_axis(max_count: u32) -> (f64, usize) {
    let top = (f64::from(max_count.max(1)) * 1.1).ceil();
    (top, (top as usize + 1).min(10))
}

fn histogram(path: &Path, column: &str, v: &[f64]) -> anyhow::Result<()> {
    let bins = 20usize;
    let (lo, hi, counts) = histogram_counts(v, bins);
    let w = (hi - lo) / bins as f64;
    let (top, y_labels) = count_axis(counts.iter().copied().max().unwrap_or(1));
    let title = format!("{}: {} runs", axis_label(column), v.len());
    let root = BitMapBackend::new(path, SIZE).into_drawing_area();
    root.fill(&WHITE).map_err(err)?;
    let mut chart = ChartBuilder::on(&root)
        .caption(title, (FAMILY, 20))
        .margin(12)
        .x_label_area_size(40)
        .y_label_area_size(56)
        .build_cartesian_2d(lo..hi, 0.0..top)
        .map_err(err)?;
    chart
        .configure_mesh()
        .x_desc(axis_label(column))
        .y_desc("runs per bin")
        .y_labels(y_labels)
        .y_label_formatter(&|y| format!("{y:.0}"))
        .max_light_lines(1)
        .label_style((FAMILY, 13))
        .draw()
        .map_err(err)?;
    chart
        .draw_series(counts.iter().enumerate().map(|(i, c)| {
            let x0 = lo + i as f64 * w;
            Rectangle::new([(x0, 0.0), (x0 + w, f64::from(*c))], C[0].mix(0.8).filled())
        }))
        .map_err(err)?;
    root.present().map_err(err)?;
    Ok(())
}

fn success_vs(path: &Path, column: &str, x: &[f64], ok: &[bool]) -> anyhow::Result<()> {
    let bins = 10usize;
    let (lo, hi, rates) = success_bins(x, ok, bins);
    let w = (hi - lo) / bins as f64;
    let root = BitMapBackend::new(path, SIZE).into_drawing_area();
    root.fill(&WHITE).map_err(err)?;
    let mut chart = ChartBuilder::on(&root)
        .caption(
            format!("success rate against {}", axis_label(column)),
            (FAMILY, 20),
        )
        .margin(12)
        .x_label_area_size(40)
        .y_label_area_size(56)
        .build_cartesian_2d(lo..hi, 0.0..1.05)
        .map_err(err)?;
    chart
        .configure_mesh()
        .x_desc(axis_label(column))
        .y_desc("success rate [%] (bars: bins; grey: no runs)")
        .y_label_formatter(&|y| format!("{:.0}", y * 100.0))
        .max_light_lines(1)
        .label_style((FAMILY, 13))
        .draw()
        .map_err(err)?;
    chart
        .draw_series(rates.iter().enumerate().map(|(i, r)| {
            let x0 = lo + i as f64 * w;
            match r {
                Some(rate) => {
                    Rectangle::new([(x0, 0.0), (x0 + w * 0.95, *rate)], C[2].mix(0.8).filled())
                }
                // No run in this bin: no data, drawn as a light band, not as 0 %.
                None => Rectangle::new(
                    [(x0, 0.0), (x0 + w * 0.95, 1.05)],
                    RGBColor(200, 200, 200).mix(0.35).filled(),
                ),
            }
        }))
        .map_err(err)?;
    // each run as a tick at 0 (failed) or 1 (succeeded)
    chart
        .draw_series(x.iter().zip(ok).map(|(v, s)| {
            Circle::new(
                (*v, if *s { 1.0 } else { 0.0 }),
                2,
                C[if *s { 0 } else { 1 }].filled(),
            )
        }))
        .map_err(err)?;
    root.present().map_err(err)?;
    Ok(())
}

fn correlation_plot(path: &Path, metric: &str, rho: &[(String, f64)]) -> anyhow::Result<()> {
    let n = rho.len().max(1);
    let root = BitMapBackend::new(path, (900, 120 + 40 * n as u32)).into_drawing_area();
    root.fill(&WHITE).map_err(err)?;
    // One segment per column, the strongest at the top.
    let mut chart = ChartBuilder::on(&root)
        .caption(
            format!("Spearman rank correlation with {metric}"),
            (FAMILY, 20),
        )
        .margin(12)
        .x_label_area_size(40)
        .y_label_area_size(300)
        // (0..n - 1).into_segmented() has the n segments 0..=n - 1.
        .build_cartesian_2d(-1.0..1.0, (0..n - 1).into_segmented())
        .map_err(err)?;
    let labels: Vec<String> = rho.iter().map(|(c, _)| axis_label(c)).collect();
    chart
        .configure_mesh()
        .x_desc("Spearman rho (-1 to 1)")
        .y_labels(n)
        .y_label_formatter(&|y| match y {
            SegmentValue::CenterOf(i) if *i < n => labels[n - 1 - i].clone(),
            _ => String::new(),
        })
        .max_light_lines(1)
        .label_style((FAMILY, 13))
        .draw()
        .map_err(err)?;
    chart
        .draw_series(rho.iter().enumerate().map(|(i, (_, r))| {
            let y = n - i - 1;
            let color = if *r >= 0.0 { C[1] } else { C[0] };
            Rectangle::new(
                [
                    (0.0, SegmentValue::Exact(y)),
                    (*r, SegmentValue::Exact(y + 1)),
                ],
                color.mix(0.8).filled(),
            )
        }))
        .map_err(err)?;
    root.present().map_err(err)?;
    Ok(())
}

/// Draw every plot of the rows `t` into `dir`; returns the files' names (relative to `dir`).
pub fn plot_all(t: &Table, dir: &Path) -> anyhow::Result<Vec<String>> {
    ensure_font()?;
    let mut files: Vec<PathBuf> = Vec::new();
    for m in HISTOGRAMS {
        let v: Vec<f64> = t.numbers(m).into_iter().filter_map(|x| x.1).collect();
        if v.is_empty() {
            continue;
        }
        let f = dir.join(format!("hist-{}.png", file_name(m)));
        histogram(&f, m, &v)?;
        files.push(f);
    }
    let ok: Vec<(u64, bool)> = t
        .column("success")
        .into_iter()
        .map(|(r, s)| (r, s == "1"))
        .collect();
    for c in t.drawn_columns() {
        let (mut x, mut s) = (Vec::new(), Vec::new());
        for ((_, v), (_, good)) in t.numbers(&c).iter().zip(&ok) {
            if let Some(v) = v {
                x.push(*v);
                s.push(*good);
            }
        }
        if x.is_empty() || x.iter().all(|v| *v == x[0]) {
            continue; // a fixed value: nothing to see
        }
        let f = dir.join(format!("success-vs-{}.png", file_name(&c)));
        success_vs(&f, &c, &x, &s)?;
        files.push(f);
    }
    let metric = correlated_metric(t);
    let rho: Vec<(String, f64)> = correlations(t, metric).into_iter().take(10).collect();
    if !rho.is_empty() {
        let f = dir.join(format!("correlation-{metric}.png"));
        correlation_plot(&f, &axis_label(metric), &rho)?;
        files.push(f);
    }
    Ok(files
        .iter()
        .filter_map(|f| f.file_name().map(|n| n.to_string_lossy().into_owned()))
        .collect())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn axis_labels_counts_and_empty_bins() {
        assert_eq!(axis_label("time_to_complete_s"), "time to complete [s]");
        assert_eq!(axis_label("plant.vehicle.mass_kg"), "vehicle mass [kg]");
        assert_eq!(
            axis_label("start.position_enu_m[0]"),
            "start position enu[0] [m]"
        );
        assert_eq!(
            axis_label("plant.environment.current_enu_m_s.speed"),
            "environment current speed [m/s]"
        );
        assert_eq!(
            axis_label("plant.environment.current_enu_m_s.toward_deg"),
            "environment current toward [deg]"
        );
        assert_eq!(axis_label("params.SMC_WZ_LAM"), "parameter SMC_WZ_LAM");
        assert_eq!(
            axis_label("plant.medium.rho_water_kg_m3"),
            "medium rho water [kg/m^3]"
        );
        assert_eq!(axis_label("peak_tilt_deg"), "peak tilt [deg]");
        assert_eq!(axis_label("success"), "success");
        // Counts: every value in a bin, whole-number axis.
        let v = [0.0, 0.1, 0.1, 0.9, 1.0];
        let (lo, hi, counts) = histogram_counts(&v, 4);
        assert_eq!((lo, hi), (0.0, 1.0));
        assert_eq!(counts, vec![3, 0, 0, 2]);
        assert_eq!(count_axis(3), (4.0, 5));
        assert_eq!(count_axis(700), (771.0, 10)); // 770.000...1 in f64, rounded up
                                                  // A bin without runs is no data, not 0 % success.
        let (_, _, rates) = success_bins(&v, &[true, false, true, false, false], 4);
        assert_eq!(rates, vec![Some(2.0 / 3.0), None, None, Some(0.0)]);
    }

    #[test]
    fn spearman_ranks_monotone_and_reversed_relations() {
        let x = [1.0, 2.0, 3.0, 4.0, 5.0];
        assert_eq!(spearman(&x, &[1.0, 4.0, 9.0, 16.0, 25.0]), Some(1.0));
        assert_eq!(spearman(&x, &[5.0, 4.0, 3.0, 2.0, 1.0]), Some(-1.0));
        assert_eq!(spearman(&x, &[1.0; 5]), None);
        assert_eq!(ranks(&[2.0, 1.0, 2.0]), vec![2.5, 1.0, 2.5]);
        assert_eq!(file_name("plant.vehicle.mass_kg"), "plant.vehicle.mass_kg");
        assert_eq!(
            file_name("start.position_enu_m[0]"),
            "start.position_enu_m-0"
        );
    }
}
