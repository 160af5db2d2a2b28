//! Ground-station liveness for the link-loss failsafe. The host tags each datagram with the index
//! of the peer it came from; a peer counts as a ground station once it has sent a HEARTBEAT
//! that is not a vehicle's (autopilot MAV_AUTOPILOT_INVALID: ground stations, SDKs, companion
//! computers). The link is lost when ground stations were seen and none has sent a HEARTBEAT
//! for the timeout. A script that never sends HEARTBEATs never arms the failsafe (as in PX4).
//!
//! Times here are "link time", the host's clock ground stations live in (the autopilot's
//! `link_clock`), so peers that pace their HEARTBEATs by the wall clock stay alive at any speedup.

/// Peers tracked; more than this many ground stations share the oldest slot.
pub const MAX_PEERS: usize = 8;

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
struct Peer {
    index: u8,
    last_heartbeat_us: u64,
}

/// Last ground-station HEARTBEAT per peer.
#[derive(Clone, Debug, Default)]
pub struct PeerTable {
    peers: [Option<Peer>; MAX_PEERS],
}

impl PeerTable {
    /// Record a ground-station HEARTBEAT from host peer `index` at link time `now_us`.
    pub fn heartbeat(&mut self, index: u8, now_us: u64) {
        if let Some(p) = self.peers.iter_mut().flatten().find(|p| p.index == index) {
            p.last_heartbeat_us = now_us;
            return;
        }
        let slot = match self.peers.iter().position(|p| p.is_none()) {
            Some(free) => free,
            None => self
                .peers
                .iter()
                .enumerate()
                .min_by_key(|(_, p)| p.map(|p| p.last_heartbeat_us).unwrap_or(0))
                .map(|(i, _)| i)
                .unwrap_or(0),
        };
        self.peers[slot] = Some(Peer {
            index,
            last_heartbeat_us: now_us,
        });
    }

    /// True once any ground station has been heard.
    pub fn any_seen(&self) -> bool {
        self.peers.iter().any(|p| p.is_some())
    }

    /// Most recent ground-station HEARTBEAT [us, link time].
    pub fn last_heartbeat_us(&self) -> Option<u64> {
        self.peers
            .iter()
            .flatten()
            .map(|p| p.last_heartbeat_us)
            .max()
    }

    /// Ground stations heard within `timeout_us` of `now_us`.
    pub fn alive(&self, now_us: u64, timeout_us: u64) -> usize {
        self.peers
            .iter()
            .flatten()
            .filter(|p| now_us.saturating_sub(p.last_heartbeat_us) <= timeout_us)
            .count()
    }

    /// True when ground stations were seen and all have been silent for longer than `timeout_us`.
    pub fn all_lost(&self, now_us: u64, timeout_us: u64) -> bool {
        self.any_seen() && self.alive(now_us, timeout_us) == 0
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn test_two_peers_one_silent_link_kept() {
        let mut t = PeerTable::default();
        assert!(!t.all_lost(100_000_000, 1_000_000));
        t.heartbeat(0, 0);
        t.heartbeat(1, 0);
        t.heartbeat(1, 5_000_000);
        assert!(!t.all_lost(5_500_000, 1_000_000));
        assert_eq!(t.alive(5_500_000, 1_000_000), 1);
        assert!(t.all_lost(6_500_000, 1_000_000));
    }

    #[test]
    fn test_full_table_reuses_oldest_slot() {
        let mut t = PeerTable::default();
        for i in 0..MAX_PEERS as u8 {
            t.heartbeat(i, i as u64);
        }
        t.heartbeat(200, 1000);
        assert_eq!(t.alive(1000, 0), 1);
        assert_eq!(t.peers.iter().flatten().filter(|p| p.index == 0).count(), 0);
    }
}
