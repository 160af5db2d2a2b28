//! `sitl param-table`: the firmware's parameter table (`firmware_core::params`, the one table) as
//! text, as JSON for scripts and the flight tests (`tests/fw_table.py`), as the markdown tables of
//! `docs/mavlink.md` (`--update-doc` rewrites them in place; a test fails while they are stale),
//! or as `params/controller.toml`.

use std::fmt::Write as _;
use std::path::PathBuf;

use anyhow::Context;
use firmware_core::params::{Group, Param, ParamDef, ParamKind, COUNT};

/// What `sitl param-table` prints.
#[derive(clap::ValueEnum, Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Format {
    /// One aligned line per parameter.
    #[default]
    Text,
    /// `{"count": N, "params": [{"index", "name", "group", "kind", "default", "min", "max",
    /// "unit", "doc"}, ...]}`, in index order.
    Json,
    /// The markdown table of each group, between the markers `--update-doc` looks for.
    Markdown,
    /// The content of `params/controller.toml` (the control group's defaults).
    ControllerToml,
}

/// Arguments of `sitl param-table`.
#[derive(clap::Args, Debug)]
pub struct ParamTableArgs {
    /// Output format.
    #[arg(long, value_enum, default_value_t = Format::Text)]
    pub format: Format,
    /// Instead of printing, rewrite the generated tables of this markdown file in place: the
    /// lines between `<!-- param-table GROUP -->` and `<!-- /param-table -->`.
    #[arg(long, value_name = "FILE")]
    pub update_doc: Option<PathBuf>,
}

/// `sitl param-table`.
pub fn main(args: ParamTableArgs) -> anyhow::Result<()> {
    if let Some(path) = &args.update_doc {
        let text = std::fs::read_to_string(path)
            .with_context(|| format!("{}: cannot read", path.display()))?;
        let new = update_doc(&text).with_context(|| path.display().to_string())?;
        if new != text {
            std::fs::write(path, new)
                .with_context(|| format!("{}: cannot write", path.display()))?;
        }
        return Ok(());
    }
    let out = match args.format {
        Format::Text => text(),
        Format::Json => json(),
        Format::Markdown => Group::ALL
            .iter()
            .map(|g| format!("{}\n{}{END_MARKER}\n", begin_marker(*g), markdown(*g)))
            .collect::<Vec<_>>()
            .join("\n"),
        Format::ControllerToml => crate::bridge::controller_toml_from_table(),
    };
    print!("{out}");
    Ok(())
}

/// A value as the docs and the text listing show it: whole numbers for INT32, the shortest text
/// that reads back as the same f32 for REAL32 (exponent form below 1e-3).
pub fn format_value(kind: ParamKind, v: f32) -> String {
    match kind {
        ParamKind::Int32 => format!("{}", v as i64),
        ParamKind::Real32 if v != 0.0 && (v.abs() < 1e-3 || v.abs() >= 1e7) => format!("{v:e}"),
        ParamKind::Real32 => format!("{v}"),
    }
}

fn kind_name(kind: ParamKind) -> &'static str {
    match kind {
        ParamKind::Real32 => "real",
        ParamKind::Int32 => "int",
    }
}

/// One line per parameter: name, default, range, unit, doc.
pub fn text() -> String {
    let width = Param::ALL.iter().map(|p| p.name().len()).max().unwrap_or(0);
    let mut out = String::new();
    for p in Param::ALL {
        let d = p.def();
        let v = |x| format_value(d.kind, x);
        let _ = writeln!(
            out,
            "{:width$} = {:<12} [{}, {}] {} ({}, {}) {}",
            d.name,
            v(d.default),
            v(d.min),
            v(d.max),
            d.unit,
            kind_name(d.kind),
            d.group.name(),
            d.doc
        );
    }
    out
}

fn json_string(s: &str) -> String {
    let mut out = String::with_capacity(s.len() + 2);
    out.push('"');
    for c in s.chars() {
        match c {
            '"' => out.push_str("\\\""),
            '\\' => out.push_str("\\\\"),
            c if (c as u32) < 0x20 => {
                let _ = write!(out, "\\u{:04x}", c as u32);
            }
            c => out.push(c),
        }
    }
    out.push('"');
    out
}

/// The table as JSON (every number the exact f32 in its shortest text; the table has no
/// non-finite value).
pub fn json() -> String {
    let row = |i: usize, d: &ParamDef| {
        format!(
            "{{\"index\": {i}, \"name\": {}, \"group\": {}, \"kind\": {}, \"default\": {:?}, \
             \"min\": {:?}, \"max\": {:?}, \"unit\": {}, \"doc\": {}}}",
            json_string(d.name),
            json_string(d.group.name()),
            json_string(kind_name(d.kind)),
            d.default,
            d.min,
            d.max,
            json_string(d.unit),
            json_string(d.doc)
        )
    };
    let rows: Vec<String> = Param::ALL
        .iter()
        .map(|p| format!("  {}", row(p.index(), p.def())))
        .collect();
    format!(
        "{{\"count\": {COUNT}, \"params\": [\n{}\n]}}\n",
        rows.join(",\n")
    )
}

