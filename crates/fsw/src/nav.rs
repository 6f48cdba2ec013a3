//! Navigation: a multiplicative EKF for attitude error and gyro bias (star
//! tracker + gyro; Sun sensors + magnetometer fallback) that considers the
//! star-tracker heads' unknown mounting errors (a Schmidt-Kalman filter: the
//! alignments are not estimated, their uncertainty and its correlation with the
//! state are carried, so the reported covariance stays honest about a bias the
//! filter cannot observe), orbit knowledge
//! from GPS with an onboard propagator and the TLE fallback, joint angles
//! and rates from the encoders, and the coarse-Sun-sensor solution.

use heliotrope_model::attitude::{dcm_from_quat, frame_rotation, skew};
use nalgebra::storage::Storage;
use nalgebra::{Const, Matrix, Matrix3, Matrix6, SMatrix, Unit, Vector3, Vector4, Vector6};

use crate::earth;
use crate::models::{OnboardEphemeris, OnboardOrbitModel};
use heliotrope_model::attitude as quat;

/// Noise model and tuning of the MEKF.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MekfSettings {
    /// Gyro angle random walk [rad/sqrt(s)].
    pub arw_rad_rt_s: f64,
    /// Gyro rate random walk [rad/s/sqrt(s)].
    pub rrw_rad_s_rt_s: f64,
    /// Star-tracker noise (1 sigma) across and about the boresight [rad].
    pub st_cross_rad: f64,
    pub st_about_rad: f64,
    /// Star-tracker boresight in B (sensor +Z).
    pub st_boresight_b: Vector3<f64>,
    /// Uncertainty of the head's mounting (1 sigma per body axis, a constant
    /// rotation the filter considers but does not estimate) [rad].
    pub st_alignment_rad: f64,
    /// Direction noise of a Sun-sensor vector and of the magnetometer
    /// direction against the onboard field model (1 sigma) [rad].
    pub sun_sigma_rad: f64,
    pub mag_sigma_rad: f64,
    /// Magnetometer bias (1 sigma per axis, a constant the filter considers
    /// but does not estimate) [T]: a unit-vector error `(I - m m^T) b / |B|`.
    pub mag_bias_t: f64,
    /// Initial 1-sigma attitude and bias uncertainty [rad], [rad/s].
    pub init_att_sigma_rad: f64,
    pub init_bias_sigma_rad_s: f64,
    /// Reject a measurement whose squared Mahalanobis distance exceeds this.
    pub gate_chi2: f64,
    /// After this many star-tracker attitudes gated out in a row, the filter
    /// restarts from the tracker: a working filter rejects an isolated
    /// outlier, a run of rejections means the estimate is wrong (a bad
    /// initialisation), and without the restart the gate would keep it wrong.
    pub st_reset_after: u32,
}

impl Default for MekfSettings {
    fn default() -> Self {
        MekfSettings {
            arw_rad_rt_s: 0.15_f64.to_radians() / 60.0,
            rrw_rad_s_rt_s: (0.3_f64 / 3600.0 / 60.0).to_radians(),
            st_cross_rad: (6.0_f64 / 3600.0).to_radians(),
            st_about_rad: (40.0_f64 / 3600.0).to_radians(),
            st_boresight_b: Vector3::new(0.0, 0.0, -1.0),
            st_alignment_rad: 0.0,
            sun_sigma_rad: 0.5_f64.to_radians(),
            mag_sigma_rad: 2.0_f64.to_radians(),
            mag_bias_t: 0.0,
            init_att_sigma_rad: 2.0_f64.to_radians(),
            init_bias_sigma_rad_s: (20.0_f64 / 3600.0).to_radians(),
            gate_chi2: 50.0,
            st_reset_after: 5,
        }
    }
}

const HISTORY: usize = 64;

/// A star-tracker head as the filter models it, both covariances in B: the
/// white noise of its attitude and its unknown constant mounting error.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HeadModel {
    pub noise_b: Matrix3<f64>,
    pub alignment_b: Matrix3<f64>,
}

impl HeadModel {
    /// A head with `boresight_b`: noise `cross_rad` / `about_rad` (1 sigma)
    /// across and about the boresight, mounting known to `alignment_rad` (1 sigma per axis).
    pub fn new(boresight_b: &Vector3<f64>, cross_rad: f64, about_rad: f64, alignment_rad: f64) -> Self {
        HeadModel { noise_b: star_tracker_covariance_b(boresight_b, cross_rad, about_rad), alignment_b: Matrix3::identity() * alignment_rad.powi(2) }
    }
}

/// A constant error the filter considers but does not estimate (Schmidt-Kalman):
/// its covariance and the cross-covariance `E[x p^T]` of the state error with it.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Considered {
    cov: Matrix3<f64>,
    cross: SMatrix<f64, 6, 3>,
}

/// MEKF state: `q_bi`, gyro bias, covariance of `[dtheta (B), dbias]`, and
/// the considered errors: each head's mounting (indices as the heads), then
/// the magnetometer bias (index `heads.len()`).
#[derive(Debug, Clone)]
pub struct Mekf {
    pub settings: MekfSettings,
    q_bi: Vector4<f64>,
    bias_b: Vector3<f64>,
    p: Matrix6<f64>,
    omega_b: Vector3<f64>,
    t_ns: i64,
    initialised: bool,
    heads: Vec<HeadModel>,
    considered: Vec<Considered>,
    hist: [(i64, Vector4<f64>, Vector3<f64>); HISTORY],
    hist_len: usize,
    hist_head: usize,
    /// Measurements accepted and rejected since start.
    pub accepted: u64,
    pub rejected: u64,
    /// Star-tracker attitudes gated out since the last accepted one.
    st_rejected_in_row: u32,
    /// Restarts from the star tracker after a run of rejections.
    pub st_resets: u64,
}

