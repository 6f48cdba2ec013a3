//! Shared helpers of the fsw integration tests.
#![allow(dead_code)]

use heliotrope_model::Spacecraft;

pub fn reference_craft() -> Spacecraft {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../../examples/spacecraft/reference.toml");
    Spacecraft::from_toml_str(&std::fs::read_to_string(path).expect("reference craft")).expect("valid reference craft")
}
