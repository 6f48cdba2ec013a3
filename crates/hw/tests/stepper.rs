//! Issue 4 must-show for the array drive, integrated with heliotrope-dynamics:
//! the stepper's torque is the joint torque, so the bus takes the reaction.
//! * a 4 deg command moves the joint 4 deg within one step in the specified time;
//! * with no external torque, system angular momentum is conserved through
//!   the step to 1e-9 relative;
//! * a load above the holding torque makes the drive miss steps in whole
//!   electrical cycles (4 full steps), one below it does not.

use heliotrope_dynamics::integrate::Rk4;
use heliotrope_dynamics::{momentum, Loads, Multibody, State};
use heliotrope_hw::spec::{s_to_ns, DEG};
use heliotrope_hw::{ArrayDrive, ArrayDriveSpec, DriveMode, StepperOutput};
use heliotrope_model::Spacecraft;
use nalgebra::Vector3;

const REFERENCE: &str = include_str!("../../../examples/spacecraft/reference.toml");

struct Rig {
    j_axis: f64,
    mb: Multibody,
    rk: Rk4,
    state: State,
    y: Vec<f64>,
    loads: Loads,
    drives: Vec<ArrayDrive>,
    t_ns: i64,
    dt_ns: i64,
}

impl Rig {
    /// Reference craft; drive 0 steps array_py, drive 1 holds array_my locked.
    fn new(omega_b0: Vector3<f64>) -> Self {
        let mut sc = Spacecraft::from_toml_str(REFERENCE).unwrap();
        let s0 = ArrayDriveSpec { joint: "array_py".into(), ..ArrayDriveSpec::default() };
        let s1 = ArrayDriveSpec { joint: "array_my".into(), mode: DriveMode::Locked, ..ArrayDriveSpec::default() };
        let drives = vec![ArrayDrive::new(s0, 0.0), ArrayDrive::new(s1, 0.0)];
        for d in &drives {
            d.apply_reflected_inertia(&mut sc).unwrap();
        }
        // Array inertia about its joint axis: 0.35 + 4 * 0.55^2 + reflected.
        let j_axis = 0.35 + 4.0 * 0.55 * 0.55 + drives[0].spec().reflected_inertia_kg_m2();
        let dt = drives[0].recommended_dt_s(j_axis);
        let dt_ns = (dt * 1e9 / 1e5).floor() as i64 * 100_000; // round down to 0.1 ms
        let mb = Multibody::new(sc.clone());
        let rk = Rk4::new(&mb);
        let mut state = State::rest(&sc);
        state.omega_b = omega_b0;
        let mut y = vec![0.0; State::packed_len(&sc)];
        state.pack(&mut y);
        Rig { j_axis, loads: Loads::zero(&sc), mb, rk, state, y, drives, t_ns: 0, dt_ns }
    }

    /// One dynamics step; `load_nm` is an extra internal (harness) torque on joint 0.
    fn step(&mut self, load_nm: f64) -> StepperOutput {
        let mut out0 = None;
        for (j, d) in self.drives.iter_mut().enumerate() {
            let o = d.torque(self.t_ns, self.state.theta[j], self.state.theta_dot[j]);
            self.loads.joint_torque[j] = o.torque_nm + if j == 0 { load_nm } else { 0.0 };
            if j == 0 {
                out0 = Some(o);
            }
        }
        self.rk.step(&mut self.mb, &self.loads, &mut self.y, self.dt_ns as f64 * 1e-9).unwrap();
        self.state.unpack_from(&self.y);
        self.t_ns += self.dt_ns;
        out0.unwrap()
    }

    fn h(&mut self) -> Vector3<f64> {
        momentum(&mut self.mb, &self.state).h_sys_i
    }
}

