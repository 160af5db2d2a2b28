//! MAVLink microservices, onboard side.
