//! PNG plots of a closed-loop run, the equivalents of the paper's Figs. 6-17: 3D path against the
//! ideal path (Figs. 6, 10, 14), 2D projections and positions, attitude (Figs. 7, 11, 15),
//! U1-U4 (Figs. 8, 12, 16) and rotor speeds (Figs. 9, 13, 17), drawn with plotters' bitmap
//! backend. The plots read plain [`Series`] (the scenario command builds them from its run), so
//! this module knows nothing of scenarios. Text uses the DejaVu Sans font bundled in
//! `sitl/assets/` (registered with plotters' `ab_glyph` feature), so the plots render on a
//! machine without system fonts.

use std::path::{Path, PathBuf};
use std::sync::Once;

use anyhow::anyhow;
use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::{register_font, FontStyle, RGBColor};

use crate::sim::state_csv::rpm;

/// What the plots draw: one entry per logged instant in each series, plus the reference path.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Series {
    /// Run name: the titles' prefix and the files' (`NAME-path3d.png`, ...).
    pub name: String,
    /// Simulated time [s].
    pub t_s: Vec<f64>,
    /// Position [m], ENU.
    pub position_enu_m: Vec<[f64; 3]>,
    /// The firmware's target after its shaping for the mode [m], ENU.
    pub target_enu_m: Vec<[f64; 3]>,
    /// The ideal path drawn in grey beside the practical one [m], ENU (any number of points).
    pub ideal_path_enu_m: Vec<[f64; 3]>,
    /// Roll, pitch, yaw [rad].
    pub euler_rad: Vec<[f64; 3]>,
    /// Desired roll, pitch, yaw [rad].
    pub attitude_sp_rad: Vec<[f64; 3]>,
    /// U1..U4 [N, N m].
    pub effort: Vec<[f64; 4]>,
    /// Rotor speeds [rad/s].
    pub rotor_omega_rad_s: Vec<[f64; 4]>,
    /// Arm angle [rad].
    pub arm_angle_rad: Vec<f64>,
    /// Medium mode number (Figure 5: 0 AIR .. 7 SURFACE).
    pub mode_number: Vec<u8>,
    /// m g of the vehicle [N], drawn beside U1.
    pub weight_n: f64,
    /// Vertical speed, up [m/s] (the crossing figure; empty: not drawn).
    pub vertical_speed_m_s: Vec<f64>,
    /// Immersion ratio ks (0 in the air, 1 submerged).
    pub ks: Vec<f64>,
    /// Half-thickness eps of the transition layer [m] (eq. (20)); 0: not drawn.
    pub layer_eps_m: f64,
}

/// A stretch of one crossing phase: the entry (modes 1-3), the exit (5-6) or SURFACE (7), from
/// `t0_s` to `t1_s`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Phase {
    /// "entry", "exit" or "surface".
    pub kind: &'static str,
    /// Start [s].
    pub t0_s: f64,
    /// End [s].
    pub t1_s: f64,
}

/// The crossing phases of a run from its mode numbers (Figure 5), each as long as its modes
/// last; a run that never crosses has none.
pub fn phases(t_s: &[f64], mode_number: &[u8]) -> Vec<Phase> {
    let kind = |m: u8| match m {
        1..=3 => Some("entry"),
        5 | 6 => Some("exit"),
        7 => Some("surface"),
        _ => None,
    };
    let mut out: Vec<Phase> = Vec::new();
    let mut open: Option<(&'static str, f64)> = None;
    for (i, (&t, &m)) in t_s.iter().zip(mode_number).enumerate() {
        let k = kind(m);
        if let Some((ok, t0)) = open {
            if k != Some(ok) {
                out.push(Phase {
                    kind: ok,
                    t0_s: t0,
                    t1_s: t,
                });
                open = None;
            }
        }
        if open.is_none() {
            if let Some(k) = k {
                open = Some((k, t));
            }
        }
        if i + 1 == t_s.len() {
            if let Some((ok, t0)) = open {
                out.push(Phase {
                    kind: ok,
                    t0_s: t0,
                    t1_s: t,
                });
            }
        }
    }
    out
}

/// DejaVu Sans (Bitstream Vera license, `sitl/assets/DejaVuSans-LICENSE.txt`).
const FONT: &[u8] = include_bytes!("../assets/DejaVuSans.ttf");
pub(crate) const FAMILY: &str = "sans-serif";

pub(crate) const C: [RGBColor; 4] = [
    RGBColor(31, 119, 180),
    RGBColor(214, 39, 40),
    RGBColor(44, 160, 44),
    RGBColor(148, 103, 189),
];
const GREY: RGBColor = RGBColor(120, 120, 120);

/// Register the bundled font once (every plot of the crate uses it).
pub(crate) fn ensure_font() -> anyhow::Result<()> {
    static ONCE: Once = Once::new();
    let mut ok = true;
    ONCE.call_once(|| {
        ok = register_font(FAMILY, FontStyle::Normal, FONT).is_ok();
    });
    if ok {
        Ok(())
    } else {
        Err(anyhow!("bundled font could not be registered"))
    }
}

fn err<E: std::fmt::Display>(e: E) -> anyhow::Error {
    anyhow!("plot: {e}")
}

/// One line of a time plot.
struct Line<'a> {
    name: &'a str,
    values: Vec<f64>,
    color: RGBColor,
    thin: bool,
}

