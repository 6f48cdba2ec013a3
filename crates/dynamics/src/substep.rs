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
//! 2. [`FastJoints::integrate`] sub-steps the fast joints (`n_sub` equal
//!    steps of the trapezoidal rule, below) under their own torques
//!    `tau(t, theta, theta_dot)` (springs, drives, friction), joints not in
//!    the fast set moving with a given acceleration;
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
//!
//! **The sub-step** is the trapezoidal rule (Newmark's average acceleration,
//! the structural-dynamics integrator), linearly implicit: with `f(t, q, v)
//! = g + tau(t, q, v)` and the torques' stiffness `K = -d tau / d q` and
//! damping `C = -d tau / d v` (diagonal, given per step),
//! `(S + h/2 C + h^2/4 K) (v1 - v0) = h/2 (f(t0, q0, v0) + f(t1, q0 + h v0, v0))`,
//! `q1 = q0 + h/2 (v0 + v1)`. For a linear system it is the exact
//! trapezoidal rule: unconditionally stable and without numerical damping
//! (a 1 % damped panel mode keeps its damping), its period lengthened by
//! `(omega h)^2 / 12`. Stiff modes the step does not resolve (a stepper's
//! chain mode, tens of rad/s, damped by its driver) stay bounded and damped
//! by their own damping; the caller resolves the modes that matter.

use heliotrope_model::linalg::spd_inverse;

use crate::forward::{DynamicsError, JointCoupling};

/// The fast-joint sub-system of one base step, with preallocated scratch.
#[derive(Debug, Clone, Default)]
pub struct FastJoints {
    /// Joint indices sub-stepped this base step.
    fast: Vec<usize>,
    /// The other joints' indices, ascending.
    others: Vec<usize>,
    /// `S_FF`, row-major.
    s_ff: Vec<f64>,
    /// `S_FF^-1` after [`Self::freeze`], then the implicit matrix's inverse.
    m_inv: Vec<f64>,
    /// `h_F - S_FP theta_ddot_P`.
    g: Vec<f64>,
    chol: Vec<f64>,
    x: Vec<f64>,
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

