//! Onboard identification of an array drive's rate profile from its encoder.
//!
//! The coupling feedforward cancels the torque the moving array puts on the
//! bus, so it needs the drive's motion: the flight software knows what it
//! commanded, not how fast the drive really ramps and slews (firmware ramp
//! tables, clocks, load). Each move (from rest to rest: the driver queues a
//! target commanded during a move behind it) is fitted, from the encoder
//! samples between its start and target angles, by the trapezoidal profile
//! `theta(t) = b + dir P(t - t0 - tau; D, a, v)` with unknown acceleration
//! `a`, rate limit `v`, offset `b` and start delay `tau` (a queued move
//! starts at the true end of the one before, which the model only
//! predicts) by damped Gauss-Newton, and the fitted `(a, v)` with their
//! information `J^T J / sigma^2` (`b` and `tau` marginalised out) is added
//! to a running information estimate that starts from the nominal values
//! and forgets old moves slowly. A move too short to reach the rate limit
//! tells nothing about `v`: its information on `v` is zero, and `v` keeps
//! its earlier estimate.

use nalgebra::{Matrix2, Matrix4, Vector2, Vector4};

use crate::articulation::MoveProfile;

/// Encoder samples kept per move (10 Hz: 100 s of motion).
const WINDOW: usize = 1024;
/// Information kept from earlier moves per new move.
const FORGET: f64 = 0.98;
/// A sample this far past the move's target belongs to the next move [rad] (0.02 deg: a few encoder counts).
const PAST_TARGET_RAD: f64 = 3.5e-4;
/// Gauss-Newton iterations per fit at most.
const MAX_ITERATIONS: usize = 20;
/// Baseline of the encoder's rate estimate [s].
const RATE_BASELINE_S: f64 = 2.0;
/// Prior information, in moves' worth of a typical fit (relative 1 sigma of the nominal values).
const PRIOR_REL_SIGMA: f64 = 0.3;
/// A move's fit this many times above or below the current estimate is discarded: its window
/// caught another move's samples (a drive faster than its model already turning round on a queued
/// move), not a drive that changed by that much from one move to the next.
const IMPLAUSIBLE_FACTOR: f64 = 3.0;

/// One move being watched.
#[derive(Debug, Clone)]
struct Window {
    t0_s: f64,
    from_rad: f64,
    to_rad: f64,
    /// Samples `first..n` are the move's.
    first: usize,
    n: usize,
    t: [f64; WINDOW],
    theta: [f64; WINDOW],
}

impl Window {
    /// Keeps the samples that belong to the watched move: from the first
    /// one no longer short of its start angle (the true drive, slower than
    /// the model, still on the move before) up to the first one past its
    /// target (the true drive, faster, already on the next move), each by
    /// more than `PAST_TARGET_RAD`.
    fn keep_samples_of_its_move(&mut self) {
        let dir = (self.to_rad - self.from_rad).signum();
        let n = self.n.min(WINDOW);
        self.first = (0..n).find(|&k| dir * (self.theta[k] - self.from_rad) >= -PAST_TARGET_RAD).unwrap_or(n);
        self.n = (self.first..n).find(|&k| dir * (self.theta[k] - self.to_rad) > PAST_TARGET_RAD).unwrap_or(n);
    }

    /// First guess of the move's start after `t0_s` [s]: back from the
    /// first sample that left the start angle at acceleration `accel`.
    fn start_delay_s(&self, accel: f64) -> f64 {
        let dir = (self.to_rad - self.from_rad).signum();
        (self.first..self.n)
            .find(|&k| dir * (self.theta[k] - self.from_rad) > PAST_TARGET_RAD)
            .map_or(0.0, |k| (self.t[k] - (2.0 * dir * (self.theta[k] - self.from_rad) / accel.max(1e-9)).sqrt() - self.t0_s).max(0.0))
    }
}