fn range(values: impl Iterator<Item = f64>) -> (f64, f64) {
    let (mut lo, mut hi) = (f64::MAX, f64::MIN);
    for v in values.filter(|v| v.is_finite()) {
        lo = lo.min(v);
        hi = hi.max(v);
    }
    if lo > hi {
        return (-1.0, 1.0);
    }
    let pad = ((hi - lo) * 0.08).max(1e-3);
    (lo - pad, hi + pad)
}

/// A tick label without trailing zeros or "-0" (plotters' default prints "7000.0" on an rpm axis
/// and "-0.0" next to 0.2). Ticks are ~10 a panel, so 6 decimals of `span` are plenty.
pub(crate) fn tick_label(v: f64, span: f64) -> String {
    let decimals = if span > 0.0 && span.is_finite() {
        (6.0 - span.log10().floor()).clamp(0.0, 12.0) as usize
    } else {
        6
    };
    let s = format!("{v:.decimals$}");
    let s = if s.contains('.') {
        s.trim_end_matches('0').trim_end_matches('.').to_string()
    } else {
        s
    };
    match s.strip_prefix('-') {
        Some("0") => "0".to_string(),
        _ => s,
    }
}

/// [`range`], widened to at least `min_span` around its middle: a path that hardly moves along
/// an axis (a vertical dive's top view) gets a readable axis instead of ticks a millimetre apart.
pub(crate) fn range_min_span(values: impl Iterator<Item = f64>, min_span: f64) -> (f64, f64) {
    let (lo, hi) = range(values);
    if hi - lo >= min_span {
        return (lo, hi);
    }
    let mid = (lo + hi) / 2.0;
    (mid - min_span / 2.0, mid + min_span / 2.0)
}

/// The drawable pieces of a line: runs of points with finite coordinates, each point held
/// inside `[lo, hi]` (the panel's range). A non-finite value (a gap in the log) ends a piece:
/// drawn as a point, plotters would send the line off the panel.
pub(crate) fn segments(
    points: impl Iterator<Item = (f64, f64)>,
    (lo, hi): (f64, f64),
) -> Vec<Vec<(f64, f64)>> {
    let mut out: Vec<Vec<(f64, f64)>> = vec![Vec::new()];
    for (x, y) in points {
        if x.is_finite() && y.is_finite() {
            if let Some(cur) = out.last_mut() {
                cur.push((x, y.clamp(lo, hi)));
            }
        } else if out.last().is_some_and(|c| !c.is_empty()) {
            out.push(Vec::new());
        }
    }
    out.retain(|c| !c.is_empty());
    out
}

/// A line as separate two-point strokes: plotters joins the segments of a wide polyline with
/// miter joins, which at a sharp turn (a thrust dropping to 0 and back) shoot far past the
/// points and out of the panel; strokes have no joins.
fn strokes(
    pieces: &[Vec<(f64, f64)>],
    style: ShapeStyle,
) -> impl Iterator<Item = PathElement<(f64, f64)>> + '_ {
    pieces.iter().flat_map(move |p| {
        let pairs: Vec<_> = if p.len() == 1 {
            vec![PathElement::new(vec![p[0], p[0]], style)]
        } else {
            p.windows(2)
                .map(|w| PathElement::new(vec![w[0], w[1]], style))
                .collect()
        };
        pairs
    })
}

