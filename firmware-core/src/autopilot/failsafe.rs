//! Failsafes, the firmware's answers to what it can observe itself: ground-station link loss
//! and offboard setpoint loss (the action a parameter chooses), a surface crossing that keeps
//! failing (a flip not completing in time), and a loss of attitude control (what a failed motor
//! looks like from inside), the battery (BAT_*_THR, COM_LOW_BAT_ACT) and the position-loss
//! failsafe (a GNSS receiver without a fix, injected with MAV_CMD_INJECT_FAILURE). Each says why in
//! a STATUSTEXT and returns the [`Change`] it asks for; the aggregate hands it to the mode funnel.
//! Documented in docs/mavlink.md, "Failsafes".

use super::battery::Level;
use super::flight_mode::FlightMode;
use super::mode_arming::Change;
use crate::feedback::Feedback;
use crate::flight::{MediumMode, ModeEvent};
use crate::link::outbox::Outbox;
use crate::modes::Cause;
use crate::params::nav::{FailsafeAction, LowBatteryAction, NavConfig};
use crate::text;
use mavlink::dialects::common::MavSeverity;

/// What the failsafes remember between steps.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub(super) struct Failsafes {
    /// Crossings failed in a row (the flight controller fell back to SURFACE on a timeout).
    cross_failures: u8,
    /// Since when roll or pitch is beyond FS_ATT_MAX with the motors running [us].
    tilted_since_us: Option<u64>,
    /// The battery level last said (each rise is said and acted on once).
    battery_level: Level,
    /// The battery failsafe is bringing the vehicle up under water (LAND, rising to just below
    /// the surface): disarm once there, and the buoyant vehicle floats.
    surfacing: bool,
    /// The GNSS fix is lost (said once per loss).
    gps_lost: bool,
    /// The position-loss action was taken for this loss (once per loss and arming).
    gps_acted: bool,
}

/// What the battery failsafe asks for.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(super) enum BatteryResponse {
    /// A mode change (RTL or LAND in the air, or a disarm once afloat).
    Change(Change),
    /// Under water: LAND with a rise to just below the surface (no crossing), then disarm.
    Surface,
}

/// Within this depth [m] of the surface a surfacing vehicle counts as afloat and disarms (the
/// buoyancy lifts it the rest of the way; the same band as `mode_arming::at_surface`).
const AFLOAT_DEPTH_M: f32 = 0.3;

impl Failsafes {
    /// Nothing failed.
    pub(super) const fn new() -> Self {
        Self {
            cross_failures: 0,
            tilted_since_us: None,
            battery_level: Level::Ok,
            surfacing: false,
            gps_lost: false,
            gps_acted: false,
        }
    }

    /// The position-loss failsafe. Without a GNSS fix, armed, in the air or at the surface:
    /// LAND (down to the surface where it is and disarm, floating), as PX4 lands when its
    /// position is lost; STATUSTEXT CRITICAL `GPS lost: surface and disarm`. Under water no GNSS
    /// reaches the vehicle anyway (its position there is the navigation solution, as always
    /// below the surface), so a loss changes nothing until it surfaces or leaves the water with
    /// the fix still lost; then it lands. Once per loss and arming; `GPS regained` (INFO) when
    /// the fix returns, the mode staying.
    pub(super) fn check_gps(
        &mut self,
        fix: bool,
        under_water: bool,
        mode: FlightMode,
        armed: bool,
        tx: &mut Outbox,
    ) -> Option<Change> {
        if fix {
            if self.gps_lost {
                tx.statustext(MavSeverity::MAV_SEVERITY_INFO, text!("GPS regained"));
            }
            self.gps_lost = false;
            self.gps_acted = false;
            return None;
        }
        let first = !self.gps_lost;
        self.gps_lost = true;
        if !armed {
            self.gps_acted = false;
            if first {
                tx.statustext(MavSeverity::MAV_SEVERITY_WARNING, text!("GPS lost: no fix"));
            }
            return None;
        }
        if under_water {
            if first {
                tx.statustext(
                    MavSeverity::MAV_SEVERITY_WARNING,
                    text!("GPS lost under water: landing once surfaced"),
                );
            }
            return None;
        }
        if self.gps_acted {
            return None;
        }
        self.gps_acted = true;
        tx.statustext(
            MavSeverity::MAV_SEVERITY_CRITICAL,
            text!(
                "GPS lost: {}",
                action_name(FailsafeAction::SurfaceAndDisarm)
            ),
        );
        action_change(FailsafeAction::SurfaceAndDisarm, mode, "GPS lost")
    }

