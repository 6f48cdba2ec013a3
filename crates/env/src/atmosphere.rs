//! Exponential atmosphere: piecewise exponential density in geodetic height,
//! the CIRA-72 based table of Vallado (Fundamentals of Astrodynamics and
//! Applications, 4th ed., Table 8-4), 0 km to 1000 km and beyond.

use crate::error::{finite, EnvError};

/// (base height [km], density at base [kg/m^3], scale height [km]).
const TABLE: [(f64, f64, f64); 28] = [
    (0.0, 1.225, 7.249),
    (25.0, 3.899e-2, 6.349),
    (30.0, 1.774e-2, 6.682),
    (40.0, 3.972e-3, 7.554),
    (50.0, 1.057e-3, 8.382),
    (60.0, 3.206e-4, 7.714),
    (70.0, 8.770e-5, 6.549),
    (80.0, 1.905e-5, 5.799),
    (90.0, 3.396e-6, 5.382),
    (100.0, 5.297e-7, 5.877),
    (110.0, 9.661e-8, 7.263),
    (120.0, 2.438e-8, 9.473),
    (130.0, 8.484e-9, 12.636),
    (140.0, 3.845e-9, 16.149),
    (150.0, 2.070e-9, 22.523),
    (180.0, 5.464e-10, 29.740),
    (200.0, 2.789e-10, 37.105),
    (250.0, 7.248e-11, 45.546),
    (300.0, 2.418e-11, 53.628),
    (350.0, 9.518e-12, 53.298),
    (400.0, 3.725e-12, 58.515),
    (450.0, 1.585e-12, 60.828),
    (500.0, 6.967e-13, 63.822),
    (600.0, 1.454e-13, 71.835),
    (700.0, 3.614e-14, 88.667),
    (800.0, 1.170e-14, 124.64),
    (900.0, 5.245e-15, 181.05),
    (1000.0, 3.019e-15, 268.00),
];

/// Mass density [kg/m^3] at geodetic height `alt_m` (>= 0).
pub fn density_kg_m3(alt_m: f64) -> Result<f64, EnvError> {
    finite("alt_m", alt_m)?;
    if alt_m < 0.0 {
        return Err(EnvError::input("alt_m", format!("must be non-negative, found {alt_m}")));
    }
    let h_km = alt_m / 1e3;
    let &(h0, rho0, scale) = TABLE.iter().rev().find(|(h0, _, _)| h_km >= *h0).unwrap_or(&TABLE[0]);
    Ok(rho0 * (-(h_km - h0) / scale).exp())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn table_values_and_continuity() {
        assert_eq!(density_kg_m3(0.0).unwrap(), 1.225);
        assert!((density_kg_m3(500e3).unwrap() - 6.967e-13).abs() < 1e-20);
        // 525 km: 6.967e-13 exp(-25/63.822) = 4.70897e-13 (hand calculation).
        assert!((density_kg_m3(525e3).unwrap() / 4.70897e-13 - 1.0).abs() < 1e-5);
        // Each band's top meets the next base within 0.2 % (a check on the transcription).
        for w in TABLE.windows(2) {
            let top = w[0].1 * (-(w[1].0 - w[0].0) / w[0].2).exp();
            assert!((top / w[1].1 - 1.0).abs() < 2e-3, "{} km: {top} vs {}", w[1].0, w[1].1);
        }
        assert!(density_kg_m3(-1.0).is_err());
    }
}
