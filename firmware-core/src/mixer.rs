//! Placeholder: mixer.
