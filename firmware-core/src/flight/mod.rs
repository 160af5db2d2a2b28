//! One control step: setpoint + feedback -> Figure 5 modes -> sliding-mode laws -> mixer -> actuators.
//!
//! The glue of the control layer (PX4's "module"): it reads the parameters once per
//! [`FlightController::apply_params`], converts them into typed gains and the vehicle model, and
//! calls the laws' setters; the laws in [`crate::control`] never see a parameter.
//!
//! Per step ([`FlightController::step`]):
//! 1. the mode machine ([`crate::modes`]) decides the medium phase from altitude, attitude, rotor
//!    speeds, arm angle and the target's side of the surface;
//! 2. the setpoint is shaped for the phase by the crossing rule of [`crate::crossing`]: inside the
//!    layer |h| <= eps the motion is vertical (x, y held where the layer was entered); a target
//!    across the surface is approached on the vehicle's own side first (within `MOD_XY_RAD`);
//!    errors are limited so speeds stay within `LIM_V*`;
//! 3. the compound multi-model: the air or water gain set by arm configuration, the model terms
//!    (kT, kQ, buoyancy, added mass, drag) blended by ks(h) of eq. (20);
//! 4. altitude SMC (eqs. 23-26) -> U1; x/y law -> desired roll/pitch; attitude SMC (eq. 28) ->
//!    moments; mixer (inverse of eq. 4, arm-flip sign) -> rotor speeds;
//! 5. with a medium's robust laws on (`SMC_A_ROBUST`, `SMC_W_ROBUST`, `docs/control.md`): the
//!    integral sliding surfaces of [`crate::control::integral`], one set per medium, told by the
//!    mode ([`crate::modes::IntegralAction`]), the layer and the limits when to hold; the water
//!    drag fed forward at the commanded vertical velocity; the reference acceleration from the
//!    setpoint's velocity; the x/y law's adaptive water drag model
//!    ([`crate::control::drag_adapt`]); after a crossing, a catch-up reference from the vehicle
//!    to the moving target (`catch_up`). Off, each law is the paper's as printed (today's
//!    scenario CSVs).
//!
//! Files: `config` (parameters -> [`FlightConfig`]), `setpoint` ([`Setpoint`]), `shape` (step 2),
//! `catch_up` (step 5's reference after a crossing),
//! `model` (step 3's terms, the drag, the known moments, the speed limit), `kinematics`
//! (rotation, [`AttitudeTrig`], eq. 6), `controller` ([`FlightController`], the step).
//!
//! Deterministic and pure apart from its own state; time comes in as `now_us`.

mod catch_up;
mod config;
mod controller;
mod kinematics;
mod model;
mod setpoint;
mod shape;

pub use crate::modes::{MediumMode, ModeEvent};
pub use config::{FlightConfig, GainSet, RobustGains, VehicleModel};
pub use controller::{AttitudeTarget, FlightController, FlightStatus, Integrals};
pub use kinematics::{euler_rates, euler_rates_sc, rotation_body_to_enu, AttitudeTrig};
pub use model::{
    drag_enu, drag_enu_z, medium_ks, speed_limit_xy_m_s, CRUISE_FORCE_SHARE, MIN_SPEED_XY_M_S,
};
pub use setpoint::Setpoint;

/// Test feedback: at rest at `pos` (ENU [m]) with the arms at `arm` [rad].
#[cfg(test)]
fn fb_at(pos: [f32; 3], arm: f32) -> crate::feedback::Feedback {
    crate::feedback::Feedback {
        position_enu_m: pos,
        arm_angle_rad: arm,
        ..crate::feedback::Feedback::at_rest()
    }
}
