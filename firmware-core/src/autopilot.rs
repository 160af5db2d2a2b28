//! The aggregate the host drives, as a flight controller's main loop would: one control step per
//! call, MAVLink datagrams in, MAVLink frames out. No clock and no I/O: time is passed in.

use crate::feedback::{Actuators, Feedback};
use crate::params::{ParamError, ParamStore};

/// Where the vehicle boots: system id and the home position on the water surface.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BootConfig {
    /// MAVLink system id (component id is always MAV_COMP_ID_AUTOPILOT1).
    pub system_id: u8,
    /// Home latitude [deg].
    pub home_lat_deg: f64,
    /// Home longitude [deg].
    pub home_lon_deg: f64,
    /// Altitude of the water surface above mean sea level at home [m].
    pub home_alt_amsl_m: f32,
}

/// Counters of the link layer, for the host's log and tests.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct LinkStats {
    /// Frames parsed and accepted.
    pub frames_received: u32,
    /// Datagram bytes or frames dropped: garbage, truncated, bad CRC, unknown id, wrong target.
    pub frames_dropped: u32,
    /// Frames queued for sending.
    pub frames_sent: u32,
}

/// The autopilot.
pub struct Autopilot {
    boot: BootConfig,
    params: ParamStore,
    params_dirty: bool,
    stats: LinkStats,
}

impl Autopilot {
    /// A disarmed autopilot with every parameter at its default.
    pub fn new(boot: BootConfig) -> Self {
        Self {
            boot,
            params: ParamStore::new(),
            params_dirty: false,
            stats: LinkStats::default(),
        }
    }

    /// Boot configuration.
    pub fn boot_config(&self) -> &BootConfig {
        &self.boot
    }

    /// One control step at time `now_us` (simulated microseconds since boot).
    pub fn step(&mut self, _now_us: u64, fb: &Feedback) -> Actuators {
        Actuators::idle(fb.arm_angle_rad)
    }

    /// Handle one received UDP datagram (zero or more MAVLink frames) from the host's peer
    /// `peer` (an index into the host's peer table, used for link-loss detection).
    pub fn handle_datagram(&mut self, _now_us: u64, _peer: u8, _bytes: &[u8]) {}

    /// Next outgoing MAVLink frame, written into `out` (at least 280 bytes); returns its length.
    /// The host sends every frame to every known peer.
    pub fn poll_transmit(&mut self, _out: &mut [u8]) -> Option<usize> {
        None
    }

    /// Set a parameter by name (used by the host to load defaults from `params/` and the
    /// persisted store). Refused values leave the old value in place.
    pub fn set_param(&mut self, name: &str, value: f32) -> Result<(), ParamError> {
        self.params.set(name, value)?;
        Ok(())
    }

    /// Current parameter values.
    pub fn params(&self) -> &ParamStore {
        &self.params
    }

    /// True once after a ground station changed a parameter, so the host can persist the store.
    pub fn take_params_dirty(&mut self) -> bool {
        core::mem::replace(&mut self.params_dirty, false)
    }

    /// Link-layer counters.
    pub fn link_stats(&self) -> LinkStats {
        self.stats
    }
}
