//! Electrical power: articulated solar arrays with the Kelly cosine and a battery.
//!
//! Generation per array `P = gamma(beta) * P_max * illumination` (paper Eq. 27),
//! with `gamma` the Kelly cosine: the cosine law times the tabulated Kelly
//! correction, interpolated linearly.

use heliotrope_model::config::{count, num, Fields, Problems, Range};

/// Kelly cosine: incidence angle [deg] -> relative power, the tabulated values
/// of the mission specification (after Patel, *Spacecraft Power Systems*,
/// 2004). Zero from 85 deg on.
const KELLY_DEG: [(f64, f64); 7] = [(0.0, 1.000), (30.0, 0.866), (50.0, 0.635), (60.0, 0.450), (80.0, 0.100), (85.0, 0.0), (180.0, 0.0)];

/// Relative power generated at Sun incidence angle `beta_rad` (angle between
/// the power-face normal and the Sun direction), in [0, 1].
///
/// The table is the cosine law up to 30 deg (cos 30 deg = 0.866) and falls
/// below it further out (cover-glass reflection). Interpolating the table
/// itself would put a 0.45 %/deg slope at normal incidence, where the true
/// curve is flat (cos 1 deg = 0.99985); so the correction `gamma / cos` is
/// interpolated and multiplied by `cos beta`: exact at every table point,
/// the cosine law below 30 deg.
pub fn kelly_cosine(beta_rad: f64) -> f64 {
    let deg = beta_rad.abs().to_degrees().min(180.0);
    let ratio = |(a, g): (f64, f64)| if g > 0.0 { g / a.to_radians().cos() } else { 0.0 };
    for w in KELLY_DEG.windows(2) {
        let (a0, a1) = (w[0].0, w[1].0);
        if deg <= a1 {
            let (k0, k1) = (ratio(w[0]), ratio(w[1]));
            return deg.to_radians().cos() * (k0 + (k1 - k0) * (deg - a0) / (a1 - a0));
        }
    }
    0.0
}

/// Most strings per array, and cells per string.
pub const MAX_CELLS: u32 = 10_000;

/// One solar array: strings of identical cells on its +Z power face.
#[derive(Debug, Clone, PartialEq)]
pub struct ArraySpec {
    pub strings: u32,
    pub cells_per_string: u32,
    /// Active area of one cell [m^2].
    pub cell_area_m2: f64,
    /// Cell efficiency at normal incidence (beginning of life, 28 C) [-].
    pub cell_efficiency: f64,
    /// Solar irradiance at 1 au [W/m^2].
    pub solar_flux_w_m2: f64,
}

impl Default for ArraySpec {
    /// Five strings of 12 triple-junction cells (30.18 cm^2, 29.5 %: datasheet
    /// class of Azur Space 3G30C / Spectrolab UTJ), AM0 1361 W/m^2 (TSI, Kopp &
    /// Lean 2011): 72.7 W at normal incidence.
    fn default() -> Self {
        ArraySpec { strings: 5, cells_per_string: 12, cell_area_m2: 30.18e-4, cell_efficiency: 0.295, solar_flux_w_m2: 1361.0 }
    }
}

impl ArraySpec {
    /// Power at normal incidence, full Sun [W].
    pub fn p_max_w(&self) -> f64 {
        f64::from(self.strings) * f64::from(self.cells_per_string) * self.cell_area_m2 * self.cell_efficiency * self.solar_flux_w_m2
    }

    /// Reads `[power.array]`-style keys over the defaults.
    pub fn read(t: &mut Fields<'_>, errs: &mut Problems) -> Self {
        let d = ArraySpec::default();
        let mut whole = |key: &str, default: u32, errs: &mut Problems| {
            let n = count(t, key, default.into(), 1, errs);
            if n > MAX_CELLS.into() {
                errs.push(t.key_path(key), format!("at most {MAX_CELLS}, found {n}"));
                return default;
            }
            n as u32
        };
        let strings = whole("strings", d.strings, errs);
        let cells = whole("cells_per_string", d.cells_per_string, errs);
        // A cell is at most 1 m^2; the flux at most 2e4 W/m^2 (Mercury at perihelion is 1.45e4).
        let area = num(t, "cell_area_m2", d.cell_area_m2, Range::PositiveAtMost(1.0), errs);
        let eff = num(t, "cell_efficiency", d.cell_efficiency, Range::Within(0.0, 1.0), errs);
        let flux = num(t, "solar_flux_w_m2", d.solar_flux_w_m2, Range::PositiveAtMost(2e4), errs);
        ArraySpec { strings, cells_per_string: cells, cell_area_m2: area, cell_efficiency: eff, solar_flux_w_m2: flux }
    }
}

/// Battery and load.
#[derive(Debug, Clone, PartialEq)]
pub struct BatterySpec {
    pub capacity_wh: f64,
    /// Continuous bus load [W].
    pub load_w: f64,
    /// Initial depth of discharge [-] (0.18 = 18 %).
    pub initial_dod: f64,
    /// Depth of discharge beyond which the battery is degraded [-].
    pub dod_limit: f64,
    /// Charge efficiency (energy stored / energy delivered to the battery) [-].
    pub charge_efficiency: f64,
    /// Discharge efficiency (energy delivered / energy drawn from the cells) [-].
    pub discharge_efficiency: f64,
}