    /// A new mode started a new task: its crossings count afresh (and a surfacing the
    /// battery failsafe started is over: the pilot took over).
    pub(super) fn on_new_mode(&mut self) {
        self.cross_failures = 0;
        self.surfacing = false;
    }

    /// The battery at `charge` (0..1). Each level reached (BAT_LOW_THR, BAT_CRIT_THR,
    /// BAT_EMERGEN_THR) is said once (WARNING, CRITICAL, EMERGENCY), armed or not; a charge
    /// that rises again (SIM_BAT_RESET, a higher SIM_BAT_MIN_PCT) lowers the level silently.
    /// Armed, COM_LOW_BAT_ACT acts: 2 lands at critical, 3 returns at critical and lands at
    /// emergency. Under water it never starts the exit (the flip and the climb out are the most
    /// current the vehicle draws, and one that fails leaves it in the layer): it rises to just
    /// below the surface and disarms there, floating, where a buoyant vehicle is safe with the
    /// motors off and can be reached; a crossing already under way is finished (a flip into
    /// the water is not turned around). A surfacing vehicle disarms once within
    /// [`AFLOAT_DEPTH_M`] of the surface.
    pub(super) fn check_battery(
        &mut self,
        charge: f32,
        state: BatteryContext,
        cfg: &NavConfig,
        tx: &mut Outbox,
    ) -> Option<BatteryResponse> {
        if !state.armed || state.mode != FlightMode::Land {
            self.surfacing = false;
        }
        if self.surfacing && state.depth_m <= AFLOAT_DEPTH_M {
            self.surfacing = false;
            return Some(BatteryResponse::Change(Change::Disarm(
                "afloat on a low battery",
            )));
        }
        let level = Level::of(charge, &cfg.battery_thresholds);
        if level <= self.battery_level {
            self.battery_level = level;
            return None;
        }
        self.battery_level = level;
        let act = cfg.low_battery_action;
        // What this level asks of an armed vehicle, and its name in the STATUSTEXT.
        let (response, what) = match (level, act) {
            (Level::Ok | Level::Low, _) | (_, LowBatteryAction::Warn) => (None, ""),
            _ if !state.armed => (None, ""),
            _ if state.under_water => (Some(BatteryResponse::Surface), ", surfacing"),
            (Level::Critical, LowBatteryAction::ReturnOrLand) => (
                Some(BatteryResponse::Change(Change::Mode(
                    FlightMode::Rtl,
                    "battery critical",
                ))),
                ", RTL",
            ),
            (Level::Emergency, _) => (
                Some(BatteryResponse::Change(Change::Mode(
                    FlightMode::Land,
                    "battery emergency",
                ))),
                ", LAND",
            ),
            _ => (
                Some(BatteryResponse::Change(Change::Mode(
                    FlightMode::Land,
                    "battery critical",
                ))),
                ", LAND",
            ),
        };
        let (severity, name) = match level {
            Level::Emergency => (MavSeverity::MAV_SEVERITY_EMERGENCY, "emergency"),
            Level::Critical => (MavSeverity::MAV_SEVERITY_CRITICAL, "critical"),
            _ => (MavSeverity::MAV_SEVERITY_WARNING, "low"),
        };
        tx.statustext(
            severity,
            text!("Battery {}: {:.0}% left{}", name, charge * 100.0, what),
        );
        match response {
            Some(BatteryResponse::Surface) => self.surfacing = true,
            // Already there: nothing to change.
            Some(BatteryResponse::Change(Change::Mode(to, _))) if to == state.mode => return None,
            _ => {}
        }
        response
    }