impl Mekf {
    /// A filter with the one head of `settings`.
    pub fn new(settings: MekfSettings) -> Self {
        let head = HeadModel::new(&settings.st_boresight_b, settings.st_cross_rad, settings.st_about_rad, settings.st_alignment_rad);
        Self::with_heads(settings, vec![head])
    }

    /// A filter with these star-tracker heads (indexed as in [`Self::update_star_tracker_head`]).
    pub fn with_heads(settings: MekfSettings, heads: Vec<HeadModel>) -> Self {
        let mag_bias = Matrix3::identity() * settings.mag_bias_t.powi(2);
        let considered = heads.iter().map(|h| h.alignment_b).chain([mag_bias]).map(|cov| Considered { cov, cross: SMatrix::zeros() }).collect();
        let mut m = Mekf {
            settings,
            q_bi: Vector4::new(0.0, 0.0, 0.0, 1.0),
            bias_b: Vector3::zeros(),
            p: Matrix6::zeros(),
            omega_b: Vector3::zeros(),
            t_ns: 0,
            initialised: false,
            heads,
            considered,
            hist: [(0, Vector4::new(0.0, 0.0, 0.0, 1.0), Vector3::zeros()); HISTORY],
            hist_len: 0,
            hist_head: 0,
            accepted: 0,
            rejected: 0,
            st_rejected_in_row: 0,
            st_resets: 0,
        };
        m.reset_covariance();
        m
    }

    fn reset_covariance(&mut self) {
        let (a, b) = (self.settings.init_att_sigma_rad.powi(2), self.settings.init_bias_sigma_rad_s.powi(2));
        self.p = Matrix6::from_diagonal(&Vector6::new(a, a, a, b, b, b));
        self.considered.iter_mut().for_each(|c| c.cross.fill(0.0));
    }

    /// Starts the filter at `q_bi` (keeps the bias estimate, resets the
    /// attitude covariance to `init_att_sigma_rad`).
    pub fn initialise(&mut self, t_ns: i64, q_bi: &Vector4<f64>) {
        self.initialise_with_sigma(t_ns, q_bi, self.settings.init_att_sigma_rad);
    }

    /// As [`Mekf::initialise`] from an attitude known to `sigma_rad` (1 sigma
    /// per axis), or `init_att_sigma_rad` if that is larger.
    pub fn initialise_with_sigma(&mut self, t_ns: i64, q_bi: &Vector4<f64>, sigma_rad: f64) {
        self.q_bi = q_bi / q_bi.norm();
        self.t_ns = t_ns;
        self.initialised = true;
        self.st_rejected_in_row = 0;
        let a = sigma_rad.max(self.settings.init_att_sigma_rad).powi(2);
        let pb = self.p.fixed_view::<3, 3>(3, 3).into_owned();
        self.p = Matrix6::zeros();
        self.p.fixed_view_mut::<3, 3>(0, 0).copy_from(&(Matrix3::identity() * a));
        self.p.fixed_view_mut::<3, 3>(3, 3).copy_from(&pb);
        // The new attitude's error is dominated by `a`; its correlation with the considered errors is dropped with the old attitude's.
        for c in &mut self.considered {
            c.cross.fixed_view_mut::<3, 3>(0, 0).fill(0.0);
        }
        self.hist_len = 0;
        self.push_history();
    }

    pub fn is_initialised(&self) -> bool {
        self.initialised
    }

    pub fn q_bi(&self) -> Vector4<f64> {
        self.q_bi
    }

    pub fn bias_b_rad_s(&self) -> Vector3<f64> {
        self.bias_b
    }

    /// Bias-corrected body rate of the last propagation [rad/s].
    pub fn omega_b_rad_s(&self) -> Vector3<f64> {
        self.omega_b
    }

    pub fn covariance(&self) -> &Matrix6<f64> {
        &self.p
    }

    /// 3-sigma attitude bounds per body axis [rad] (the heads' mounting uncertainty included).
    pub fn attitude_3sigma_rad(&self) -> Vector3<f64> {
        Vector3::new(self.p[(0, 0)].sqrt(), self.p[(1, 1)].sqrt(), self.p[(2, 2)].sqrt()) * 3.0
    }

    /// Re-opens the bias uncertainty to at least `sigma_rad_s` per axis (a
    /// detected bias step), decoupled from the attitude, so the filter
    /// learns the new bias at the measurements' pace instead of its random walk's.
    pub fn reopen_bias(&mut self, sigma_rad_s: f64) {
        for i in 3..6 {
            for k in 0..6 {
                if k != i {
                    self.p[(i, k)] = 0.0;
                    self.p[(k, i)] = 0.0;
                }
            }
            self.p[(i, i)] = self.p[(i, i)].max(sigma_rad_s * sigma_rad_s);
            for c in &mut self.considered {
                c.cross.row_mut(i).fill(0.0);
            }
        }
    }

    pub fn bias_3sigma_rad_s(&self) -> Vector3<f64> {
        Vector3::new(self.p[(3, 3)].sqrt(), self.p[(4, 4)].sqrt(), self.p[(5, 5)].sqrt()) * 3.0
    }

    pub fn time_ns(&self) -> i64 {
        self.t_ns
    }

    fn push_history(&mut self) {
        self.hist[self.hist_head] = (self.t_ns, self.q_bi, self.omega_b);
        self.hist_head = (self.hist_head + 1) % HISTORY;
        self.hist_len = (self.hist_len + 1).min(HISTORY);
    }

