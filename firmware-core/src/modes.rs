//! Placeholder: modes.
