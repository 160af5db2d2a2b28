//! The catch-up after a crossing (robust laws, issue 8): the reference the laws fly from where the
//! vehicle comes out of the layer to the moving target, instead of the step the target makes.
//!
//! In the layer and the flips x, y are held (vertical crossing, Section 5.3) while a moving target
//! runs on: when the pure mode (AIR, WATER) begins, the shaped target jumps ~1.5 m on the Section
//! 5.3 sine. The paper's surface closes such a step at the speed limit, then with its slope k1/k2
//! (1/s in water): an exponential tail. The reference here starts at the vehicle's position and
//! velocity and is kept as the target plus an offset that closes: it moves with the target (and
//! turns when the target turns), at most at the speed limits, while the offset's rate changes at
//! most by `accel` per second; the offset closes at the rate from which it can still stop at 0 at
//! half that rate (sqrt(a |gap|), linear with [`FINAL_TIME_S`] over the last centimetres), so
//! the reference reaches the target in finite time without passing it, and then hands over to
//! the target itself. The laws get the reference's position and velocity as their target and
//! feed-forward; the vehicle only has to follow a path it can fly.
//!
//! The reference keeps [`SPEED_SHARE`] of each speed limit and stays on a leash: never further
//! from the vehicle than the rest of the limit, divided by the surface slope k1/k2, allows. So the
//! laws' velocity command v_c = v_ref - (k1/k2) e stays within the speed limit (the x/y and
//! altitude laws' anti-windup holds their integrals while the limit cuts), and a vehicle that
//! cannot follow (a current at the tilt limit) holds the reference back instead of being left
//! behind by it.

use libm::sqrtf;

/// Time constant of the reference's last approach [s]: the gap closes linearly below
/// ~accel FINAL_TIME_S^2 instead of with the root, so the discrete step does not chatter.
const FINAL_TIME_S: f32 = 0.2;
/// The reference hands over to the target once this close [m] and this slow relative to it
/// [m/s].
const DONE_M: f32 = 1e-3;
const DONE_M_S: f32 = 1e-3;
/// Share of each speed limit the reference moves at, at most; the rest is the feedback's.
pub(super) const SPEED_SHARE: f32 = 0.9;

/// The limits the reference keeps.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(super) struct CatchUpLimits {
    /// Largest horizontal speed [m/s] (> 0).
    pub speed_xy_m_s: f32,
    /// Largest climb speed [m/s] (> 0).
    pub speed_up_m_s: f32,
    /// Largest descent speed [m/s] (> 0).
    pub speed_down_m_s: f32,
    /// Largest change of the reference velocity, horizontal (as a vector) and vertical [m/s^2].
    pub accel_m_s2: [f32; 2],
    /// Largest distance of the reference from the vehicle, horizontal and vertical [m]
    /// (infinite: none).
    pub leash_m: [f32; 2],
}

impl CatchUpLimits {
    /// The limits within the laws' speed limits `speed_m_s` (horizontal, up, down [m/s]) for
    /// surface slopes `slope_1_s` (x/y, z [1/s]) and the reference's acceleration `accel_m_s2`.
    pub(super) fn within(speed_m_s: [f32; 3], slope_1_s: [f32; 2], accel_m_s2: f32) -> Self {
        let [v_xy, v_up, v_dn] = speed_m_s;
        let rest = 1.0 - SPEED_SHARE;
        Self {
            speed_xy_m_s: SPEED_SHARE * v_xy,
            speed_up_m_s: SPEED_SHARE * v_up,
            speed_down_m_s: SPEED_SHARE * v_dn,
            accel_m_s2: [accel_m_s2; 2],
            leash_m: [
                rest * v_xy / slope_1_s[0],
                rest * v_up.min(v_dn) / slope_1_s[1],
            ],
        }
    }
}

/// The reference's state: inactive; started at the vehicle's (position, velocity), ENU; or
/// under way as its offset from the target and the offset's rate. Kept relative to the target,
/// the reference turns with the target when the target turns (the Section 5.3 sine reverses
/// during the catch-up): only the offset's rate is acceleration limited, not the target's.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub(super) struct CatchUp {
    state: Option<Reference>,
}

#[derive(Clone, Copy, Debug, PartialEq)]
enum Reference {
    Start([f32; 3], [f32; 3]),
    Offset([f32; 3], [f32; 3]),
}

/// The speed toward a target `gap_m` away from which a stop on it at `accel_m_s2 / 2` is still
/// possible, linear over the last ~accel FINAL_TIME_S^2.
fn approach_speed(gap_m: f32, accel_m_s2: f32) -> f32 {
    let a = 0.5 * accel_m_s2;
    (gap_m / FINAL_TIME_S).min(sqrtf(2.0 * a * gap_m))
}

/// a - b.
fn sub3(a: [f32; 3], b: [f32; 3]) -> [f32; 3] {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}