    /// `S_FF^-1` of the frozen sub-system, row-major (after [`Self::freeze`], before [`Self::integrate`]).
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
        self.others.clear();
        self.others.extend((0..n).filter(|j| !fast.contains(j)));
        for v in [&mut self.g, &mut self.x, &mut self.tmp, &mut self.tau, &mut self.acc] {
            v.resize(2 * nf, 0.0);
        }
        self.chol.resize(nf * nf, 0.0);
        self.m_inv.resize(nf * nf, 0.0);
        self.s_ff.resize(nf * nf, 0.0);
        for (a, &i) in fast.iter().enumerate() {
            let mut g = c.h[i];
            for &j in &self.others {
                g -= c.s[i * n + j] * theta_ddot_other[j];
            }
            self.g[a] = g;
            for (b, &j) in fast.iter().enumerate() {
                self.s_ff[a * nf + b] = c.s[i * n + j];
            }
        }
        self.chol.copy_from_slice(&self.s_ff);
        spd_inverse(&mut self.chol, &mut self.m_inv, nf).then_some(()).ok_or(DynamicsError::SingularMassMatrix)
    }

    /// Sub-steps the fast joints from `theta0`, `theta_dot0` (fast-joint
    /// order) over `h_s` in `n_sub` trapezoidal steps. `torque(t, theta,
    /// theta_dot, out, own)` writes each fast joint's own torque at `t` seconds
    /// into the step, `own` true at the integration's own states (each
    /// sub-step's start) and false at the trapezoidal predictor `(q0 + h v0,
    /// v0)`, which is no state of the motion; `stiffness` and `damping` are its slopes
    /// `-d tau / d theta`, `-d tau / d theta_dot` (fast-joint order, >= 0).
    /// Writes each joint's motion into `out`. `Err` if the implicit matrix
    /// is not positive definite.
    #[allow(clippy::too_many_arguments)]
    pub fn integrate(
        &mut self,
        theta0: &[f64],
        theta_dot0: &[f64],
        h_s: f64,
        n_sub: usize,
        stiffness: &[f64],
        damping: &[f64],
        torque: &mut impl FnMut(f64, &[f64], &[f64], &mut [f64], bool),
        out: &mut [JointMotion],
    ) -> Result<(), DynamicsError> {
        let nf = self.fast.len();
        if nf == 0 {
            return Ok(());
        }
        let n_sub = n_sub.max(1);
        let dt = h_s / n_sub as f64;
        // A = S + dt/2 C + dt^2/4 K, inverted once for the step.
        for a in 0..nf {
            for b in 0..nf {
                self.chol[a * nf + b] = self.s_ff[a * nf + b] + if a == b { 0.5 * dt * damping[a] + 0.25 * dt * dt * stiffness[a] } else { 0.0 };
            }
        }
        if !spd_inverse(&mut self.chol, &mut self.m_inv, nf) {
            return Err(DynamicsError::SingularMassMatrix);
        }
        let (q, v) = self.x.split_at_mut(nf);
        let v = &mut v[..nf];
        let (tau, acc, tmp, g, m_inv) = (&mut self.tau[..nf], &mut self.acc[..nf], &mut self.tmp[..nf], &self.g[..nf], &self.m_inv[..nf * nf]);
        q.copy_from_slice(theta0);
        v.copy_from_slice(theta_dot0);
        for step in 0..n_sub {
            let t0 = step as f64 * dt;
            torque(t0, q, v, tau, true);
            for a in 0..nf {
                acc[a] = 2.0 * g[a] + tau[a];
                tmp[a] = q[a] + dt * v[a];
            }
            torque(t0 + dt, tmp, v, tau, false);
            for (x, t) in acc.iter_mut().zip(tau.iter()) {
                *x += t;
            }
            for (a, row) in m_inv.chunks_exact(nf).enumerate() {
                let dv: f64 = 0.5 * dt * row.iter().zip(acc.iter()).map(|(m, x)| m * x).sum::<f64>();
                q[a] += dt * (v[a] + 0.5 * dv);
                v[a] += dv;
            }
        }
        for a in 0..nf {
            out[a] = JointMotion::fit(theta0[a], theta_dot0[a], self.x[a], self.x[nf + a], h_s);
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn own_states_are_the_sub_steps_starts() {
        // One joint on a spring: the torque is asked at each sub-step's own
        // state, then at its predictor (the same rate, the angle advanced).
        let c = JointCoupling { s: vec![2.0], h: vec![0.0], ..Default::default() };
        let mut fj = FastJoints::default();
        fj.freeze(&c, &[0], &[0.0]).unwrap();
        let (k, n_sub, h) = (50.0, 4, 0.1);
        let mut calls = Vec::new();
        let mut torque = |t: f64, q: &[f64], v: &[f64], out: &mut [f64], own: bool| {
            calls.push((t, q[0], v[0], own));
            out[0] = -k * q[0];
        };
        let mut out = [JointMotion::default()];
        fj.integrate(&[0.01], &[0.0], h, n_sub, &[k], &[0.0], &mut torque, &mut out).unwrap();
        assert_eq!(calls.len(), 2 * n_sub);
        let dt = h / n_sub as f64;
        for (i, pair) in calls.chunks(2).enumerate() {
            let ((t0, q0, v0, own0), (t1, q1, v1, own1)) = (pair[0], pair[1]);
            assert!(own0 && !own1);
            assert!((t0 - i as f64 * dt).abs() < 1e-15 && (t1 - t0 - dt).abs() < 1e-15);
            assert!(v1 == v0 && (q1 - (q0 + dt * v0)).abs() < 1e-18);
        }
        // The next own state is where the sub-step ended.
        assert!(calls[2].1 != calls[0].1 && calls[2].3);
    }

    #[test]
    fn the_fit_reproduces_the_increments() {
        let (t0, v0, t1, v1, h) = (0.3, -0.02, 0.301, 0.05, 0.1);
        let m = JointMotion::fit(t0, v0, t1, v1, h);
        // Integrate theta_ddot = a + b t exactly.
        let v = v0 + m.a * h + 0.5 * m.b * h * h;
        let th = t0 + v0 * h + 0.5 * m.a * h * h + m.b * h * h * h / 6.0;
        assert!((v - v1).abs() < 1e-15 && (th - t1).abs() < 1e-15);
    }
}
