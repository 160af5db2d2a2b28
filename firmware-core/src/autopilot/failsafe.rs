//! Failsafes, the firmware's answers to what it can observe itself: ground-station link loss
//! and offboard setpoint loss (the action a parameter chooses), a surface crossing that keeps
//! failing (a flip not completing in time), and a loss of attitude control (what a failed motor
//! looks like from inside). Documented in docs/mavlink.md, "Failsafes".

use super::flight_mode::FlightMode;
use super::Autopilot;
use crate::flight::{MediumMode, ModeEvent};
use crate::modes::Cause;
use crate::params::nav::FailsafeAction;
use crate::text;
use mavlink::dialects::common::*;

impl Autopilot {
    /// Ground-station link loss (once per loss, armed) and offboard setpoint loss (armed in
    /// Offboard), both on link time; called every step.
    pub(super) fn check_failsafes(&mut self) {
        let now = self.now_us;
        let link_now = self.link_us(now);
        // Ground-station link loss.
        let timeout_us = (self.nav_cfg.link_loss_timeout_s as f64 * 1e6) as u64;
        let lost = self.peers.all_lost(link_now, timeout_us);
        if lost && !self.link_lost {
            self.link_lost = true;
            if self.armed {
                let action = self.nav_cfg.link_loss_action;
                self.tx.statustext(
                    MavSeverity::MAV_SEVERITY_CRITICAL,
                    text!("Link lost: failsafe {}", action_name(action)),
                );
                self.apply_failsafe(action, "link lost");
            }
        }
        // Offboard setpoint loss.
        if self.mode == FlightMode::Offboard && self.armed {
            let since = self
                .offboard
                .last_setpoint_us
                .unwrap_or(self.offboard.entered_us);
            let timeout_us = (self.nav_cfg.offboard_timeout_s as f64 * 1e6) as u64;
            if link_now.saturating_sub(since) > timeout_us {
                let action = self.nav_cfg.offboard_loss_action;
                self.tx.statustext(
                    MavSeverity::MAV_SEVERITY_WARNING,
                    text!("Offboard setpoints lost: {}", action_name(action)),
                );
                self.apply_failsafe(action, "offboard setpoints lost");
            }
        }
    }

    /// Switch to the mode a failsafe action names (nothing for `None` or when already there).
    pub(super) fn apply_failsafe(&mut self, action: FailsafeAction, why: &str) {
        let mode = match action {
            FailsafeAction::None => return,
            FailsafeAction::Hold => FlightMode::Hold,
            FailsafeAction::Rtl => FlightMode::Rtl,
            FailsafeAction::SurfaceAndDisarm => FlightMode::Land,
        };
        if self.mode != mode {
            self.set_mode(mode, why);
        }
    }

    /// The firmware's answer to a crossing that failed (a flip, deceleration, dive or climb that
    /// did not complete in time: the flight controller fell back to SURFACE, motors idle, arms
    /// back). The controller retries by itself after MOD_RETRY_S; at the NAV_CROSS_TRIES-th
    /// failure in a row the autopilot gives the crossing up: HOLD, floating at the surface with
    /// the motors off (no further attempt until a new mode or target is commanded).
    pub(super) fn on_medium_event(&mut self, e: &ModeEvent) {
        match *e {
            ModeEvent::Changed {
                to: MediumMode::Surface,
                cause: Cause::Timeout,
                ..
            } => {
                self.cross_failures = self.cross_failures.saturating_add(1);
                if self.armed && self.cross_failures >= self.nav_cfg.cross_tries {
                    self.tx.statustext(
                        MavSeverity::MAV_SEVERITY_CRITICAL,
                        text!("Crossing failed {} times: holding", self.cross_failures),
                    );
                    // Also when already in HOLD (a hold entered mid-crossing keeps the
                    // crossing's side): re-entering it floats the vehicle.
                    self.set_mode(FlightMode::Hold, "crossing abandoned");
                    self.cross_failures = 0;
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
    }

    /// Loss of attitude control (roll or pitch beyond FS_ATT_MAX for FS_ATT_TIME with the
    /// motors running), which is how a failed motor shows from inside: stop the motors and float
    /// (the vehicle is buoyant; in the air it falls into the water rather than fly away).
    pub(super) fn check_loss_of_control(&mut self) {
        let Some(fb) = self.fb else { return };
        let tilt = libm::fabsf(fb.euler_rad[0]).max(libm::fabsf(fb.euler_rad[1]));
        let tilted = self.motors_on && tilt.is_finite() && tilt > self.nav_cfg.loc_tilt_rad;
        if !tilted {
            self.tilted_since_us = None;
            return;
        }
        let since = *self.tilted_since_us.get_or_insert(self.now_us);
        if self.now_us.saturating_sub(since) as f32 * 1e-6 >= self.nav_cfg.loc_time_s && self.armed
        {
            self.tx.statustext(
                MavSeverity::MAV_SEVERITY_EMERGENCY,
                text!(
                    "Loss of control (tilt {:.0} deg): motors stopped",
                    tilt.to_degrees()
                ),
            );
            self.disarm("loss of control");
            self.tilted_since_us = None;
        }
    }
}

fn action_name(a: FailsafeAction) -> &'static str {
    match a {
        FailsafeAction::None => "none",
        FailsafeAction::Hold => "HOLD",
        FailsafeAction::Rtl => "RTL",
        FailsafeAction::SurfaceAndDisarm => "surface and disarm",
    }
}
