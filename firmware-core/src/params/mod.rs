//! The one parameter table: every firmware parameter's name (at most 16 characters, the MAVLink
//! PARAM_VALUE limit), type, default, range, unit and doc. Defaults, validation, the PARAM
//! protocol and `docs/` all read it; nothing else knows a parameter's range.
//!
//! The rows live in one file per group, each beside what it configures: [`vehicle`] (the
//! controller's model of the vehicle, derived from `params/chen2019.toml`), [`control`] (gains,
//! limits, modes), [`nav`] (navigation, failsafes, mission limits, battery) and [`sim`] (the
//! simulated world). Each file hands its rows to `param_table!` through a `*_rows!` macro, which
//! makes of all of them, in this order:
//!
//! - [`Param`], one id per row (named as the parameter: `Param::SMC_AZ_K1`); `Param as usize` is
//!   the PARAM protocol index;
//! - [`TABLE`], the rows in index order, and [`COUNT`];
//! - the name index behind [`Param::from_name`], sorted at compile time (a duplicate name, a name
//!   longer than 16 characters or a default outside its range does not compile).
//!
//! Values live in [`ParamStore`], read and written by id in O(1). A name is looked up only where
//! one comes in: MAVLink PARAM_* messages (where PX4's names of a few parameters resolve too,
//! [`aliases`]) and the host's TOML files. Each owner reads its group
//! with one `from_params(&ParamStore)` into a typed config ([`nav::NavConfig`],
//! [`sim::SimSettings`], `flight::FlightConfig`).
//!
//! A group macro's rows are `NAME: real(default, min, max, "unit", "doc")` or `NAME: int(...)`;
//! paths in them are resolved here, in `params`.

/// Assemble the table from the groups' rows (see the module doc); invoked once, below.
macro_rules! param_table {
    ($($group:ident {
        $($name:ident : $kind:ident (
            $default:expr, $min:expr, $max:expr, $unit:literal, $doc:literal $(,)?
        )),* $(,)?
    })*) => {
        /// Id of a firmware parameter, named as the parameter; its value is the PARAM protocol
        /// index (`Param::SMC_AZ_K1 as usize`).
        #[allow(non_camel_case_types)]
        #[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
        #[repr(u16)]
        pub enum Param {
            $($(
                #[doc = $doc]
                $name,
            )*)*
        }

        /// Number of parameters.
        pub const COUNT: usize = [$($(Param::$name,)*)*].len();

        const DEFS: [ParamDef; COUNT] = [
            $($(ParamDef::$kind(
                stringify!($name), Group::$group, $default, $min, $max, $unit, $doc
            ),)*)*
        ];

        impl Param {
            /// Every parameter, in index order.
            pub const ALL: [Param; COUNT] = [$($(Param::$name,)*)*];
        }
    };
}

/// Hand the rows of each group macro in the list to the next, then all of them to
/// `param_table!`.
macro_rules! next_group {
    ([$group:ident $(, $rest:ident)*] $($rows:tt)*) => {
        $group! { [$($rest),*] $($rows)* }
    };
    ([] $($rows:tt)*) => {
        param_table! { $($rows)* }
    };
}

pub mod aliases;
#[macro_use]
pub mod vehicle;
#[macro_use]
pub mod control;
#[macro_use]
pub mod nav;
#[macro_use]
pub mod sim;

// PARAM index order: vehicle, control, nav, sim.
next_group!([vehicle_rows, control_rows, nav_rows, sim_rows]);

use core::cmp::Ordering;

/// The file a parameter's row is in (and what it configures).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Group {
    /// `params/vehicle.rs`: the controller's vehicle model (VEH_*, MOT_OMEGA_MAX, MED_EPS).
    Vehicle,
    /// `params/control.rs`: sliding-mode gains, limits, mode machine (SMC_*, LIM_*, MOD_*).
    Control,
    /// `params/nav.rs`: navigation, failsafes, mission limits, battery.
    Nav,
    /// `params/sim.rs`: the simulated world and injected faults (SIM_*).
    Sim,
}