/// The markdown table of one group.
pub fn markdown(group: Group) -> String {
    let mut out = String::from(
        "| name | type | default | range | unit | meaning |\n|---|---|---|---|---|---|\n",
    );
    for d in group.params().map(Param::def) {
        let v = |x| format_value(d.kind, x);
        let kind = match d.kind {
            ParamKind::Real32 => "REAL32",
            ParamKind::Int32 => "INT32",
        };
        let _ = writeln!(
            out,
            "| {} | {kind} | {} | {} .. {} | {} | {} |",
            d.name,
            v(d.default),
            v(d.min),
            v(d.max),
            d.unit,
            d.doc.replace('|', "\\|")
        );
    }
    out
}

const END_MARKER: &str = "<!-- /param-table -->";

fn begin_marker(group: Group) -> String {
    format!("<!-- param-table {} -->", group.name())
}

/// Why a markdown file's generated tables cannot be rewritten.
#[derive(Debug, thiserror::Error)]
pub enum DocError {
    /// A begin marker names no group.
    #[error(
        "line {line}: `<!-- param-table {name} -->`: no such parameter group (one of: {known})"
    )]
    UnknownGroup {
        /// Line of the marker (1-based).
        line: usize,
        /// The name it gives.
        name: String,
        /// The group names.
        known: String,
    },
    /// A begin marker without its end marker.
    #[error("line {line}: `<!-- param-table ... -->` without a `{END_MARKER}` after it")]
    Unterminated {
        /// Line of the begin marker (1-based).
        line: usize,
    },
}

/// `text` with the lines between each `<!-- param-table GROUP -->` and the next
/// `<!-- /param-table -->` replaced by [`markdown`] of that group; everything else as it was.
pub fn update_doc(text: &str) -> Result<String, DocError> {
    let mut out = String::with_capacity(text.len());
    let mut lines = text.split_inclusive('\n').enumerate();
    while let Some((i, line)) = lines.next() {
        out.push_str(line);
        let Some(name) = line
            .trim()
            .strip_prefix("<!-- param-table ")
            .and_then(|r| r.strip_suffix("-->"))
            .map(str::trim)
        else {
            continue;
        };
        let Some(group) = Group::ALL.into_iter().find(|g| g.name() == name) else {
            return Err(DocError::UnknownGroup {
                line: i + 1,
                name: name.to_string(),
                known: Group::ALL.map(Group::name).join(", "),
            });
        };
        if !line.ends_with('\n') {
            out.push('\n');
        }
        out.push_str(&markdown(group));
        loop {
            match lines.next() {
                Some((_, l)) if l.trim() == END_MARKER => {
                    out.push_str(l);
                    break;
                }
                Some(_) => {}
                None => return Err(DocError::Unterminated { line: i + 1 }),
            }
        }
    }
    Ok(out)
}

/// The groups whose tables `text` contains, in order.
pub fn doc_groups(text: &str) -> Vec<Group> {
    text.lines()
        .filter_map(|l| {
            let name = l
                .trim()
                .strip_prefix("<!-- param-table ")?
                .strip_suffix("-->")?
                .trim();
            Group::ALL.into_iter().find(|g| g.name() == name)
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn test_update_doc_replaces_only_the_marked_lines() {
        let doc = "# Title\n\ntext\n<!-- param-table nav -->\nold | stale\n<!-- /param-table -->\nafter\n";
        let new = update_doc(doc).unwrap();
        assert!(new.starts_with("# Title\n\ntext\n<!-- param-table nav -->\n| name |"));
        assert!(new.ends_with("<!-- /param-table -->\nafter\n"), "{new}");
        assert!(!new.contains("stale"));
        assert!(
            new.contains("| NAV_TKO_ALT | REAL32 | 2.5 | 0.5 .. 100 | m |"),
            "{new}"
        );
        assert!(!new.contains("SMC_AZ_K1"));
        assert_eq!(update_doc(&new).unwrap(), new);
        assert_eq!(doc_groups(&new), [Group::Nav]);
        let e = update_doc("<!-- param-table navy -->\n<!-- /param-table -->\n").unwrap_err();
        assert!(e.to_string().contains("navy"), "{e}");
        let e = update_doc("x\n<!-- param-table sim -->\n| a |\n").unwrap_err();
        assert!(e.to_string().starts_with("line 2"), "{e}");
    }

    #[test]
    fn test_values_print_as_the_same_f32() {
        for v in [
            7.180_797e-5f32,
            0.25,
            890.117_9,
            1.0e-12,
            16_777_215.0,
            -30.0,
            0.0,
        ] {
            let t = format_value(ParamKind::Real32, v);
            assert_eq!(t.parse::<f32>().unwrap().to_bits(), v.to_bits(), "{t}");
        }
        assert_eq!(format_value(ParamKind::Int32, 256.0), "256");
        assert_eq!(format_value(ParamKind::Real32, 100.0), "100");
        assert_eq!(format_value(ParamKind::Real32, 2.0e-3), "0.002");
    }

    #[test]
    fn test_json_escapes_and_lists_every_row() {
        assert_eq!(json_string("a\"b\\c\n"), "\"a\\\"b\\\\c\\u000a\"");
        let j = json();
        assert_eq!(j.matches("\"index\": ").count(), COUNT);
        assert!(j.contains("\"name\": \"SIM_SEED\", \"group\": \"sim\", \"kind\": \"int\""));
    }
}
