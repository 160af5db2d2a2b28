//! params/controller.toml lists the firmware's control group (the one table is the source): every
//! row with the same default, nothing else; in particular no vehicle-model value (VEH_*,
//! MOT_OMEGA_MAX, MED_EPS), which comes from the vehicle file.

use firmware_core::params::{Group, Param};
use sitl::bridge::{controller_toml_from_table, load_controller_toml, parse_controller_toml};

#[test]
fn controller_toml_has_every_control_row_with_its_default() {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../params/controller.toml");
    let values = load_controller_toml(std::path::Path::new(path)).unwrap_or_else(|e| {
        panic!(
            "{e}\nregenerate it with `sitl param-table --format controller-toml`:\n{}",
            controller_toml_from_table()
        );
    });
    let rows: Vec<Param> = Group::Control.params().collect();
    for p in &rows {
        let v = values.iter().find(|(n, _)| n == p).map(|(_, v)| *v);
        assert_eq!(
            v,
            Some(p.default_value()),
            "{p} in params/controller.toml; regenerate it with \
             `sitl param-table --format controller-toml`:\n{}",
            controller_toml_from_table()
        );
    }
    assert_eq!(
        values.len(),
        rows.len(),
        "extra keys in params/controller.toml"
    );
}

#[test]
fn generated_text_parses_back_to_the_table() {
    let values = parse_controller_toml(&controller_toml_from_table(), "generated").unwrap();
    let rows: Vec<(Param, f32)> = Group::Control
        .params()
        .map(|p| (p, p.default_value()))
        .collect();
    assert_eq!(values.len(), rows.len());
    for r in &rows {
        assert!(values.contains(r), "{}", r.0);
    }
}