impl Group {
    /// Every group, in index order.
    pub const ALL: [Group; 4] = [Group::Vehicle, Group::Control, Group::Nav, Group::Sim];

    /// Lower-case name, as in the file name.
    pub const fn name(self) -> &'static str {
        match self {
            Group::Vehicle => "vehicle",
            Group::Control => "control",
            Group::Nav => "nav",
            Group::Sim => "sim",
        }
    }

    /// This group's parameters, in index order.
    pub fn params(self) -> impl Iterator<Item = Param> {
        Param::ALL.into_iter().filter(move |p| p.group() == self)
    }
}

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
    /// Group (file) of the row.
    pub group: Group,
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
    /// A REAL32 row.
    const fn real(
        name: &'static str,
        group: Group,
        default: f32,
        min: f32,
        max: f32,
        unit: &'static str,
        doc: &'static str,
    ) -> Self {
        let d = Self {
            name,
            group,
            kind: ParamKind::Real32,
            default,
            min,
            max,
            unit,
            doc,
        };
        d.check();
        d
    }

    /// An INT32 row (enums, booleans, counts).
    const fn int(
        name: &'static str,
        group: Group,
        default: i32,
        min: i32,
        max: i32,
        unit: &'static str,
        doc: &'static str,
    ) -> Self {
        let d = Self {
            name,
            group,
            kind: ParamKind::Int32,
            default: default as f32,
            min: min as f32,
            max: max as f32,
            unit,
            doc,
        };
        d.check();
        d
    }

    /// The rules every row keeps, checked when the table is compiled.
    const fn check(&self) {
        let n = self.name.as_bytes();
        assert!(
            !n.is_empty() && n.len() <= 16,
            "parameter name not 1-16 characters"
        );
        assert!(self.name.is_ascii(), "parameter name not ASCII");
        assert!(!self.doc.is_empty(), "parameter without a doc");
        assert!(self.min <= self.max, "parameter range empty");
        assert!(
            self.default >= self.min && self.default <= self.max,
            "parameter default out of its range"
        );
        assert!(
            self.min.is_finite() && self.max.is_finite(),
            "parameter range not finite"
        );
    }

    /// Whether `value` is acceptable: finite, in range, whole for INT32.
    pub fn accepts(&self, value: f32) -> bool {
        value.is_finite()
            && value >= self.min
            && value <= self.max
            && (self.kind == ParamKind::Real32 || libm::truncf(value) == value)
    }
}

/// The table, in PARAM protocol index order: `TABLE[p as usize]` is the row of `p`.
pub static TABLE: [ParamDef; COUNT] = DEFS;

impl Param {
    /// PARAM protocol index.
    pub const fn index(self) -> usize {
        self as usize
    }

    /// The parameter at PARAM protocol index `index`.
    pub fn from_index(index: usize) -> Option<Param> {
        Param::ALL.get(index).copied()
    }

    /// The parameter called `name` (MAVLink and TOML boundary; a binary search of the sorted
    /// name index).
    pub fn from_name(name: &str) -> Option<Param> {
        BY_NAME
            .binary_search_by(|p| compare(p.name().as_bytes(), name.as_bytes()))
            .ok()
            .map(|i| BY_NAME[i])
    }

    /// Its row.
    pub fn def(self) -> &'static ParamDef {
        &TABLE[self as usize]
    }

    /// Name.
    pub fn name(self) -> &'static str {
        self.def().name
    }

    /// Group.
    pub fn group(self) -> Group {
        self.def().group
    }

    /// Default value.
    pub fn default_value(self) -> f32 {
        self.def().default
    }
}

impl core::fmt::Display for Param {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.write_str(self.name())
    }
}

/// Byte-wise order of two names (usable at compile time).
const fn compare(a: &[u8], b: &[u8]) -> Ordering {
    let mut i = 0;
    while i < a.len() && i < b.len() {
        if a[i] != b[i] {
            return if a[i] < b[i] {
                Ordering::Less
            } else {
                Ordering::Greater
            };
        }
        i += 1;
    }
    if a.len() < b.len() {
        Ordering::Less
    } else if a.len() > b.len() {
        Ordering::Greater
    } else {
        Ordering::Equal
    }
}

