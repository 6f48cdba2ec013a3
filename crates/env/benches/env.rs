//! Cost of one evaluation of the environment models (criterion reports ns each).

use std::hint::black_box;

use criterion::{criterion_group, criterion_main, Criterion};
use heliotrope_env::frames::c_itrf_gcrf;
use heliotrope_env::geodetic::Geodetic;
use heliotrope_env::igrf::Igrf;
use heliotrope_env::orbit::{sso::sso_tle, tle::Tle};
use heliotrope_env::sun::sun_position_gcrf_m;
use heliotrope_env::time::{parse_epoch, EarthOrientation};

fn bench(c: &mut Criterion) {
    let epoch = parse_epoch("2025-03-20T00:00:00").unwrap();
    let site = Geodetic { lat_rad: 0.7, lon_rad: 0.2, alt_m: 525e3 };
    let field = Igrf::igrf14().at(epoch).unwrap();
    c.bench_function("env/igrf_degree13_ned", |b| b.iter(|| field.b_ned_t(black_box(&site))));
    c.bench_function("env/igrf_coefficients_at_epoch", |b| b.iter(|| Igrf::igrf14().at(black_box(epoch)).unwrap()));
    let dipole = field.dipole();
    let r = site.to_itrf_m();
    c.bench_function("env/igrf_tilted_dipole", |b| b.iter(|| dipole.b_itrf_t(black_box(&r))));
    c.bench_function("env/sun_position", |b| b.iter(|| sun_position_gcrf_m(black_box(epoch))));
    let (l1, l2) = sso_tle(525e3, 15.0, epoch).unwrap();
    let tle = Tle::from_lines(&l1, &l2).unwrap();
    c.bench_function("env/sgp4_teme", |b| b.iter(|| tle.state_teme_m(black_box(42.0)).unwrap()));
    let eop = EarthOrientation::default();
    c.bench_function("env/c_itrf_gcrf", |b| b.iter(|| c_itrf_gcrf(black_box(epoch), &eop)));
}

criterion_group!(benches, bench);
criterion_main!(benches);
