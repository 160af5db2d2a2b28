//! Open-loop replay: rotor and arm commands from CSV through the plant, states to CSV.
//!
//! `sitl replay --input inputs.csv --output states.csv [--params FILE] [--init x,y,z,roll,pitch,yaw]
//! [--dt 0.001] [--duration T]`. The input is read and checked whole before anything runs; the
//! output is written to a temporary file next to it and renamed into place only when complete, so
//! a failed run leaves no output file behind.

use std::fmt::Write as _;
use std::io::Write as _;
use std::path::{Path, PathBuf};

use anyhow::Context as _;
use nalgebra::Vector3;

use crate::cli::ParamArgs;
use crate::plant::{Plant, PlantInput, PlantState, VehicleParams};

/// Columns `inputs.csv` must have (in any order; extra columns are ignored).
pub const INPUT_COLUMNS: [&str; 6] = ["t", "omega1", "omega2", "omega3", "omega4", "arm"];
/// Header of `states.csv`.
pub const OUTPUT_HEADER: &str =
    "t,x,y,z,roll,pitch,yaw,u,v,w,p,q,r,omega1,omega2,omega3,omega4,arm";

/// Arguments of `sitl replay`.
#[derive(clap::Args, Debug)]
pub struct ReplayArgs {
    /// Commands: CSV with header t,omega1,omega2,omega3,omega4,arm (s, rad/s, rad).
    #[arg(long, value_name = "FILE")]
    pub input: PathBuf,
    /// States: CSV with header t,x,y,z,roll,pitch,yaw,u,v,w,p,q,r,omega1..omega4,arm.
    #[arg(long, value_name = "FILE")]
    pub output: PathBuf,
    #[command(flatten)]
    pub params: ParamArgs,
    /// Initial ENU position [m] and roll, pitch, yaw [rad]; default all zeros (on the surface, level).
    #[arg(long, value_name = "X,Y,Z,ROLL,PITCH,YAW", value_parser = parse_init, allow_hyphen_values = true)]
    pub init: Option<[f64; 6]>,
    /// Integration step [s]; default the parameters' integration.dt_s (0.001).
    #[arg(long, value_name = "SECONDS")]
    pub dt: Option<f64>,
    /// Simulated duration [s]; default the last row's t.
    #[arg(long, value_name = "SECONDS", allow_hyphen_values = true)]
    pub duration: Option<f64>,
}

fn parse_init(s: &str) -> Result<[f64; 6], String> {
    let parts: Vec<&str> = s.split(',').map(str::trim).collect();
    if parts.len() != 6 {
        return Err(format!(
            "expected 6 comma-separated numbers, got {}",
            parts.len()
        ));
    }
    let mut out = [0.0; 6];
    for (i, p) in parts.iter().enumerate() {
        let v: f64 = p
            .parse()
            .map_err(|_| format!("value {} (`{p}`) is not a number", i + 1))?;
        if !v.is_finite() {
            return Err(format!("value {} (`{p}`) is not finite", i + 1));
        }
        out[i] = v;
    }
    Ok(out)
}

/// One row of `inputs.csv`: the commands that hold from `t_s` until the next row.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CommandRow {
    /// Start time of the row [s].
    pub t_s: f64,
    /// The commands.
    pub input: PlantInput,
}

/// A malformed input CSV, with the line (1-based) and, where it applies, the column.
#[derive(Debug, thiserror::Error)]
pub enum CsvError {
    /// Something wrong with one field.
    #[error("{origin}: line {line}, column {column} (`{name}`): {message}")]
    Field {
        origin: String,
        line: usize,
        column: usize,
        name: String,
        message: String,
    },
    /// Something wrong with a whole line (header, missing column, no data).
    #[error("{origin}: line {line}: {message}")]
    Line {
        origin: String,
        line: usize,
        message: String,
    },
}

