//! Mode and arming: the flight mode and the armed state, the pre-arm checks, and the state
//! machine every mode change, arming and disarming goes through ([`ModeArming::apply`], called
//! only by the aggregate's funnel `Autopilot::change`). It says each change in a STATUSTEXT and
//! returns the [`Transition`], from which the funnel pauses the mission, starts or keeps the
//! navigator's task and sends the HEARTBEAT at once.

use super::flight_mode::FlightMode;
use crate::feedback::Feedback;
use crate::flight::MediumMode;
use crate::link::outbox::Outbox;
use crate::link::telemetry::BatteryState;
use crate::link::text::Text;
use crate::params::nav::NavConfig;
use crate::text;
use mavlink::dialects::common::MavSeverity;

/// A vehicle this close to the surface [m] and this slow [m/s] counts as at the surface (may
/// disarm, may idle its motors).
const AT_SURFACE_ALT_M: f32 = 0.3;
const AT_SURFACE_SPEED_M_S: f32 = 0.3;

/// A change of mode or arming (the reason words end up in the STATUSTEXT).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(super) enum Change {
    /// Switch to (or re-enter) a mode and start its task: `Mode HOLD: why`.
    Mode(FlightMode, &'static str),
    /// Switch to a mode but keep the navigator's task (a mission's final landing or return goes
    /// on in LAND or RTL): `Mode LAND: why`.
    ModeKeepTask(FlightMode, &'static str),
    /// Arm (the caller ran the checks) and start the mode's task: `Armed`.
    Arm,
    /// Disarm: motors off, HOLD, no task: `Disarmed: why`.
    Disarm(&'static str),
}

/// What the navigator does after a change.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(super) enum TaskAction {
    /// Start the new mode's task.
    Start,
    /// Keep the task in progress.
    Keep,
    /// Stop: motors off, no task.
    Stop,
}

/// A change as applied: the mode before and after, and what follows from it.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(super) struct Transition {
    /// Mode before.
    pub(super) from: FlightMode,
    /// Mode after.
    pub(super) to: FlightMode,
    /// The change armed the vehicle (the flight controller starts afresh).
    pub(super) armed_now: bool,
    /// What the navigator does.
    pub(super) task: TaskAction,
}

impl Transition {
    /// The mission was being flown and no longer is (it pauses; re-entering resumes).
    pub(super) fn left_mission(&self) -> bool {
        self.from == FlightMode::Mission && self.to != FlightMode::Mission
    }

    /// A new mode starts a new task (the count of failed crossings starts afresh).
    pub(super) fn new_task_in_new_mode(&self) -> bool {
        self.from != self.to && self.task == TaskAction::Start
    }
}

/// Flight mode and armed state.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(super) struct ModeArming {
    mode: FlightMode,
    armed: bool,
}

impl ModeArming {
    /// The boot state: HOLD, disarmed.
    pub(super) const fn new() -> Self {
        Self {
            mode: FlightMode::Hold,
            armed: false,
        }
    }

    /// Flight mode.
    pub(super) fn mode(&self) -> FlightMode {
        self.mode
    }

    /// Armed.
    pub(super) fn armed(&self) -> bool {
        self.armed
    }

    /// Armed and in `mode`.
    pub(super) fn flying(&self, mode: FlightMode) -> bool {
        self.armed && self.mode == mode
    }

    /// The one place the mode and the armed state change; each change is said in a STATUSTEXT
    /// (INFO). Re-entering the current mode says nothing but still starts its task.
    pub(super) fn apply(&mut self, change: Change, tx: &mut Outbox) -> Transition {
        let from = self.mode;
        let (to, armed_now, task) = match change {
            Change::Mode(to, why) => {
                if to != from {
                    tx.statustext(
                        MavSeverity::MAV_SEVERITY_INFO,
                        text!("Mode {}: {}", to, why),
                    );
                }
                (to, false, TaskAction::Start)
            }
            Change::ModeKeepTask(to, why) => {
                if to != from {
                    tx.statustext(
                        MavSeverity::MAV_SEVERITY_INFO,
                        text!("Mode {}: {}", to, why),
                    );
                }
                (to, false, TaskAction::Keep)
            }
            Change::Arm => {
                self.armed = true;
                tx.statustext(MavSeverity::MAV_SEVERITY_INFO, Text::of("Armed"));
                (from, true, TaskAction::Start)
            }
            Change::Disarm(why) => {
                self.armed = false;
                tx.statustext(MavSeverity::MAV_SEVERITY_INFO, text!("Disarmed: {}", why));
                (FlightMode::Hold, false, TaskAction::Stop)
            }
        };
        self.mode = to;
        Transition {
            from,
            to,
            armed_now,
            task,
        }
    }
}

