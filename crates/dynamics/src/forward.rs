//! Fast joint-space forward dynamics, `H nudot + C nu = T`, exploiting the
//! block sparsity of the NOC matrix N.
//!
//! Body k's block row of N (its twist `t_k = N_k nu`, ERRATA E1/E2) has
//! non-zero columns only for the bus speeds and the joints on k's path to the
//! bus, so `H = N^T M N` and `C nu = N^T (M Ndot nu + W M N nu)` are assembled
//! body by body, in B components:
//! * `M Ndot nu + W M N nu` is each body's inertial wrench at zero
//!   generalized acceleration (the ERRATA E3 blocks applied to nu, written as
//!   a parent-to-child sweep);
//! * `N^T` applied to per-body wrenches is a child-to-parent sweep that sums
//!   wrenches over subtrees and projects them on each joint axis;
//! * `N^T M N` uses composite (subtree) inertias about the bus CoM.
//!
//! The bus translation and the wheel spins are then eliminated in closed form,
//! leaving a dense SPD system of size 3 + n_joints solved by Cholesky.
//! [`crate::noc`] builds the same quantities from the explicit dense N and
//! Ndot; tests check the two agree.

use heliotrope_model::linalg::spd_solve_in_place;
use heliotrope_model::{attitude::dcm_from_quat, attitude::skew, Poses, Spacecraft};
use nalgebra::{DMatrix, DVector, Matrix3, Vector3};

use crate::loads::Loads;
use crate::state::State;

/// Generalized accelerations `nudot`, split by block.
#[derive(Debug, Clone, PartialEq)]
pub struct Accelerations {
    /// Bus angular acceleration (inertial derivative), in B [rad/s^2].
    pub omega_dot_b: Vector3<f64>,
    /// Bus CoM acceleration, inertial [m/s^2].
    pub a_i: Vector3<f64>,
    /// Joint accelerations [rad/s^2].
    pub theta_ddot: Vec<f64>,
    /// Rotor spin accelerations relative to the bus [rad/s^2].
    pub wheel_accel: Vec<f64>,
    /// Joint drive torques [N m]: the applied ones for free joints, the
    /// torque the drive must deliver for prescribed ones.
    pub joint_torque: Vec<f64>,
}

impl Accelerations {
    /// All zero, sized for `sc`.
    pub fn zeros(sc: &Spacecraft) -> Self {
        Accelerations {
            omega_dot_b: Vector3::zeros(),
            a_i: Vector3::zeros(),
            theta_ddot: vec![0.0; sc.n_joints()],
            wheel_accel: vec![0.0; sc.n_wheels()],
            joint_torque: vec![0.0; sc.n_joints()],
        }
    }
}

/// The wrench the parent applies to appendage j (and its subtree) through
/// joint j, in B: the constraint wrench plus the motor torque along the axis.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct JointWrench {
    /// Force on the child [N], B components.
    pub force_b: Vector3<f64>,
    /// Moment on the child about the joint point [N m], B components. Its
    /// component along the joint axis equals the joint motor torque.
    pub moment_b: Vector3<f64>,
}

/// The joint-space dynamics with the bus eliminated ([`Multibody::joint_coupling`]).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct JointCoupling {
    /// Joint inertia with the bus free, row-major n x n [kg m^2].
    pub s: Vec<f64>,
    /// Joint forces at zero joint acceleration with the bus free [N m].
    pub h: Vec<f64>,
    /// Bus angular acceleration at zero joint acceleration, B [rad/s^2].
    pub bus_free_omega_dot_b: Vector3<f64>,
    /// Bus-joint coupling column `K_wj` of each joint and `K_ww^-1 K_wj`.
    pub k_wj: Vec<Vector3<f64>>,
    pub x: Vec<Vector3<f64>>,
}

impl JointCoupling {
    fn resize(&mut self, n: usize) {
        if self.h.len() != n {
            self.s = vec![0.0; n * n];
            self.h = vec![0.0; n];
            self.k_wj = vec![Vector3::zeros(); n];
            self.x = vec![Vector3::zeros(); n];
        }
    }

    /// Bus angular acceleration for joint accelerations `theta_ddot`, B [rad/s^2].
    pub fn bus_omega_dot_b(&self, theta_ddot: &[f64]) -> Vector3<f64> {
        self.bus_free_omega_dot_b - self.x.iter().zip(theta_ddot).map(|(x, a)| x * *a).sum::<Vector3<f64>>()
    }
}

