//! The flight software's own nominal model of the articulated craft: lumped
//! inertia I_sys(theta_est) (Eq. 26) and the inverse dynamics of the NOC
//! model (Eqs. 6 and 15 rearranged for the constraint wrench), from which
//! the articulation coupling torque on the bus is fed forward.
//!
//! Built on `heliotrope-model` (poses, Eq. 26); independent of the truth-side
//! dynamics crate, against which a dev-dependency test checks it.
//!
//! Inverse dynamics, in the bus frame B about the bus CoM, for bus angular
//! velocity `w`, angular acceleration `wdot`, joint angles/rates/accelerations
//! and rotor spin rates (relative to the bus):
//! * body kinematics by a parent-to-child sweep (ERRATA E1-E3): `w_k = w_p +
//!   e_k thdot_k`, `alpha_k = alpha_p + w_p x e_k thdot_k + e_k thddot_k`,
//!   CoM accelerations relative to the bus CoM acceleration `a_0`;
//! * `a_0` from free translation (`sum m_k a_k = F_ext`, zero by default:
//!   gravity is common to all bodies in free fall);
//! * required per-body wrenches `I_k alpha_k + w_k x I_k w_k`, `m_k a_k`,
//!   summed over subtrees: the joint wrenches (force on the child, moment
//!   about the joint point) and, at the root, the torque the rotors must
//!   apply to the bus: `u = sum_k (tau_k + r_k x f_k) - J_ax wdot + w x h_rel - tau_ext`
//!   with `J_ax = sum J e e^T` and `h_rel = sum J Omega e` (the bus inertia
//!   includes the rotors as installed, as in the model crate).
//!
//! With the joints at rest this is exactly the lumped rigid body:
//! `u = (I_sys - J_ax) wdot + w x (I_sys w + h_rel) - tau_ext`. The
//! articulation coupling torque is the rest: `u(thdot, thddot) - u(0, 0)`.

use heliotrope_model::{lumped_inertia, Poses, Spacecraft};
use nalgebra::{Matrix3, Vector3};

/// Wrench the parent applies to appendage j (and its subtree) through the joint, in B.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct JointWrench {
    /// Force on the child [N].
    pub force_b: Vector3<f64>,
    /// Moment on the child about the joint point [N m]; its axial component is the drive torque.
    pub moment_b: Vector3<f64>,
}

/// Nominal multibody model with preallocated scratch. Call
/// [`Nominal::set_angles`] when the joint estimate changes; every result is returned explicitly.
#[derive(Debug, Clone)]
pub struct Nominal {
    sc: Spacecraft,
    parent: Vec<usize>,
    poses: Poses,
    i_sys: Matrix3<f64>,
    com_sys_b: Vector3<f64>,
    rotor_axial: Matrix3<f64>,
    omega: Vec<Vector3<f64>>,
    alpha: Vec<Vector3<f64>>,
    acc: Vec<Vector3<f64>>,
    sub_n: Vec<Vector3<f64>>,
    sub_f: Vec<Vector3<f64>>,
    zero_wheels: Vec<f64>,
    /// Scratch: one joint's rate and acceleration, the others zero.
    single_rate: Vec<f64>,
    single_acc: Vec<f64>,
}

impl Nominal {
    pub fn new(sc: Spacecraft) -> Self {
        let nb = sc.bodies.len();
        let parent = (0..nb).map(|k| sc.bodies[k].joint.as_ref().map_or(0, |j| j.parent)).collect();
        let rotor_axial = sc.wheels.iter().map(|w| w.axis_b.into_inner() * w.axis_b.transpose() * w.spin_inertia_kg_m2).sum();
        let mut n = Nominal {
            parent,
            poses: Poses::new(&sc),
            i_sys: Matrix3::zeros(),
            com_sys_b: Vector3::zeros(),
            rotor_axial,
            omega: vec![Vector3::zeros(); nb],
            alpha: vec![Vector3::zeros(); nb],
            acc: vec![Vector3::zeros(); nb],
            sub_n: vec![Vector3::zeros(); nb],
            sub_f: vec![Vector3::zeros(); nb],
            single_rate: vec![0.0; nb - 1],
            single_acc: vec![0.0; nb - 1],
            zero_wheels: vec![0.0; sc.n_wheels()],
            sc,
        };
        n.set_angles(&vec![0.0; nb - 1]);
        n
    }

    pub fn spacecraft(&self) -> &Spacecraft {
        &self.sc
    }

    pub fn n_joints(&self) -> usize {
        self.sc.n_joints()
    }

    /// Refreshes the poses and I_sys (Eq. 26) for the estimated joint angles.
    pub fn set_angles(&mut self, theta_rad: &[f64]) {
        self.poses.update(&self.sc, theta_rad);
        let l = lumped_inertia(&self.sc, &self.poses);
        self.i_sys = l.inertia_b_kg_m2;
        self.com_sys_b = l.com_b_m;
    }

