//! The simulated world the firmware's SIM_* parameters describe (issue 5), applied by the host:
//! the plant's [`Environment`] (wind, current, turbulence, d_F / d_M, motor and arm-servo faults)
//! and the MAVLink link (random datagram loss, blackout). The firmware only carries the values
//! ([`SimSettings`]); it never reads them to fly.
//!
//! At boot the SIM_* parameters are set from the vehicle file's `[environment]`, so a ground
//! station reads the world the plant starts in, and changing one SIM_* parameter changes that
//! one thing.

use crate::plant::Environment;
use firmware_core::params::sim::SimSettings;

/// The plant's environment that `s` describes.
pub fn environment(s: &SimSettings) -> Environment {
    let d3 = |v: [f32; 3]| v.map(f64::from);
    Environment {
        wind_enu_m_s: d3(s.wind_enu_m_s),
        current_enu_m_s: d3(s.current_enu_m_s),
        wind_turbulence_m_s: f64::from(s.wind_turbulence_m_s),
        current_turbulence_m_s: f64::from(s.current_turbulence_m_s),
        turbulence_time_s: f64::from(s.turbulence_time_s),
        seed: u64::from(s.seed),
        force_body_n: d3(s.force_body_n),
        moment_body_n_m: d3(s.moment_body_n_m),
        motor_thrust_factor: s.motor_thrust_factor.map(f64::from),
        arm_stuck: s.arm_stuck,
        arm_rate_factor: f64::from(s.arm_rate_factor),
    }
}

/// The SIM_* parameter values of an environment, as (name, value) pairs.
pub fn sim_params(e: &Environment) -> Vec<(&'static str, f32)> {
    let f = |x: f64| x as f32;
    let mut out = vec![
        ("SIM_WIND_E", f(e.wind_enu_m_s[0])),
        ("SIM_WIND_N", f(e.wind_enu_m_s[1])),
        ("SIM_WIND_U", f(e.wind_enu_m_s[2])),
        ("SIM_WIND_TURB", f(e.wind_turbulence_m_s)),
        ("SIM_CUR_E", f(e.current_enu_m_s[0])),
        ("SIM_CUR_N", f(e.current_enu_m_s[1])),
        ("SIM_CUR_U", f(e.current_enu_m_s[2])),
        ("SIM_CUR_TURB", f(e.current_turbulence_m_s)),
        ("SIM_TURB_TAU", f(e.turbulence_time_s)),
        ("SIM_SEED", e.seed as f32),
        ("SIM_DF_X", f(e.force_body_n[0])),
        ("SIM_DF_Y", f(e.force_body_n[1])),
        ("SIM_DF_Z", f(e.force_body_n[2])),
        ("SIM_DM_X", f(e.moment_body_n_m[0])),
        ("SIM_DM_Y", f(e.moment_body_n_m[1])),
        ("SIM_DM_Z", f(e.moment_body_n_m[2])),
        ("SIM_ARM_STUCK", f32::from(u8::from(e.arm_stuck))),
        ("SIM_ARM_RATE", f(e.arm_rate_factor)),
    ];
    for (i, m) in e.motor_thrust_factor.iter().enumerate() {
        out.push((firmware_core::params::sim::motor_param(i), f(*m)));
    }
    out
}

/// Whether two settings describe the same plant environment (the link part aside).
pub fn same_environment(a: &SimSettings, b: &SimSettings) -> bool {
    let link = |s: &SimSettings| SimSettings {
        link_loss_pct: 0.0,
        link_blackout: false,
        ..*s
    };
    link(a) == link(b)
}

/// Random datagram loss and blackouts on the simulated link. Deterministic: the n-th datagram
/// considered meets the same draw in every run.
#[derive(Clone, Debug)]
pub struct LinkFaults {
    state: u64,
    /// Inbound datagrams dropped.
    pub lost_in: u64,
    /// Outbound datagrams dropped (one frame to one peer).
    pub lost_out: u64,
}

