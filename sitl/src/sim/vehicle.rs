//! The deterministic core of `sitl run`: the plant and the autopilot advanced together in
//! simulated time. Everything here is a function of the inputs (parameters, and which datagrams
//! arrive at which step); nothing reads a wall clock or a socket.
//!
//! One step boundary at simulated time t_k, in this order:
//! 1. [`Vehicle::receive`] every datagram that arrived since the last boundary (arrival order);
//! 2. [`Vehicle::control`]: the autopilot's step at t_k on the plant state at t_k;
//! 3. (the caller drains and sends the autopilot's outgoing frames, logs the state);
//! 4. [`Vehicle::advance`]: one plant step with those commands, and the clock moves to t_k+1.

use super::clock::{ClockError, SimClock};
use crate::bridge;
use crate::plant::{Plant, PlantState, VehicleParams};
use firmware_core::autopilot::Autopilot;
use firmware_core::feedback::Actuators;
use nalgebra::Vector3;

/// Plant + autopilot + the clock they share.
pub struct Vehicle {
    plant: Plant,
    autopilot: Autopilot,
    clock: SimClock,
    /// The plant's velocity a step ago, ENU [m/s] (the accelerometer's delta velocity).
    previous_velocity_enu_m_s: Vector3<f64>,
    /// The GNSS receiver has a fix (SIM_GPS_OFF, applied by the runner).
    gps_fix: bool,
    /// `--pil`: the firmware in QEMU, `autopilot` its twin (crate::pil).
    pil: Option<crate::pil::PilAutopilot>,
}

impl Vehicle {
    /// Couple `plant` and `autopilot`; the step is the plant's integration step.
    pub fn new(plant: Plant, autopilot: Autopilot) -> Result<Self, ClockError> {
        Ok(Self {
            clock: SimClock::new(plant.params().dt_s())?,
            previous_velocity_enu_m_s: plant.state().velocity_enu_m_s(),
            plant,
            autopilot,
            gps_fix: true,
            pil: None,
        })
    }

    /// Fly the firmware image in QEMU (`--pil`), booted as the autopilot is now; the autopilot
    /// stays as its twin (crate::pil).
    pub fn attach_pil(&mut self) -> anyhow::Result<()> {
        self.pil = Some(crate::pil::PilAutopilot::start(&self.autopilot)?);
        Ok(())
    }

    /// Why a `--pil` run must stop, once it must.
    pub fn pil_failed(&self) -> Option<&str> {
        self.pil.as_ref().and_then(|p| p.failed())
    }

    /// End a `--pil` run: the image's budget report (None without `--pil`).
    pub fn finish_pil(&mut self) -> Option<anyhow::Result<crate::pil::Budget>> {
        self.pil.take().map(|p| p.finish())
    }

    /// The link clock's time of this step boundary, to the firmware.
    pub fn set_link_time(&mut self, link_us: u64) {
        self.autopilot.set_link_time(link_us);
        if let Some(p) = self.pil.as_mut() {
            p.set_link_time(link_us);
        }
    }

    /// The firmware's next outgoing frame into `out` (the image's with `--pil`).
    pub fn poll_transmit(&mut self, out: &mut [u8]) -> Option<usize> {
        let twin = self.autopilot.poll_transmit(out);
        match self.pil.as_mut() {
            Some(p) => p.poll_transmit(twin, out),
            None => twin,
        }
    }

    /// Simulated time since boot [us].
    pub fn now_us(&self) -> u64 {
        self.clock.now_us()
    }

    /// The clock.
    pub fn clock(&self) -> &SimClock {
        &self.clock
    }

    /// The plant.
    pub fn plant(&self) -> &Plant {
        &self.plant
    }

    /// The plant, e.g. to change its environment at a step boundary.
    pub fn plant_mut(&mut self) -> &mut Plant {
        &mut self.plant
    }

    /// The autopilot.
    pub fn autopilot(&self) -> &Autopilot {
        &self.autopilot
    }

    /// The autopilot, for parameters and outgoing frames at a step boundary.
    pub fn autopilot_mut(&mut self) -> &mut Autopilot {
        &mut self.autopilot
    }

    /// Hand one received datagram from peer `peer` to the autopilot at the current time.
    pub fn receive(&mut self, peer: u8, bytes: &[u8]) {
        self.autopilot
            .handle_datagram(self.clock.now_us(), peer, bytes);
        if let Some(p) = self.pil.as_mut() {
            p.receive(self.clock.now_us(), peer, bytes);
        }
    }

    /// Whether the GNSS receiver has a fix from the next control step on.
    pub fn set_gps_fix(&mut self, fix: bool) {
        self.gps_fix = fix;
    }

    /// The autopilot's control step at the current time, on the current plant state (and what
    /// its sensors report of it).
    pub fn control(&mut self) -> Actuators {
        let state = self.plant.state();
        let fb = bridge::feedback_with_clearance(state, self.plant.clearance_m());
        let sensors = bridge::sensors(
            state,
            &self.previous_velocity_enu_m_s,
            self.plant.params().dt_s(),
            self.plant.params().medium.gravity_m_s2,
            self.gps_fix,
        );
        self.autopilot.sense(&sensors);
        let act = self.autopilot.step(self.clock.now_us(), &fb);
        let Some(p) = self.pil.as_mut() else {
            return act;
        };
        let st = self.autopilot.status();
        let mode = if st.armed {
            st.medium.name()
        } else {
            "disarmed"
        };
        p.control(self.clock.now_us(), &fb, &sensors, &act, mode)
    }

    /// Apply `actuators` for one plant step and advance simulated time: the only place it moves.
    pub fn advance(&mut self, actuators: &Actuators) {
        self.previous_velocity_enu_m_s = self.plant.state().velocity_enu_m_s();
        self.plant.step(&bridge::plant_input(actuators));
        self.clock.advance();
    }
}

/// The start of `sitl run`: floating level at home (the ENU origin), facing east, disarmed.
pub fn floating_at_home(p: &VehicleParams) -> PlantState {
    let h_m = crate::plant::floating_altitude_m(p);
    PlantState::at_rest(Vector3::new(0.0, 0.0, h_m), [0.0; 3])
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn test_vehicle_floats_still_at_home() {
        let params = VehicleParams::chen2019();
        let init = floating_at_home(&params);
        let plant = Plant::new(params, init);
        let autopilot = Autopilot::new(firmware_core::autopilot::BootConfig::new(
            1, 38.867, 121.531, 0.0,
        ));
        let mut v = Vehicle::new(plant, autopilot).unwrap();
        for _ in 0..2000 {
            let a = v.control();
            v.advance(&a);
        }
        assert_eq!(v.now_us(), 2_000_000);
        let s = v.plant().state();
        assert!((s.t_s - 2.0).abs() < 1e-12);
        // Disarmed and floating (model.md: at rest at h ~ -0.05 m): stays there, at home.
        assert!(
            (s.position_enu_m.z + 0.05).abs() < 0.02,
            "{}",
            s.position_enu_m
        );
        assert!(s.position_enu_m.xy().norm() < 0.01, "{}", s.position_enu_m);
    }
}
