//! Onboard estimate of how much heavier (or lighter) each array really is
//! than the nominal model says, from the momentum balance.
//!
//! The coupling feedforward cancels the torque a moving array puts on the
//! bus with the nominal model's coupling `c_j` (the system momentum per unit
//! joint rate). Ground-measured mass properties of deployables are uncertain
//! by 10-20 %, and the feedforward inherits that error. The momentum the
//! flight software can compute from its measurements,
//! `H_nom = I_sys omega + sum_j c_j theta_dot_j + h_wheels` (gyro, drive
//! model, tachometers), differs from the truth's by `sum_j eps_j c_j
//! theta_dot_j` when the true coupling is `(1 + eps_j) c_j`; the truth's is
//! conserved in inertial space (`dH/dt + omega x H = tau_ext`). Over a
//! window that opens as a move starts and closes two seconds after the
//! last one ends, `y(t) = H_nom(t) - H_nom(t0) + int (omega x H_nom -
//! tau_known) dt = d - sum_j eps_j c_j theta_dot_j(t)` up to gyro noise and
//! the unknown external torque (micro-newton metres against a coupling
//! momentum of milli-newton-metre-seconds), with an unknown constant `d` per
//! window (the momentum error at its start: the noise of one gyro sample
//! would otherwise enter every equation of the window). Each window's
//! least-squares equations, with `d` eliminated (every quantity centred on
//! its window mean: the samples at rest after the move pin `d`), are added to
//! a running information estimate of `eps` (forgetting old windows slowly,
//! starting from zero with a prior), and the feedforward scales each array's
//! coupling by `1 + eps_j`.

use heliotrope_model::linalg::spd_solve_in_place;
use nalgebra::Vector3;

/// Information kept from earlier windows per new window.
const FORGET: f64 = 0.995;
/// Prior (1 sigma) on the error common to all arrays (a deployable's mass
/// properties are known to tens of per cent) and on each array's departure
/// from it (arrays built alike err alike): with both arrays stepping
/// together the difference is barely observable, and this keeps it bounded.
const PRIOR_COMMON_SIGMA: f64 = 0.3;
const PRIOR_DIFFERENCE_SIGMA: f64 = 0.05;
/// A window whose reference rate (what guidance asks of the bus) changes by
/// more than this is dropped [rad/s] (0.05 deg/s: a slew, where the nominal
/// inertia's own error `dI omega` would enter the balance; while tracking a
/// target the reference changes by thousandths of a degree per second).
const RATE_CHANGE_MAX_RAD_S: f64 = 8.7e-4;
/// A drive model this far from its encoder spoils the window [rad] (0.1 deg:
/// a 5 % rate error shows within a few seconds of a move, while the
/// encoder's quantisation and the tracker's lag stay below 0.03 deg).
pub const MODEL_TRACKING_RAD: f64 = 1.75e-3;
/// A window closes this long after the last move ends [s] (and at most this long in all).
const TAIL_S: f64 = 2.0;
const WINDOW_MAX_S: f64 = 60.0;
/// Limits of the estimate: the coupling is scaled by at most 2 and at least 0.5.
const EPS_MAX: f64 = 1.0;
const EPS_MIN: f64 = -0.5;

#[derive(Debug, Clone)]
struct Window {
    t0_ns: i64,
    last_ns: i64,
    last_moving_ns: i64,
    h0: Vector3<f64>,
    omega_ref0: Vector3<f64>,
    integral: Vector3<f64>,
    last_rate: Vector3<f64>,
    /// The bus rate left the gate: the window is not used.
    spoilt: bool,
}

/// The running estimate of each array's coupling error.
#[derive(Debug, Clone)]
pub struct CouplingEstimator {
    /// `eps_j`: the feedforward scales array j's coupling by `1 + eps_j`.
    pub eps: Vec<f64>,
    /// Windows folded in so far.
    pub windows: u64,
    /// Gyro rate noise over one cycle (1 sigma) [rad/s]; weighs the equations.
    rate_sigma_rad_s: f64,
    /// Running information matrix (n x n) and vector, and the current window's; scratch for the solve.
    info: Vec<f64>,
    info_y: Vec<f64>,
    w_info: Vec<f64>,
    w_info_y: Vec<f64>,
    scratch: Vec<f64>,
    solution: Vec<f64>,
    /// The prior's information matrix (n x n).
    prior: Vec<f64>,
    /// The window's sums: samples, `sum phi_j`, `sum y` (for the centring).
    w_n: f64,
    w_phi: Vec<Vector3<f64>>,
    w_y: Vector3<f64>,
    window: Option<Window>,
}