    /// The estimate at an earlier time `t_ns` (from the history, propagated
    /// forward from the latest entry not after it); `None` if too old.
    /// Each entry holds the rate used over the interval *ending* at its time
    /// (the gyro sample is the mean over that interval), so the step from an
    /// entry towards `t_ns` uses the next entry's rate (the newest entry's
    /// own rate when there is none).
    fn estimate_at(&self, t_ns: i64) -> Option<Vector4<f64>> {
        let mut w_after: Option<Vector3<f64>> = None;
        for k in 0..self.hist_len {
            let idx = (self.hist_head + HISTORY - 1 - k) % HISTORY;
            let (t, q, w) = self.hist[idx];
            if t <= t_ns {
                return Some(quat::propagate(&q, &w_after.unwrap_or(w), (t_ns - t) as f64 * 1e-9));
            }
            w_after = Some(w);
        }
        None
    }

    /// Propagates to `t_ns` with the measured gyro rate (body, rad/s): the
    /// mean rate over the interval from the filter time to `t_ns`, held.
    pub fn propagate_gyro(&mut self, t_ns: i64, omega_meas_b: &Vector3<f64>) {
        let w = omega_meas_b - self.bias_b;
        self.propagate_with(t_ns, &w, true);
    }

    /// Propagates with a rate from the dynamics model (no gyro): the bias is
    /// not observable through it; the attitude covariance grows with `rate_sigma_rad_s`.
    pub fn propagate_model(&mut self, t_ns: i64, omega_b: &Vector3<f64>, rate_sigma_rad_s: f64) {
        let dt = (t_ns - self.t_ns) as f64 * 1e-9;
        self.propagate_with(t_ns, omega_b, false);
        let g = rate_sigma_rad_s * rate_sigma_rad_s * dt * dt;
        for i in 0..3 {
            self.p[(i, i)] += g;
        }
    }

    fn propagate_with(&mut self, t_ns: i64, w: &Vector3<f64>, gyro: bool) {
        let dt = (t_ns - self.t_ns) as f64 * 1e-9;
        self.omega_b = *w;
        if dt <= 0.0 {
            return;
        }
        let wn = w.norm();
        let wx = skew(w);
        let (phi11, phi12) = if wn * dt > 1e-8 {
            let (s, c) = (wn * dt).sin_cos();
            let p11 = frame_rotation(&Unit::new_unchecked(w / wn), wn * dt);
            let p12 = -Matrix3::identity() * dt + wx * ((1.0 - c) / (wn * wn)) - wx * wx * ((wn * dt - s) / (wn * wn * wn));
            (p11, p12)
        } else {
            (Matrix3::identity() - wx * dt, -Matrix3::identity() * dt + wx * (0.5 * dt * dt))
        };
        // The transition matrix is [top; [0 I]] with top = [phi11, phi12] (phi12 with the gyro only).
        let mut top = SMatrix::<f64, 3, 6>::zeros();
        top.fixed_view_mut::<3, 3>(0, 0).copy_from(&phi11);
        if gyro {
            top.fixed_view_mut::<3, 3>(0, 3).copy_from(&phi12);
        }
        let (sv2, su2) = (self.settings.arw_rad_rt_s.powi(2), self.settings.rrw_rad_s_rt_s.powi(2));
        let q11 = if gyro { sv2 * dt + su2 * dt * dt * dt / 3.0 } else { 0.0 };
        let q12 = if gyro { -su2 * dt * dt / 2.0 } else { 0.0 };
        let q22 = su2 * dt;
        let mut q = Matrix6::zeros();
        for i in 0..3 {
            q[(i, i)] = q11;
            q[(i, i + 3)] = q12;
            q[(i + 3, i)] = q12;
            q[(i + 3, i + 3)] = q22;
        }
        // phi P phi^T = (phi (phi P)^T)^T, phi's identity rows skipped (the same values as the dense products).
        let phi_p = with_identity_rows(&top, &self.p);
        self.p = with_identity_rows(&top, &phi_p.transpose()).transpose() + q;
        for c in &mut self.considered {
            c.cross = with_identity_rows(&top, &c.cross);
        }
        self.q_bi = quat::propagate(&self.q_bi, w, dt);
        self.t_ns = t_ns;
        self.push_history();
    }

    /// A 3-component update `y = H x + G p + v` with `H = [h_att, 0]`, noise
    /// covariance `r` and, for `consider = Some((i, G))`, the considered error
    /// `p` of index `i` (Schmidt-Kalman: the gain and every covariance account
    /// for it, `p` itself is not updated). Returns false if gated out.
    /// The products with `H` and `I - K H` skip `H`'s zero block and the
    /// identity columns of `I - K H`, and those with an identity `h_att` or
    /// `G` are skipped outright: the same sums as the dense products less
    /// their zero terms, so the same values.
    fn update3(&mut self, y: &Vector3<f64>, h_att: &Sensitivity, r: &Matrix3<f64>, consider: Option<(usize, Sensitivity)>) -> bool {
        // The considered error's cross-covariance with the state and its covariance, as the measurement sees them.
        let p_yp = consider.map(|(i, g)| (g.right_t(&self.considered[i].cross), g.right_t(&g.left(&self.considered[i].cov))));
        // Cross-covariance of the state with the measurement error (P H^T), and the innovation covariance.
        let mut ph = h_att.right_t(&self.p.fixed_columns::<3>(0));
        let mut s = h_att.left(&ph.fixed_rows::<3>(0)) + r;
        if let Some((c, a)) = &p_yp {
            let hc = h_att.left(&c.fixed_rows::<3>(0));
            ph += c;
            s += hc + hc.transpose() + a;
        }
        let Some(s_inv) = s.try_inverse() else {
            self.rejected += 1;
            return false;
        };
        if (y.transpose() * s_inv * y)[0] > self.settings.gate_chi2 {
            self.rejected += 1;
            return false;
        }
        let k = ph * s_inv;
        let dx = k * y;
        // Joseph form with the considered error: x+ = (I - K H) x - K (G p + v),
        // with I - K H = [ikh_left | [0; I]]: P+ = (I - K H) P (I - K H)^T +
        // K Q K^T - N K^T - K N^T with Q = R + G Pc G^T (the noise and the
        // considered error's share, one covariance) and N = (I - K H) C G^T;
        // the last three terms gathered as W + W^T, W = (K Q / 2 - N) K^T.
        let ikh_left = Matrix6::<f64>::identity().fixed_columns::<3>(0) - h_att.right(&k);
        let ikh_p = with_identity_cols(&ikh_left, &self.p);
        let mut w_left = k * (p_yp.as_ref().map_or(*r, |(_, a)| r + a) * 0.5);
        if let Some((c, _)) = &p_yp {
            w_left -= with_identity_cols(&ikh_left, c);
        }
        let w = w_left * k.transpose();
        let p = with_identity_cols(&ikh_left, &ikh_p.transpose()).transpose() + w + w.transpose();
        self.p = (p + p.transpose()) * 0.5;
        for (j, c) in self.considered.iter_mut().enumerate() {
            c.cross = with_identity_cols(&ikh_left, &c.cross);
            if let Some((_, g)) = consider.filter(|(i, _)| *i == j) {
                c.cross -= g.right(&k) * c.cov;
            }
        }
        self.q_bi = quat::mul(&quat::from_rotation_vector(&Vector3::new(dx[0], dx[1], dx[2])), &self.q_bi);
        self.q_bi /= self.q_bi.norm();
        self.bias_b += Vector3::new(dx[3], dx[4], dx[5]);
        self.accepted += 1;
        true
    }

