//! SGP4 from two-line elements, via the `sgp4` crate in its AFSPC-compatible
//! mode (WGS-72 constants, as TLEs are fitted with). Output in TEME or GCRF.

use hifitime::{Epoch, Unit};
use nalgebra::Vector3;

use super::PosVel;
use crate::error::{finite, EnvError};
use crate::frames::c_gcrf_teme;
use crate::time::EarthOrientation;

/// A parsed TLE with its initialised SGP4 propagator.
#[derive(Debug, Clone)]
pub struct Tle {
    pub line1: String,
    pub line2: String,
    epoch: Epoch,
    constants: sgp4::Constants,
}

impl Tle {
    /// Parses and initialises; errors name the line and field.
    pub fn from_lines(line1: &str, line2: &str) -> Result<Self, EnvError> {
        let (l1, l2) = (line1.trim_end(), line2.trim_end());
        let elements = sgp4::Elements::from_tle(None, l1.as_bytes(), l2.as_bytes()).map_err(|e| EnvError::Tle(e.to_string()))?;
        let constants = sgp4::Constants::from_elements_afspc_compatibility_mode(&elements).map_err(|e| EnvError::Tle(e.to_string()))?;
        Ok(Tle { line1: l1.to_string(), line2: l2.to_string(), epoch: epoch_of_line1(l1)?, constants })
    }

    /// The element-set epoch (UTC).
    pub fn epoch(&self) -> Epoch {
        self.epoch
    }

    /// TEME position [m] and velocity [m/s] `minutes` after the TLE epoch.
    pub fn state_teme_m(&self, minutes: f64) -> Result<PosVel, EnvError> {
        finite("minutes", minutes)?;
        let p = self
            .constants
            .propagate_afspc_compatibility_mode(sgp4::MinutesSinceEpoch(minutes))
            .map_err(|e| EnvError::Propagation(format!("SGP4 at {minutes} min: {e}")))?;
        Ok((Vector3::from(p.position) * 1e3, Vector3::from(p.velocity) * 1e3))
    }

    /// GCRF position [m] and velocity [m/s] `minutes` after the TLE epoch. The
    /// TEME-to-GCRF rotation is applied to both (its rate, ~1e-11 rad/s, is neglected).
    pub fn state_gcrf_m(&self, minutes: f64, eop: &EarthOrientation) -> Result<PosVel, EnvError> {
        let (r, v) = self.state_teme_m(minutes)?;
        let c = c_gcrf_teme(self.epoch + Unit::Minute * minutes, eop);
        Ok((c * r, c * v))
    }
}

/// The epoch in columns 19-32 of line 1 (`YYDDD.DDDDDDDD`, years 57-99 are 19xx).
fn epoch_of_line1(line1: &str) -> Result<Epoch, EnvError> {
    let field = line1.get(18..32).ok_or_else(|| EnvError::Tle("line 1: too short for the epoch (columns 19-32)".into()))?;
    let bad = || EnvError::Tle(format!("line 1: epoch {field:?} is not YYDDD.DDDDDDDD"));
    let yy: i32 = field[..2].trim().parse().map_err(|_| bad())?;
    let doy: f64 = field[2..].trim().parse().map_err(|_| bad())?;
    if !(1.0..367.0).contains(&doy) {
        return Err(bad());
    }
    let year = if yy < 57 { 2000 + yy } else { 1900 + yy };
    Ok(Epoch::from_gregorian_utc_at_midnight(year, 1, 1) + Unit::Day * (doy - 1.0))
}

/// Appends the modulo-10 checksum (digits, and 1 for each minus sign) to a 68-column line.
pub(crate) fn with_checksum(line: String) -> String {
    let sum: u32 = line.chars().map(|c| c.to_digit(10).unwrap_or(u32::from(c == '-'))).sum();
    format!("{line}{}", sum % 10)
}

#[cfg(test)]
mod tests {
    use super::*;

    const L1: &str = "1 25544U 98067A   20194.88612269 -.00002218  00000-0 -31515-4 0  9992";
    const L2: &str = "2 25544  51.6461 221.2784 0001413  89.1723 280.4612 15.49507896236008";

    #[test]
    fn parses_epoch_and_propagates() {
        let tle = Tle::from_lines(L1, L2).unwrap();
        let e = tle.epoch();
        let expect = Epoch::from_gregorian_utc_at_midnight(2020, 7, 12) + Unit::Day * 0.88612269;
        assert!((e - expect).abs().to_seconds() < 1e-6);
        let (r, v) = tle.state_teme_m(0.0).unwrap();
        assert!(r.norm() > 6.6e6 && r.norm() < 6.9e6 && v.norm() > 7.5e3 && v.norm() < 7.8e3);
        let (rg, _) = tle.state_gcrf_m(0.0, &EarthOrientation::default()).unwrap();
        // TEME and GCRF differ by precession since J2000 (~0.29 deg in 2020): ~35 km here.
        assert!(((rg - r).norm() - 35e3).abs() < 10e3, "{}", (rg - r).norm());
    }

    #[test]
    fn checksum_and_bad_lines() {
        assert_eq!(with_checksum(L1[..68].to_string()), L1);
        assert_eq!(with_checksum(L2[..68].to_string()), L2);
        assert!(matches!(Tle::from_lines("1 garbage", L2), Err(EnvError::Tle(_))));
        assert!(Tle::from_lines(L1, L2).unwrap().state_teme_m(f64::NAN).is_err());
    }
}
