//! Errors of the environment models.

/// Everything that can go wrong in `heliotrope-env`; each names the offending input.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum EnvError {
    /// An argument out of its domain: `field` names it.
    #[error("{field}: {message}")]
    Input { field: String, message: String },
    /// An epoch string hifitime could not read.
    #[error("epoch: cannot parse {text:?} as an ISO-8601 date ({message})")]
    Epoch { text: String, message: String },
    /// A two-line element set that the SGP4 crate rejected.
    #[error("tle: {0}")]
    Tle(String),
    /// SGP4 or the numerical propagator failed at a requested time.
    #[error("propagation failed: {0}")]
    Propagation(String),
}

impl EnvError {
    pub fn input(field: impl Into<String>, message: impl Into<String>) -> Self {
        EnvError::Input { field: field.into(), message: message.into() }
    }
}

/// Checks that `x` is finite, naming `field` otherwise.
pub(crate) fn finite(field: &str, x: f64) -> Result<f64, EnvError> {
    if x.is_finite() {
        Ok(x)
    } else {
        Err(EnvError::input(field, format!("must be finite, found {x}")))
    }
}

/// Checks that every component of `v` is finite.
pub(crate) fn finite3(field: &str, v: &nalgebra::Vector3<f64>) -> Result<(), EnvError> {
    for (i, x) in v.iter().enumerate() {
        finite(&format!("{field}[{i}]"), *x)?;
    }
    Ok(())
}