fn time_panel(
    area: &DrawingArea<BitMapBackend, Shift>,
    title: &str,
    y_desc: &str,
    t: &[f64],
    lines: &[Line],
) -> anyhow::Result<()> {
    let (t0, t1) = (
        t.first().copied().unwrap_or(0.0),
        t.last().copied().unwrap_or(1.0).max(1e-3),
    );
    let (y0, y1) = range(lines.iter().flat_map(|l| l.values.iter().copied()));
    // Room above the lines for the legend (upper right), so it hides none of them.
    let y1 = y1 + (y1 - y0) * 0.08 * (lines.len() as f64 + 1.0);
    let mut chart = ChartBuilder::on(area)
        .caption(title, (FAMILY, 18))
        .margin(8)
        .x_label_area_size(32)
        .y_label_area_size(64)
        .build_cartesian_2d(t0..t1, y0..y1)
        .map_err(err)?;
    chart
        .configure_mesh()
        .x_desc("t [s]")
        .y_desc(y_desc)
        .x_label_formatter(&|v| tick_label(*v, t1 - t0))
        .y_label_formatter(&|v| tick_label(*v, y1 - y0))
        .max_light_lines(1)
        .label_style((FAMILY, 13))
        .draw()
        .map_err(err)?;
    for l in lines {
        let style = if l.thin {
            ShapeStyle::from(&l.color).stroke_width(1)
        } else {
            ShapeStyle::from(&l.color).stroke_width(2)
        };
        let color = l.color;
        let pieces = segments(t.iter().copied().zip(l.values.iter().copied()), (y0, y1));
        chart
            .draw_series(strokes(&pieces, style))
            .map_err(err)?
            .label(l.name)
            .legend(move |(x, y)| {
                PathElement::new(vec![(x, y), (x + 18, y)], color.stroke_width(2))
            });
    }
    chart
        .configure_series_labels()
        .label_font((FAMILY, 13))
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .position(SeriesLabelPosition::UpperRight)
        .draw()
        .map_err(err)?;
    Ok(())
}

fn xy_panel(
    area: &DrawingArea<BitMapBackend, Shift>,
    title: &str,
    (xd, yd): (&str, &str),
    actual: &[(f64, f64)],
    ideal: &[(f64, f64)],
) -> anyhow::Result<()> {
    let (x0, x1) = range_min_span(actual.iter().chain(ideal).map(|p| p.0), XY_MIN_SPAN_M);
    let (y0, y1) = range_min_span(actual.iter().chain(ideal).map(|p| p.1), XY_MIN_SPAN_M);
    let mut chart = ChartBuilder::on(area)
        .caption(title, (FAMILY, 18))
        .margin(8)
        .x_label_area_size(32)
        .y_label_area_size(56)
        .build_cartesian_2d(x0..x1, y0..y1)
        .map_err(err)?;
    chart
        .configure_mesh()
        .x_desc(xd)
        .y_desc(yd)
        .x_label_formatter(&|v| tick_label(*v, x1 - x0))
        .y_label_formatter(&|v| tick_label(*v, y1 - y0))
        .max_light_lines(1)
        .label_style((FAMILY, 13))
        .draw()
        .map_err(err)?;
    chart
        .draw_series(LineSeries::new(ideal.iter().copied(), GREY.stroke_width(1)))
        .map_err(err)?
        .label("ideal path")
        .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 18, y)], GREY.stroke_width(2)));
    let pieces = segments(actual.iter().copied(), (y0, y1));
    chart
        .draw_series(strokes(&pieces, C[0].stroke_width(2)))
        .map_err(err)?
        .label("practical path")
        .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 18, y)], C[0].stroke_width(2)));
    // Start and end marked: a path seen end-on (a vertical dive from above) is a point.
    if let (Some(a), Some(b)) = (actual.first(), actual.last()) {
        chart
            .draw_series([Circle::new(*a, 5, C[2].filled())])
            .map_err(err)?
            .label("start")
            .legend(|(x, y)| Circle::new((x + 9, y), 4, C[2].filled()));
        chart
            .draw_series([Circle::new(*b, 5, C[1].stroke_width(2))])
            .map_err(err)?
            .label("end")
            .legend(|(x, y)| Circle::new((x + 9, y), 4, C[1].stroke_width(2)));
    }
    chart
        .configure_series_labels()
        .label_font((FAMILY, 13))
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .draw()
        .map_err(err)?;
    Ok(())
}

