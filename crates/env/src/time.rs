//! Epochs and time scales. Epochs are `hifitime::Epoch` (UTC, TAI, TT, TDB
//! and leap seconds come from hifitime); this module adds the arguments the
//! Earth models need and the Earth-orientation inputs hifitime does not hold.

use hifitime::{Duration, Epoch, Unit};

use crate::error::EnvError;

/// Seconds in one day.
pub const SECONDS_PER_DAY: f64 = 86_400.0;

/// Parses an ISO-8601 date; without a time-scale suffix it is read as UTC
/// (`2025-03-20T12:00:00`, `2025-03-20T12:00:00Z`, `2025-03-20 12:00:00 TAI`).
pub fn parse_epoch(text: &str) -> Result<Epoch, EnvError> {
    let trimmed = text.trim();
    let body = trimmed.strip_suffix('Z').unwrap_or(trimmed);
    Epoch::from_gregorian_str(body).map_err(|e| EnvError::Epoch { text: text.to_string(), message: e.to_string() })
}

/// Earth-orientation parameters: UT1 - UTC and polar motion. All default to
/// zero, which costs up to 0.9 s of Earth rotation (about 400 m on the
/// ground) and up to about 0.5 arcsec of pole position (about 15 m).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct EarthOrientation {
    /// UT1 - UTC [s].
    pub ut1_minus_utc_s: f64,
    /// Polar motion x_p [rad].
    pub xp_rad: f64,
    /// Polar motion y_p [rad].
    pub yp_rad: f64,
}

fn j2000_from_j1900() -> Duration {
    // J1900 (hifitime's reference, 1900-01-01 00:00) to J2000 (2000-01-01 12:00) in days.
    Unit::Day * 36_524.5
}

/// TT Julian centuries since J2000.
pub fn tt_centuries(epoch: Epoch) -> f64 {
    epoch.to_tt_centuries_j2k()
}

/// TDB Julian centuries since J2000.
pub fn tdb_centuries(epoch: Epoch) -> f64 {
    epoch.to_tdb_centuries_since_j2000()
}

/// UT1 days since J2000 (JD_UT1 - 2451545.0), given UT1 - UTC.
pub fn ut1_days(epoch: Epoch, ut1_minus_utc_s: f64) -> f64 {
    ((epoch.to_utc_duration() - j2000_from_j1900()).to_seconds() + ut1_minus_utc_s) / SECONDS_PER_DAY
}

/// `epoch` shifted by `seconds` (a float number of SI seconds).
pub fn add_seconds(epoch: Epoch, seconds: f64) -> Epoch {
    epoch + Unit::Second * seconds
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parses_utc_with_or_without_z() {
        let a = parse_epoch("2025-03-20T12:00:00").unwrap();
        let b = parse_epoch("2025-03-20T12:00:00Z").unwrap();
        let c = parse_epoch("2025-03-20T12:00:00 UTC").unwrap();
        assert_eq!(a, b);
        assert_eq!(a, c);
        assert!(parse_epoch("yesterday").is_err());
    }

    #[test]
    fn time_scales_offsets() {
        // 2025: TAI - UTC = 37 s, TT - TAI = 32.184 s.
        let e = parse_epoch("2025-01-01T00:00:00").unwrap();
        let tt_minus_utc = (e.to_tt_duration() - e.to_utc_duration()).to_seconds();
        assert!((tt_minus_utc - 69.184).abs() < 1e-9, "{tt_minus_utc}");
        // TDB - TT stays within 1.7 ms.
        assert!((tdb_centuries(e) - tt_centuries(e)).abs() * 36_525.0 * SECONDS_PER_DAY < 2e-3);
    }

    #[test]
    fn ut1_days_at_j2000() {
        let e = parse_epoch("2000-01-01T12:00:00").unwrap();
        assert!(ut1_days(e, 0.0).abs() < 1e-12);
        assert!((ut1_days(e, 43.2) - 0.0005).abs() < 1e-12);
    }
}
