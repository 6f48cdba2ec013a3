//! `heliotrope._native.env` and `heliotrope._native.orbit`: epochs, Sun and
//! Moon, eclipse, IGRF, targets, atmosphere; TLE/SGP4, J2 propagation and
//! Sun-synchronous design. km and degrees at this boundary, SI inside.
//! Functions taking one epoch or point also take sequences of them (vectorised).

use heliotrope_env::eclipse::{eclipse_events, illumination as conical, illumination_cylindrical, EclipseEventKind};
use heliotrope_env::frames::c_itrf_gcrf;
use heliotrope_env::geodetic::Geodetic;
use heliotrope_env::igrf::{b_gcrf_t, Igrf};
use heliotrope_env::orbit::{j2::J2Orbit, sso, tle::Tle};
use heliotrope_env::targets::Target;
use heliotrope_env::time::{add_seconds, parse_epoch, tdb_centuries, tt_centuries, EarthOrientation};
use heliotrope_env::{atmosphere, moon, sun, Epoch, EnvError};
use nalgebra::Vector3;
use numpy::{PyArray1, PyArray2, ToPyArray};
use pyo3::basic::CompareOp;
use pyo3::exceptions::PyRuntimeError;
use pyo3::prelude::*;
use pyo3::types::{PyFloat, PyInt, PyString};

use crate::convert::floats;
use crate::errors::{guard, value_error, Interrupts};

/// An `EnvError` as a Python exception, with Rust field names replaced by the
/// Python argument names in `renames` (`("alt_m", "alt_km")`).
fn env_err(e: EnvError, renames: &[(&str, &str)]) -> PyErr {
    match e {
        EnvError::Propagation(m) => PyRuntimeError::new_err(m),
        EnvError::Input { field, message } => {
            let field = renames.iter().find(|(r, _)| *r == field).map_or(field.clone(), |(_, p)| (*p).to_string());
            value_error(format!("{field}: {message}"))
        }
        other => value_error(other.to_string()),
    }
}

/// A UTC-based instant (hifitime epoch). Construct from an ISO-8601 string
/// (UTC unless a time-scale suffix such as ` TAI` or ` TT` is given).
#[pyclass(name = "Epoch", module = "heliotrope", frozen)]
#[derive(Clone, Copy)]
pub struct PyEpoch {
    pub inner: Epoch,
}

#[pymethods]
impl PyEpoch {
    #[new]
    fn new(iso: &str) -> PyResult<Self> {
        guard(|| Ok(PyEpoch { inner: parse_epoch(iso).map_err(|e| env_err(e, &[]))? }))
    }

    /// ISO-8601 UTC text, e.g. `2025-03-20T00:00:00 UTC`.
    fn isoformat(&self) -> String {
        self.inner.to_string()
    }

    /// TT Julian centuries since J2000.
    fn tt_centuries(&self) -> f64 {
        tt_centuries(self.inner)
    }

    /// TDB Julian centuries since J2000.
    fn tdb_centuries(&self) -> f64 {
        tdb_centuries(self.inner)
    }

    /// Julian date in UTC.
    fn jd_utc(&self) -> f64 {
        self.inner.to_jde_utc_days()
    }

    /// The epoch `seconds` later (SI seconds).
    fn add_seconds(&self, seconds: f64) -> PyResult<Self> {
        if !seconds.is_finite() {
            return Err(value_error(format!("seconds: must be finite, found {seconds}")));
        }
        Ok(PyEpoch { inner: add_seconds(self.inner, seconds) })
    }

    fn __add__(&self, seconds: f64) -> PyResult<Self> {
        self.add_seconds(seconds)
    }

    /// `a - b` in seconds for two epochs, or an earlier epoch for a number of seconds.
    fn __sub__(&self, py: Python<'_>, other: &Bound<'_, PyAny>) -> PyResult<Py<PyAny>> {
        if let Ok(e) = other.cast::<PyEpoch>() {
            return Ok(PyFloat::new(py, (self.inner - e.get().inner).to_seconds()).into_any().unbind());
        }
        let s: f64 = other.extract().map_err(|_| value_error("Epoch - x: x must be an Epoch or seconds"))?;
        Ok(Bound::new(py, self.add_seconds(-s)?)?.into_any().unbind())
    }

