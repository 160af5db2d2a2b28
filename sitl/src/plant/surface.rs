//! The moving sea surface (`shared/spec/waves.md` section 1): a sum of linear deep-water (Airy)
//! components, given in the vehicle file or a `waves.csv`, or drawn once from a seeded JONSWAP
//! spectrum with cos^2s spreading. Evaluated once per plant step at a few points ([`Sea::sample`]).

use std::f64::consts::{PI, TAU};

use nalgebra::Vector3;

/// One regular component, as the table `waves.csv` holds it (ENU, direction of travel from east
/// toward north).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WaveComponent {
    /// A_j [m].
    pub amplitude_m: f64,
    /// w_j [rad/s].
    pub omega_rad_s: f64,
    /// beta_j [rad], where the crests move to.
    pub direction_rad: f64,
    /// phi_j [rad].
    pub phase_rad: f64,
}

/// A component with the constants evaluation needs.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Term {
    a: f64,
    w: f64,
    /// k_j = w_j^2 / g.
    k: f64,
    /// k cos beta, k sin beta.
    kx: f64,
    ky: f64,
    cb: f64,
    sb: f64,
    phi: f64,
}

/// The sea at one point at one instant (spec section 1).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PointSample {
    /// eta [m] at the point's (x, y).
    pub eta_m: f64,
    /// Surface normal n (unit, ENU).
    pub normal_enu: Vector3<f64>,
    /// u_w [m/s], ENU, with s_j from the point's depth below the local surface.
    pub velocity_enu_m_s: Vector3<f64>,
    /// a_w [m/s^2], ENU.
    pub accel_enu_m_s2: Vector3<f64>,
}

impl PointSample {
    /// Flat, still water.
    pub const CALM: PointSample = PointSample {
        eta_m: 0.0,
        normal_enu: Vector3::new(0.0, 0.0, 1.0),
        velocity_enu_m_s: Vector3::new(0.0, 0.0, 0.0),
        accel_enu_m_s2: Vector3::new(0.0, 0.0, 0.0),
    };
}

/// The surface: N components.
#[derive(Debug, Clone, PartialEq)]
pub struct Sea {
    terms: Vec<Term>,
    components: Vec<WaveComponent>,
}

impl Sea {
    /// A sea of these components under gravity `g_m_s2`.
    pub fn new(components: &[WaveComponent], g_m_s2: f64) -> Sea {
        let terms = components
            .iter()
            .map(|c| {
                let k = c.omega_rad_s * c.omega_rad_s / g_m_s2;
                let (sb, cb) = c.direction_rad.sin_cos();
                Term {
                    a: c.amplitude_m,
                    w: c.omega_rad_s,
                    k,
                    kx: k * cb,
                    ky: k * sb,
                    cb,
                    sb,
                    phi: c.phase_rad,
                }
            })
            .collect::<Vec<_>>();
        Sea {
            terms,
            components: components.to_vec(),
        }
    }

    /// The components (as given or drawn).
    pub fn components(&self) -> &[WaveComponent] {
        &self.components
    }

    /// The smallest wavenumber k_min [1/m] (infinity without components).
    pub fn k_min(&self) -> f64 {
        self.terms.iter().map(|t| t.k).fold(f64::INFINITY, f64::min)
    }

    /// eta(x, y, t) [m].
    pub fn eta(&self, x: f64, y: f64, t: f64) -> f64 {
        self.terms
            .iter()
            .map(|c| c.a * (c.kx * x + c.ky * y - c.w * t + c.phi).cos())
            .sum()
    }

    /// A scratch buffer for [`Sea::sample`] (one entry per component).
    pub fn scratch(&self) -> Vec<(f64, f64)> {
        vec![(0.0, 0.0); self.terms.len()]
    }

