//! The multi-rate clock: every component runs at its own period, an integer
//! multiple of the base (dynamics) step, on an integer-nanosecond time line.

use heliotrope_model::config::{show, Problems};

/// Nanoseconds per second.
pub const NS_PER_S: i64 = 1_000_000_000;

/// Converts a rate [Hz] to a period [ns], recording a problem (with `path`)
/// unless the period is a whole number of nanoseconds and a positive multiple
/// of `base_ns`.
pub fn period_ns(rate_hz: f64, base_ns: i64, path: &str, errs: &mut Problems) -> Option<i64> {
    if !(rate_hz.is_finite() && rate_hz > 0.0) {
        errs.push(path, format!("must be a positive rate in Hz, found {}", show(rate_hz)));
        return None;
    }
    let period = NS_PER_S as f64 / rate_hz;
    let ns = period.round() as i64;
    if (period - ns as f64).abs() > 1e-6 || ns <= 0 {
        errs.push(path, format!("{} Hz is not a whole number of nanoseconds per sample", show(rate_hz)));
        return None;
    }
    if ns % base_ns != 0 {
        errs.push(path, format!("period {} s is not a multiple of the base step {} s", ns as f64 / NS_PER_S as f64, base_ns as f64 / NS_PER_S as f64));
        return None;
    }
    Some(ns)
}

/// True when a component of period `period_ns` runs at time `t_ns`.
#[inline]
pub fn due(t_ns: i64, period_ns: i64) -> bool {
    t_ns % period_ns == 0
}

/// When a long loop reports progress (and so gives Ctrl-C a chance): every
/// `every_steps` steps but not sooner than [`Pacer::WALL_MIN_S`] after the
/// last report, and at least every [`Pacer::WALL_S`] of wall time however
/// slow each step is. (Each report takes the Python interpreter's lock,
/// which a thread importing the output writers meanwhile holds for up to its
/// 5 ms switch interval: a fast loop reporting every simulated minute waited
/// on it up to a hundred times a second.)
#[derive(Debug)]
pub struct Pacer {
    every_steps: i64,
    last: std::time::Instant,
}

impl Pacer {
    /// Longest wall time between two reports [s].
    pub const WALL_S: f64 = 0.2;
    /// Shortest wall time between two reports [s].
    pub const WALL_MIN_S: f64 = 0.05;

    pub fn new(every_steps: i64) -> Self {
        Pacer { every_steps: every_steps.max(1), last: std::time::Instant::now() }
    }

    /// True when step `step` should report.
    pub fn due(&mut self, step: i64) -> bool {
        self.due_at(step, std::time::Instant::now())
    }

    /// [`Self::due`] with the wall clock reading `now`.
    fn due_at(&mut self, step: i64, now: std::time::Instant) -> bool {
        let since = now.saturating_duration_since(self.last).as_secs_f64();
        let due = (step % self.every_steps == 0 && since >= Self::WALL_MIN_S) || since >= Self::WALL_S;
        if due {
            self.last = now;
        }
        due
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reports_are_paced_in_wall_time() {
        let mut p = Pacer::new(10);
        let t0 = p.last;
        let at = |s: f64| t0 + std::time::Duration::from_secs_f64(s);
        // Within WALL_MIN_S of the last report a due step waits...
        assert!(!(0..100).any(|s| p.due_at(s, at(0.01))));
        // ...after it the next due step reports, the steps between do not...
        assert!(!p.due_at(101, at(Pacer::WALL_MIN_S)) && p.due_at(110, at(Pacer::WALL_MIN_S)));
        assert!(!p.due_at(120, at(Pacer::WALL_MIN_S + 0.01)));
        // ...and WALL_S after the last report any step reports.
        assert!(!p.due_at(121, at(Pacer::WALL_MIN_S + Pacer::WALL_S - 0.01)) && p.due_at(121, at(Pacer::WALL_MIN_S + Pacer::WALL_S)));
    }

    #[test]
    fn periods_must_be_multiples_of_the_base() {
        let mut errs = Problems::default();
        let base = 100_000_000; // 0.1 s
        assert_eq!(period_ns(10.0, base, "fsw.rate_hz", &mut errs), Some(base));
        assert_eq!(period_ns(1.0, base, "x", &mut errs), Some(NS_PER_S));
        assert!(errs.is_empty());
        assert_eq!(period_ns(3.0, base, "star_tracker.rate_hz", &mut errs), None);
        assert_eq!(period_ns(20.0, base, "gyro.rate_hz", &mut errs), None);
        assert_eq!(period_ns(-1.0, base, "gps.rate_hz", &mut errs), None);
        let msg = format!("{:?}", errs);
        assert!(msg.contains("star_tracker.rate_hz") && msg.contains("gyro.rate_hz") && msg.contains("gps.rate_hz"), "{msg}");
    }
}
