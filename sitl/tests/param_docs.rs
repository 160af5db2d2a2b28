//! docs/mavlink.md's parameter list is the firmware's table: every group's generated block is
//! there, once, and reads as `sitl param-table --update-doc` would write it now.

use firmware_core::params::Group;
use sitl::param_table::{doc_groups, update_doc};

#[test]
fn test_mavlink_md_parameter_tables_are_current() {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../docs/mavlink.md");
    let text = std::fs::read_to_string(path).unwrap();
    let mut groups = doc_groups(&text);
    groups.sort_by_key(|g| Group::ALL.iter().position(|a| a == g));
    assert_eq!(
        groups,
        Group::ALL,
        "docs/mavlink.md: one param-table block per group"
    );
    let current = update_doc(&text).unwrap();
    assert!(
        current == text,
        "docs/mavlink.md parameter tables are stale: run \
         `cargo run --release -p sitl -- param-table --update-doc docs/mavlink.md`"
    );
}
