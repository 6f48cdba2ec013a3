//! Flexible hinges (joint spring-dampers) against the closed form of the
//! lumped model, on the sample mission's truth craft
//! (`examples/spacecraft/flexible.toml`).
//!
//! Linearised about its rest angle with zero velocity, a single hinge j of
//! stiffness k and damping c in a tree whose other degrees of freedom are free
//! (generalized force zero) rings as one damped oscillator:
//! `x_j'' = -(H^-1)_jj (k x_j + c x_j')`, so `omega_n^2 = k / S_jj` and
//! `zeta = c / (2 sqrt(k S_jj))` with `S_jj = 1 / (H^-1)_jj` the hinge's
//! inertia with the rest of the craft free (the Schur complement of H). Held
//! joints drop out of H. The decay is started from the linear mode's own
//! initial condition: the rest configuration with generalized speeds along
//! the mode shape `H^-1 e_j` (a plain deflection with everything else at rest
//! would ring about a configuration shifted by O(deflection), biasing S_jj at
//! first order). The frequency is measured from the zero crossings (spaced
//! exactly half a damped period `pi / omega_d`), the decay rate
//! `sigma = zeta omega_n` from the hinge rate at the crossings (which decays
//! exactly as `exp(-sigma t)` for a damped oscillator), then
//! `omega_n = sqrt(omega_d^2 + sigma^2)`. README: validation/dynamics/.

mod common;

use common::load;
use heliotrope_dynamics::{momentum, propagate, JointCoupling, Loads, Method, Multibody, PropagateOptions, State};
use heliotrope_model::Spacecraft;
use nalgebra::{DMatrix, DVector, SymmetricEigen, Vector3, Vector4};

/// Tight DOP853: integration error far below the figures measured here.
const DOP853: Method = Method::Dop853 { rtol: 1e-12, atol: 1e-12 };
/// Samples per period for the crossing interpolation.
const SAMPLES_PER_PERIOD: f64 = 400.0;
/// Periods of ringing measured.
const PERIODS: f64 = 12.0;

/// Joint index (body order without the bus) of the body named `name`.
fn joint_index(sc: &Spacecraft, name: &str) -> usize {
    sc.bodies.iter().position(|b| b.name == name).expect("body in flexible.toml") - 1
}

/// The rest configuration: drives at their (arbitrary) angles, every hinge at its rest angle.
fn rest_state(sc: &Spacecraft) -> State {
    let mut s = State::rest(sc);
    s.q_bi = Vector4::new(0.2, -0.1, 0.3, 0.9).normalize();
    for (j, th) in s.theta.iter_mut().enumerate() {
        let joint = sc.joint(j + 1);
        *th = if joint.is_flexible() { joint.rest_angle_rad } else { 0.4 - 0.7 * j as f64 };
    }
    s
}

/// The linear mode of hinge `j` with the nu rows `free` free (all others
/// held) at `state`'s configuration: its shape `H^-1 e_j / (H^-1)_jj` over nu
/// (1 on the hinge, 0 on held rows) and the hinge's inertia `S_jj = 1 / (H^-1)_jj`
/// [kg m^2], H restricted to the free rows.
fn hinge_mode(sc: &Spacecraft, state: &State, free: &[usize], j: usize) -> (Vec<f64>, f64) {
    let h = Multibody::new(sc.clone()).mass_matrix(&state.q_bi, &state.theta);
    let h_free = DMatrix::from_fn(free.len(), free.len(), |r, c| h[(free[r], free[c])]);
    let row = free.iter().position(|&r| r == 6 + j).expect("the hinge is free");
    let mut e = DVector::zeros(free.len());
    e[row] = 1.0;
    let column = h_free.cholesky().expect("H is SPD").solve(&e);
    let mut shape = vec![0.0; sc.n_dof()];
    for (a, &r) in free.iter().enumerate() {
        shape[r] = column[a] / column[row];
    }
    (shape, 1.0 / column[row])
}