#[test]
fn four_degree_step_in_specified_time_with_momentum_conserved() {
    let mut rig = Rig::new(Vector3::new(0.01, 0.005, -0.003));
    println!("dt = {} ms", rig.dt_ns as f64 * 1e-6);
    let step = rig.drives[0].spec().step_rad();
    let t_move = rig.drives[0].spec().move_duration_s(4.0 * DEG);
    assert!((t_move - 4.5).abs() < 1e-12, "1 deg/s with 2 deg/s^2 ramps: {t_move}");
    let h0 = rig.h();
    let wx0 = rig.state.omega_b.x;
    assert!(rig.drives[0].command_angle(0, 4.0 * DEG));
    assert!(!rig.drives[1].command_angle(0, 4.0 * DEG), "a locked drive refuses commands");
    let mut worst: f64 = 0.0;
    let mut min_wx = wx0;
    // The specified time: the profile's duration plus the settling time.
    let t_spec = t_move + rig.drives[0].settle_time_s(rig.j_axis, 0.0);
    let end_ns = s_to_ns(t_spec + 1.0);
    let (mut err_at_t_move, mut err_at_t_spec) = (f64::NAN, f64::NAN);
    while rig.t_ns < end_ns {
        let o = rig.step(0.0);
        assert_eq!(o.slip_full_steps, 0);
        let h = rig.h();
        worst = worst.max((h - h0).norm() / h0.norm());
        min_wx = min_wx.min(rig.state.omega_b.x);
        if err_at_t_move.is_nan() && rig.t_ns >= s_to_ns(t_move) {
            err_at_t_move = rig.state.theta[0] - 4.0 * DEG;
        }
        if err_at_t_spec.is_nan() && rig.t_ns >= s_to_ns(t_spec) {
            err_at_t_spec = rig.state.theta[0] - 4.0 * DEG;
        }
    }
    let target = rig.drives[0].target_rad();
    println!("step {:.4} deg, target quantised to {:.4} deg; t_move {t_move} s, t_spec {t_spec:.3} s", step / DEG, target / DEG);
    println!("error vs 4 deg: at t_move {:.5} deg, at t_spec {:.5} deg, 1 s later {:.5} deg; locked joint {:.2e} deg", err_at_t_move / DEG, err_at_t_spec / DEG, (rig.state.theta[0] - 4.0 * DEG) / DEG, rig.state.theta[1] / DEG);
    println!("max |h - h0| / |h0| = {worst:.2e}; bus omega_x dipped by {:.3e} rad/s", wx0 - min_wx);
    assert!((target - 4.0 * DEG).abs() <= 0.5 * step);
    assert!(err_at_t_spec.abs() <= step, "at the specified time: {} deg", err_at_t_spec / DEG);
    assert!((rig.state.theta[0] - target).abs() <= 0.01 * step);
    assert!(rig.state.theta[1].abs() < step, "locked joint held");
    assert!(worst < 1e-9, "momentum drift {worst}");
    // The bus took the reaction: it counter-rotated about the joint axis while the array turned.
    assert!(wx0 - min_wx > 1e-3, "bus reaction {}", wx0 - min_wx);
}

#[test]
fn load_below_holding_torque_misses_no_steps() {
    let mut rig = Rig::new(Vector3::zeros());
    let spec = rig.drives[0].spec().clone();
    let d_f = spec.full_step_rad();
    // Held against 80 % of the holding torque: static lag asin(0.8) 2/pi full steps.
    while rig.t_ns < s_to_ns(2.0) {
        assert_eq!(rig.step(0.8 * spec.holding_torque_nm).slip_full_steps, 0);
    }
    let lag = rig.state.theta[0] / d_f;
    let expect = 0.8f64.asin() * 2.0 / std::f64::consts::PI;
    println!("static deflection {lag:.4} full steps (expected {expect:.4})");
    assert!((lag - expect).abs() < 1e-3);
    // A 4 deg move against an opposing load of half the holding torque
    // (applied as a step at t = 0) completes without missing a step, lagging
    // by the static deflection. (Reversing the 80 % load at once would be a
    // 160 % load step, whose overshoot does pull the rotor out: physical.)
    let mut rig = Rig::new(Vector3::zeros());
    rig.drives[0].command_angle(0, 4.0 * DEG);
    let end = s_to_ns(spec.move_duration_s(4.0 * DEG) + 1.0);
    while rig.t_ns < end {
        assert_eq!(rig.step(-0.5 * spec.holding_torque_nm).slip_full_steps, 0);
    }
    let back = (rig.drives[0].target_rad() - rig.state.theta[0]) / d_f;
    let expect = 0.5f64.asin() * 2.0 / std::f64::consts::PI;
    assert!((back - expect).abs() < 1e-3, "lag {back} vs {expect}");
}

