//! Software-in-the-loop host of the hybrid aerial-underwater quadrotor.
//!
//! Data flow, one way: [`plant`] state -> [`bridge`] (f64 ENU -> firmware `Feedback`) ->
//! `firmware_core::autopilot` -> actuator commands -> [`plant`].
//!
//! - [`plant`]: the vehicle's physics (`../shared/spec/model.md`), parameters from TOML, RK4.
//! - [`cli`]: the parameter flags every subcommand shares (`--params`, `--overlay`, `--set`),
//!   turned into the plant's plain `ParamSources` (the plant does not know the command line).
//! - [`param_table`]: the firmware's parameter table for scripts and docs (`sitl param-table`).
//! - [`replay`]: open-loop replay of logged rotor/arm commands (`sitl replay`).
//! - [`bridge`]: plant state -> firmware feedback, firmware actuators -> plant input.
//! - [`scenario`]: the headless closed-loop runner of the paper's Section 5 cases (file format,
//!   setpoint generator, fly loop, summary, command); [`plot`]: PNG plots of plain time series
//!   (scenario calls plot, never the reverse).
//! - [`campaign`]: Monte Carlo campaigns of dispersed headless runs (`sitl campaign`), local
//!   or in shards for a Dask cluster.
//! - [`sim`]: the lock-step loop and clock of the MAVLink vehicle (`sitl run`).
//! - [`net`]: UDP endpoints with a peer table; [`tlog`]: the MAVLink telemetry log.
//! - [`view`]: the live 3D view in the browser (`--view`, `sitl view`).
pub mod bridge;
pub mod campaign;
pub mod cli;
pub mod net;
pub mod param_table;
pub mod pil;
pub mod plant;
pub mod plot;
pub mod replay;
pub mod scenario;
pub mod sim;
pub mod tlog;
pub mod view;