/// The craft's momentum as a linear map of its speeds at given joint angles
/// ([`Multibody::momentum_map_into`]), all in B: with `h_w` each rotor's axial
/// momentum `J_w (e_w . omega_b + Omega_w)`, the angular momentum about the
/// system CoM is `H = K omega_b + sum_j c_j theta_dot_j + sum_w e_w h_w` and
/// the linear momentum `P = M v_b - s x omega_b + sum_j l_j theta_dot_j`
/// (`v_b` the bus CoM velocity, `s` the first moment about the bus CoM).
/// `K` is the bus rows' block of [`Multibody::joint_coupling`]'s reduced
/// system (the inertia about the system CoM less the rotors' axial inertia)
/// and `c_j` its bus-joint columns.
#[derive(Debug, Clone)]
pub struct MomentumMap {
    /// `K` [kg m^2] and its Cholesky factor.
    k_b_kg_m2: Matrix3<f64>,
    k_chol: nalgebra::Cholesky<f64, nalgebra::U3>,
    /// `c_j` [kg m^2], `l_j` [kg m], per joint.
    pub angular: Vec<Vector3<f64>>,
    pub linear: Vec<Vector3<f64>>,
    /// First moment about the bus CoM [kg m] and total mass [kg].
    pub first_moment_b: Vector3<f64>,
    pub mass_kg: f64,
    /// Every body's CoM from the bus CoM [m].
    pub com_b_m: Vec<Vector3<f64>>,
}

impl MomentumMap {
    /// Sized for `sc` (values set by [`Multibody::momentum_map_into`]).
    pub fn new(sc: &Spacecraft) -> Self {
        let n = sc.n_joints();
        MomentumMap {
            k_b_kg_m2: Matrix3::identity(),
            k_chol: nalgebra::Cholesky::new(Matrix3::identity()).expect("the identity is positive definite"),
            angular: vec![Vector3::zeros(); n],
            linear: vec![Vector3::zeros(); n],
            first_moment_b: Vector3::zeros(),
            mass_kg: 0.0,
            com_b_m: vec![Vector3::zeros(); n + 1],
        }
    }

    /// `K` [kg m^2].
    pub fn k_b(&self) -> &Matrix3<f64> {
        &self.k_b_kg_m2
    }

    /// `K^-1 x`.
    pub fn solve_k(&self, x: &Vector3<f64>) -> Vector3<f64> {
        self.k_chol.solve(x)
    }
}

/// Which rows of the reduced system [`Multibody::assemble`] fills.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Rows {
    /// Every row, the joints' own spring-dampers in the joint rows or not.
    All { springs: bool },
    /// The bus rows and the bus-joint coupling columns only: all that the
    /// bus needs when every joint acceleration is prescribed.
    Bus,
}

/// A spacecraft plus preallocated scratch for repeated evaluations.
/// Results are returned explicitly; what is kept between calls is the poses
/// of the last joint angles and their composite inertias, reused by an
/// evaluation at the same angles.
#[derive(Debug, Clone)]
pub struct Multibody {
    sc: Spacecraft,
    /// Parent index of every body (the bus is its own).
    parent: Vec<usize>,
    poses: Poses,
    /// The joint angles `poses` were computed for (None: not computed yet).
    poses_theta: Option<Vec<f64>>,
    omega: Vec<Vector3<f64>>,
    alpha: Vec<Vector3<f64>>,
    acc: Vec<Vector3<f64>>,
    sub_n: Vec<Vector3<f64>>,
    sub_f: Vec<Vector3<f64>>,
    sub_a: Vec<Matrix3<f64>>,
    sub_s: Vec<Vector3<f64>>,
    sub_m: Vec<f64>,
    u: Vec<Vector3<f64>>,
    w: Vec<Vector3<f64>>,
    /// Linear part `p_j x e_j` of each joint's motion subspace about the bus CoM.
    s_lin: Vec<Vector3<f64>>,
    /// Sum over rotors of `J e e^T` (constant, B).
    rotor_axial_b: Matrix3<f64>,
    k: DMatrix<f64>,
    rhs: DVector<f64>,
    /// Free-joint sub-system when some joints are prescribed.
    k_free: Vec<f64>,
    rhs_free: Vec<f64>,
    free_rows: Vec<usize>,
    x_full: Vec<f64>,
    /// `sub_a`, `sub_s`, `sub_m`, `s_lin`, `u`, `w` are those of `poses`.
    composites_current: bool,
}

