//! The magnet-gear chain of a stepper drive as a torque-lead curve,
//! tabulated once per drive.
//!
//! For a compliant gear (stiffness `k_g`) in series with the magnetic
//! torque-angle curve `T_h sin(c d_m)`, `c = pi / (2 d_f)`, the quasi-static
//! rotor sits where `T_h sin(c d_m) = k_g (d - d_m)` on the stable branch
//! `|d_m| <= d_f`; the chain carries `T(d) = -T_h sin(c d_m)` for the joint's
//! lead `d`. `T` is odd, smooth on `|d| < d_max = d_f + T_h / k_g` (where the
//! rotor reaches its pull-out point) and `-T_h sign(d)` beyond.
//!
//! The sub-stepped joint integration evaluates `T` tens of millions of times
//! a simulated day; solving for `d_m` by Newton costs five `sin`/`cos` each.
//! [`GearChain`] solves it once on a grid of [`NODES`] leads over
//! `[0, d_max]` (Newton to convergence) and interpolates by cubic Hermite
//! with the exact slopes `dT/dd = -T_h c cos(c d_m) k_g / (T_h c cos(c d_m) + k_g)`.
//! The interpolation error is below `(c h)^4 / 384 T_h`-order, `< 1e-10 T_h`
//! at the default drive (`grid_matches_the_exact_solution` checks `1e-9 T_h`
//! over random leads and drive parameters).

use std::f64::consts::FRAC_PI_2;

/// Grid intervals over `[0, d_max]`.
pub const NODES: usize = 2048;

/// The chain's torque-lead curve of one drive (see the module notes).
#[derive(Debug, Clone, PartialEq)]
pub struct GearChain {
    holding_torque_nm: f64,
    /// `c = pi / (2 d_f)` [1/rad].
    c: f64,
    d_max: f64,
    inv_h: f64,
    /// At each node `i h`, `i = 0..=NODES`: the torque [N m] and the slope
    /// times the grid interval, `h dT/dd` [N m] (the Hermite basis's tangent);
    /// none for a rigid gear (`T = -T_h sin(c d)` directly).
    nodes: Option<Box<[[f64; 2]; NODES + 1]>>,
}

impl GearChain {
    /// The chain of holding torque `holding_torque_nm`, full step `full_step_rad`
    /// and gear stiffness `gear_stiffness_nm_rad` (0: rigid).
    pub fn new(holding_torque_nm: f64, full_step_rad: f64, gear_stiffness_nm_rad: f64) -> Self {
        let (th, kg) = (holding_torque_nm, gear_stiffness_nm_rad);
        let c = FRAC_PI_2 / full_step_rad;
        if !(kg > 0.0 && th > 0.0) {
            return GearChain { holding_torque_nm: th, c, d_max: 0.0, inv_h: 0.0, nodes: None };
        }
        let d_max = full_step_rad + th / kg;
        let h = d_max / NODES as f64;
        let nodes: Box<[[f64; 2]]> = (0..=NODES)
            .map(|i| {
                let dm = rotor_lead(i as f64 * h, th, c, kg, full_step_rad);
                let co = (c * dm).cos();
                [-th * (c * dm).sin(), -th * c * co * kg / (th * c * co + kg) * h]
            })
            .collect();
        GearChain { holding_torque_nm: th, c, d_max, inv_h: 1.0 / h, nodes: Some(nodes.try_into().expect("NODES + 1 nodes")) }
    }

    /// Torque of the chain on the joint for a lead `d` [rad] [N m].
    #[inline]
    pub fn torque_nm(&self, d: f64) -> f64 {
        let Some(nodes) = &self.nodes else {
            return -self.holding_torque_nm * (self.c * d).sin();
        };
        let x = d.abs();
        if x >= self.d_max {
            return -self.holding_torque_nm * d.signum();
        }
        let s = x * self.inv_h;
        // Through i64 (one conversion instruction each way; 0 <= s <= NODES here).
        let k = (s as i64).min(NODES as i64 - 1);
        let u = s - k as f64;
        let i = k as usize;
        let [[y0, m0], [y1, m1]] = [nodes[i], nodes[i + 1]];
        let u2 = u * u;
        let u3 = u2 * u;
        let t = (2.0 * u3 - 3.0 * u2 + 1.0) * y0 + (u3 - 2.0 * u2 + u) * m0 + (-2.0 * u3 + 3.0 * u2) * y1 + (u3 - u2) * m1;
        t * d.signum()
    }
}

/// The rotor's lead `d_m` over the field for a joint lead `d`: the root of
/// `T_h sin(c d_m) = k_g (d - d_m)` on `|d_m| <= d_f`, Newton from the
/// small-angle solution until it stops moving.
pub fn rotor_lead(d: f64, th: f64, c: f64, kg: f64, d_f: f64) -> f64 {
    let km = th * c;
    let mut dm = (d * kg / (km + kg)).clamp(-d_f, d_f);
    for _ in 0..50 {
        let (s, co) = (c * dm).sin_cos();
        let r = th * s - kg * (d - dm);
        let next = (dm - r / (th * c * co + kg)).clamp(-d_f, d_f);
        if (next - dm).abs() <= 1e-15 * d_f {
            return next;
        }
        dm = next;
    }
    dm
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{RngExt, SeedableRng};
    use rand_xoshiro::Xoshiro256PlusPlus;

    #[test]
    fn grid_matches_the_exact_solution() {
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(13);
        let mut worst: f64 = 0.0;
        for _ in 0..50 {
            let th = rng.random_range(0.1..20.0);
            let d_f = rng.random_range(1e-4..0.05);
            let kg = th * FRAC_PI_2 / d_f * rng.random_range(0.05..20.0);
            let chain = GearChain::new(th, d_f, kg);
            let c = FRAC_PI_2 / d_f;
            for _ in 0..2000 {
                let d = rng.random_range(-1.2..1.2) * (d_f + th / kg);
                let exact = -th * (c * rotor_lead(d, th, c, kg, d_f)).sin();
                worst = worst.max((chain.torque_nm(d) - exact).abs() / th);
            }
        }
        assert!(worst < 1e-9, "worst {worst:e} T_h");
    }

    #[test]
    fn odd_saturated_and_rigid() {
        let chain = GearChain::new(2.0, 1.8_f64.to_radians() / 100.0, 400.0);
        assert_eq!(chain.torque_nm(0.0), 0.0);
        assert_eq!(chain.torque_nm(0.01), -chain.torque_nm(-0.01));
        assert_eq!(chain.torque_nm(1.0), -2.0);
        let rigid = GearChain::new(2.0, 0.01, 0.0);
        assert_eq!(rigid.torque_nm(0.005), -2.0 * (FRAC_PI_2 * 0.5).sin());
    }
}
