//! Faults (issue 5): MAV_CMD_INJECT_FAILURE and the SIM_* parameters it sets. The timing of an
//! injected link blackout is link health's (`link_health`); the firmware's answers to the faults
//! it can observe are the failsafes' (`failsafe`).
//!
//! The firmware never reads the SIM_* values to decide anything about its own flight; it only
//! keeps them and hands them to the host ([`Autopilot::sim_settings`]).

use super::parameters::Settings;
use super::Autopilot;
use crate::link::command::CommandRequest;
use crate::link::outbox::Outbox;
use crate::params::sim::{SimSettings, MOTOR_THRUST_FACTOR};
use crate::params::Param;
use crate::text;
use mavlink::dialects::common::*;

/// Thrust factor of FAILURE_TYPE_WRONG for a motor (a weak motor).
const WEAK_MOTOR_FACTOR: f32 = 0.5;
/// Servo rate factor of FAILURE_TYPE_SLOW.
const SLOW_SERVO_FACTOR: f32 = 0.2;
/// Datagram loss of FAILURE_TYPE_INTERMITTENT on the MAVLink signal [%].
const INTERMITTENT_LOSS_PCT: f32 = 50.0;

/// Outcome of an injection.
pub(super) enum Injected {
    /// Applied: the SIM_* parameters changed (the caller syncs the blackout).
    Done,
    /// A unit or type this simulation does not model.
    Unsupported,
    /// Refused, and why.
    Denied(crate::link::text::Text),
}

impl Autopilot {
    /// What the host applies to the simulated world now.
    pub fn sim_settings(&self) -> SimSettings {
        SimSettings::from_params(self.settings.store(), self.link.blackout_active())
    }
}

/// MAV_CMD_INJECT_FAILURE: param1 unit, param2 type, param3 instance (0: all); sets the SIM_*
/// parameters (STATUSTEXT WARNING / NOTICE saying what).
pub(super) fn inject_failure(
    settings: &mut Settings,
    req: &CommandRequest,
    tx: &mut Outbox,
) -> Injected {
    if settings.store().get(Param::SIM_FAIL_EN) != 1.0 {
        return Injected::Denied(text!("Failure injection disabled (SIM_FAIL_EN)"));
    }
    let (Some(unit), Some(kind)) = (req.param(1), req.param(2)) else {
        return Injected::Denied(text!("INJECT_FAILURE: unit and type required"));
    };
    let instance = req.param(3).unwrap_or(0.0);
    const MOTOR: f32 = FailureUnit::FAILURE_UNIT_SYSTEM_MOTOR as u32 as f32;
    const SERVO: f32 = FailureUnit::FAILURE_UNIT_SYSTEM_SERVO as u32 as f32;
    const LINK: f32 = FailureUnit::FAILURE_UNIT_SYSTEM_MAVLINK_SIGNAL as u32 as f32;
    const OK: f32 = FailureType::FAILURE_TYPE_OK as u32 as f32;
    const OFF: f32 = FailureType::FAILURE_TYPE_OFF as u32 as f32;
    const STUCK: f32 = FailureType::FAILURE_TYPE_STUCK as u32 as f32;
    const WRONG: f32 = FailureType::FAILURE_TYPE_WRONG as u32 as f32;
    const SLOW: f32 = FailureType::FAILURE_TYPE_SLOW as u32 as f32;
    const INTERMITTENT: f32 = FailureType::FAILURE_TYPE_INTERMITTENT as u32 as f32;
    let mut set = |p: Param, v: f32| {
        let _ = settings.set(p, v);
    };
    match unit {
        MOTOR => {
            let factor = match kind {
                OK => 1.0,
                OFF => 0.0,
                WRONG => WEAK_MOTOR_FACTOR,
                _ => return Injected::Unsupported,
            };
            let motors: &[usize] = match instance as i32 {
                0 => &[0, 1, 2, 3],
                1 => &[0],
                2 => &[1],
                3 => &[2],
                4 => &[3],
                _ => {
                    return Injected::Denied(text!(
                        "INJECT_FAILURE: motor {} not in 1..4",
                        instance
                    ))
                }
            };
            for &m in motors {
                set(MOTOR_THRUST_FACTOR[m], factor);
            }
            tx.statustext(
                MavSeverity::MAV_SEVERITY_WARNING,
                text!("SIM: motor {} thrust factor {}", instance, factor),
            );
        }
        SERVO => {
            let (stuck, rate) = match kind {
                OK => (0.0, 1.0),
                OFF | STUCK => (1.0, 1.0),
                SLOW => (0.0, SLOW_SERVO_FACTOR),
                _ => return Injected::Unsupported,
            };
            set(Param::SIM_ARM_STUCK, stuck);
            set(Param::SIM_ARM_RATE, rate);
            tx.statustext(
                MavSeverity::MAV_SEVERITY_WARNING,
                text!("SIM: arm servo stuck {} rate {}", stuck, rate),
            );
        }
        LINK => match kind {
            OK => {
                set(Param::SIM_LINK_OUT, 0.0);
                set(Param::SIM_LINK_LOSS, 0.0);
                tx.statustext(MavSeverity::MAV_SEVERITY_NOTICE, text!("SIM: link healthy"));
            }
            OFF => set(Param::SIM_LINK_OUT, 1.0),
            INTERMITTENT => {
                set(Param::SIM_LINK_LOSS, INTERMITTENT_LOSS_PCT);
                tx.statustext(
                    MavSeverity::MAV_SEVERITY_WARNING,
                    text!("SIM: link loss {:.0}%", INTERMITTENT_LOSS_PCT),
                );
            }
            _ => return Injected::Unsupported,
        },
        _ => return Injected::Unsupported,
    }
    Injected::Done
}