    /// Star-tracker update with the measured `q_bi` taken at `t_meas_ns`
    /// (at or before the filter time; latency handled through the history),
    /// from the first head (for [`Mekf::new`], the settings' head).
    pub fn update_star_tracker(&mut self, t_meas_ns: i64, q_meas_bi: &Vector4<f64>) -> bool {
        self.update_star_tracker_head(t_meas_ns, q_meas_bi, 0)
    }

    /// As [`Self::update_star_tracker`] from head `head` of [`Self::with_heads`].
    pub fn update_star_tracker_head(&mut self, t_meas_ns: i64, q_meas_bi: &Vector4<f64>, head: usize) -> bool {
        if !self.initialised {
            self.initialise(t_meas_ns.max(self.t_ns), q_meas_bi);
            return true;
        }
        let Some(q_then) = (if t_meas_ns >= self.t_ns { Some(self.q_bi) } else { self.estimate_at(t_meas_ns) }) else {
            self.rejected += 1;
            return false;
        };
        let y_then = quat::error_rotation_vector(q_meas_bi, &q_then);
        // Express the residual in today's body axes.
        let c_now_then = dcm_from_quat(&self.q_bi) * dcm_from_quat(&q_then).transpose();
        let y = c_now_then * y_then;
        let r_b = self.heads[head].noise_b;
        if self.update3(&y, &Sensitivity::Identity, &r_b, Some((head, Sensitivity::Identity))) {
            self.st_rejected_in_row = 0;
            return true;
        }
        self.st_rejected_in_row += 1;
        if self.st_rejected_in_row >= self.settings.st_reset_after {
            // The measurement is `t_ns - t_meas_ns` old (the latency): carry it
            // to the filter time with the current rate estimate.
            let q_now = quat::propagate(q_meas_bi, &self.omega_b, (self.t_ns - t_meas_ns).max(0) as f64 * 1e-9);
            self.initialise(self.t_ns, &q_now);
            self.st_resets += 1;
            return true;
        }
        false
    }

    /// Unit-vector update: `meas_b` measured in B, `ref_i` the same direction
    /// from an onboard model in ECI, `sigma_rad` the direction noise.
    pub fn update_vector(&mut self, meas_b: &Vector3<f64>, ref_i: &Vector3<f64>, sigma_rad: f64) -> bool {
        self.direction_update(meas_b, ref_i, sigma_rad, false)
    }

    /// Magnetometer update: the field `b_meas_b_t` measured in B against the
    /// onboard model's `b_ref_i_t` in ECI [T], as a direction with noise
    /// `sigma_rad`, the bias (`mag_bias_t`) considered.
    pub fn update_magnetometer(&mut self, b_meas_b_t: &Vector3<f64>, b_ref_i_t: &Vector3<f64>, sigma_rad: f64) -> bool {
        self.direction_update(b_meas_b_t, b_ref_i_t, sigma_rad, self.settings.mag_bias_t > 0.0)
    }

    /// A direction update; `bias`: the measured vector carries the
    /// magnetometer's considered bias (its unit vector moves by `(I - m m^T) b / |meas|`).
    fn direction_update(&mut self, meas_b: &Vector3<f64>, ref_i: &Vector3<f64>, sigma_rad: f64, bias: bool) -> bool {
        if !self.initialised {
            return false;
        }
        let (Some(m), Some(r)) = (meas_b.try_normalize(1e-300), ref_i.try_normalize(1e-300)) else { return false };
        let pred = dcm_from_quat(&self.q_bi) * r;
        let y = m - pred;
        let rcov = Matrix3::identity() * (sigma_rad * sigma_rad);
        let consider = bias.then(|| (self.heads.len(), Sensitivity::Matrix((Matrix3::identity() - m * m.transpose()) / meas_b.norm())));
        self.update3(&y, &Sensitivity::Matrix(skew(&pred)), &rcov, consider)
    }
}

/// A 3 x 3 sensitivity of a measurement (to the attitude error, `h_att`,
/// or to a considered error, `G`): the identity (a star-tracker attitude,
/// whose products are skipped) or a matrix.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Sensitivity {
    Identity,
    Matrix(Matrix3<f64>),
}

