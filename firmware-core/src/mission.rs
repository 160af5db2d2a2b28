//! Placeholder: mission.