#[test]
fn load_above_holding_torque_misses_whole_electrical_cycles() {
    let mut rig = Rig::new(Vector3::zeros());
    let spec = rig.drives[0].spec().clone();
    let d_f = spec.full_step_rad();
    // A 0.2 s pulse of 1.5x the holding torque, then release and settle.
    while rig.t_ns < s_to_ns(0.2) {
        rig.step(1.5 * spec.holding_torque_nm);
    }
    let mut last = rig.step(0.0);
    while rig.t_ns < s_to_ns(3.0) {
        last = rig.step(0.0);
    }
    let theta = rig.state.theta[0];
    println!("after the pulse: joint at {:.3} full steps, driver believes {:.3}, slip {} full steps", theta / d_f, last.field_angle_rad / d_f, last.slip_full_steps);
    assert_eq!(last.field_angle_rad, 0.0, "open loop: the driver does not know");
    assert!(last.slip_full_steps != 0 && last.slip_full_steps % 4 == 0);
    // Settled on a stable equilibrium a whole number of electrical cycles away.
    assert!((theta / d_f + last.slip_full_steps as f64).abs() < 0.05);
}

#[test]
fn unpowered_drive_rests_on_a_detent() {
    let mut rig = Rig::new(Vector3::zeros());
    rig.drives[0].set_mode(DriveMode::Unpowered);
    let d_f = rig.drives[0].spec().full_step_rad();
    // A small load below the detent torque deflects it by less than a quarter full step.
    let t_d = rig.drives[0].spec().detent_torque_nm;
    while rig.t_ns < s_to_ns(3.0) {
        rig.step(0.5 * t_d);
    }
    let x = rig.state.theta[0] / d_f;
    let expect = 0.5f64.asin() / std::f64::consts::TAU;
    assert!((x - expect).abs() < 1e-2, "{x} vs {expect}");
}

#[test]
fn rigid_motion_follows_the_profile_the_compliant_drive_tracks() {
    // The stiff-drive motion ends exactly on the commanded (rounded) target,
    // its rate integrates to its angle, and its acceleration to its rate.
    let spec = heliotrope_hw::ArrayDriveSpec::default();
    let mut drive = heliotrope_hw::ArrayDrive::new(spec.clone(), 0.0);
    assert!(drive.command_angle(0, 4f64.to_radians()));
    let dt_ns = 1_000_000;
    let (mut theta, mut rate) = (0.0, 0.0);
    let mut prev = drive.rigid_motion(0);
    let end_ns = heliotrope_hw::spec::s_to_ns(spec.move_duration_s(4f64.to_radians())) + 10 * dt_ns;
    let mut t = 0;
    while t < end_ns {
        t += dt_ns;
        let m = drive.rigid_motion(t);
        rate += 0.5 * (prev.theta_ddot_rad_s2 + m.theta_ddot_rad_s2) * 1e-3;
        theta += 0.5 * (prev.theta_dot_rad_s + m.theta_dot_rad_s) * 1e-3;
        assert!((rate - m.theta_dot_rad_s).abs() < 1e-3 * spec.accel_deg_s2.to_radians() + 1e-12);
        assert!((theta - m.theta_rad).abs() < 1e-5);
        prev = m;
    }
    assert!(!prev.moving);
    assert!((prev.theta_rad - drive.target_rad()).abs() < 1e-12);
    assert!((prev.theta_rad - 4f64.to_radians()).abs() <= spec.step_rad());
}