impl Sensitivity {
    /// `M x` (`x` a matrix or a view of one).
    fn left<const N: usize, S: Storage<f64, Const<3>, Const<N>>>(&self, x: &Matrix<f64, Const<3>, Const<N>, S>) -> SMatrix<f64, 3, N> {
        match self {
            Sensitivity::Identity => copied(x),
            Sensitivity::Matrix(m) => m * x,
        }
    }

    /// `x M`.
    fn right<const N: usize>(&self, x: &SMatrix<f64, N, 3>) -> SMatrix<f64, N, 3> {
        match self {
            Sensitivity::Identity => *x,
            Sensitivity::Matrix(m) => x * m,
        }
    }

    /// `x M^T` (`x` a matrix or a view of one).
    fn right_t<const N: usize, S: Storage<f64, Const<N>, Const<3>>>(&self, x: &Matrix<f64, Const<N>, Const<3>, S>) -> SMatrix<f64, N, 3> {
        match self {
            Sensitivity::Identity => copied(x),
            Sensitivity::Matrix(m) => x * m.transpose(),
        }
    }
}

/// A fixed-size matrix with the entries of `x` (a matrix or a view of one).
fn copied<const R: usize, const C: usize, S: Storage<f64, Const<R>, Const<C>>>(x: &Matrix<f64, Const<R>, Const<C>, S>) -> SMatrix<f64, R, C> {
    let mut y = SMatrix::<f64, R, C>::zeros();
    y.copy_from(x);
    y
}

/// `[left | [0; I]] x` for a 6x6 matrix whose last three columns are those of
/// the identity, given its first three (`left`): `left x_top`, plus `x`'s
/// last three rows on its last three rows. The dense product's sums less
/// their zero terms (in the same order), so the same values.
fn with_identity_cols<const N: usize>(left: &SMatrix<f64, 6, 3>, x: &SMatrix<f64, 6, N>) -> SMatrix<f64, 6, N> {
    let mut y = left * x.fixed_rows::<3>(0);
    let bottom = y.fixed_rows::<3>(3) + x.fixed_rows::<3>(3);
    y.fixed_rows_mut::<3>(3).copy_from(&bottom);
    y
}

/// `[top; [0 I]] x` for a 6x6 matrix whose last three rows are those of the
/// identity, given its first three (`top`): `top x` on the first three rows,
/// `x`'s last three rows as they are. The same values as the dense product.
fn with_identity_rows<const N: usize>(top: &SMatrix<f64, 3, 6>, x: &SMatrix<f64, 6, N>) -> SMatrix<f64, 6, N> {
    let mut y = *x;
    y.fixed_rows_mut::<3>(0).copy_from(&(top * x));
    y
}

/// A star-tracker head's attitude noise covariance in B: `cross_rad` (1 sigma)
/// about the two axes across its boresight, `about_rad` about it.
pub fn star_tracker_covariance_b(boresight_b: &Vector3<f64>, cross_rad: f64, about_rad: f64) -> Matrix3<f64> {
    let c_bs = sensor_frame_b(boresight_b);
    c_bs * Matrix3::from_diagonal(&Vector3::new(cross_rad * cross_rad, cross_rad * cross_rad, about_rad * about_rad)) * c_bs.transpose()
}

/// DCM from sensor to body components for a sensor with +Z along `boresight_b`
/// (sensor X completed from the body axis least aligned with the boresight).
pub fn sensor_frame_b(boresight_b: &Vector3<f64>) -> Matrix3<f64> {
    heliotrope_model::attitude::sensor_frame_b(&nalgebra::Unit::new_normalize(*boresight_b), None).expect("the default helper axis is never parallel to the boresight")
}

/// TRIAD attitude from two vector pairs (first trusted most). `None` if degenerate.
pub fn triad(b1: &Vector3<f64>, r1: &Vector3<f64>, b2: &Vector3<f64>, r2: &Vector3<f64>) -> Option<Vector4<f64>> {
    crate::align::align_constrain(b1, r1, b2, r2).ok().filter(|_| b1.cross(b2).norm() > 1e-3 * b1.norm() * b2.norm() && r1.cross(r2).norm() > 1e-3 * r1.norm() * r2.norm())
}

/// Sun direction in B from coarse-Sun-sensor currents (cosine detectors with
/// unit normals): least squares over the lit sensors when they span 3 axes,
/// otherwise the current-weighted sum of lit normals. `None` if no sensor is lit.
pub fn css_sun_vector_b(normals_b: &[Vector3<f64>], currents: &[f64], threshold: f64) -> Option<Vector3<f64>> {
    let mut ntn = Matrix3::zeros();
    let mut ntc = Vector3::zeros();
    let mut lit = 0;
    for (n, &c) in normals_b.iter().zip(currents) {
        if c > threshold {
            ntn += n * n.transpose();
            ntc += n * c;
            lit += 1;
        }
    }
    if lit == 0 {
        return None;
    }
    let s = if lit >= 3 && ntn.determinant().abs() > 1e-6 { ntn.try_inverse().map(|m| m * ntc).unwrap_or(ntc) } else { ntc };
    s.try_normalize(1e-300)
}

/// Where the orbit estimate comes from.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum OrbitSource {
    None,
    Gps,
    Propagated,
    Tle,
}

/// A GPS fix in Earth-fixed coordinates.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GpsFix {
    /// Time of validity.
    pub t_ns: i64,
    pub r_ecef_m: Vector3<f64>,
    pub v_ecef_m_s: Vector3<f64>,
}

