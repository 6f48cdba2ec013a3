//! Python bindings of heliotrope: the only crate that knows about PyO3.
//!
//! Each area has its own file with a `register` function that fills one
//! submodule of `heliotrope._native`; the pure-Python package re-exports them.
//! Errors map one-to-one onto Python exceptions (see `errors.rs`), and every
//! entry point runs inside `guard`, so no Rust panic ever reaches Python.

use pyo3::prelude::*;

mod convert;
mod dynamics;
mod env;
mod errors;
mod fsw;
mod hw;
mod mission;
mod spacecraft;

pub use errors::{ConfigError, DivergenceError};

fn add_submodule(parent: &Bound<'_, PyModule>, name: &str, register: fn(&Bound<'_, PyModule>) -> PyResult<()>) -> PyResult<()> {
    let m = PyModule::new(parent.py(), name)?;
    register(&m)?;
    parent.add_submodule(&m)
}

#[pymodule]
fn _native(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("ConfigError", m.py().get_type::<ConfigError>())?;
    m.add("DivergenceError", m.py().get_type::<DivergenceError>())?;
    m.add_class::<spacecraft::PySpacecraft>()?;
    add_submodule(m, "dynamics", dynamics::register)?;
    add_submodule(m, "model", spacecraft::register_model)?;
    add_submodule(m, "env", env::register_env)?;
    add_submodule(m, "orbit", env::register_orbit)?;
    add_submodule(m, "hw", hw::register)?;
    add_submodule(m, "mission", mission::register)?;
    add_submodule(m, "fsw", fsw::register)?;
    Ok(())
}
