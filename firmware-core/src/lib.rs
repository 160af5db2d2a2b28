//! Autopilot of the hybrid aerial-underwater quadrotor of Chen et al. (2019).
//!
//! `#![no_std]`, no heap, no I/O, no clock: every entry point takes the time.
//! Layers, bottom up:
//!
//! - [`frames`]: the frames (ENU/NED, FLU/FRD, Euler angles, quaternions, the local tangent plane
//!   around [`frames::GeoOrigin`]) and their conversions; no MAVLink.
//! - [`number`]: the strict-number rule for every float that comes in (NaN unset only where
//!   MAVLink says so, +-Inf never a value).
//! - [`feedback`]: the true state the host hands in (estimator-free) and the actuator commands out.
//! - [`sensors`]: what the sensors report besides it (specific force, GNSS fix), for telemetry
//!   and the position-loss failsafe.
//! - [`geometry`]: the rotor geometry matrix K of eq. (4), shared with the plant.
//! - [`control`]: sliding-mode altitude, position and attitude laws (eqs. 23-28).
//! - [`mixer`]: inverse of K with saturation priority and the arm-flip sign.
//! - [`modes`]: the Figure 5 medium state machine (air, critical adjustment, water).
//! - [`crossing`]: the surface-crossing rule (approach on the own side at eps + margin, cross
//!   within `MOD_XY_RAD`, stopped over the point), used by [`flight`] and the navigator.
//! - [`flight`]: one control step: setpoint + feedback -> modes -> SMC -> mixer -> actuators.
//! - [`params`]: the one parameter table (name, type, default, range, unit, doc).
//! - [`mission`]: fixed-capacity mission storage, whole-mission validation, the sequencer, all in
//!   local ENU; and the mission service tying them to the link's mission protocol.
//! - [`link`]: the MAVLink microservices (commands, missions, parameters, streams, offboard
//!   setpoints): the boundary where MAVLink's frames are converted to ours and back, once.
//! - [`autopilot`]: the aggregate the host drives: `step`, `handle_datagram`, `poll_transmit`.
#![no_std]
#![deny(unsafe_code)]

// Host builds (tests, the fuzz targets) get the invariant checker and GCS helpers, which allocate.
#[cfg(any(test, feature = "std"))]
extern crate std;

/// `&mut MaybeUninit<F>` of field `$f` of the struct behind the raw pointer `$p`: how an
/// in-place constructor (`init(slot: &mut MaybeUninit<Self>, ..)`) hands a large member's
/// slot to that member's own in-place constructor. Only inside `unsafe`, and only to write.
macro_rules! uninit_field {
    ($p:expr, $f:ident) => {
        &mut *core::ptr::addr_of_mut!((*$p).$f).cast::<core::mem::MaybeUninit<_>>()
    };
}

pub mod autopilot;
pub mod control;
pub mod crossing;
pub mod feedback;
pub mod flight;
pub mod frames;
pub mod geometry;
pub mod link;
pub mod mission;
pub mod mixer;
pub mod modes;
pub mod number;
pub mod params;
pub mod pil;
pub mod sensors;