impl Default for BatterySpec {
    /// The paper's 200 Wh, 50 W, 18 % initial DoD and 20 % limit; Li-ion
    /// round-trip efficiency ~0.9 split evenly (0.95 each way).
    fn default() -> Self {
        BatterySpec { capacity_wh: 200.0, load_w: 50.0, initial_dod: 0.18, dod_limit: 0.20, charge_efficiency: 0.95, discharge_efficiency: 0.95 }
    }
}

impl BatterySpec {
    pub fn read(t: &mut Fields<'_>, errs: &mut Problems) -> Self {
        let d = BatterySpec::default();
        BatterySpec {
            capacity_wh: num(t, "capacity_wh", d.capacity_wh, Range::Positive, errs),
            load_w: num(t, "load_w", d.load_w, Range::NonNegative, errs),
            initial_dod: num(t, "initial_dod", d.initial_dod, Range::Within(0.0, 1.0), errs),
            dod_limit: num(t, "dod_limit", d.dod_limit, Range::Within(0.0, 1.0), errs),
            charge_efficiency: num(t, "charge_efficiency", d.charge_efficiency, Range::Within(0.0, 1.0), errs),
            // Energy drawn is divided by it: zero is no battery at all.
            discharge_efficiency: num(t, "discharge_efficiency", d.discharge_efficiency, Range::PositiveAtMost(1.0), errs),
        }
    }
}

/// Battery state of charge, integrated with the energy balance.
#[derive(Debug, Clone, PartialEq)]
pub struct Battery {
    pub spec: BatterySpec,
    /// Depth of discharge in [0, 1].
    pub dod: f64,
}

impl Battery {
    pub fn new(spec: BatterySpec) -> Self {
        let dod = spec.initial_dod;
        Battery { spec, dod }
    }

    /// Advances by `dt_s` with `generated_w` from the arrays; surplus beyond
    /// full charge is shunted. Returns the new depth of discharge.
    pub fn step(&mut self, generated_w: f64, dt_s: f64) -> f64 {
        let net_w = generated_w - self.spec.load_w;
        let stored_w = if net_w >= 0.0 { net_w * self.spec.charge_efficiency } else { net_w / self.spec.discharge_efficiency };
        self.dod = (self.dod - stored_w * dt_s / 3600.0 / self.spec.capacity_wh).clamp(0.0, 1.0);
        self.dod
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn kelly_cosine_matches_the_table_and_interpolates() {
        for (deg, g) in [(0.0, 1.0), (30.0, 0.866), (50.0, 0.635), (60.0, 0.45), (80.0, 0.1), (85.0, 0.0), (120.0, 0.0)] {
            assert!((kelly_cosine(f64::to_radians(deg)) - g).abs() < 1e-12, "{deg}");
        }
        assert!((kelly_cosine(f64::to_radians(-30.0)) - 0.866).abs() < 1e-12);
        // Between the knots: the cosine times the interpolated correction.
        let k = |a: f64, g: f64| g / a.to_radians().cos();
        let k55 = 0.5 * (k(50.0, 0.635) + k(60.0, 0.45));
        assert!((kelly_cosine(f64::to_radians(55.0)) - 55f64.to_radians().cos() * k55).abs() < 1e-12);
    }

    #[test]
    fn kelly_cosine_is_the_cosine_law_near_normal_and_never_rises() {
        // The table's first segment is the cosine law (0.866 = cos 30 deg to 3 digits).
        for i in 0..=300 {
            let b = f64::to_radians(i as f64 * 0.1);
            assert!((kelly_cosine(b) - b.cos() * (1.0 + (0.866 / 30f64.to_radians().cos() - 1.0) * i as f64 / 300.0)).abs() < 1e-12);
            // Within the table's 3-digit rounding of cos 30 deg (2.9e-5 relative).
            assert!((kelly_cosine(b) - b.cos()).abs() < 3e-5, "{i}");
        }
        let mut prev = 1.0;
        for i in 0..=1800 {
            let g = kelly_cosine(f64::to_radians(i as f64 * 0.1));
            assert!(g <= prev + 1e-15 && (0.0..=1.0).contains(&g), "{i}");
            prev = g;
        }
    }

    #[test]
    fn default_array_power() {
        assert!((ArraySpec::default().p_max_w() - 72.70).abs() < 0.01);
    }

    #[test]
    fn battery_energy_balance() {
        let mut b = Battery::new(BatterySpec::default());
        // One hour of eclipse at 50 W: 50 / 0.95 Wh drawn out of 200 Wh.
        b.step(0.0, 3600.0);
        assert!((b.dod - (0.18 + 50.0 / 0.95 / 200.0)).abs() < 1e-12);
        // Large surplus saturates at full charge.
        b.step(1000.0, 3600.0);
        assert_eq!(b.dod, 0.0);
    }
}
