//! Issue 4 must-show: star-tracker error statistics over 1e5 samples match
//! the spec within 5 % (cross- vs about-boresight), and outputs are invalid
//! exactly inside the Sun / Earth-limb / Moon keep-outs.

use heliotrope_model::attitude::error_rotation_vector as attitude_error;
use heliotrope_hw::spec::{ARCSEC, DEG};
use heliotrope_hw::{StarTracker, StarTrackerSpec, StarTrackerStatus, StarTrackerTruth, Stream};
use nalgebra::{Vector3, Vector4};

fn random_unit(s: &mut Stream) -> Vector3<f64> {
    s.normal3().normalize()
}

fn random_quat(s: &mut Stream) -> Vector4<f64> {
    let q = Vector4::new(s.normal(), s.normal(), s.normal(), s.normal());
    q / q.norm()
}

fn valid_truth(q_bi: Vector4<f64>, boresight: &Vector3<f64>) -> StarTrackerTruth {
    // Sun, Earth and Moon all well away from the boresight.
    StarTrackerTruth { q_bi, omega_b: Vector3::zeros(), sun_b: -boresight, nadir_b: -boresight, earth_angular_radius_rad: 1.0, moon_b: None }
}

#[test]
fn noise_statistics_match_spec_cross_vs_about_boresight() {
    // A canted tracker so sensor and body axes differ.
    let spec = StarTrackerSpec { boresight_b: Vector3::new(0.3, -0.5, -0.8), ..StarTrackerSpec::default() };
    let mut st = StarTracker::new(spec.clone(), "st", 99);
    let c_bs = *st.c_bs();
    let mut gen = Stream::new(1, "attitudes");
    let n = 100_000;
    let (mut s1, mut s2) = (Vector3::<f64>::zeros(), Vector3::<f64>::zeros());
    let mut sxy = 0.0;
    let bore = c_bs.column(2).into_owned();
    for k in 0..n {
        let q = random_quat(&mut gen);
        let m = st.sample(k as i64 * 200_000_000, &valid_truth(q, &bore));
        assert!(m.valid);
        let e_s = c_bs.transpose() * attitude_error(&m.q_bi, &q);
        s1 += e_s;
        s2 += e_s.component_mul(&e_s);
        sxy += e_s.x * e_s.y;
    }
    let nf = n as f64;
    let mean = s1 / nf;
    let sd = (s2 / nf - mean.component_mul(&mean)).map(f64::sqrt) / ARCSEC;
    println!("1-sigma [arcsec]: x {:.3} y {:.3} (spec {}), about {:.3} (spec {}); mean {:?} arcsec", sd.x, sd.y, spec.cross_boresight_arcsec, sd.z, spec.about_boresight_arcsec, mean / ARCSEC);
    for (got, want) in [(sd.x, spec.cross_boresight_arcsec), (sd.y, spec.cross_boresight_arcsec), (sd.z, spec.about_boresight_arcsec)] {
        assert!((got / want - 1.0).abs() < 0.05, "sigma {got} vs {want}");
    }
    // Means within 4 standard errors of zero; x-y uncorrelated.
    assert!((mean.x / ARCSEC).abs() < 4.0 * spec.cross_boresight_arcsec / nf.sqrt());
    assert!((mean.z / ARCSEC).abs() < 4.0 * spec.about_boresight_arcsec / nf.sqrt());
    let rho = sxy / nf / (sd.x * sd.y * ARCSEC * ARCSEC);
    assert!(rho.abs() < 4.0 / nf.sqrt(), "rho {rho}");
}

#[test]
fn invalid_exactly_inside_keepouts() {
    let spec = StarTrackerSpec::default();
    let mut st = StarTracker::new(spec.clone(), "st", 5);
    let bore = st.c_bs().column(2).into_owned();
    let mut gen = Stream::new(2, "geometry");
    let angle = |a: &Vector3<f64>, b: &Vector3<f64>| (a.dot(b) / (a.norm() * b.norm())).clamp(-1.0, 1.0).acos();
    let mut counts = [0usize; 5];
    for k in 0..100_000 {
        let truth = StarTrackerTruth {
            q_bi: random_quat(&mut gen),
            omega_b: random_unit(&mut gen) * (gen.uniform() * 3.0 * DEG),
            sun_b: random_unit(&mut gen),
            nadir_b: random_unit(&mut gen),
            earth_angular_radius_rad: 0.2 + gen.uniform(),
            moon_b: Some(random_unit(&mut gen)),
        };
        let inside_sun = angle(&bore, &truth.sun_b) < spec.sun_keepout_deg * DEG;
        let inside_earth = angle(&bore, &truth.nadir_b) < truth.earth_angular_radius_rad + spec.earth_limb_keepout_deg * DEG;
        let inside_moon = angle(&bore, truth.moon_b.as_ref().unwrap()) < spec.moon_keepout_deg * DEG;
        let too_fast = truth.omega_b.norm() > spec.max_rate_deg_s * DEG;
        let m = st.sample(k, &truth);
        assert_eq!(m.valid, !(inside_sun || inside_earth || inside_moon || too_fast), "sample {k}: {truth:?}");
        let i = match m.status {
            StarTrackerStatus::Valid => 0,
            StarTrackerStatus::SunKeepout => { assert!(inside_sun); 1 }
            StarTrackerStatus::EarthKeepout => { assert!(inside_earth && !inside_sun); 2 }
            StarTrackerStatus::MoonKeepout => { assert!(inside_moon && !inside_sun && !inside_earth); 3 }
            StarTrackerStatus::RateTooHigh => { assert!(too_fast); 4 }
        };
        counts[i] += 1;
    }
    println!("valid / sun / earth / moon / rate: {counts:?}");
    assert!(counts.iter().all(|&c| c > 100), "{counts:?}");
}

#[test]
fn keepout_edges_are_sharp() {
    // The Sun just inside and just outside the exclusion cone (1e-9 rad).
    let spec = StarTrackerSpec::default();
    let mut st = StarTracker::new(spec.clone(), "st", 5);
    let c = *st.c_bs();
    let (x, z) = (c.column(0).into_owned(), c.column(2).into_owned());
    for (d, inside) in [(-1e-9, true), (1e-9, false)] {
        let a = spec.sun_keepout_deg * DEG + d;
        let truth = StarTrackerTruth { sun_b: z * a.cos() + x * a.sin(), ..valid_truth(Vector4::new(0.0, 0.0, 0.0, 1.0), &z) };
        let m = st.sample(0, &truth);
        assert_eq!(m.valid, !inside);
        assert_eq!(m.available_ns, (spec.latency_s * 1e9).round() as i64);
    }
}
