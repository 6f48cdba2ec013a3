//! Conversions between Python objects and Rust values at the boundary.

use nalgebra::{Vector3, Vector4};
use pyo3::prelude::*;
use pyo3::types::{PyBool, PyDict, PyFloat, PyInt, PyList, PyString, PyTuple};
use toml::Value;

use crate::errors::value_error;

/// Deepest nesting a configuration tree may have (a scenario needs about 6
/// levels): deeper input, or a dict that contains itself, is reported
/// instead of exhausting the stack.
pub const MAX_DEPTH: usize = 64;

/// A Python config tree (dicts, lists, numbers, strings, dates, numpy
/// arrays) as a TOML value; unsupported types are reported with their path.
pub fn to_toml(obj: &Bound<'_, PyAny>, path: &str, problems: &mut Vec<(String, String)>) -> Option<Value> {
    to_toml_at(obj, path, 0, problems)
}

fn to_toml_at(obj: &Bound<'_, PyAny>, path: &str, depth: usize, problems: &mut Vec<(String, String)>) -> Option<Value> {
    if depth > MAX_DEPTH {
        problems.push((path.to_string(), format!("nested more than {MAX_DEPTH} levels deep (or a container that contains itself)")));
        return None;
    }
    if obj.is_instance_of::<PyBool>() {
        return obj.extract::<bool>().ok().map(Value::Boolean);
    }
    if obj.is_instance_of::<PyInt>() {
        return match obj.extract::<i64>() {
            Ok(i) => Some(Value::Integer(i)),
            Err(_) => {
                problems.push((path.to_string(), "integer out of range".into()));
                None
            }
        };
    }
    if obj.is_instance_of::<PyFloat>() {
        return obj.extract::<f64>().ok().map(Value::Float);
    }
    if obj.is_instance_of::<PyString>() {
        return obj.extract::<String>().ok().map(Value::String);
    }
    if let Ok(d) = obj.cast::<PyDict>() {
        let mut t = toml::Table::new();
        for (k, v) in d.iter() {
            let Ok(key) = k.extract::<String>() else {
                problems.push((path.to_string(), format!("dictionary keys must be strings, found {}", type_name(&k))));
                continue;
            };
            let sub = if path.is_empty() { key.clone() } else { format!("{path}.{key}") };
            if let Some(val) = to_toml_at(&v, &sub, depth + 1, problems) {
                t.insert(key, val);
            }
        }
        return Some(Value::Table(t));
    }
    if obj.is_instance_of::<PyList>() || obj.is_instance_of::<PyTuple>() {
        let mut out = Vec::new();
        for (i, item) in obj.try_iter().ok()?.enumerate() {
            let item = item.ok()?;
            if let Some(v) = to_toml_at(&item, &format!("{path}[{i}]"), depth + 1, problems) {
                out.push(v);
            }
        }
        return Some(Value::Array(out));
    }
    if let Some(d) = datetime(obj) {
        return match d {
            Ok(d) => Some(Value::Datetime(d)),
            Err(msg) => {
                problems.push((path.to_string(), msg));
                None
            }
        };
    }
    // numpy arrays and scalars: go through their Python equivalents.
    if obj.hasattr("tolist").unwrap_or(false) {
        if let Ok(plain) = obj.call_method0("tolist") {
            if !plain.is(obj) {
                return to_toml_at(&plain, path, depth + 1, problems);
            }
        }
    }
    problems.push((path.to_string(), format!("unsupported type {}", type_name(obj))));
    None
}

/// A `datetime.date`, `datetime.datetime` or `datetime.time` (what `tomllib`
/// gives for unquoted TOML dates) as a TOML date-time; `None` for other types.
fn datetime(obj: &Bound<'_, PyAny>) -> Option<Result<toml::value::Datetime, String>> {
    let module = obj.py().import("datetime").ok()?;
    let is = |name: &str| module.getattr(name).ok().is_some_and(|cls| obj.is_instance(&cls).unwrap_or(false));
    if !(is("date") || is("time")) {
        return None;
    }
    let text: String = obj.call_method0("isoformat").and_then(|s| s.extract()).ok()?;
    Some(text.parse().map_err(|e| format!("date-time {text:?} is not a TOML date-time ({e})")))
}

fn type_name(obj: &Bound<'_, PyAny>) -> String {
    obj.get_type().name().map(|n| n.to_string()).unwrap_or_else(|_| "?".into())
}

/// A sequence of finite floats of length `len` (any length if `None`), named `name` in errors.
pub fn floats(obj: &Bound<'_, PyAny>, name: &str, len: Option<usize>) -> PyResult<Vec<f64>> {
    let v: Vec<f64> = if obj.is_instance_of::<PyFloat>() || obj.is_instance_of::<PyInt>() {
        return Err(value_error(format!("{name}: expected a sequence of numbers, found a scalar")));
    } else {
        let plain = if obj.hasattr("tolist").unwrap_or(false) { obj.call_method0("tolist")? } else { obj.clone() };
        plain.extract().map_err(|_| value_error(format!("{name}: expected a sequence of numbers, found {}", type_name(obj))))?
    };
    if let Some(n) = len {
        if v.len() != n {
            return Err(value_error(format!("{name}: expected {n} values, found {}", v.len())));
        }
    }
    if let Some(i) = v.iter().position(|x| !x.is_finite()) {
        return Err(value_error(format!("{name}[{i}]: must be finite, found {}", v[i])));
    }
    Ok(v)
}

pub fn vec3(obj: &Bound<'_, PyAny>, name: &str) -> PyResult<Vector3<f64>> {
    let v = floats(obj, name, Some(3))?;
    Ok(Vector3::new(v[0], v[1], v[2]))
}

/// A unit-normalised scalar-last quaternion; a zero one is an error.
pub fn quat(obj: &Bound<'_, PyAny>, name: &str) -> PyResult<Vector4<f64>> {
    let v = floats(obj, name, Some(4))?;
    let q = Vector4::new(v[0], v[1], v[2], v[3]);
    let n = q.norm();
    if n < 1e-12 {
        return Err(value_error(format!("{name}: quaternion must be non-zero")));
    }
    Ok(q / n)
}

/// An optional argument: `None` (or absent) gives `default`.
pub fn opt<T>(obj: Option<&Bound<'_, PyAny>>, default: T, read: impl FnOnce(&Bound<'_, PyAny>) -> PyResult<T>) -> PyResult<T> {
    match obj {
        Some(o) if !o.is_none() => read(o),
        _ => Ok(default),
    }
}
