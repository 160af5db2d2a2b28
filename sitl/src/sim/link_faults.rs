//! The simulated link faults the firmware's SIM_LINK_* parameters describe (issue 5), applied
//! by the host: random datagram loss and blackouts. The plant side of the SIM_* parameters (its
//! [`Environment`](crate::plant::Environment)) is converted in [`crate::bridge`].

use firmware_core::params::sim::SimSettings;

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
}
