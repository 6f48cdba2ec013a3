//! International Geomagnetic Reference Field, 14th generation (IGRF-14):
//! spherical harmonics to degree 13, coefficients linear in time between the
//! 5-yearly models (1900-2025) and along the secular variation to 2030.
//! The coefficient file `data/IGRF14.shc` is shipped with the crate (see
//! `data/README.md` for its provenance). A tilted-dipole approximation (degree 1)
//! is available for speed.

use std::sync::OnceLock;

use hifitime::Epoch;
use nalgebra::Vector3;

use crate::error::{finite3, EnvError};
use crate::frames::c_itrf_gcrf;
use crate::geodetic::{Geodetic, WGS84_B_M};
use crate::time::EarthOrientation;

/// Maximum spherical-harmonic degree of IGRF-14.
pub const IGRF_DEGREE: usize = 13;
/// Reference radius of the expansion [m].
pub const IGRF_RADIUS_M: f64 = 6_371_200.0;
const N: usize = IGRF_DEGREE + 1;
const NT_T: f64 = 1e-9;

type Coefs = [[f64; N]; N];

/// The IGRF model: Gauss coefficients at each model epoch.
#[derive(Debug)]
pub struct Igrf {
    epochs: Vec<Epoch>,
    g: Vec<Coefs>,
    h: Vec<Coefs>,
}

/// Gauss coefficients at one epoch [nT]; evaluates the field anywhere.
#[derive(Debug, Clone, PartialEq)]
pub struct IgrfField {
    g: Coefs,
    h: Coefs,
}

impl Igrf {
    /// The shipped IGRF-14 model (parsed once).
    pub fn igrf14() -> &'static Igrf {
        static MODEL: OnceLock<Igrf> = OnceLock::new();
        MODEL.get_or_init(|| Igrf::parse_shc(include_str!("../data/IGRF14.shc")).expect("the shipped IGRF-14 file parses"))
    }

    /// Reads a `.shc` file (comment lines `#`, a header, a line of decimal
    /// years, then rows `n m c(t0) c(t1) ...`; negative m holds h).
    pub fn parse_shc(text: &str) -> Result<Igrf, String> {
        let mut lines = text.lines().filter(|l| !l.trim_start().starts_with('#') && !l.trim().is_empty());
        lines.next().ok_or("missing header line")?;
        let years: Vec<f64> = lines.next().ok_or("missing years line")?.split_whitespace().map(|s| s.parse().map_err(|_| format!("bad year {s:?}"))).collect::<Result<_, _>>()?;
        let (mut g, mut h) = (vec![[[0.0; N]; N]; years.len()], vec![[[0.0; N]; N]; years.len()]);
        for line in lines {
            let v: Vec<f64> = line.split_whitespace().map(|s| s.parse().map_err(|_| format!("bad number {s:?} in {line:?}"))).collect::<Result<_, _>>()?;
            if v.len() != years.len() + 2 {
                return Err(format!("expected {} columns in {line:?}", years.len() + 2));
            }
            let (n, m) = (v[0] as usize, v[1] as i64);
            if n == 0 || n > IGRF_DEGREE || m.unsigned_abs() as usize > n {
                return Err(format!("bad degree/order in {line:?}"));
            }
            let table = if m < 0 { &mut h } else { &mut g };
            for (k, c) in v[2..].iter().enumerate() {
                table[k][n][m.unsigned_abs() as usize] = *c;
            }
        }
        let epochs = years
            .iter()
            .map(|&y| {
                let whole = y.floor();
                if whole != y {
                    return Err(format!("model year {y} is not on 1 January"));
                }
                Ok(Epoch::from_gregorian_utc_at_midnight(whole as i32, 1, 1))
            })
            .collect::<Result<_, String>>()?;
        Ok(Igrf { epochs, g, h })
    }

    /// Coefficients at `epoch`, linear in elapsed time between model epochs.
    pub fn at(&self, epoch: Epoch) -> Result<IgrfField, EnvError> {
        let (first, last) = (self.epochs[0], self.epochs[self.epochs.len() - 1]);
        if epoch < first || epoch > last {
            return Err(EnvError::input("epoch", format!("IGRF-14 covers {first} to {last}, found {epoch}")));
        }
        let k = self.epochs.windows(2).position(|w| epoch <= w[1]).unwrap_or(0);
        let w = (epoch - self.epochs[k]).to_seconds() / (self.epochs[k + 1] - self.epochs[k]).to_seconds();
        let mix = |a: &Coefs, b: &Coefs| {
            let mut out = [[0.0; N]; N];
            for n in 0..N {
                for m in 0..=n {
                    out[n][m] = a[n][m] + w * (b[n][m] - a[n][m]);
                }
            }
            out
        };
        Ok(IgrfField { g: mix(&self.g[k], &self.g[k + 1]), h: mix(&self.h[k], &self.h[k + 1]) })
    }
}