/// Every parameter sorted by name; a duplicate name stops the build.
const fn sorted_by_name() -> [Param; COUNT] {
    let mut out = Param::ALL;
    let mut i = 1;
    while i < COUNT {
        let mut j = i;
        while j > 0 {
            let a = DEFS[out[j - 1] as usize].name.as_bytes();
            let b = DEFS[out[j] as usize].name.as_bytes();
            match compare(a, b) {
                Ordering::Greater => {
                    let t = out[j - 1];
                    out[j - 1] = out[j];
                    out[j] = t;
                    j -= 1;
                }
                Ordering::Equal => panic!("duplicate parameter name"),
                Ordering::Less => break,
            }
        }
        i += 1;
    }
    out
}

static BY_NAME: [Param; COUNT] = sorted_by_name();

/// Why a parameter value was refused.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ParamError {
    /// NaN or infinite.
    NotFinite,
    /// Outside [min, max], or not whole for an INT32 parameter.
    OutOfRange,
}

/// Current values of every parameter, indexed by [`Param`].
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
        Self {
            values: DEFS_DEFAULTS,
        }
    }

    /// Value of `p`.
    pub fn get(&self, p: Param) -> f32 {
        self.values[p as usize]
    }

    /// Set `p` to `value` after validation; on error the stored value is unchanged.
    pub fn set(&mut self, p: Param, value: f32) -> Result<(), ParamError> {
        let def = p.def();
        if !value.is_finite() {
            return Err(ParamError::NotFinite);
        }
        if !def.accepts(value) {
            return Err(ParamError::OutOfRange);
        }
        self.values[p as usize] = value;
        Ok(())
    }
}

const DEFS_DEFAULTS: [f32; COUNT] = {
    let mut values = [0.0; COUNT];
    let mut i = 0;
    while i < COUNT {
        values[i] = DEFS[i].default;
        i += 1;
    }
    values
};

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn test_ids_index_their_rows_and_names_find_them() {
        for (i, p) in Param::ALL.iter().enumerate() {
            assert_eq!(p.index(), i);
            assert_eq!(Param::from_index(i), Some(*p));
            assert_eq!(Param::from_name(p.name()), Some(*p), "{p}");
            assert_eq!(p.def(), &TABLE[i]);
        }
        assert_eq!(Param::from_index(COUNT), None);
        for bad in [
            "",
            "NO_SUCH_PARAM",
            "SMC_AZ_K",
            "SMC_AZ_K1 ",
            "smc_az_k1",
            "ZZZZ",
        ] {
            assert_eq!(Param::from_name(bad), None, "{bad}");
        }
    }

    #[test]
    fn test_groups_are_contiguous_in_index_order() {
        let mut seen = 0;
        for g in Group::ALL {
            for p in g.params() {
                assert_eq!(p.index(), seen, "{p} out of its group's block");
                seen += 1;
            }
        }
        assert_eq!(seen, COUNT);
    }

    #[test]
    fn test_refused_values_leave_the_store_unchanged() {
        let mut store = ParamStore::new();
        let before = store.clone();
        let p = Param::NAV_TKO_ALT;
        assert_eq!(store.set(p, f32::NAN), Err(ParamError::NotFinite));
        assert_eq!(store.set(p, f32::INFINITY), Err(ParamError::NotFinite));
        assert_eq!(store.set(p, p.def().max * 2.0), Err(ParamError::OutOfRange));
        let i = Param::FS_LINK_ACT;
        assert_eq!(store.set(i, 1.5), Err(ParamError::OutOfRange));
        assert_eq!(store, before);
        assert_eq!(store.set(p, 3.0), Ok(()));
        assert_eq!(store.get(p), 3.0);
        assert_eq!(store.get(i), i.default_value());
    }
}
