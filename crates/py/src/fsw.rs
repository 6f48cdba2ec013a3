//! `heliotrope._native.fsw`: the flight algorithms for unit use from Python:
//! align-constrain, corrected Eq. 24 (and the printed one, for comparison),
//! validation of an `[fsw]` table, and the whole flight software with the
//! analytic onboard models.

use std::sync::Mutex;

use heliotrope_env::geodetic::WGS84_B_M;
use heliotrope_fsw::flight::{GyroSample, MagnetometerSample, StarTrackerSample};
use heliotrope_fsw::models::AnalyticEphemeris;
use heliotrope_fsw::nav::GpsFix;
use heliotrope_fsw::{align, articulation, Fsw, FswConfig, Measurements};
use heliotrope_model::config;
use numpy::ToPyArray;
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::convert::{floats, quat, to_toml, vec3};
use crate::errors::{config_error, guard, value_error};
use crate::spacecraft::PySpacecraft;

type Arg<'a, 'py> = Option<&'a Bound<'py, PyAny>>;

fn some<'a, 'py>(o: Arg<'a, 'py>) -> Arg<'a, 'py> {
    o.filter(|o| !o.is_none())
}

/// q_bi putting `primary_b` exactly on `primary_target_i` and `secondary_b` as close as possible to `secondary_target_i`.
#[pyfunction]
fn align_constrain<'py>(py: Python<'py>, primary_b: &Bound<'py, PyAny>, primary_target_i: &Bound<'py, PyAny>, secondary_b: &Bound<'py, PyAny>, secondary_target_i: &Bound<'py, PyAny>) -> PyResult<Bound<'py, numpy::PyArray1<f64>>> {
    guard(|| {
        let q = align::align_constrain(&vec3(primary_b, "primary_b")?, &vec3(primary_target_i, "primary_target_i")?, &vec3(secondary_b, "secondary_b")?, &vec3(secondary_target_i, "secondary_target_i")?)
            .map_err(|e| value_error(e.to_string()))?;
        Ok(q.as_slice().to_pyarray(py))
    })
}

/// `sun_b`, a direction: three finite values, not all zero (a zero vector points nowhere).
fn sun_direction(sun_b: &Bound<'_, PyAny>) -> PyResult<nalgebra::Vector3<f64>> {
    let v = vec3(sun_b, "sun_b")?;
    if v.norm() == 0.0 {
        return Err(value_error("sun_b: must be a non-zero vector (the Sun's direction)"));
    }
    Ok(v)
}

/// Corrected Eq. 24 (ERRATA E4) for an X-axis joint with power face +Z at theta = 0, within pi of `theta_est_rad`.
#[pyfunction]
fn sun_tracking_angle(sun_b: &Bound<'_, PyAny>, theta_est_rad: f64) -> PyResult<f64> {
    guard(|| {
        if !theta_est_rad.is_finite() {
            return Err(value_error(format!("theta_est_rad: must be finite, found {theta_est_rad}")));
        }
        Ok(articulation::sun_tracking_angle(&sun_direction(sun_b)?, theta_est_rad))
    })
}

/// Eq. 24 as printed in the paper (wrong in half of all geometries; for comparison only).
#[pyfunction]
fn sun_tracking_angle_printed_eq24(sun_b: &Bound<'_, PyAny>, theta_est_rad: f64) -> PyResult<f64> {
    guard(|| Ok(articulation::sun_tracking_angle_printed_eq24(&sun_direction(sun_b)?, theta_est_rad)))
}

fn read_config(py: Python<'_>, cfg: Arg) -> PyResult<FswConfig> {
    let Some(obj) = cfg.filter(|o| !o.is_none()) else { return Ok(FswConfig::default()) };
    let mut problems = Vec::new();
    let value = to_toml(obj, "fsw", &mut problems);
    let err = |problems: Vec<(String, String)>| config_error(py, &config::ConfigError { problems: problems.into_iter().map(|(path, message)| config::Problem { path, message }).collect() });
    if !problems.is_empty() {
        return Err(err(problems));
    }
    let value = value.ok_or_else(|| err(vec![("fsw".into(), "expected a dict".into())]))?;
    FswConfig::from_value(&value, "fsw").map_err(|e| config_error(py, &e))
}

