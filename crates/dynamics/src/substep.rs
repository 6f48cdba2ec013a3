//! Multirate integration of stiff joints: the joint states are sub-stepped
//! alone over one base step, against the rest of the craft frozen at the
//! step's start, then the whole multibody takes the base step with those
//! joints' motion prescribed.
//!
//! A stepper drive's holding mode (tens of rad/s) or a flexible panel's
//! first mode (1-5 Hz) needs steps of milliseconds, the bus attitude under
//! the controller a tenth of a second. Over one base step `h` the coupling
//! seen by the joints changes little (it depends on the joint angles and the
//! bus rate, which move by a fraction of a degree), so:
//! 1. [`crate::Multibody::joint_coupling`] gives `S theta_ddot = h_j + tau`
//!    with the bus free; `S` and `h_j` are frozen over the step;
//! 2. [`FastJoints::integrate`] sub-steps the fast joints (classical RK4,
//!    `n_sub` equal steps) under their own torques `tau(t, theta, theta_dot)`
//!    (springs, drives, friction), joints not in the fast set moving with a
//!    given acceleration;
//! 3. the joint motion over the step is summarised as the linear
//!    acceleration `theta_ddot(t) = a + b t` that reproduces its angle and
//!    rate increments exactly; the base RK4 step with those prescribed
//!    accelerations (integrated exactly: RK4 is exact for a linear
//!    derivative) hands the bus the joints' true momentum exchange over the
//!    step and their true displacement, so the bus state at every base step
//!    matches a fine integration of the coupled system up to the change of
//!    the frozen coupling within the step.
//!
//! What is not resolved is the bus motion *within* a base step at the fast
//! joints' frequencies; sensors sample at base steps (a rate-integrating
//! gyro sees the attitude increment, which is right).

use crate::forward::{DynamicsError, JointCoupling};

/// The fast-joint sub-system of one base step, with preallocated scratch.
#[derive(Debug, Clone, Default)]
pub struct FastJoints {
    /// Joint indices sub-stepped this base step.
    fast: Vec<usize>,
    /// `S_FF^-1`, row-major.
    m_inv: Vec<f64>,
    /// `h_F - S_FP theta_ddot_P`.
    g: Vec<f64>,
    chol: Vec<f64>,
    x: Vec<f64>,
    k: [Vec<f64>; 4],
    tmp: Vec<f64>,
    tau: Vec<f64>,
    acc: Vec<f64>,
}

/// One fast joint's motion over the base step.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct JointMotion {
    pub theta_rad: f64,
    pub theta_dot_rad_s: f64,
    /// `theta_ddot(t) = a + b t` over the step (t from its start) [rad/s^2, rad/s^3].
    pub a: f64,
    pub b: f64,
}

impl JointMotion {
    /// The linear acceleration reproducing the increments from `(theta0, theta_dot0)` over `h`.
    pub fn fit(theta0: f64, theta_dot0: f64, theta1: f64, theta_dot1: f64, h: f64) -> Self {
        let dv = theta_dot1 - theta_dot0;
        let d = theta1 - theta0 - theta_dot0 * h;
        let b = 12.0 * (0.5 * dv * h - d) / (h * h * h);
        JointMotion { theta_rad: theta1, theta_dot_rad_s: theta_dot1, a: dv / h - 0.5 * b * h, b }
    }

    pub fn theta_ddot_at(&self, t_s: f64) -> f64 {
        self.a + self.b * t_s
    }
}

impl FastJoints {
    /// The fast joints of this step.
    pub fn joints(&self) -> &[usize] {
        &self.fast
    }

    /// `S_FF^-1` of the frozen sub-system, row-major (after [`Self::freeze`]).
    pub fn inertia_inverse(&self) -> &[f64] {
        &self.m_inv
    }

    /// Freezes the sub-system for the joints `fast` from `c`; every other
    /// joint `j` moves with `theta_ddot_other[j]` [rad/s^2].
    pub fn freeze(&mut self, c: &JointCoupling, fast: &[usize], theta_ddot_other: &[f64]) -> Result<(), DynamicsError> {
        let n = c.h.len();
        let nf = fast.len();
        self.fast.clear();
        self.fast.extend_from_slice(fast);
        for v in [&mut self.g, &mut self.x, &mut self.tmp, &mut self.tau, &mut self.acc] {
            v.resize(2 * nf, 0.0);
        }
        for k in self.k.iter_mut() {
            k.resize(2 * nf, 0.0);
        }
        self.chol.resize(nf * nf, 0.0);
        self.m_inv.resize(nf * nf, 0.0);
        for (a, &i) in fast.iter().enumerate() {
            let mut g = c.h[i];
            for j in 0..n {
                if !fast.contains(&j) {
                    g -= c.s[i * n + j] * theta_ddot_other[j];
                }
            }
            self.g[a] = g;
            for (b, &j) in fast.iter().enumerate() {
                self.chol[a * nf + b] = c.s[i * n + j];
            }
        }
        invert_spd(&mut self.chol, &mut self.m_inv, nf).then_some(()).ok_or(DynamicsError::SingularMassMatrix)
    }