    /// The sea at `p` (ENU) at `t`: eta; the normal if `normal`; the Wheeler-stretched u_w, a_w
    /// (s_j = exp(k_j min(z - eta, 0))) if the point is at most `motion_below_m` above the local
    /// surface (else zero: a point well above the water needs no water motion). `scratch` is
    /// [`Sea::scratch`].
    #[inline]
    pub fn sample(
        &self,
        p: &Vector3<f64>,
        t: f64,
        normal: bool,
        motion_below_m: f64,
        scratch: &mut [(f64, f64)],
    ) -> PointSample {
        let (mut eta, mut dx, mut dy) = (0.0, 0.0, 0.0);
        for (c, cs) in self.terms.iter().zip(scratch.iter_mut()) {
            let (s, co) = (c.kx * p.x + c.ky * p.y - c.w * t + c.phi).sin_cos();
            *cs = (co, s);
            eta += c.a * co;
            if normal {
                // d eta/dx = -sum A k cos(beta) sin(theta)
                dx -= c.a * c.kx * s;
                dy -= c.a * c.ky * s;
            }
        }
        let mut out = PointSample {
            eta_m: eta,
            normal_enu: if normal {
                Vector3::new(-dx, -dy, 1.0).normalize()
            } else {
                Vector3::z()
            },
            velocity_enu_m_s: Vector3::zeros(),
            accel_enu_m_s2: Vector3::zeros(),
        };
        let d = p.z - eta;
        if d <= motion_below_m {
            let depth = d.min(0.0);
            let (mut u, mut a) = (Vector3::zeros(), Vector3::zeros());
            for (c, &(co, s)) in self.terms.iter().zip(scratch.iter()) {
                let sj = if depth == 0.0 {
                    1.0
                } else {
                    (c.k * depth).exp()
                };
                let wa = c.w * c.a * sj;
                let hc = wa * co;
                u += Vector3::new(c.cb * hc, c.sb * hc, wa * s);
                let w2a = c.w * wa;
                let hs = w2a * s;
                a += Vector3::new(c.cb * hs, c.sb * hs, -w2a * co);
            }
            out.velocity_enu_m_s = u;
            out.accel_enu_m_s2 = a;
        }
        out
    }
}

/// The spectrum's inputs (`[surface]` of the vehicle file).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SpectrumSpec {
    /// Hs [m].
    pub hs_m: f64,
    /// Tp [s].
    pub tp_s: f64,
    /// gamma [-].
    pub gamma: f64,
    /// beta0 [rad].
    pub direction_rad: f64,
    /// s of cos^2s; 0 = long-crested.
    pub spreading_s: f64,
    /// N.
    pub n_components: usize,
    /// Band [w_min_factor wp, w_max_factor wp].
    pub w_min_factor: f64,
    /// See `w_min_factor`.
    pub w_max_factor: f64,
}

/// JONSWAP S(w) [m^2 s] (DNV-RP-C205 3.5.5).
pub fn jonswap(w: f64, hs_m: f64, tp_s: f64, gamma: f64) -> f64 {
    let wp = TAU / tp_s;
    let pm = 5.0 / 16.0 * hs_m * hs_m * wp.powi(4) * w.powi(-5) * (-1.25 * (w / wp).powi(-4)).exp();
    let sigma = if w <= wp { 0.07 } else { 0.09 };
    let r = (-0.5 * ((w - wp) / (sigma * wp)).powi(2)).exp();
    (1.0 - 0.287 * gamma.ln()) * pm * gamma.powf(r)
}

/// The seeded source of the sea (SplitMix64 on its own stream of `environment.seed`).
struct SeaRng(u64);

impl SeaRng {
    /// Keeps the sea's draws apart from the turbulence's, which uses `seed` itself.
    const STREAM: u64 = 0x5345_4153_5441_5445; // "SEASTATE"

    fn new(seed: u64) -> Self {
        SeaRng(seed ^ Self::STREAM)
    }

    fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }

    /// Uniform in [0, 1).
    fn unit(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
    }
}