/// Smallest axis span of the 2D path views [m].
const XY_MIN_SPAN_M: f64 = 1.0;

fn path3d(run: &Series, file: &Path) -> anyhow::Result<()> {
    let root = BitMapBackend::new(file, (900, 800)).into_drawing_area();
    root.fill(&WHITE).map_err(err)?;
    let actual = &run.position_enu_m;
    let ideal = &run.ideal_path_enu_m;
    let r = |i: usize| range(actual.iter().chain(ideal.iter()).map(|p| p[i]));
    let (x, y, z) = (r(0), r(1), r(2));
    let mut chart = ChartBuilder::on(&root)
        .caption(
            format!("{}: 3D path (x east, y north, z up) [m]", run.name),
            (FAMILY, 20),
        )
        .margin(20)
        .build_cartesian_3d(x.0..x.1, z.0..z.1, y.0..y.1)
        .map_err(err)?;
    chart.with_projection(|mut p| {
        p.pitch = 0.45;
        p.yaw = 0.7;
        p.scale = 0.85;
        p.into_matrix()
    });
    chart
        .configure_axes()
        .label_style((FAMILY, 13))
        .max_light_lines(3)
        .draw()
        .map_err(err)?;
    chart
        .draw_series(LineSeries::new(
            ideal.iter().map(|p| (p[0], p[2], p[1])),
            GREY.stroke_width(1),
        ))
        .map_err(err)?
        .label("ideal path")
        .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 18, y)], GREY.stroke_width(2)));
    chart
        .draw_series(LineSeries::new(
            actual.iter().map(|p| (p[0], p[2], p[1])),
            C[0].stroke_width(2),
        ))
        .map_err(err)?
        .label("practical path")
        .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 18, y)], C[0].stroke_width(2)));
    // The water surface z = 0 as a square outline.
    let surface = vec![
        (x.0, 0.0, y.0),
        (x.1, 0.0, y.0),
        (x.1, 0.0, y.1),
        (x.0, 0.0, y.1),
        (x.0, 0.0, y.0),
    ];
    if z.0 < 0.0 && z.1 > 0.0 {
        chart
            .draw_series(LineSeries::new(surface, C[2].stroke_width(1)))
            .map_err(err)?
            .label("water surface")
            .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 18, y)], C[2].stroke_width(2)));
    }
    chart
        .configure_series_labels()
        .label_font((FAMILY, 14))
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .draw()
        .map_err(err)?;
    root.present().map_err(err)?;
    Ok(())
}

fn path2d(run: &Series, file: &Path) -> anyhow::Result<()> {
    let root = BitMapBackend::new(file, (1000, 1000)).into_drawing_area();
    root.fill(&WHITE).map_err(err)?;
    let panels = root.split_evenly((2, 2));
    let a = &run.position_enu_m;
    let i = &run.ideal_path_enu_m;
    let proj =
        |v: &[[f64; 3]], j: usize, k: usize| v.iter().map(|p| (p[j], p[k])).collect::<Vec<_>>();
    xy_panel(
        &panels[0],
        "top view",
        ("x [m]", "y [m]"),
        &proj(a, 0, 1),
        &proj(i, 0, 1),
    )?;
    xy_panel(
        &panels[1],
        "side view x-z",
        ("x [m]", "z [m]"),
        &proj(a, 0, 2),
        &proj(i, 0, 2),
    )?;
    xy_panel(
        &panels[2],
        "side view y-z",
        ("y [m]", "z [m]"),
        &proj(a, 1, 2),
        &proj(i, 1, 2),
    )?;
    let t = &run.t_s;
    let lines: Vec<Line> = (0..3)
        .flat_map(|j| {
            let n = ["x", "y", "z"][j];
            [
                Line {
                    name: n,
                    values: run.position_enu_m.iter().map(|p| p[j]).collect(),
                    color: C[j],
                    thin: false,
                },
                Line {
                    name: ["x target", "y target", "z target"][j],
                    values: run.target_enu_m.iter().map(|p| p[j]).collect(),
                    color: lighter(C[j]),
                    thin: true,
                },
            ]
        })
        .collect();
    time_panel(&panels[3], "position and firmware target", "[m]", t, &lines)?;
    root.present().map_err(err)?;
    Ok(())
}

