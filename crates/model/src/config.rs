//! Reading configuration trees (TOML values) while collecting *every* problem
//! with its path, instead of stopping at the first one.
//!
//! A [`Fields`] reader wraps one table; each getter records a problem and
//! returns `None` when the key is missing or has the wrong type, and
//! [`Fields::finish`] reports the keys nobody asked for.

use std::fmt;

use nalgebra::{Matrix3, Unit, Vector3};
use toml::{Table, Value};

/// One problem found in a configuration, with the path of the offending field.
#[derive(Debug, Clone, PartialEq)]
pub struct Problem {
    pub path: String,
    pub message: String,
}

impl fmt::Display for Problem {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        if self.path.is_empty() {
            write!(f, "{}", self.message)
        } else {
            write!(f, "{}: {}", self.path, self.message)
        }
    }
}

/// Every problem found in one configuration document.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub struct ConfigError {
    pub problems: Vec<Problem>,
}

impl fmt::Display for ConfigError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let n = self.problems.len();
        write!(f, "{n} problem{} in configuration:", if n == 1 { "" } else { "s" })?;
        for p in &self.problems {
            write!(f, "\n  {p}")?;
        }
        Ok(())
    }
}

/// Accumulates problems while a document is read.
#[derive(Debug, Default)]
pub struct Problems(Vec<Problem>);

impl Problems {
    pub fn push(&mut self, path: impl Into<String>, message: impl Into<String>) {
        self.0.push(Problem { path: path.into(), message: message.into() });
    }

    pub fn is_empty(&self) -> bool {
        self.0.is_empty()
    }

    /// Number of problems recorded so far (compare before and after a read
    /// to know whether that part was clean).
    pub fn len(&self) -> usize {
        self.0.len()
    }

    /// The problems recorded so far.
    pub fn as_slice(&self) -> &[Problem] {
        &self.0
    }

    /// `Ok(value)` when nothing was recorded, else every problem.
    pub fn into_result<T>(self, value: impl FnOnce() -> T) -> Result<T, ConfigError> {
        if self.0.is_empty() {
            Ok(value())
        } else {
            Err(ConfigError { problems: self.0 })
        }
    }
}

/// Parses a TOML document, mapping a syntax error to a [`ConfigError`].
pub fn parse_toml(text: &str) -> Result<Value, ConfigError> {
    text.parse::<Table>().map(Value::Table).map_err(|e| ConfigError {
        problems: vec![Problem { path: String::new(), message: format!("invalid TOML: {}", e.message()) }],
    })
}

/// A number as a message shows it: plain at moderate magnitudes, in
/// exponent form beyond (so 1e300 is not printed as 301 digits).
pub fn show(x: f64) -> String {
    if x == 0.0 || !x.is_finite() || (1e-4..1e9).contains(&x.abs()) {
        format!("{x}")
    } else {
        format!("{x:e}")
    }
}

/// Joins a parent path and a key: `join("body[1]", "mass_kg") == "body[1].mass_kg"`.
pub fn join(path: &str, key: &str) -> String {
    if path.is_empty() {
        key.to_string()
    } else {
        format!("{path}.{key}")
    }
}

fn type_name(v: &Value) -> &'static str {
    match v {
        Value::String(_) => "a string",
        Value::Integer(_) => "an integer",
        Value::Float(_) => "a float",
        Value::Boolean(_) => "a boolean",
        Value::Datetime(_) => "a datetime",
        Value::Array(_) => "an array",
        Value::Table(_) => "a table",
    }
}

/// A number, accepting TOML integers as floats; `None` for other types.
pub fn as_f64(v: &Value) -> Option<f64> {
    match v {
        Value::Float(x) => Some(*x),
        Value::Integer(i) => Some(*i as f64),
        _ => None,
    }
}

/// Reads the fields of one table, remembering which keys were used.
pub struct Fields<'a> {
    path: String,
    table: &'a Table,
    used: Vec<&'a str>,
}

impl<'a> Fields<'a> {
    /// Wraps `value`, recording a problem (and returning `None`) if it is not a table.
    pub fn new(value: &'a Value, path: impl Into<String>, errs: &mut Problems) -> Option<Self> {
        let path = path.into();
        match value {
            Value::Table(table) => Some(Fields { path, table, used: Vec::new() }),
            other => {
                errs.push(path, format!("expected a table, found {}", type_name(other)));
                None
            }
        }
    }

    pub fn path(&self) -> &str {
        &self.path
    }

    /// The path of a key of this table.
    pub fn key_path(&self, key: &str) -> String {
        join(&self.path, key)
    }