/// Parse and check `inputs.csv` whole. Blank lines are skipped.
pub fn parse_inputs(text: &str, origin: &str) -> Result<Vec<CommandRow>, CsvError> {
    let line_err = |line: usize, message: String| CsvError::Line {
        origin: origin.into(),
        line,
        message,
    };
    let mut lines = text
        .lines()
        .enumerate()
        .map(|(i, l)| (i + 1, l.trim_end_matches('\r')))
        .filter(|(_, l)| !l.trim().is_empty());
    let (header_line, header) = lines.next().ok_or_else(|| {
        line_err(
            1,
            "empty file: expected the header t,omega1,omega2,omega3,omega4,arm".into(),
        )
    })?;
    let names: Vec<&str> = header.split(',').map(str::trim).collect();
    // Where each required column sits in the file.
    let mut index = [0usize; 6];
    for (k, want) in INPUT_COLUMNS.iter().enumerate() {
        let found: Vec<usize> = (0..names.len()).filter(|&i| names[i] == *want).collect();
        match found.as_slice() {
            [i] => index[k] = *i,
            [] => {
                return Err(line_err(
                    header_line,
                    format!(
                    "missing column `{want}` (header must have t,omega1,omega2,omega3,omega4,arm)"
                ),
                ))
            }
            _ => {
                return Err(line_err(
                    header_line,
                    format!("column `{want}` appears twice"),
                ))
            }
        }
    }
    let mut rows: Vec<CommandRow> = Vec::new();
    for (line, text) in lines {
        let fields: Vec<&str> = text.split(',').map(str::trim).collect();
        let mut v = [0.0f64; 6];
        for (k, name) in INPUT_COLUMNS.iter().enumerate() {
            let col = index[k];
            let field_err = |message: String| CsvError::Field {
                origin: origin.into(),
                line,
                column: col + 1,
                name: (*name).into(),
                message,
            };
            let Some(raw) = fields.get(col) else {
                return Err(field_err(format!(
                    "missing value: the row has {} fields, the header {}",
                    fields.len(),
                    names.len()
                )));
            };
            let x: f64 = raw
                .parse()
                .map_err(|_| field_err(format!("`{raw}` is not a number")))?;
            if !x.is_finite() {
                return Err(field_err(format!("`{raw}` is not finite")));
            }
            match *name {
                "t" => {
                    if let Some(prev) = rows.last() {
                        if x < prev.t_s {
                            return Err(field_err(format!("t decreases ({x} after {})", prev.t_s)));
                        }
                    }
                }
                "arm" => {
                    if !(0.0..=std::f64::consts::PI).contains(&x) {
                        return Err(field_err(format!("arm angle {x} is outside [0, pi]")));
                    }
                }
                _ => {
                    if x < 0.0 {
                        return Err(field_err(format!("negative rotor speed {x}")));
                    }
                }
            }
            v[k] = x;
        }
        rows.push(CommandRow {
            t_s: v[0],
            input: PlantInput {
                rotor_omega_cmd_rad_s: [v[1], v[2], v[3], v[4]],
                arm_angle_cmd_rad: v[5],
            },
        });
    }
    if rows.is_empty() {
        return Err(line_err(
            header_line,
            "no data rows after the header".into(),
        ));
    }
    Ok(rows)
}

/// The initial state of a replay: at rest at `init` (x, y, z, roll, pitch, yaw), rotor speeds
/// and arm angle equal to the first row's commands.
pub fn initial_state(init: [f64; 6], first: &CommandRow) -> PlantState {
    let mut s = PlantState::at_rest(
        Vector3::new(init[0], init[1], init[2]),
        [init[3], init[4], init[5]],
    );
    s.rotor_omega_rad_s = first.input.rotor_omega_cmd_rad_s;
    s.arm_angle_rad = first.input.arm_angle_cmd_rad;
    s
}

/// Number of steps of size `dt_s` to cover `duration_s` (a whole number of steps up to rounding).
pub fn step_count(duration_s: f64, dt_s: f64) -> u64 {
    let n = duration_s / dt_s;
    (n - 1e-9).ceil().max(0.0) as u64
}

/// Run `n_steps` steps; the row in force at step k is the last one with t <= k dt (the first row
/// before that). `sink` sees the state at t = 0 and after every step.
pub fn simulate<F: FnMut(&PlantState)>(
    plant: &mut Plant,
    rows: &[CommandRow],
    n_steps: u64,
    mut sink: F,
) {
    let dt = plant.params().dt_s();
    let t0 = plant.state().t_s;
    // Tolerance for row times that are meant to fall on the step grid (0.1 vs 100 * 0.001).
    let tol = 1e-9 * dt;
    let mut row = 0usize;
    sink(plant.state());
    for k in 0..n_steps {
        let t = t0 + k as f64 * dt;
        while row + 1 < rows.len() && rows[row + 1].t_s <= t + tol {
            row += 1;
        }
        plant.step(&rows[row].input);
        sink(plant.state());
    }
}

