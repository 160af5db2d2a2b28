//! The controller defaults file (`sitl::bridge::parse_controller_toml`, `params/controller.toml`)
//! on any text. No panic; all or nothing: what loads is control and navigation parameters only,
//! each inside its range, and applies to a parameter store.
#![no_main]

use firmware_core::params::{Group, ParamStore};
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    let Ok(values) = sitl::bridge::parse_controller_toml(text, "fuzz.toml") else {
        return;
    };
    let mut store = ParamStore::new();
    for (p, v) in values {
        assert!(
            matches!(p.group(), Group::Control | Group::Nav),
            "{}",
            p.name()
        );
        store.set(p, v).expect("a loaded value is in range");
    }
});