    /// The ground stations were just lost (once per loss): armed, FS_LINK_ACT (STATUSTEXT
    /// CRITICAL).
    pub(super) fn on_link_lost(
        mode: FlightMode,
        armed: bool,
        cfg: &NavConfig,
        tx: &mut Outbox,
    ) -> Option<Change> {
        if !armed {
            return None;
        }
        let action = cfg.link_loss_action;
        tx.statustext(
            MavSeverity::MAV_SEVERITY_CRITICAL,
            text!("Link lost: failsafe {}", action_name(action)),
        );
        action_change(action, mode, "link lost")
    }

    /// Armed in OFFBOARD with no setpoint since `fed_since_us` (link time) for longer than
    /// FS_OFFB_TIMEOUT: FS_OFFB_ACT (STATUSTEXT WARNING, every step while it lasts).
    pub(super) fn check_offboard(
        mode: FlightMode,
        armed: bool,
        link_now: u64,
        fed_since_us: u64,
        cfg: &NavConfig,
        tx: &mut Outbox,
    ) -> Option<Change> {
        if mode != FlightMode::Offboard || !armed {
            return None;
        }
        let timeout_us = (cfg.offboard_timeout_s as f64 * 1e6) as u64;
        if link_now.saturating_sub(fed_since_us) <= timeout_us {
            return None;
        }
        let action = cfg.offboard_loss_action;
        tx.statustext(
            MavSeverity::MAV_SEVERITY_WARNING,
            text!("Offboard setpoints lost: {}", action_name(action)),
        );
        action_change(action, mode, "offboard setpoints lost")
    }

    /// Loss of attitude control (roll or pitch beyond FS_ATT_MAX for FS_ATT_TIME with the
    /// motors running), which is how a failed motor shows from inside: disarm, so the motors
    /// stop and the vehicle floats (it is buoyant; in the air it falls into the water rather
    /// than fly away). STATUSTEXT EMERGENCY.
    pub(super) fn check_loss_of_control(
        &mut self,
        now_us: u64,
        fb: Option<&Feedback>,
        motors_on: bool,
        armed: bool,
        cfg: &NavConfig,
        tx: &mut Outbox,
    ) -> Option<Change> {
        let fb = fb?;
        let tilt = libm::fabsf(fb.euler_rad[0]).max(libm::fabsf(fb.euler_rad[1]));
        let tilted = motors_on && tilt.is_finite() && tilt > cfg.loc_tilt_rad;
        if !tilted {
            self.tilted_since_us = None;
            return None;
        }
        let since = *self.tilted_since_us.get_or_insert(now_us);
        if now_us.saturating_sub(since) as f32 * 1e-6 >= cfg.loc_time_s && armed {
            tx.statustext(
                MavSeverity::MAV_SEVERITY_EMERGENCY,
                text!(
                    "Loss of control (tilt {:.0} deg): motors stopped",
                    tilt.to_degrees()
                ),
            );
            self.tilted_since_us = None;
            return Some(Change::Disarm("loss of control"));
        }
        None
    }

    /// A medium event of the flight controller. A crossing that failed (a flip, deceleration,
    /// dive or climb that did not complete in time: the controller fell back to SURFACE, motors
    /// idle, arms back) is retried by the controller after MOD_RETRY_S; at the NAV_CROSS_TRIES-th
    /// failure in a row (armed) the crossing is given up: HOLD, re-entered even when already in
    /// it, which floats the vehicle at the surface with the motors off (no further attempt until
    /// a new mode or target is commanded). A completed crossing resets the count.
    pub(super) fn on_medium_event(
        &mut self,
        e: &ModeEvent,
        armed: bool,
        cfg: &NavConfig,
        tx: &mut Outbox,
    ) -> Option<Change> {
        match *e {
            ModeEvent::Changed {
                to: MediumMode::Surface,
                cause: Cause::Timeout,
                ..
            } => {
                self.cross_failures = self.cross_failures.saturating_add(1);
                if armed && self.cross_failures >= cfg.cross_tries {
                    tx.statustext(
                        MavSeverity::MAV_SEVERITY_CRITICAL,
                        text!("Crossing failed {} times: holding", self.cross_failures),
                    );
                    self.cross_failures = 0;
                    return Some(Change::Mode(FlightMode::Hold, "crossing abandoned"));
                }
            }
            ModeEvent::Changed {
                to: MediumMode::Water,
                from,
                ..
            } if from.is_critical() => self.cross_failures = 0,
            ModeEvent::Changed {
                from: MediumMode::ExitAccel,
                to: MediumMode::Air,
                ..
            } => self.cross_failures = 0,
            _ => {}
        }
        None
    }
}

