//! Parameter group: sim. See [`super`] for the table these rows join.

use super::ParamDef;

/// Rows of this group, in PARAM index order.
pub const DEFS: [ParamDef; 0] = [];