/// Closed form of hinge `j` of inertia `s_jj`: `(omega_n [rad/s], zeta)`.
fn closed_form(sc: &Spacecraft, j: usize, s_jj: f64) -> (f64, f64) {
    let joint = sc.joint(j + 1);
    let (k, c) = (joint.stiffness_nm_rad, joint.damping_nm_s_rad);
    ((k / s_jj).sqrt(), c / (2.0 * (k * s_jj).sqrt()))
}

/// `state` with generalized speeds `nu`.
fn with_speeds(state: &State, nu: &[f64]) -> State {
    let nj = state.theta.len();
    let mut s = state.clone();
    s.omega_b = Vector3::new(nu[0], nu[1], nu[2]);
    s.v_i = Vector3::new(nu[3], nu[4], nu[5]);
    s.theta_dot.copy_from_slice(&nu[6..6 + nj]);
    s.wheel_speed.copy_from_slice(&nu[6 + nj..]);
    s
}

/// Damped frequency and decay rate measured from a sampled free decay of hinge `j`.
#[derive(Debug)]
struct Ringing {
    omega_d: f64,
    sigma: f64,
    crossings: usize,
}

impl Ringing {
    fn omega_n(&self) -> f64 {
        self.omega_d.hypot(self.sigma)
    }
    fn zeta(&self) -> f64 {
        self.sigma / self.omega_n()
    }
}

/// Least-squares slope of `y` against `x`.
fn slope(x: &[f64], y: &[f64]) -> f64 {
    let n = x.len() as f64;
    let (mx, my) = (x.iter().sum::<f64>() / n, y.iter().sum::<f64>() / n);
    let sxy: f64 = x.iter().zip(y).map(|(a, b)| (a - mx) * (b - my)).sum();
    let sxx: f64 = x.iter().map(|a| (a - mx).powi(2)).sum();
    sxy / sxx
}

/// Zero crossings of `x = theta_j - rest` (cubic Hermite on each sample
/// interval from theta and theta_dot, root by bisection) and the rate there.
fn measure(samples: &[(f64, State)], j: usize, rest: f64) -> Ringing {
    let (mut times, mut log_rates) = (Vec::new(), Vec::new());
    for w in samples.windows(2) {
        let ((t0, s0), (t1, s1)) = (&w[0], &w[1]);
        let (x0, x1) = (s0.theta[j] - rest, s1.theta[j] - rest);
        if x0 * x1 >= 0.0 {
            continue;
        }
        let hh = t1 - t0;
        let (v0, v1) = (s0.theta_dot[j] * hh, s1.theta_dot[j] * hh);
        let x = |u: f64| {
            let (u2, u3) = (u * u, u * u * u);
            (2.0 * u3 - 3.0 * u2 + 1.0) * x0 + (u3 - 2.0 * u2 + u) * v0 + (-2.0 * u3 + 3.0 * u2) * x1 + (u3 - u2) * v1
        };
        let dx = |u: f64| ((6.0 * u * u - 6.0 * u) * x0 + (3.0 * u * u - 4.0 * u + 1.0) * v0 + (-6.0 * u * u + 6.0 * u) * x1 + (3.0 * u * u - 2.0 * u) * v1) / hh;
        let (mut lo, mut hi) = (0.0, 1.0);
        for _ in 0..60 {
            let mid = 0.5 * (lo + hi);
            if x(lo) * x(mid) <= 0.0 {
                hi = mid;
            } else {
                lo = mid;
            }
        }
        let u = 0.5 * (lo + hi);
        times.push(t0 + u * hh);
        log_rates.push(dx(u).abs().ln());
    }
    let index: Vec<f64> = (0..times.len()).map(|k| k as f64).collect();
    Ringing { omega_d: std::f64::consts::PI / slope(&index, &times), sigma: -slope(&times, &log_rates), crossings: times.len() }
}