impl Multibody {
    pub fn new(sc: Spacecraft) -> Self {
        let nb = sc.bodies.len();
        let n = 3 + sc.n_joints();
        Multibody {
            parent: (0..nb).map(|k| sc.bodies[k].joint.as_ref().map_or(0, |j| j.parent)).collect(),
            poses: Poses::new(&sc),
            poses_theta: None,
            omega: vec![Vector3::zeros(); nb],
            alpha: vec![Vector3::zeros(); nb],
            acc: vec![Vector3::zeros(); nb],
            sub_n: vec![Vector3::zeros(); nb],
            sub_f: vec![Vector3::zeros(); nb],
            sub_a: vec![Matrix3::zeros(); nb],
            sub_s: vec![Vector3::zeros(); nb],
            sub_m: vec![0.0; nb],
            u: vec![Vector3::zeros(); nb],
            w: vec![Vector3::zeros(); nb],
            s_lin: vec![Vector3::zeros(); nb],
            rotor_axial_b: sc.wheels.iter().map(|w| w.axis_b.into_inner() * w.axis_b.transpose() * w.spin_inertia_kg_m2).sum(),
            k: DMatrix::zeros(n, n),
            rhs: DVector::zeros(n),
            k_free: Vec::with_capacity(n * n),
            rhs_free: Vec::with_capacity(n),
            free_rows: Vec::with_capacity(n),
            x_full: vec![0.0; n],
            composites_current: false,
            sc,
        }
    }

    pub fn spacecraft(&self) -> &Spacecraft {
        &self.sc
    }

    /// Body poses at the angles of the last evaluation (or [`Self::update_poses`]).
    pub fn poses(&self) -> &Poses {
        &self.poses
    }

    /// The body poses for joint angles `theta_rad`, computed unless they are
    /// already those of these angles (bit for bit): a caller that needs the
    /// poses of the state about to be evaluated (the recorder, the
    /// disturbances) shares them with that evaluation.
    pub fn update_poses(&mut self, theta_rad: &[f64]) -> &Poses {
        let same = self.poses_theta.as_ref().is_some_and(|t| t.len() == theta_rad.len() && t.iter().zip(theta_rad).all(|(a, b)| a.to_bits() == b.to_bits()));
        if !same {
            self.composites_current = false;
            self.poses.update(&self.sc, theta_rad);
            let t = self.poses_theta.get_or_insert_with(Vec::new);
            t.clear();
            t.extend_from_slice(theta_rad);
        }
        &self.poses
    }

    /// Refreshes poses and body angular velocities (in B) for `state`.
    fn kinematics(&mut self, state: &State) {
        self.update_poses(&state.theta);
        self.omega[0] = state.omega_b;
        for k in 1..self.sc.bodies.len() {
            let p = self.parent[k];
            self.omega[k] = self.omega[p] + self.poses.bodies[k].axis_b * state.theta_dot[k - 1];
        }
    }

    /// Angular and CoM accelerations of every body (inertial derivatives, in
    /// B) for bus accelerations `(omega_dot_b, a_b)` and joint accelerations
    /// `theta_ddot` (all zero gives the velocity-product terms `Ndot nu`).
    fn body_accelerations(&mut self, state: &State, omega_dot_b: Vector3<f64>, a_b: Vector3<f64>, theta_ddot: Option<&[f64]>) {
        self.alpha[0] = omega_dot_b;
        self.acc[0] = a_b;
        for k in 1..self.sc.bodies.len() {
            let p = self.parent[k];
            let (pose, ppose) = (&self.poses.bodies[k], &self.poses.bodies[p]);
            let (wp, wk) = (self.omega[p], self.omega[k]);
            let d = pose.joint_b_m - ppose.com_b_m;
            let a_joint = self.acc[p] + self.alpha[p].cross(&d) + wp.cross(&wp.cross(&d));
            let mut alpha = self.alpha[p] + wp.cross(&pose.axis_b) * state.theta_dot[k - 1];
            if let Some(tdd) = theta_ddot {
                alpha += pose.axis_b * tdd[k - 1];
            }
            let rho = pose.com_b_m - pose.joint_b_m;
            self.acc[k] = a_joint + alpha.cross(&rho) + wk.cross(&wk.cross(&rho));
            self.alpha[k] = alpha;
        }
    }

