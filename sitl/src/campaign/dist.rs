//! Dispersion forms of a campaign file and their draws. A key's value is one of
//!
//! - a number, boolean or array: fixed;
//! - `{ normal = [mean, sd] }`, optionally `truncate = [lo, hi]` (the normal conditioned on the
//!   window, drawn by inverse CDF);
//! - `{ uniform = [lo, hi] }`; `{ choice = [a, b, ...] }` (equally likely); `{ integer = [lo, hi] }`
//!   (a whole number, e.g. a turbulence seed);
//! - any of the number forms with `relative = true`: the number drawn is a fraction of the nominal
//!   value, value = nominal (1 + x), so `{ uniform = [-0.05, 0.05], relative = true }` is +-5 %;
//! - for an array key: an array of the forms above, one per component, or for a 3-vector a
//!   horizontal vector of random speed and direction, `{ speed = FORM, toward_deg = FORM }`
//!   (compass degrees the vector points to: 0 north, 90 east) with an optional `up = FORM`.
//!
//! Each drawn number is a column of runs.csv and has its own random stream keyed by the column's
//! name ([`super::rng::Stream`]).

use toml::Value;

use super::rng::{normal_cdf, normal_quantile, Stream};

/// What kind of value a key holds (from the schema of the file it belongs to).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Kind {
    /// A real number.
    Float,
    /// A non-negative whole number.
    Integer,
    /// true / false (drawn as 1 / 0).
    Boolean,
    /// An array of this many real numbers.
    Array(usize),
}

/// A distribution of one number.
#[derive(Debug, Clone, PartialEq)]
pub enum Scalar {
    /// Always this value.
    Fixed(f64),
    /// Normal (mean, standard deviation), optionally conditioned on [lo, hi].
    Normal {
        /// Mean.
        mean: f64,
        /// Standard deviation (>= 0).
        sd: f64,
        /// Truncation window.
        truncate: Option<(f64, f64)>,
    },
    /// Uniform on [lo, hi].
    Uniform {
        /// Lower end.
        lo: f64,
        /// Upper end.
        hi: f64,
    },
    /// One of these, equally likely.
    Choice(Vec<f64>),
    /// A whole number in [lo, hi], equally likely.
    Integer {
        /// Lower end.
        lo: i64,
        /// Upper end.
        hi: i64,
    },
}

/// A number's distribution and whether it is relative to the nominal value.
#[derive(Debug, Clone, PartialEq)]
pub struct ScalarSpec {
    /// The distribution of the number drawn.
    pub dist: Scalar,
    /// value = nominal (1 + x) instead of x.
    pub relative: bool,
}

/// How a key is dispersed.
#[derive(Debug, Clone, PartialEq)]
pub enum Spec {
    /// One number (or boolean).
    Scalar(ScalarSpec),
    /// An array, one form per component.
    Components(Vec<ScalarSpec>),
    /// A 3-vector (east, north, up): horizontal speed and compass direction, optional up.
    Polar {
        /// Horizontal magnitude.
        speed: ScalarSpec,
        /// Compass direction the vector points to [deg], 0 north, 90 east.
        toward_deg: ScalarSpec,
        /// Vertical component (0 if absent).
        up: Option<ScalarSpec>,
    },
}

fn num(v: &Value) -> Option<f64> {
    match v {
        Value::Float(f) => Some(*f),
        Value::Integer(i) => Some(*i as f64),
        _ => None,
    }
}

fn pair(v: &Value, form: &str) -> Result<(f64, f64), String> {
    match v
        .as_array()
        .map(|a| a.iter().map(num).collect::<Option<Vec<f64>>>())
    {
        Some(Some(a)) if a.len() == 2 && a.iter().all(|x| x.is_finite()) => Ok((a[0], a[1])),
        _ => Err(format!(
            "{form} needs two finite numbers, e.g. {form} = [a, b]"
        )),
    }
}

/// Parse the form of a single number (or boolean) key.
pub fn parse_scalar(v: &Value, kind: Kind) -> Result<ScalarSpec, String> {
    let spec = match v {
        Value::Float(_) | Value::Integer(_) => {
            let x = num(v).unwrap_or(f64::NAN);
            if !x.is_finite() {
                return Err("a fixed value must be finite".into());
            }
            ScalarSpec {
                dist: Scalar::Fixed(x),
                relative: false,
            }
        }
        Value::Boolean(b) => ScalarSpec {
            dist: Scalar::Fixed(f64::from(u8::from(*b))),
            relative: false,
        },
        Value::Table(t) => parse_table(t)?,
        _ => return Err("expected a number or a table such as { normal = [mean, sd] }".into()),
    };
    check_kind(v, &spec, kind)?;
    Ok(spec)
}

