//! Placeholder: tlog.
