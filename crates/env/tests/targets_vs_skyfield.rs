//! Target look angles vs skyfield wgs84 (validation/env/targets_skyfield.csv).
mod common;

use heliotrope_env::geodetic::Geodetic;
use heliotrope_env::targets::Target;
use heliotrope_env::time::EarthOrientation;

#[test]
fn elevation_within_0_002_deg_of_skyfield() {
    let t = common::read("targets_skyfield.csv");
    assert!(t.rows.len() >= 50);
    let (mut worst_el, mut worst_range, mut worst_az, mut max_el): (f64, f64, f64, f64) = (0.0, 0.0, 0.0, 0.0);
    for i in 0..t.rows.len() {
        let site = Geodetic { lat_rad: t.get(i, "lat_deg").to_radians(), lon_rad: t.get(i, "lon_deg").to_radians(), alt_m: t.get(i, "alt_m") };
        let eop = EarthOrientation { ut1_minus_utc_s: t.get(i, "dut1_s"), ..Default::default() };
        let look = Target::new(site).unwrap().look(t.epoch(i, "epoch_utc"), &(t.vec3(i, "sat_", "_km") * 1e3), &eop).unwrap();
        let el_ref = t.get(i, "elevation_deg");
        worst_el = worst_el.max((look.elevation_rad.to_degrees() - el_ref).abs());
        worst_range = worst_range.max((look.range_m / 1e3 - t.get(i, "range_km")).abs());
        if el_ref < 89.0 {
            // Azimuth is ill-conditioned at the zenith.
            let daz = (look.azimuth_rad.to_degrees() - t.get(i, "azimuth_deg") + 540.0) % 360.0 - 180.0;
            worst_az = worst_az.max(daz.abs());
        }
        max_el = max_el.max(el_ref);
    }
    println!("targets: worst elevation {worst_el:.2e} deg, azimuth {worst_az:.2e} deg, range {:.3} m; highest pass {max_el:.3} deg", worst_range * 1e3);
    assert!(max_el > 89.5);
    assert!(worst_el <= 0.002, "{worst_el}");
    assert!(worst_range * 1e3 <= 5.0);
}
