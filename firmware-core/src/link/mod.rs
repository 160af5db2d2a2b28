//! MAVLink microservices, onboard side: bytes in and out ([`wire`], [`outbox`]), the frame
//! conventions ([`frames`]), and one module per microservice (commands, parameters, missions,
//! streams, telemetry contents, peers). The autopilot aggregate wires them to the vehicle state.
pub mod command;
pub mod frames;
pub mod mission_protocol;
pub mod outbox;
pub mod param_protocol;
pub mod peers;
pub mod streams;
pub mod telemetry;
pub mod text;
pub mod wire;