    /// The raw value of `key`, marking it used; `None` if absent.
    pub fn raw(&mut self, key: &str) -> Option<&'a Value> {
        let (k, v) = self.table.get_key_value(key)?;
        self.used.push(k.as_str());
        Some(v)
    }

    /// The raw value of a required key; records "missing field" if absent.
    pub fn required(&mut self, key: &str, errs: &mut Problems) -> Option<&'a Value> {
        let v = self.raw(key);
        if v.is_none() {
            errs.push(self.key_path(key), "missing field");
        }
        v
    }

    fn typed<T>(
        &mut self,
        key: &str,
        required: bool,
        errs: &mut Problems,
        expected: &str,
        conv: impl FnOnce(&'a Value) -> Option<T>,
    ) -> Option<T> {
        let v = if required { self.required(key, errs)? } else { self.raw(key)? };
        let out = conv(v);
        if out.is_none() {
            errs.push(self.key_path(key), format!("expected {expected}, found {}", type_name(v)));
        }
        out
    }

    /// A required finite number.
    pub fn f64(&mut self, key: &str, errs: &mut Problems) -> Option<f64> {
        self.number(key, true, errs)
    }

    /// An optional finite number (`None` when absent or invalid).
    pub fn opt_f64(&mut self, key: &str, errs: &mut Problems) -> Option<f64> {
        self.number(key, false, errs)
    }

    fn number(&mut self, key: &str, required: bool, errs: &mut Problems) -> Option<f64> {
        let x = self.typed(key, required, errs, "a number", as_f64)?;
        if x.is_finite() {
            Some(x)
        } else {
            errs.push(self.key_path(key), format!("must be finite, found {}", show(x)));
            None
        }
    }

    /// A required string.
    pub fn str(&mut self, key: &str, errs: &mut Problems) -> Option<&'a str> {
        self.typed(key, true, errs, "a string", |v| v.as_str())
    }

    /// A required non-empty string naming something (a body, a wheel, a joint).
    pub fn name(&mut self, key: &str, errs: &mut Problems) -> Option<&'a str> {
        let s = self.str(key, errs)?;
        if s.trim().is_empty() {
            errs.push(self.key_path(key), "must not be empty");
            return None;
        }
        Some(s)
    }

    /// An optional string.
    pub fn opt_str(&mut self, key: &str, errs: &mut Problems) -> Option<&'a str> {
        self.typed(key, false, errs, "a string", |v| v.as_str())
    }

    /// An optional boolean.
    pub fn opt_bool(&mut self, key: &str, errs: &mut Problems) -> Option<bool> {
        self.typed(key, false, errs, "a boolean", |v| v.as_bool())
    }

    /// An optional nested table.
    pub fn opt_table(&mut self, key: &str, errs: &mut Problems) -> Option<Fields<'a>> {
        let v = self.raw(key)?;
        Fields::new(v, self.key_path(key), errs)
    }

    /// An optional array of tables (`[[key]]`); absent gives an empty list.
    pub fn tables(&mut self, key: &str, errs: &mut Problems) -> Vec<Fields<'a>> {
        let Some(v) = self.raw(key) else { return Vec::new() };
        let path = self.key_path(key);
        match v {
            Value::Array(items) => items
                .iter()
                .enumerate()
                .filter_map(|(i, item)| Fields::new(item, format!("{path}[{i}]"), errs))
                .collect(),
            other => {
                errs.push(path, format!("expected an array of tables, found {}", type_name(other)));
                Vec::new()
            }
        }
    }

    /// A required 3-vector of finite numbers.
    pub fn vec3(&mut self, key: &str, errs: &mut Problems) -> Option<Vector3<f64>> {
        let v = self.required(key, errs)?;
        let path = self.key_path(key);
        read_vec3(v, &path, errs)
    }

    /// An optional 3-vector of finite numbers.
    pub fn opt_vec3(&mut self, key: &str, errs: &mut Problems) -> Option<Vector3<f64>> {
        let v = self.raw(key)?;
        let path = self.key_path(key);
        read_vec3(v, &path, errs)
    }

    /// A required direction, normalised on load (see [`unit_vector`]).
    pub fn direction(&mut self, key: &str, errs: &mut Problems) -> Option<Unit<Vector3<f64>>> {
        let v = self.vec3(key, errs)?;
        self.unit(key, v, errs)
    }

    /// An optional direction, normalised on load (see [`unit_vector`]).
    pub fn opt_direction(&mut self, key: &str, errs: &mut Problems) -> Option<Unit<Vector3<f64>>> {
        let v = self.opt_vec3(key, errs)?;
        self.unit(key, v, errs)
    }

    fn unit(&self, key: &str, v: Vector3<f64>, errs: &mut Problems) -> Option<Unit<Vector3<f64>>> {
        let u = unit_vector(&v);
        if u.is_none() {
            errs.push(self.key_path(key), "must be a non-zero vector");
        }
        u
    }

    /// An optional list of finite numbers, of exactly `len` elements when
    /// `len` is given; each bad element is named by its index.
    pub fn opt_numbers(&mut self, key: &str, len: Option<usize>, errs: &mut Problems) -> Option<Vec<f64>> {
        let v = self.raw(key)?;
        let path = self.key_path(key);
        let Some(items) = v.as_array() else {
            errs.push(path, format!("expected a list of numbers, found {}", type_name(v)));
            return None;
        };
        if let Some(n) = len.filter(|n| *n != items.len()) {
            errs.push(path, format!("expected {n} numbers, found {}", items.len()));
            return None;
        }
        let mut out = Vec::with_capacity(items.len());
        for (i, item) in items.iter().enumerate() {
            match as_f64(item) {
                Some(x) if x.is_finite() => out.push(x),
                Some(x) => errs.push(format!("{path}[{i}]"), format!("must be finite, found {}", show(x))),
                None => errs.push(format!("{path}[{i}]"), format!("expected a number, found {}", type_name(item))),
            }
        }
        (out.len() == items.len()).then_some(out)
    }

    /// A required 3x3 matrix given as three rows of three numbers.
    pub fn mat3(&mut self, key: &str, errs: &mut Problems) -> Option<Matrix3<f64>> {
        let v = self.required(key, errs)?;
        let path = self.key_path(key);
        let rows = match v.as_array() {
            Some(rows) if rows.len() == 3 => rows,
            _ => {
                errs.push(path, format!("expected 3 rows of 3 numbers, found {}", describe(v)));
                return None;
            }
        };
        let mut m = Matrix3::zeros();
        let mut ok = true;
        for (i, row) in rows.iter().enumerate() {
            match read_vec3(row, &format!("{path}[{i}]"), errs) {
                Some(r) => m.set_row(i, &r.transpose()),
                None => ok = false,
            }
        }
        ok.then_some(m)
    }

    /// Records every key of the table that no getter asked for.
    pub fn finish(self, errs: &mut Problems) {
        for key in self.table.keys() {
            if !self.used.contains(&key.as_str()) {
                errs.push(join(&self.path, key), "unknown field");
            }
        }
    }
}

