//! Monte Carlo campaigns (`sitl campaign`, docs/campaigns.md): many headless runs of one base (a
//! scenario of any kind, or a mission flown in-process by the real firmware) with dispersed
//! plant parameters, firmware parameters and start states. The draw of run `i` is a pure function
//! of (seed, i), so a run's row is the same whatever the job count, the shard or the order; the
//! campaign flies scenario bases through the same fly loop `sitl scenario` uses.
//!
//! - [`file`]: the campaign file, its inputs (`DIR/campaign.json`) and validation;
//! - [`dist`]: the dispersion forms and their draws; [`rng`]: the counter-based random source;
//! - [`draw`]: run `i`'s values applied to the plant, the firmware and the start;
//! - [`firmware_model`]: which vehicle the firmware's model describes (nominal or the plant);
//! - [`plan`]: `.plan` and waypoint-list missions; [`gcs`]: the in-process ground station's
//!   frames; [`mission_fly`]: a mission flown from arming to disarming;
//! - [`run`]: one run (draw, fly, evaluate); [`metrics`]: its figures and verdict;
//! - [`rows`]: runs.csv; [`report`]: summary.json and summary.md; [`plots`]: the PNGs;
//! - [`command`]: the command (local jobs, shards, resume, rerun, merge).

pub mod command;
pub mod dist;
pub mod draw;
pub mod file;
pub mod firmware_model;
pub mod gcs;
pub mod metrics;
pub mod mission_fly;
pub mod plan;
pub mod plots;
pub mod report;
pub mod rng;
pub mod rows;
pub mod run;

pub use command::{execute, fly_local, main, CampaignArgs, LocalOptions};
pub use file::{Campaign, Inputs};
pub use run::RunResult;