/// Orbit knowledge: the latest GPS fix propagated with two-body + J2; after
/// `gps_timeout_s` without a fix, the onboard TLE model.
#[derive(Debug, Clone, Copy)]
pub struct OrbitEstimator {
    pub r_eci_m: Vector3<f64>,
    pub v_eci_m_s: Vector3<f64>,
    pub t_ns: i64,
    pub source: OrbitSource,
    last_fix_ns: Option<i64>,
    pub gps_timeout_s: f64,
    pub max_step_s: f64,
    /// Counts the states set from a measurement (a GPS fix or the TLE
    /// model): between two of them the estimate is one propagated arc.
    arc: u64,
}

impl OrbitEstimator {
    pub fn new(gps_timeout_s: f64) -> Self {
        OrbitEstimator { r_eci_m: Vector3::zeros(), v_eci_m_s: Vector3::zeros(), t_ns: 0, source: OrbitSource::None, last_fix_ns: None, gps_timeout_s, max_step_s: 10.0, arc: 0 }
    }

    pub fn is_valid(&self) -> bool {
        self.source != OrbitSource::None
    }

    /// Age of the latest GPS fix at `t_ns` [s] (None before the first).
    pub fn fix_age_s(&self, t_ns: i64) -> Option<f64> {
        self.last_fix_ns.map(|t| (t_ns - t) as f64 * 1e-9)
    }

    /// One cycle at `t_ns`.
    pub fn update(&mut self, t_ns: i64, fix: Option<&GpsFix>, eph: &dyn OnboardEphemeris, tle: Option<&dyn OnboardOrbitModel>) {
        if let Some(f) = fix {
            let c = eph.c_ecef_eci(f.t_ns).transpose();
            let we = eph.earth_rate_ecef_rad_s(f.t_ns);
            let (mut r, mut v) = (c * f.r_ecef_m, c * (f.v_ecef_m_s + we.cross(&f.r_ecef_m)));
            earth::propagate(&mut r, &mut v, (t_ns - f.t_ns) as f64 * 1e-9, self.max_step_s);
            self.r_eci_m = r;
            self.v_eci_m_s = v;
            self.t_ns = t_ns;
            self.source = OrbitSource::Gps;
            self.last_fix_ns = Some(f.t_ns);
            self.arc += 1;
            return;
        }
        let stale = self.last_fix_ns.is_none_or(|t| (t_ns - t) as f64 * 1e-9 > self.gps_timeout_s);
        if stale {
            if let Some((r, v)) = tle.and_then(|m| m.rv_eci(t_ns)) {
                self.r_eci_m = r;
                self.v_eci_m_s = v;
                self.t_ns = t_ns;
                self.source = OrbitSource::Tle;
                self.arc += 1;
                return;
            }
        }
        if self.source != OrbitSource::None {
            earth::propagate(&mut self.r_eci_m, &mut self.v_eci_m_s, (t_ns - self.t_ns) as f64 * 1e-9, self.max_step_s);
            self.t_ns = t_ns;
            self.source = OrbitSource::Propagated;
        }
    }

    /// Position, velocity and acceleration at a nearby time (second-order Taylor from the estimate).
    pub fn rva_near(&self, t_ns: i64) -> (Vector3<f64>, Vector3<f64>, Vector3<f64>) {
        let dt = (t_ns - self.t_ns) as f64 * 1e-9;
        let a = earth::gravity_j2_m_s2(&self.r_eci_m);
        let r = self.r_eci_m + self.v_eci_m_s * dt + a * (0.5 * dt * dt);
        let v = self.v_eci_m_s + a * dt;
        (r, v, earth::gravity_j2_m_s2(&r))
    }

    /// A predictor for times ahead (slew planning).
    pub fn predictor(&self) -> OrbitPredictor {
        OrbitPredictor { t0_ns: self.t_ns, r0: self.r_eci_m, v0: self.v_eci_m_s, t_ns: self.t_ns, r: self.r_eci_m, v: self.v_eci_m_s, max_step_s: self.max_step_s, arc: self.arc }
    }
}

/// Propagates an orbit state forward, keeping a cursor so that increasing
/// query times cost one short integration each.
#[derive(Debug, Clone, Copy)]
pub struct OrbitPredictor {
    t0_ns: i64,
    r0: Vector3<f64>,
    v0: Vector3<f64>,
    t_ns: i64,
    r: Vector3<f64>,
    v: Vector3<f64>,
    max_step_s: f64,
    /// The estimate's arc it starts from ([`OrbitEstimator`]).
    arc: u64,
}

impl OrbitPredictor {
    /// `(r, v, a)` at `t_ns`.
    pub fn at(&mut self, t_ns: i64) -> (Vector3<f64>, Vector3<f64>, Vector3<f64>) {
        if t_ns < self.t_ns {
            self.t_ns = self.t0_ns;
            self.r = self.r0;
            self.v = self.v0;
        }
        earth::propagate(&mut self.r, &mut self.v, (t_ns - self.t_ns) as f64 * 1e-9, self.max_step_s);
        self.t_ns = t_ns;
        (self.r, self.v, earth::gravity_j2_m_s2(&self.r))
    }
}

/// The orbit at a time a fixed look-ahead past the estimate, asked for once
/// a cycle: while the estimate stays on one propagated arc (no GPS fix or
/// TLE state in between) the state ahead is carried on from the last cycle's
/// by the few seconds it moved (one short RK4 step), instead of being
/// integrated over the whole look-ahead from the estimate again; a new arc
/// (or an earlier time) starts it from the estimate. Both integrate the same
/// two-body + J2 motion from the same arc start: they differ by the RK4
/// truncation of the 10 s steps, below 1e-4 m over a look-ahead of 30 s in
/// low orbit (test `look_ahead_carried_on_stays_on_the_predictor`).
#[derive(Debug, Clone, Copy, Default)]
pub struct OrbitLookAhead {
    /// The arc, time [ns], position [m] and velocity [m/s] (ECI) of the last state ahead.
    last: Option<(u64, i64, Vector3<f64>, Vector3<f64>)>,
}