    /// Sub-steps the fast joints from `theta0`, `theta_dot0` (fast-joint
    /// order) over `h_s` in `n_sub` RK4 steps. `torque(t, theta, theta_dot, out)`
    /// writes each fast joint's own torque at `t` seconds into the step.
    /// Writes each joint's motion into `out` (fast-joint order).
    pub fn integrate(&mut self, theta0: &[f64], theta_dot0: &[f64], h_s: f64, n_sub: usize, torque: &mut dyn FnMut(f64, &[f64], &[f64], &mut [f64]), out: &mut [JointMotion]) {
        let nf = self.fast.len();
        if nf == 0 {
            return;
        }
        self.x[..nf].copy_from_slice(theta0);
        self.x[nf..].copy_from_slice(theta_dot0);
        let dt = h_s / n_sub.max(1) as f64;
        for step in 0..n_sub.max(1) {
            let t0 = step as f64 * dt;
            self.rhs(t0, torque, 0);
            self.stage_state(0, 0.5 * dt);
            self.rhs(t0 + 0.5 * dt, torque, 1);
            self.stage_state(1, 0.5 * dt);
            self.rhs(t0 + 0.5 * dt, torque, 2);
            self.stage_state(2, dt);
            self.rhs(t0 + dt, torque, 3);
            let [k1, k2, k3, k4] = &self.k;
            for i in 0..2 * nf {
                self.x[i] += dt / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
            }
        }
        for a in 0..nf {
            out[a] = JointMotion::fit(theta0[a], theta_dot0[a], self.x[a], self.x[nf + a], h_s);
        }
    }

    /// `tmp = x + c k_stage`.
    fn stage_state(&mut self, stage: usize, c: f64) {
        for i in 0..self.x.len() {
            self.tmp[i] = self.x[i] + c * self.k[stage][i];
        }
    }

    /// `k_stage = f(t, tmp)` (the first stage reads `x`).
    fn rhs(&mut self, t: f64, torque: &mut dyn FnMut(f64, &[f64], &[f64], &mut [f64]), stage: usize) {
        let nf = self.fast.len();
        if stage == 0 {
            self.tmp.copy_from_slice(&self.x);
        }
        let (theta, theta_dot) = self.tmp.split_at(nf);
        torque(t, theta, theta_dot, &mut self.tau[..nf]);
        for a in 0..nf {
            self.acc[a] = self.g[a] + self.tau[a];
        }
        let k = &mut self.k[stage];
        for a in 0..nf {
            k[a] = self.tmp[nf + a];
            k[nf + a] = (0..nf).map(|b| self.m_inv[a * nf + b] * self.acc[b]).sum();
        }
    }
}

/// Inverts the SPD `a` (row-major n x n, destroyed) into `inv`; false if not positive definite.
fn invert_spd(a: &mut [f64], inv: &mut [f64], n: usize) -> bool {
    // Cholesky a = L L^T in the lower triangle.
    for j in 0..n {
        let mut d = a[j * n + j];
        for p in 0..j {
            d -= a[j * n + p] * a[j * n + p];
        }
        if !(d > 0.0) {
            return false;
        }
        let d = d.sqrt();
        a[j * n + j] = d;
        for i in j + 1..n {
            let mut s = a[i * n + j];
            for p in 0..j {
                s -= a[i * n + p] * a[j * n + p];
            }
            a[i * n + j] = s / d;
        }
    }
    // Column by column: solve L L^T x = e_c.
    for c in 0..n {
        for i in 0..n {
            let mut s = if i == c { 1.0 } else { 0.0 };
            for p in 0..i {
                s -= a[i * n + p] * inv[p * n + c];
            }
            inv[i * n + c] = s / a[i * n + i];
        }
        for i in (0..n).rev() {
            let mut s = inv[i * n + c];
            for p in i + 1..n {
                s -= a[p * n + i] * inv[p * n + c];
            }
            inv[i * n + c] = s / a[i * n + i];
        }
    }
    true
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_fit_reproduces_the_increments() {
        let (t0, v0, t1, v1, h) = (0.3, -0.02, 0.301, 0.05, 0.1);
        let m = JointMotion::fit(t0, v0, t1, v1, h);
        // Integrate theta_ddot = a + b t exactly.
        let v = v0 + m.a * h + 0.5 * m.b * h * h;
        let th = t0 + v0 * h + 0.5 * m.a * h * h + m.b * h * h * h / 6.0;
        assert!((v - v1).abs() < 1e-15 && (th - t1).abs() < 1e-15);
    }

    #[test]
    fn spd_inverse() {
        let m = [4.0, 1.0, 0.5, 1.0, 3.0, 0.2, 0.5, 0.2, 2.0];
        let mut a = m;
        let mut inv = [0.0; 9];
        assert!(invert_spd(&mut a, &mut inv, 3));
        for r in 0..3 {
            for c in 0..3 {
                let p: f64 = (0..3).map(|k| m[r * 3 + k] * inv[k * 3 + c]).sum();
                assert!((p - if r == c { 1.0 } else { 0.0 }).abs() < 1e-14);
            }
        }
    }
}