    fn __richcmp__(&self, other: &Bound<'_, PyAny>, op: CompareOp) -> bool {
        match other.cast::<PyEpoch>() {
            Ok(o) => op.matches(self.inner.cmp(&o.get().inner)),
            Err(_) => matches!(op, CompareOp::Ne),
        }
    }

    fn __hash__(&self) -> u64 {
        let (c, n) = self.inner.to_tai_parts();
        (c as u64).wrapping_mul(0x9E37_79B9_7F4A_7C15) ^ n
    }

    fn __repr__(&self) -> String {
        format!("Epoch('{}')", self.inner)
    }

    fn __str__(&self) -> String {
        self.inner.to_string()
    }
}

fn one_epoch(obj: &Bound<'_, PyAny>, name: &str) -> PyResult<Epoch> {
    if let Ok(e) = obj.cast::<PyEpoch>() {
        return Ok(e.get().inner);
    }
    if let Ok(s) = obj.cast::<PyString>() {
        return parse_epoch(&s.to_cow()?).map_err(|e| value_error(format!("{name}: {e}")));
    }
    Err(value_error(format!("{name}: expected an ISO-8601 UTC string or heliotrope.Epoch")))
}

/// One epoch, or a sequence of them (then `true`).
fn epochs(obj: &Bound<'_, PyAny>, name: &str) -> PyResult<(Vec<Epoch>, bool)> {
    if obj.is_instance_of::<PyString>() || obj.cast::<PyEpoch>().is_ok() {
        return Ok((vec![one_epoch(obj, name)?], false));
    }
    let plain = if obj.hasattr("tolist")? { obj.call_method0("tolist")? } else { obj.clone() };
    let items = plain.try_iter().map_err(|_| value_error(format!("{name}: expected an ISO-8601 UTC string, heliotrope.Epoch or a sequence of them")))?;
    let v = items.enumerate().map(|(i, it)| one_epoch(&it?, &format!("{name}[{i}]"))).collect::<PyResult<Vec<_>>>()?;
    Ok((v, true))
}

/// One number, or a sequence (then `true`).
fn scalars(obj: &Bound<'_, PyAny>, name: &str) -> PyResult<(Vec<f64>, bool)> {
    if obj.is_instance_of::<PyFloat>() || obj.is_instance_of::<PyInt>() || (obj.hasattr("ndim")? && obj.getattr("ndim")?.extract::<usize>()? == 0) {
        let x: f64 = obj.extract().map_err(|_| value_error(format!("{name}: expected a number")))?;
        if !x.is_finite() {
            return Err(value_error(format!("{name}: must be finite, found {x}")));
        }
        return Ok((vec![x], false));
    }
    Ok((floats(obj, name, None)?, true))
}

/// One 3-vector, or an (N, 3) array of them (then `true`).
fn points(obj: &Bound<'_, PyAny>, name: &str) -> PyResult<(Vec<Vector3<f64>>, bool)> {
    let plain = if obj.hasattr("tolist")? { obj.call_method0("tolist")? } else { obj.clone() };
    if let Ok(rows) = plain.extract::<Vec<Vec<f64>>>() {
        let mut out = Vec::with_capacity(rows.len());
        for (i, r) in rows.iter().enumerate() {
            if r.len() != 3 {
                return Err(value_error(format!("{name}[{i}]: expected 3 values, found {}", r.len())));
            }
            if let Some(j) = r.iter().position(|x| !x.is_finite()) {
                return Err(value_error(format!("{name}[{i}][{j}]: must be finite")));
            }
            out.push(Vector3::new(r[0], r[1], r[2]));
        }
        return Ok((out, true));
    }
    let v = floats(obj, name, Some(3))?;
    Ok((vec![Vector3::new(v[0], v[1], v[2])], false))
}

/// Broadcasts lengths: every list has length 1 or `n`.
fn common_len(lens: &[(&str, usize)]) -> PyResult<usize> {
    let n = lens.iter().map(|l| l.1).max().unwrap_or(1);
    for (name, l) in lens {
        if *l != 1 && *l != n {
            return Err(value_error(format!("{name}: expected 1 or {n} values, found {l}")));
        }
    }
    Ok(n)
}

fn pick<T: Copy>(v: &[T], i: usize) -> T {
    if v.len() == 1 {
        v[0]
    } else {
        v[i]
    }
}

