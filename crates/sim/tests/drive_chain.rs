//! The mission's drive chain against a fine reference (issue 10).
//!
//! The sample mission's truth (stepper drives through their gears, flexible
//! panels) is flown open loop (wheels unpowered, no disturbances) through a
//! 4 deg step of both arrays, two ways:
//! * **reference**: the whole multibody by RK4 at 1.2 ms, each drive's
//!   torque from [`ArrayDrive::torque`] (the microstep staircase, held over
//!   each 1.2 ms step, as the hw crate's stepper tests integrate it) applied
//!   as the joint torque, the panels' springs inside the dynamics;
//! * **mission**: [`Truth::step_dynamics`] at the 0.1 s base step (fast
//!   joints sub-stepped against the frozen bus, settled drives held).
//!
//! Compared at every 0.1 s, over the move and the second after it: the
//! drive and panel angles, and the bus reaction, as the bus rate (the wheels
//! are free, so the bus takes the arrays' whole reaction) and its increment
//! over each 0.1 s (the mean reaction torque over the step divided by the
//! bus inertia), each against its peak. Then over the panel's ringing: its
//! period (zero crossings) and amplitude envelope.
//!
//! The reference is run twice: with the drives' staircase field (the hw
//! model as it is) and with its smooth running mean (what the mission
//! integrates), so the two sources of difference show apart.
//! Tolerances, with their reasons:
//! * against the smooth reference (the integration alone): drive angle
//!   within 2 microsteps, bus rate within 1 % and its increments within 3 %
//!   of their peaks, panel angle within 5 % of its peak: the coupling is
//!   frozen over each base step (the angles move by up to 0.35 deg in it),
//!   the sub-steps resolve the panel, and the chain near the corners of
//!   its move, at `omega h <= 0.3` (measured: bus rate 0.15 %, increments
//!   1.5 %, panel 1.6 %, envelope 0.45 %, 7.9 sub-steps a step; with the
//!   corner windows 2 settling times long instead of 1.5, 0.14 %, 1.3 %,
//!   1.3 %, 0.4 % for 8.6; resolving the chain through the whole move gave
//!   0.08 %, 0.8 %, 0.5 %, 1.3 % for 15 % more sub-steps than that);
//! * against the staircase reference: drive angle within 3 microsteps (the
//!   staircase lags its mean by half a microstep, up to one), bus rate 2 %,
//!   increments 12 %, panel 12 %: the staircase's microsteps ring the chain
//!   mode (tens of rad/s) at each step, which the smooth field does not;
//!   that ringing averages out of the bus rate but not out of single 0.1 s
//!   increments;
//! * the ringing: period within 1 % (the trapezoidal sub-step lengthens it by
//!   `(omega h)^2 / 12`, 0.3 %), envelope within 5 % of the smooth reference
//!   and 12 % of the staircase one (the staircase's ringing feeds the panel).

use heliotrope_dynamics::integrate::Rk4;
use heliotrope_dynamics::{Loads, Multibody, State};
use heliotrope_hw::ArrayDrive;
use heliotrope_sim::mission::build;
use heliotrope_sim::scenario::{Scenario, SAMPLE_MISSION_TOML};
use heliotrope_sim::truth::Truth;
use nalgebra::Vector3;

const DEG: f64 = std::f64::consts::PI / 180.0;
const BASE_NS: i64 = 100_000_000;
const FINE_NS: i64 = 1_200_000;

fn truth(extra: &str) -> Truth {
    let s = Scenario::from_toml_str(&format!("{SAMPLE_MISSION_TOML}\n{extra}")).unwrap();
    let (_, _, mut truth) = build(&s, 600.0).unwrap();
    truth.loads = Loads::zero(&truth.sc);
    truth.loads.prescribed_theta_ddot = vec![None; truth.sc.n_joints()];
    truth
}

/// The fine reference: RK4 at 1.2 ms with the drives' staircase torque held over each step.
struct Reference {
    mb: Multibody,
    rk: Rk4,
    y: Vec<f64>,
    state: State,
    loads: Loads,
    drives: Vec<(usize, ArrayDrive)>,
    t_ns: i64,
    /// The field as its smooth running mean (as the mission integrates it) instead of the staircase.
    smooth: bool,
}