fn parse_table(t: &toml::Table) -> Result<ScalarSpec, String> {
    const FORMS: [&str; 4] = ["normal", "uniform", "choice", "integer"];
    for k in t.keys() {
        if !FORMS.contains(&k.as_str()) && k != "relative" && k != "truncate" {
            return Err(format!(
                "unknown field `{k}` (forms: normal, uniform, choice, integer; options: relative, \
                 truncate)"
            ));
        }
    }
    let forms: Vec<&str> = FORMS
        .iter()
        .copied()
        .filter(|f| t.contains_key(*f))
        .collect();
    if forms.len() != 1 {
        return Err("give exactly one of normal, uniform, choice, integer".into());
    }
    let relative = match t.get("relative") {
        None => false,
        Some(Value::Boolean(b)) => *b,
        Some(_) => return Err("relative must be true or false".into()),
    };
    let v = &t[forms[0]];
    let dist = match forms[0] {
        "normal" => {
            let (mean, sd) = pair(v, "normal")?;
            if sd < 0.0 {
                return Err(format!("normal: sd = {sd} < 0"));
            }
            let truncate = match t.get("truncate") {
                None => None,
                Some(w) => {
                    let (lo, hi) = pair(w, "truncate")?;
                    if lo > hi {
                        return Err(format!("truncate: lo = {lo} > hi = {hi}"));
                    }
                    let p = if sd > 0.0 {
                        normal_cdf((hi - mean) / sd) - normal_cdf((lo - mean) / sd)
                    } else if (lo..=hi).contains(&mean) {
                        1.0
                    } else {
                        0.0
                    };
                    if p.is_nan() || p <= 1e-12 {
                        return Err(format!(
                            "truncate = [{lo}, {hi}] leaves no probability for normal = [{mean}, {sd}]"
                        ));
                    }
                    Some((lo, hi))
                }
            };
            Scalar::Normal { mean, sd, truncate }
        }
        "uniform" => {
            let (lo, hi) = pair(v, "uniform")?;
            if lo > hi {
                return Err(format!("uniform: lo = {lo} > hi = {hi}"));
            }
            Scalar::Uniform { lo, hi }
        }
        "choice" => {
            let Some(a) = v.as_array() else {
                return Err("choice needs an array, e.g. choice = [1000.0, 1025.0]".into());
            };
            if a.is_empty() {
                return Err("choice is empty".into());
            }
            let mut out = Vec::with_capacity(a.len());
            for x in a {
                match (num(x), x) {
                    (Some(f), _) if f.is_finite() => out.push(f),
                    (_, Value::Boolean(b)) => out.push(f64::from(u8::from(*b))),
                    _ => return Err("choice values must be finite numbers or booleans".into()),
                }
            }
            Scalar::Choice(out)
        }
        _ => {
            let ints = v.as_array().map(|a| {
                a.iter()
                    .map(Value::as_integer)
                    .collect::<Option<Vec<i64>>>()
            });
            let Some(Some(a)) = ints.filter(|a| a.as_ref().is_some_and(|a| a.len() == 2)) else {
                return Err("integer needs two whole numbers, e.g. integer = [1, 1000]".into());
            };
            if a[0] > a[1] {
                return Err(format!("integer: lo = {} > hi = {}", a[0], a[1]));
            }
            Scalar::Integer { lo: a[0], hi: a[1] }
        }
    };
    if t.contains_key("truncate") && !matches!(dist, Scalar::Normal { .. }) {
        return Err("truncate applies to normal only".into());
    }
    Ok(ScalarSpec { dist, relative })
}

