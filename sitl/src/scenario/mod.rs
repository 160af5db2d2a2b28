//! Headless closed-loop scenarios (`sitl scenario NAME|FILE [--out DIR] [--no-plots]`).
//!
//! A scenario is data (`params/scenarios/NAME.toml`): start state, a setpoint trajectory, optional
//! firmware parameter overrides (`[params]`) and plant overlays (`[plant]`, same sections as
//! `params/chen2019.toml`). The fly loop flies `firmware_core::flight::FlightController` against
//! the plant in lock-step, in simulated time, as fast as the CPU goes; it streams the state CSV
//! that `sitl run` also writes ([`crate::sim::state_csv`]), and the command writes a summary and
//! the PNG plots of [`crate::plot`].
//!
//! - [`file`]: the file format and its validation, the bundled scenarios, what a scenario sets up
//!   (plant and firmware parameters, start state).
//! - [`trajectory`]: the host-side setpoint generator (step, sine, waypoint legs).
//! - [`fly`]: the loop, a function of (scenario, plant parameters, firmware parameters, options)
//!   with the samples and the CSV as optional sinks.
//! - [`record`]: what the loop records at a logged instant.
//! - [`setpoint_table`]: a sine trajectory's time-only part computed once for a campaign's runs.
//! - [`summary`]: the metrics of a run and `summary.txt`.
//! - [`command`]: `sitl scenario`.

pub mod command;
pub mod file;
pub mod fly;
pub mod record;
pub mod setpoint_table;
pub mod summary;
pub mod trajectory;

pub use command::{main, ScenarioArgs};
pub use file::{Scenario, BUNDLED};
pub use fly::{fly, run, run_to_csv, setup, Run, RunOptions};
pub use record::Sample;
pub use setpoint_table::SetpointTable;
pub use summary::{tilt_rad, LegSummary, Summary};
pub use trajectory::{Leg, Trajectory};