#[test]
fn a_held_field_gives_the_smooth_torque_until_the_next_command() {
    // Compliant gear, friction, harness, missed steps: the torque against
    // the held field is the smooth torque to the bit while no move is in
    // progress, and the field is not held while one is.
    let spec = ArrayDriveSpec { gear_stiffness_nm_rad: 3700.0, microsteps: 16, friction_coulomb_nm: 0.05, friction_viscous_nm_s_rad: 0.1, harness_stiffness_nm_rad: 0.02, ..ArrayDriveSpec::default() };
    let mut drive = ArrayDrive::new(spec.clone(), 0.1);
    drive.miss_steps(0, 2);
    assert!(drive.command_angle(0, 0.1 + 4.0 * DEG));
    let end_ns = s_to_ns(spec.move_duration_s(4.0 * DEG));
    for t_ns in [0, end_ns / 3, end_ns - 1] {
        assert!(!drive.field_through(t_ns, t_ns + 100_000_000).is_held(), "moving at {t_ns} ns");
    }
    for mode in [DriveMode::Stepping, DriveMode::Locked, DriveMode::Unpowered] {
        drive.set_mode(mode);
        let t0_ns = end_ns + 50_000_000; // past the end of the quantised move
        let mut span = drive.field_through(t0_ns, t0_ns + 100_000_000);
        assert!(span.is_held(), "at rest");
        for (k, (theta, rate)) in [(0.1 + 3.9 * DEG, 0.0), (0.1 + 4.2 * DEG, 0.01), (0.09, -0.2)].into_iter().enumerate() {
            let t_ns = t0_ns + k as i64 * 37_000_000;
            assert_eq!(drive.torque_in(&mut span, t_ns, theta, rate), drive.torque_at_smooth(t_ns, theta, rate), "{mode:?} at {theta} rad, {rate} rad/s");
        }
    }
}

#[test]
fn a_span_through_a_move_gives_the_smooth_torque_at_every_instant() {
    // Through every 0.1 s interval of a move with a queued second move and
    // microsteps lost before it (the span on the profile, or re-derived where
    // a move ends inside it), and while a missed-step burst is consumed (re-derived),
    // the torque in the span is the smooth torque to the bit at every
    // millisecond, on and off the profile, also asked twice at one rate (the
    // Coulomb friction reused) as the trapezoidal sub-step does.
    let spec = ArrayDriveSpec { gear_stiffness_nm_rad: 3700.0, microsteps: 16, friction_coulomb_nm: 0.05, friction_viscous_nm_s_rad: 0.1, harness_stiffness_nm_rad: 0.02, ..ArrayDriveSpec::default() };
    for burst_at_ns in [None, Some(1_500_000_000)] {
        let mut drive = ArrayDrive::new(spec.clone(), 0.1);
        drive.miss_steps(0, 1);
        assert!(drive.command_step(0, 4.0 * DEG));
        let first_ns = s_to_ns(spec.move_duration_s(4.0 * DEG));
        // Past the burst: microsteps lost before the move.
        drive.commit(first_ns + 1, 0.1);
        assert!(drive.command_step(first_ns + 1, 4.0 * DEG));
        assert!(drive.command_step(first_ns + 2, -DEG), "queued behind the move");
        if let Some(t) = burst_at_ns {
            drive.miss_steps(first_ns + t, 3);
        }
        let (dt_ns, mut t0_ns) = (100_000_000, first_ns + 1);
        let mut on_profile = 0;
        while t0_ns < first_ns + 2 * first_ns {
            let mut span = drive.field_through(t0_ns, t0_ns + dt_ns);
            on_profile += usize::from(span.on_profile());
            for k in 0..=100 {
                let t_ns = t0_ns + k * dt_ns / 100;
                let theta = 0.1 + 4.0 * DEG * (t_ns - first_ns) as f64 / first_ns as f64 + 1e-4 * (k as f64).sin();
                let rate = 0.02 * (k as f64).cos();
                for theta in [theta, theta + 1e-5] {
                    assert_eq!(drive.torque_in(&mut span, t_ns, theta, rate), drive.torque_at_smooth(t_ns, theta, rate), "{t_ns} ns");
                }
            }
            t0_ns += dt_ns;
            drive.commit(t0_ns, 0.1 + 4.0 * DEG * (t0_ns - first_ns) as f64 / first_ns as f64);
        }
        assert!(on_profile > 10, "{on_profile} spans on the profile");
    }
}

