//! MAVLink microservices, onboard side.
pub mod frames;