/// Integrates `s0` under `loads` for `PERIODS` periods of `omega_n`, `SAMPLES_PER_PERIOD` samples each.
fn ring(sc: &Spacecraft, s0: &State, loads: &Loads, omega_n: f64) -> Vec<(f64, State)> {
    let period = 2.0 * std::f64::consts::PI / omega_n;
    let samples = (PERIODS * SAMPLES_PER_PERIOD) as usize + 1;
    let mut mb = Multibody::new(sc.clone());
    propagate(&mut mb, s0, loads, PERIODS * period, PropagateOptions { method: DOP853, samples }).unwrap().1
}

/// What one free decay of a hinge gave against its closed form.
struct Comparison {
    s_jj: f64,
    omega_n: f64,
    zeta: f64,
    measured: Ringing,
}

impl Comparison {
    /// Relative errors of the measured omega_n and zeta.
    fn errors(&self) -> (f64, f64) {
        ((self.measured.omega_n() - self.omega_n) / self.omega_n, (self.measured.zeta() - self.zeta) / self.zeta)
    }
}

/// Rings the linear mode of `shape` (over nu, 1 on hinge `j`) at
/// `amplitude_rad` on hinge `j` from the rest configuration, the nu rows
/// `free` free and the other joints held, and measures hinge `j`.
fn ring_mode(sc: &Spacecraft, free: &[usize], j: usize, shape: &[f64], omega_n: f64, amplitude_rad: f64) -> Ringing {
    let nu: Vec<f64> = shape.iter().map(|x| x * amplitude_rad * omega_n).collect();
    let mut loads = Loads::zero(sc);
    loads.prescribed_theta_ddot = (0..sc.n_joints()).map(|i| (!free.contains(&(6 + i))).then_some(0.0)).collect();
    let measured = measure(&ring(sc, &with_speeds(&rest_state(sc), &nu), &loads, omega_n), j, sc.joint(j + 1).rest_angle_rad);
    assert!(measured.crossings as f64 >= 2.0 * PERIODS - 1.0, "{measured:?}");
    measured
}

/// Rings hinge `j` alone along its linear mode at `amplitude_rad` (the nu
/// rows `free` free, the other joints held) against its closed form.
fn ring_hinge(sc: &Spacecraft, free: &[usize], j: usize, amplitude_rad: f64) -> Comparison {
    let (shape, s_jj) = hinge_mode(sc, &rest_state(sc), free, j);
    let (omega_n, zeta) = closed_form(sc, j, s_jj);
    Comparison { s_jj, omega_n, zeta, measured: ring_mode(sc, free, j, &shape, omega_n, amplitude_rad) }
}

/// The sample craft with only the +Y panel's hinge flexible (the -Y panel's
/// spring-damper removed: it swings freely).
fn one_flexible_hinge() -> (Spacecraft, usize) {
    let mut sc = load("flexible");
    let other = joint_index(&sc, "array_my_panel");
    let joint = sc.bodies[other + 1].joint.as_mut().unwrap();
    joint.stiffness_nm_rad = 0.0;
    joint.damping_nm_s_rad = 0.0;
    let j = joint_index(&sc, "array_py_panel");
    (sc, j)
}

/// Relative tolerance on omega_n and zeta at 1 mrad. The residual is the
/// amplitude-dependent nonlinearity (the velocity products and the
/// configuration dependence of H): O(amplitude^2), measured 4.9e-7 at
/// 10 mrad and 4.1 times that at 20 mrad (`residual_is_the_amplitude_nonlinearity`),
/// so ~5e-9 at 1 mrad (measured 3e-9 to 7e-9). The crossing interpolation
/// (cubic Hermite, 400 samples per period) and DOP853 at 1e-12 add < 1e-10.
/// 5e-8 is 10 times the expected nonlinearity.
const TOL_AT_1_MRAD: f64 = 5e-8;

