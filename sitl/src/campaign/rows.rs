//! `runs.csv`: the header, one row per run, and reading rows back (for `--resume`, `--merge` and
//! the summary, which is computed from the rows so a merged campaign gets the same one). Numbers
//! are written in Rust's shortest round-trip form, so a row is byte-identical wherever it is
//! computed; an empty cell is "none" (no value). Cells never hold commas.

use std::collections::BTreeMap;

use anyhow::bail;

use super::run::RunResult;

/// The metric columns, after the drawn ones.
pub const METRICS: [&str; 12] = [
    "time_to_complete_s",
    "crossings",
    "crossing_max_s",
    "crossing_durations_s",
    "peak_tilt_deg",
    "hold_error_m",
    "tracking_rms_m",
    "z_min_m",
    "z_max_m",
    "saturated_s",
    "energy_j",
    "simulated_s",
];

/// The header: run, success, failure, the drawn columns, the metrics.
pub fn header(drawn: &[String]) -> String {
    let mut cols: Vec<&str> = vec!["run", "success", "failure"];
    cols.extend(drawn.iter().map(String::as_str));
    cols.extend(METRICS);
    cols.join(",")
}

fn num(v: f64) -> String {
    if v.is_finite() {
        format!("{v}")
    } else {
        String::new()
    }
}

fn opt(v: Option<f64>) -> String {
    v.map(num).unwrap_or_default()
}

/// A failure text as a cell: no commas, quotes or line breaks.
fn cell(s: &str) -> String {
    s.chars()
        .map(|c| match c {
            ',' => ';',
            '"' => '\'',
            '\n' | '\r' => ' ',
            c => c,
        })
        .collect()
}

/// The row of a run (no line break).
pub fn row(r: &RunResult) -> String {
    let m = &r.metrics;
    let mut cells = vec![
        r.run.to_string(),
        u8::from(r.verdict.success).to_string(),
        cell(&r.verdict.failure),
    ];
    cells.extend(r.values.iter().map(|v| num(*v)));
    let durations: Vec<String> = m.crossing_durations_s.iter().map(|d| num(*d)).collect();
    cells.extend([
        opt(m.time_to_complete_s),
        m.crossing_durations_s.len().to_string(),
        opt(m.crossing_durations_s.iter().copied().reduce(f64::max)),
        durations.join(";"),
        num(m.peak_tilt_deg),
        opt(m.hold_error_m),
        opt(m.tracking_rms_m),
        num(m.z_min_m),
        num(m.z_max_m),
        num(m.saturated_s),
        num(m.energy_j),
        num(r.simulated_s),
    ]);
    cells.join(",")
}

/// Rows read back: run index -> line.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Table {
    /// The header line.
    pub header: String,
    /// Complete rows by run.
    pub rows: BTreeMap<u64, String>,
}

impl Table {
    /// Parse `text` (a runs.csv); `origin` names it in errors. A last line without its line
    /// break (a run interrupted while writing) is dropped; a run twice is refused.
    pub fn parse(text: &str, origin: &str) -> anyhow::Result<Table> {
        let mut lines = text.split_inclusive('\n');
        let Some(header) = lines.next() else {
            bail!("{origin}: empty");
        };
        let header = header.trim_end().to_string();
        let n = header.split(',').count();
        let mut rows = BTreeMap::new();
        for (i, l) in lines.enumerate() {
            if !l.ends_with('\n') {
                break; // cut off mid-write
            }
            let l = l.trim_end();
            if l.is_empty() {
                continue;
            }
            if l.split(',').count() != n {
                bail!(
                    "{origin}:{}: {} cells, the header has {n}",
                    i + 2,
                    l.split(',').count()
                );
            }
            let Some(Ok(run)) = l.split(',').next().map(str::parse::<u64>) else {
                bail!("{origin}:{}: the first cell is not a run number", i + 2);
            };
            if rows.insert(run, l.to_string()).is_some() {
                bail!("{origin}: run {run} appears twice");
            }
        }
        Ok(Table { header, rows })
    }

    /// The whole file, rows sorted by run.
    pub fn text(&self) -> String {
        let mut out =
            String::with_capacity(self.rows.values().map(|r| r.len() + 1).sum::<usize>() + 200);
        out.push_str(&self.header);
        out.push('\n');
        for r in self.rows.values() {
            out.push_str(r);
            out.push('\n');
        }
        out
    }

    /// The column `name` of every row, as (run, cell).
    pub fn column(&self, name: &str) -> Vec<(u64, String)> {
        let Some(i) = self.header.split(',').position(|c| c == name) else {
            return Vec::new();
        };
        self.rows
            .iter()
            .map(|(run, r)| (*run, r.split(',').nth(i).unwrap_or("").to_string()))
            .collect()
    }

    /// The column `name` as numbers (None for an empty cell).
    pub fn numbers(&self, name: &str) -> Vec<(u64, Option<f64>)> {
        self.column(name)
            .into_iter()
            .map(|(r, c)| (r, c.parse::<f64>().ok().filter(|v| v.is_finite())))
            .collect()
    }

    /// The drawn columns: between `failure` and the first metric.
    pub fn drawn_columns(&self) -> Vec<String> {
        let cols: Vec<&str> = self.header.split(',').collect();
        let end = cols.len().saturating_sub(METRICS.len());
        cols.get(3..end)
            .unwrap_or(&[])
            .iter()
            .map(|s| s.to_string())
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_cut_off_last_line_is_dropped_and_duplicates_refused() {
        let t = Table::parse("run,a\n0,1\n2,3\n1,", "r").unwrap();
        assert_eq!(t.rows.len(), 2);
        assert_eq!(t.text(), "run,a\n0,1\n2,3\n");
        assert!(Table::parse("run,a\n0,1\n0,2\n", "r").is_err());
        assert!(Table::parse("run,a\n0,1,2\n", "r").is_err());
        assert_eq!(t.numbers("a"), vec![(0, Some(1.0)), (2, Some(3.0))]);
        assert_eq!(cell("a, \"b\"\n"), "a; 'b' ");
    }
}