fn vec3_out<'py>(py: Python<'py>, rows: &[Vector3<f64>], many: bool) -> PyResult<Bound<'py, PyAny>> {
    if many {
        let v: Vec<Vec<f64>> = rows.iter().map(|r| r.as_slice().to_vec()).collect();
        if v.is_empty() {
            return Ok(PyArray2::<f64>::zeros(py, [0, 3], false).into_any());
        }
        Ok(PyArray2::from_vec2(py, &v).map_err(|e| value_error(e.to_string()))?.into_any())
    } else {
        Ok(rows[0].as_slice().to_pyarray(py).into_any())
    }
}

fn scalar_out<'py>(py: Python<'py>, v: Vec<f64>, many: bool) -> PyResult<Bound<'py, PyAny>> {
    if many {
        Ok(PyArray1::from_vec(py, v).into_any())
    } else {
        Ok(PyFloat::new(py, v[0]).into_any())
    }
}

fn eop(dut1_s: f64) -> PyResult<EarthOrientation> {
    if !dut1_s.is_finite() || dut1_s.abs() > 1.0 {
        return Err(value_error(format!("dut1_s: UT1 - UTC must be within +-1 s, found {dut1_s}")));
    }
    Ok(EarthOrientation { ut1_minus_utc_s: dut1_s, ..Default::default() })
}

fn site(lat_deg: f64, lon_deg: f64, alt_km: f64) -> PyResult<Geodetic> {
    if lat_deg.abs() > 90.0 {
        return Err(value_error(format!("lat_deg: must be within +-90, found {lat_deg}")));
    }
    Ok(Geodetic { lat_rad: lat_deg.to_radians(), lon_rad: lon_deg.to_radians(), alt_m: alt_km * 1e3 })
}

/// Geocentric Sun position in GCRF [km] (analytic, <= 0.01 deg vs DE421 in 2020-2030).
#[pyfunction]
fn sun_position_eci_km<'py>(py: Python<'py>, epoch: &Bound<'py, PyAny>) -> PyResult<Bound<'py, PyAny>> {
    guard(|| {
        let (es, many) = epochs(epoch, "epoch")?;
        vec3_out(py, &es.iter().map(|&e| sun::sun_position_gcrf_m(e) / 1e3).collect::<Vec<_>>(), many)
    })
}

/// Geocentric Moon position in GCRF [km] (analytic, ~0.05 deg).
#[pyfunction]
fn moon_position_eci_km<'py>(py: Python<'py>, epoch: &Bound<'py, PyAny>) -> PyResult<Bound<'py, PyAny>> {
    guard(|| {
        let (es, many) = epochs(epoch, "epoch")?;
        vec3_out(py, &es.iter().map(|&e| moon::moon_position_gcrf_m(e) / 1e3).collect::<Vec<_>>(), many)
    })
}

/// Fraction of the solar disk visible, in [0, 1]: conical umbra/penumbra
/// (`model="conical"`) or `"cylindrical"`. Positions geocentric, same frame [km].
#[pyfunction]
#[pyo3(signature = (r_sat_eci_km, r_sun_eci_km, model="conical"))]
fn illumination<'py>(py: Python<'py>, r_sat_eci_km: &Bound<'py, PyAny>, r_sun_eci_km: &Bound<'py, PyAny>, model: &str) -> PyResult<Bound<'py, PyAny>> {
    guard(|| {
        let f = match model {
            "conical" => conical,
            "cylindrical" => illumination_cylindrical,
            other => return Err(value_error(format!("model: expected 'conical' or 'cylindrical', found {other:?}"))),
        };
        let (sat, many_a) = points(r_sat_eci_km, "r_sat_eci_km")?;
        let (sun_p, many_b) = points(r_sun_eci_km, "r_sun_eci_km")?;
        let n = common_len(&[("r_sat_eci_km", sat.len()), ("r_sun_eci_km", sun_p.len())])?;
        let mut out = Vec::with_capacity(n);
        for i in 0..n {
            let (s, u) = (pick(&sat, i) * 1e3, pick(&sun_p, i) * 1e3);
            if s.norm() < 6.0e6 {
                return Err(value_error(format!("r_sat_eci_km: radius {:.1} km is inside the Earth", s.norm() / 1e3)));
            }
            if u.norm() < 1.0e9 {
                return Err(value_error("r_sun_eci_km: not a Sun position (closer than 1e6 km)"));
            }
            out.push(f(&s, &u));
        }
        scalar_out(py, out, many_a || many_b)
    })
}