/// Append one `states.csv` row, full f64 precision (`{}` of f64 is the shortest round-trip form).
pub fn format_state(out: &mut String, s: &PlantState) {
    let e = s.euler_rad();
    let p = &s.position_enu_m;
    let v = &s.velocity_body_m_s;
    let w = &s.rates_body_rad_s;
    let o = &s.rotor_omega_rad_s;
    // Writing to a String cannot fail.
    let _ = writeln!(
        out,
        "{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{}",
        s.t_s,
        p.x,
        p.y,
        p.z,
        e[0],
        e[1],
        e[2],
        v.x,
        v.y,
        v.z,
        w.x,
        w.y,
        w.z,
        o[0],
        o[1],
        o[2],
        o[3],
        s.arm_angle_rad
    );
}

/// Run `sitl replay`.
pub fn main(args: ReplayArgs) -> anyhow::Result<()> {
    let mut params = VehicleParams::load(&args.params)?;
    if let Some(dt) = args.dt {
        params.integration.dt_s = dt;
        params.validate().with_context(|| format!("--dt {dt}"))?;
    }
    if let Some(d) = args.duration {
        anyhow::ensure!(
            d.is_finite() && d >= 0.0,
            "--duration {d}: must be finite and >= 0"
        );
    }
    let origin = args.input.display().to_string();
    let text =
        std::fs::read_to_string(&args.input).with_context(|| format!("{origin}: cannot read"))?;
    let rows = parse_inputs(&text, &origin)?;
    let duration = args.duration.unwrap_or(rows[rows.len() - 1].t_s);
    let init = initial_state(args.init.unwrap_or([0.0; 6]), &rows[0]);
    let mut plant = Plant::new(params, init);
    let n = step_count(duration, plant.params().dt_s());
    if !plant.wave_components().is_empty() {
        // The sea beside the output: OUTPUT.waves.csv.
        let mut name = args.output.clone().into_os_string();
        name.push(".waves.csv");
        let path = std::path::PathBuf::from(name);
        crate::plant::surface::write_table(&path, plant.wave_components())
            .with_context(|| format!("{}: cannot write", path.display()))?;
    }
    write_atomically(&args.output, |w| {
        let mut buf = String::with_capacity(1 << 16);
        buf.push_str(OUTPUT_HEADER);
        buf.push('\n');
        let mut result = Ok(());
        simulate(&mut plant, &rows, n, |s| {
            format_state(&mut buf, s);
            if buf.len() > 1 << 16 && result.is_ok() {
                result = w.write_all(buf.as_bytes());
                buf.clear();
            }
        });
        result?;
        w.write_all(buf.as_bytes())
    })?;
    // A plain line on stdout, as the other commands print their results.
    println!(
        "replay: {} steps of {} s, {} -> {}",
        n,
        plant.params().dt_s(),
        origin,
        args.output.display()
    );
    Ok(())
}