    /// Per-body wrench `M t_dot + W M t - w_ext` (about each CoM, in B),
    /// summed over subtrees about the bus CoM into `sub_n`, `sub_f`. Wheel
    /// rotors (balanced, at the bus CoM) are added to the bus.
    fn subtree_wrenches(&mut self, state: &State, loads: Option<&Loads>, wheel_accel: Option<&[f64]>) {
        let nb = self.sc.bodies.len();
        for k in 0..nb {
            let pose = &self.poses.bodies[k];
            let (i, wk) = (pose.inertia_b_kg_m2, self.omega[k]);
            let mut tau = i * self.alpha[k] + wk.cross(&(i * wk));
            let mut f = self.acc[k] * self.sc.bodies[k].mass_kg;
            if let Some(l) = loads {
                if k == 0 {
                    tau -= l.torque_b;
                    f -= l.force_b;
                } else {
                    if let Some(t) = l.body_torque_b.get(k - 1) {
                        tau -= t;
                    }
                    if let Some(fe) = l.body_force_b.get(k - 1) {
                        f -= fe;
                    }
                }
            }
            self.sub_n[k] = tau + pose.com_b_m.cross(&f);
            self.sub_f[k] = f;
        }
        // The bus inertia includes the rotors as installed (locked), so each
        // rotor adds only its relative spin: J e Omega_dot + J Omega (omega_b x e).
        let w0 = self.omega[0];
        for (iw, wheel) in self.sc.wheels.iter().enumerate() {
            let e = wheel.axis_b.into_inner();
            let spin_accel = wheel_accel.map_or(0.0, |a| a[iw]);
            self.sub_n[0] += (e * spin_accel + w0.cross(&e) * state.wheel_speed[iw]) * wheel.spin_inertia_kg_m2;
        }
        for k in (1..nb).rev() {
            let p = self.parent[k];
            let (n, f) = (self.sub_n[k], self.sub_f[k]);
            self.sub_n[p] += n;
            self.sub_f[p] += f;
        }
    }

    /// Composite inertias about the bus CoM (in B) of every subtree, without
    /// the wheel rotors: rotational block `sub_a`, first moment `sub_s`, mass
    /// `sub_m` (kept while the poses are unchanged).
    fn composite_inertias(&mut self) {
        if self.composites_current {
            return;
        }
        self.composites_current = true;
        let nb = self.sc.bodies.len();
        for k in 0..nb {
            let pose = &self.poses.bodies[k];
            let m = self.sc.bodies[k].mass_kg;
            let r = pose.com_b_m;
            self.sub_a[k] = pose.inertia_b_kg_m2 + (Matrix3::identity() * r.norm_squared() - r * r.transpose()) * m;
            self.sub_s[k] = r * m;
            self.sub_m[k] = m;
        }
        for k in (1..nb).rev() {
            let p = self.parent[k];
            let (a, s, m) = (self.sub_a[k], self.sub_s[k], self.sub_m[k]);
            self.sub_a[p] += a;
            self.sub_s[p] += s;
            self.sub_m[p] += m;
        }
        // u_j, w_j: angular and linear parts of IC_sub(j) S_j, S_j = [e_j; p_j x e_j].
        for k in 1..nb {
            let pose = &self.poses.bodies[k];
            let (e, pe) = (pose.axis_b, pose.joint_b_m.cross(&pose.axis_b));
            self.s_lin[k] = pe;
            self.u[k] = self.sub_a[k] * e + self.sub_s[k].cross(&pe);
            self.w[k] = pe * self.sub_m[k] - self.sub_s[k].cross(&e);
        }
    }

    /// `S_i^T x` for the twist `x = [ang; lin]` about the bus CoM.
    #[inline]
    /// Valid after [`Self::composite_inertias`].
    fn project(&self, k: usize, ang: &Vector3<f64>, lin: &Vector3<f64>) -> f64 {
        self.poses.bodies[k].axis_b.dot(ang) + self.s_lin[k].dot(lin)
    }

    /// Joint-space forward dynamics: solves `H nudot = T - C nu` for `state` under `loads`.
    pub fn forward_dynamics(&mut self, state: &State, loads: &Loads) -> Result<Accelerations, DynamicsError> {
        let mut out = Accelerations::zeros(&self.sc);
        self.forward_dynamics_into(state, loads, &mut out)?;
        Ok(out)
    }