/// The drive's identified profile parameters.
#[derive(Debug, Clone)]
pub struct DriveIdentifier {
    /// Current estimates [rad/s], [rad/s^2].
    pub rate_rad_s: f64,
    pub accel_rad_s2: f64,
    /// Moves fitted so far.
    pub moves_fitted: u64,
    /// Encoder measurement variance (quantisation and noise) [rad^2].
    sigma2: f64,
    info: Matrix2<f64>,
    info_x: Vector2<f64>,
    /// The move being watched (`n == usize::MAX`: none).
    window: Box<Window>,
}

impl DriveIdentifier {
    /// Starting from the nominal `rate`, `accel`; `encoder_sigma_rad` is the
    /// encoder's 1-sigma error (quantisation and noise).
    pub fn new(rate_rad_s: f64, accel_rad_s2: f64, encoder_sigma_rad: f64) -> Self {
        let p = Vector2::new(accel_rad_s2, rate_rad_s);
        let info = Matrix2::from_diagonal(&Vector2::new(1.0 / (PRIOR_REL_SIGMA * accel_rad_s2.max(1e-9)).powi(2), 1.0 / (PRIOR_REL_SIGMA * rate_rad_s).powi(2)));
        // The window is allocated here, once: the cycle allocates nothing.
        let window = Box::new(Window { t0_s: 0.0, from_rad: 0.0, to_rad: 0.0, first: 0, n: usize::MAX, t: [0.0; WINDOW], theta: [0.0; WINDOW] });
        DriveIdentifier { rate_rad_s, accel_rad_s2, moves_fitted: 0, sigma2: encoder_sigma_rad.powi(2).max(1e-16), info, info_x: info * p, window }
    }

    /// A move from rest from `from_rad` to `to_rad`, starting at `t0_s` as
    /// the flight software's model has it: at its command, or for a move
    /// queued behind another at the model's end of that one (the driver
    /// starts it at the true end). The watched move before is fitted first,
    /// on its own samples; each fit estimates the true start too.
    pub fn start(&mut self, t0_s: f64, from_rad: f64, to_rad: f64) {
        self.close();
        let w = &mut self.window;
        (w.t0_s, w.from_rad, w.to_rad, w.first, w.n) = (t0_s, from_rad, to_rad, 0, 0);
    }

    /// A move not to be fitted (a test move's leg): the watched move before
    /// is fitted, and none is watched until the next [`DriveIdentifier::start`].
    pub fn stop(&mut self) {
        self.close();
    }

    fn close(&mut self) {
        if self.window.n != usize::MAX {
            self.window.keep_samples_of_its_move();
            self.fit();
            self.window.n = usize::MAX;
        }
    }

    /// An encoder angle at `t_s`. A watched move whose predicted end (with
    /// the current estimates) lies a second behind is fitted.
    pub fn sample(&mut self, t_s: f64, angle_rad: f64) {
        let w = &mut self.window;
        if w.n == usize::MAX {
            return;
        }
        if w.n < WINDOW {
            w.t[w.n] = t_s;
            w.theta[w.n] = angle_rad;
            w.n += 1;
        }
        let end = w.t0_s + MoveProfile::new(0.0, w.from_rad, w.to_rad, self.rate_rad_s, self.accel_rad_s2).duration_s;
        if t_s > end + 1.0 {
            self.close();
        }
    }

    /// The watched move's profile for `p = (a, v, b, tau)`: acceleration
    /// `a`, rate limit `v` and start delay `tau` [s] (the offset `b` enters
    /// the residual), built once for all of its samples.
    fn profile(w: &Window, p: &Vector4<f64>) -> MoveProfile {
        MoveProfile::new(w.t0_s + p[3], w.from_rad, w.to_rad, p[1], p[0])
    }

    /// Residual of sample `k` of the watched move against a profile whose
    /// angle at the sample's time is `pos`, with offset `b` [rad].
    fn residual(w: &Window, pos: f64, b: f64, k: usize) -> f64 {
        w.theta[k] - (pos - w.from_rad + b)
    }

    /// Residual sum of squares of the watched move's samples.
    fn rss(w: &Window, p: &Vector4<f64>) -> f64 {
        let m = Self::profile(w, p);
        (w.first..w.n).map(|k| Self::residual(w, m.at(w.t[k]).0, p[2], k).powi(2)).sum()
    }

