//! Microseconds per flight-software cycle (`Fsw::step`) on the reference
//! craft (3 bodies, 4 wheels) while tracking Earth targets, plus its parts.
//! Run with `cargo bench -p heliotrope-fsw` (or `make bench`).

use std::hint::black_box;

use criterion::{criterion_group, criterion_main, Criterion};
use heliotrope_fsw::align::AlignConstrain;
use heliotrope_fsw::flight::{GyroSample, MagnetometerSample, StarTrackerSample};
use heliotrope_fsw::guidance::{References, Roll, Rva, Sky, Source, Target, Transition, TransitionKind};
use heliotrope_fsw::jet::Jet3;
use heliotrope_fsw::models::{AnalyticEphemeris, CircularOrbit, OnboardEphemeris};
use heliotrope_fsw::nav::{GpsFix, Mekf, MekfSettings, OrbitEstimator};
use heliotrope_fsw::nominal::Nominal;
use heliotrope_fsw::{earth, Fsw, FswConfig, Measurements};
use heliotrope_model::attitude::dcm_from_quat;
use heliotrope_model::Spacecraft;
use nalgebra::{Matrix3, Vector3, Vector4};

fn reference() -> Spacecraft {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../../examples/spacecraft/reference.toml");
    Spacecraft::from_toml_str(&std::fs::read_to_string(path).unwrap()).unwrap()
}

fn orbit() -> CircularOrbit {
    CircularOrbit { radius_m: earth::R_EARTH_M + 525e3, inclination_rad: 97.5_f64.to_radians(), raan_rad: 45f64.to_radians(), arg_lat0_rad: 0.0 }
}

/// An FSW tracking a target under the sub-satellite point, fed with
/// measurements consistent with perfect tracking.
struct Loop {
    fsw: Fsw,
    meas: Measurements,
    eph: AnalyticEphemeris,
    orbit: CircularOrbit,
    k: i64,
    q: Vector4<f64>,
}

impl Loop {
    fn new() -> Self {
        let eph = AnalyticEphemeris::default();
        let orbit = orbit();
        let mut cfg = FswConfig::default();
        // Targets under the ground track (the FSW tracks them in turn).
        // A target under the ground track every 10 min for a day (144 targets).
        for i in 0..144 {
            let t = 300.0 + 600.0 * i as f64;
            let (r, _, _) = orbit.rva(t);
            let pe = eph.c_ecef_eci((t * 1e9) as i64) * r.normalize();
            cfg.targets.push(Target::from_geodetic(format!("t{i}"), pe.z.asin(), pe.y.atan2(pe.x), 0.0));
        }
        let fsw = Fsw::new(reference(), cfg, Box::new(eph), None).unwrap();
        let meas = Measurements::new(&fsw);
        let mut l = Loop { fsw, meas, eph, orbit, k: 0, q: Vector4::new(0.0, 0.0, 0.0, 1.0) };
        let mut modes = std::collections::BTreeMap::new();
        for _ in 0..20_000 {
            l.cycle();
            *modes.entry(format!("{:?}", l.fsw.output().telemetry.mode)).or_insert(0) += 1;
        }
        eprintln!("modes over the first 2000 s: {modes:?}");
        l
    }

    fn cycle(&mut self) {
        if self.k == 86_400 * 10 {
            // A day of targets flown: start the day again.
            *self = Loop::new();
        }
        let t_ns = self.k * 100_000_000;
        let (r, v, _) = self.orbit.rva(t_ns as f64 * 1e-9);
        let m = &mut self.meas;
        m.clear();
        m.gyros[0] = Some(GyroSample { t_ns, omega_b_rad_s: self.fsw.output().telemetry.reference.omega_r_rad_s });
        if self.k % 2 == 0 {
            m.star_trackers[0] = Some(StarTrackerSample { t_ns, q_bi: self.q });
        }
        m.magnetometers[0] = Some(MagnetometerSample { t_ns, b_b_t: dcm_from_quat(&self.q) * self.eph.b_field_eci_t(t_ns, &r) });
        if self.k % 10 == 0 {
            let c = self.eph.c_ecef_eci(t_ns);
            let re = c * r;
            m.gps = Some(GpsFix { t_ns, r_ecef_m: re, v_ecef_m_s: c * v - Vector3::new(0.0, 0.0, earth::OMEGA_EARTH_RAD_S).cross(&re) });
        }
        for (j, e) in m.encoder_rad.iter_mut().enumerate() {
            *e = Some(self.fsw.output().array[j].theta_pred_rad);
        }
        let out = self.fsw.step(t_ns, m);
        self.q = out.telemetry.reference.q_ri;
        self.k += 1;
    }
}