    /// As [`Self::forward_dynamics`], writing into `out` (no allocation).
    pub fn forward_dynamics_into(&mut self, state: &State, loads: &Loads, out: &mut Accelerations) -> Result<(), DynamicsError> {
        self.assemble(state, loads, Rows::All { springs: true });
        let nj = self.sc.n_joints();
        for j in 0..nj {
            out.joint_torque[j] = loads.joint_torque[j];
        }
        if loads.prescribed_theta_ddot.iter().all(Option::is_none) {
            if !spd_solve_in_place(self.k.as_mut_slice(), self.rhs.as_mut_slice()) {
                return Err(DynamicsError::SingularMassMatrix);
            }
        } else {
            self.solve_with_prescribed(loads, out)?;
        }
        self.finish(state, loads, out);
        Ok(())
    }

    /// As [`Self::forward_dynamics_into`] when every joint's acceleration is
    /// prescribed (`loads.prescribed_theta_ddot` all `Some`; otherwise it is
    /// that call): only the bus rows are assembled and solved, and
    /// `out.joint_torque` is left at the applied torques (the drive torques
    /// the prescription takes are not computed).
    pub fn prescribed_dynamics_into(&mut self, state: &State, loads: &Loads, out: &mut Accelerations) -> Result<(), DynamicsError> {
        let nj = self.sc.n_joints();
        if nj == 0 || loads.prescribed_theta_ddot.len() != nj || loads.prescribed_theta_ddot.iter().any(Option::is_none) {
            return self.forward_dynamics_into(state, loads, out);
        }
        self.assemble(state, loads, Rows::Bus);
        out.joint_torque.copy_from_slice(&loads.joint_torque);
        // K_ww x_w = rhs_w - K_wj theta_ddot, in the order of solve_with_prescribed.
        let n = self.rhs.len();
        let kd = self.k.as_slice();
        let mut k_ww = [0.0; 9];
        let mut b = [0.0; 3];
        for r in 0..3 {
            let mut v = self.rhs[r];
            for c in 3..n {
                v -= kd[r * n + c] * loads.prescribed_theta_ddot[c - 3].unwrap_or_default();
            }
            b[r] = v;
            for c in 0..3 {
                k_ww[c * 3 + r] = if r >= c { kd[c * n + r] } else { kd[r * n + c] };
            }
        }
        if !spd_solve_in_place(&mut k_ww, &mut b) {
            return Err(DynamicsError::SingularMassMatrix);
        }
        self.rhs.fixed_rows_mut::<3>(0).copy_from_slice(&b);
        for c in 3..n {
            self.rhs[c] = loads.prescribed_theta_ddot[c - 3].unwrap_or_default();
        }
        self.finish(state, loads, out);
        Ok(())
    }

    /// The accelerations from the solution `x = [omega_dot_b; theta_ddot]` in `self.rhs`.
    fn finish(&self, state: &State, loads: &Loads, out: &mut Accelerations) {
        let nj = self.sc.n_joints();
        let (m, s) = (self.sub_m[0], self.sub_s[0]);
        let inv_m = 1.0 / m;
        let wdot = Vector3::new(self.rhs[0], self.rhs[1], self.rhs[2]);
        let mut x_v = -self.sub_f[0] + s.cross(&wdot); // H_vw = -s^x
        for j in 1..=nj {
            out.theta_ddot[j - 1] = self.rhs[2 + j];
            x_v -= self.w[j] * self.rhs[2 + j];
        }
        x_v *= inv_m;
        let c_ib = dcm_from_quat(&state.q_bi).transpose();
        out.omega_dot_b = wdot;
        out.a_i = c_ib * x_v;
        for (iw, wheel) in self.sc.wheels.iter().enumerate() {
            out.wheel_accel[iw] = loads.wheel_torque[iw] / wheel.spin_inertia_kg_m2 - wheel.axis_b.dot(&wdot);
        }
    }