/// The constants `[2n - 1, sqrt((n - 1)^2 - m^2), sqrt(n^2 - m^2)]` of the
/// Schmidt semi-normalised Legendre recursion in degree `n` (index `[n][m]`,
/// `n > m`; the middle one 0 for `n = m + 1`), computed once.
fn legendre_recursion() -> &'static [[[f64; 3]; N]; N] {
    static TABLE: OnceLock<[[[f64; 3]; N]; N]> = OnceLock::new();
    TABLE.get_or_init(|| {
        let mut t = [[[0.0; 3]; N]; N];
        for (n, row) in t.iter_mut().enumerate() {
            for (m, k) in row.iter_mut().enumerate().take(n) {
                let (nf, mf) = (n as f64, m as f64);
                *k = [2.0 * nf - 1.0, ((nf - 1.0) * (nf - 1.0) - mf * mf).max(0.0).sqrt(), (nf * nf - mf * mf).sqrt()];
            }
        }
        t
    })
}

impl IgrfField {
    /// Field at an Earth-fixed position [m], in ITRF [T].
    pub fn b_itrf_t(&self, r_itrf_m: &Vector3<f64>) -> Vector3<f64> {
        let r = r_itrf_m.norm();
        let rho = r_itrf_m.x.hypot(r_itrf_m.y);
        let (st, ct) = (rho / r, r_itrf_m.z / r);
        let phi = r_itrf_m.y.atan2(r_itrf_m.x);
        // Schmidt semi-normalised P_n^m(cos theta) and dP/dtheta.
        let (mut p, mut dp) = ([[0.0; N]; N], [[0.0; N]; N]);
        let recursion = legendre_recursion();
        p[0][0] = 1.0;
        for m in 0..N {
            if m >= 1 {
                let k = if m == 1 { 1.0 } else { ((2 * m - 1) as f64 / (2 * m) as f64).sqrt() };
                p[m][m] = k * st * p[m - 1][m - 1];
                dp[m][m] = k * (ct * p[m - 1][m - 1] + st * dp[m - 1][m - 1]);
            }
            for n in (m + 1)..N {
                let [a, b, c] = recursion[n][m];
                let (p2, dp2) = if n >= 2 { (p[n - 2][m], dp[n - 2][m]) } else { (0.0, 0.0) };
                p[n][m] = (a * ct * p[n - 1][m] - b * p2) / c;
                dp[n][m] = (a * (ct * dp[n - 1][m] - st * p[n - 1][m]) - b * dp2) / c;
            }
        }
        let (mut br, mut bt, mut bp) = (0.0, 0.0, 0.0);
        // cos(m phi), sin(m phi) by the angle-addition recurrence.
        let (s1, c1) = phi.sin_cos();
        let (mut cm, mut sm) = ([1.0; N], [0.0; N]);
        for m in 1..N {
            cm[m] = cm[m - 1] * c1 - sm[m - 1] * s1;
            sm[m] = sm[m - 1] * c1 + cm[m - 1] * s1;
        }
        let ratio = IGRF_RADIUS_M / r;
        let mut rn = ratio * ratio;
        for n in 1..N {
            rn *= ratio;
            let (mut sr, mut st_, mut sp) = (0.0, 0.0, 0.0);
            for m in 0..=n {
                let (g, h) = (self.g[n][m], self.h[n][m]);
                let gh = g * cm[m] + h * sm[m];
                sr += gh * p[n][m];
                st_ += gh * dp[n][m];
                sp += m as f64 * (g * sm[m] - h * cm[m]) * p[n][m];
            }
            br += (n + 1) as f64 * rn * sr;
            bt -= rn * st_;
            bp += rn * sp;
        }
        bp /= st.max(1e-12);
        let (sp_, cp) = (s1, c1);
        let e_r = Vector3::new(st * cp, st * sp_, ct);
        let e_t = Vector3::new(ct * cp, ct * sp_, -st);
        let e_p = Vector3::new(-sp_, cp, 0.0);
        (br * e_r + bt * e_t + bp * e_p) * NT_T
    }

