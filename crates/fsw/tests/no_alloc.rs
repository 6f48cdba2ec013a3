//! `Fsw::step` allocates nothing: a counting global allocator over a
//! thousand cycles that include a slew plan, tracking and array commands.
//! Only the test's own thread is counted: the harness's threads allocate too
//! (its "running for over 60 seconds" notice on a loaded machine).

mod common;

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;
use std::sync::atomic::{AtomicUsize, Ordering};

use common::sim::{reference_orbit, targets_along_track};
use heliotrope_fsw::flight::{GyroSample, MagnetometerSample, StarTrackerSample};
use heliotrope_fsw::models::{AnalyticEphemeris, OnboardEphemeris};
use heliotrope_fsw::nav::GpsFix;
use heliotrope_fsw::{earth, Fsw, FswConfig, Measurements};
use heliotrope_model::attitude::dcm_from_quat;
use nalgebra::Vector3;

struct Counting;
static ALLOCS: AtomicUsize = AtomicUsize::new(0);

thread_local! {
    /// Set on the thread under test (const-initialised: reading it never allocates).
    static COUNTED: Cell<bool> = const { Cell::new(false) };
}

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, l: Layout) -> *mut u8 {
        if COUNTED.with(Cell::get) {
            ALLOCS.fetch_add(1, Ordering::Relaxed);
        }
        unsafe { System.alloc(l) }
    }
    unsafe fn dealloc(&self, p: *mut u8, l: Layout) {
        unsafe { System.dealloc(p, l) }
    }
}

#[global_allocator]
static A: Counting = Counting;

#[test]
fn step_does_not_allocate() {
    let eph = AnalyticEphemeris::default();
    let orbit = reference_orbit();
    let mut cfg = FswConfig::default();
    cfg.targets = targets_along_track(&orbit, &eph, &[60.0, 400.0], &[0.0, 100.0]);
    let mut fsw = Fsw::new(common::reference_craft(), cfg, Box::new(eph), None).unwrap();
    let mut m = Measurements::new(&fsw);
    let mut q = nalgebra::Vector4::new(0.0, 0.0, 0.0, 1.0);
    let before = ALLOCS.load(Ordering::Relaxed);
    COUNTED.with(|c| c.set(true));
    let mut slews = 0;
    for k in 0..8000i64 {
        let t_ns = k * 100_000_000;
        let (r, v, _) = orbit.rva(t_ns as f64 * 1e-9);
        m.clear();
        m.gyros[0] = Some(GyroSample { t_ns, omega_b_rad_s: fsw.output().telemetry.reference.omega_r_rad_s });
        if k % 2 == 0 {
            m.star_trackers[0] = Some(StarTrackerSample { t_ns, q_bi: q });
        }
        m.magnetometers[0] = Some(MagnetometerSample { t_ns, b_b_t: dcm_from_quat(&q) * eph.b_field_eci_t(t_ns, &r) });
        if k % 10 == 0 {
            let c = eph.c_ecef_eci(t_ns);
            let re = c * r;
            m.gps = Some(GpsFix { t_ns, r_ecef_m: re, v_ecef_m_s: c * v - Vector3::new(0.0, 0.0, earth::OMEGA_EARTH_RAD_S).cross(&re) });
        }
        for j in 0..2 {
            m.encoder_rad[j] = Some(fsw.output().array[j].theta_pred_rad);
        }
        // The wheels answer their commands (else FDIR rightly finds them dead and reconfigures).
        for (w, (speed, tau)) in m.wheel_speed_rad_s.iter_mut().zip(&fsw.output().wheel_torque_nm).enumerate() {
            *speed += tau * 0.1 / fsw.allocator().spin_inertia_kg_m2()[w];
        }
        let out = fsw.step(t_ns, &m);
        q = out.telemetry.reference.q_ri;
        slews = out.telemetry.slew_count;
    }
    COUNTED.with(|c| c.set(false));
    let n = ALLOCS.load(Ordering::Relaxed) - before;
    println!("8000 FSW cycles ({slews} slews planned): {n} allocations");
    assert!(slews >= 2);
    assert_eq!(n, 0);
}
