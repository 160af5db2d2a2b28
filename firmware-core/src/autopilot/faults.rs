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
    /// A unit or type this simulation does not model, and why.
    Unsupported(crate::link::text::Text),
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
    const GPS: f32 = FailureUnit::FAILURE_UNIT_SENSOR_GPS as u32 as f32;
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
                _ => return unsupported_type(unit, kind, "OK, OFF, WRONG"),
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
                _ => return unsupported_type(unit, kind, "OK, OFF, STUCK, SLOW"),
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
            _ => return unsupported_type(unit, kind, "OK, OFF, INTERMITTENT"),
        },
        GPS => {
            if instance > 1.0 {
                return Injected::Denied(text!("INJECT_FAILURE: GPS {} not in 0..1", instance));
            }
            let off = match kind {
                OK => 0.0,
                OFF => 1.0,
                _ => return unsupported_type(unit, kind, "OK, OFF"),
            };
            set(Param::SIM_GPS_OFF, off);
            if off == 1.0 {
                tx.statustext(MavSeverity::MAV_SEVERITY_WARNING, text!("SIM: GPS off"));
            } else {
                tx.statustext(MavSeverity::MAV_SEVERITY_NOTICE, text!("SIM: GPS healthy"));
            }
        }
        _ => {
            return Injected::Unsupported(text!(
                "INJECT_FAILURE: {} not simulated{}",
                unit_name(unit).as_str(),
                if unit < 100.0 {
                    " (flies on the true state)"
                } else {
                    ""
                }
            ))
        }
    }
    Injected::Done
}

/// A type the unit does not simulate, naming the ones it does.
fn unsupported_type(unit: f32, kind: f32, supported: &str) -> Injected {
    Injected::Unsupported(text!(
        "INJECT_FAILURE: {} type {} not simulated ({})",
        unit_name(unit).as_str(),
        type_name(kind).as_str(),
        supported
    ))
}

/// FAILURE_UNIT's name without its prefix (a number for one common.xml does not have).
fn unit_name(unit: f32) -> crate::link::text::Text {
    use FailureUnit as U;
    let names = [
        (U::FAILURE_UNIT_SENSOR_GYRO, "SENSOR_GYRO"),
        (U::FAILURE_UNIT_SENSOR_ACCEL, "SENSOR_ACCEL"),
        (U::FAILURE_UNIT_SENSOR_MAG, "SENSOR_MAG"),
        (U::FAILURE_UNIT_SENSOR_BARO, "SENSOR_BARO"),
        (U::FAILURE_UNIT_SENSOR_GPS, "SENSOR_GPS"),
        (U::FAILURE_UNIT_SENSOR_OPTICAL_FLOW, "SENSOR_OPTICAL_FLOW"),
        (U::FAILURE_UNIT_SENSOR_VIO, "SENSOR_VIO"),
        (
            U::FAILURE_UNIT_SENSOR_DISTANCE_SENSOR,
            "SENSOR_DISTANCE_SENSOR",
        ),
        (U::FAILURE_UNIT_SENSOR_AIRSPEED, "SENSOR_AIRSPEED"),
        (U::FAILURE_UNIT_SYSTEM_BATTERY, "SYSTEM_BATTERY"),
        (U::FAILURE_UNIT_SYSTEM_MOTOR, "SYSTEM_MOTOR"),
        (U::FAILURE_UNIT_SYSTEM_SERVO, "SYSTEM_SERVO"),
        (U::FAILURE_UNIT_SYSTEM_AVOIDANCE, "SYSTEM_AVOIDANCE"),
        (U::FAILURE_UNIT_SYSTEM_RC_SIGNAL, "SYSTEM_RC_SIGNAL"),
        (
            U::FAILURE_UNIT_SYSTEM_MAVLINK_SIGNAL,
            "SYSTEM_MAVLINK_SIGNAL",
        ),
    ];
    match names.iter().find(|(u, _)| *u as u32 as f32 == unit) {
        Some((_, n)) => crate::link::text::Text::of(n),
        None => text!("unit {}", unit),
    }
}

/// FAILURE_TYPE's name without its prefix.
fn type_name(kind: f32) -> crate::link::text::Text {
    use FailureType as T;
    let names = [
        (T::FAILURE_TYPE_OK, "OK"),
        (T::FAILURE_TYPE_OFF, "OFF"),
        (T::FAILURE_TYPE_STUCK, "STUCK"),
        (T::FAILURE_TYPE_GARBAGE, "GARBAGE"),
        (T::FAILURE_TYPE_WRONG, "WRONG"),
        (T::FAILURE_TYPE_SLOW, "SLOW"),
        (T::FAILURE_TYPE_DELAYED, "DELAYED"),
        (T::FAILURE_TYPE_INTERMITTENT, "INTERMITTENT"),
    ];
    match names.iter().find(|(t, _)| *t as u32 as f32 == kind) {
        Some((_, n)) => crate::link::text::Text::of(n),
        None => text!("{}", kind),
    }
}
