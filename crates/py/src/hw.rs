//! `heliotrope._native.hw`: sensor models driven from Python for unit use
//! and checks. Specs are the same tables as the scenario's `[hw.*]` entries,
//! given as dicts; `heliotrope.hw` wraps these with numpy conveniences.

use heliotrope_hw::{Gyro, GyroSpec, StarTracker, StarTrackerSpec, StarTrackerStatus, StarTrackerTruth};
use heliotrope_model::config::{self, Fields, Problems};
use nalgebra::{Vector3, Vector4};
use numpy::{PyArray1, PyArray2, PyArrayMethods, PyReadonlyArray1, PyReadonlyArray2};
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::convert::{to_toml, vec3};
use crate::errors::{config_error, guard, value_error};

/// Reads a spec dict (or None for the defaults) with `read`, naming problems under `path`.
fn read_spec<S>(py: Python<'_>, spec: Option<&Bound<'_, PyAny>>, path: &str, read: impl Fn(&mut Fields<'_>, &mut Problems) -> S) -> PyResult<S> {
    let mut conv = Vec::new();
    let value = match spec {
        Some(s) if !s.is_none() => to_toml(s, path, &mut conv),
        _ => Some(toml::Value::Table(toml::Table::new())),
    };
    let to_err = |problems: Vec<(String, String)>| config_error(py, &config::ConfigError { problems: problems.into_iter().map(|(path, message)| config::Problem { path, message }).collect() });
    if !conv.is_empty() {
        return Err(to_err(conv));
    }
    let value = value.ok_or_else(|| to_err(vec![(path.to_string(), "could not read the spec".into())]))?;
    let mut errs = Problems::default();
    let out = Fields::new(&value, path, &mut errs).map(|mut t| {
        let s = read(&mut t, &mut errs);
        t.finish(&mut errs);
        s
    });
    errs.into_result(|| out.expect("no problems")).map_err(|e| config_error(py, &e))
}

/// Samples a gyro at its rate for `duration_s` under a constant true body
/// rate; returns an (N, 3) array [rad/s], N = round(duration_s * rate_hz).
#[pyfunction]
#[pyo3(signature = (spec, omega_b_true, duration_s, seed, *, name="gyro"))]
fn simulate_gyro<'py>(py: Python<'py>, spec: Option<&Bound<'py, PyAny>>, omega_b_true: &Bound<'py, PyAny>, duration_s: f64, seed: u64, name: &str) -> PyResult<Bound<'py, PyArray2<f64>>> {
    guard(|| {
        let spec = read_spec(py, spec, "gyro", GyroSpec::read)?;
        let w = vec3(omega_b_true, "omega_b_true")?;
        if !(duration_s.is_finite() && duration_s >= 0.0) {
            return Err(value_error(format!("duration_s: must be finite and >= 0, found {duration_s}")));
        }
        let n = (duration_s * spec.rate_hz).round() as usize;
        if n > 500_000_000 {
            return Err(value_error(format!("duration_s * rate_hz = {n} samples is too many")));
        }
        let out = py.detach(|| {
            let mut g = Gyro::new(spec, name, seed);
            let p = g.period_ns();
            let mut out = Vec::with_capacity(3 * n);
            for k in 0..n {
                out.extend_from_slice(g.sample(k as i64 * p, &w).omega_b.as_slice());
            }
            out
        });
        PyArray1::from_vec(py, out).reshape([n, 3])
    })
}

fn rows<const K: usize>(a: &PyReadonlyArray2<'_, f64>, name: &str, n: Option<usize>) -> PyResult<Vec<[f64; K]>> {
    let v = a.as_array();
    if v.ncols() != K || n.is_some_and(|n| v.nrows() != n) {
        return Err(value_error(format!("{name}: expected shape ({}, {K}), found {:?}", n.map_or("N".to_string(), |n| n.to_string()), v.shape())));
    }
    let out: Vec<[f64; K]> = v.rows().into_iter().map(|r| std::array::from_fn(|i| r[i])).collect();
    if let Some(i) = out.iter().position(|r| r.iter().any(|x| !x.is_finite())) {
        return Err(value_error(format!("{name}[{i}]: must be finite")));
    }
    Ok(out)
}