/// What the battery failsafe reads of the vehicle.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(super) struct BatteryContext {
    /// Armed.
    pub(super) armed: bool,
    /// Flight mode.
    pub(super) mode: FlightMode,
    /// On the water side of a crossing (in the water, or flipping into it).
    pub(super) under_water: bool,
    /// Depth below the surface [m] (negative above it).
    pub(super) depth_m: f32,
}

/// The mode change a failsafe action asks for (none for `None`, or when already there).
pub(super) fn action_change(
    action: FailsafeAction,
    mode: FlightMode,
    why: &'static str,
) -> Option<Change> {
    let to = match action {
        FailsafeAction::None => return None,
        FailsafeAction::Hold => FlightMode::Hold,
        FailsafeAction::Rtl => FlightMode::Rtl,
        FailsafeAction::SurfaceAndDisarm => FlightMode::Land,
    };
    (to != mode).then_some(Change::Mode(to, why))
}

pub(super) fn action_name(a: FailsafeAction) -> &'static str {
    match a {
        FailsafeAction::None => "none",
        FailsafeAction::Hold => "HOLD",
        FailsafeAction::Rtl => "RTL",
        FailsafeAction::SurfaceAndDisarm => "surface and disarm",
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::params::{Param, ParamStore};

    fn cfg() -> NavConfig {
        NavConfig::from_params(&ParamStore::new())
    }

    fn tilted(roll_rad: f32) -> Feedback {
        Feedback {
            euler_rad: [roll_rad, 0.0, 0.0],
            ..Feedback::at_rest()
        }
    }

    fn flip_timeout() -> ModeEvent {
        ModeEvent::Changed {
            from: MediumMode::EntryFlip,
            to: MediumMode::Surface,
            cause: Cause::Timeout,
        }
    }

    #[test]
    fn test_gps_lost_under_water_waits_for_the_surface_then_lands_once() {
        let mut f = Failsafes::new();
        let mut tx = Outbox::new(1, 1);
        let m = FlightMode::Mission;
        // GIVEN armed under water, the fix goes: nothing but a warning
        assert_eq!(f.check_gps(false, true, m, true, &mut tx), None);
        assert_eq!(f.check_gps(false, true, m, true, &mut tx), None);
        assert_eq!(
            tx.drain_texts(),
            ["GPS lost under water: landing once surfaced"]
        );
        // WHEN it surfaces with the fix still lost: LAND, once
        assert_eq!(
            f.check_gps(false, false, m, true, &mut tx),
            Some(Change::Mode(FlightMode::Land, "GPS lost"))
        );
        assert_eq!(
            f.check_gps(false, false, FlightMode::Land, true, &mut tx),
            None
        );
        assert_eq!(tx.drain_texts(), ["GPS lost: surface and disarm"]);
        // THEN the fix returns: said, nothing asked
        assert_eq!(
            f.check_gps(true, false, FlightMode::Land, true, &mut tx),
            None
        );
        assert_eq!(tx.drain_texts(), ["GPS regained"]);
        assert_eq!(
            f.check_gps(true, false, FlightMode::Land, true, &mut tx),
            None
        );
        assert!(tx.drain_texts().is_empty());
    }

    #[test]
    fn test_armed_hold_link_lost_asks_for_the_link_action() {
        // GIVEN armed in HOLD with FS_LINK_ACT RTL (default)
        let mut tx = Outbox::new(1, 1);
        // WHEN the link is lost
        let c = Failsafes::on_link_lost(FlightMode::Hold, true, &cfg(), &mut tx);
        // THEN RTL is asked for, and said
        assert_eq!(c, Some(Change::Mode(FlightMode::Rtl, "link lost")));
        assert_eq!(tx.drain_texts(), ["Link lost: failsafe RTL"]);
        // AND already in RTL: said, but no change
        let c = Failsafes::on_link_lost(FlightMode::Rtl, true, &cfg(), &mut tx);
        assert_eq!(c, None);
        assert_eq!(tx.drain_texts().len(), 1);
    }

    #[test]
    fn test_disarmed_link_lost_does_nothing() {
        let mut tx = Outbox::new(1, 1);
        assert_eq!(
            Failsafes::on_link_lost(FlightMode::Hold, false, &cfg(), &mut tx),
            None
        );
        assert!(tx.is_empty());
    }

    #[test]
    fn test_armed_offboard_setpoints_stale_past_timeout_asks_for_hold() {
        // GIVEN armed in OFFBOARD, fed at 0, FS_OFFB_TIMEOUT 1 s, FS_OFFB_ACT HOLD (defaults)
        let mut tx = Outbox::new(1, 1);
        let c = cfg();
        let check = |now, tx: &mut Outbox| {
            Failsafes::check_offboard(FlightMode::Offboard, true, now, 0, &c, tx)
        };
        // WHEN the timeout is reached: THEN nothing yet
        assert_eq!(check(1_000_000, &mut tx), None);
        // WHEN it is passed: THEN HOLD
        assert_eq!(
            check(1_000_001, &mut tx),
            Some(Change::Mode(FlightMode::Hold, "offboard setpoints lost"))
        );
        assert_eq!(tx.drain_texts(), ["Offboard setpoints lost: HOLD"]);
        // AND in another mode nothing watches the setpoints
        assert_eq!(
            Failsafes::check_offboard(FlightMode::Hold, true, 9_000_000, 0, &c, &mut tx),
            None
        );
    }

    #[test]
    fn test_motors_on_tilted_for_fs_att_time_asks_to_disarm() {
        // GIVEN armed, motors on, rolled beyond FS_ATT_MAX
        let c = cfg();
        let mut f = Failsafes::new();
        let mut tx = Outbox::new(1, 1);
        let fb = tilted(c.loc_tilt_rad + 0.2);
        let t_us = (c.loc_time_s * 1e6) as u64;
        // WHEN it lasts less than FS_ATT_TIME: THEN tolerated
        assert_eq!(
            f.check_loss_of_control(1_000, Some(&fb), true, true, &c, &mut tx),
            None
        );
        assert_eq!(
            f.check_loss_of_control(t_us, Some(&fb), true, true, &c, &mut tx),
            None
        );
        // WHEN it reaches FS_ATT_TIME: THEN disarm, said EMERGENCY
        assert_eq!(
            f.check_loss_of_control(1_000 + t_us, Some(&fb), true, true, &c, &mut tx),
            Some(Change::Disarm("loss of control"))
        );
        assert!(tx.drain_texts()[0].starts_with("Loss of control (tilt"));
    }

    #[test]
    fn test_tilted_brief_excursion_or_motors_off_restarts_the_timer() {
        let c = cfg();
        let mut f = Failsafes::new();
        let mut tx = Outbox::new(1, 1);
        let fb = tilted(c.loc_tilt_rad + 0.2);
        let level = tilted(0.0);
        let t_us = (c.loc_time_s * 1e6) as u64;
        // GIVEN tilted since 0, level again before FS_ATT_TIME
        f.check_loss_of_control(0, Some(&fb), true, true, &c, &mut tx);
        f.check_loss_of_control(t_us / 2, Some(&level), true, true, &c, &mut tx);
        // WHEN tilted again up to FS_ATT_TIME after the start
        // THEN no disarm: the timer restarted
        f.check_loss_of_control(t_us / 2 + 1, Some(&fb), true, true, &c, &mut tx);
        assert_eq!(
            f.check_loss_of_control(t_us, Some(&fb), true, true, &c, &mut tx),
            None
        );
        // AND with the motors off nothing is a loss of control
        assert_eq!(
            f.check_loss_of_control(10 * t_us, Some(&fb), false, true, &c, &mut tx),
            None
        );
        assert!(tx.is_empty());
    }

    #[test]
    fn test_armed_crossing_failing_nav_cross_tries_times_asks_for_hold() {
        // GIVEN armed, NAV_CROSS_TRIES 3
        let mut store = ParamStore::new();
        store.set(Param::NAV_CROSS_TRIES, 3.0).unwrap();
        let c = NavConfig::from_params(&store);
        let mut f = Failsafes::new();
        let mut tx = Outbox::new(1, 1);
        // WHEN a flip times out twice: THEN retried by the controller, nothing asked
        assert_eq!(f.on_medium_event(&flip_timeout(), true, &c, &mut tx), None);
        assert_eq!(f.on_medium_event(&flip_timeout(), true, &c, &mut tx), None);
        // WHEN the third one does: THEN HOLD (floating), said, and the count starts over
        assert_eq!(
            f.on_medium_event(&flip_timeout(), true, &c, &mut tx),
            Some(Change::Mode(FlightMode::Hold, "crossing abandoned"))
        );
        assert_eq!(tx.drain_texts(), ["Crossing failed 3 times: holding"]);
        assert_eq!(f, Failsafes::new());
    }

    #[test]
    fn test_failed_crossing_then_success_or_new_mode_count_restarts() {
        let mut store = ParamStore::new();
        store.set(Param::NAV_CROSS_TRIES, 2.0).unwrap();
        let c = NavConfig::from_params(&store);
        let mut f = Failsafes::new();
        let mut tx = Outbox::new(1, 1);
        // GIVEN one failure, then a completed dive
        f.on_medium_event(&flip_timeout(), true, &c, &mut tx);
        let dive_done = ModeEvent::Changed {
            from: MediumMode::EntryDive,
            to: MediumMode::Water,
            cause: Cause::BelowLayer,
        };
        f.on_medium_event(&dive_done, true, &c, &mut tx);
        // WHEN one more fails: THEN it is the first of a new run
        assert_eq!(f.on_medium_event(&flip_timeout(), true, &c, &mut tx), None);
        // GIVEN a new mode: THEN the count restarts too
        f.on_new_mode();
        assert_eq!(f.on_medium_event(&flip_timeout(), true, &c, &mut tx), None);
        assert!(tx.is_empty());
    }

    fn ctx(mode: FlightMode, under_water: bool, depth_m: f32) -> BatteryContext {
        BatteryContext {
            armed: true,
            mode,
            under_water,
            depth_m,
        }
    }

    #[test]
    fn test_armed_in_air_battery_levels_said_once_then_rtl_then_land() {
        // GIVEN armed in MISSION in the air, COM_LOW_BAT_ACT 3 (default)
        let c = cfg();
        let mut f = Failsafes::new();
        let mut tx = Outbox::new(1, 1);
        let air = ctx(FlightMode::Mission, false, -3.0);
        // WHEN the charge falls to BAT_LOW_THR: THEN a warning only, said once
        assert_eq!(f.check_battery(0.15, air, &c, &mut tx), None);
        assert_eq!(f.check_battery(0.14, air, &c, &mut tx), None);
        assert_eq!(tx.drain_texts(), ["Battery low: 15% left"]);
        // WHEN critical: THEN RTL
        assert_eq!(
            f.check_battery(0.07, air, &c, &mut tx),
            Some(BatteryResponse::Change(Change::Mode(
                FlightMode::Rtl,
                "battery critical"
            )))
        );
        assert_eq!(tx.drain_texts(), ["Battery critical: 7% left, RTL"]);
        // WHEN emergency (now in RTL): THEN LAND
        let rtl = ctx(FlightMode::Rtl, false, -3.0);
        assert_eq!(
            f.check_battery(0.04, rtl, &c, &mut tx),
            Some(BatteryResponse::Change(Change::Mode(
                FlightMode::Land,
                "battery emergency"
            )))
        );
        assert_eq!(tx.drain_texts(), ["Battery emergency: 4% left, LAND"]);
        // AND a refilled battery starts over silently
        assert_eq!(f.check_battery(1.0, rtl, &c, &mut tx), None);
        assert!(tx.is_empty());
        assert_eq!(f.check_battery(0.1, rtl, &c, &mut tx), None);
        assert_eq!(tx.drain_texts(), ["Battery low: 10% left"]);
    }

    #[test]
    fn test_armed_under_water_critical_surfaces_without_crossing_then_disarms_afloat() {
        // GIVEN armed in MISSION 3 m under water
        let c = cfg();
        let mut f = Failsafes::new();
        let mut tx = Outbox::new(1, 1);
        // WHEN the battery becomes critical: THEN surfacing (not RTL, whose exit is a crossing)
        assert_eq!(
            f.check_battery(0.06, ctx(FlightMode::Mission, true, 3.0), &c, &mut tx),
            Some(BatteryResponse::Surface)
        );
        assert_eq!(tx.drain_texts(), ["Battery critical: 6% left, surfacing"]);
        // AND rising in LAND: nothing until within 0.3 m of the surface, then disarm
        let land = |d| ctx(FlightMode::Land, true, d);
        assert_eq!(f.check_battery(0.06, land(1.0), &c, &mut tx), None);
        assert_eq!(
            f.check_battery(0.06, land(0.25), &c, &mut tx),
            Some(BatteryResponse::Change(Change::Disarm(
                "afloat on a low battery"
            )))
        );
        // AND only once
        assert_eq!(f.check_battery(0.06, land(0.2), &c, &mut tx), None);
    }

    #[test]
    fn test_surfacing_taken_over_by_a_new_mode_no_disarm() {
        let c = cfg();
        let mut f = Failsafes::new();
        let mut tx = Outbox::new(1, 1);
        f.check_battery(0.06, ctx(FlightMode::Mission, true, 3.0), &c, &mut tx);
        // WHEN the pilot commands another mode
        f.on_new_mode();
        // THEN reaching the surface does not disarm
        let hold = ctx(FlightMode::Hold, true, 0.1);
        assert_eq!(f.check_battery(0.06, hold, &c, &mut tx), None);
    }

    #[test]
    fn test_warn_only_or_disarmed_battery_levels_are_said_and_nothing_asked() {
        let mut store = ParamStore::new();
        store.set(Param::COM_LOW_BAT_ACT, 0.0).unwrap();
        let warn = NavConfig::from_params(&store);
        let mut f = Failsafes::new();
        let mut tx = Outbox::new(1, 1);
        let deep = ctx(FlightMode::Mission, true, 3.0);
        assert_eq!(f.check_battery(0.03, deep, &warn, &mut tx), None);
        assert_eq!(tx.drain_texts(), ["Battery emergency: 3% left"]);
        // COM_LOW_BAT_ACT 2: land at critical
        store.set(Param::COM_LOW_BAT_ACT, 2.0).unwrap();
        let land = NavConfig::from_params(&store);
        let mut f = Failsafes::new();
        assert_eq!(
            f.check_battery(0.06, ctx(FlightMode::Hold, false, -2.0), &land, &mut tx),
            Some(BatteryResponse::Change(Change::Mode(
                FlightMode::Land,
                "battery critical"
            )))
        );
        // Disarmed: said, nothing asked
        let mut f = Failsafes::new();
        let disarmed = BatteryContext {
            armed: false,
            ..deep
        };
        tx.drain_texts();
        assert_eq!(f.check_battery(0.06, disarmed, &cfg(), &mut tx), None);
        assert_eq!(tx.drain_texts(), ["Battery critical: 6% left"]);
    }
}
