//! The sense stage: every sensor at its own period, from the truth at the
//! step's start, into the flight software's measurement buffer. Outputs with
//! latency are held until they are available; the gyro reports the mean rate
//! since its previous sample, from the truth attitude increment.

use heliotrope_fsw::flight::{GyroSample, MagnetometerSample, Measurements, StarTrackerSample};
use heliotrope_fsw::nav::GpsFix;
use heliotrope_hw::{GpsMeasurement, StarTrackerMeasurement, StarTrackerTruth};
use nalgebra::{Matrix3, Vector3};

use crate::faults::Faults;
use crate::truth::Truth;

/// Truth geometry at one instant, in the bus frame B unless named otherwise.
#[derive(Debug, Clone, Copy)]
pub struct Geometry {
    pub c_bi: Matrix3<f64>,
    /// Unit directions to the Sun, the Moon and the Earth's centre.
    pub sun_b: Vector3<f64>,
    pub moon_b: Vector3<f64>,
    pub nadir_b: Vector3<f64>,
    /// Angular radius of the Earth disc [rad].
    pub earth_radius_rad: f64,
    /// Geomagnetic field [T].
    pub b_b_t: Vector3<f64>,
    /// Position and velocity in the Earth-fixed frame [m, m/s].
    pub r_itrf_m: Vector3<f64>,
    pub v_itrf_m_s: Vector3<f64>,
}

impl Geometry {
    pub fn of(truth: &Truth) -> Self {
        let c_bi = heliotrope_model::attitude::dcm_from_quat(&truth.state.q_bi);
        let (sun_b, moon_b, nadir_b, earth_radius_rad) = truth.geometry_b();
        let c = truth.env.c_itrf_gcrf;
        let r = c * truth.r_gcrf_m;
        let w = Vector3::new(0.0, 0.0, heliotrope_fsw::earth::OMEGA_EARTH_RAD_S);
        Geometry { c_bi, sun_b, moon_b, nadir_b, earth_radius_rad, b_b_t: truth.b_field_b_t(), r_itrf_m: r, v_itrf_m_s: c * truth.v_gcrf_m_s - w.cross(&r) }
    }
}

/// Sensor outputs in flight (latency, per unit) and availability counts.
#[derive(Debug, Default)]
pub struct Sensing {
    pending_st: Vec<Option<StarTrackerMeasurement>>,
    pending_gps: Vec<Option<GpsMeasurement>>,
    /// Star-tracker outputs delivered and, of those, valid (all heads).
    pub st_samples: u64,
    pub st_valid: u64,
    /// Whether each head's latest output was valid.
    pub st_head_valid: Vec<bool>,
}

impl Sensing {
    pub fn new(star_trackers: usize, gps: usize) -> Self {
        Sensing { pending_st: vec![None; star_trackers], pending_gps: vec![None; gps], st_head_valid: vec![false; star_trackers], ..Default::default() }
    }

    /// Samples every unit of every sensor due at `t_ns` into `meas`, with
    /// the sensor `faults` of the moment (outages, a gyro's bias step).
    /// `fsw_joint_of` maps each truth joint to the flight software's (encoders read truth joints).
    pub fn sample(&mut self, t_ns: i64, truth: &mut Truth, geo: &Geometry, fsw_joint_of: &[Option<usize>], faults: &Faults, meas: &mut Measurements) {
        let (q_bi, omega_b, theta) = (truth.state.q_bi, truth.state.omega_b, &truth.state.theta);
        let illumination = truth.env.illumination;
        let hw = &mut truth.hw;
        for (u, (g, slot)) in hw.gyros.iter_mut().zip(meas.gyros.iter_mut()).enumerate() {
            if t_ns % g.period_ns() == 0 {
                let x = g.sample_attitude(t_ns, &q_bi, &omega_b);
                *slot = Some(GyroSample { t_ns: x.t_ns, omega_b_rad_s: x.omega_b + faults.gyro_bias_b_rad_s(u, t_ns) });
            }
        }
        let tr = StarTrackerTruth { q_bi, omega_b, sun_b: geo.sun_b, nadir_b: geo.nadir_b, earth_angular_radius_rad: geo.earth_radius_rad, moon_b: Some(geo.moon_b) };
        for (h, st) in hw.star_trackers.iter_mut().enumerate() {
            if t_ns % st.period_ns() == 0 {
                self.pending_st[h] = Some(st.sample(t_ns, &tr));
            }
            if let Some(mut x) = self.pending_st[h].filter(|x| x.available_ns <= t_ns) {
                x.valid &= !faults.star_tracker_out(h, x.t_ns);
                self.st_samples += 1;
                self.st_valid += u64::from(x.valid);
                self.st_head_valid[h] = x.valid;
                if x.valid {
                    meas.star_trackers[h] = Some(StarTrackerSample { t_ns: x.t_ns, q_bi: x.q_bi });
                }
                self.pending_st[h] = None;
            }
        }
        // The coarse cells of every set, in order.
        let mut offset = 0;
        for css in hw.coarse_sun_sensors.iter_mut() {
            let n_cells = css.spec().normals_b.len();
            if t_ns % css.period_ns() == 0 {
                let x = css.sample(t_ns, &geo.sun_b, illumination);
                let end = meas.css_currents.len().min(offset + x.currents().len());
                if end > offset {
                    meas.css_currents[offset..end].copy_from_slice(&x.currents()[..end - offset]);
                }
                meas.css_valid = true;
            }
            offset += n_cells;
        }
        for (fss, slot) in hw.fine_sun_sensors.iter_mut().zip(meas.fine_sun_b.iter_mut()) {
            if t_ns % fss.period_ns() == 0 {
                let x = fss.sample(t_ns, &geo.sun_b, illumination);
                *slot = x.valid.then_some(x.sun_b);
            }
        }
        let mtq_b = hw.magnetorquers.as_ref().map_or(Vector3::zeros(), |q| q.dipole_b_am2());
        for (u, (mag, slot)) in hw.magnetometers.iter_mut().zip(meas.magnetometers.iter_mut()).enumerate() {
            if t_ns % mag.period_ns() == 0 {
                let x = mag.sample(t_ns, &geo.b_b_t, &mtq_b);
                *slot = (x.valid && !faults.magnetometer_out(u, t_ns)).then_some(MagnetometerSample { t_ns: x.t_ns, b_b_t: x.b_b_t });
            }
        }
        // Every receiver; the flight software takes the first valid fix.
        for (g, gps) in hw.gps.iter_mut().enumerate() {
            if t_ns % gps.period_ns() == 0 {
                self.pending_gps[g] = Some(gps.sample(t_ns, &geo.r_itrf_m, &geo.v_itrf_m_s));
            }
            if let Some(x) = self.pending_gps[g].filter(|x| x.available_ns <= t_ns) {
                if x.valid && !faults.gps_out(g, x.t_ns) && meas.gps.is_none() {
                    meas.gps = Some(GpsFix { t_ns: x.t_ns, r_ecef_m: x.r_m, v_ecef_m_s: x.v_m_s });
                }
                self.pending_gps[g] = None;
            }
        }
        for (j, enc) in hw.encoders.iter_mut() {
            if let (Some(f), true) = (fsw_joint_of[*j], t_ns % enc.period_ns() == 0) {
                meas.encoder_rad[f] = Some(enc.sample(t_ns, theta[*j]).angle_rad);
            }
        }
        meas.wheel_speed_rad_s.copy_from_slice(&truth.state.wheel_speed);
    }
}
