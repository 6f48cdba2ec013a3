//! Earth targets of the sample mission: seeded scatter over the globe and a
//! greedy pass schedule from their visibility windows.

use heliotrope_env::geodetic::Geodetic;
use heliotrope_env::targets::Target;
use heliotrope_env::{EnvError, Epoch};
use heliotrope_hw::Stream;
use nalgebra::Vector3;

/// `count` targets uniform in area on the sphere between +-`max_lat_rad`, at sea level.
pub fn scatter(count: usize, max_lat_rad: f64, seed: u64) -> Vec<Geodetic> {
    let mut rng = Stream::new(seed, "targets");
    let zmax = max_lat_rad.sin();
    (0..count)
        .map(|_| {
            let z = (2.0 * rng.uniform() - 1.0) * zmax;
            let lon = (2.0 * rng.uniform() - 1.0) * std::f64::consts::PI;
            Geodetic { lat_rad: z.asin(), lon_rad: lon, alt_m: 0.0 }
        })
        .collect()
}

/// One planned pass: track `target` over `[start_s, end_s]` (seconds from the start).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Pass {
    pub target: usize,
    pub start_s: f64,
    pub end_s: f64,
}

/// The coarse step of the visibility search [s].
pub const SEARCH_STEP_S: f64 = 30.0;

/// The spacecraft position at the search steps, kept from the first target's search for the
/// others (every target is searched at the same epochs); other epochs are computed each time.
struct SharedSteps<F> {
    r_itrf_m: F,
    start: Epoch,
    /// By step index: the epoch (exactly as asked) and the position there.
    memo: Vec<Option<(Epoch, Vector3<f64>)>>,
}

impl<F: FnMut(Epoch) -> Result<Vector3<f64>, EnvError>> SharedSteps<F> {
    fn at(&mut self, e: Epoch) -> Result<Vector3<f64>, EnvError> {
        let t_s = (e - self.start).to_seconds();
        let k = (t_s / SEARCH_STEP_S).round();
        if !(k >= 0.0 && (t_s - k * SEARCH_STEP_S).abs() < 1e-6) {
            return (self.r_itrf_m)(e);
        }
        let k = k as usize;
        if k >= self.memo.len() {
            self.memo.resize(k + 1, None);
        }
        match self.memo[k] {
            Some((at, r)) if at == e => Ok(r),
            _ => {
                let r = (self.r_itrf_m)(e)?;
                self.memo[k] = Some((e, r));
                Ok(r)
            }
        }
    }
}

/// Greedy in time: repeatedly takes the visibility window that starts first
/// among those opening at least `gap_s` after the previous pass ends (room to
/// slew and settle), so the next target rises soon after each slew. Windows
/// shorter than `min_pass_s` are skipped; each target is tracked once.
/// `r_itrf_m(t)` gives the spacecraft's Earth-fixed position; it is called once per
/// search step for all targets together, and again for each target's rise/set refinement.
pub fn plan_passes<F>(targets: &[Target], start: Epoch, duration_s: f64, mask_rad: f64, gap_s: f64, min_pass_s: f64, r_itrf_m: F) -> Result<Vec<Pass>, EnvError>
where
    F: FnMut(Epoch) -> Result<Vector3<f64>, EnvError>,
{
    let mut steps = SharedSteps { r_itrf_m, start, memo: Vec::new() };
    let mut windows: Vec<Pass> = Vec::new();
    for (i, t) in targets.iter().enumerate() {
        for (rise, set) in t.visibility_windows_itrf(start, duration_s, SEARCH_STEP_S, mask_rad, |e| steps.at(e))? {
            let (a, b) = ((rise - start).to_seconds(), (set - start).to_seconds());
            if b - a >= min_pass_s {
                windows.push(Pass { target: i, start_s: a, end_s: b });
            }
        }
    }
    windows.sort_by(|x, y| x.start_s.total_cmp(&y.start_s));
    let mut plan: Vec<Pass> = Vec::new();
    let mut used = vec![false; targets.len()];
    let mut free_from = f64::NEG_INFINITY;
    for w in windows {
        if !used[w.target] && w.start_s >= free_from {
            used[w.target] = true;
            free_from = w.end_s + gap_s;
            plan.push(w);
        }
    }
    Ok(plan)
}

#[cfg(test)]
mod tests {
    use super::*;
    use heliotrope_env::orbit::sso::sso_tle;
    use heliotrope_env::orbit::tle::Tle;
    use heliotrope_env::time::{add_seconds, parse_epoch, EarthOrientation};

    #[test]
    fn scatter_is_uniform_in_area_and_seeded() {
        let a = scatter(4000, 70f64.to_radians(), 1);
        assert_eq!(a, scatter(4000, 70f64.to_radians(), 1));
        assert_ne!(a, scatter(4000, 70f64.to_radians(), 2));
        assert!(a.iter().all(|g| g.lat_rad.abs() <= 70f64.to_radians() && g.lon_rad.abs() <= std::f64::consts::PI));
        // Uniform in area: sin(lat) uniform on [-sin 70, sin 70]; its mean square is sin^2(70)/3.
        let ms = a.iter().map(|g| g.lat_rad.sin().powi(2)).sum::<f64>() / a.len() as f64;
        assert!((ms - 70f64.to_radians().sin().powi(2) / 3.0).abs() < 0.01, "{ms}");
    }

    #[test]
    fn greedy_plan_is_ordered_separated_and_visible() {
        let epoch = parse_epoch("2025-06-21T00:00:00").unwrap();
        let (l1, l2) = sso_tle(525e3, 15.0, epoch).unwrap();
        let tle = Tle::from_lines(&l1, &l2).unwrap();
        let eop = EarthOrientation::default();
        let targets: Vec<Target> = scatter(60, 70f64.to_radians(), 3).into_iter().map(|g| Target::new(g).unwrap()).collect();
        let mask = 10f64.to_radians();
        let r = |e: Epoch| tle.state_gcrf_m((e - tle.epoch()).to_seconds() / 60.0, &eop).map(|(r, _)| r);
        let r_itrf = |e: Epoch| r(e).map(|r| heliotrope_env::frames::c_itrf_gcrf(e, &eop) * r);
        let plan = plan_passes(&targets, epoch, 6.0 * 3600.0, mask, 180.0, 60.0, r_itrf).unwrap();
        assert!(plan.len() >= 10, "only {} passes in 6 h", plan.len());
        for w in plan.windows(2) {
            assert!(w[1].start_s >= w[0].end_s + 180.0 && w[1].start_s - w[0].start_s >= 180.0);
        }
        for p in &plan {
            assert!(p.end_s - p.start_s >= 60.0 && p.start_s >= 0.0 && p.end_s <= 6.0 * 3600.0);
            let mid = add_seconds(epoch, 0.5 * (p.start_s + p.end_s));
            let look = targets[p.target].look(mid, &r(mid).unwrap(), &eop).unwrap();
            assert!(look.elevation_rad > mask);
        }
    }
}
