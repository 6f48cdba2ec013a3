//! ns per forward-dynamics evaluation and per RK4 step of the reference
//! craft (3 bodies + 4 wheels). Run with `make bench`.

use criterion::{criterion_group, criterion_main, Criterion};
use heliotrope_dynamics::integrate::Rk4;
use heliotrope_dynamics::{Accelerations, Loads, Multibody, State};
use heliotrope_model::Spacecraft;
use nalgebra::{Vector3, Vector4};
use std::hint::black_box;

fn reference() -> Spacecraft {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../../examples/spacecraft/reference.toml");
    Spacecraft::from_toml_str(&std::fs::read_to_string(path).unwrap()).unwrap()
}

fn state(sc: &Spacecraft) -> State {
    let mut s = State::rest(sc);
    s.q_bi = Vector4::new(0.1, -0.2, 0.3, 0.9).normalize();
    s.omega_b = Vector3::new(0.01, -0.02, 0.015);
    s.theta = vec![0.4, -0.3];
    s.theta_dot = vec![0.01, -0.01];
    s.wheel_speed = vec![300.0, -250.0, 280.0, -310.0];
    s
}

fn bench(c: &mut Criterion) {
    let sc = reference();
    let mut mb = Multibody::new(sc.clone());
    let s = state(&sc);
    let mut loads = Loads::zero(&sc);
    loads.wheel_torque = vec![1e-3, -1e-3, 2e-3, 0.0];
    loads.joint_torque = vec![0.01, -0.01];
    let mut acc = Accelerations::zeros(&sc);
    c.bench_function("forward_dynamics/reference_3_bodies_4_wheels", |b| {
        b.iter(|| mb.forward_dynamics_into(black_box(&s), black_box(&loads), &mut acc).unwrap())
    });
    let mut rk = Rk4::new(&mb);
    let mut y0 = vec![0.0; State::packed_len(&sc)];
    s.pack(&mut y0);
    let mut y = y0.clone();
    c.bench_function("rk4_step/reference_3_bodies_4_wheels", |b| {
        b.iter(|| {
            y.copy_from_slice(&y0); // every iteration steps from the same state
            rk.step(&mut mb, &loads, black_box(&mut y), 0.1).unwrap()
        })
    });
}

criterion_group!(benches, bench);
criterion_main!(benches);