/// Validates an `[fsw]` table given as a dict; raises `ConfigError` listing every problem.
#[pyfunction]
#[pyo3(signature = (config=None))]
fn check_config(py: Python<'_>, config: Arg) -> PyResult<()> {
    guard(|| read_config(py, config).map(|_| ()))
}

/// The flight software with the analytic onboard models (for unit use).
#[pyclass(name = "FlightSoftware", module = "heliotrope.fsw")]
pub struct PyFsw {
    inner: Mutex<(Fsw, Measurements)>,
}

#[pymethods]
impl PyFsw {
    #[new]
    #[pyo3(signature = (spacecraft, config=None))]
    fn new(py: Python<'_>, spacecraft: &PySpacecraft, config: Arg) -> PyResult<Self> {
        guard(|| {
            let cfg = read_config(py, config)?;
            let fsw = Fsw::new((*spacecraft.inner).clone(), cfg, Box::new(AnalyticEphemeris::default()), None).map_err(|e| value_error(e.to_string()))?;
            let m = Measurements::new(&fsw);
            Ok(PyFsw { inner: Mutex::new((fsw, m)) })
        })
    }

    /// Cycle period [ns].
    #[getter]
    fn cycle_ns(&self) -> i64 {
        self.inner.lock().map(|g| g.0.cycle_ns()).unwrap_or(0)
    }