    pub fn poses(&self) -> &Poses {
        &self.poses
    }

    /// Lumped inertia I_sys about the system CoM, in B [kg m^2] (Eq. 26).
    pub fn i_sys_b_kg_m2(&self) -> Matrix3<f64> {
        self.i_sys
    }

    /// `I_sys - sum J e e^T`: the inertia the wheel torques see (rotors spin freely about their axes).
    pub fn i_eff_b_kg_m2(&self) -> Matrix3<f64> {
        self.i_sys - self.rotor_axial
    }

    /// Sum of rotor relative momenta `sum J Omega e` in B [N m s].
    pub fn h_rotors_b_nms(&self, wheel_speed_rad_s: &[f64]) -> Vector3<f64> {
        self.sc.wheels.iter().zip(wheel_speed_rad_s).map(|(w, s)| w.axis_b.into_inner() * (w.spin_inertia_kg_m2 * s)).sum()
    }

    /// Kinematic sweep and per-body required wrenches, summed over subtrees.
    fn sweep(&mut self, omega_b: &Vector3<f64>, omega_dot_b: &Vector3<f64>, theta_dot: &[f64], theta_ddot: &[f64], force_ext_b: &Vector3<f64>) {
        let nb = self.sc.bodies.len();
        self.omega[0] = *omega_b;
        self.alpha[0] = *omega_dot_b;
        self.acc[0] = Vector3::zeros();
        for k in 1..nb {
            let p = self.parent[k];
            let (pose, ppose) = (&self.poses.bodies[k], &self.poses.bodies[p]);
            let (wp, e) = (self.omega[p], pose.axis_b);
            let wk = wp + e * theta_dot[k - 1];
            let d = pose.joint_b_m - ppose.com_b_m;
            let a_joint = self.acc[p] + self.alpha[p].cross(&d) + wp.cross(&wp.cross(&d));
            let alpha = self.alpha[p] + wp.cross(&e) * theta_dot[k - 1] + e * theta_ddot[k - 1];
            let rho = pose.com_b_m - pose.joint_b_m;
            self.acc[k] = a_joint + alpha.cross(&rho) + wk.cross(&wk.cross(&rho));
            self.omega[k] = wk;
            self.alpha[k] = alpha;
        }
        // Free translation: sum m_k (a_0 + delta_k) = F_ext.
        let mass = self.sc.total_mass_kg();
        let a0 = (force_ext_b - self.sc.bodies.iter().zip(&self.acc).map(|(b, a)| a * b.mass_kg).sum::<Vector3<f64>>()) / mass;
        for k in 0..nb {
            let pose = &self.poses.bodies[k];
            let (i, w) = (pose.inertia_b_kg_m2, self.omega[k]);
            let f = (self.acc[k] + a0) * self.sc.bodies[k].mass_kg;
            self.sub_n[k] = i * self.alpha[k] + w.cross(&(i * w)) + pose.com_b_m.cross(&f);
            self.sub_f[k] = f;
        }
        for k in (1..nb).rev() {
            let p = self.parent[k];
            let (n, f) = (self.sub_n[k], self.sub_f[k]);
            self.sub_n[p] += n;
            self.sub_f[p] += f;
        }
    }

    /// Torque the wheel rotors must apply to the bus (about the bus CoM, in
    /// B) for the given motion, with known external torque `torque_ext_b` on the bus.
    #[allow(clippy::too_many_arguments)]
    pub fn bus_torque_required_b(
        &mut self,
        omega_b: &Vector3<f64>,
        omega_dot_b: &Vector3<f64>,
        theta_dot: &[f64],
        theta_ddot: &[f64],
        wheel_speed_rad_s: &[f64],
        torque_ext_b: &Vector3<f64>,
    ) -> Vector3<f64> {
        self.sweep(omega_b, omega_dot_b, theta_dot, theta_ddot, &Vector3::zeros());
        self.sub_n[0] - self.rotor_axial * omega_dot_b + omega_b.cross(&self.h_rotors_b_nms(wheel_speed_rad_s)) - torque_ext_b
    }

    /// The articulation coupling torque: what the moving joints add to the
    /// torque the wheels must apply to the bus, `u(thdot, thddot) - u(0, 0)`
    /// at the same bus motion. Feeding it forward cancels the torque the
    /// arrays put on the bus.
    pub fn coupling_torque_b(&mut self, omega_b: &Vector3<f64>, omega_dot_b: &Vector3<f64>, theta_dot: &[f64], theta_ddot: &[f64]) -> Vector3<f64> {
        self.sweep(omega_b, omega_dot_b, theta_dot, theta_ddot, &Vector3::zeros());
        self.sub_n[0] - self.rest_torque_b(omega_b, omega_dot_b)
    }