impl OrbitLookAhead {
    /// `(r, v, a)` (ECI) at `t_ns` from predictor `p` (the estimate now).
    pub fn at(&mut self, p: &OrbitPredictor, t_ns: i64) -> (Vector3<f64>, Vector3<f64>, Vector3<f64>) {
        let (r, v) = match self.last {
            Some((arc, t0, mut r, mut v)) if arc == p.arc && t_ns >= t0 => {
                earth::propagate(&mut r, &mut v, (t_ns - t0) as f64 * 1e-9, p.max_step_s);
                (r, v)
            }
            _ => {
                let (r, v, _) = { *p }.at(t_ns);
                (r, v)
            }
        };
        self.last = Some((p.arc, t_ns, r, v));
        (r, v, earth::gravity_j2_m_s2(&r))
    }
}

/// Alpha-beta-gamma tracker of one joint from encoder angles (gamma 0: alpha-beta, no acceleration).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct JointEstimator {
    pub theta_rad: f64,
    pub theta_dot_rad_s: f64,
    pub theta_ddot_rad_s2: f64,
    pub alpha: f64,
    pub beta: f64,
    pub gamma: f64,
    t_ns: Option<i64>,
}

impl JointEstimator {
    pub fn new(alpha: f64, beta: f64, gamma: f64) -> Self {
        JointEstimator { theta_rad: 0.0, theta_dot_rad_s: 0.0, theta_ddot_rad_s2: 0.0, alpha, beta, gamma, t_ns: None }
    }

    pub fn is_initialised(&self) -> bool {
        self.t_ns.is_some()
    }

