//! Placeholder: bridge.
