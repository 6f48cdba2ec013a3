//! Rust errors to Python exceptions, and the panic guard.

use std::panic::{catch_unwind, AssertUnwindSafe};

use heliotrope_model::config;
use pyo3::exceptions::{PyRuntimeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::PyList;

pyo3::create_exception!(
    heliotrope,
    ConfigError,
    PyValueError,
    "A configuration (spacecraft, scenario) has problems; `problems` lists (path, message) pairs, and the message lists them all."
);

pyo3::create_exception!(
    heliotrope,
    DivergenceError,
    PyRuntimeError,
    "A run stopped because its state became non-finite or diverged; the message names the time, the state and the likely cause."
);

/// A [`config::ConfigError`] as a Python `heliotrope.ConfigError` carrying `problems`.
pub fn config_error(py: Python<'_>, e: &config::ConfigError) -> PyErr {
    let err = ConfigError::new_err(e.to_string());
    let pairs: Vec<(String, String)> = e.problems.iter().map(|p| (p.path.clone(), p.message.clone())).collect();
    if let Ok(list) = PyList::new(py, pairs) {
        // Setting an attribute on a fresh exception object cannot fail in practice.
        let _ = err.value(py).setattr("problems", list);
    }
    err
}

/// Bad argument values (shapes, non-finite numbers) as `ValueError`.
pub fn value_error(msg: impl Into<String>) -> PyErr {
    PyValueError::new_err(msg.into())
}

/// Runs `f`, turning a Rust panic into a Python `RuntimeError`.
pub fn guard<T>(f: impl FnOnce() -> PyResult<T>) -> PyResult<T> {
    match catch_unwind(AssertUnwindSafe(f)) {
        Ok(r) => r,
        Err(payload) => {
            let msg = payload
                .downcast_ref::<String>()
                .map(String::as_str)
                .or_else(|| payload.downcast_ref::<&str>().copied())
                .unwrap_or("unknown panic");
            Err(PyRuntimeError::new_err(format!("internal error in heliotrope (please report): {msg}")))
        }
    }
}

/// Ctrl-C for native loops: [`Interrupts::go_on`] polls Python's signal
/// handlers every [`Interrupts::EVERY`] calls and keeps a raised
/// `KeyboardInterrupt` for [`Interrupts::finish`], which returns it in
/// place of the loop's own result.
#[derive(Default)]
pub struct Interrupts {
    calls: u64,
    raised: Option<PyErr>,
}

impl Interrupts {
    /// Calls between two polls (a poll costs well under a microsecond).
    pub const EVERY: u64 = 256;

    /// False once Ctrl-C was pressed: the loop should stop.
    pub fn go_on(&mut self, py: Python<'_>) -> bool {
        self.calls += 1;
        if self.raised.is_none() && self.calls % Self::EVERY == 0 {
            self.raised = py.check_signals().err();
        }
        self.raised.is_none()
    }

    /// The loop's result, unless it was interrupted.
    pub fn finish<T, E>(self, result: Result<T, E>, map: impl FnOnce(E) -> PyErr) -> PyResult<T> {
        match self.raised {
            Some(e) => Err(e),
            None => result.map_err(map),
        }
    }
}
