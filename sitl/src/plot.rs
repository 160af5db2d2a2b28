//! Placeholder: plot.
