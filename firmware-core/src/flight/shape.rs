//! The setpoint shaped for the medium mode each step (Figure 5 and Section 5.3), by the crossing
//! rule of [`crate::crossing`]: what the position target and feed-forward become in and around
//! the layer.

use libm::sqrtf;

use super::Setpoint;
use crate::crossing::Crossing;
use crate::feedback::Feedback;
use crate::modes::MediumMode;

/// The shaping's memory between steps: the held crossing point and whether the vehicle has stopped
/// over it.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub(super) struct Shaper {
    /// x, y held in the layer and in the critical modes (where the layer was entered, or the
    /// crossing point), and over the crossing point during an approach [m].
    hold_xy_m: Option<[f32; 2]>,
    /// The vehicle stopped over the crossing point in this approach (the vertical crossing goes
    /// on even if it then drifts or speeds up).
    approach_ready: bool,
}

impl Shaper {
    /// Forget the hold and the approach.
    pub(super) fn reset(&mut self) {
        *self = Self::default();
    }

    /// The position target and feed-forward velocity for `mode`: inside the layer and in every
    /// critical mode the motion is vertical (x, y held where the layer was entered); a target that
    /// leads into or across the layer is first approached on the vehicle's own side just outside
    /// the layer: flown to at that altitude if out of the crossing radius, then stopped over
    /// before the vertical crossing starts; a crossing aims just past the layer on the target's
    /// side.
    pub(super) fn shape(
        &mut self,
        rule: &Crossing,
        mode: MediumMode,
        fb: &Feedback,
        sp: &Setpoint,
    ) -> ([f32; 3], [f32; 3]) {
        const AIR_SIDE: bool = false;
        const WATER_SIDE: bool = true;
        let [x, y, h] = fb.position_enu_m;
        let [vx, vy, _] = fb.velocity_enu_m_s;
        let z_sp = sp.position_enu_m[2];
        let wants_water = z_sp < 0.0;
        let dx = sp.position_enu_m[0] - x;
        let dy = sp.position_enu_m[1] - y;
        let dist = sqrtf(dx * dx + dy * dy);
        let near = rule.within_radius(dist, self.hold_xy_m.is_some());
        let in_layer = rule.in_layer(h);
        // Outside the layer: does the target lead into it from our side?
        let own_side_water = mode == MediumMode::Water;
        let approaching = match mode {
            MediumMode::Air | MediumMode::Water => rule.leads_into_layer(h, z_sp, own_side_water),
            _ => false,
        };
        // The critical modes aim just past the layer on the side they are heading for.
        let mut z_target = match mode {
            MediumMode::EntryDecel => rule.outside_layer_m(WATER_SIDE),
            MediumMode::EntryDive => rule.keep_outside(z_sp, WATER_SIDE),
            MediumMode::ExitAccel => rule.keep_outside(z_sp, AIR_SIDE),
            MediumMode::Water if !wants_water => rule.outside_layer_m(AIR_SIDE),
            MediumMode::Air | MediumMode::Water => z_sp,
            _ => h,
        };
        if mode.is_critical() || in_layer {
            if self.hold_xy_m.is_none() {
                self.hold_xy_m = Some([x, y]);
            }
        } else if approaching && near {
            let hold = *self
                .hold_xy_m
                .get_or_insert([sp.position_enu_m[0], sp.position_enu_m[1]]);
            let off = sqrtf((x - hold[0]) * (x - hold[0]) + (y - hold[1]) * (y - hold[1]));
            self.approach_ready |= rule.stopped_over(off, sqrtf(vx * vx + vy * vy));
            if !self.approach_ready {
                z_target = rule.outside_layer_m(own_side_water);
            }
        } else {
            self.hold_xy_m = None;
            self.approach_ready = false;
            if approaching {
                // Far: fly over on our side of the layer first.
                z_target = rule.keep_outside(z_sp, own_side_water);
            }
        }
        if !(mode.is_critical() || in_layer || approaching) {
            self.approach_ready = false;
        }
        let mut target = sp.position_enu_m;
        let mut vff = sp.velocity_enu_m_s;
        if let Some([hx, hy]) = self.hold_xy_m {
            target[0] = hx;
            target[1] = hy;
            vff[0] = 0.0;
            vff[1] = 0.0;
        }
        if z_target != z_sp || mode.is_critical() {
            vff[2] = 0.0;
        }
        target[2] = z_target;
        (target, vff)
    }
}

#[cfg(test)]
mod tests {
    use super::super::{fb_at, FlightController};
    use super::*;
    use crate::params::ParamStore;
    use core::f32::consts::PI;

    #[test]
    fn test_target_across_the_surface_is_approached_above_it() {
        // Far from an underwater target, in air: hold just above the layer until within MOD_XY_RAD.
        let mut fc = FlightController::new(&ParamStore::new());
        let fb = fb_at([0.0, 0.0, 3.0], 0.0);
        fc.step(0, &fb, &Setpoint::hold([10.0, 0.0, -2.0]), true);
        assert!((fc.status().target_enu_m[2] - 0.35).abs() < 1e-6);
        assert_eq!(fc.medium(), MediumMode::Air);
        // close to it horizontally: stop over the crossing point first (still held above the layer)
        let fb = fb_at([9.5, 0.0, 3.0], 0.0);
        fc.step(1000, &fb, &Setpoint::hold([10.0, 0.0, -2.0]), true);
        let t = fc.status().target_enu_m;
        assert_eq!(t, [10.0, 0.0, 0.35]);
        // over it and slow: descend vertically to the target depth
        let fb = fb_at([10.02, 0.0, 3.0], 0.0);
        fc.step(2000, &fb, &Setpoint::hold([10.0, 0.0, -2.0]), true);
        assert_eq!(fc.status().target_enu_m, [10.0, 0.0, -2.0]);
        // moving fast over it after that does not re-raise the target (no jitter)
        let mut fast = fb_at([10.05, 0.0, 2.0], 0.0);
        fast.velocity_enu_m_s = [0.5, 0.0, -1.0];
        fc.step(3000, &fast, &Setpoint::hold([10.0, 0.0, -2.0]), true);
        assert_eq!(fc.status().target_enu_m[2], -2.0);
        // inside the layer: ENTRY_DECEL, x/y still held at the crossing point
        let fb = fb_at([10.03, 0.01, 0.2], 0.0);
        fc.step(4000, &fb, &Setpoint::hold([10.0, 0.0, -2.0]), true);
        assert_eq!(fc.medium(), MediumMode::EntryDecel);
        let t = fc.status().target_enu_m;
        assert_eq!([t[0], t[1]], [10.0, 0.0]);
    }

    #[test]
    fn test_water_target_above_is_approached_below_the_layer() {
        // Underwater, moving, target above the surface nearby: stop below the layer first.
        let mut fc = FlightController::new(&ParamStore::new());
        let mut fb = fb_at([0.0, 0.0, -1.0], PI);
        fb.velocity_enu_m_s = [0.4, 0.0, 0.0];
        fc.step(0, &fb, &Setpoint::hold([0.2, 0.0, 1.0]), true);
        assert_eq!(fc.medium(), MediumMode::Water);
        assert_eq!(fc.status().target_enu_m, [0.2, 0.0, -0.35]);
        let fb = fb_at([0.2, 0.0, -0.4], PI);
        fc.step(1000, &fb, &Setpoint::hold([0.2, 0.0, 1.0]), true);
        // ready: aim above the layer (rise on buoyancy with the rotors slowing)
        assert_eq!(fc.status().target_enu_m, [0.2, 0.0, 0.35]);
    }
}
