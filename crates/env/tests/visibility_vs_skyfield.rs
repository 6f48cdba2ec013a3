//! Visibility windows above a 10 deg mask vs skyfield find_events
//! (validation/env/visibility_skyfield.csv).
mod common;

use heliotrope_env::geodetic::Geodetic;
use heliotrope_env::orbit::sso::sso_tle;
use heliotrope_env::orbit::tle::Tle;
use heliotrope_env::targets::Target;
use heliotrope_env::time::{parse_epoch, EarthOrientation};

#[test]
fn rise_and_set_within_1_s_of_skyfield() {
    let t = common::read("visibility_skyfield.csv");
    let (l1, l2) = sso_tle(525e3, 15.0, parse_epoch("2025-03-20T00:00:00").unwrap()).unwrap();
    let tle = Tle::from_lines(&l1, &l2).unwrap();
    let eop = EarthOrientation::default();
    let t0 = tle.epoch();
    let mut worst: f64 = 0.0;
    let mut checked = 0;
    for site in ["svalbard", "toulouse", "hartebeesthoek"] {
        let rows: Vec<usize> = (0..t.rows.len()).filter(|&i| t.text(i, "site") == site).collect();
        let i0 = rows[0];
        let target = Target::new(Geodetic { lat_rad: t.get(i0, "lat_deg").to_radians(), lon_rad: t.get(i0, "lon_deg").to_radians(), alt_m: t.get(i0, "alt_m") }).unwrap();
        let windows = target
            .visibility_windows(t0, 86_400.0, 30.0, t.get(i0, "mask_deg").to_radians(), &eop, |e| Ok(tle.state_gcrf_m((e - t0).to_seconds() / 60.0, &eop)?.0))
            .unwrap();
        // skyfield reports only passes that rise and set inside the day: drop clipped windows.
        let full: Vec<_> = windows.iter().filter(|(a, b)| *a > t0 && (*b - t0).to_seconds() < 86_400.0).collect();
        assert_eq!(full.len(), rows.len(), "{site}");
        for (w, &i) in full.iter().zip(&rows) {
            worst = worst.max(((w.0 - t0).to_seconds() - t.get(i, "rise_s")).abs());
            worst = worst.max(((w.1 - t0).to_seconds() - t.get(i, "set_s")).abs());
            checked += 1;
        }
    }
    println!("visibility: {checked} passes, worst rise/set difference {worst:.3} s");
    assert!(worst <= 1.0, "{worst}");
}
