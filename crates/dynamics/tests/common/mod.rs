//! Shared fixtures: the example spacecraft and seeded random states.
#![allow(dead_code)]

use heliotrope_dynamics::{Loads, State};
use heliotrope_model::Spacecraft;
use nalgebra::{Vector3, Vector4};

pub fn load(name: &str) -> Spacecraft {
    let path = format!("{}/../../examples/spacecraft/{name}.toml", env!("CARGO_MANIFEST_DIR"));
    Spacecraft::from_toml_str(&std::fs::read_to_string(&path).unwrap()).unwrap()
}

/// A tiny deterministic generator (SplitMix64) so fixtures need no extra crate.
pub struct Rng(pub u64);

impl Rng {
    pub fn uniform(&mut self, lo: f64, hi: f64) -> f64 {
        self.0 = self.0.wrapping_add(0x9E3779B97F4A7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58476D1CE4E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D049BB133111EB);
        z ^= z >> 31;
        lo + (hi - lo) * ((z >> 11) as f64 / (1u64 << 53) as f64)
    }
    pub fn vec3(&mut self, s: f64) -> Vector3<f64> {
        Vector3::new(self.uniform(-s, s), self.uniform(-s, s), self.uniform(-s, s))
    }
    pub fn vec(&mut self, n: usize, s: f64) -> Vec<f64> {
        (0..n).map(|_| self.uniform(-s, s)).collect()
    }
}

pub fn random_state(sc: &Spacecraft, rng: &mut Rng) -> State {
    let q = Vector4::new(rng.uniform(-1.0, 1.0), rng.uniform(-1.0, 1.0), rng.uniform(-1.0, 1.0), rng.uniform(-1.0, 1.0)).normalize();
    State {
        q_bi: q,
        omega_b: rng.vec3(0.3),
        r_i: rng.vec3(7e6),
        v_i: rng.vec3(7.5e3),
        theta: rng.vec(sc.n_joints(), 3.1),
        theta_dot: rng.vec(sc.n_joints(), 0.5),
        wheel_speed: rng.vec(sc.n_wheels(), 400.0),
    }
}

pub fn random_loads(sc: &Spacecraft, rng: &mut Rng) -> Loads {
    let n = sc.n_joints();
    Loads {
        torque_b: rng.vec3(0.01),
        force_b: rng.vec3(0.1),
        joint_torque: rng.vec(n, 0.05),
        wheel_torque: rng.vec(sc.n_wheels(), 0.01),
        body_torque_b: (0..n).map(|_| rng.vec3(1e-3)).collect(),
        body_force_b: (0..n).map(|_| rng.vec3(1e-2)).collect(),
        prescribed_theta_ddot: Vec::new(),
    }
}