    /// Assembles the reduced system `K x = rhs`, `x = [omega_dot_b; theta_ddot]`
    /// (bus translation and wheel spins eliminated; lower triangle of K), the rows `rows`.
    fn assemble(&mut self, state: &State, loads: &Loads, rows: Rows) {
        let nb = self.sc.bodies.len();
        let nj = nb - 1;
        self.kinematics(state);
        self.body_accelerations(state, Vector3::zeros(), Vector3::zeros(), None);
        self.subtree_wrenches(state, Some(loads), None);
        self.composite_inertias();

        // Right-hand side T - C nu, bus-speed rows in B.
        let rhs_v = -self.sub_f[0];
        let mut rhs_w = -self.sub_n[0];
        for (iw, wheel) in self.sc.wheels.iter().enumerate() {
            // Eliminate the wheel rows J (e.omega_dot + Omega_dot) = tau_w.
            rhs_w -= wheel.axis_b.into_inner() * loads.wheel_torque[iw];
        }
        let (m, s) = (self.sub_m[0], self.sub_s[0]);
        let s_x = skew(&s);
        // Eliminate the bus translation: x_v = (rhs_v - H_vw w_dot - sum w_j thdd_j) / M.
        // With the wheel torque as input the rotors spin freely about their
        // axes, so their axial inertia drops out of the bus block.
        let inv_m = 1.0 / m;
        let k_ww = self.sub_a[0] + s_x * s_x * inv_m - self.rotor_axial_b;
        let r0 = rhs_w - s.cross(&rhs_v) * inv_m;
        self.rhs.fixed_rows_mut::<3>(0).copy_from(&r0);
        // Only the lower triangle is filled: the Cholesky solve reads no more.
        let n = 3 + nj;
        let kd = self.k.as_mut_slice();
        for c in 0..3 {
            for r in c..3 {
                kd[c * n + r] = k_ww[(r, c)];
            }
        }
        for j in 1..nb {
            let col = self.u[j] - s.cross(&self.w[j]) * inv_m;
            for c in 0..3 {
                kd[c * n + 2 + j] = col[c];
            }
            let Rows::All { springs } = rows else { continue };
            // e_j . (moment about the joint point) = e.n_O - e.(p x f) = e.n_O + (p x e).f
            let pose_e = self.poses.bodies[j].axis_b;
            let gen = pose_e.dot(&self.sub_n[j]) + self.s_lin[j].dot(&self.sub_f[j]);
            let spring = if springs { self.sc.joint(j).spring_torque_nm(state.theta[j - 1], state.theta_dot[j - 1]) } else { 0.0 };
            self.rhs[2 + j] = loads.joint_torque[j - 1] + spring - gen - self.w[j].dot(&rhs_v) * inv_m;
            // Translation coupling for every pair, then S_i^T IC_sub(j) S_j
            // for i ancestor-or-self of j (other pairs have no H^B entry).
            for i in 1..=j {
                kd[(2 + i) * n + 2 + j] = -self.w[i].dot(&self.w[j]) * inv_m;
            }
            let mut i = j;
            while i != 0 {
                kd[(2 + i) * n + 2 + j] += self.poses.bodies[i].axis_b.dot(&self.u[j]) + self.s_lin[i].dot(&self.w[j]);
                i = self.parent[i];
            }
        }
    }

    /// The joint-space dynamics with the bus rotation eliminated, at `state`
    /// under `loads` (the joints' spring-dampers left out):
    /// `S theta_ddot = h + tau`, where `tau` are joint torques on top of
    /// `loads.joint_torque`. `S = K_jj - K_jw K_ww^-1 K_wj` is each joint's
    /// inertia with the bus free (the Schur complement of the bus block),
    /// `h` the joint forces of the velocity products, the applied loads and
    /// the wheel torques with the bus free. Frozen over a step, it lets the
    /// fast joint states be sub-stepped alone ([`crate::substep`]).
    pub fn joint_coupling(&mut self, state: &State, loads: &Loads, out: &mut JointCoupling) -> Result<(), DynamicsError> {
        self.assemble(state, loads, Rows::All { springs: false });
        let nj = self.sc.n_joints();
        let n = 3 + nj;
        let kd = self.k.as_slice();
        let at = |r: usize, c: usize| if r >= c { kd[c * n + r] } else { kd[r * n + c] };
        let k_ww = Matrix3::from_fn(|r, c| at(r, c));
        let chol = k_ww.cholesky().ok_or(DynamicsError::SingularMassMatrix)?;
        let y = chol.solve(&Vector3::new(self.rhs[0], self.rhs[1], self.rhs[2]));
        out.resize(nj);
        for j in 0..nj {
            out.k_wj[j] = Vector3::new(at(0, 3 + j), at(1, 3 + j), at(2, 3 + j));
            out.x[j] = chol.solve(&out.k_wj[j]);
        }
        for i in 0..nj {
            out.h[i] = self.rhs[3 + i] - out.k_wj[i].dot(&y);
            for j in 0..=i {
                let v = at(3 + i, 3 + j) - out.k_wj[i].dot(&out.x[j]);
                out.s[i * nj + j] = v;
                out.s[j * nj + i] = v;
            }
        }
        out.bus_free_omega_dot_b = y;
        Ok(())
    }

