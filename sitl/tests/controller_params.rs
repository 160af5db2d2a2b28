//! params/controller.toml mirrors the firmware's control table (the one source): every row with
//! the same default, nothing else.

use firmware_core::params::control::DEFS;
use sitl::bridge::{controller_toml_from_table, load_controller_toml, parse_controller_toml};

#[test]
fn controller_toml_has_every_control_row_with_its_default() {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../params/controller.toml");
    let values = load_controller_toml(std::path::Path::new(path)).unwrap_or_else(|e| {
        panic!("{e}\nexpected content:\n{}", controller_toml_from_table());
    });
    for d in DEFS.iter() {
        let v = values.iter().find(|(n, _)| *n == d.name).map(|(_, v)| *v);
        assert_eq!(
            v,
            Some(d.default),
            "{} in params/controller.toml; regenerate it as:\n{}",
            d.name,
            controller_toml_from_table()
        );
    }
    assert_eq!(
        values.len(),
        DEFS.len(),
        "extra keys in params/controller.toml"
    );
}

#[test]
fn generated_text_parses_back_to_the_table() {
    let values = parse_controller_toml(&controller_toml_from_table(), "generated").unwrap();
    assert_eq!(values.len(), DEFS.len());
    for d in DEFS.iter() {
        assert!(values.contains(&(d.name, d.default)), "{}", d.name);
    }
}