    /// `u(0, 0)`, the bus torque of the sweep with every joint at rest: the
    /// rigid body's `I_sys wdot + w x (I_sys w)` about the system CoM (the
    /// sweep's sum of body torques and moments of their forces, which add to
    /// zero with no external force, in closed form; the same to rounding:
    /// test `joints_at_rest_reduce_to_lumped_isys`).
    fn rest_torque_b(&self, omega_b: &Vector3<f64>, omega_dot_b: &Vector3<f64>) -> Vector3<f64> {
        self.i_sys * omega_dot_b + omega_b.cross(&(self.i_sys * omega_b))
    }

    /// As [`Self::coupling_torque_b`] with each joint's share scaled by
    /// `gain[j]`: `sum_j gain_j (u(joint j moving alone) - u(0, 0))` (the
    /// cross terms between two moving joints, products of their rates, are
    /// second order and left out).
    pub fn coupling_torque_scaled_b(&mut self, omega_b: &Vector3<f64>, omega_dot_b: &Vector3<f64>, theta_dot: &[f64], theta_ddot: &[f64], gain: &[f64]) -> Vector3<f64> {
        if theta_dot.iter().zip(theta_ddot).all(|(r, a)| *r == 0.0 && *a == 0.0) {
            // No joint moving: no share, and no sweep to run for it.
            return Vector3::zeros();
        }
        let (mut rate, mut acc) = (std::mem::take(&mut self.single_rate), std::mem::take(&mut self.single_acc));
        let rest = self.rest_torque_b(omega_b, omega_dot_b);
        let mut total = Vector3::zeros();
        for j in 0..theta_dot.len() {
            if theta_dot[j] == 0.0 && theta_ddot[j] == 0.0 {
                continue;
            }
            (rate[j], acc[j]) = (theta_dot[j], theta_ddot[j]);
            self.sweep(omega_b, omega_dot_b, &rate, &acc, &Vector3::zeros());
            total += (self.sub_n[0] - rest) * gain[j];
            (rate[j], acc[j]) = (0.0, 0.0);
        }
        (self.single_rate, self.single_acc) = (rate, acc);
        total
    }

    /// Joint wrenches (appendage order) for the given motion and external
    /// bus force, written into `out` (length n_joints).
    pub fn joint_wrenches_into(
        &mut self,
        omega_b: &Vector3<f64>,
        omega_dot_b: &Vector3<f64>,
        theta_dot: &[f64],
        theta_ddot: &[f64],
        force_ext_b: &Vector3<f64>,
        out: &mut [JointWrench],
    ) {
        self.sweep(omega_b, omega_dot_b, theta_dot, theta_ddot, force_ext_b);
        for (j, w) in out.iter_mut().enumerate() {
            let p = self.poses.bodies[j + 1].joint_b_m;
            *w = JointWrench { force_b: self.sub_f[j + 1], moment_b: self.sub_n[j + 1] - p.cross(&self.sub_f[j + 1]) };
        }
    }

    /// The system's angular momentum about its CoM per unit rate of joint
    /// `j` (appendage order) with the bus at rest, in B [kg m^2]:
    /// `c_j = sum_{k in subtree(j)} I_k e_j + m_k (r_k - r_c) x (e_j x (r_k - p_j))`.
    pub fn joint_momentum_b(&self, j: usize) -> Vector3<f64> {
        let k0 = j + 1;
        let (e, p) = (self.poses.bodies[k0].axis_b, self.poses.bodies[k0].joint_b_m);
        let mut c = Vector3::zeros();
        for k in k0..self.sc.bodies.len() {
            // Body k is in joint j's subtree when its chain of parents reaches k0.
            let mut a = k;
            while a > k0 {
                a = self.parent[a];
            }
            if a != k0 {
                continue;
            }
            let pose = &self.poses.bodies[k];
            let r = pose.com_b_m;
            c += pose.inertia_b_kg_m2 * e + (r - self.com_sys_b).cross(&(e.cross(&(r - p)))) * self.sc.bodies[k].mass_kg;
        }
        c
    }

    /// Lumped rigid-body torque `I_eff wdot + w x (I_sys w + h_rel)` (the
    /// heritage single-body law with I_sys(theta)); equals
    /// [`Self::bus_torque_required_b`] with the joints at rest.
    pub fn lumped_torque_b(&self, omega_b: &Vector3<f64>, omega_dot_b: &Vector3<f64>, wheel_speed_rad_s: &[f64]) -> Vector3<f64> {
        self.i_eff_b_kg_m2() * omega_dot_b + omega_b.cross(&(self.i_sys * omega_b + self.h_rotors_b_nms(wheel_speed_rad_s)))
    }

    /// A zero wheel-speed vector of the right length (for callers without tachometers).
    pub fn zero_wheel_speeds(&self) -> &[f64] {
        &self.zero_wheels
    }
}