impl Reference {
    fn of(t: &Truth) -> Self {
        let mb = Multibody::new(t.sc.clone());
        let rk = Rk4::new(&mb);
        let mut y = vec![0.0; State::packed_len(&t.sc)];
        t.state.pack(&mut y);
        Reference { rk, y, state: t.state.clone(), loads: t.loads.clone(), drives: t.hw.array_drives.clone(), mb, t_ns: 0, smooth: false }
    }

    fn advance_to(&mut self, t_ns: i64) {
        while self.t_ns < t_ns {
            for (j, d) in self.drives.iter_mut() {
                let (th, thd) = (self.state.theta[*j], self.state.theta_dot[*j]);
                let staircase = d.torque(self.t_ns, th, thd).torque_nm;
                self.loads.joint_torque[*j] = if self.smooth { d.torque_at_smooth(self.t_ns, th, thd) } else { staircase };
            }
            self.rk.step(&mut self.mb, &self.loads, &mut self.y, FINE_NS as f64 * 1e-9).unwrap();
            self.state.unpack_from(&self.y);
            self.t_ns += FINE_NS;
        }
    }
}

/// What one comparison measured (fractions of the reference's peaks).
#[derive(Debug)]
struct Agreement {
    drive_microsteps: f64,
    bus_rate: f64,
    bus_increment: f64,
    panel: f64,
    period: f64,
    envelope: f64,
}

/// Zero-crossing period [s] and peak |angle| of a ringing sampled at 0.1 s.
fn ringing(x: &[f64]) -> (f64, f64) {
    let crossings: Vec<f64> = x.windows(2).enumerate().filter(|(_, w)| w[0] * w[1] < 0.0).map(|(i, w)| 0.1 * (i as f64 + w[0] / (w[0] - w[1]))).collect();
    let period = 2.0 * (crossings[crossings.len() - 1] - crossings[0]) / (crossings.len() - 1) as f64;
    (period, x.iter().fold(0.0, |m: f64, v| m.max(v.abs())))
}

fn four_degree_step(smooth: bool) -> Agreement {
    let mut mission = truth("");
    let mut reference = Reference::of(&mission);
    reference.smooth = smooth;
    let drive_joints: Vec<usize> = mission.hw.array_drives.iter().map(|(j, _)| *j).collect();
    let (drive, panel) = (drive_joints[0], drive_joints[0] + 1);
    let t_cmd = 6 * BASE_NS; // a multiple of both steps
    assert_eq!(t_cmd % FINE_NS, 0);
    let move_end = t_cmd + (mission.hw.array_drives[0].1.spec().move_duration_s(4.0 * DEG) * 1e9) as i64 + 1_000_000_000;
    let (mut worst_theta, mut worst_flex, mut worst_rate, mut worst_incr): (f64, f64, f64, f64) = (0.0, 0.0, 0.0, 0.0);
    let (mut peak_rate, mut peak_incr, mut peak_flex): (f64, f64, f64) = (0.0, 0.0, 0.0);
    let (mut w_prev_m, mut w_prev_r) = (mission.state.omega_b, reference.state.omega_b);
    let (mut ring_m, mut ring_r) = (Vec::new(), Vec::new());
    let mut t_ns = 0;
    while t_ns < 150 * BASE_NS {
        if t_ns == t_cmd {
            for (j, d) in mission.hw.array_drives.iter_mut() {
                assert!(d.command_angle(t_ns, mission.state.theta[*j] + 4.0 * DEG));
            }
            for (j, d) in reference.drives.iter_mut() {
                assert!(d.command_angle(t_ns, reference.state.theta[*j] + 4.0 * DEG));
            }
        }
        mission.step_dynamics(t_ns, BASE_NS).unwrap();
        t_ns += BASE_NS;
        reference.advance_to(t_ns);
        let (m, r) = (&mission.state, &reference.state);
        let (dm, dr) = (m.omega_b - w_prev_m, r.omega_b - w_prev_r);
        (w_prev_m, w_prev_r) = (m.omega_b, r.omega_b);
        if t_ns <= move_end {
            worst_theta = worst_theta.max((m.theta[drive] - r.theta[drive]).abs());
            worst_flex = worst_flex.max((m.theta[panel] - r.theta[panel]).abs());
            peak_flex = peak_flex.max(r.theta[panel].abs());
            worst_rate = worst_rate.max((m.omega_b - r.omega_b).norm());
            peak_rate = peak_rate.max(r.omega_b.norm());
            worst_incr = worst_incr.max((dm - dr).norm());
            peak_incr = peak_incr.max(dr.norm());
        } else {
            ring_m.push(m.theta[panel]);
            ring_r.push(r.theta[panel]);
        }
    }
    let micro = mission.hw.array_drives[0].1.spec().step_rad();
    let ((pm, am), (pr, ar)) = (ringing(&ring_m), ringing(&ring_r));
    let a = Agreement {
        drive_microsteps: worst_theta / micro,
        bus_rate: worst_rate / peak_rate,
        bus_increment: worst_incr / peak_incr,
        panel: worst_flex / peak_flex,
        period: (pm / pr - 1.0).abs(),
        envelope: (am / ar - 1.0).abs(),
    };
    println!("{} reference: {a:.4?}; panel period {pr:.4} s; sub-steps per base step {:.2}", if smooth { "smooth" } else { "staircase" }, mission.joints.substeps_total as f64 / mission.joints.steps_total as f64);
    a
}