/// IGRF-14 (degree 13) field at geodetic latitude/longitude [deg] and height
/// above WGS-84 [km], as (north, east, down) [nT]; `dipole=True` keeps only
/// the tilted dipole (degree 1). Arrays give arrays.
#[pyfunction]
#[pyo3(signature = (epoch, lat_deg, lon_deg, alt_km, dipole=false))]
fn igrf_ned_nt<'py>(py: Python<'py>, epoch: &Bound<'py, PyAny>, lat_deg: &Bound<'py, PyAny>, lon_deg: &Bound<'py, PyAny>, alt_km: &Bound<'py, PyAny>, dipole: bool) -> PyResult<(Bound<'py, PyAny>, Bound<'py, PyAny>, Bound<'py, PyAny>)> {
    guard(|| {
        let (es, m0) = epochs(epoch, "epoch")?;
        let (lat, m1) = scalars(lat_deg, "lat_deg")?;
        let (lon, m2) = scalars(lon_deg, "lon_deg")?;
        let (alt, m3) = scalars(alt_km, "alt_km")?;
        let n = common_len(&[("epoch", es.len()), ("lat_deg", lat.len()), ("lon_deg", lon.len()), ("alt_km", alt.len())])?;
        let (mut bn, mut be, mut bd) = (Vec::with_capacity(n), Vec::with_capacity(n), Vec::with_capacity(n));
        let mut cached: Option<(Epoch, heliotrope_env::igrf::IgrfField)> = None;
        for i in 0..n {
            let e = pick(&es, i);
            if cached.as_ref().map(|c| c.0) != Some(e) {
                cached = Some((e, Igrf::igrf14().at(e).map_err(|err| env_err(err, &[]))?));
            }
            let field = &cached.as_ref().expect("just set").1;
            let g = site(pick(&lat, i), pick(&lon, i), pick(&alt, i))?;
            if g.alt_m < -1_000e3 {
                return Err(value_error(format!("alt_km: must be above -1000 km, found {}", g.alt_m / 1e3)));
            }
            let b = if dipole { g.c_ned_itrf() * field.dipole().b_itrf_t(&g.to_itrf_m()) } else { field.b_ned_t(&g) } * 1e9;
            bn.push(b.x);
            be.push(b.y);
            bd.push(b.z);
        }
        let many = m0 || m1 || m2 || m3;
        Ok((scalar_out(py, bn, many)?, scalar_out(py, be, many)?, scalar_out(py, bd, many)?))
    })
}

/// IGRF-14 field at a GCRF position [km], in GCRF [nT].
#[pyfunction]
#[pyo3(signature = (epoch, r_eci_km, dut1_s=0.0))]
fn igrf_eci_nt<'py>(py: Python<'py>, epoch: &Bound<'py, PyAny>, r_eci_km: &Bound<'py, PyAny>, dut1_s: f64) -> PyResult<Bound<'py, PyAny>> {
    guard(|| {
        let (es, m0) = epochs(epoch, "epoch")?;
        let (rs, m1) = points(r_eci_km, "r_eci_km")?;
        let n = common_len(&[("epoch", es.len()), ("r_eci_km", rs.len())])?;
        let o = eop(dut1_s)?;
        let out = (0..n).map(|i| b_gcrf_t(pick(&es, i), &(pick(&rs, i) * 1e3), &o).map(|b| b * 1e9).map_err(|e| env_err(e, &[("r_gcrf_m", "r_eci_km")]))).collect::<PyResult<Vec<_>>>()?;
        vec3_out(py, &out, m0 || m1)
    })
}

/// (elevation [deg], azimuth [deg, from north through east], range [km]) of a
/// spacecraft at GCRF `r_sat_eci_km` seen from a geodetic target.
#[pyfunction]
#[pyo3(signature = (epoch, r_sat_eci_km, lat_deg, lon_deg, alt_km, dut1_s=0.0))]
fn look_angles<'py>(py: Python<'py>, epoch: &Bound<'py, PyAny>, r_sat_eci_km: &Bound<'py, PyAny>, lat_deg: f64, lon_deg: f64, alt_km: f64, dut1_s: f64) -> PyResult<(Bound<'py, PyAny>, Bound<'py, PyAny>, Bound<'py, PyAny>)> {
    guard(|| {
        let (es, m0) = epochs(epoch, "epoch")?;
        let (rs, m1) = points(r_sat_eci_km, "r_sat_eci_km")?;
        let n = common_len(&[("epoch", es.len()), ("r_sat_eci_km", rs.len())])?;
        let target = Target::new(site(lat_deg, lon_deg, alt_km)?).map_err(|e| env_err(e, &[("lat", "lat_deg"), ("lon", "lon_deg"), ("alt", "alt_km")]))?;
        let o = eop(dut1_s)?;
        let (mut el, mut az, mut range) = (Vec::new(), Vec::new(), Vec::new());
        for i in 0..n {
            let l = target.look(pick(&es, i), &(pick(&rs, i) * 1e3), &o).map_err(|e| env_err(e, &[("r_gcrf_m", "r_sat_eci_km")]))?;
            el.push(l.elevation_rad.to_degrees());
            az.push(l.azimuth_rad.to_degrees());
            range.push(l.range_m / 1e3);
        }
        let many = m0 || m1;
        Ok((scalar_out(py, el, many)?, scalar_out(py, az, many)?, scalar_out(py, range, many)?))
    })
}