fn check_kind(v: &Value, spec: &ScalarSpec, kind: Kind) -> Result<(), String> {
    let whole = |x: f64| x.fract() == 0.0 && x >= 0.0 && x <= i64::MAX as f64;
    let bools = |x: f64| x == 0.0 || x == 1.0;
    match kind {
        Kind::Float | Kind::Array(_) => {
            if matches!(v, Value::Boolean(_))
                || matches!(v, Value::Table(t) if t.get("choice").and_then(Value::as_array)
                    .is_some_and(|a| a.iter().any(Value::is_bool)))
            {
                return Err("expected numbers, found booleans".into());
            }
            Ok(())
        }
        Kind::Integer => {
            let ok = !spec.relative
                && match &spec.dist {
                    Scalar::Fixed(x) => whole(*x) && v.is_integer(),
                    Scalar::Integer { lo, .. } => *lo >= 0,
                    Scalar::Choice(c) => {
                        c.iter().all(|x| whole(*x))
                            && v.get("choice")
                                .and_then(Value::as_array)
                                .is_some_and(|a| a.iter().all(Value::is_integer))
                    }
                    _ => false,
                };
            if ok {
                Ok(())
            } else {
                Err(
                    "a whole-number key takes a non-negative integer, { integer = [lo, hi] } or a \
                     choice of integers"
                        .into(),
                )
            }
        }
        Kind::Boolean => {
            let ok = !spec.relative
                && match &spec.dist {
                    Scalar::Fixed(x) => bools(*x) && v.is_bool(),
                    Scalar::Choice(c) => {
                        c.iter().all(|x| bools(*x))
                            && v.get("choice")
                                .and_then(Value::as_array)
                                .is_some_and(|a| a.iter().all(Value::is_bool))
                    }
                    _ => false,
                };
            if ok {
                Ok(())
            } else {
                Err("a true/false key takes true, false or { choice = [true, false] }".into())
            }
        }
    }
}

/// Parse the form of a key of `kind`.
pub fn parse(v: &Value, kind: Kind) -> Result<Spec, String> {
    let Kind::Array(n) = kind else {
        return parse_scalar(v, kind).map(Spec::Scalar);
    };
    match v {
        Value::Array(a) => {
            if a.len() != n {
                return Err(format!("expected {n} components, found {}", a.len()));
            }
            let c = a
                .iter()
                .enumerate()
                .map(|(i, x)| parse_scalar(x, Kind::Float).map_err(|e| format!("[{i}]: {e}")))
                .collect::<Result<Vec<_>, _>>()?;
            Ok(Spec::Components(c))
        }
        Value::Table(t) if t.contains_key("speed") || t.contains_key("toward_deg") => {
            if n != 3 {
                return Err("speed/toward_deg need a 3-vector key".into());
            }
            for k in t.keys() {
                if !["speed", "toward_deg", "up"].contains(&k.as_str()) {
                    return Err(format!(
                        "unknown field `{k}` of a vector (speed, toward_deg, up)"
                    ));
                }
            }
            let part = |k: &str| -> Result<ScalarSpec, String> {
                let v = t
                    .get(k)
                    .ok_or_else(|| format!("a vector of random direction needs `{k}`"))?;
                let s = parse_scalar(v, Kind::Float).map_err(|e| format!("{k}: {e}"))?;
                if s.relative {
                    return Err(format!("{k}: relative does not apply to a vector's parts"));
                }
                Ok(s)
            };
            let speed = part("speed")?;
            let toward_deg = part("toward_deg")?;
            let up = if t.contains_key("up") {
                Some(part("up")?)
            } else {
                None
            };
            Ok(Spec::Polar {
                speed,
                toward_deg,
                up,
            })
        }
        _ => Err(format!(
            "expected an array of {n} forms, or {{ speed = FORM, toward_deg = FORM }} for a vector"
        )),
    }
}

impl ScalarSpec {
    /// Draw the value (nominal applied if relative).
    pub fn draw(&self, s: &mut Stream, nominal: f64) -> f64 {
        let x = match &self.dist {
            Scalar::Fixed(v) => *v,
            Scalar::Normal { mean, sd, truncate } => {
                if *sd == 0.0 {
                    *mean
                } else {
                    let u = s.open01();
                    match truncate {
                        None => mean + sd * normal_quantile(u),
                        Some((lo, hi)) => {
                            let a = normal_cdf((lo - mean) / sd);
                            let b = normal_cdf((hi - mean) / sd);
                            let p = (a + u * (b - a)).clamp(f64::MIN_POSITIVE, 1.0 - f64::EPSILON);
                            (mean + sd * normal_quantile(p)).clamp(*lo, *hi)
                        }
                    }
                }
            }
            Scalar::Uniform { lo, hi } => lo + s.open01() * (hi - lo),
            Scalar::Choice(c) => c[s.integer(0, c.len() as i64 - 1) as usize],
            Scalar::Integer { lo, hi } => s.integer(*lo, *hi) as f64,
        };
        if self.relative {
            nominal * (1.0 + x)
        } else {
            x
        }
    }