#[test]
fn a_four_degree_step_matches_the_fine_reference() {
    let a = four_degree_step(true);
    assert!(a.drive_microsteps < 2.0 && a.bus_rate < 0.01 && a.bus_increment < 0.03 && a.panel < 0.05, "{a:?}");
    assert!(a.period < 0.01 && a.envelope < 0.05, "{a:?}");
    let a = four_degree_step(false);
    assert!(a.drive_microsteps < 3.0 && a.bus_rate < 0.02 && a.bus_increment < 0.12 && a.panel < 0.12, "{a:?}");
    assert!(a.period < 0.01 && a.envelope < 0.12, "{a:?}");
}

/// An external torque on a panel that takes the drive past its holding
/// torque makes it miss steps in whole electrical cycles, in the mission as
/// in the reference; one well below it misses none.
#[test]
fn a_load_above_pull_out_misses_steps() {
    // A step load on the panel reaches the drive through the panel's hinge,
    // overshooting up to twice its static value: 0.3 of the holding torque stays below pull-out.
    for (factor, expect_slip) in [(0.3, false), (2.5, true)] {
        let mut mission = truth("");
        let (j, t_h) = {
            let (j, d) = &mission.hw.array_drives[0];
            (*j, d.spec().holding_torque_nm)
        };
        let mut reference = Reference::of(&mission);
        // The load about the joint axis (+X), on the panel's modal mass, for 0.5 s.
        let load = |loads: &mut Loads, on: bool| {
            loads.body_torque_b = vec![Vector3::zeros(); loads.joint_torque.len()];
            loads.body_force_b = vec![Vector3::zeros(); loads.joint_torque.len()];
            if on {
                loads.body_torque_b[j + 1] = Vector3::new(factor * t_h, 0.0, 0.0);
            }
        };
        let mut t_ns = 0;
        while t_ns < 30 * BASE_NS {
            let on = t_ns >= 2 * BASE_NS && t_ns < 7 * BASE_NS;
            load(&mut mission.loads, on);
            load(&mut reference.loads, on);
            mission.step_dynamics(t_ns, BASE_NS).unwrap();
            t_ns += BASE_NS;
            reference.advance_to(t_ns);
        }
        let slip_m = mission.hw.array_drives[0].1.slip_full_steps(mission.state.theta[j]);
        let slip_r = reference.drives[0].1.slip_full_steps(reference.state.theta[j]);
        println!("load {factor} x holding torque: slip mission {slip_m}, reference {slip_r} full steps");
        assert_eq!(slip_m != 0, expect_slip);
        assert_eq!(slip_r != 0, expect_slip);
        assert_eq!(slip_m % 4, 0);
    }
}