/// Elevation [deg] of a spacecraft at GCRF `r_sat_eci_km` above a geodetic target's horizon.
#[pyfunction]
#[pyo3(signature = (epoch, r_sat_eci_km, lat_deg, lon_deg, alt_km, dut1_s=0.0))]
fn elevation_deg<'py>(py: Python<'py>, epoch: &Bound<'py, PyAny>, r_sat_eci_km: &Bound<'py, PyAny>, lat_deg: f64, lon_deg: f64, alt_km: f64, dut1_s: f64) -> PyResult<Bound<'py, PyAny>> {
    Ok(look_angles(py, epoch, r_sat_eci_km, lat_deg, lon_deg, alt_km, dut1_s)?.0)
}

/// GCRF -> ITRF rotation matrix (maps GCRF components to ITRF) at `epoch`.
#[pyfunction]
#[pyo3(signature = (epoch, dut1_s=0.0))]
fn c_itrf_eci<'py>(py: Python<'py>, epoch: &Bound<'py, PyAny>, dut1_s: f64) -> PyResult<Bound<'py, PyArray2<f64>>> {
    guard(|| {
        let c = c_itrf_gcrf(one_epoch(epoch, "epoch")?, &eop(dut1_s)?);
        let rows: Vec<Vec<f64>> = (0..3).map(|i| c.row(i).iter().copied().collect()).collect();
        PyArray2::from_vec2(py, &rows).map_err(|e| value_error(e.to_string()))
    })
}

/// Exponential-model atmospheric density [kg/m^3] at geodetic height `alt_km`.
#[pyfunction]
fn density_kg_m3<'py>(py: Python<'py>, alt_km: &Bound<'py, PyAny>) -> PyResult<Bound<'py, PyAny>> {
    guard(|| {
        let (h, many) = scalars(alt_km, "alt_km")?;
        let out = h.iter().map(|&x| atmosphere::density_kg_m3(x * 1e3).map_err(|e| env_err(e, &[("alt_m", "alt_km")]))).collect::<PyResult<Vec<_>>>()?;
        scalar_out(py, out, many)
    })
}

pub fn register_env(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<PyEpoch>()?;
    m.add_function(wrap_pyfunction!(sun_position_eci_km, m)?)?;
    m.add_function(wrap_pyfunction!(moon_position_eci_km, m)?)?;
    m.add_function(wrap_pyfunction!(illumination, m)?)?;
    m.add_function(wrap_pyfunction!(igrf_ned_nt, m)?)?;
    m.add_function(wrap_pyfunction!(igrf_eci_nt, m)?)?;
    m.add_function(wrap_pyfunction!(look_angles, m)?)?;
    m.add_function(wrap_pyfunction!(elevation_deg, m)?)?;
    m.add_function(wrap_pyfunction!(c_itrf_eci, m)?)?;
    m.add_function(wrap_pyfunction!(density_kg_m3, m)?)?;
    Ok(())
}

fn minutes_arg(obj: &Bound<'_, PyAny>) -> PyResult<(Vec<f64>, bool)> {
    scalars(obj, "minutes")
}

fn state_out<'py>(py: Python<'py>, states: Vec<(Vector3<f64>, Vector3<f64>)>, many: bool) -> PyResult<(Bound<'py, PyAny>, Bound<'py, PyAny>)> {
    let (r, v): (Vec<_>, Vec<_>) = states.into_iter().map(|(r, v)| (r / 1e3, v / 1e3)).unzip();
    Ok((vec3_out(py, &r, many)?, vec3_out(py, &v, many)?))
}