    pub fn update(&mut self, t_ns: i64, angle_rad: f64) {
        match self.t_ns {
            None => {
                self.theta_rad = angle_rad;
                self.theta_dot_rad_s = 0.0;
            }
            Some(t0) => {
                let dt = (t_ns - t0) as f64 * 1e-9;
                if dt <= 0.0 {
                    return;
                }
                let pred = self.theta_rad + (self.theta_dot_rad_s + 0.5 * self.theta_ddot_rad_s2 * dt) * dt;
                let r = angle_rad - pred;
                self.theta_rad = pred + self.alpha * r;
                self.theta_dot_rad_s += self.theta_ddot_rad_s2 * dt + self.beta * r / dt;
                self.theta_ddot_rad_s2 += 2.0 * self.gamma * r / (dt * dt);
            }
        }
        self.t_ns = Some(t_ns);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Marsaglia's xorshift64 from `seed`: the tests' reproducible bits.
    fn xorshift64(mut seed: u64) -> impl FnMut() -> u64 {
        move || {
            seed ^= seed << 13;
            seed ^= seed >> 7;
            seed ^= seed << 17;
            seed
        }
    }

    /// The structured products equal the dense ones they replace, value for
    /// value (`==`: a zero may differ in sign only), over random matrices
    /// with exact zeros and ones among their entries.
    #[test]
    fn identity_block_products_equal_the_dense_products() {
        let mut bits = xorshift64(0x2545_f491_4f6c_dd1d);
        let mut next = move || {
            let seed = bits();
            match seed % 8 {
                0 => 0.0,
                1 => 1.0,
                _ => (seed >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0,
            }
        };
        for _ in 0..2000 {
            let top = SMatrix::<f64, 3, 6>::from_fn(|_, _| next());
            let left = SMatrix::<f64, 6, 3>::from_fn(|_, _| next());
            let x = Matrix6::from_fn(|_, _| next() * 1e-3);
            let x3 = SMatrix::<f64, 6, 3>::from_fn(|_, _| next());
            let mut phi = Matrix6::identity();
            phi.fixed_rows_mut::<3>(0).copy_from(&top);
            let mut ikh = Matrix6::identity();
            ikh.fixed_columns_mut::<3>(0).copy_from(&left);
            assert_eq!(with_identity_rows(&top, &x), phi * x);
            assert_eq!(with_identity_rows(&top, &x3), phi * x3);
            assert_eq!(with_identity_rows(&top, &with_identity_rows(&top, &x).transpose()).transpose(), phi * x * phi.transpose());
            assert_eq!(with_identity_cols(&left, &x), ikh * x);
            assert_eq!(with_identity_cols(&left, &x3), ikh * x3);
            assert_eq!(with_identity_cols(&left, &with_identity_cols(&left, &x).transpose()).transpose(), ikh * x * ikh.transpose());
            // H = [h_att, 0]: P H^T, H X and K H as the update forms them.
            let h_att = Matrix3::from_fn(|_, _| next());
            let mut h = SMatrix::<f64, 3, 6>::zeros();
            h.fixed_columns_mut::<3>(0).copy_from(&h_att);
            assert_eq!(x.fixed_columns::<3>(0) * h_att.transpose(), x * h.transpose());
            assert_eq!(h_att * x3.fixed_rows::<3>(0), h * x3);
            let dense_ikh = Matrix6::identity() - x3 * h;
            assert_eq!(dense_ikh.fixed_columns::<3>(0), Matrix6::<f64>::identity().fixed_columns::<3>(0) - x3 * h_att);
            assert_eq!(dense_ikh.fixed_columns::<3>(3), Matrix6::<f64>::identity().fixed_columns::<3>(3));
            // An identity sensitivity: its skipped products equal those with the identity matrix.
            let (id, dense) = (Sensitivity::Identity, Sensitivity::Matrix(Matrix3::identity()));
            let m3 = Matrix3::from_fn(|_, _| next());
            assert_eq!(id.left(&m3), dense.left(&m3));
            assert_eq!(id.right(&x3), dense.right(&x3));
            assert_eq!(id.right_t(&x3), dense.right_t(&x3));
            assert_eq!(id.right_t(&id.left(&m3)), dense.right_t(&dense.left(&m3)));
            // And a matrix sensitivity is the plain product.
            let g = Sensitivity::Matrix(h_att);
            assert_eq!(g.left(&m3), h_att * m3);
            assert_eq!(g.right(&x3), x3 * h_att);
            assert_eq!(g.right_t(&x3), x3 * h_att.transpose());
        }
    }

    /// The update's covariance equals the Joseph form written out densely
    /// (`(I - K H) P (I - K H)^T + K R K^T + K G Pc G^T K^T - (I - K H) C G^T
    /// K^T - K G C^T (I - K H)^T`, the 6 x 6 matrices formed in full) within
    /// 1e-13 of the largest entry, with and without a considered error.
    #[test]
    fn covariance_update_is_the_dense_joseph_form() {
        let mut bits = xorshift64(0x9e37_79b9_7f4a_7c15);
        let mut next = move || (bits() >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0;
        let mut worst: f64 = 0.0;
        for case in 0..400 {
            let head = HeadModel::new(&Vector3::new(next(), next(), -1.0), 3e-5, 2e-4, 1e-4);
            let mut f = Mekf::with_heads(MekfSettings { gate_chi2: 1e300, ..MekfSettings::default() }, vec![head]);
            let l = Matrix6::from_fn(|i, j| if j <= i { next() * if i < 3 { 1e-3 } else { 1e-6 } } else { 0.0 });
            f.p = l * l.transpose() + Matrix6::identity() * 1e-14;
            let c = SMatrix::<f64, 6, 3>::from_fn(|i, _| next() * if i < 3 { 1e-8 } else { 1e-11 });
            f.considered[0].cross = c;
            f.initialised = true;
            let h_att = if case % 2 == 0 { Matrix3::identity() } else { skew(&Vector3::new(next(), next(), next()).normalize()) };
            let g = Matrix3::from_fn(|_, _| next());
            let r = Matrix3::from_diagonal(&Vector3::new(1e-9, 2e-9, 3e-9));
            let consider = case % 3 != 0;
            let (p0, pc) = (f.p, f.considered[0].cov);
            let y = Vector3::new(next(), next(), next()) * 1e-5;
            let sens = |m: &Matrix3<f64>| if *m == Matrix3::identity() { Sensitivity::Identity } else { Sensitivity::Matrix(*m) };
            assert!(f.update3(&y, &sens(&h_att), &r, consider.then_some((0, Sensitivity::Matrix(g)))));
            let mut h = SMatrix::<f64, 3, 6>::zeros();
            h.fixed_columns_mut::<3>(0).copy_from(&h_att);
            let (cg, gpg) = if consider { (c * g.transpose(), g * pc * g.transpose()) } else { (SMatrix::zeros(), Matrix3::zeros()) };
            let s = h * p0 * h.transpose() + h * cg + cg.transpose() * h.transpose() + gpg + r;
            let k = (p0 * h.transpose() + cg) * s.try_inverse().unwrap();
            let a = Matrix6::identity() - k * h;
            let joseph = a * p0 * a.transpose() + k * (r + gpg) * k.transpose() - a * cg * k.transpose() - k * cg.transpose() * a.transpose();
            worst = worst.max((f.p - joseph).amax() / joseph.amax());
        }
        assert!(worst < 1e-13, "{worst:e}");
    }

    #[test]
    fn css_recovers_the_sun() {
        let normals: Vec<Vector3<f64>> = [Vector3::x(), -Vector3::x(), Vector3::y(), -Vector3::y(), Vector3::z(), -Vector3::z()].to_vec();
        let s = Vector3::new(0.3, -0.5, 0.8).normalize();
        let cur: Vec<f64> = normals.iter().map(|n| n.dot(&s).max(0.0) * 2.0).collect();
        assert!((css_sun_vector_b(&normals, &cur, 1e-3).unwrap() - s).norm() < 1e-12);
    }

    /// A delayed star-tracker attitude taken between two filter times is
    /// compared with the estimate at its exposure, propagated with the rate
    /// of the interval that contains it: an exact measurement gives no innovation.
    #[test]
    fn delayed_measurement_between_cycles_uses_that_interval_rate() {
        let mut f = Mekf::new(MekfSettings { gate_chi2: 1e30, ..MekfSettings::default() });
        let mut q_true = Vector4::new(0.1, -0.2, 0.3, 0.9).normalize();
        f.initialise(0, &q_true);
        let dt = 0.1;
        let rates = [Vector3::new(0.0, 0.0, 0.02), Vector3::new(0.03, 0.0, -0.02), Vector3::new(0.0, -0.04, 0.0)];
        let mut q_exp = q_true;
        for (k, w) in rates.iter().enumerate() {
            if k == 1 {
                // Exposure half-way through the second interval.
                q_exp = quat::propagate(&q_true, w, 0.5 * dt);
            }
            q_true = quat::propagate(&q_true, w, dt);
            f.propagate_gyro(((k + 1) as f64 * dt * 1e9).round() as i64, w);
        }
        let before = f.q_bi();
        assert!(f.update_star_tracker(150_000_000, &q_exp));
        let moved = quat::error_rotation_vector(&f.q_bi(), &before).norm();
        assert!(moved < 1e-12, "innovation from an exact measurement moved the estimate by {moved} rad");
    }

    #[test]
    fn sensor_frame_is_a_rotation() {
        let c = sensor_frame_b(&Vector3::new(0.2, -0.3, -0.9));
        assert!((c * c.transpose() - Matrix3::identity()).abs().max() < 1e-14 && (c.determinant() - 1.0).abs() < 1e-14);
    }
}
