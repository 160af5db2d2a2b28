//! A sine trajectory's time-only part (its base position and velocity, two `sin_cos` per step) at
//! every step of a run, computed once and shared by the runs of a campaign, which all fly the
//! same trajectory at the same instants: the setpoint stays the trajectory's own function of
//! (t, z), the table only spares recomputing what depends on t alone.
//!
//! Each entry keeps the instant it was computed for, and is used only when the plant's clock
//! reads exactly that instant (bit for bit): a run that steps differently (another `dt_s`,
//! another start time) gets the trajectory computed as without the table, so the table can never
//! change a result.

use firmware_core::flight::Setpoint;

use super::trajectory::{sine_base, sine_setpoint, Trajectory};
use crate::plant::time_after_steps_s;

/// The base (position, velocity) of a sine trajectory at the instants of steps 0..n.
#[derive(Debug, Clone, PartialEq)]
pub struct SetpointTable {
    /// The trajectory (a sine): what an instant outside the table is computed from.
    trajectory: Trajectory,
    /// Its `surface_offset_m` and `yaw_rad`.
    surface_offset_m: f64,
    yaw_rad: f64,
    /// (t [s], base position [m], base velocity [m/s]) of each step.
    entries: Vec<(f64, [f64; 3], [f64; 3])>,
}

impl SetpointTable {
    /// The table of `trajectory` for a run starting at `t0_s` with steps of `dt_s` over
    /// `duration_s`; `None` unless it is a sine (the other kinds cost little per step).
    pub fn new(trajectory: &Trajectory, t0_s: f64, dt_s: f64, duration_s: f64) -> Option<Self> {
        let Trajectory::Sine {
            amplitude_m: a,
            omega_rad_s: w,
            phase_rad: ph,
            offset_m: o,
            surface_offset_m,
            yaw_rad,
        } = trajectory
        else {
            return None;
        };
        let steps = (duration_s / dt_s).round();
        // 56 bytes a step: up to 10^6 steps (56 MB, 1000 s at 1 kHz); longer runs compute each
        // step (and NaN steps fail the test).
        if !(0.0..=1e6).contains(&steps) {
            return None;
        }
        let entries = (0..=steps as u64)
            .map(|n| {
                let t = time_after_steps_s(t0_s, dt_s, n);
                let (base, vel) = sine_base(a, w, ph, o, t);
                (t, base, vel)
            })
            .collect();
        Some(SetpointTable {
            trajectory: trajectory.clone(),
            surface_offset_m: *surface_offset_m,
            yaw_rad: *yaw_rad,
            entries,
        })
    }

    /// The trajectory the table was made of.
    pub fn trajectory(&self) -> &Trajectory {
        &self.trajectory
    }

    /// The trajectory's setpoint and ideal position at step `n`, instant `t_s`, altitude `z_m`:
    /// from the table when step `n` is at `t_s`, computed otherwise. The same value as
    /// [`Trajectory::setpoint`] either way.
    pub fn setpoint(&self, n: u64, t_s: f64, z_m: f64, eps_m: f64) -> (Setpoint, [f64; 3]) {
        match self.entries.get(n as usize) {
            Some(&(t, base, vel)) if t.to_bits() == t_s.to_bits() => {
                sine_setpoint(self.surface_offset_m, self.yaw_rad, base, vel, z_m, eps_m)
            }
            _ => self.trajectory.setpoint(t_s, z_m, eps_m),
        }
    }

    /// Steps in the table.
    pub fn len(&self) -> usize {
        self.entries.len()
    }

    /// No steps (never, for a table [`SetpointTable::new`] made).
    pub fn is_empty(&self) -> bool {
        self.entries.is_empty()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scenario::Scenario;

    fn cross_medium() -> Trajectory {
        Scenario::bundled("cross-medium").unwrap().trajectory
    }

    #[test]
    fn the_table_gives_the_trajectorys_setpoints_bit_for_bit() {
        let tr = cross_medium();
        let table = SetpointTable::new(&tr, 0.0, 1e-3, 36.0).unwrap();
        assert_eq!(table.len(), 36_001);
        let eps = 0.05;
        for n in (0..36_001u64).step_by(7) {
            let t = time_after_steps_s(0.0, 1e-3, n);
            // Above, in and below the layer: the side term is computed from z at each call.
            for z in [1.0, 0.01, -0.01, -1.0, 0.0] {
                assert_eq!(table.setpoint(n, t, z, eps), tr.setpoint(t, z, eps));
            }
        }
    }

    #[test]
    fn an_instant_the_table_does_not_hold_is_computed() {
        let tr = cross_medium();
        let table = SetpointTable::new(&tr, 0.0, 1e-3, 1.0).unwrap();
        // Another step (dt 1.5 ms), past the end, a shifted start: each equals the trajectory's.
        for (n, t) in [(10u64, 0.015), (5000, 5.0), (3, 0.1 + 3e-3)] {
            assert_eq!(table.setpoint(n, t, 1.0, 0.05), tr.setpoint(t, 1.0, 0.05));
        }
        // An entry is served only at its own instant: changed, it shows at t = 0.01 (step 10),
        // not at another instant asked for as step 10.
        let mut marked = table.clone();
        marked.entries[10].1 = [9.0; 3];
        let nine = sine_setpoint(0.25, 0.0, [9.0; 3], marked.entries[10].2, 1.0, 0.05);
        assert_eq!(marked.setpoint(10, 0.01, 1.0, 0.05), nine);
        assert_eq!(
            marked.setpoint(10, 0.015, 1.0, 0.05),
            tr.setpoint(0.015, 1.0, 0.05)
        );
    }

    #[test]
    fn only_sines_get_a_table() {
        let step = Scenario::bundled("air-step").unwrap().trajectory;
        assert!(SetpointTable::new(&step, 0.0, 1e-3, 30.0).is_none());
        assert!(SetpointTable::new(&cross_medium(), 0.0, 1e-3, f64::INFINITY).is_none());
        assert!(SetpointTable::new(&cross_medium(), 0.0, 1e-3, 2e3).is_none());
    }
}
