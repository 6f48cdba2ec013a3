//! Eclipse exit predicted from the onboard orbit: the time the spacecraft
//! leaves the (cylindrical) Earth shadow, for pre-positioning the arrays.

use crate::earth::in_shadow;
use crate::models::OnboardEphemeris;
use crate::nav::OrbitPredictor;

/// Coarse search step [s]; a shadow crossing is never shorter in low orbit.
const COARSE_STEP_S: f64 = 10.0;
/// Fine search step inside the crossing's coarse interval [s].
const FINE_STEP_S: f64 = 1.0;

/// Seconds from `t_ns` to the first sunlit instant within `horizon_s`
/// (to `FINE_STEP_S`), predicting the orbit with `orbit` (a predictor valid
/// from `t_ns` on); `None` when still in shadow at the horizon. 0 when sunlit at `t_ns`.
pub fn sunrise_in_s(orbit: &OrbitPredictor, eph: &dyn OnboardEphemeris, t_ns: i64, horizon_s: f64) -> Option<f64> {
    let lit = |p: &mut OrbitPredictor, t: i64| !in_shadow(&p.at(t).0, &eph.sun_dir_eci(t));
    let mut coarse = *orbit;
    if lit(&mut coarse, t_ns) {
        return Some(0.0);
    }
    let steps = (horizon_s / COARSE_STEP_S).ceil() as i64;
    let coarse_ns = (COARSE_STEP_S * 1e9) as i64;
    let fine_ns = (FINE_STEP_S * 1e9) as i64;
    let mut last_dark = *orbit;
    for k in 1..=steps {
        let t = t_ns + k * coarse_ns;
        if lit(&mut coarse, t) {
            // Back to the last dark sample and forward in fine steps.
            let t0 = t - coarse_ns;
            let mut fine = last_dark;
            let n = coarse_ns / fine_ns;
            let first = (1..=n).find(|i| lit(&mut fine, t0 + i * fine_ns)).unwrap_or(n);
            return Some((t0 + first * fine_ns - t_ns) as f64 * 1e-9);
        }
        last_dark = coarse;
    }
    None
}
