//! `heliotrope._native.dynamics`: forward dynamics, mass matrix, bias forces,
//! joint wrenches, momentum and propagation. Results are dicts of numpy
//! arrays; `heliotrope.dynamics` wraps them in small dataclasses.

use heliotrope_dynamics::{momentum, propagate_until, Loads, Method, Multibody, PropagateOptions, State};
use numpy::{PyArray1, PyArray2, ToPyArray};
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::convert::{floats, opt, quat, vec3};
use crate::errors::{guard, value_error, Interrupts};
use crate::spacecraft::PySpacecraft;

type Arg<'a, 'py> = Option<&'a Bound<'py, PyAny>>;

/// Reads a state from its parts; absent optional parts are zero.
#[allow(clippy::too_many_arguments)]
fn read_state(sc: &PySpacecraft, q_bi: &Bound<'_, PyAny>, omega_b: &Bound<'_, PyAny>, r_i: Arg, v_i: Arg, theta: Arg, theta_dot: Arg, wheel_speed: Arg) -> PyResult<State> {
    let (n, w) = (sc.inner.n_joints(), sc.inner.n_wheels());
    Ok(State {
        q_bi: quat(q_bi, "q_bi")?,
        omega_b: vec3(omega_b, "omega_b")?,
        r_i: opt(r_i, Default::default(), |o| vec3(o, "r_i"))?,
        v_i: opt(v_i, Default::default(), |o| vec3(o, "v_i"))?,
        theta: opt(theta, vec![0.0; n], |o| floats(o, "theta", Some(n)))?,
        theta_dot: opt(theta_dot, vec![0.0; n], |o| floats(o, "theta_dot", Some(n)))?,
        wheel_speed: opt(wheel_speed, vec![0.0; w], |o| floats(o, "wheel_speed", Some(w)))?,
    })
}

fn read_loads(sc: &PySpacecraft, torque_b: Arg, force_b: Arg, joint_torque: Arg, wheel_torque: Arg) -> PyResult<Loads> {
    let mut l = Loads::zero(&sc.inner);
    l.torque_b = opt(torque_b, l.torque_b, |o| vec3(o, "torque_b"))?;
    l.force_b = opt(force_b, l.force_b, |o| vec3(o, "force_b"))?;
    l.joint_torque = opt(joint_torque, l.joint_torque.clone(), |o| floats(o, "joint_torque", Some(sc.inner.n_joints())))?;
    l.wheel_torque = opt(wheel_torque, l.wheel_torque.clone(), |o| floats(o, "wheel_torque", Some(sc.inner.n_wheels())))?;
    Ok(l)
}

fn state_dict<'py>(py: Python<'py>, s: &State) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("q_bi", s.q_bi.as_slice().to_pyarray(py))?;
    d.set_item("omega_b", s.omega_b.as_slice().to_pyarray(py))?;
    d.set_item("r_i", s.r_i.as_slice().to_pyarray(py))?;
    d.set_item("v_i", s.v_i.as_slice().to_pyarray(py))?;
    d.set_item("theta", s.theta.to_pyarray(py))?;
    d.set_item("theta_dot", s.theta_dot.to_pyarray(py))?;
    d.set_item("wheel_speed", s.wheel_speed.to_pyarray(py))?;
    Ok(d)
}