/// Draw the components of a spectrum (spec section 1, "Discretisation"): for j = 0..N, in this
/// order, u_j (the point in bin j), phi_j = 2 pi u, then beta_j by rejection from
/// cos^2s((b - beta0)/2) with b = beta0 + pi (2 u - 1) (none for s = 0: all at beta0).
pub fn draw_spectrum(spec: &SpectrumSpec, seed: u64) -> Vec<WaveComponent> {
    let mut rng = SeaRng::new(seed);
    let wp = TAU / spec.tp_s;
    let (lo, hi) = (spec.w_min_factor * wp, spec.w_max_factor * wp);
    let n = spec.n_components;
    let dw = (hi - lo) / n as f64;
    (0..n)
        .map(|j| {
            let w = lo + (j as f64 + rng.unit()) * dw;
            let a = (2.0 * jonswap(w, spec.hs_m, spec.tp_s, spec.gamma) * dw).sqrt();
            let phase = TAU * rng.unit();
            let direction = if spec.spreading_s == 0.0 {
                spec.direction_rad
            } else {
                loop {
                    let b = PI * (2.0 * rng.unit() - 1.0);
                    if rng.unit() <= (0.5 * b).cos().powf(2.0 * spec.spreading_s) {
                        break wrap_pi(spec.direction_rad + b);
                    }
                }
            };
            WaveComponent {
                amplitude_m: a,
                omega_rad_s: w,
                direction_rad: direction,
                phase_rad: phase,
            }
        })
        .collect()
}

/// An angle in (-pi, pi].
fn wrap_pi(a: f64) -> f64 {
    let mut b = a % TAU;
    if b > PI {
        b -= TAU;
    } else if b <= -PI {
        b += TAU;
    }
    b
}

/// `waves.csv`: header and one row per component, every value in Rust's shortest round-trip form.
pub fn table_csv(components: &[WaveComponent]) -> String {
    let mut s = String::from("j,amplitude_m,omega_rad_s,direction_rad,phase_rad\n");
    for (j, c) in components.iter().enumerate() {
        s.push_str(&format!(
            "{j},{},{},{},{}\n",
            c.amplitude_m, c.omega_rad_s, c.direction_rad, c.phase_rad
        ));
    }
    s
}

/// Write `waves.csv` of these components to `path` (a run's record of its sea).
pub fn write_table(path: &std::path::Path, components: &[WaveComponent]) -> std::io::Result<()> {
    std::fs::write(path, table_csv(components))
}