/// Relative tolerance on omega_n and zeta of the two coupled panel modes at
/// 1 urad. With two modes the quadratic terms of one excite the other at
/// O(a^2); that response beats with the measured one and biases the decay
/// rate read at the crossings at O(a) (measured 1.5e-8, 1.6e-7, 1.6e-6,
/// 1.6e-5 at 1, 10, 100, 1000 urad), so these run at 1 urad, where DOP853
/// at 1e-12 is still exact enough (the residual keeps scaling). 2e-7 is 10
/// times the measured residual.
const TOL_COUPLED_AT_1_URAD: f64 = 2e-7;

/// Prints a comparison and checks both relative errors against `tol`.
fn report(label: &str, c: &Comparison, tol: f64) {
    let (ef, ez) = c.errors();
    let tau = std::f64::consts::TAU;
    println!(
        "{label}: S_jj {:.6} kg m^2, closed form f_n {:.6} Hz zeta {:.6e}; measured f_n {:.6} Hz zeta {:.6e} ({} crossings); rel. errors {ef:.2e} {ez:.2e}",
        c.s_jj,
        c.omega_n / tau,
        c.zeta,
        c.measured.omega_n() / tau,
        c.measured.zeta(),
        c.measured.crossings
    );
    assert!(ef.abs() <= tol && ez.abs() <= tol, "{label}: frequency {ef:e}, damping {ez:e}");
}

#[test]
fn panel_mode_with_everything_else_free_matches_the_closed_form() {
    let (sc, j) = one_flexible_hinge();
    let free: Vec<usize> = (0..sc.n_dof()).collect();
    report("everything free", &ring_hinge(&sc, &free, j, 1e-3), TOL_AT_1_MRAD);
}

#[test]
fn panel_mode_with_drives_held_matches_the_closed_form_and_the_joint_coupling() {
    // The drives (and the other panel) held, as by a stepper's holding
    // torque; bus and wheels free. S_jj is then also the hinge's diagonal
    // entry of Multibody::joint_coupling (each joint's inertia with the bus
    // free), computed by the fast path rather than from the dense H.
    let sc = load("flexible");
    let j = joint_index(&sc, "array_py_panel");
    let nj = sc.n_joints();
    let free: Vec<usize> = (0..6).chain([6 + j]).chain(6 + nj..sc.n_dof()).collect();
    let c = ring_hinge(&sc, &free, j, 1e-3);
    report("drives held", &c, TOL_AT_1_MRAD);
    let mut coupling = JointCoupling::default();
    Multibody::new(sc.clone()).joint_coupling(&rest_state(&sc), &Loads::zero(&sc), &mut coupling).unwrap();
    let s_fast = coupling.s[j * nj + j];
    let (body, joint) = (&sc.bodies[j + 1], sc.joint(j + 1));
    let i_cantilevered = body.inertia_kg_m2[(0, 0)] + body.mass_kg * joint.child_com_m.norm_squared();
    println!("drives held: joint_coupling S_jj {s_fast:.6} kg m^2, cantilevered {i_cantilevered:.6}");
    assert!(((s_fast - c.s_jj) / c.s_jj).abs() <= 1e-12, "joint_coupling S_jj {s_fast} vs Schur complement of H {}", c.s_jj);
    // With the bus free the hinge inertia is below the cantilevered one.
    assert!(c.s_jj < i_cantilevered, "S_jj {} vs cantilevered {i_cantilevered}", c.s_jj);
}

#[test]
fn residual_is_the_amplitude_nonlinearity() {
    // Doubling the amplitude multiplies the frequency residual by ~4 (O(a^2)):
    // the residual is the finite amplitude, not an error in the closed form
    // or the integration. At 20 mrad the frequency residual is far above the
    // 1-mrad figure, so the closed form is only the small-amplitude limit.
    let (sc, j) = one_flexible_hinge();
    let free: Vec<usize> = (0..sc.n_dof()).collect();
    let e10 = ring_hinge(&sc, &free, j, 10e-3).errors().0;
    let e20 = ring_hinge(&sc, &free, j, 20e-3).errors().0;
    let ratio = e20 / e10;
    println!("frequency residual at 10 mrad {e10:.3e}, at 20 mrad {e20:.3e}, ratio {ratio:.3}");
    assert!((3.6..=4.4).contains(&ratio), "ratio {ratio}");
}