/// A lighter shade (halfway to white) for the setpoint lines.
fn lighter(c: RGBColor) -> RGBColor {
    let f = |v: u8| ((v as u16 + 255) / 2) as u8;
    RGBColor(f(c.0), f(c.1), f(c.2))
}

fn attitude(run: &Series, file: &Path) -> anyhow::Result<()> {
    let root = BitMapBackend::new(file, (1000, 800)).into_drawing_area();
    root.fill(&WHITE).map_err(err)?;
    let panels = root.split_evenly((3, 1));
    let t = &run.t_s;
    for (j, name) in ["roll", "pitch", "yaw"].iter().enumerate() {
        let lines = [
            Line {
                name,
                values: run.euler_rad.iter().map(|e| e[j]).collect(),
                color: C[j],
                thin: false,
            },
            Line {
                name: "desired",
                values: run.attitude_sp_rad.iter().map(|e| e[j]).collect(),
                color: GREY,
                thin: true,
            },
        ];
        time_panel(
            &panels[j],
            &format!("{}: {name}", run.name),
            "[rad]",
            t,
            &lines,
        )?;
    }
    root.present().map_err(err)?;
    Ok(())
}

fn effort(run: &Series, file: &Path) -> anyhow::Result<()> {
    let root = BitMapBackend::new(file, (1000, 1000)).into_drawing_area();
    root.fill(&WHITE).map_err(err)?;
    let panels = root.split_evenly((4, 1));
    let t = &run.t_s;
    let names = [
        "U1 thrust",
        "U2 roll moment",
        "U3 pitch moment",
        "U4 yaw moment",
    ];
    let units = ["[N]", "[N m]", "[N m]", "[N m]"];
    for j in 0..4 {
        let mut lines = vec![Line {
            name: names[j],
            values: run.effort.iter().map(|u| u[j]).collect(),
            color: C[j],
            thin: false,
        }];
        if j == 0 {
            lines.push(Line {
                name: "m g",
                values: vec![run.weight_n; t.len()],
                color: GREY,
                thin: true,
            });
        }
        time_panel(
            &panels[j],
            &format!("{}: {}", run.name, names[j]),
            units[j],
            t,
            &lines,
        )?;
    }
    root.present().map_err(err)?;
    Ok(())
}

fn rotors(run: &Series, file: &Path) -> anyhow::Result<()> {
    let root = BitMapBackend::new(file, (1000, 900)).into_drawing_area();
    root.fill(&WHITE).map_err(err)?;
    let (top, bottom) = root.split_vertically(600);
    let t = &run.t_s;
    let lines: Vec<Line> = (0..4)
        .map(|j| Line {
            name: ["rotor 1", "rotor 2", "rotor 3", "rotor 4"][j],
            values: run.rotor_omega_rad_s.iter().map(|w| rpm(w[j])).collect(),
            color: C[j],
            thin: j > 0,
        })
        .collect();
    time_panel(
        &top,
        &format!("{}: rotor speeds, rpm = Omega 60 / (2 pi)", run.name),
        "[rpm]",
        t,
        &lines,
    )?;
    let arm = [
        Line {
            name: "arm angle [rad]",
            values: run.arm_angle_rad.clone(),
            color: C[0],
            thin: false,
        },
        Line {
            name: "mode number",
            values: run.mode_number.iter().map(|&m| f64::from(m)).collect(),
            color: C[1],
            thin: true,
        },
    ];
    time_panel(
        &bottom,
        "arm angle and mode (0 AIR, 1-3 entry, 4 WATER, 5-6 exit, 7 SURFACE)",
        "",
        t,
        &arm,
    )?;
    root.present().map_err(err)?;
    Ok(())
}

fn phase_color(kind: &str) -> RGBColor {
    match kind {
        "entry" => RGBColor(255, 190, 120),
        "exit" => RGBColor(150, 220, 150),
        _ => RGBColor(200, 200, 200),
    }
}