    /// Damped Gauss-Newton over `p = (a, v, b, tau)` (`v` held when
    /// `with_rate` is false; a step that raises the residual is halved):
    /// the fitted values, the residual sum of squares and `J^T J`.
    fn gauss_newton(w: &Window, mut p: Vector4<f64>, with_rate: bool) -> (Vector4<f64>, f64, Matrix4<f64>) {
        let mut rss = Self::rss(w, &p);
        let mut jtj = Matrix4::zeros();
        let h = Vector4::new(1e-4 * p[0], 1e-4 * p[1], 1e-6, 1e-3);
        for _ in 0..MAX_ITERATIONS {
            jtj = Matrix4::zeros();
            let mut jtr = Vector4::zeros();
            // The profiles at p and at each parameter's finite-difference step, with their offsets.
            let m = Self::profile(w, &p);
            let stepped: [(MoveProfile, f64); 4] = std::array::from_fn(|i| {
                let mut q = p;
                q[i] += h[i];
                (Self::profile(w, &q), q[2])
            });
            for k in w.first..w.n {
                let pos = m.at(w.t[k]).0;
                let r = Self::residual(w, pos, p[2], k);
                let mut j = Vector4::zeros();
                for (i, (mq, bq)) in stepped.iter().enumerate() {
                    if i == 1 && !with_rate {
                        continue;
                    }
                    // The offset's step (i = 2) leaves the profile as it is at p.
                    let pos_q = if i == 2 { pos } else { mq.at(w.t[k]).0 };
                    j[i] = -(Self::residual(w, pos_q, *bq, k) - r) / h[i];
                }
                jtj += j * j.transpose();
                jtr += j * r;
            }
            let mut m = jtj;
            if !with_rate {
                m[(1, 1)] = 1.0;
            }
            let Some(dx) = m.lu().solve(&jtr) else { break };
            let mut step = 1.0;
            let accepted = loop {
                let mut q = p + dx * step;
                (q[0], q[1]) = (q[0].max(1e-6), if with_rate { q[1].max(1e-6) } else { p[1] });
                let r1 = Self::rss(w, &q);
                if r1 <= rss {
                    (p, rss) = (q, r1);
                    break true;
                }
                step *= 0.5;
                if step < 1e-3 {
                    break false;
                }
            };
            if !accepted || (step * dx[0]).abs() < 1e-9 * p[0] && (step * dx[1]).abs() < 1e-9 * p[1] {
                break;
            }
        }
        (p, rss, jtj)
    }

    /// The move's fastest rate seen by the encoder [rad/s]: the largest
    /// slope over `RATE_BASELINE_S` (long enough to average the encoder's
    /// quantisation and the panel's ringing).
    fn peak_rate(w: &Window) -> f64 {
        let (mut best, n) = (0.0_f64, w.n);
        let mut j = w.first;
        for k in w.first..n {
            while j < n && w.t[j] - w.t[k] < RATE_BASELINE_S {
                j += 1;
            }
            if j == n {
                break;
            }
            best = best.max((w.theta[j] - w.theta[k]).abs() / (w.t[j] - w.t[k]));
        }
        best
    }