/// a + b.
fn add3(a: [f32; 3], b: [f32; 3]) -> [f32; 3] {
    [a[0] + b[0], a[1] + b[1], a[2] + b[2]]
}

/// Move velocity `v` toward `want` by at most `max_dv` (as a vector of `N` axes).
fn toward<const N: usize>(v: &mut [f32; N], want: [f32; N], max_dv: f32) {
    let mut d = [0.0f32; N];
    let mut n2 = 0.0;
    for i in 0..N {
        d[i] = want[i] - v[i];
        n2 += d[i] * d[i];
    }
    let k = if n2 > max_dv * max_dv {
        max_dv / sqrtf(n2)
    } else {
        1.0
    };
    for i in 0..N {
        v[i] += k * d[i];
    }
}

impl CatchUp {
    /// Start at the vehicle's position and velocity.
    pub(super) fn start(&mut self, position_enu_m: [f32; 3], velocity_enu_m_s: [f32; 3]) {
        self.state = Some(Reference::Start(position_enu_m, velocity_enu_m_s));
    }

    /// Stop: the laws fly the target itself.
    pub(super) fn stop(&mut self) {
        self.state = None;
    }

    /// Whether a catch-up is under way.
    pub(super) fn active(&self) -> bool {
        self.state.is_some()
    }