/// The crossing figure: altitude (negative: depth) against time with the water surface, the
/// transition layer |z| <= eps and the crossing phases shaded, each crossing's duration
/// written on it; the vertical speed; the immersion ratio ks.
fn crossing(run: &Series, file: &Path) -> anyhow::Result<()> {
    let root = BitMapBackend::new(file, (1000, 1000)).into_drawing_area();
    root.fill(&WHITE).map_err(err)?;
    let (top, rest) = root.split_vertically(480);
    let (mid, bottom) = rest.split_vertically(260);
    let t = &run.t_s;
    let (t0, t1) = (
        t.first().copied().unwrap_or(0.0),
        t.last().copied().unwrap_or(1.0).max(1e-3),
    );
    let z: Vec<f64> = run.position_enu_m.iter().map(|p| p[2]).collect();
    let eps = run.layer_eps_m;
    let (y0, y1) = range(z.iter().copied().chain([-eps, eps]));
    // Room below the path for the legend (lower right), so it hides none of the path.
    let y0 = y0 - (y1 - y0) * 0.3;
    let phases = phases(t, &run.mode_number);
    let mut chart = ChartBuilder::on(&top)
        .caption(
            format!("{}: crossing, altitude (below 0: depth)", run.name),
            (FAMILY, 18),
        )
        .margin(8)
        .x_label_area_size(32)
        .y_label_area_size(64)
        .build_cartesian_2d(t0..t1, y0..y1)
        .map_err(err)?;
    chart
        .configure_mesh()
        .x_desc("t [s]")
        .y_desc("z [m]")
        .x_label_formatter(&|v| tick_label(*v, t1 - t0))
        .y_label_formatter(&|v| tick_label(*v, y1 - y0))
        .max_light_lines(1)
        .label_style((FAMILY, 13))
        .draw()
        .map_err(err)?;
    for (i, kind) in ["entry", "exit", "surface"].into_iter().enumerate() {
        let shaded: Vec<_> = phases.iter().filter(|p| p.kind == kind).collect();
        if shaded.is_empty() {
            continue;
        }
        let color = phase_color(kind);
        let name = ["entry (ENTRY_*)", "exit (EXIT_*)", "SURFACE"][i];
        chart
            .draw_series(
                shaded
                    .iter()
                    .map(|p| Rectangle::new([(p.t0_s, y0), (p.t1_s, y1)], color.mix(0.5).filled())),
            )
            .map_err(err)?
            .label(name)
            .legend(move |(x, y)| Rectangle::new([(x, y - 5), (x + 18, y + 5)], color.filled()));
    }
    if eps > 0.0 {
        chart
            .draw_series(std::iter::once(Rectangle::new(
                [(t0, -eps), (t1, eps)],
                RGBColor(120, 170, 230).mix(0.3).filled(),
            )))
            .map_err(err)?
            .label(format!("transition layer |z| <= {eps} m"))
            .legend(|(x, y)| {
                Rectangle::new(
                    [(x, y - 5), (x + 18, y + 5)],
                    RGBColor(120, 170, 230).mix(0.5).filled(),
                )
            });
    }
    chart
        .draw_series(LineSeries::new(
            [(t0, 0.0), (t1, 0.0)],
            C[0].stroke_width(1),
        ))
        .map_err(err)?
        .label("water surface")
        .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 18, y)], C[0].stroke_width(1)));
    let pieces = segments(t.iter().copied().zip(z.iter().copied()), (y0, y1));
    chart
        .draw_series(strokes(&pieces, BLACK.stroke_width(2)))
        .map_err(err)?;
    // Each crossing's duration, written above its band.
    let label_y = y1 - (y1 - y0) * 0.06;
    chart
        .draw_series(phases.iter().filter(|p| p.kind != "surface").map(|p| {
            Text::new(
                format!("{} {:.2} s", p.kind, p.t1_s - p.t0_s),
                (p.t0_s, label_y),
                (FAMILY, 13),
            )
        }))
        .map_err(err)?;
    chart
        .configure_series_labels()
        .label_font((FAMILY, 13))
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .position(SeriesLabelPosition::LowerRight)
        .draw()
        .map_err(err)?;
    let vz = [Line {
        name: "vertical speed (up)",
        values: run.vertical_speed_m_s.clone(),
        color: C[1],
        thin: false,
    }];
    time_panel(&mid, "vertical speed", "[m/s]", t, &vz)?;
    let ks = [Line {
        name: "ks (0 air, 1 submerged)",
        values: run.ks.clone(),
        color: C[2],
        thin: false,
    }];
    time_panel(&bottom, "immersion ratio ks", "", t, &ks)?;
    root.present().map_err(err)?;
    Ok(())
}