    /// Writes the momentum map at joint angles `theta_rad` ([`MomentumMap`])
    /// into `out` (sized by [`MomentumMap::new`] for this craft); the poses are
    /// shared with an evaluation at the same angles. `Err` if `K` is not
    /// positive definite.
    pub fn momentum_map_into(&mut self, theta_rad: &[f64], out: &mut MomentumMap) -> Result<(), DynamicsError> {
        self.update_poses(theta_rad);
        self.composite_inertias();
        let (m, s) = (self.sub_m[0], self.sub_s[0]);
        let inv_m = 1.0 / m;
        let s_x = skew(&s);
        // As in `assemble`: the bus block and the bus-joint columns of the reduced system.
        let k = self.sub_a[0] + s_x * s_x * inv_m - self.rotor_axial_b;
        out.k_chol = nalgebra::Cholesky::new(k).ok_or(DynamicsError::SingularMassMatrix)?;
        out.k_b_kg_m2 = k;
        for j in 1..self.sc.bodies.len() {
            out.angular[j - 1] = self.u[j] - s.cross(&self.w[j]) * inv_m;
            out.linear[j - 1] = self.w[j];
        }
        for (c, b) in out.com_b_m.iter_mut().zip(&self.poses.bodies) {
            *c = b.com_b_m;
        }
        out.first_moment_b = s;
        out.mass_kg = m;
        Ok(())
    }

    /// Solves the reduced system when some joint accelerations are given:
    /// `K_ff x_f = rhs_f - K_fp x_p`, then each prescribed row yields the
    /// extra drive torque `K_p. x - rhs_p` on top of the applied one. On
    /// return `self.rhs` holds the full solution `x`.
    fn solve_with_prescribed(&mut self, loads: &Loads, out: &mut Accelerations) -> Result<(), DynamicsError> {
        let n = self.rhs.len();
        let kd = self.k.as_slice();
        let k_at = |r: usize, c: usize| if r >= c { kd[c * n + r] } else { kd[r * n + c] };
        let prescribed = |r: usize| if r < 3 { None } else { loads.prescribed_theta_ddot[r - 3] };
        self.free_rows.clear();
        self.free_rows.extend((0..n).filter(|&r| prescribed(r).is_none()));
        let nf = self.free_rows.len();
        self.k_free.clear();
        self.k_free.resize(nf * nf, 0.0);
        self.rhs_free.clear();
        for (a, &r) in self.free_rows.iter().enumerate() {
            let mut b = self.rhs[r];
            for c in 3..n {
                if let Some(x) = prescribed(c) {
                    b -= k_at(r, c) * x;
                }
            }
            self.rhs_free.push(b);
            for (bi, &c) in self.free_rows.iter().enumerate() {
                self.k_free[bi * nf + a] = k_at(r, c);
            }
        }
        if !spd_solve_in_place(&mut self.k_free, &mut self.rhs_free) {
            return Err(DynamicsError::SingularMassMatrix);
        }
        let x = &mut self.x_full;
        for (a, &r) in self.free_rows.iter().enumerate() {
            x[r] = self.rhs_free[a];
        }
        for r in 3..n {
            if let Some(xp) = prescribed(r) {
                x[r] = xp;
            }
        }
        for r in 3..n {
            if prescribed(r).is_some() {
                let row: f64 = (0..n).map(|c| k_at(r, c) * x[c]).sum();
                out.joint_torque[r - 3] = loads.joint_torque[r - 3] + row - self.rhs[r];
            }
        }
        self.rhs.as_mut_slice().copy_from_slice(x);
        Ok(())
    }