#[pyfunction]
#[pyo3(signature = (sc, q_bi, omega_b, v_i, theta, theta_dot, *, torque_b=None, force_b=None, joint_torque=None, wheel_speed=None, wheel_torque=None))]
#[allow(clippy::too_many_arguments)]
fn forward_dynamics<'py>(
    py: Python<'py>,
    sc: &PySpacecraft,
    q_bi: &Bound<'py, PyAny>,
    omega_b: &Bound<'py, PyAny>,
    v_i: &Bound<'py, PyAny>,
    theta: &Bound<'py, PyAny>,
    theta_dot: &Bound<'py, PyAny>,
    torque_b: Arg<'_, 'py>,
    force_b: Arg<'_, 'py>,
    joint_torque: Arg<'_, 'py>,
    wheel_speed: Arg<'_, 'py>,
    wheel_torque: Arg<'_, 'py>,
) -> PyResult<Bound<'py, PyDict>> {
    guard(|| {
        let state = read_state(sc, q_bi, omega_b, None, Some(v_i), Some(theta), Some(theta_dot), wheel_speed)?;
        let loads = read_loads(sc, torque_b, force_b, joint_torque, wheel_torque)?;
        let mut mb = Multibody::new((*sc.inner).clone());
        let acc = mb.forward_dynamics(&state, &loads).map_err(|e| value_error(e.to_string()))?;
        let wrenches = mb.joint_wrenches(&state, &loads, &acc);
        let d = PyDict::new(py);
        d.set_item("omega_dot_b", acc.omega_dot_b.as_slice().to_pyarray(py))?;
        d.set_item("a_i", acc.a_i.as_slice().to_pyarray(py))?;
        d.set_item("theta_ddot", acc.theta_ddot.to_pyarray(py))?;
        d.set_item("wheel_accel", acc.wheel_accel.to_pyarray(py))?;
        let rows = |f: &dyn Fn(&heliotrope_dynamics::JointWrench) -> [f64; 3]| -> Vec<Vec<f64>> { wrenches.iter().map(|w| f(w).to_vec()).collect() };
        let n = wrenches.len();
        let arr = |v: Vec<Vec<f64>>| if n == 0 { Ok(PyArray2::zeros(py, [0, 3], false)) } else { PyArray2::from_vec2(py, &v).map_err(|e| value_error(e.to_string())) };
        d.set_item("joint_force_b", arr(rows(&|w| [w.force_b.x, w.force_b.y, w.force_b.z]))?)?;
        d.set_item("joint_moment_b", arr(rows(&|w| [w.moment_b.x, w.moment_b.y, w.moment_b.z]))?)?;
        Ok(d)
    })
}

#[pyfunction]
fn mass_matrix<'py>(py: Python<'py>, sc: &PySpacecraft, q_bi: &Bound<'py, PyAny>, theta: &Bound<'py, PyAny>) -> PyResult<Bound<'py, PyArray2<f64>>> {
    guard(|| {
        let q = quat(q_bi, "q_bi")?;
        let theta = floats(theta, "theta", Some(sc.inner.n_joints()))?;
        let h = Multibody::new((*sc.inner).clone()).mass_matrix(&q, &theta);
        let rows: Vec<Vec<f64>> = (0..h.nrows()).map(|i| h.row(i).iter().copied().collect()).collect();
        PyArray2::from_vec2(py, &rows).map_err(|e| value_error(e.to_string()))
    })
}

#[pyfunction]
#[pyo3(signature = (sc, q_bi, omega_b, v_i, theta, theta_dot, wheel_speed=None))]
#[allow(clippy::too_many_arguments)]
fn bias_forces<'py>(py: Python<'py>, sc: &PySpacecraft, q_bi: &Bound<'py, PyAny>, omega_b: &Bound<'py, PyAny>, v_i: &Bound<'py, PyAny>, theta: &Bound<'py, PyAny>, theta_dot: &Bound<'py, PyAny>, wheel_speed: Arg<'_, 'py>) -> PyResult<Bound<'py, PyArray1<f64>>> {
    guard(|| {
        let state = read_state(sc, q_bi, omega_b, None, Some(v_i), Some(theta), Some(theta_dot), wheel_speed)?;
        Ok(Multibody::new((*sc.inner).clone()).bias_forces(&state).as_slice().to_pyarray(py))
    })
}

#[pyfunction]
#[pyo3(name = "momentum", signature = (sc, q_bi, omega_b, v_i, theta, theta_dot, wheel_speed=None))]
#[allow(clippy::too_many_arguments)]
fn momentum_py<'py>(py: Python<'py>, sc: &PySpacecraft, q_bi: &Bound<'py, PyAny>, omega_b: &Bound<'py, PyAny>, v_i: &Bound<'py, PyAny>, theta: &Bound<'py, PyAny>, theta_dot: &Bound<'py, PyAny>, wheel_speed: Arg<'_, 'py>) -> PyResult<Bound<'py, PyDict>> {
    guard(|| {
        let state = read_state(sc, q_bi, omega_b, None, Some(v_i), Some(theta), Some(theta_dot), wheel_speed)?;
        let m = momentum(&mut Multibody::new((*sc.inner).clone()), &state);
        let d = PyDict::new(py);
        d.set_item("h_sys_i", m.h_sys_i.as_slice().to_pyarray(py))?;
        d.set_item("p_sys_i", m.p_sys_i.as_slice().to_pyarray(py))?;
        d.set_item("kinetic_energy", m.kinetic_energy)?;
        Ok(d)
    })
}