    /// One step of `dt_s` toward `target` moving at `target_vel`, the vehicle at
    /// `position_enu_m`: the reference (position, velocity) the laws fly this step; the target
    /// itself once caught up (or inactive, or non-finite limits).
    pub(super) fn step(
        &mut self,
        position_enu_m: [f32; 3],
        target: [f32; 3],
        target_vel: [f32; 3],
        dt_s: f32,
        lim: &CatchUpLimits,
    ) -> ([f32; 3], [f32; 3]) {
        let (mut o, mut w) = match self.state {
            None => return (target, target_vel),
            Some(Reference::Start(p, v)) => (sub3(p, target), sub3(v, target_vel)),
            Some(Reference::Offset(o, w)) => (o, w),
        };
        let gap = [-o[0], -o[1], -o[2]];
        let gap_xy = sqrtf(gap[0] * gap[0] + gap[1] * gap[1]);
        let rel2 = w[0] * w[0] + w[1] * w[1] + w[2] * w[2];
        if gap_xy <= DONE_M && gap[2].abs() <= DONE_M && rel2 <= DONE_M_S * DONE_M_S {
            self.state = None;
            return (target, target_vel);
        }
        // horizontal: the target's velocity plus the approach speed along the gap, speed limited
        let s = approach_speed(gap_xy, lim.accel_m_s2[0]);
        let (ux, uy) = if gap_xy > 0.0 {
            (gap[0] / gap_xy, gap[1] / gap_xy)
        } else {
            (0.0, 0.0)
        };
        let mut want_xy = [target_vel[0] + s * ux, target_vel[1] + s * uy];
        let n = sqrtf(want_xy[0] * want_xy[0] + want_xy[1] * want_xy[1]);
        if n > lim.speed_xy_m_s {
            let k = lim.speed_xy_m_s / n;
            want_xy = [want_xy[0] * k, want_xy[1] * k];
        }
        // the offset's rate toward what that asks relative to the target
        let mut wxy = [w[0], w[1]];
        let want_rel = [want_xy[0] - target_vel[0], want_xy[1] - target_vel[1]];
        toward(&mut wxy, want_rel, lim.accel_m_s2[0] * dt_s);
        // vertical: the same on one axis
        let sz = approach_speed(gap[2].abs(), lim.accel_m_s2[1]);
        let want_z =
            (target_vel[2] + sz * gap[2].signum()).clamp(-lim.speed_down_m_s, lim.speed_up_m_s);
        let mut wz = [w[2]];
        toward(&mut wz, [want_z - target_vel[2]], lim.accel_m_s2[1] * dt_s);
        w = [wxy[0], wxy[1], wz[0]];
        for i in 0..3 {
            o[i] += w[i] * dt_s;
        }
        let mut r = add3(target, o);
        // on a leash: never further ahead of the vehicle than the laws can follow unlimited
        let (dx, dy) = (r[0] - position_enu_m[0], r[1] - position_enu_m[1]);
        let d2 = dx * dx + dy * dy;
        let l = lim.leash_m[0];
        if d2 > l * l {
            let k = l / sqrtf(d2);
            r[0] = position_enu_m[0] + k * dx;
            r[1] = position_enu_m[1] + k * dy;
        }
        let dz = r[2] - position_enu_m[2];
        r[2] = position_enu_m[2] + dz.clamp(-lim.leash_m[1], lim.leash_m[1]);
        let o = sub3(r, target);
        let v = add3(target_vel, w);
        if !(r.iter().chain(v.iter()).all(|x| x.is_finite())) {
            self.state = None;
            return (target, target_vel);
        }
        self.state = Some(Reference::Offset(o, w));
        (r, v)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn limits() -> CatchUpLimits {
        // water defaults: 0.6 m/s across, 0.5 up, 0.6 down; slopes 1/s; 0.6 m/s^2
        CatchUpLimits::within([0.6, 0.5, 0.6], [1.0, 1.0], 0.6)
    }

    #[test]
    fn test_limits_keep_a_share_of_the_speed_for_the_feedback() {
        let l = limits();
        assert!((l.speed_xy_m_s - 0.54).abs() < 1e-6);
        // the leash: what is left of the limit over the slope, so v_c = v_ref - e stays within it
        assert!((l.leash_m[0] - 0.06).abs() < 1e-6 && (l.leash_m[1] - 0.05).abs() < 1e-6);
        assert!(l.speed_xy_m_s + l.leash_m[0] <= 0.6 + 1e-6);
    }

    #[test]
    fn test_reference_flies_from_the_vehicle_to_a_still_target_within_its_limits() {
        // GIVEN a vehicle following the reference exactly, 1.2 m from a target at rest
        let l = limits();
        let target = [1.2, 0.0, -1.0];
        let mut c = CatchUp::default();
        c.start([0.0, 0.0, -1.0], [0.0; 3]);
        let (mut p, mut v_last) = ([0.0, 0.0, -1.0], [0.0f32; 3]);
        let mut steps = 0;
        while c.active() && steps < 20_000 {
            let (r, v) = c.step(p, target, [0.0; 3], 1e-3, &l);
            // THEN speed and acceleration are kept, and it never passes the target
            assert!(v[0] <= l.speed_xy_m_s + 1e-5, "{v:?}");
            // (the hand-over to the target may change the velocity by DONE_M_S at most)
            let dv_max = l.accel_m_s2[0] * 1e-3 + if c.active() { 1e-6 } else { DONE_M_S };
            assert!(
                (v[0] - v_last[0]).abs() <= dv_max,
                "{steps} {v:?} {v_last:?}"
            );
            assert!(r[0] <= target[0] + 1e-6, "{r:?}");
            (p, v_last) = (r, v);
            steps += 1;
        }
        // and it hands over to the target in finite time (about 1.2 / 0.54 + 0.54 / 0.6 s)
        assert!(!c.active(), "still catching up after {steps} steps");
        assert!(steps < 5000, "{steps}");
        assert_eq!(c.step(p, target, [0.0; 3], 1e-3, &l), (target, [0.0; 3]));
    }

    #[test]
    fn test_reference_turns_with_a_reversing_target() {
        // GIVEN a target on x = sin(0.5 t) (Section 5.3), the reference started 0.5 m behind it
        // at its velocity, the vehicle following the reference exactly
        let l = limits();
        let dt = 1e-3f32;
        let target = |t: f32| {
            (
                [libm::sinf(0.5 * t), 0.0, -1.0],
                [0.5 * libm::cosf(0.5 * t), 0.0, 0.0],
            )
        };
        let mut c = CatchUp::default();
        let (t0, v0) = target(2.0);
        c.start([t0[0] - 0.5, 0.0, -1.0], v0);
        let (mut p, mut rel_last) = ([t0[0] - 0.5, 0.0, -1.0], [0.0f32; 3]);
        let mut n = 0;
        while c.active() && n < 10_000 {
            let t = 2.0 + n as f32 * dt;
            let (tp, tv) = target(t);
            let (r, v) = c.step(p, tp, tv, dt, &l);
            // THEN only the reference's velocity relative to the target is acceleration
            // limited: through the reversal at t = pi its velocity is the target's plus an
            // offset rate that changes by at most accel dt a step
            let rel = [v[0] - tv[0], v[1] - tv[1], v[2] - tv[2]];
            if c.active() {
                assert!(
                    (rel[0] - rel_last[0]).abs() <= l.accel_m_s2[0] * dt + 1e-5,
                    "{n}"
                );
            }
            // and it never runs past the target: the offset only shrinks toward 0
            assert!(r[0] <= tp[0] + 1e-4, "{n}: {r:?} {tp:?}");
            (p, rel_last) = (r, rel);
            n += 1;
        }
        // the gap closed within ~0.5 / 0.54 + 0.54 / 0.6 s, the target reversed on the way
        assert!(!c.active() && n > 1142 && n < 4000, "{n}");
    }

    #[test]
    fn test_reference_stays_on_the_leash_of_a_vehicle_that_cannot_follow() {
        let l = limits();
        let mut c = CatchUp::default();
        c.start([0.0; 3], [0.0; 3]);
        for _ in 0..5000 {
            let (r, _) = c.step([0.0; 3], [5.0, 5.0, -3.0], [0.0; 3], 1e-3, &l);
            assert!(
                (r[0] * r[0] + r[1] * r[1]).sqrt() <= l.leash_m[0] + 1e-6,
                "{r:?}"
            );
            assert!(r[2].abs() <= l.leash_m[1] + 1e-6);
        }
        assert!(c.active());
        c.stop();
        assert!(!c.active());
    }
}
