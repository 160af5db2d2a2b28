//! The geofence on the vehicle: each step the position is checked against the stored fence
//! (`mission::fence`) and its vertical limits; a breach while armed asks the mode funnel for
//! FENCE_ACTION once (report only, HOLD, RTL, or LAND: surface and disarm) and is said in a
//! STATUSTEXT. It also answers what the telemetry reads (FENCE_STATUS, the SYS_STATUS geofence
//! bits as ArduPilot sets them), DO_FENCE_ENABLE, and where an RTL goes (the nearest rally
//! point, or home).

use super::failsafe::{action_change, action_name};
use super::flight_mode::FlightMode;
use super::mode_arming::Change;
use super::Autopilot;
use crate::link::outbox::Outbox;
use crate::link::telemetry::FenceTelemetry;
use crate::link::text::Text;
use crate::mission::fence::{self, Breach};
use crate::mission::{rally, FenceStore};
use crate::params::nav::{FailsafeAction, NavConfig};
use crate::params::Param;
use crate::text;
use mavlink::dialects::common::{FenceBreach, FenceMitigate, MavSeverity, FENCE_STATUS_DATA};

/// What the fence monitor remembers between steps.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub(super) struct FenceMonitor {
    /// The breach now, if any.
    breach: Option<Breach>,
    /// The action for the breach now was asked for (once per breach, while armed).
    acted: bool,
    /// Breaches since boot (FENCE_STATUS.breach_count).
    count: u16,
    /// The last breach (FENCE_STATUS.breach_type).
    last: Option<Breach>,
    /// When it began, ms since boot (FENCE_STATUS.breach_time).
    last_ms: u32,
}

/// Whether there is anything to enforce: fence shapes (a zero-radius circle is none), or a
/// vertical limit.
fn present(fence: &FenceStore, cfg: &NavConfig) -> bool {
    fence::has_shapes(fence) || cfg.fence_vertical.any()
}

impl FenceMonitor {
    /// Nothing breached yet.
    pub(super) const fn new() -> Self {
        Self {
            breach: None,
            acted: false,
            count: 0,
            last: None,
            last_ms: 0,
        }
    }

    /// One step at `now_us` with the vehicle at `position_enu_m` (None before the first
    /// feedback): the change FENCE_ACTION asks for at a breach while armed (once per breach;
    /// a breach found while disarmed acts when the vehicle arms), and the STATUSTEXTs.
    #[allow(clippy::too_many_arguments)]
    pub(super) fn check(
        &mut self,
        now_us: u64,
        position_enu_m: Option<[f32; 3]>,
        fence: &FenceStore,
        cfg: &NavConfig,
        armed: bool,
        mode: FlightMode,
        tx: &mut Outbox,
    ) -> Option<Change> {
        let now = if cfg.fence_enabled && present(fence, cfg) {
            position_enu_m.and_then(|p| fence::breach(fence, &cfg.fence_vertical, p))
        } else {
            None
        };
        match (self.breach, now) {
            (None, Some(b)) => {
                self.count = self.count.saturating_add(1);
                self.last = Some(b);
                self.last_ms = (now_us / 1000) as u32;
                self.acted = false;
            }
            (Some(_), None) => {
                self.acted = false;
                if cfg.fence_enabled {
                    tx.statustext(
                        MavSeverity::MAV_SEVERITY_INFO,
                        Text::of("Fence: inside again"),
                    );
                }
            }
            (Some(a), Some(b)) if a != b => self.last = Some(b),
            _ => {}
        }
        self.breach = now;
        let b = self.breach?;
        if !armed || self.acted {
            return None;
        }
        self.acted = true;
        let action = cfg.fence_action;
        let what = if action == FailsafeAction::None {
            "report only"
        } else {
            action_name(action)
        };
        tx.statustext(
            MavSeverity::MAV_SEVERITY_CRITICAL,
            text!("Fence breach ({}): {}", b.name(), what),
        );
        action_change(action, mode, "fence breach")
    }