#[test]
fn corners_are_the_jumps_of_the_field_acceleration() {
    // 4 deg at 1 deg/s with 2 deg/s^2 ramps: acceleration jumps at 0, 0.5,
    // 4.0 and 4.5 s; none in between, none once the move is over (its end is
    // `idle_since_ns`); a move consuming a missed-step burst is one throughout.
    let spec = ArrayDriveSpec { max_rate_deg_s: 1.0, accel_deg_s2: 2.0, microsteps: 16, ..ArrayDriveSpec::default() };
    let mut drive = ArrayDrive::new(spec.clone(), 0.0);
    assert!(drive.command_step(0, 4.0 * DEG));
    let end_ns = s_to_ns(spec.move_duration_s(4.0 * DEG));
    assert!((end_ns as f64 * 1e-9 - 4.5).abs() < 1e-3, "{end_ns}");
    let ms = 1_000_000;
    let near = |drive: &ArrayDrive, t_ms: i64, before_ms: i64| drive.corner_near(t_ms * ms, before_ms * ms, (t_ms + 100) * ms);
    for t_ms in [0, 450, 3950, 4450] {
        assert!(near(&drive, t_ms, 0), "a corner within [{t_ms}, {t_ms} + 100] ms");
    }
    for t_ms in [100, 1000, 2000, 3800] {
        assert!(!near(&drive, t_ms, 0), "no corner within [{t_ms}, {t_ms} + 100] ms");
    }
    assert!(near(&drive, 700, 300) && !near(&drive, 900, 300), "the window reaches back 300 ms");
    drive.commit(end_ns + 2 * ms, 0.0);
    assert!(!near(&drive, end_ns / ms + 2, 1000), "the move is over");
    assert!(drive.idle_since_ns().is_some_and(|t| (t - end_ns).abs() < ms), "ended at {:?}", drive.idle_since_ns());
    drive.miss_steps(end_ns + 2 * ms, 2);
    assert!(!near(&drive, end_ns / ms + 2, 0), "a burst waits for a move");
    assert!(drive.command_step(end_ns + 2 * ms, 4.0 * DEG));
    assert!(near(&drive, end_ns / ms + 2 + 2000, 0), "a move consuming a burst is a corner throughout");
}

#[test]
fn the_moving_settling_time_is_the_one_at_the_top_rate() {
    let spec = ArrayDriveSpec { gear_stiffness_nm_rad: 3700.0, friction_coulomb_nm: 0.05, friction_viscous_nm_s_rad: 0.1, ..ArrayDriveSpec::default() };
    let drive = ArrayDrive::new(spec.clone(), 0.0);
    for j in [0.2, 1.5, 7.0] {
        assert_eq!(drive.settle_time_moving_s(j), drive.settle_time_s(j, spec.max_rate_deg_s.to_radians()));
    }
}

#[test]
fn a_span_gives_the_corners_and_the_lead_of_the_driver() {
    // Over a move, a queued one, a missed-step burst and rest: the span's
    // corner test and lead fraction equal the driver's, the lead to the bit.
    let spec = ArrayDriveSpec { max_rate_deg_s: 1.0, accel_deg_s2: 2.0, gear_stiffness_nm_rad: 3700.0, microsteps: 16, ..ArrayDriveSpec::default() };
    let mut drive = ArrayDrive::new(spec, 0.0);
    assert!(drive.command_step(0, 4.0 * DEG));
    assert!(drive.command_step(1_000_000_000, 1.0 * DEG));
    let (step, before) = (100_000_000, 350_000_000);
    let mut t_ns = 0;
    while t_ns < 9_000_000_000 {
        if t_ns == 6_000_000_000 {
            drive.miss_steps(t_ns, 2);
            assert!(drive.command_step(t_ns, -2.0 * DEG));
        }
        let span = drive.field_through(t_ns, t_ns + step);
        assert_eq!(drive.corner_near_in(&span, t_ns, before, t_ns + step), drive.corner_near(t_ns, before, t_ns + step), "at {t_ns} ns");
        for theta in [-0.01, 0.0, 0.03, 0.08] {
            assert_eq!(drive.lead_fraction_in(&span, t_ns + step / 3, theta), drive.lead_fraction(t_ns + step / 3, theta), "at {t_ns} ns, {theta} rad");
        }
        t_ns += step;
        let theta = drive.rigid_motion(t_ns).theta_rad;
        drive.commit(t_ns, theta);
    }
}