/// Near the surface and slow, and not in a crossing: may disarm, may idle. No feedback yet
/// counts as at the surface (the vehicle boots floating).
pub(super) fn at_surface(fb: Option<&Feedback>, medium: MediumMode) -> bool {
    let Some(fb) = fb else { return true };
    let v = fb.velocity_enu_m_s;
    let speed = libm::sqrtf(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]);
    libm::fabsf(fb.clearance_m()) <= AT_SURFACE_ALT_M
        && speed <= AT_SURFACE_SPEED_M_S
        && !medium.is_critical()
}

/// The pre-arm checks, each with its own rate of [`PreArmNotice`].
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[repr(u8)]
pub(super) enum PreArmCheck {
    Position,
    State,
    Tilt,
    Arms,
    Depth,
    Battery,
}

const CHECKS: usize = 6;

/// Pre-arm checks, in order; the reason of the first one that fails (the STATUSTEXT, and
/// SYS_STATUS PREARM_CHECK health cleared).
pub(super) fn prearm_check(
    fb: Option<&Feedback>,
    cfg: &NavConfig,
    battery: &BatteryState,
) -> Result<(), Text> {
    prearm_failure(fb, cfg, battery).map_err(|(_, why)| why)
}

/// [`prearm_check`] with the check that failed.
pub(super) fn prearm_failure(
    fb: Option<&Feedback>,
    cfg: &NavConfig,
    battery: &BatteryState,
) -> Result<(), (PreArmCheck, Text)> {
    use PreArmCheck as C;
    let Some(fb) = fb else {
        return Err((C::Position, Text::of("no position yet")));
    };
    let finite = fb
        .position_enu_m
        .iter()
        .chain(fb.velocity_enu_m_s.iter())
        .chain(fb.euler_rad.iter())
        .all(|v| v.is_finite())
        && fb.arm_angle_rad.is_finite();
    if !finite {
        return Err((C::State, Text::of("state not valid")));
    }
    let tilt = libm::fabsf(fb.euler_rad[0]).max(libm::fabsf(fb.euler_rad[1]));
    if tilt > cfg.arm_max_tilt_rad {
        return Err((
            C::Tilt,
            text!(
                "tilt {:.0} deg above COM_ARM_TILT {:.0}",
                tilt.to_degrees(),
                cfg.arm_max_tilt_rad.to_degrees()
            ),
        ));
    }
    let arm = fb.arm_angle_rad;
    if libm::fabsf(arm) > 0.1 && libm::fabsf(arm - core::f32::consts::PI) > 0.1 {
        return Err((C::Arms, Text::of("arms mid-flip")));
    }
    let depth = -fb.altitude_m();
    if depth > cfg.max_depth_m {
        return Err((
            C::Depth,
            text!(
                "depth {:.1} m beyond MIS_MAX_DEPTH {:.1}",
                depth,
                cfg.max_depth_m
            ),
        ));
    }
    if battery.remaining_pct < cfg.arm_min_battery_pct {
        return Err((
            C::Battery,
            text!(
                "battery {:.0}% below COM_ARM_BAT {:.0}%",
                battery.remaining_pct,
                cfg.arm_min_battery_pct
            ),
        ));
    }
    Ok(())
}

/// Each reason at most once per this much simulated time [us] (ArduPilot's 30 s; simulated,
/// as ArduPilot SITL's clock and the harness's waits are).
pub(super) const PREARM_PERIOD_US: u64 = 30_000_000;
/// ... and at most once per this much link (wall-clock) time [us], so a high speedup does not
/// flood the link.
pub(super) const PREARM_MIN_LINK_US: u64 = 200_000;

/// While disarmed and not armable, the reason is said unasked as `PreArm: <reason>` (WARNING,
/// ArduPilot's prefix): at once when a check starts failing, then again every
/// [`PREARM_PERIOD_US`] while it lasts, each check on its own timer (a reason flapping with
/// another cannot flood). Arming starts every timer afresh.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(super) struct PreArmNotice {
    /// When each check's reason was last said: (simulated, link) time [us].
    said_us: [Option<(u64, u64)>; CHECKS],
}

impl PreArmNotice {
    /// Nothing said yet.
    pub(super) const fn new() -> Self {
        Self {
            said_us: [None; CHECKS],
        }
    }

    /// Armed: the next disarmed failure is said at once.
    pub(super) fn on_armed(&mut self) {
        self.said_us = [None; CHECKS];
    }