/// Samples a star tracker at each row of the truth arrays (one sample per
/// row, at the tracker's rate). Returns a dict of `q_bi` (N, 4), `valid`
/// (N,) and `status` (N,) codes: 0 valid, 1 Sun, 2 Earth, 3 Moon keep-out, 4 rate.
#[pyfunction]
#[pyo3(signature = (spec, q_bi, sun_b, nadir_b, earth_angular_radius_rad, seed, *, omega_b=None, moon_b=None, name="star_tracker"))]
#[allow(clippy::too_many_arguments)]
fn sample_star_tracker<'py>(
    py: Python<'py>,
    spec: Option<&Bound<'py, PyAny>>,
    q_bi: PyReadonlyArray2<'py, f64>,
    sun_b: PyReadonlyArray2<'py, f64>,
    nadir_b: PyReadonlyArray2<'py, f64>,
    earth_angular_radius_rad: PyReadonlyArray1<'py, f64>,
    seed: u64,
    omega_b: Option<PyReadonlyArray2<'py, f64>>,
    moon_b: Option<PyReadonlyArray2<'py, f64>>,
    name: &str,
) -> PyResult<Bound<'py, PyDict>> {
    guard(|| {
        let spec = read_spec(py, spec, "star_tracker", StarTrackerSpec::read)?;
        let q = rows::<4>(&q_bi, "q_bi", None)?;
        let n = q.len();
        let sun = rows::<3>(&sun_b, "sun_b", Some(n))?;
        let nadir = rows::<3>(&nadir_b, "nadir_b", Some(n))?;
        let rad = earth_angular_radius_rad.as_array().to_vec();
        if rad.len() != n {
            return Err(value_error(format!("earth_angular_radius_rad: expected {n} values, found {}", rad.len())));
        }
        let omega = match &omega_b {
            Some(a) => rows::<3>(a, "omega_b", Some(n))?,
            None => vec![[0.0; 3]; n],
        };
        let moon = match &moon_b {
            Some(a) => Some(rows::<3>(a, "moon_b", Some(n))?),
            None => None,
        };
        let mut st = StarTracker::new(spec, name, seed);
        let p = st.period_ns();
        let (mut qo, mut valid, mut status) = (Vec::with_capacity(4 * n), Vec::with_capacity(n), Vec::with_capacity(n));
        for k in 0..n {
            let qk = Vector4::from(q[k]);
            let norm = qk.norm();
            if norm < 1e-12 {
                return Err(value_error(format!("q_bi[{k}]: quaternion must be non-zero")));
            }
            let truth = StarTrackerTruth {
                q_bi: qk / norm,
                omega_b: Vector3::from(omega[k]),
                sun_b: Vector3::from(sun[k]),
                nadir_b: Vector3::from(nadir[k]),
                earth_angular_radius_rad: rad[k],
                moon_b: moon.as_ref().map(|m| Vector3::from(m[k])),
            };
            let m = st.sample(k as i64 * p, &truth);
            qo.extend_from_slice(m.q_bi.as_slice());
            valid.push(m.valid);
            status.push(match m.status {
                StarTrackerStatus::Valid => 0i64,
                StarTrackerStatus::SunKeepout => 1,
                StarTrackerStatus::EarthKeepout => 2,
                StarTrackerStatus::MoonKeepout => 3,
                StarTrackerStatus::RateTooHigh => 4,
            });
        }
        let d = PyDict::new(py);
        d.set_item("q_bi", PyArray1::from_vec(py, qo).reshape([n, 4])?)?;
        d.set_item("valid", PyArray1::from_vec(py, valid))?;
        d.set_item("status", PyArray1::from_vec(py, status))?;
        let c = st.c_bs();
        d.set_item("c_bs", PyArray1::from_vec(py, (0..9).map(|i| c[(i / 3, i % 3)]).collect()).reshape([3, 3])?)?;
        Ok(d)
    })
}

/// The gyro's Gauss-Markov flicker processes for a spec: (time constants [s], variance [(rad/s)^2]).
#[pyfunction]
#[pyo3(signature = (spec=None))]
fn gyro_flicker_poles<'py>(py: Python<'py>, spec: Option<&Bound<'py, PyAny>>) -> PyResult<(Bound<'py, PyArray1<f64>>, f64)> {
    guard(|| {
        let spec = read_spec(py, spec, "gyro", GyroSpec::read)?;
        let (taus, var) = spec.flicker_poles();
        Ok((PyArray1::from_vec(py, taus), var))
    })
}

pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(simulate_gyro, m)?)?;
    m.add_function(wrap_pyfunction!(sample_star_tracker, m)?)?;
    m.add_function(wrap_pyfunction!(gyro_flicker_poles, m)?)?;
    Ok(())
}
