//! The one parameter table: every firmware parameter's name (at most 16 characters, the MAVLink
//! PARAM_VALUE limit), type, default, range, unit and doc. Defaults, validation, the PARAM
//! protocol and `docs/` all read it; nothing else knows a parameter's range.
//!
//! The table is assembled from one group per owner (control gains, navigation and failsafe,
//! simulation faults) so each module keeps its parameters beside its code. Values live in
//! [`ParamStore`]; an `apply` step in each owner converts them into that module's typed config.

pub mod control;
pub mod nav;
pub mod sim;

/// MAVLink parameter type of a table entry (PARAM_VALUE.param_type).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ParamKind {
    /// MAV_PARAM_TYPE_REAL32.
    Real32,
    /// MAV_PARAM_TYPE_INT32 (also used for enums and booleans); values are whole numbers.
    Int32,
}

/// One parameter's definition.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ParamDef {
    /// Name, at most 16 ASCII characters.
    pub name: &'static str,
    /// MAVLink type.
    pub kind: ParamKind,
    /// Default value.
    pub default: f32,
    /// Smallest accepted value (inclusive).
    pub min: f32,
    /// Largest accepted value (inclusive).
    pub max: f32,
    /// Unit, e.g. "m", "rad/s", "" for dimensionless.
    pub unit: &'static str,
    /// One-line description.
    pub doc: &'static str,
}

impl ParamDef {
    /// A REAL32 parameter.
    pub const fn real(
        name: &'static str,
        default: f32,
        min: f32,
        max: f32,
        unit: &'static str,
        doc: &'static str,
    ) -> Self {
        Self {
            name,
            kind: ParamKind::Real32,
            default,
            min,
            max,
            unit,
            doc,
        }
    }

    /// An INT32 parameter (enums, booleans, counts).
    pub const fn int(
        name: &'static str,
        default: i32,
        min: i32,
        max: i32,
        unit: &'static str,
        doc: &'static str,
    ) -> Self {
        Self {
            name,
            kind: ParamKind::Int32,
            default: default as f32,
            min: min as f32,
            max: max as f32,
            unit,
            doc,
        }
    }

    /// Whether `value` is acceptable: finite, in range, whole for INT32.
    pub fn accepts(&self, value: f32) -> bool {
        value.is_finite()
            && value >= self.min
            && value <= self.max
            && (self.kind == ParamKind::Real32 || libm::truncf(value) == value)
    }
}

const PLACEHOLDER: ParamDef = ParamDef::real("", 0.0, 0.0, 0.0, "", "");

const fn concat<const A: usize, const B: usize, const C: usize, const N: usize>(
    a: [ParamDef; A],
    b: [ParamDef; B],
    c: [ParamDef; C],
) -> [ParamDef; N] {
    assert!(A + B + C == N, "parameter table length mismatch");
    let mut out = [PLACEHOLDER; N];
    let mut i = 0;
    while i < A {
        out[i] = a[i];
        i += 1;
    }
    let mut j = 0;
    while j < B {
        out[A + j] = b[j];
        j += 1;
    }
    let mut k = 0;
    while k < C {
        out[A + B + k] = c[k];
        k += 1;
    }
    out
}

/// Number of parameters.
pub const COUNT: usize = control::DEFS.len() + nav::DEFS.len() + sim::DEFS.len();

/// The table, in PARAM protocol index order.
pub const TABLE: [ParamDef; COUNT] = concat(control::DEFS, nav::DEFS, sim::DEFS);

/// Why a parameter value was refused.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ParamError {
    /// No parameter has this name.
    UnknownName,
    /// NaN or infinite.
    NotFinite,
    /// Outside [min, max], or not whole for an INT32 parameter.
    OutOfRange,
}

/// Current values of every parameter, index-aligned with [`TABLE`].
#[derive(Clone, Debug, PartialEq)]
pub struct ParamStore {
    values: [f32; COUNT],
}

impl Default for ParamStore {
    fn default() -> Self {
        Self::new()
    }
}

impl ParamStore {
    /// Every parameter at its default.
    pub fn new() -> Self {
        let mut values = [0.0; COUNT];
        let mut i = 0;
        while i < COUNT {
            values[i] = TABLE[i].default;
            i += 1;
        }
        Self { values }
    }

    /// Index of the parameter called `name`.
    pub fn index_of(name: &str) -> Option<usize> {
        TABLE.iter().position(|d| d.name == name)
    }

    /// Value at `index`.
    pub fn get_index(&self, index: usize) -> Option<f32> {
        self.values.get(index).copied()
    }

    /// Value of `name`.
    pub fn get(&self, name: &str) -> Option<f32> {
        Self::index_of(name).map(|i| self.values[i])
    }

    /// Set `name` to `value` after validation; on error the stored value is unchanged.
    pub fn set(&mut self, name: &str, value: f32) -> Result<usize, ParamError> {
        let index = Self::index_of(name).ok_or(ParamError::UnknownName)?;
        self.set_index(index, value)?;
        Ok(index)
    }

    /// Set the parameter at `index` after validation; on error the stored value is unchanged.
    pub fn set_index(&mut self, index: usize, value: f32) -> Result<(), ParamError> {
        let def = TABLE.get(index).ok_or(ParamError::UnknownName)?;
        if !value.is_finite() {
            return Err(ParamError::NotFinite);
        }
        if !def.accepts(value) {
            return Err(ParamError::OutOfRange);
        }
        self.values[index] = value;
        Ok(())
    }

    /// Value of a parameter that is known to be in the table (used by the `apply` steps).
    ///
    /// # Panics
    /// Never at run time for names in the table; a typo is caught by the unit test that applies
    /// every group to a default store.
    pub fn value(&self, name: &str) -> f32 {
        match self.get(name) {
            Some(v) => v,
            None => panic!("parameter not in table"),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_unique_short_ascii_and_defaults_valid() {
        for (i, d) in TABLE.iter().enumerate() {
            assert!(!d.name.is_empty() && d.name.len() <= 16, "{}", d.name);
            assert!(d.name.is_ascii(), "{}", d.name);
            assert!(
                d.accepts(d.default),
                "default of {} out of its range",
                d.name
            );
            assert!(d.min <= d.max, "{}", d.name);
            assert!(!d.doc.is_empty(), "{} has no doc", d.name);
            for e in &TABLE[i + 1..] {
                assert_ne!(d.name, e.name, "duplicate parameter name");
            }
        }
    }

    #[test]
    fn refused_values_leave_the_store_unchanged() {
        let mut store = ParamStore::new();
        let before = store.clone();
        assert_eq!(
            store.set("NO_SUCH_PARAM", 1.0),
            Err(ParamError::UnknownName)
        );
        if let Some(d) = TABLE.first() {
            assert_eq!(store.set(d.name, f32::NAN), Err(ParamError::NotFinite));
            assert_eq!(store.set(d.name, f32::INFINITY), Err(ParamError::NotFinite));
            if d.max < f32::MAX {
                assert_eq!(
                    store.set(d.name, d.max * 2.0 + 1.0),
                    Err(ParamError::OutOfRange)
                );
            }
        }
        assert_eq!(store, before);
    }
}
