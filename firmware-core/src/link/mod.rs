//! MAVLink microservices, onboard side: bytes in and out ([`wire`], [`outbox`]), message signing
//! between them and the microservices ([`signing`]), and one module
//! per microservice (commands, parameters, FTP, log download, missions, offboard setpoints, streams, telemetry
//! contents, peers). This is the boundary where MAVLink's frames (NED / FRD, latitude/longitude,
//! AMSL, yaw from north) meet the firmware's (ENU / FLU from the origin, heights above the
//! surface, yaw from east): incoming messages are decoded into the firmware's own typed requests
//! ([`command::CommandRequest`]'s targets, [`mission_item::decode`], [`setpoint`]) and outgoing
//! ones encoded ([`telemetry`]), through [`crate::frames`]. The autopilot aggregate wires them to
//! the vehicle state. Every float read from the link goes through [`number`]'s rule.
pub mod command;
pub mod ftp;
pub mod log_protocol;
pub mod mission_item;
pub mod mission_messages;
pub mod mission_protocol;
pub mod mission_raw;
pub mod outbox;
pub mod param_protocol;
pub mod peers;
pub mod setpoint;
pub mod signing;
pub mod streams;
pub mod telemetry;
pub mod text;
pub mod wire;