/// Write `path` through a temporary file in the same directory, renamed into place on success
/// and removed on any failure.
pub fn write_atomically(
    path: &Path,
    write: impl FnOnce(&mut std::io::BufWriter<std::fs::File>) -> std::io::Result<()>,
) -> anyhow::Result<()> {
    let name = path
        .file_name()
        .with_context(|| format!("{}: not a file name", path.display()))?;
    let tmp = path.with_file_name(format!(
        ".{}.{}.tmp",
        name.to_string_lossy(),
        std::process::id()
    ));
    let result = (|| -> std::io::Result<()> {
        // `--output out/states.csv` in a fresh clone: make the directory.
        if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
            std::fs::create_dir_all(dir)?;
        }
        let file = std::fs::File::create(&tmp)?;
        let mut w = std::io::BufWriter::new(file);
        write(&mut w)?;
        w.flush()?;
        w.get_ref().sync_all()?;
        drop(w);
        std::fs::rename(&tmp, path)
    })();
    if let Err(e) = result {
        let _ = std::fs::remove_file(&tmp);
        return Err(e).with_context(|| format!("{}: cannot write", path.display()));
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    const GOOD: &str = "t,omega1,omega2,omega3,omega4,arm\n0,1,2,3,4,0\n0.5,5,6,7,8,3.125\n";

    #[test]
    fn parses_a_good_file() {
        let rows = parse_inputs(GOOD, "in.csv").unwrap();
        assert_eq!(rows.len(), 2);
        assert_eq!(rows[1].t_s, 0.5);
        assert_eq!(rows[1].input.rotor_omega_cmd_rad_s, [5.0, 6.0, 7.0, 8.0]);
        assert_eq!(rows[1].input.arm_angle_cmd_rad, 3.125);
    }

    #[test]
    fn columns_in_any_order_and_extra_columns_ignored() {
        let text = "arm,note,omega4,omega3,omega2,omega1,t\n1,9,4,3,2,1,0\n";
        let rows = parse_inputs(text, "in.csv").unwrap();
        assert_eq!(rows[0].input.rotor_omega_cmd_rad_s, [1.0, 2.0, 3.0, 4.0]);
        assert_eq!(rows[0].input.arm_angle_cmd_rad, 1.0);
    }

    fn err(text: &str) -> String {
        parse_inputs(text, "in.csv").unwrap_err().to_string()
    }

    #[test]
    fn errors_name_line_and_column() {
        assert_eq!(
            err("t,omega1,omega2,omega3,arm\n0,1,2,3,0\n"),
            "in.csv: line 1: missing column `omega4` (header must have t,omega1,omega2,omega3,omega4,arm)"
        );
        assert_eq!(
            err("t,omega1,omega2,omega3,omega4,arm\n0,1,2,x,4,0\n"),
            "in.csv: line 2, column 4 (`omega3`): `x` is not a number"
        );
        assert_eq!(
            err("t,omega1,omega2,omega3,omega4,arm\n0,1,2,3,4,0\n1,1,2,3,4,0\n0.5,1,2,3,4,0\n"),
            "in.csv: line 4, column 1 (`t`): t decreases (0.5 after 1)"
        );
        assert_eq!(
            err("t,omega1,omega2,omega3,omega4,arm\n0,1,-2,3,4,0\n"),
            "in.csv: line 2, column 3 (`omega2`): negative rotor speed -2"
        );
        assert_eq!(
            err("t,omega1,omega2,omega3,omega4,arm\n0,1,2,3,4\n"),
            "in.csv: line 2, column 6 (`arm`): missing value: the row has 5 fields, the header 6"
        );
        assert_eq!(
            err("t,omega1,omega2,omega3,omega4,arm\n0,1,2,3,4,4\n"),
            "in.csv: line 2, column 6 (`arm`): arm angle 4 is outside [0, pi]"
        );
        assert_eq!(
            err("t,omega1,omega2,omega3,omega4,arm\n0,1,2,3,4,nan\n"),
            "in.csv: line 2, column 6 (`arm`): `nan` is not finite"
        );
        assert_eq!(
            err(""),
            "in.csv: line 1: empty file: expected the header t,omega1,omega2,omega3,omega4,arm"
        );
        assert_eq!(
            err("t,omega1,omega2,omega3,omega4,arm\n"),
            "in.csv: line 1: no data rows after the header"
        );
        assert_eq!(
            err("t,t,omega1,omega2,omega3,omega4,arm\n"),
            "in.csv: line 1: column `t` appears twice"
        );
    }

    #[test]
    fn blank_lines_keep_their_line_numbers() {
        assert_eq!(
            err("t,omega1,omega2,omega3,omega4,arm\n\n0,1,2,3,4,0\n\n1,1,2,q,4,0\n"),
            "in.csv: line 5, column 4 (`omega3`): `q` is not a number"
        );
    }

    #[test]
    fn step_count_rounds_to_the_grid() {
        assert_eq!(step_count(60.0, 0.001), 60_000);
        assert_eq!(step_count(0.1, 0.001), 100);
        assert_eq!(step_count(0.0, 0.001), 0);
        assert_eq!(step_count(0.0015, 0.001), 2);
    }

    #[test]
    fn rows_take_effect_at_their_time() {
        let rows = parse_inputs(
            "t,omega1,omega2,omega3,omega4,arm\n0,0,0,0,0,0\n0.003,100,100,100,100,0\n",
            "in.csv",
        )
        .unwrap();
        let mut plant = Plant::new(
            VehicleParams::chen2019(),
            initial_state([0.0, 0.0, 10.0, 0.0, 0.0, 0.0], &rows[0]),
        );
        let mut seen = Vec::new();
        simulate(&mut plant, &rows, 5, |s| seen.push(s.rotor_omega_rad_s[0]));
        // Ideal motors: the speed after step k is the command in force during step k.
        assert_eq!(seen, vec![0.0, 0.0, 0.0, 0.0, 100.0, 100.0]);
    }

    #[test]
    fn init_parser() {
        assert_eq!(
            parse_init("1,2,-3,0.1,0,-0.5").unwrap(),
            [1.0, 2.0, -3.0, 0.1, 0.0, -0.5]
        );
        assert!(parse_init("1,2,3").is_err());
        assert!(parse_init("1,2,3,4,5,x").is_err());
        assert!(parse_init("1,2,3,4,5,inf").is_err());
    }
}
