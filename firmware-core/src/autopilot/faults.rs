//! Faults (issue 5): MAV_CMD_INJECT_FAILURE and the SIM_* parameters it sets, and the timing of
//! an injected link blackout. The firmware's answers to the faults it can observe are in
//! `failsafe`.
//!
//! The firmware never reads the SIM_* values to decide anything about its own flight; it only
//! keeps them and hands them to the host ([`Autopilot::sim_settings`]).

use super::Autopilot;
use crate::link::command::CommandRequest;
use crate::params::sim::{SimSettings, MOTOR_THRUST_FACTOR};
use crate::params::Param;
use crate::text;
use mavlink::dialects::common::*;

/// A blackout starts this long after it was asked for [us, link time], so the PARAM_VALUE or
/// COMMAND_ACK that confirms it still gets out.
const BLACKOUT_DELAY_US: u64 = 200_000;
/// The end of a blackout is announced this long after it [us, link time]: a host re-reads
/// [`Autopilot::sim_settings`] only after a step's frames went out (and maybe not every step)
/// and drops what it sends until it has seen the link back, which would swallow a notice sent at
/// the end itself.
const NOTICE_DELAY_US: u64 = 200_000;
/// Thrust factor of FAILURE_TYPE_WRONG for a motor (a weak motor).
const WEAK_MOTOR_FACTOR: f32 = 0.5;
/// Servo rate factor of FAILURE_TYPE_SLOW.
const SLOW_SERVO_FACTOR: f32 = 0.2;
/// Datagram loss of FAILURE_TYPE_INTERMITTENT on the MAVLink signal [%].
const INTERMITTENT_LOSS_PCT: f32 = 50.0;

/// State of an injected link blackout (link time).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub(super) struct Blackout {
    /// When it starts [us].
    start_us: Option<u64>,
    /// When it ends [us].
    end_us: Option<u64>,
    /// When "blackout over" is to be sent [us] (after the end, once the link is back).
    notice_us: Option<u64>,
}

/// Outcome of an injection.
pub(super) enum Injected {
    Done,
    Unsupported,
    Denied(crate::link::text::Text),
}

impl Autopilot {
    /// What the host applies to the simulated world now.
    pub fn sim_settings(&self) -> SimSettings {
        let now = self.link_clock_us as u64;
        let active = matches!(
            (self.blackout.start_us, self.blackout.end_us),
            (Some(s), Some(e)) if now >= s && now < e
        );
        SimSettings::from_params(&self.params, active)
    }

    /// Keep the blackout in step with SIM_LINK_OUT (called after every parameter change).
    pub(super) fn sync_blackout(&mut self) {
        let wanted = self.params.get(Param::SIM_LINK_OUT) == 1.0;
        let scheduled = self.blackout.start_us.is_some();
        if wanted && !scheduled {
            let now = self.now_us;
            let start = self.link_us(now).saturating_add(BLACKOUT_DELAY_US);
            let len_s = self.params.get(Param::SIM_LINK_OUT_S);
            let end = start.saturating_add((len_s as f64 * 1e6) as u64);
            // A new blackout supersedes the notice of an earlier one still pending.
            self.blackout = Blackout {
                start_us: Some(start),
                end_us: Some(end),
                notice_us: None,
            };
            self.tx.statustext(
                MavSeverity::MAV_SEVERITY_WARNING,
                text!("SIM: link blackout for {:.0} s", len_s),
            );
        } else if !wanted && scheduled {
            self.blackout = Blackout::default();
        }
    }

    /// End a blackout whose time is over, and announce it once the link is back (called every
    /// step).
    pub(super) fn poll_blackout(&mut self, link_now: u64) {
        if let Some(end) = self.blackout.end_us {
            if link_now >= end {
                self.blackout = Blackout {
                    notice_us: Some(end.saturating_add(NOTICE_DELAY_US)),
                    ..Blackout::default()
                };
                let _ = self.params.set(Param::SIM_LINK_OUT, 0.0);
            }
        }
        if let Some(due) = self.blackout.notice_us {
            if link_now >= due {
                self.blackout.notice_us = None;
                self.tx.statustext(
                    MavSeverity::MAV_SEVERITY_NOTICE,
                    text!("SIM: link blackout over"),
                );
            }
        }
    }

    /// MAV_CMD_INJECT_FAILURE: param1 unit, param2 type, param3 instance (0: all).
    pub(super) fn inject_failure(&mut self, req: &CommandRequest) -> Injected {
        if self.params.get(Param::SIM_FAIL_EN) != 1.0 {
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
        let set = |ap: &mut Self, p: Param, v: f32| {
            let _ = ap.params.set(p, v);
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
                    set(self, MOTOR_THRUST_FACTOR[m], factor);
                }
                self.tx.statustext(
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
                set(self, Param::SIM_ARM_STUCK, stuck);
                set(self, Param::SIM_ARM_RATE, rate);
                self.tx.statustext(
                    MavSeverity::MAV_SEVERITY_WARNING,
                    text!("SIM: arm servo stuck {} rate {}", stuck, rate),
                );
            }
            LINK => match kind {
                OK => {
                    set(self, Param::SIM_LINK_OUT, 0.0);
                    set(self, Param::SIM_LINK_LOSS, 0.0);
                    self.tx
                        .statustext(MavSeverity::MAV_SEVERITY_NOTICE, text!("SIM: link healthy"));
                }
                OFF => set(self, Param::SIM_LINK_OUT, 1.0),
                INTERMITTENT => {
                    set(self, Param::SIM_LINK_LOSS, INTERMITTENT_LOSS_PCT);
                    self.tx.statustext(
                        MavSeverity::MAV_SEVERITY_WARNING,
                        text!("SIM: link loss {:.0}%", INTERMITTENT_LOSS_PCT),
                    );
                }
                _ => return Injected::Unsupported,
            },
            _ => return Injected::Unsupported,
        }
        self.sync_blackout();
        Injected::Done
    }
}