    /// A disarmed step at simulated `now_us` and link time `link_us`: say the failing check's
    /// reason if its timer allows.
    pub(super) fn poll(
        &mut self,
        now_us: u64,
        link_us: u64,
        fb: Option<&Feedback>,
        cfg: &NavConfig,
        battery: &BatteryState,
        tx: &mut Outbox,
    ) {
        // Before the first feedback nothing is known yet (not worth a reason).
        if fb.is_none() {
            return;
        }
        let Err((check, why)) = prearm_failure(fb, cfg, battery) else {
            return;
        };
        let slot = &mut self.said_us[check as usize];
        let due = slot.is_none_or(|(sim, link)| {
            now_us.saturating_sub(sim) >= PREARM_PERIOD_US
                && link_us.saturating_sub(link) >= PREARM_MIN_LINK_US
        });
        if due {
            *slot = Some((now_us, link_us));
            tx.statustext(
                MavSeverity::MAV_SEVERITY_WARNING,
                text!("PreArm: {}", why.as_str()),
            );
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::autopilot::battery::Battery;
    use crate::params::ParamStore;

    fn armed_in(mode: FlightMode) -> ModeArming {
        ModeArming { mode, armed: true }
    }

    #[test]
    fn test_disarmed_hold_mode_change_says_so_and_starts_the_task() {
        // GIVEN the boot state
        let mut m = ModeArming::new();
        let mut tx = Outbox::new(1, 1);
        // WHEN RTL is commanded
        let t = m.apply(Change::Mode(FlightMode::Rtl, "commanded"), &mut tx);
        // THEN the mode is RTL, said once, and its task starts (new count of failed crossings)
        assert_eq!(m.mode(), FlightMode::Rtl);
        assert_eq!(tx.drain_texts(), ["Mode RTL: commanded"]);
        assert_eq!(t.task, TaskAction::Start);
        assert!(t.new_task_in_new_mode() && !t.left_mission());
    }

    #[test]
    fn test_hold_same_mode_again_silent_but_restarts_the_task() {
        // GIVEN armed in HOLD
        let mut m = armed_in(FlightMode::Hold);
        let mut tx = Outbox::new(1, 1);
        // WHEN HOLD is entered again (a crossing abandoned in HOLD)
        let t = m.apply(
            Change::Mode(FlightMode::Hold, "crossing abandoned"),
            &mut tx,
        );
        // THEN nothing is said, the task starts again, the crossing count is not a new mode's
        assert!(tx.drain_texts().is_empty());
        assert_eq!(t.task, TaskAction::Start);
        assert!(!t.new_task_in_new_mode());
    }

    #[test]
    fn test_mission_disarm_goes_to_hold_pauses_and_says_why_only() {
        // GIVEN armed in MISSION
        let mut m = armed_in(FlightMode::Mission);
        let mut tx = Outbox::new(1, 1);
        // WHEN it disarms
        let t = m.apply(Change::Disarm("loss of control"), &mut tx);
        // THEN HOLD, disarmed, the mission left, the task stopped, one text (no "Mode HOLD")
        assert_eq!((m.mode(), m.armed()), (FlightMode::Hold, false));
        assert!(t.left_mission());
        assert_eq!(t.task, TaskAction::Stop);
        assert!(!t.new_task_in_new_mode());
        assert_eq!(tx.drain_texts(), ["Disarmed: loss of control"]);
    }

    #[test]
    fn test_mission_keep_task_switch_leaves_the_mission_and_keeps_the_task() {
        // GIVEN armed in MISSION
        let mut m = armed_in(FlightMode::Mission);
        let mut tx = Outbox::new(1, 1);
        // WHEN the mission ends in a landing still settling
        let t = m.apply(
            Change::ModeKeepTask(FlightMode::Land, "mission complete, landing"),
            &mut tx,
        );
        // THEN LAND, the task kept, the mission left
        assert_eq!(m.mode(), FlightMode::Land);
        assert_eq!(t.task, TaskAction::Keep);
        assert!(t.left_mission() && !t.new_task_in_new_mode());
        assert_eq!(tx.drain_texts(), ["Mode LAND: mission complete, landing"]);
    }

    #[test]
    fn test_disarmed_offboard_arm_keeps_the_mode_and_starts_its_task() {
        // GIVEN disarmed in OFFBOARD
        let mut m = ModeArming {
            mode: FlightMode::Offboard,
            armed: false,
        };
        let mut tx = Outbox::new(1, 1);
        // WHEN it arms
        let t = m.apply(Change::Arm, &mut tx);
        // THEN armed in OFFBOARD, the controller restarts, the mode's task starts
        assert!(m.flying(FlightMode::Offboard));
        assert!(t.armed_now && t.task == TaskAction::Start);
        assert_eq!(tx.drain_texts(), ["Armed"]);
    }

    #[test]
    fn test_floating_at_rest_prearm_passes_and_fails_in_order() {
        let cfg = NavConfig::from_params(&ParamStore::new());
        let full = Battery::new().state(cfg.battery_capacity_mah, cfg.battery_cells);
        let fb = Feedback::at_rest();
        // GIVEN floating level with a full battery: THEN armable
        assert_eq!(prearm_check(Some(&fb), &cfg, &full), Ok(()));
        // GIVEN no feedback yet: THEN not
        assert_eq!(
            prearm_check(None, &cfg, &full).unwrap_err().as_str(),
            "no position yet"
        );
        // GIVEN arms mid-flip and too deep: THEN the first check that fails is named
        let odd = Feedback {
            arm_angle_rad: 1.0,
            position_enu_m: [0.0, 0.0, -50.0],
            ..fb
        };
        assert_eq!(
            prearm_check(Some(&odd), &cfg, &full).unwrap_err().as_str(),
            "arms mid-flip"
        );
        // GIVEN a flat battery: THEN refused
        let flat = BatteryState {
            remaining_pct: 0.0,
            ..full
        };
        assert!(prearm_check(Some(&fb), &cfg, &flat)
            .unwrap_err()
            .as_str()
            .starts_with("battery 0%"));
    }

    #[test]
    fn test_moving_or_crossing_is_not_at_surface() {
        let still = Feedback::at_rest();
        assert!(at_surface(None, MediumMode::Air));
        assert!(at_surface(Some(&still), MediumMode::Air));
        assert!(!at_surface(Some(&still), MediumMode::EntryFlip));
        let fast = Feedback {
            velocity_enu_m_s: [0.5, 0.0, 0.0],
            ..still
        };
        assert!(!at_surface(Some(&fast), MediumMode::Water));
    }

    #[test]
    fn test_disarmed_not_armable_says_why_at_a_steady_rate_per_reason() {
        let cfg = NavConfig::from_params(&ParamStore::new());
        let full = Battery::new().state(cfg.battery_capacity_mah, cfg.battery_cells);
        let flat = BatteryState {
            remaining_pct: 5.0,
            ..full
        };
        let fb = Feedback::at_rest();
        let tilted = Feedback {
            euler_rad: [1.0, 0.0, 0.0],
            ..fb
        };
        let mut n = PreArmNotice::new();
        let mut tx = Outbox::new(1, 1);
        // GIVEN armable: THEN nothing is said
        n.poll(0, 0, Some(&fb), &cfg, &full, &mut tx);
        assert!(tx.is_empty());
        // WHEN the battery is below COM_ARM_BAT: THEN said at once, as PreArm
        n.poll(1_000, 1_000, Some(&fb), &cfg, &flat, &mut tx);
        assert_eq!(
            tx.drain_texts(),
            ["PreArm: battery 5% below COM_ARM_BAT 10%"]
        );
        // AND not again before 30 s, nor once 30 s passed in under 0.2 s of link time
        n.poll(PREARM_PERIOD_US, 2_000, Some(&fb), &cfg, &flat, &mut tx);
        n.poll(
            PREARM_PERIOD_US + 1_000,
            100_000,
            Some(&fb),
            &cfg,
            &flat,
            &mut tx,
        );
        assert!(tx.is_empty());
        // AND again once both have passed
        n.poll(
            PREARM_PERIOD_US + 2_000,
            300_000,
            Some(&fb),
            &cfg,
            &flat,
            &mut tx,
        );
        assert_eq!(tx.drain_texts().len(), 1);
        // WHEN another check fails in between: THEN its own reason at once, and flapping back
        // to the battery says nothing new
        let t = PREARM_PERIOD_US + 3_000;
        n.poll(t, 400_000, Some(&tilted), &cfg, &flat, &mut tx);
        n.poll(t + 1, 400_001, Some(&fb), &cfg, &flat, &mut tx);
        n.poll(t + 2, 400_002, Some(&tilted), &cfg, &flat, &mut tx);
        assert_eq!(
            tx.drain_texts(),
            ["PreArm: tilt 57 deg above COM_ARM_TILT 30"]
        );
        // WHEN armed in between: THEN the next failure is said at once
        n.on_armed();
        n.poll(t + 3, 400_003, Some(&fb), &cfg, &flat, &mut tx);
        assert_eq!(tx.drain_texts().len(), 1);
    }
}