#[test]
fn coupled_panel_modes_with_drives_held_match_the_generalized_eigenproblem() {
    // The craft as flown: both panels flexible, the drives held. The two
    // hinge modes couple through the bus, and the lumped model's closed form
    // is the generalized eigenproblem K phi = omega^2 H phi over the free rows
    // (bus, both hinges, wheels; K = k on the hinge diagonal). Both panels
    // have the same c / k, so the damping is proportional (C = (c/k) K), the
    // modes stay uncoupled and zeta_m = (c/k) omega_m / 2.
    let sc = load("flexible");
    let (py, my, nj) = (joint_index(&sc, "array_py_panel"), joint_index(&sc, "array_my_panel"), sc.n_joints());
    let (jp, jm) = (sc.joint(py + 1), sc.joint(my + 1));
    let beta = jp.damping_nm_s_rad / jp.stiffness_nm_rad;
    assert!((jm.damping_nm_s_rad / jm.stiffness_nm_rad - beta).abs() <= 1e-15 * beta, "damping not proportional");
    let free: Vec<usize> = (0..6).chain([6 + py, 6 + my]).chain(6 + nj..sc.n_dof()).collect();
    let rest = rest_state(&sc);
    let h = Multibody::new(sc.clone()).mass_matrix(&rest.q_bi, &rest.theta);
    let h_free = DMatrix::from_fn(free.len(), free.len(), |r, c| h[(free[r], free[c])]);
    // nu row 6 + j is joint j, the joint of body j + 1.
    let k_free = DMatrix::from_fn(free.len(), free.len(), |r, c| if r == c && (free[r] == 6 + py || free[r] == 6 + my) { sc.joint(free[r] - 5).stiffness_nm_rad } else { 0.0 });
    // With H = L L^T: L^-1 K L^-T y = omega^2 y, phi = L^-T y.
    let l_inv = h_free.cholesky().expect("H is SPD").l().try_inverse().expect("L is invertible");
    let eig = SymmetricEigen::new(&l_inv * &k_free * l_inv.transpose());
    let row_py = free.iter().position(|&r| r == 6 + py).unwrap();
    let mut modes = 0;
    for (m, &lambda) in eig.eigenvalues.iter().enumerate() {
        if lambda <= 1e-9 * k_free.max() {
            continue; // the rigid-body and wheel rows: no stiffness
        }
        let phi = l_inv.transpose() * eig.eigenvectors.column(m);
        let mut shape = vec![0.0; sc.n_dof()];
        for (a, &r) in free.iter().enumerate() {
            shape[r] = phi[a] / phi[row_py];
        }
        let omega_n = lambda.sqrt();
        let zeta = 0.5 * beta * omega_n;
        // s_jj: the mode's effective hinge inertia k / omega^2.
        let ring_at = |amplitude_rad: f64| Comparison { s_jj: jp.stiffness_nm_rad / lambda, omega_n, zeta, measured: ring_mode(&sc, &free, py, &shape, omega_n, amplitude_rad) };
        let (small, larger) = (ring_at(1e-6), ring_at(1e-5));
        report(&format!("coupled mode {m} (-Y panel {:+.3} of +Y), 1 urad", shape[6 + my]), &small, TOL_COUPLED_AT_1_URAD);
        // The damping residual is first order in the amplitude (see TOL_COUPLED_AT_1_URAD): x10.
        let ratio = larger.errors().1 / small.errors().1;
        println!("coupled mode {m}: damping residual at 10 urad {:.3e}, ratio to 1 urad {ratio:.2}", larger.errors().1);
        assert!((8.0..=12.0).contains(&ratio), "mode {m}: damping residual ratio {ratio}");
        modes += 1;
    }
    assert_eq!(modes, 2);
}

