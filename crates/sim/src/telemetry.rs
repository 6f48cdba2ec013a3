//! Columnar telemetry: one `Vec<f64>` per named channel, preallocated (for
//! the whole run, or for one chunk when the run streams its telemetry) so
//! recording never allocates.

/// Recorded channels, SI units unless the name says otherwise.
#[derive(Debug, Clone, Default)]
pub struct Telemetry {
    pub names: Vec<String>,
    pub columns: Vec<Vec<f64>>,
}

impl Telemetry {
    /// Channels `names`, room for `capacity` samples.
    pub fn new<S: AsRef<str>>(names: &[S], capacity: usize) -> Self {
        Telemetry { names: names.iter().map(|n| n.as_ref().to_string()).collect(), columns: names.iter().map(|_| Vec::with_capacity(capacity)).collect() }
    }

    /// Appends one sample; `row` is in channel order.
    pub fn record(&mut self, row: &[f64]) {
        debug_assert_eq!(row.len(), self.columns.len());
        for (c, x) in self.columns.iter_mut().zip(row) {
            c.push(*x);
        }
    }

    /// Drops every sample, keeping the channels and the room.
    pub fn clear(&mut self) {
        self.columns.iter_mut().for_each(Vec::clear);
    }

    pub fn len(&self) -> usize {
        self.columns.first().map_or(0, Vec::len)
    }

    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// The channel called `name`.
    pub fn column(&self, name: &str) -> Option<&[f64]> {
        self.names.iter().position(|n| n == name).map(|i| self.columns[i].as_slice())
    }
}

/// The `p`-th percentile (0..100) of `values` by linear interpolation between
/// order statistics (numpy's default); NaN when empty.
pub fn percentile(values: &mut [f64], p: f64) -> f64 {
    if values.is_empty() {
        return f64::NAN;
    }
    values.sort_by(f64::total_cmp);
    let pos = p / 100.0 * (values.len() - 1) as f64;
    let (lo, hi) = (pos.floor() as usize, pos.ceil() as usize);
    values[lo] + (values[hi] - values[lo]) * (pos - lo as f64)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn percentile_matches_numpy_linear() {
        let mut v = vec![5.0, 1.0, 4.0, 2.0, 3.0];
        assert_eq!(percentile(&mut v, 50.0), 3.0);
        assert!((percentile(&mut v, 95.45) - 4.818).abs() < 1e-12);
        assert!(percentile(&mut [], 50.0).is_nan());
    }

    #[test]
    fn columns_are_recorded_in_order() {
        let mut t = Telemetry::new(&["t_s", "x"], 4);
        t.record(&[0.0, 1.0]);
        t.record(&[1.0, 2.0]);
        assert_eq!(t.column("x"), Some(&[1.0, 2.0][..]));
        assert_eq!(t.len(), 2);
        t.clear();
        assert!(t.is_empty() && t.columns[0].capacity() >= 4);
    }
}
