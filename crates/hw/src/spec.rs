//! Reading component specs from TOML tables with the model crate's
//! problem-collecting reader: every bad field is reported with its path, and
//! absent optional fields take the documented default.

use heliotrope_model::config::{as_f64, read_vec3, show, Fields, Problems};
use heliotrope_model::attitude::skew;
use nalgebra::{Matrix3, Unit, Vector3};
use toml::Value;

/// Degrees to radians.
pub const DEG: f64 = std::f64::consts::PI / 180.0;
/// Arc-seconds to radians.
pub const ARCSEC: f64 = DEG / 3600.0;
/// Nanoseconds per second.
pub const NS_PER_S: f64 = 1e9;

/// Seconds to integer nanoseconds (rounded).
#[inline]
pub fn s_to_ns(t_s: f64) -> i64 {
    (t_s * NS_PER_S).round() as i64
}

/// Integer nanoseconds to seconds.
#[inline]
pub fn ns_to_s(t_ns: i64) -> f64 {
    t_ns as f64 / NS_PER_S
}

pub use heliotrope_model::config::{count, num, Range};


/// Fastest sample rate a component may have [Hz]: a period of at least
/// 1 us keeps every period a positive whole number of nanoseconds.
pub const MAX_RATE_HZ: f64 = 1e6;

/// A component's `rate_hz` with a default, within (0, [`MAX_RATE_HZ`]].
pub fn rate_hz(t: &mut Fields<'_>, default: f64, errs: &mut Problems) -> f64 {
    num(t, "rate_hz", default, Range::PositiveAtMost(MAX_RATE_HZ), errs)
}

/// A boolean with a default.
pub fn flag(t: &mut Fields<'_>, key: &str, default: bool, errs: &mut Problems) -> bool {
    t.opt_bool(key, errs).unwrap_or(default)
}

/// A per-axis quantity given as a scalar (same on every axis) or three numbers.
pub fn axes(t: &mut Fields<'_>, key: &str, default: Vector3<f64>, range: Range, errs: &mut Problems) -> Vector3<f64> {
    let Some(v) = t.raw(key) else { return default };
    let path = t.key_path(key);
    let out = match as_f64(v) {
        Some(x) if x.is_finite() => Some(Vector3::repeat(x)),
        Some(x) => {
            errs.push(path.clone(), format!("must be finite, found {}", show(x)));
            None
        }
        None => match v {
            Value::Array(_) => read_vec3(v, &path, errs),
            _ => {
                errs.push(path.clone(), "expected a number or 3 numbers");
                None
            }
        },
    };
    let Some(out) = out else { return default };
    for i in 0..3 {
        if let Some(msg) = range.check(out[i]) {
            errs.push(format!("{path}[{i}]"), msg);
            return default;
        }
    }
    out
}

/// An optional 3-vector with a default.
pub fn vec3(t: &mut Fields<'_>, key: &str, default: Vector3<f64>, errs: &mut Problems) -> Vector3<f64> {
    t.opt_vec3(key, errs).unwrap_or(default)
}

/// An optional non-zero direction, normalised; `default` must be a unit vector.
pub fn direction(t: &mut Fields<'_>, key: &str, default: Vector3<f64>, errs: &mut Problems) -> Unit<Vector3<f64>> {
    t.opt_direction(key, errs).unwrap_or_else(|| Unit::new_normalize(default))
}

/// A small misalignment, given either as a rotation vector `[rx, ry, rz]`
/// (the sensor frame rotated by that small angle from nominal; returns
/// `-[r x]`) or as a 3x3 matrix of small off-diagonal terms (axis
/// non-orthogonality; the diagonal must be zero, scale factor is separate).
/// The measured vector is `(1 + M) v_true` to first order.
pub fn misalignment(t: &mut Fields<'_>, key: &str, errs: &mut Problems) -> Matrix3<f64> {
    let Some(v) = t.raw(key) else { return Matrix3::zeros() };
    let path = t.key_path(key);
    let Some(items) = v.as_array() else {
        errs.push(path, "expected 3 numbers (small rotation) or 3 rows of 3 numbers");
        return Matrix3::zeros();
    };
    if items.len() == 3 && items.iter().all(|x| x.is_array()) {
        let mut m = Matrix3::zeros();
        for (i, row) in items.iter().enumerate() {
            match read_vec3(row, &format!("{path}[{i}]"), errs) {
                Some(r) => m.set_row(i, &r.transpose()),
                None => return Matrix3::zeros(),
            }
        }
        if (0..3).any(|i| m[(i, i)] != 0.0) {
            errs.push(path, "diagonal must be zero (use scale_factor_ppm for scale errors)");
            return Matrix3::zeros();
        }
        m
    } else {
        match read_vec3(v, &path, errs) {
            Some(r) => -skew(&r),
            None => Matrix3::zeros(),
        }
    }
}

/// A list of `[start, end]` windows in seconds.
pub fn windows(t: &mut Fields<'_>, key: &str, errs: &mut Problems) -> Vec<(f64, f64)> {
    let Some(v) = t.raw(key) else { return Vec::new() };
    let path = t.key_path(key);
    let Some(items) = v.as_array() else {
        errs.push(path, "expected a list of [start_s, end_s] pairs");
        return Vec::new();
    };
    let mut out = Vec::new();
    for (i, item) in items.iter().enumerate() {
        let pair: Option<Vec<f64>> = item.as_array().and_then(|a| a.iter().map(as_f64).collect());
        match pair.as_deref() {
            Some([a, b]) if a.is_finite() && b.is_finite() && a <= b => out.push((*a, *b)),
            _ => errs.push(format!("{path}[{i}]"), "expected [start_s, end_s] with start_s <= end_s"),
        }
    }
    out
}

/// Angle between two non-zero vectors, accurate at all angles.
#[inline]
pub fn angle_between(a: &Vector3<f64>, b: &Vector3<f64>) -> f64 {
    a.cross(b).norm().atan2(a.dot(b))
}