/// Kinetic plus spring energy [J].
fn energy(mb: &mut Multibody, s: &State) -> f64 {
    let sc = mb.spacecraft().clone();
    let spring: f64 = (0..sc.n_joints())
        .map(|j| {
            let joint = sc.joint(j + 1);
            0.5 * joint.stiffness_nm_rad * (s.theta[j] - joint.rest_angle_rad).powi(2)
        })
        .sum();
    momentum(mb, s).kinetic_energy + spring
}

#[test]
fn ringing_conserves_momentum_and_dissipates_what_the_dampers_take() {
    // Both panels deflected (plain deflections, 50 and -30 mrad from rest),
    // the drives swinging freely, the bus tumbling and the wheels spinning:
    // the spring-dampers are internal, so the angular momentum about the
    // system CoM is constant, and the mechanical energy falls by exactly the
    // work of the dampers, integral of sum c_j theta_dot_j^2 dt.
    let sc = load("flexible");
    let mut s0 = rest_state(&sc);
    s0.omega_b = Vector3::new(0.01, -0.02, 0.015);
    s0.wheel_speed = vec![150.0, -120.0, 90.0, -60.0];
    for (j, dtheta) in [(joint_index(&sc, "array_py_panel"), 0.05), (joint_index(&sc, "array_my_panel"), -0.03)] {
        s0.theta[j] += dtheta;
    }
    s0.theta_dot[joint_index(&sc, "array_py")] = 0.02;
    let (duration, n) = (10.0, 10_001);
    let mut mb = Multibody::new(sc.clone());
    let (_, samples) = propagate(&mut mb, &s0, &Loads::zero(&sc), duration, PropagateOptions { method: DOP853, samples: n }).unwrap();
    let h0 = momentum(&mut mb, &s0).h_sys_i;
    let e0 = energy(&mut mb, &s0);
    let power: Vec<f64> = samples.iter().map(|(_, s)| (0..sc.n_joints()).map(|j| sc.joint(j + 1).damping_nm_s_rad * s.theta_dot[j].powi(2)).sum()).collect();
    let dt = duration / (n - 1) as f64;
    let (mut dissipated, mut worst_h, mut worst_e) = (0.0, 0.0_f64, 0.0_f64);
    for k in (2..n).step_by(2) {
        // Simpson over each pair of intervals: error ~ (2 omega dt)^4 / 180 ~ 1e-9 relative.
        dissipated += dt / 3.0 * (power[k - 2] + 4.0 * power[k - 1] + power[k]);
        let s = &samples[k].1;
        worst_h = worst_h.max((momentum(&mut mb, s).h_sys_i - h0).norm() / h0.norm());
        worst_e = worst_e.max((energy(&mut mb, s) - (e0 - dissipated)).abs());
    }
    // Relative to the whole run's damper work.
    let worst_e = worst_e / dissipated;
    let e1 = energy(&mut mb, &samples[n - 1].1);
    println!(
        "10 s ringing: |h| drift {worst_h:.2e}; energy {e0:.6e} -> {e1:.6e} J, damper work {dissipated:.6e} J, energy balance worst {worst_e:.2e} of the damper work"
    );
    // DOP853 at 1e-12: momentum to ~1e-13 relative (measured 2.8e-14); 1e-10
    // is far above that and far below any missing internal reaction.
    assert!(worst_h <= 1e-10, "momentum drift {worst_h:e}");
    // Simpson at 1 ms on a power oscillating at up to 2 x 3 Hz: (2 omega dt)^4 / 180
    // bounds it by ~1e-8 of the damper work (measured 7e-11).
    assert!(worst_e <= 1e-8, "energy balance {worst_e:e}");
    assert!(dissipated > 1e-3 * e0, "the dampers took too little to test: {dissipated:e} of {e0:e}");
}
