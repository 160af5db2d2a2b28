//! The vehicle parameter loader (`sitl::plant::params::VehicleParams`) on any text after the
//! first byte, which picks the use: a complete file (`--params`), an overlay on the bundled file
//! (`--overlay`), or each line a `--set section.key=value`. No panic; whatever loads validates,
//! and writes out to a file that loads back to the same parameters.
#![no_main]

use libfuzzer_sys::fuzz_target;
use sitl::plant::params::VehicleParams;
use std::sync::OnceLock;

/// The bundled file as the base of the layers.
fn base() -> &'static str {
    static BASE: OnceLock<String> = OnceLock::new();
    BASE.get_or_init(|| VehicleParams::chen2019().to_toml_string())
}

fuzz_target!(|data: &[u8]| {
    let Some((&mode, rest)) = data.split_first() else {
        return;
    };
    let Ok(text) = std::str::from_utf8(rest) else {
        return;
    };
    let loaded = match mode % 3 {
        0 => VehicleParams::from_toml_str(text, "fuzz.toml"),
        1 => VehicleParams::with_layers(base(), "base", &[(text.into(), "overlay".into())], &[]),
        _ => {
            let sets: Vec<String> = text.lines().map(String::from).collect();
            VehicleParams::with_layers(base(), "base", &[], &sets)
        }
    };
    if let Ok(p) = loaded {
        p.validate().expect("loaded parameters are valid");
        let again = VehicleParams::from_toml_str(&p.to_toml_string(), "written")
            .expect("written parameters load");
        assert_eq!(again, p, "round trip");
    }
});