impl CouplingEstimator {
    /// For `n` arrays; `rate_sigma_rad_s` is the gyro's rate noise over one cycle.
    pub fn new(n: usize, rate_sigma_rad_s: f64) -> Self {
        // (sc^2 1 1^T + sd^2 I)^-1 = (I - sc^2 / (sd^2 + n sc^2) 1 1^T) / sd^2 (Sherman-Morrison).
        let (c2, d2) = (PRIOR_COMMON_SIGMA.powi(2), PRIOR_DIFFERENCE_SIGMA.powi(2));
        let off = c2 / (d2 + n as f64 * c2);
        let prior: Vec<f64> = (0..n * n).map(|k| (if k % (n + 1) == 0 { 1.0 } else { 0.0 } - off) / d2).collect();
        CouplingEstimator {
            eps: vec![0.0; n],
            windows: 0,
            rate_sigma_rad_s: rate_sigma_rad_s.max(1e-12),
            info: prior.clone(),
            prior,
            info_y: vec![0.0; n],
            w_info: vec![0.0; n * n],
            w_info_y: vec![0.0; n],
            scratch: vec![0.0; n * n],
            solution: vec![0.0; n],
            w_n: 0.0,
            w_phi: vec![Vector3::zeros(); n],
            w_y: Vector3::zeros(),
            window: None,
        }
    }

    /// One cycle at `t_ns`: `moving` whether any array moves (per the drive
    /// model), `model_tracks` whether every drive model's angle is within
    /// [`MODEL_TRACKING_RAD`] of its encoder (a window where one is not
    /// would read the drive model's error as a coupling error: it is
    /// dropped), `h_nom` the momentum the nominal model gives for the measured
    /// rates, `omega_b` the bus rate, `tau_known_b` the external torque the
    /// flight software knows (its magnetorquers'), `omega_ref_b` the reference
    /// rate guidance asks for, `inertia_scale_kg_m2` the nominal `I_sys`'s
    /// scale (for the noise weight), `phi[j] = c_j theta_dot_j`.
    #[allow(clippy::too_many_arguments)]
    pub fn update(&mut self, t_ns: i64, moving: bool, model_tracks: bool, h_nom: &Vector3<f64>, omega_b: &Vector3<f64>, omega_ref_b: &Vector3<f64>, tau_known_b: &Vector3<f64>, inertia_scale_kg_m2: f64, phi: &[Vector3<f64>]) {
        let rate = omega_b.cross(h_nom) - tau_known_b;
        match self.window.as_mut() {
            None => {
                if moving {
                    self.window = Some(Window { t0_ns: t_ns, last_ns: t_ns, last_moving_ns: t_ns, h0: *h_nom, omega_ref0: *omega_ref_b, integral: Vector3::zeros(), last_rate: rate, spoilt: false });
                    self.w_info.fill(0.0);
                    self.w_info_y.fill(0.0);
                    self.w_phi.fill(Vector3::zeros());
                    (self.w_n, self.w_y) = (0.0, Vector3::zeros());
                }
            }
            Some(w) => {
                let dt = (t_ns - w.last_ns) as f64 * 1e-9;
                w.integral += (rate + w.last_rate) * (0.5 * dt);
                w.last_rate = rate;
                w.last_ns = t_ns;
                if moving {
                    w.last_moving_ns = t_ns;
                }
                w.spoilt |= (omega_ref_b - w.omega_ref0).norm() > RATE_CHANGE_MAX_RAD_S;
                w.spoilt |= !model_tracks;
                let y = h_nom - w.h0 + w.integral;
                let n = self.eps.len();
                for a in 0..n {
                    self.w_info_y[a] += phi[a].dot(&y);
                    for b in 0..n {
                        self.w_info[a * n + b] += phi[a].dot(&phi[b]);
                    }
                    self.w_phi[a] += phi[a];
                }
                self.w_y += y;
                self.w_n += 1.0;
                let idle_s = (t_ns - w.last_moving_ns) as f64 * 1e-9;
                if idle_s > TAIL_S || (t_ns - w.t0_ns) as f64 * 1e-9 > WINDOW_MAX_S {
                    let spoilt = w.spoilt;
                    self.window = None;
                    if !spoilt {
                        // Noise of y: the gyro's rate noise through I_sys.
                        let sigma = self.rate_sigma_rad_s * inertia_scale_kg_m2;
                        self.close(1.0 / (sigma * sigma));
                    }
                }
            }
        }
    }

