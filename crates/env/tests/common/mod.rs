//! Reads the committed reference tables of `validation/env/` (CSV with `#` comments).
#![allow(dead_code)]

use std::collections::HashMap;

use heliotrope_env::time::parse_epoch;
use heliotrope_env::Epoch;

pub struct Table {
    pub columns: HashMap<String, usize>,
    pub rows: Vec<Vec<String>>,
}

impl Table {
    pub fn get(&self, row: usize, col: &str) -> f64 {
        let i = self.columns[col];
        self.rows[row][i].parse().unwrap_or_else(|_| panic!("{col} in row {row} is not a number"))
    }
    pub fn text(&self, row: usize, col: &str) -> &str {
        &self.rows[row][self.columns[col]]
    }
    pub fn epoch(&self, row: usize, col: &str) -> Epoch {
        parse_epoch(self.text(row, col)).unwrap()
    }
    pub fn vec3(&self, row: usize, prefix: &str, suffix: &str) -> nalgebra::Vector3<f64> {
        nalgebra::Vector3::new(self.get(row, &format!("{prefix}x{suffix}")), self.get(row, &format!("{prefix}y{suffix}")), self.get(row, &format!("{prefix}z{suffix}")))
    }
}

pub fn read(name: &str) -> Table {
    let path = format!("{}/../../validation/env/{name}", env!("CARGO_MANIFEST_DIR"));
    let text = std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{path}: {e}"));
    let mut lines = text.lines().filter(|l| !l.starts_with('#') && !l.is_empty());
    let columns = lines.next().unwrap().split(',').enumerate().map(|(i, c)| (c.to_string(), i)).collect();
    let rows = lines.map(|l| l.split(',').map(str::to_string).collect()).collect();
    Table { columns, rows }
}

/// Angle between two vectors [deg].
pub fn angle_deg(a: &nalgebra::Vector3<f64>, b: &nalgebra::Vector3<f64>) -> f64 {
    a.cross(b).norm().atan2(a.dot(b)).to_degrees()
}