    /// What the telemetry shows of the fence.
    pub(super) fn telemetry(&self, fence: &FenceStore, cfg: &NavConfig) -> FenceTelemetry {
        let breach_type = match self.last {
            None => FenceBreach::FENCE_BREACH_NONE,
            Some(Breach::MaxDepth) => FenceBreach::FENCE_BREACH_MINALT,
            Some(Breach::MaxAltitude) => FenceBreach::FENCE_BREACH_MAXALT,
            Some(Breach::Boundary) => FenceBreach::FENCE_BREACH_BOUNDARY,
        };
        FenceTelemetry {
            present: present(fence, cfg),
            enabled: cfg.fence_enabled,
            breached: self.breach.is_some(),
            status: FENCE_STATUS_DATA {
                breach_time: self.last_ms,
                breach_count: self.count,
                breach_status: self.breach.is_some() as u8,
                breach_type,
                breach_mitigation: FenceMitigate::FENCE_MITIGATE_NONE,
            },
        }
    }
}

impl Autopilot {
    /// The fence check of a step, through the funnel.
    pub(super) fn run_fence(&mut self) {
        let c = self.fence.check(
            self.vehicle.now_us,
            self.vehicle.fb.map(|f| f.position_enu_m),
            self.mission.service().fence(),
            self.settings.nav(),
            self.modes.armed(),
            self.modes.mode(),
            &mut self.tx,
        );
        if let Some(c) = c {
            self.change(c);
        }
    }

    /// Where an RTL starting now goes: the nearest rally point if nearer than home (None:
    /// home).
    pub(super) fn rtl_goal(&self) -> Option<[f32; 3]> {
        let p = self.vehicle.feedback().position_enu_m;
        rally::nearest(
            self.mission.service().rally(),
            p,
            self.guidance.home_enu_m(),
        )
    }

    /// What the telemetry shows of the fence.
    pub(super) fn fence_telemetry(&self) -> FenceTelemetry {
        self.fence
            .telemetry(self.mission.service().fence(), self.settings.nav())
    }