    /// The mass matrix H in nu order (`v_i` inertial), dense.
    pub fn mass_matrix(&mut self, q_bi: &nalgebra::Vector4<f64>, theta: &[f64]) -> DMatrix<f64> {
        self.update_poses(theta);
        self.composite_inertias();
        let (nb, nw) = (self.sc.bodies.len(), self.sc.n_wheels());
        let n = 6 + (nb - 1) + nw;
        let mut h = DMatrix::zeros(n, n);
        let c_bi = dcm_from_quat(q_bi);
        let c_ib = c_bi.transpose();
        let s_x = skew(&self.sub_s[0]);
        let a = self.sub_a[0];
        for (iw, wheel) in self.sc.wheels.iter().enumerate() {
            let e = wheel.axis_b.into_inner();
            let jw = wheel.spin_inertia_kg_m2;
            h.fixed_view_mut::<3, 1>(0, 5 + nb + iw).copy_from(&(e * jw));
            h.fixed_view_mut::<1, 3>(5 + nb + iw, 0).copy_from(&(e * jw).transpose());
            h[(5 + nb + iw, 5 + nb + iw)] = jw;
        }
        // v_B = C_BI v_i, so the v columns of H are those of H^B times C_BI.
        h.fixed_view_mut::<3, 3>(0, 0).copy_from(&a);
        h.fixed_view_mut::<3, 3>(0, 3).copy_from(&(s_x * c_bi));
        h.fixed_view_mut::<3, 3>(3, 0).copy_from(&(c_ib * s_x.transpose()));
        h.fixed_view_mut::<3, 3>(3, 3).copy_from(&(Matrix3::identity() * self.sub_m[0]));
        for j in 1..nb {
            let c = 5 + j;
            h.fixed_view_mut::<3, 1>(0, c).copy_from(&self.u[j]);
            h.fixed_view_mut::<1, 3>(c, 0).copy_from(&self.u[j].transpose());
            let wv = c_ib * self.w[j];
            h.fixed_view_mut::<3, 1>(3, c).copy_from(&wv);
            h.fixed_view_mut::<1, 3>(c, 3).copy_from(&wv.transpose());
            let mut i = j;
            loop {
                let v = self.project(i, &self.u[j], &self.w[j]);
                h[(5 + i, c)] = v;
                h[(c, 5 + i)] = v;
                match self.parent[i] {
                    0 => break,
                    p => i = p,
                }
            }
        }
        h
    }

    /// `C(q, nu) nu` in nu order: the generalized forces of the velocity
    /// products alone (no loads, zero generalized acceleration).
    pub fn bias_forces(&mut self, state: &State) -> DVector<f64> {
        self.kinematics(state);
        self.body_accelerations(state, Vector3::zeros(), Vector3::zeros(), None);
        self.subtree_wrenches(state, None, None);
        self.generalized(&state.q_bi)
    }

    /// Projects the subtree wrenches onto nu (`N^T w`).
    fn generalized(&self, q_bi: &nalgebra::Vector4<f64>) -> DVector<f64> {
        let (nb, nw) = (self.sc.bodies.len(), self.sc.n_wheels());
        let mut out = DVector::zeros(6 + (nb - 1) + nw);
        out.fixed_rows_mut::<3>(0).copy_from(&self.sub_n[0]);
        out.fixed_rows_mut::<3>(3).copy_from(&(dcm_from_quat(q_bi).transpose() * self.sub_f[0]));
        for j in 1..nb {
            let pose = &self.poses.bodies[j];
            out[5 + j] = pose.axis_b.dot(&(self.sub_n[j] - pose.joint_b_m.cross(&self.sub_f[j])));
        }
        // Rotor rows: e.(w_r x J e e^T w_r) = 0, so C nu has no wheel entries.
        out
    }

    /// Wrench through every joint (appendage order) for `state`, `loads`
    /// and the accelerations `acc` (normally those from
    /// [`Self::forward_dynamics`]). This is the inverse-dynamics half of the
    /// NOC (paper Eqs. 6 and 15 rearranged for the constraint wrench).
    pub fn joint_wrenches(&mut self, state: &State, loads: &Loads, acc: &Accelerations) -> Vec<JointWrench> {
        self.kinematics(state);
        let a_b = dcm_from_quat(&state.q_bi) * acc.a_i;
        self.body_accelerations(state, acc.omega_dot_b, a_b, Some(&acc.theta_ddot));
        self.subtree_wrenches(state, Some(loads), Some(&acc.wheel_accel));
        (1..self.sc.bodies.len())
            .map(|j| {
                let p = self.poses.bodies[j].joint_b_m;
                JointWrench { force_b: self.sub_f[j], moment_b: self.sub_n[j] - p.cross(&self.sub_f[j]) }
            })
            .collect()
    }
}

/// Failures of a dynamics evaluation.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum DynamicsError {
    #[error("mass matrix is not positive definite (degenerate spacecraft or non-finite state)")]
    SingularMassMatrix,

}