fn describe(v: &Value) -> String {
    match v {
        Value::Array(a) => format!("an array of {} elements", a.len()),
        other => type_name(other).to_string(),
    }
}

/// Which values a number may take.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Range {
    Any,
    NonNegative,
    Positive,
    /// Closed interval.
    Within(f64, f64),
    /// In (0, hi].
    PositiveAtMost(f64),
}

impl Range {
    pub fn check(self, x: f64) -> Option<String> {
        match self {
            Range::Any => None,
            Range::NonNegative if x < 0.0 => Some(format!("must be >= 0, found {}", show(x))),
            Range::Positive if x <= 0.0 => Some(format!("must be > 0, found {}", show(x))),
            Range::Within(lo, hi) if !(lo..=hi).contains(&x) => Some(format!("must be within [{}, {}], found {}", show(lo), show(hi), show(x))),
            Range::PositiveAtMost(hi) if !(x > 0.0 && x <= hi) => Some(format!("must be > 0 and at most {}, found {}", show(hi), show(x))),
            _ => None,
        }
    }
}

/// A number with a default and a range check.
pub fn num(t: &mut Fields<'_>, key: &str, default: f64, range: Range, errs: &mut Problems) -> f64 {
    match t.opt_f64(key, errs) {
        Some(x) => match range.check(x) {
            Some(msg) => {
                errs.push(t.key_path(key), msg);
                default
            }
            None => x,
        },
        None => default,
    }
}

/// A non-negative integer with a default and a minimum.
pub fn count(t: &mut Fields<'_>, key: &str, default: u64, min: u64, errs: &mut Problems) -> u64 {
    match t.raw(key) {
        None => default,
        Some(Value::Integer(i)) if *i >= min as i64 => *i as u64,
        Some(Value::Integer(i)) => {
            errs.push(t.key_path(key), format!("must be an integer >= {min}, found {i}"));
            default
        }
        Some(_) => {
            errs.push(t.key_path(key), "expected an integer");
            default
        }
    }
}

/// The unit vector along `v`; `None` for a zero (or below 1e-12 in every
/// component) vector. Scaled before normalising, so components as large as
/// 1e308 give the right direction instead of an overflow.
pub fn unit_vector(v: &Vector3<f64>) -> Option<Unit<Vector3<f64>>> {
    let scale = v.amax();
    (scale > 1e-12 && scale.is_finite()).then(|| Unit::new_normalize(v / scale))
}

/// Reads `[x, y, z]` of finite numbers at `path`.
pub fn read_vec3(v: &Value, path: &str, errs: &mut Problems) -> Option<Vector3<f64>> {
    let items = match v.as_array() {
        Some(items) if items.len() == 3 => items,
        _ => {
            errs.push(path, format!("expected 3 numbers, found {}", describe(v)));
            return None;
        }
    };
    let mut out = Vector3::zeros();
    for (i, item) in items.iter().enumerate() {
        match as_f64(item) {
            Some(x) if x.is_finite() => out[i] = x,
            Some(x) => {
                errs.push(format!("{path}[{i}]"), format!("must be finite, found {}", show(x)));
                return None;
            }
            None => {
                errs.push(format!("{path}[{i}]"), format!("expected a number, found {}", type_name(item)));
                return None;
            }
        }
    }
    Some(out)
}