/// A two-line element set propagated with SGP4 (AFSPC mode, WGS-72).
#[pyclass(name = "Tle", module = "heliotrope.orbit", frozen)]
pub struct PyTle {
    inner: Tle,
}

#[pymethods]
impl PyTle {
    #[new]
    fn new(line1: &str, line2: &str) -> PyResult<Self> {
        guard(|| Ok(PyTle { inner: Tle::from_lines(line1, line2).map_err(|e| env_err(e, &[]))? }))
    }

    #[getter]
    fn line1(&self) -> String {
        self.inner.line1.clone()
    }

    #[getter]
    fn line2(&self) -> String {
        self.inner.line2.clone()
    }

    /// The element-set epoch.
    #[getter]
    fn epoch(&self) -> PyEpoch {
        PyEpoch { inner: self.inner.epoch() }
    }

    /// TEME (r_km, v_km_s) `minutes` after the epoch (a number or an array).
    fn state_teme<'py>(&self, py: Python<'py>, minutes: &Bound<'py, PyAny>) -> PyResult<(Bound<'py, PyAny>, Bound<'py, PyAny>)> {
        guard(|| {
            let (ts, many) = minutes_arg(minutes)?;
            let s = ts.iter().map(|&t| self.inner.state_teme_m(t).map_err(|e| env_err(e, &[]))).collect::<PyResult<Vec<_>>>()?;
            state_out(py, s, many)
        })
    }

    /// GCRF (r_km, v_km_s) `minutes` after the epoch (a number or an array).
    #[pyo3(signature = (minutes, dut1_s=0.0))]
    fn state_eci<'py>(&self, py: Python<'py>, minutes: &Bound<'py, PyAny>, dut1_s: f64) -> PyResult<(Bound<'py, PyAny>, Bound<'py, PyAny>)> {
        guard(|| {
            let (ts, many) = minutes_arg(minutes)?;
            let o = eop(dut1_s)?;
            let s = ts.iter().map(|&t| self.inner.state_gcrf_m(t, &o).map_err(|e| env_err(e, &[]))).collect::<PyResult<Vec<_>>>()?;
            state_out(py, s, many)
        })
    }

    /// Shadow crossings over `duration_s` from the TLE epoch, with the analytic
    /// Sun and the conical model: a list of (kind, seconds after the epoch),
    /// kind one of penumbra_entry, umbra_entry, umbra_exit, penumbra_exit.
    #[pyo3(signature = (duration_s, step_s=5.0))]
    fn eclipse_events(&self, py: Python<'_>, duration_s: f64, step_s: f64) -> PyResult<Vec<(&'static str, f64)>> {
        guard(|| {
            let o = EarthOrientation::default();
            let mut intr = Interrupts::default();
            let geom = |s: f64| {
                if !intr.go_on(py) {
                    return Err(EnvError::input("eclipse_events", "interrupted"));
                }
                Ok((self.inner.state_gcrf_m(s / 60.0, &o)?.0, sun::sun_position_gcrf_m(add_seconds(self.inner.epoch(), s))))
            };
            let result = eclipse_events(geom, duration_s, step_s);
            let ev = intr.finish(result, |e| env_err(e, &[]))?;
            Ok(ev
                .iter()
                .map(|e| {
                    let kind = match e.kind {
                        EclipseEventKind::PenumbraEntry => "penumbra_entry",
                        EclipseEventKind::UmbraEntry => "umbra_entry",
                        EclipseEventKind::UmbraExit => "umbra_exit",
                        EclipseEventKind::PenumbraExit => "penumbra_exit",
                    };
                    (kind, e.t_s)
                })
                .collect())
        })
    }

    /// Passes above `mask_deg` over a geodetic target in `duration_s` from the
    /// epoch: a list of (rise, set) seconds after the TLE epoch.
    #[pyo3(signature = (lat_deg, lon_deg, alt_km, duration_s, mask_deg=0.0, step_s=30.0))]
    fn visibility_windows(&self, py: Python<'_>, lat_deg: f64, lon_deg: f64, alt_km: f64, duration_s: f64, mask_deg: f64, step_s: f64) -> PyResult<Vec<(f64, f64)>> {
        guard(|| {
            let target = Target::new(site(lat_deg, lon_deg, alt_km)?).map_err(|e| env_err(e, &[("lat", "lat_deg"), ("lon", "lon_deg"), ("alt", "alt_km")]))?;
            let o = EarthOrientation::default();
            let t0 = self.inner.epoch();
            let mut intr = Interrupts::default();
            let result = target.visibility_windows(t0, duration_s, step_s, mask_deg.to_radians(), &o, |e| {
                if !intr.go_on(py) {
                    return Err(EnvError::input("visibility_windows", "interrupted"));
                }
                Ok(self.inner.state_gcrf_m((e - t0).to_seconds() / 60.0, &o)?.0)
            });
            let w = intr.finish(result, |e| env_err(e, &[("mask", "mask_deg")]))?;
            Ok(w.iter().map(|(a, b)| ((*a - t0).to_seconds(), (*b - t0).to_seconds())).collect())
        })
    }

    fn __repr__(&self) -> String {
        format!("Tle('{}', '{}')", self.inner.line1, self.inner.line2)
    }
}