    /// Folds the window in, its equations centred on its means and weighed by `weight`.
    fn close(&mut self, weight: f64) {
        let n = self.eps.len();
        let m = self.w_n.max(1.0);
        // Forget toward the prior, add the window: y = d - sum eps phi, d eliminated.
        for a in 0..n {
            for b in 0..n {
                let k = a * n + b;
                let centred = self.w_info[k] - self.w_phi[a].dot(&self.w_phi[b]) / m;
                self.info[k] = self.info[k] * FORGET + self.prior[k] * (1.0 - FORGET) + weight * centred;
            }
            let centred = self.w_info_y[a] - self.w_phi[a].dot(&self.w_y) / m;
            self.info_y[a] = self.info_y[a] * FORGET - weight * centred;
        }
        self.scratch.copy_from_slice(&self.info);
        self.solution.copy_from_slice(&self.info_y);
        if spd_solve_in_place(&mut self.scratch, &mut self.solution) {
            for (e, x) in self.eps.iter_mut().zip(&self.solution) {
                *e = x.clamp(EPS_MIN, EPS_MAX);
            }
            self.windows += 1;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A synthetic bus: two arrays with couplings 12 % and -8 % off the
    /// nominal, moving in turn; the bus rate is what momentum conservation
    /// leaves (no wheels), measured with gyro noise. The estimate converges.
    #[test]
    fn recovers_the_coupling_errors() {
        let (eps_true, i_bus) = ([0.12, -0.08], 6.0);
        let c = [Vector3::new(1.6, 0.2, -0.1), Vector3::new(1.6, -0.2, 0.1)];
        let mut est = CouplingEstimator::new(2, 1.4e-4);
        let mut rng: u64 = 1;
        let mut noise = || {
            // Box-Muller on a small LCG: deterministic and dependency-free.
            rng = rng.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            let u1 = ((rng >> 11) as f64 + 0.5) / (1u64 << 53) as f64;
            rng = rng.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            let u2 = ((rng >> 11) as f64 + 0.5) / (1u64 << 53) as f64;
            (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
        };
        let mut t_ns = 0i64;
        for m in 0..60 {
            let j = m % 2;
            for k in 0..80 {
                // A 4 s triangular rate profile, then rest.
                let t = k as f64 * 0.1;
                let rate = if t < 2.0 { 0.0175 * t } else if t < 4.0 { 0.0175 * (4.0 - t) } else { 0.0 };
                let mut theta_dot = [0.0; 2];
                theta_dot[j] = rate;
                // Truth: I omega + (1 + eps) c theta_dot = 0.
                let omega = -(c[j] * ((1.0 + eps_true[j]) * rate)) / i_bus;
                let omega_meas = omega + Vector3::new(noise(), noise(), noise()) * 1.4e-4;
                let phi = [c[0] * theta_dot[0], c[1] * theta_dot[1]];
                let h_nom = omega_meas * i_bus + phi[0] + phi[1];
                est.update(t_ns, rate > 0.0, true, &h_nom, &omega_meas, &Vector3::zeros(), &Vector3::zeros(), i_bus, &phi);
                t_ns += 100_000_000;
            }
        }
        println!("eps {:?} after {} windows", est.eps, est.windows);
        assert!(est.windows >= 55);
        assert!((est.eps[0] - eps_true[0]).abs() < 0.005 && (est.eps[1] - eps_true[1]).abs() < 0.005, "{:?}", est.eps);
    }
}
