//! Allan deviation of rate data, and a least-squares fit of the standard
//! noise terms (IEEE Std 952): `sigma^2(tau) = N^2/tau + (0.664 B)^2 + K^2 tau/3`.

/// `sqrt(2 ln 2 / pi)`: the Allan floor of flicker noise per unit bias instability.
pub const FLICKER_FLOOR: f64 = 0.664_282_470_267_960_1;

/// Averaging factors `m` (in samples), about `per_decade` per decade, from 1
/// to `n / 9` (so that every estimate averages at least ~8 clusters).
pub fn log_spaced_m(n: usize, per_decade: usize) -> Vec<usize> {
    let max = (n / 9).max(1);
    let mut out: Vec<usize> = Vec::new();
    let mut k = 0usize;
    loop {
        let m = 10f64.powf(k as f64 / per_decade as f64).round() as usize;
        if m > max {
            break;
        }
        if out.last() != Some(&m) {
            out.push(m);
        }
        k += 1;
    }
    out
}

/// Overlapping Allan deviation of rate samples `rate` taken every `dt_s`,
/// at averaging times `m * dt_s` for each `m` in `ms`.
pub fn overlapping_adev(rate: &[f64], dt_s: f64, ms: &[usize]) -> Vec<f64> {
    // theta[k] = sum of the first k samples times dt (integrated angle).
    let mut theta = Vec::with_capacity(rate.len() + 1);
    let mut acc = 0.0;
    theta.push(0.0);
    for r in rate {
        acc += r * dt_s;
        theta.push(acc);
    }
    let n = theta.len();
    ms.iter()
        .map(|&m| {
            if 2 * m >= n {
                return f64::NAN;
            }
            let tau = m as f64 * dt_s;
            let count = n - 2 * m;
            let s: f64 = (0..count)
                .map(|k| {
                    let d = theta[k + 2 * m] - 2.0 * theta[k + m] + theta[k];
                    d * d
                })
                .sum();
            (s / (2.0 * tau * tau * count as f64)).sqrt()
        })
        .collect()
}

/// Fitted noise coefficients in SI: N [rad/sqrt(s)], B [rad/s], K [rad/s/sqrt(s)].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct NoiseFit {
    pub arw: f64,
    pub bias_instability: f64,
    pub rrw: f64,
}

/// Fits `sigma^2 = a/tau + b + c tau` to `(tau, adev)` minimising relative
/// residuals in variance; returns `N = sqrt(a)`, `B = sqrt(b)/0.664`, `K = sqrt(3c)`
/// (negative coefficients clipped to 0).
pub fn fit_noise(taus: &[f64], adev: &[f64]) -> NoiseFit {
    // Normal equations of rows [1/tau, 1, tau] / sigma^2 against 1.
    let mut ata = [[0.0f64; 3]; 3];
    let mut atb = [0.0f64; 3];
    for (&t, &s) in taus.iter().zip(adev) {
        if !s.is_finite() || s <= 0.0 {
            continue;
        }
        let v = s * s;
        let row = [1.0 / t / v, 1.0 / v, t / v];
        for i in 0..3 {
            for j in 0..3 {
                ata[i][j] += row[i] * row[j];
            }
            atb[i] += row[i];
        }
    }
    let x = solve3(ata, atb);
    NoiseFit { arw: x[0].max(0.0).sqrt(), bias_instability: x[1].max(0.0).sqrt() / FLICKER_FLOOR, rrw: (3.0 * x[2]).max(0.0).sqrt() }
}

fn solve3(a: [[f64; 3]; 3], b: [f64; 3]) -> [f64; 3] {
    let m = nalgebra::Matrix3::from_fn(|i, j| a[i][j]);
    let v = nalgebra::Vector3::from_column_slice(&b);
    let x = m.lu().solve(&v).unwrap_or_else(nalgebra::Vector3::zeros);
    [x[0], x[1], x[2]]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn floor_constant() {
        assert!((FLICKER_FLOOR - (2.0 * 2f64.ln() / std::f64::consts::PI).sqrt()).abs() < 1e-15);
    }

    #[test]
    fn white_noise_adev_is_sigma_over_sqrt_m() {
        let mut s = crate::rng::Stream::new(1, "w");
        let x: Vec<f64> = (0..200_000).map(|_| s.normal()).collect();
        let a = overlapping_adev(&x, 1.0, &[1, 10, 100]);
        for (m, v) in [1.0f64, 10.0, 100.0].iter().zip(a) {
            assert!((v * m.sqrt() - 1.0).abs() < 0.05, "m={m} adev={v}");
        }
    }
}