/// Two-body + J2 orbit from a GCRF state at `epoch` (DOP853, sub-mm over a day).
#[pyclass(name = "J2Orbit", module = "heliotrope.orbit", frozen)]
pub struct PyJ2Orbit {
    inner: J2Orbit,
}

#[pymethods]
impl PyJ2Orbit {
    #[new]
    fn new(epoch: &Bound<'_, PyAny>, r_eci_km: &Bound<'_, PyAny>, v_eci_km_s: &Bound<'_, PyAny>) -> PyResult<Self> {
        guard(|| {
            let e = one_epoch(epoch, "epoch")?;
            let r = crate::convert::vec3(r_eci_km, "r_eci_km")? * 1e3;
            let v = crate::convert::vec3(v_eci_km_s, "v_eci_km_s")? * 1e3;
            Ok(PyJ2Orbit { inner: J2Orbit::new(e, r, v).map_err(|err| env_err(err, &[("r0_gcrf_m", "r_eci_km"), ("v0_gcrf_m_s", "v_eci_km_s")]))? })
        })
    }

    #[getter]
    fn epoch(&self) -> PyEpoch {
        PyEpoch { inner: self.inner.epoch }
    }

    /// GCRF (r_km, v_km_s) `minutes` after the epoch (a number or an array).
    fn state_eci<'py>(&self, py: Python<'py>, minutes: &Bound<'py, PyAny>) -> PyResult<(Bound<'py, PyAny>, Bound<'py, PyAny>)> {
        guard(|| {
            let (ts, many) = minutes_arg(minutes)?;
            let secs: Vec<f64> = ts.iter().map(|m| m * 60.0).collect();
            let s = self.inner.states_gcrf_m(&secs).map_err(|e| env_err(e, &[("dt_s", "minutes")]))?;
            state_out(py, s, many)
        })
    }
}

/// Inclination [deg] of the circular Sun-synchronous orbit at `alt_km` (above 6378.137 km).
#[pyfunction]
fn sso_inclination_deg(alt_km: f64) -> PyResult<f64> {
    guard(|| Ok(sso::sso_inclination_rad(alt_km * 1e3).map_err(|e| env_err(e, &[("alt_m", "alt_km")]))?.to_degrees()))
}

/// TEME right ascension of the ascending node [deg] for local time `ltan_h` at `epoch`.
#[pyfunction]
fn sso_raan_deg(ltan_h: f64, epoch: &Bound<'_, PyAny>) -> PyResult<f64> {
    guard(|| Ok(sso::sso_raan_teme_rad(one_epoch(epoch, "epoch")?, ltan_h).map_err(|e| env_err(e, &[]))?.to_degrees()))
}

/// (line1, line2) of a circular Sun-synchronous orbit at `alt_km`, node at `ltan_h`, at `epoch`.
#[pyfunction]
fn sso_tle(alt_km: f64, ltan_h: f64, epoch: &Bound<'_, PyAny>) -> PyResult<(String, String)> {
    guard(|| sso::sso_tle(alt_km * 1e3, ltan_h, one_epoch(epoch, "epoch")?).map_err(|e| env_err(e, &[("alt_m", "alt_km")])))
}

pub fn register_orbit(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<PyTle>()?;
    m.add_class::<PyJ2Orbit>()?;
    m.add_function(wrap_pyfunction!(sso_inclination_deg, m)?)?;
    m.add_function(wrap_pyfunction!(sso_raan_deg, m)?)?;
    m.add_function(wrap_pyfunction!(sso_tle, m)?)?;
    Ok(())
}