    /// Every extreme value a draw can take (all of them for a choice), or None when unbounded (an
    /// untruncated normal).
    pub fn extremes(&self, nominal: f64) -> Option<Vec<f64>> {
        let raw = match &self.dist {
            Scalar::Fixed(v) => vec![*v],
            Scalar::Normal { mean, sd, truncate } => match (truncate, *sd == 0.0) {
                (_, true) => vec![*mean],
                (Some((lo, hi)), false) => vec![*lo, *hi],
                (None, false) => return None,
            },
            Scalar::Uniform { lo, hi } => vec![*lo, *hi],
            Scalar::Choice(c) => c.clone(),
            Scalar::Integer { lo, hi } => vec![*lo as f64, *hi as f64],
        };
        Some(if self.relative {
            raw.into_iter().map(|x| nominal * (1.0 + x)).collect()
        } else {
            raw
        })
    }

    /// Whether every draw gives the same value.
    pub fn is_fixed(&self) -> bool {
        match &self.dist {
            Scalar::Fixed(_) => true,
            Scalar::Normal { sd, .. } => *sd == 0.0,
            Scalar::Uniform { lo, hi } => lo == hi,
            Scalar::Choice(c) => c.iter().all(|x| *x == c[0]),
            Scalar::Integer { lo, hi } => lo == hi,
        }
    }
}

impl Spec {
    /// The drawn numbers' names, appended to the key: `""` for a scalar, `[i]` per component,
    /// `.speed`, `.toward_deg` (and `.up`) for a vector of random direction.
    pub fn suffixes(&self) -> Vec<String> {
        match self {
            Spec::Scalar(_) => vec![String::new()],
            Spec::Components(c) => (0..c.len()).map(|i| format!("[{i}]")).collect(),
            Spec::Polar { up, .. } => {
                let mut v = vec![".speed".to_string(), ".toward_deg".to_string()];
                if up.is_some() {
                    v.push(".up".into());
                }
                v
            }
        }
    }

    /// The parts, in the order of [`Spec::suffixes`].
    pub fn parts(&self) -> Vec<&ScalarSpec> {
        match self {
            Spec::Scalar(s) => vec![s],
            Spec::Components(c) => c.iter().collect(),
            Spec::Polar {
                speed,
                toward_deg,
                up,
            } => {
                let mut v = vec![speed, toward_deg];
                v.extend(up.iter());
                v
            }
        }
    }

    /// The value the drawn parts make, as the key's components (one for a scalar).
    pub fn combine(&self, drawn: &[f64]) -> Vec<f64> {
        match self {
            Spec::Polar { .. } => {
                let (s, th) = (drawn[0], drawn[1].to_radians());
                let up = drawn.get(2).copied().unwrap_or(0.0);
                vec![s * th.sin(), s * th.cos(), up]
            }
            _ => drawn.to_vec(),
        }
    }