/// Parse a `waves.csv`; the error says the line and the rule.
pub fn parse_table_csv(text: &str) -> Result<Vec<WaveComponent>, String> {
    let mut lines = text
        .lines()
        .enumerate()
        .filter(|(_, l)| !l.trim().is_empty());
    let (_, header) = lines.next().ok_or("empty file: no header")?;
    let names: Vec<&str> = header.split(',').map(str::trim).collect();
    let col = |name: &str| {
        names
            .iter()
            .position(|n| *n == name)
            .ok_or(format!("line 1: no column `{name}`"))
    };
    let cols = [
        col("amplitude_m")?,
        col("omega_rad_s")?,
        col("direction_rad")?,
        col("phase_rad")?,
    ];
    let mut out = Vec::new();
    for (i, line) in lines {
        let fields: Vec<&str> = line.split(',').map(str::trim).collect();
        let mut v = [0.0; 4];
        for (k, (&c, name)) in cols
            .iter()
            .zip(["amplitude_m", "omega_rad_s", "direction_rad", "phase_rad"])
            .enumerate()
        {
            let f = fields
                .get(c)
                .ok_or(format!("line {}: no field `{name}`", i + 1))?;
            v[k] = f
                .parse::<f64>()
                .ok()
                .filter(|x| x.is_finite())
                .ok_or(format!(
                    "line {}: `{name}` = `{f}`: not a finite number",
                    i + 1
                ))?;
        }
        if v[0] < 0.0 {
            return Err(format!(
                "line {}: amplitude_m = {} must be >= 0",
                i + 1,
                v[0]
            ));
        }
        if v[1] <= 0.0 {
            return Err(format!(
                "line {}: omega_rad_s = {} must be > 0",
                i + 1,
                v[1]
            ));
        }
        out.push(WaveComponent {
            amplitude_m: v[0],
            omega_rad_s: v[1],
            direction_rad: v[2],
            phase_rad: v[3],
        });
    }
    if out.is_empty() {
        return Err("no components".into());
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn one(a: f64, t: f64, dir: f64) -> Sea {
        Sea::new(
            &[WaveComponent {
                amplitude_m: a,
                omega_rad_s: TAU / t,
                direction_rad: dir,
                phase_rad: 0.0,
            }],
            9.81,
        )
    }

    #[test]
    fn one_component_is_airy() {
        let sea = one(0.2, 3.0, 0.0);
        let mut sc = sea.scratch();
        let s = sea.sample(&Vector3::new(0.0, 0.0, 0.2), 0.0, true, 0.0, &mut sc);
        assert!((s.eta_m - 0.2).abs() < 1e-15);
        // at a crest, at the surface: horizontal velocity w A along beta, vertical 0
        let w = TAU / 3.0;
        assert!((s.velocity_enu_m_s.x - w * 0.2).abs() < 1e-12);
        assert!(s.velocity_enu_m_s.z.abs() < 1e-12);
        assert!((s.accel_enu_m_s2.z + w * w * 0.2).abs() < 1e-12);
        // deeper: exp(k d) from the local surface
        let k = w * w / 9.81;
        let d = sea.sample(&Vector3::new(0.0, 0.0, 0.2 - 1.0), 0.0, false, 0.0, &mut sc);
        assert!((d.velocity_enu_m_s.x - w * 0.2 * (-k).exp()).abs() < 1e-12);
        // the slope: a quarter wavelength on, the surface falls toward +x
        let x = 0.25 * TAU / k;
        let s = sea.sample(
            &Vector3::new(x, 0.0, 0.0),
            0.0,
            true,
            f64::NEG_INFINITY,
            &mut sc,
        );
        assert!(s.eta_m.abs() < 1e-12);
        assert!(
            s.normal_enu.x > 0.0
                && (s.normal_enu.x - (0.2 * k) / (1.0 + (0.2 * k).powi(2)).sqrt()).abs() < 1e-12
        );
    }

    #[test]
    fn table_round_trips_bit_for_bit() {
        let spec = SpectrumSpec {
            hs_m: 0.8,
            tp_s: 4.0,
            gamma: 3.3,
            direction_rad: 0.3,
            spreading_s: 5.0,
            n_components: 32,
            w_min_factor: 0.5,
            w_max_factor: 3.0,
        };
        let c = draw_spectrum(&spec, 7);
        let back = parse_table_csv(&table_csv(&c)).unwrap();
        assert_eq!(c, back);
        assert_ne!(c, draw_spectrum(&spec, 8));
        for bad in [
            "",
            "j,amplitude_m,omega_rad_s,direction_rad\n0,1,1,0\n",
            "j,amplitude_m,omega_rad_s,direction_rad,phase_rad\n",
            "j,amplitude_m,omega_rad_s,direction_rad,phase_rad\n0,-1,1,0,0\n",
            "j,amplitude_m,omega_rad_s,direction_rad,phase_rad\n0,1,0,0,0\n",
            "j,amplitude_m,omega_rad_s,direction_rad,phase_rad\n0,1,nan,0,0\n",
            "j,amplitude_m,omega_rad_s,direction_rad,phase_rad\n0,1,x,0,0\n",
        ] {
            assert!(parse_table_csv(bad).is_err(), "{bad}");
        }
    }

    #[test]
    fn wrap_is_in_range() {
        for a in [-10.0, -PI, 0.0, PI, 3.5, 10.0] {
            let b = wrap_pi(a);
            assert!(b > -PI && b <= PI, "{a} {b}");
            assert!(((a - b) / TAU - ((a - b) / TAU).round()).abs() < 1e-12);
        }
    }
}