    /// MAV_CMD_DO_FENCE_ENABLE: param1 1 enables, 0 disables (sets FENCE_ENABLE).
    pub(super) fn fence_enable(&mut self, param1: Option<f32>) -> Result<(), Text> {
        let on = match param1 {
            Some(v) if v == 0.0 || v == 1.0 => v,
            _ => return Err(Text::of("Fence enable: param1 must be 0 or 1")),
        };
        self.settings
            .set(Param::FENCE_ENABLE, on)
            .map_err(|_| Text::of("Fence enable refused"))?;
        self.params_changed();
        self.tx.statustext(
            MavSeverity::MAV_SEVERITY_INFO,
            Text::of(if on == 1.0 {
                "Fence enabled"
            } else {
                "Fence disabled"
            }),
        );
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mission::item::test_items::{at, stored_all};
    use crate::mission::NavItem;
    use crate::params::ParamStore;
    use mavlink::dialects::common::MavCmd;

    fn cfg_with(set: &[(Param, f32)]) -> NavConfig {
        let mut store = ParamStore::new();
        for &(p, v) in set {
            store.set(p, v).unwrap();
        }
        NavConfig::from_params(&store)
    }

    /// A 10 m inclusion circle around the origin.
    fn circle_fence() -> FenceStore {
        let c = NavItem {
            param1: 10.0,
            ..at(MavCmd::MAV_CMD_NAV_FENCE_CIRCLE_INCLUSION, [0.0, 0.0, 0.0])
        };
        let mut f = FenceStore::new();
        f.commit(stored_all(&[c]), 0);
        f
    }

    #[test]
    fn test_armed_hold_leaving_the_circle_asks_for_rtl_once() {
        // GIVEN armed in HOLD, a 10 m inclusion circle, FENCE_ACTION RTL (default)
        let (f, c) = (circle_fence(), cfg_with(&[]));
        let mut m = FenceMonitor::new();
        let mut tx = Outbox::new(1, 1);
        let step = |m: &mut FenceMonitor, t: u64, x: f32, tx: &mut Outbox| {
            m.check(t, Some([x, 0.0, 2.0]), &f, &c, true, FlightMode::Hold, tx)
        };
        assert_eq!(step(&mut m, 1_000, 9.0, &mut tx), None);
        // WHEN the vehicle leaves it: THEN RTL, said CRITICAL, counted
        assert_eq!(
            step(&mut m, 2_000_000, 10.5, &mut tx),
            Some(Change::Mode(FlightMode::Rtl, "fence breach"))
        );
        assert_eq!(tx.drain_texts(), ["Fence breach (boundary): RTL"]);
        // AND while it stays out: nothing more
        assert_eq!(step(&mut m, 2_100_000, 11.0, &mut tx), None);
        let t = m.telemetry(&f, &c);
        assert!(t.present && t.enabled && t.breached);
        assert_eq!(
            (
                t.status.breach_count,
                t.status.breach_status,
                t.status.breach_time
            ),
            (1, 1, 2_000)
        );
        assert_eq!(t.status.breach_type, FenceBreach::FENCE_BREACH_BOUNDARY);
        // AND back inside, then out again: a second breach
        assert_eq!(step(&mut m, 3_000_000, 5.0, &mut tx), None);
        assert_eq!(tx.drain_texts(), ["Fence: inside again"]);
        assert!(step(&mut m, 4_000_000, 12.0, &mut tx).is_some());
        assert_eq!(m.telemetry(&f, &c).status.breach_count, 2);
    }

    #[test]
    fn test_depth_limit_breach_follows_fence_action() {
        let f = FenceStore::new();
        let mut tx = Outbox::new(1, 1);
        // GIVEN FENCE_DEPTH_MAX 3 m and the surface action
        let c = cfg_with(&[(Param::FENCE_DEPTH_MAX, 3.0), (Param::FENCE_ACTION, 3.0)]);
        let mut m = FenceMonitor::new();
        let deep = Some([0.0, 0.0, -3.5]);
        // THEN LAND (surface and disarm), the breach a minimum-altitude one
        assert_eq!(
            m.check(0, deep, &f, &c, true, FlightMode::Mission, &mut tx),
            Some(Change::Mode(FlightMode::Land, "fence breach"))
        );
        assert_eq!(
            m.telemetry(&f, &c).status.breach_type,
            FenceBreach::FENCE_BREACH_MINALT
        );
        // GIVEN report only: THEN said, no change
        let c = cfg_with(&[(Param::FENCE_DEPTH_MAX, 3.0), (Param::FENCE_ACTION, 0.0)]);
        let mut m = FenceMonitor::new();
        tx.drain_texts();
        assert_eq!(
            m.check(0, deep, &f, &c, true, FlightMode::Hold, &mut tx),
            None
        );
        assert_eq!(
            tx.drain_texts(),
            ["Fence breach (FENCE_DEPTH_MAX): report only"]
        );
    }

    #[test]
    fn test_disabled_or_disarmed_no_action() {
        let f = circle_fence();
        let mut tx = Outbox::new(1, 1);
        // GIVEN FENCE_ENABLE 0: nothing checked, SYS_STATUS healthy
        let off = cfg_with(&[(Param::FENCE_ENABLE, 0.0)]);
        let mut m = FenceMonitor::new();
        let out = Some([50.0, 0.0, 2.0]);
        assert_eq!(
            m.check(0, out, &f, &off, true, FlightMode::Hold, &mut tx),
            None
        );
        let t = m.telemetry(&f, &off);
        assert!(t.present && !t.enabled && !t.breached);
        // GIVEN disarmed outside: counted, no action until armed
        let on = cfg_with(&[]);
        let mut m = FenceMonitor::new();
        assert_eq!(
            m.check(0, out, &f, &on, false, FlightMode::Hold, &mut tx),
            None
        );
        assert!(m.telemetry(&f, &on).breached);
        assert!(m
            .check(10_000, out, &f, &on, true, FlightMode::Hold, &mut tx)
            .is_some());
        // GIVEN no fence and no limit: not present
        let t = FenceMonitor::new().telemetry(&FenceStore::new(), &on);
        assert!(!t.present);
    }
}