/// A target-to-target slew (Sun-aware or plain, as planned) between two
/// targets under the ground track, with what evaluating its reference needs
/// at its middle instant.
fn slew(sun_aware: bool) -> (References, Transition, Sky, Rva) {
    let (eph, orbit) = (AnalyticEphemeris::default(), orbit());
    let mut cfg = FswConfig::default();
    cfg.guidance.sun_aware_slew = sun_aware;
    let targets = [(-60.0, 0.0), (240.0, 250e3)]
        .iter()
        .enumerate()
        .map(|(i, &(t, off))| {
            let (r, v, _) = orbit.rva(t);
            let p = (r.normalize() + r.cross(&v).normalize() * (off / earth::R_EARTH_M)).normalize();
            let pe = eph.c_ecef_eci((t * 1e9) as i64) * p;
            Target::from_geodetic(format!("t{i}"), pe.z.asin(), pe.y.atan2(pe.x), 0.0)
        })
        .collect();
    let refs = References::new(targets, cfg.guidance).unwrap();
    let t_ns = 0;
    let (r, v, _) = orbit.rva(0.0);
    let c = eph.c_ecef_eci(t_ns);
    let re = c * r;
    let mut est = OrbitEstimator::new(60.0);
    est.update(t_ns, Some(&GpsFix { t_ns, r_ecef_m: re, v_ecef_m_s: c * v - Vector3::new(0.0, 0.0, earth::OMEGA_EARTH_RAD_S).cross(&re) }), &eph, None);
    let sky = Sky::new(t_ns, &eph);
    let (from, to) = (Source::Target { index: 0, roll: Roll::Sun }, Source::Target { index: 1, roll: Roll::Sun });
    let tr = refs.plan(from, to, TransitionKind::Slew, t_ns, &sky, &est.predictor(), &(Matrix3::identity() * 8.0), &Vector3::zeros(), &Vector3::zeros());
    assert_eq!(tr.sun_aware, sun_aware, "the bench's slew should be planned {}", if sun_aware { "Sun-aware" } else { "plain" });
    let t_mid = (tr.t0_ns + tr.end_ns()) / 2;
    let (r, v, a) = est.predictor().at(t_mid);
    (refs, tr, Sky::new(t_mid, &eph), Rva { r, v, a })
}

fn bench(c: &mut Criterion) {
    for (name, sun_aware) in [("fsw_parts/slew_reference_sun_aware", true), ("fsw_parts/slew_reference_plain", false)] {
        let (refs, tr, sky, o) = slew(sun_aware);
        c.bench_function(name, |b| b.iter(|| refs.eval_transition(black_box(&tr), black_box(sky.t0_ns), &sky, black_box(&o))));
    }

    let mut l = Loop::new();
    c.bench_function("fsw_cycle/reference_craft_tracking", |b| b.iter(|| l.cycle()));

    let ac = AlignConstrain::new(&Vector3::z(), &Vector3::y(), 1e-4).unwrap();
    let los = Jet3::new(Vector3::new(1.0e5, -3.0e5, -6.0e5), Vector3::new(7e3, 100.0, 50.0), Vector3::new(-1.0, 2.0, 8.0));
    let sun = Jet3::new(Vector3::new(0.9, 0.3, 0.1), Vector3::zeros(), Vector3::zeros());
    let h = Jet3::constant(Vector3::new(0.0, -0.99, 0.13));
    c.bench_function("fsw_parts/align_constrain_with_rate_and_accel", |b| b.iter(|| ac.reference(black_box(&los), black_box(&sun), black_box(&h))));

    let mut f = Mekf::new(MekfSettings::default());
    f.initialise(0, &Vector4::new(0.0, 0.0, 0.0, 1.0));
    let mut t = 0i64;
    c.bench_function("fsw_parts/mekf_propagate_and_star_tracker_update", |b| {
        b.iter(|| {
            t += 100_000_000;
            f.propagate_gyro(t, black_box(&Vector3::new(1e-3, -2e-3, 5e-4)));
            f.update_star_tracker(t, black_box(&f.q_bi()))
        })
    });

    let mut nom = Nominal::new(reference());
    c.bench_function("fsw_parts/lumped_inertia_and_coupling_torque", |b| {
        b.iter(|| {
            nom.set_angles(black_box(&[0.4, -0.3]));
            nom.coupling_torque_b(black_box(&Vector3::new(0.01, -0.02, 0.015)), &Vector3::new(1e-4, 0.0, 2e-4), &[0.017, -0.017], &[0.03, -0.03])
        })
    });
}

criterion_group!(benches, bench);
criterion_main!(benches);