    /// Field at a geodetic point, in its North-East-Down axes [T].
    pub fn b_ned_t(&self, at: &Geodetic) -> Vector3<f64> {
        at.c_ned_itrf() * self.b_itrf_t(&at.to_itrf_m())
    }

    /// The degree-1 (tilted, centred dipole) part of this field.
    pub fn dipole(&self) -> TiltedDipole {
        TiltedDipole { m_itrf_t: Vector3::new(self.g[1][1], self.h[1][1], self.g[1][0]) * NT_T }
    }
}

/// Centred tilted dipole: B = (a/r)^3 (3 (m.r^) r^ - m) with m = (g11, h11, g10) [T].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TiltedDipole {
    /// (g11, h11, g10) in tesla: the equatorial surface field times minus the moment direction.
    pub m_itrf_t: Vector3<f64>,
}

impl TiltedDipole {
    /// Field at an Earth-fixed position [m], in ITRF [T].
    pub fn b_itrf_t(&self, r_itrf_m: &Vector3<f64>) -> Vector3<f64> {
        let r = r_itrf_m.norm();
        let u = r_itrf_m / r;
        let m = &self.m_itrf_t;
        (IGRF_RADIUS_M / r).powi(3) * (3.0 * m.dot(&u) * u - m)
    }
}

/// IGRF-14 field at a GCRF position on or above the Earth's surface, in GCRF [T].
pub fn b_gcrf_t(epoch: Epoch, r_gcrf_m: &Vector3<f64>, eop: &EarthOrientation) -> Result<Vector3<f64>, EnvError> {
    finite3("r_gcrf_m", r_gcrf_m)?;
    let r = r_gcrf_m.norm();
    if r < WGS84_B_M {
        // The expansion describes the field outside its sources; inside the Earth it grows as r^-15 (1e28 nT at 100 km).
        return Err(EnvError::input("r_gcrf_m", format!("radius {:.1} km is inside the Earth (the field model holds on and above its surface)", r / 1e3)));
    }
    let c = c_itrf_gcrf(epoch, eop);
    Ok(c.transpose() * Igrf::igrf14().at(epoch)?.b_itrf_t(&(c * r_gcrf_m)))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::time::parse_epoch;

    #[test]
    fn ships_igrf14_to_2030() {
        let m = Igrf::igrf14();
        assert_eq!(m.epochs.len(), 27);
        let f = m.at(parse_epoch("2025-01-01T00:00:00").unwrap()).unwrap();
        assert_eq!(f.g[1][0], -29350.0);
        assert!(m.at(parse_epoch("2031-01-01T00:00:00").unwrap()).is_err());
    }

    #[test]
    fn dipole_matches_degree_one_of_the_full_model() {
        let mut f = Igrf::igrf14().at(parse_epoch("2024-05-05T00:00:00").unwrap()).unwrap();
        for n in 2..N {
            f.g[n] = [0.0; N];
            f.h[n] = [0.0; N];
        }
        for r in [Vector3::new(7.0e6, 1.0e6, -2.0e6), Vector3::new(-1.0e6, 3.0e6, 6.5e6)] {
            let (a, b) = (f.b_itrf_t(&r), f.dipole().b_itrf_t(&r));
            assert!((a - b).norm() < 1e-9 * a.norm(), "{a} {b}");
        }
    }

    #[test]
    fn field_is_curl_free() {
        // B = -grad V: check the circulation around a small square vanishes.
        let f = Igrf::igrf14().at(parse_epoch("2026-01-01T00:00:00").unwrap()).unwrap();
        let c = Vector3::new(4.0e6, 3.0e6, 4.5e6);
        let (u, v, d) = (Vector3::new(1.0, 0.0, 0.0), Vector3::new(0.0, 0.0, 1.0), 1.0e3);
        let circ = f.b_itrf_t(&(c - v * d)).dot(&u) + f.b_itrf_t(&(c + u * d)).dot(&v) - f.b_itrf_t(&(c + v * d)).dot(&u) - f.b_itrf_t(&(c - u * d)).dot(&v);
        // Each term is ~|B|; a curl of the size of the field gradient would leave ~1e-4 |B|.
        assert!(circ.abs() < 1e-7 * f.b_itrf_t(&c).norm(), "{circ}");
    }
}
