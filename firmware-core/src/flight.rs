//! Placeholder: flight.