    /// Fits the watched move: as a triangle (the rate limit not reached:
    /// only `a` is seen) unless a trapezoid with a rate limit below the
    /// triangle's peak explains the samples clearly better (by 25 sigma^2).
    /// The trapezoid starts from the fastest rate the encoder saw, so a
    /// drive faster than its nominal is found as well as a slower one. A
    /// move that outlasted the window is not fitted.
    fn fit(&mut self) {
        let w = &*self.window;
        if !(8..WINDOW).contains(&(w.n - w.first)) || w.n >= WINDOW {
            return;
        }
        let d = (w.to_rad - w.from_rad).abs();
        let tau0 = w.start_delay_s(self.accel_rad_s2);
        let tri = Self::gauss_newton(w, Vector4::new(self.accel_rad_s2, f64::INFINITY, w.from_rad, tau0), false);
        let peak = (tri.0[0] * d).sqrt();
        let v0 = Self::peak_rate(w);
        let trap = if v0 > 0.0 && v0 < 0.999 * peak { Some(Self::gauss_newton(w, Vector4::new(self.accel_rad_s2, v0, w.from_rad, tau0), true)) } else { None };
        let ((p, rss, jtj), use_trap) = match trap {
            Some(t) if t.0[1] < peak && tri.1 - t.1 > 25.0 * self.sigma2 => (t, true),
            _ => (tri, false),
        };
        let (a, v) = (p[0], p[1]);
        let implausible = |x: f64, now: f64| x > IMPLAUSIBLE_FACTOR * now || x * IMPLAUSIBLE_FACTOR < now;
        if implausible(a, self.accel_rad_s2) || (use_trap && implausible(v, self.rate_rad_s)) {
            return;
        }
        // The encoder's noise alone would leave a residual of sigma^2 per
        // sample; what the ideal profile does not explain (gear compliance,
        // the panels' ringing, the microsteps) widens the fit's uncertainty
        // by the reduced chi-square, so a poorly explained move weighs less.
        let dof = (w.n - w.first).saturating_sub(if use_trap { 4 } else { 3 }).max(1) as f64;
        let widen = (rss / (dof * self.sigma2)).max(1.0);
        // Information on (a, v) with the offset and the start delay marginalised out.
        let i_av = jtj.fixed_view::<2, 2>(0, 0).into_owned();
        let c = jtj.fixed_view::<2, 2>(0, 2).into_owned();
        let dd = jtj.fixed_view::<2, 2>(2, 2).into_owned();
        let Some(dd_inv) = dd.try_inverse() else { return };
        let i_m = (i_av - c * dd_inv * c.transpose()) / (self.sigma2 * widen);
        let i_m = (i_m + i_m.transpose()) * 0.5;
        self.info = self.info * FORGET + i_m;
        self.info_x = self.info_x * FORGET + i_m * Vector2::new(a, if use_trap { v } else { 0.0 });
        if let Some(p) = self.info.cholesky().map(|c| c.solve(&self.info_x)) {
            self.accel_rad_s2 = p[0].max(1e-6);
            self.rate_rad_s = p[1].max(1e-6);
            self.moves_fitted += 1;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Moves of a drive 10 % faster in acceleration and 8.5 % in rate than
    /// nominal, sampled by a 14-bit encoder at 10 Hz: the estimates converge
    /// to the truth; short moves (that never reach the rate) leave the rate alone.
    #[test]
    fn converges_to_the_true_profile() {
        let deg = std::f64::consts::PI / 180.0;
        let (a_true, v_true) = (1.1 * deg, 2.17 * deg);
        let q = std::f64::consts::TAU / 16384.0;
        let mut id = DriveIdentifier::new(2.0 * deg, 1.0 * deg, q / 12f64.sqrt());
        let mut theta = 0.0;
        let mut t0 = 0.0;
        for k in 0..40 {
            // Alternate 4 deg steps with a 30 deg move every tenth.
            let d = if k % 10 == 9 { 30.0 * deg } else { 4.0 * deg };
            let m = MoveProfile::new(t0, theta, theta + d, v_true, a_true);
            id.start(t0, theta, theta + d);
            let mut t = t0;
            while t < t0 + m.duration_s + 3.0 {
                id.sample(t, (m.at(t).0 / q).round() * q);
                t += 0.1;
            }
            theta += d;
            t0 = t + 5.0;
        }
        assert!(id.moves_fitted >= 38, "{}", id.moves_fitted);
        assert!((id.accel_rad_s2 / a_true - 1.0).abs() < 0.01, "accel {}", id.accel_rad_s2 / deg);
        assert!((id.rate_rad_s / v_true - 1.0).abs() < 0.01, "rate {}", id.rate_rad_s / deg);
    }

    /// A drive 25 % faster or slower than nominal whose rate the short
    /// steps never reach: after many steps (the acceleration learnt), one
    /// long move reveals the rate, and that move does not corrupt the
    /// acceleration (it used to be fitted as a slow triangle).
    #[test]
    fn one_long_move_reveals_a_faster_or_slower_rate() {
        let deg = std::f64::consts::PI / 180.0;
        let q = std::f64::consts::TAU / 16384.0;
        for v_factor in [1.25, 0.75] {
            let (a_true, v_true) = (1.1 * deg, v_factor * 2.0 * deg);
            let mut id = DriveIdentifier::new(2.0 * deg, 1.0 * deg, q / 12f64.sqrt());
            let (mut theta, mut t0) = (0.0, 0.0);
            for k in 0..60 {
                let d = if k == 50 { 42.7 * deg } else { 4.0 * deg };
                let m = MoveProfile::new(t0, theta, theta + d, v_true, a_true);
                id.start(t0, theta, theta + d);
                let mut t = t0;
                while t < t0 + m.duration_s + 10.0 {
                    id.sample(t, (m.at(t).0 / q).round() * q);
                    t += 0.1;
                }
                theta += d;
                t0 = t + 5.0;
            }
            assert!((id.accel_rad_s2 / a_true - 1.0).abs() < 0.01, "x{v_factor}: accel {}", id.accel_rad_s2 / deg);
            assert!((id.rate_rad_s / v_true - 1.0).abs() < 0.01, "x{v_factor}: rate {}", id.rate_rad_s / deg);
        }
    }

    /// Queued moves back to back (each commanded while the one before runs,
    /// as when the arrays catch up after a slew), the true drive 25 %
    /// faster or slower than the model: the driver starts each at the true
    /// end of the one before, the flight software at its model's end. Each
    /// is fitted on its own samples with its start estimated, and the
    /// estimates converge.
    #[test]
    fn queued_moves_back_to_back_converge() {
        let deg = std::f64::consts::PI / 180.0;
        let q = std::f64::consts::TAU / 16384.0;
        for v_factor in [1.25, 0.75] {
            let (a_true, v_true) = (1.1 * deg, v_factor * 2.0 * deg);
            let mut id = DriveIdentifier::new(2.0 * deg, 1.0 * deg, q / 12f64.sqrt());
            let (mut theta, mut t_true, mut t_fsw) = (0.0, 0.0, 0.0);
            for _ in 0..10 {
                let sizes = [12.0 * deg, 6.0 * deg, 9.0 * deg, 15.0 * deg];
                let mut t = t_true;
                for (k, d) in sizes.iter().enumerate() {
                    let m = MoveProfile::new(t_true, theta, theta + d, v_true, a_true);
                    if k == 0 {
                        t_fsw = t_true;
                    }
                    id.start(t_fsw, theta, theta + d);
                    let model_end = t_fsw + MoveProfile::new(0.0, theta, theta + d, id.rate_rad_s, id.accel_rad_s2).duration_s;
                    // Samples until both the truth and the model have ended this move.
                    while t < m.end_s().max(model_end) {
                        let angle = if t < m.end_s() { m.at(t).0 } else {
                            // the true drive already on the next move
                            let next = MoveProfile::new(m.end_s(), theta + d, theta + d + sizes[(k + 1) % 4], v_true, a_true);
                            if k + 1 < sizes.len() { next.at(t).0 } else { theta + d }
                        };
                        id.sample(t, (angle / q).round() * q);
                        t += 0.1;
                    }
                    theta += d;
                    t_true = m.end_s();
                    t_fsw = model_end;
                }
                // at rest a while after each burst
                let end = t + 20.0;
                while t < end {
                    id.sample(t, (theta / q).round() * q);
                    t += 0.1;
                }
                t_true = t;
            }
            assert!((id.accel_rad_s2 / a_true - 1.0).abs() < 0.03, "x{v_factor}: accel {}", id.accel_rad_s2 / deg);
            assert!((id.rate_rad_s / v_true - 1.0).abs() < 0.03, "x{v_factor}: rate {}", id.rate_rad_s / deg);
        }
    }
}