    /// Whether every run gets the same value.
    pub fn is_fixed(&self) -> bool {
        self.parts().iter().all(|p| p.is_fixed())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn v(s: &str) -> Value {
        format!("x = {s}").parse::<toml::Table>().unwrap()["x"].clone()
    }

    #[test]
    fn the_issue_forms_parse() {
        assert_eq!(
            parse(&v("{ normal = [1.2, 0.05] }"), Kind::Float).unwrap(),
            Spec::Scalar(ScalarSpec {
                dist: Scalar::Normal {
                    mean: 1.2,
                    sd: 0.05,
                    truncate: None
                },
                relative: false
            })
        );
        for s in [
            "{ uniform = [1.9e-3, 2.1e-3] }",
            "{ choice = [1000.0, 1025.0] }",
            "0.9",
            "{ uniform = [-0.05, 0.05], relative = true }",
            "{ normal = [1.2, 0.05], truncate = [1.1, 1.3] }",
        ] {
            parse(&v(s), Kind::Float).unwrap_or_else(|e| panic!("{s}: {e}"));
        }
        parse(&v("{ integer = [1, 1000] }"), Kind::Integer).unwrap();
        parse(&v("{ choice = [true, false] }"), Kind::Boolean).unwrap();
        parse(
            &v("{ speed = { uniform = [0.0, 0.3] }, toward_deg = { uniform = [0.0, 360.0] } }"),
            Kind::Array(3),
        )
        .unwrap();
        parse(&v("[0.0, { normal = [0.0, 1.0] }, 0.0]"), Kind::Array(3)).unwrap();
    }

    #[test]
    fn impossible_forms_are_refused_with_the_reason() {
        for (s, kind, why) in [
            ("{ normal = [1.2, -0.05] }", Kind::Float, "sd = -0.05 < 0"),
            ("{ uniform = [2.0, 1.0] }", Kind::Float, "lo = 2 > hi = 1"),
            ("{ choice = [] }", Kind::Float, "choice is empty"),
            ("{ integer = [5, 1] }", Kind::Integer, "lo = 5 > hi = 1"),
            (
                "{ normal = [0.0, 1.0], truncate = [1.0, 0.0] }",
                Kind::Float,
                "lo = 1 > hi = 0",
            ),
            (
                "{ normal = [0.0, 1.0], truncate = [50.0, 60.0] }",
                Kind::Float,
                "no probability",
            ),
            (
                "{ uniform = [0.0, 1.0], truncate = [0.0, 1.0] }",
                Kind::Float,
                "normal only",
            ),
            (
                "{ gauss = [1.0, 2.0] }",
                Kind::Float,
                "unknown field `gauss`",
            ),
            (
                "{ normal = [1.0, 2.0], uniform = [1.0, 2.0] }",
                Kind::Float,
                "exactly one",
            ),
            ("{ normal = [1.0] }", Kind::Float, "two finite numbers"),
            ("\"heavy\"", Kind::Float, "expected a number"),
            ("1.5", Kind::Integer, "whole-number"),
            ("{ uniform = [0.0, 1.0] }", Kind::Boolean, "true/false"),
            ("[1.0, 2.0]", Kind::Array(3), "3 components"),
            ("{ speed = 1.0 }", Kind::Array(3), "needs `toward_deg`"),
            ("true", Kind::Float, "booleans"),
        ] {
            let e = parse(&v(s), kind).unwrap_err();
            assert!(e.contains(why), "{s}: {e}");
        }
    }

    #[test]
    fn draws_follow_their_distribution() {
        let n = 20_000;
        let mut s = Stream::new(3, 0, "k");
        let normal = ScalarSpec {
            dist: Scalar::Normal {
                mean: 1.2,
                sd: 0.05,
                truncate: None,
            },
            relative: false,
        };
        let xs: Vec<f64> = (0..n).map(|_| normal.draw(&mut s, 0.0)).collect();
        let mean = xs.iter().sum::<f64>() / n as f64;
        let sd = (xs.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / n as f64).sqrt();
        assert!(
            (mean - 1.2).abs() < 0.002 && (sd - 0.05).abs() < 0.002,
            "{mean} {sd}"
        );
        let trunc = ScalarSpec {
            dist: Scalar::Normal {
                mean: 0.0,
                sd: 1.0,
                truncate: Some((0.5, 1.0)),
            },
            relative: false,
        };
        assert!((0..n).all(|_| (0.5..=1.0).contains(&trunc.draw(&mut s, 0.0))));
        let rel = ScalarSpec {
            dist: Scalar::Uniform {
                lo: -0.05,
                hi: 0.05,
            },
            relative: true,
        };
        let ys: Vec<f64> = (0..n).map(|_| rel.draw(&mut s, 2.0)).collect();
        assert!(ys.iter().all(|y| (1.9..=2.1).contains(y)));
        assert!(ys.iter().any(|y| *y < 1.91) && ys.iter().any(|y| *y > 2.09));
        assert_eq!(rel.extremes(2.0).unwrap(), vec![2.0 * 0.95, 2.0 * 1.05]);
        assert_eq!(normal.extremes(0.0), None);
        let polar = parse(
            &v("{ speed = { uniform = [0.0, 0.3] }, toward_deg = 90.0 }"),
            Kind::Array(3),
        )
        .unwrap();
        let c = polar.combine(&[0.2, 90.0]);
        assert!((c[0] - 0.2).abs() < 1e-15 && c[1].abs() < 1e-15 && c[2] == 0.0);
        assert_eq!(polar.suffixes(), vec![".speed", ".toward_deg"]);
    }
}