/// Draw every plot of `run` into `dir` (`NAME-path3d.png`, ...); returns the files written.
pub fn plot_all(run: &Series, dir: &Path) -> anyhow::Result<Vec<PathBuf>> {
    ensure_font()?;
    if run.t_s.is_empty() {
        return Err(anyhow!("plot: the run recorded no samples"));
    }
    type Plot = fn(&Series, &Path) -> anyhow::Result<()>;
    let plots: [(&str, Plot); 6] = [
        ("path3d", path3d),
        ("path2d", path2d),
        ("attitude", attitude),
        ("effort", effort),
        ("rotors", rotors),
        ("crossing", crossing),
    ];
    let mut files = Vec::new();
    for (name, f) in plots {
        let file = dir.join(format!("{}-{name}.png", run.name));
        f(run, &file)?;
        files.push(file);
    }
    Ok(files)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn test_phases_of_a_dive_and_a_climb() {
        let t: Vec<f64> = (0..10).map(f64::from).collect();
        let m = [0, 1, 2, 3, 4, 4, 5, 6, 0, 0];
        assert_eq!(
            phases(&t, &m),
            vec![
                Phase {
                    kind: "entry",
                    t0_s: 1.0,
                    t1_s: 4.0
                },
                Phase {
                    kind: "exit",
                    t0_s: 6.0,
                    t1_s: 8.0
                },
            ]
        );
        // A phase still open at the end closes there; no crossing, no phase.
        assert_eq!(phases(&t[..3], &[0, 7, 7]).len(), 1);
        assert!(phases(&t, &[0; 10]).is_empty());
    }

    #[test]
    fn test_gaps_split_lines_and_points_stay_in_the_panel() {
        let t = [0.0, 1.0, 2.0, 3.0, 4.0, 5.0];
        let v = [1.0, 2.0, f64::NAN, 3.0, f64::INFINITY, 0.0];
        let (lo, hi) = range(v.iter().copied());
        // The range covers the finite values only, padded.
        assert!(lo < 0.0 && hi > 3.0 && hi < 3.5, "{lo} {hi}");
        let pieces = segments(t.iter().copied().zip(v.iter().copied()), (lo, hi));
        assert_eq!(
            pieces,
            vec![
                vec![(0.0, 1.0), (1.0, 2.0)],
                vec![(3.0, 3.0)],
                vec![(5.0, 0.0)]
            ]
        );
        for (_, y) in pieces.iter().flatten() {
            assert!((lo..=hi).contains(y));
        }
        // A value outside the range (never from `range`, but from a fixed one) is held inside.
        let held = segments([(0.0, -5.0), (1.0, 5.0)].into_iter(), (0.0, 1.0));
        assert_eq!(held, vec![vec![(0.0, 0.0), (1.0, 1.0)]]);
        assert!(segments([(0.0, f64::NAN)].into_iter(), (0.0, 1.0)).is_empty());
    }

    #[test]
    fn test_tick_labels_have_no_trailing_zeros_nor_minus_zero() {
        assert_eq!(tick_label(7000.0, 7500.0), "7000");
        assert_eq!(tick_label(-0.0, 2.0), "0");
        assert_eq!(tick_label(-1e-17, 2.0), "0");
        assert_eq!(tick_label(-0.2, 2.0), "-0.2");
        assert_eq!(tick_label(0.1 + 0.2, 2.0), "0.3");
        assert_eq!(tick_label(0.05, 0.3), "0.05");
        assert_eq!(tick_label(2.5, 25.0), "2.5");
        assert_eq!(tick_label(18.0, 20.0), "18");
    }

    #[test]
    fn test_a_vertical_dive_from_above_gets_a_readable_span() {
        // x and y never move: a span of XY_MIN_SPAN_M around them, not a millimetre
        let (lo, hi) = range_min_span([2.0, 2.0, 2.0].into_iter(), XY_MIN_SPAN_M);
        assert_eq!((lo, hi), (1.5, 2.5));
        // a path that moves keeps its own padded range
        let (lo, hi) = range_min_span([0.0, 10.0].into_iter(), XY_MIN_SPAN_M);
        assert!(lo < 0.0 && hi > 10.0 && hi - lo < 12.0);
    }
}