/// Seed of the link-loss draws (fixed, independent of the turbulence seed).
const LINK_SEED: u64 = 0x5EED_11AC_0000_0001;

impl Default for LinkFaults {
    fn default() -> Self {
        Self {
            state: LINK_SEED,
            lost_in: 0,
            lost_out: 0,
        }
    }
}

impl LinkFaults {
    /// Whether an inbound datagram is lost under `s` (counted).
    pub fn drop_inbound(&mut self, s: &SimSettings) -> bool {
        let lost = self.draw(s);
        self.lost_in += u64::from(lost);
        lost
    }

    /// Whether an outbound datagram is lost under `s` (counted).
    pub fn drop_outbound(&mut self, s: &SimSettings) -> bool {
        let lost = self.draw(s);
        self.lost_out += u64::from(lost);
        lost
    }

    fn draw(&mut self, s: &SimSettings) -> bool {
        if s.link_blackout {
            return true;
        }
        if s.link_loss_pct.is_nan() || s.link_loss_pct <= 0.0 {
            return false;
        }
        // SplitMix64 (Steele et al. 2014); top 53 bits as a uniform in [0, 1).
        self.state = self.state.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.state;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^= z >> 31;
        let u = (z >> 11) as f64 / (1u64 << 53) as f64;
        u * 100.0 < f64::from(s.link_loss_pct)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use firmware_core::params::ParamStore;

    #[test]
    fn test_default_settings_are_the_default_environment() {
        assert_eq!(environment(&SimSettings::default()), Environment::default());
    }

    #[test]
    fn test_environment_round_trips_through_the_sim_params() {
        let mut env = Environment {
            wind_enu_m_s: [1.5, -2.0, 0.25],
            current_enu_m_s: [0.5, 0.0, -0.125],
            wind_turbulence_m_s: 0.75,
            current_turbulence_m_s: 0.125,
            turbulence_time_s: 2.0,
            seed: 42,
            force_body_n: [0.5, 0.0, -1.0],
            moment_body_n_m: [0.0, 0.0625, 0.0],
            motor_thrust_factor: [1.0, 0.5, 1.0, 0.0],
            arm_stuck: true,
            arm_rate_factor: 0.5,
        };
        let mut store = ParamStore::new();
        for (name, v) in sim_params(&env) {
            store
                .set(name, v)
                .unwrap_or_else(|e| panic!("{name} = {v}: {e:?}"));
        }
        let back = environment(&SimSettings::from_params(&store, false));
        assert_eq!(back, env);
        env.arm_stuck = false;
        assert_ne!(back, env);
    }

    #[test]
    fn test_link_loss_rate_and_blackout() {
        let mut s = SimSettings::default();
        let mut f = LinkFaults::default();
        assert!((0..1000).all(|_| !f.drop_inbound(&s)));
        s.link_loss_pct = 25.0;
        let lost = (0..20_000).filter(|_| f.drop_outbound(&s)).count();
        // Binomial(20000, 0.25): sd ~61; 5 sd either side.
        assert!((4_700..=5_300).contains(&lost), "{lost}");
        assert_eq!(f.lost_out, lost as u64);
        s.link_blackout = true;
        assert!((0..100).all(|_| f.drop_inbound(&s)));
        // Deterministic: a fresh instance draws the same sequence.
        let mut a = LinkFaults::default();
        let mut b = LinkFaults::default();
        s.link_blackout = false;
        let seq = |x: &mut LinkFaults| (0..64).map(|_| x.drop_inbound(&s)).collect::<Vec<_>>();
        assert_eq!(seq(&mut a), seq(&mut b));
    }

    #[test]
    fn test_same_environment_ignores_the_link() {
        let a = SimSettings::default();
        let mut b = a;
        b.link_loss_pct = 50.0;
        b.link_blackout = true;
        assert!(same_environment(&a, &b));
        b.arm_stuck = true;
        assert!(!same_environment(&a, &b));
    }
}