/// Propagates a state under constant loads. `method` is "rk4" (needs `dt_s`)
/// or "dop853" (`rtol`, `atol`). Returns (final state dict, samples dict or None).
#[pyfunction]
#[pyo3(signature = (sc, state, duration_s, *, method="rk4", dt_s=None, rtol=None, atol=None, samples=None, torque_b=None, force_b=None, joint_torque=None, wheel_torque=None))]
#[allow(clippy::too_many_arguments)]
fn propagate_py<'py>(
    py: Python<'py>,
    sc: &PySpacecraft,
    state: &Bound<'py, PyDict>,
    duration_s: f64,
    method: &str,
    dt_s: Option<f64>,
    rtol: Option<f64>,
    atol: Option<f64>,
    samples: Option<usize>,
    torque_b: Arg<'_, 'py>,
    force_b: Arg<'_, 'py>,
    joint_torque: Arg<'_, 'py>,
    wheel_torque: Arg<'_, 'py>,
) -> PyResult<(Bound<'py, PyDict>, Option<Bound<'py, PyDict>>)> {
    guard(|| {
        let get = |k: &str| -> PyResult<Option<Bound<'py, PyAny>>> { state.get_item(k) };
        let q = get("q_bi")?.ok_or_else(|| value_error("state.q_bi: missing"))?;
        let w = get("omega_b")?.ok_or_else(|| value_error("state.omega_b: missing"))?;
        let (r, v, th, thd, ws) = (get("r_i")?, get("v_i")?, get("theta")?, get("theta_dot")?, get("wheel_speed")?);
        let s0 = read_state(sc, &q, &w, r.as_ref(), v.as_ref(), th.as_ref(), thd.as_ref(), ws.as_ref())?;
        let loads = read_loads(sc, torque_b, force_b, joint_torque, wheel_torque)?;
        let method = match method {
            "rk4" => Method::Rk4 { dt_s: dt_s.ok_or_else(|| value_error("dt_s: required for method=\"rk4\""))? },
            "dop853" => Method::Dop853 { rtol: rtol.unwrap_or(1e-10), atol: atol.unwrap_or(1e-12) },
            other => return Err(value_error(format!("method: expected \"rk4\" or \"dop853\", found {other:?}"))),
        };
        let mut mb = Multibody::new((*sc.inner).clone());
        let opts = PropagateOptions { method, samples: samples.unwrap_or(0) };
        // Ctrl-C stops the integration (KeyboardInterrupt).
        let mut intr = Interrupts::default();
        let result = py.detach(|| propagate_until(&mut mb, &s0, &loads, duration_s, opts, &mut |_| Python::attach(|py| intr.go_on(py))));
        let (fin, traj) = intr.finish(result, |e| value_error(e.to_string()))?;
        let traj = if samples.is_some() {
            let d = PyDict::new(py);
            let t: Vec<f64> = traj.iter().map(|(t, _)| *t).collect();
            d.set_item("t_s", t.to_pyarray(py))?;
            let stack = |f: &dyn Fn(&State) -> Vec<f64>| -> PyResult<Bound<'py, PyArray2<f64>>> {
                let rows: Vec<Vec<f64>> = traj.iter().map(|(_, s)| f(s)).collect();
                let width = rows.first().map_or(0, Vec::len);
                if width == 0 {
                    Ok(PyArray2::zeros(py, [rows.len(), 0], false))
                } else {
                    PyArray2::from_vec2(py, &rows).map_err(|e| value_error(e.to_string()))
                }
            };
            d.set_item("q_bi", stack(&|s| s.q_bi.as_slice().to_vec())?)?;
            d.set_item("omega_b", stack(&|s| s.omega_b.as_slice().to_vec())?)?;
            d.set_item("r_i", stack(&|s| s.r_i.as_slice().to_vec())?)?;
            d.set_item("v_i", stack(&|s| s.v_i.as_slice().to_vec())?)?;
            d.set_item("theta", stack(&|s| s.theta.clone())?)?;
            d.set_item("theta_dot", stack(&|s| s.theta_dot.clone())?)?;
            d.set_item("wheel_speed", stack(&|s| s.wheel_speed.clone())?)?;
            Some(d)
        } else {
            None
        };
        Ok((state_dict(py, &fin)?, traj))
    })
}

pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(forward_dynamics, m)?)?;
    m.add_function(wrap_pyfunction!(mass_matrix, m)?)?;
    m.add_function(wrap_pyfunction!(bias_forces, m)?)?;
    m.add_function(wrap_pyfunction!(momentum_py, m)?)?;
    let f = wrap_pyfunction!(propagate_py, m)?;
    m.add("propagate", f)?;
    Ok(())
}
