//! `heliotrope._native.mission`: one mission run of a scenario.

use heliotrope_sim::mission::{run_streamed, MissionError, MissionOutput, TelemetryStream};
use heliotrope_sim::telemetry::Telemetry;
use heliotrope_sim::scenario::{ArraysCase, Scenario, SAMPLE_MISSION_TOML};
use numpy::ToPyArray;
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::convert::to_toml;
use crate::errors::{config_error, guard, value_error, DivergenceError};
use heliotrope_model::config::{ConfigError, Problem};

/// The embedded sample-mission scenario, as TOML text.
#[pyfunction]
fn sample_mission_toml() -> &'static str {
    SAMPLE_MISSION_TOML
}

fn problems_error(py: Python<'_>, problems: Vec<(String, String)>) -> PyErr {
    config_error(py, &ConfigError { problems: problems.into_iter().map(|(path, message)| Problem { path, message }).collect() })
}

/// Validates a scenario dict; raises `ConfigError` naming every problem.
fn scenario_from(py: Python<'_>, scenario: &Bound<'_, PyAny>) -> PyResult<Scenario> {
    let mut problems = Vec::new();
    let value = to_toml(scenario, "", &mut problems);
    if !problems.is_empty() {
        return Err(problems_error(py, problems));
    }
    let value = value.ok_or_else(|| problems_error(py, vec![(String::new(), "expected a dict".into())]))?;
    Scenario::from_value(value).map_err(|e| config_error(py, &e))
}

/// Checks a scenario dict without running it.
#[pyfunction]
fn validate(py: Python<'_>, scenario: &Bound<'_, PyAny>) -> PyResult<()> {
    guard(|| scenario_from(py, scenario).map(|_| ()))
}

/// Runs one case. `case` overrides `mission.arrays` ("fixed" | "sun_track"),
/// `seed` overrides `mission.seed`, `hours` the duration. `progress(fraction)`
/// is called about every simulated minute (at most every 0.05 s and at least
/// every 0.2 s of wall time); Ctrl-C stops the run and returns what was recorded, with
/// `interrupted = True`; an exception raised by `progress` stops the run and
/// propagates. A diverged run raises `DivergenceError` carrying `t_s`,
/// `state`, `value`, `cause` and `output` (this function's dict of the run
/// up to the divergence). With `telemetry_sink`, the telemetry is handed to
/// `telemetry_sink(chunk)` as it is recorded, `chunk_rows` samples at a time
/// (`chunk` a dict of numpy arrays by channel, the last one shorter), and
/// the returned telemetry has no samples; an exception it raises stops the
/// run and propagates.
#[pyfunction]
#[pyo3(signature = (scenario, *, hours=None, case=None, seed=None, progress=None, telemetry_sink=None, chunk_rows=3600))]
#[allow(clippy::too_many_arguments)]
fn run_case<'py>(py: Python<'py>, scenario: &Bound<'py, PyAny>, hours: Option<f64>, case: Option<&str>, seed: Option<u64>, progress: Option<Bound<'py, PyAny>>, telemetry_sink: Option<Bound<'py, PyAny>>, chunk_rows: usize) -> PyResult<Bound<'py, PyDict>> {
    guard(|| {
        let mut s = scenario_from(py, scenario)?;
        match case {
            None => {}
            Some("sun_track") => s.arrays = ArraysCase::SunTrack,
            Some("fixed") => {
                let angle = s.initial.theta_rad.as_ref().and_then(|t| t.first().copied()).unwrap_or(match s.arrays {
                    ArraysCase::Fixed { angle_rad } => angle_rad,
                    ArraysCase::SunTrack => fixed_angle(&s),
                });
                s.arrays = ArraysCase::Fixed { angle_rad: angle };
            }
            Some(other) => return Err(problems_error(py, vec![("case".into(), format!("expected \"fixed\" or \"sun_track\", found {other:?}"))])),
        }
        if let Some(seed) = seed {
            s.seed = seed;
        }
        let duration = hours.map(|h| h * 3600.0);
        if chunk_rows == 0 {
            return Err(problems_error(py, vec![("chunk_rows".into(), "must be at least 1".into())]));
        }
        let progress = progress.map(Bound::unbind);
        let telemetry_sink = telemetry_sink.map(Bound::unbind);
        let mut callback_error: Option<PyErr> = None;
        let mut sink_error: Option<PyErr> = None;
        let out = py.detach(|| {
            let mut cb = |f: f64| -> bool {
                Python::attach(|py| {
                    if py.check_signals().is_err() {
                        return false;
                    }
                    match progress.as_ref().map(|p| p.call1(py, (f,))) {
                        Some(Err(e)) => {
                            callback_error = Some(e);
                            false
                        }
                        _ => true,
                    }
                })
            };
            let mut sink = |t: &Telemetry| -> bool {
                Python::attach(|py| {
                    match telemetry_dict(py, t).and_then(|chunk| telemetry_sink.as_ref().map_or(Ok(()), |f| f.call1(py, (chunk,)).map(drop))) {
                        Ok(()) => true,
                        // Ctrl-C while the sink ran: an interruption like any other (what was written stays).
                        Err(e) if e.is_instance_of::<pyo3::exceptions::PyKeyboardInterrupt>(py) => false,
                        Err(e) => {
                            sink_error = Some(e);
                            false
                        }
                    }
                })
            };
            let stream = telemetry_sink.is_some().then_some(TelemetryStream { chunk_rows, sink: &mut sink });
            run_streamed(&s, duration, &mut cb, stream)
        });
        if let Some(e) = callback_error.or(sink_error) {
            return Err(e);
        }
        match out {
            Ok(out) => output_dict(py, &out),
            Err(MissionError::Config(c)) => Err(config_error(py, &c)),
            Err(MissionError::Diverged(d)) => {
                let err = DivergenceError::new_err(d.divergence.to_string());
                let v = err.value(py);
                v.setattr("t_s", d.divergence.t_s)?;
                v.setattr("state", &d.divergence.state)?;
                v.setattr("value", d.divergence.value)?;
                v.setattr("cause", &d.divergence.cause)?;
                v.setattr("output", output_dict(py, &d.output)?)?;
                Err(err)
            }
            Err(other) => Err(value_error(format!("the run failed: {other}"))),
        }
    })
}