    /// One cycle at `t_ns` (after the previous cycle's) with whichever measurements are given
    /// (a star-tracker sample's `star_tracker_t_ns` at or before `t_ns`); returns commands and telemetry.
    #[pyo3(signature = (t_ns, *, gyro_omega_b=None, star_tracker_q_bi=None, star_tracker_t_ns=None, fine_sun_b=None, magnetometer_b_b_t=None, gps_r_ecef_m=None, gps_v_ecef_m_s=None, encoder_rad=None, wheel_speed_rad_s=None))]
    #[allow(clippy::too_many_arguments)]
    fn step<'py>(
        &self,
        py: Python<'py>,
        t_ns: i64,
        gyro_omega_b: Arg,
        star_tracker_q_bi: Arg,
        star_tracker_t_ns: Option<i64>,
        fine_sun_b: Arg,
        magnetometer_b_b_t: Arg,
        gps_r_ecef_m: Arg,
        gps_v_ecef_m_s: Arg,
        encoder_rad: Arg,
        wheel_speed_rad_s: Arg,
    ) -> PyResult<Bound<'py, PyDict>> {
        guard(|| {
            let mut g = self.inner.lock().map_err(|_| value_error("flight software poisoned by an earlier error"))?;
            let (fsw, m) = &mut *g;
            // Each cycle follows the last: its filters integrate over the interval between them.
            if let Some(t0) = fsw.last_step_ns().filter(|t0| t_ns <= *t0) {
                return Err(value_error(format!("t_ns: must be after the previous cycle's {t0} ns, found {t_ns} ns")));
            }
            if let Some(ts) = star_tracker_t_ns.filter(|ts| *ts > t_ns) {
                return Err(value_error(format!("star_tracker_t_ns: a sample's time cannot be after t_ns ({t_ns} ns), found {ts} ns")));
            }
            m.clear();
            if let Some(o) = some(gyro_omega_b) {
                m.gyros[0] = Some(GyroSample { t_ns, omega_b_rad_s: vec3(o, "gyro_omega_b")? });
            }
            if let Some(o) = some(star_tracker_q_bi) {
                m.star_trackers[0] = Some(StarTrackerSample { t_ns: star_tracker_t_ns.unwrap_or(t_ns), q_bi: quat(o, "star_tracker_q_bi")? });
            }
            if let Some(o) = some(fine_sun_b) {
                m.fine_sun_b[0] = Some(vec3(o, "fine_sun_b")?);
            }
            if let Some(o) = some(magnetometer_b_b_t) {
                m.magnetometers[0] = Some(MagnetometerSample { t_ns, b_b_t: vec3(o, "magnetometer_b_b_t")? });
            }
            match (some(gps_r_ecef_m), some(gps_v_ecef_m_s)) {
                (Some(r), Some(v)) => {
                    let r_ecef_m = vec3(r, "gps_r_ecef_m")?;
                    if r_ecef_m.norm() < WGS84_B_M {
                        return Err(value_error(format!("gps_r_ecef_m: radius {:.1} km is inside the Earth", r_ecef_m.norm() / 1e3)));
                    }
                    m.gps = Some(GpsFix { t_ns, r_ecef_m, v_ecef_m_s: vec3(v, "gps_v_ecef_m_s")? });
                }
                (None, None) => {}
                _ => return Err(value_error("gps_r_ecef_m and gps_v_ecef_m_s go together")),
            }
            if let Some(o) = some(encoder_rad) {
                let n = m.encoder_rad.len();
                for (e, x) in m.encoder_rad.iter_mut().zip(floats(o, "encoder_rad", Some(n))?) {
                    *e = Some(x);
                }
            }
            if let Some(o) = some(wheel_speed_rad_s) {
                let n = m.wheel_speed_rad_s.len();
                m.wheel_speed_rad_s.copy_from_slice(&floats(o, "wheel_speed_rad_s", Some(n))?);
            }
            let out = fsw.step(t_ns, m);
            let t = &out.telemetry;
            let d = PyDict::new(py);
            d.set_item("wheel_torque_nm", out.wheel_torque_nm.to_pyarray(py))?;
            d.set_item("mtq_dipole_b_am2", out.mtq_dipole_b_am2.as_slice().to_pyarray(py))?;
            d.set_item("array_target_rad", out.array.iter().map(|a| a.target_rad).collect::<Vec<_>>().to_pyarray(py))?;
            d.set_item("array_issued", out.array.iter().map(|a| a.issued).collect::<Vec<_>>())?;
            d.set_item("array_desired_rad", out.array.iter().map(|a| a.desired_rad).collect::<Vec<_>>().to_pyarray(py))?;
            d.set_item("theta_est_rad", out.theta_est_rad.to_pyarray(py))?;
            d.set_item("mode", format!("{:?}", t.mode).to_lowercase())?;
            d.set_item("nav_mode", format!("{:?}", t.nav_mode).to_lowercase())?;
            d.set_item("q_bi_est", t.q_bi_est.as_slice().to_pyarray(py))?;
            d.set_item("omega_b_est_rad_s", t.omega_b_est_rad_s.as_slice().to_pyarray(py))?;
            d.set_item("gyro_bias_b_rad_s", t.gyro_bias_b_rad_s.as_slice().to_pyarray(py))?;
            d.set_item("attitude_3sigma_b_rad", t.attitude_3sigma_b_rad.as_slice().to_pyarray(py))?;
            d.set_item("q_ri_ref", t.reference.q_ri.as_slice().to_pyarray(py))?;
            d.set_item("omega_ref_r_rad_s", t.reference.omega_r_rad_s.as_slice().to_pyarray(py))?;
            d.set_item("omega_dot_ref_r_rad_s2", t.reference.omega_dot_r_rad_s2.as_slice().to_pyarray(py))?;
            d.set_item("pointing_error_est_rad", t.pointing_error_est_rad)?;
            d.set_item("target", t.target)?;
            d.set_item("target_visible", t.target_visible)?;
            d.set_item("payload_operation", t.payload_operation)?;
            d.set_item("slew_count", t.slew_count)?;
            d.set_item("last_slew_duration_s", t.last_slew_duration_s)?;
            d.set_item("last_settle_s", t.last_settle_s)?;
            d.set_item("torque_cmd_b_nm", t.torque_cmd_b_nm.as_slice().to_pyarray(py))?;
            d.set_item("coupling_torque_b_nm", t.coupling_torque_b_nm.as_slice().to_pyarray(py))?;
            d.set_item("sunlit_est", t.sunlit_est)?;
            Ok(d)
        })
    }
}

pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(align_constrain, m)?)?;
    m.add_function(wrap_pyfunction!(sun_tracking_angle, m)?)?;
    m.add_function(wrap_pyfunction!(sun_tracking_angle_printed_eq24, m)?)?;
    m.add_function(wrap_pyfunction!(check_config, m)?)?;
    m.add_class::<PyFsw>()?;
    Ok(())
}