/// A run's output as the dict `run_case` returns.
fn output_dict<'py>(py: Python<'py>, out: &MissionOutput) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("case", out.case)?;
    d.set_item("interrupted", out.interrupted)?;
    let summary = PyDict::new(py);
    for (k, v) in &out.summary {
        summary.set_item(*k, *v)?;
    }
    d.set_item("summary", summary)?;
    d.set_item("telemetry", telemetry_dict(py, &out.telemetry)?)?;
    let targets = PyDict::new(py);
    targets.set_item("target_id", (0..out.targets.len() as i64).collect::<Vec<_>>().to_pyarray(py))?;
    targets.set_item("lat_deg", out.targets.iter().map(|g| g.lat_rad.to_degrees()).collect::<Vec<_>>().to_pyarray(py))?;
    targets.set_item("lon_deg", out.targets.iter().map(|g| g.lon_rad.to_degrees()).collect::<Vec<_>>().to_pyarray(py))?;
    targets.set_item("alt_km", out.targets.iter().map(|g| g.alt_m / 1e3).collect::<Vec<_>>().to_pyarray(py))?;
    d.set_item("targets", targets)?;
    let passes = PyDict::new(py);
    passes.set_item("target_id", out.passes.iter().map(|p| p.target as i64).collect::<Vec<_>>().to_pyarray(py))?;
    passes.set_item("start_s", out.passes.iter().map(|p| p.start_s).collect::<Vec<_>>().to_pyarray(py))?;
    passes.set_item("end_s", out.passes.iter().map(|p| p.end_s).collect::<Vec<_>>().to_pyarray(py))?;
    d.set_item("passes", passes)?;
    let faults = pyo3::types::PyList::empty(py);
    for f in &out.faults {
        let r = PyDict::new(py);
        r.set_item("kind", &f.kind)?;
        r.set_item("target", &f.target)?;
        r.set_item("injected_s", f.injected_s)?;
        r.set_item("detected_s", f.detected_s)?;
        r.set_item("response", &f.response)?;
        faults.append(r)?;
    }
    d.set_item("faults", faults)?;
    Ok(d)
}

/// Telemetry columns as a dict of numpy arrays by channel.
fn telemetry_dict<'py>(py: Python<'py>, t: &Telemetry) -> PyResult<Bound<'py, PyDict>> {
    let telem = PyDict::new(py);
    for (name, col) in t.names.iter().zip(&t.columns) {
        telem.set_item(name, col.to_pyarray(py))?;
    }
    Ok(telem)
}

/// The fixed case's joint angle when the scenario flies Sun tracking: its
/// `mission.fixed_angle_deg` (kept in the document).
fn fixed_angle(s: &Scenario) -> f64 {
    s.document.get("mission").and_then(|m| m.get("fixed_angle_deg")).and_then(heliotrope_model::config::as_f64).unwrap_or(0.0).to_radians()
}

pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(sample_mission_toml, m)?)?;
    m.add_function(wrap_pyfunction!(validate, m)?)?;
    m.add_function(wrap_pyfunction!(run_case, m)?)?;
    Ok(())
}
