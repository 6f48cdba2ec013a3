//! Environmental disturbance loads on one rigid body of the spacecraft:
//! gravity gradient, aerodynamic drag and solar radiation pressure on flat
//! plates, and the torque of a residual magnetic dipole.
//!
//! Each body carries its plates in its own frame, so appendage plates turn
//! with their joints; the caller evaluates every body with its own attitude
//! and position and gets a wrench in that body's frame about its CoM. Plates
//! do not shadow each other, and the flow velocity of a plate is that of the
//! body's CoM (rotation adds ~1e-6 of it).

use nalgebra::{Matrix3, Vector3};

use crate::error::{finite, finite3, EnvError};
use crate::frames::EARTH_ROTATION_RAD_S;
use crate::sun::AU_M;

/// Speed of light [m/s].
pub const SPEED_OF_LIGHT_M_S: f64 = 299_792_458.0;
/// Total solar irradiance at 1 AU [W/m^2] (Kopp & Lean 2011).
pub const SOLAR_IRRADIANCE_W_M2: f64 = 1361.0;

/// A flat surface element of a body, in that body's frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Plate {
    pub area_m2: f64,
    /// Outward unit normal, body frame (the plate is one-sided: give a back
    /// face its own plate).
    pub normal_b: Vector3<f64>,
    /// Centre of the plate, body frame, from the body frame's origin [m].
    pub center_m: Vector3<f64>,
    /// Fractions of incident light reflected specularly, reflected diffusely
    /// and absorbed; each in [0, 1], summing to 1.
    pub specular: f64,
    pub diffuse: f64,
    pub absorption: f64,
}

impl Plate {
    /// A validated plate; the normal is normalised, errors name the field.
    pub fn new(area_m2: f64, normal_b: Vector3<f64>, center_m: Vector3<f64>, specular: f64, diffuse: f64, absorption: f64) -> Result<Plate, EnvError> {
        if finite("area_m2", area_m2)? <= 0.0 {
            return Err(EnvError::input("area_m2", format!("must be positive, found {area_m2}")));
        }
        finite3("normal_b", &normal_b)?;
        finite3("center_m", &center_m)?;
        let n = normal_b.norm();
        if n < 1e-9 {
            return Err(EnvError::input("normal_b", "must be non-zero"));
        }
        for (name, c) in [("specular", specular), ("diffuse", diffuse), ("absorption", absorption)] {
            if !(0.0..=1.0).contains(&finite(name, c)?) {
                return Err(EnvError::input(name, format!("must be in [0, 1], found {c}")));
            }
        }
        if (specular + diffuse + absorption - 1.0).abs() > 1e-6 {
            return Err(EnvError::input("absorption", format!("specular + diffuse + absorption must be 1, found {}", specular + diffuse + absorption)));
        }
        Ok(Plate { area_m2, normal_b: normal_b / n, center_m, specular, diffuse, absorption })
    }
}

/// A force and a torque about a stated point, in a body frame [N, N m].
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Wrench {
    pub force_n: Vector3<f64>,
    pub torque_nm: Vector3<f64>,
}

impl std::ops::Add for Wrench {
    type Output = Wrench;
    fn add(self, o: Wrench) -> Wrench {
        Wrench { force_n: self.force_n + o.force_n, torque_nm: self.torque_nm + o.torque_nm }
    }
}

fn about(plates: &[Plate], com_m: &Vector3<f64>, force: impl Fn(&Plate) -> Vector3<f64>) -> Wrench {
    plates.iter().fold(Wrench::default(), |w, p| {
        let f = force(p);
        w + Wrench { force_n: f, torque_nm: (p.center_m - com_m).cross(&f) }
    })
}

/// Solar radiation pressure [Pa] at `r_sat_m` from the Sun at `r_sun_m`
/// (same frame), scaled by the illumination fraction.
pub fn solar_pressure_pa(r_sat_m: &Vector3<f64>, r_sun_m: &Vector3<f64>, illumination: f64) -> f64 {
    let d = (r_sun_m - r_sat_m).norm();
    SOLAR_IRRADIANCE_W_M2 / SPEED_OF_LIGHT_M_S * (AU_M / d).powi(2) * illumination
}

/// SRP wrench about `com_m` on plates lit from the unit direction `sun_b`
/// (spacecraft to Sun, body frame) at pressure `pressure_pa`:
/// F = -P A cos(t) [(1 - s) u + 2 (s cos(t) + d/3) n] for cos(t) = n.u > 0.
pub fn srp_wrench(plates: &[Plate], com_m: &Vector3<f64>, sun_b: &Vector3<f64>, pressure_pa: f64) -> Wrench {
    about(plates, com_m, |p| {
        let cos_t = p.normal_b.dot(sun_b);
        if cos_t <= 0.0 {
            return Vector3::zeros();
        }
        -pressure_pa * p.area_m2 * cos_t * ((1.0 - p.specular) * sun_b + 2.0 * (p.specular * cos_t + p.diffuse / 3.0) * p.normal_b)
    })
}

/// Drag wrench about `com_m` for the body moving at `v_rel_b_m_s` through the
/// air (body frame) with density `density_kg_m3` and drag coefficient `cd`:
/// F = -1/2 rho cd A (n.v^) |v| v for plates facing the flow (n.v^ > 0).
pub fn drag_wrench(plates: &[Plate], com_m: &Vector3<f64>, v_rel_b_m_s: &Vector3<f64>, density_kg_m3: f64, cd: f64) -> Wrench {
    let speed = v_rel_b_m_s.norm();
    if speed == 0.0 {
        return Wrench::default();
    }
    let v_hat = v_rel_b_m_s / speed;
    about(plates, com_m, |p| {
        let cos_t = p.normal_b.dot(&v_hat);
        if cos_t <= 0.0 {
            return Vector3::zeros();
        }
        -0.5 * density_kg_m3 * cd * p.area_m2 * cos_t * speed * v_rel_b_m_s
    })
}

/// Velocity relative to an atmosphere co-rotating with the Earth, inertial
/// frame with z along the rotation axis [m/s].
pub fn air_relative_velocity(r_eci_m: &Vector3<f64>, v_eci_m_s: &Vector3<f64>) -> Vector3<f64> {
    v_eci_m_s - Vector3::new(0.0, 0.0, EARTH_ROTATION_RAD_S).cross(r_eci_m)
}

/// Gravity-gradient torque about the CoM [N m], body frame:
/// 3 mu / R^3 (R^ x I R^), with `r_b_m` the geocentric position of the body's CoM in its frame.
pub fn gravity_gradient_torque(mu_m3_s2: f64, r_b_m: &Vector3<f64>, inertia_kg_m2: &Matrix3<f64>) -> Vector3<f64> {
    let r = r_b_m.norm();
    let u = r_b_m / r;
    3.0 * mu_m3_s2 / (r * r * r) * u.cross(&(inertia_kg_m2 * u))
}

/// Torque of a magnetic dipole `m_b_a_m2` [A m^2] in the field `b_b_t` [T], both in the body frame.
pub fn magnetic_torque(m_b_a_m2: &Vector3<f64>, b_b_t: &Vector3<f64>) -> Vector3<f64> {
    m_b_a_m2.cross(b_b_t)
}

/// The environment at the spacecraft, shared by its bodies (inertial frame, GCRF).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Ambient {
    /// Geocentric Sun position [m].
    pub sun_gcrf_m: Vector3<f64>,
    /// Visible fraction of the solar disk, in [0, 1].
    pub illumination: f64,
    pub density_kg_m3: f64,
    pub drag_coefficient: f64,
    /// Gravitational parameter of the Earth [m^3/s^2].
    pub mu_m3_s2: f64,
}

/// One rigid body at one instant: attitude, CoM state, mass properties, surface.
#[derive(Debug, Clone, Copy)]
pub struct BodyState<'a> {
    /// Maps GCRF components to this body's frame.
    pub c_b_gcrf: Matrix3<f64>,
    /// Geocentric position and velocity of the body's CoM, GCRF [m, m/s].
    pub r_gcrf_m: Vector3<f64>,
    pub v_gcrf_m_s: Vector3<f64>,
    /// CoM in the body frame, from its origin [m] (the point torques are about).
    pub com_m: Vector3<f64>,
    /// Inertia about the CoM, body frame [kg m^2].
    pub inertia_kg_m2: &'a Matrix3<f64>,
    pub plates: &'a [Plate],
}

/// Gravity gradient + drag + SRP on one body: force and torque about its CoM, in its frame.
pub fn body_wrench(body: &BodyState<'_>, ambient: &Ambient) -> Wrench {
    let c = &body.c_b_gcrf;
    let gg = gravity_gradient_torque(ambient.mu_m3_s2, &(c * body.r_gcrf_m), body.inertia_kg_m2);
    let v_air_b = c * air_relative_velocity(&body.r_gcrf_m, &body.v_gcrf_m_s);
    let drag = drag_wrench(body.plates, &body.com_m, &v_air_b, ambient.density_kg_m3, ambient.drag_coefficient);
    let to_sun = ambient.sun_gcrf_m - body.r_gcrf_m;
    let srp = srp_wrench(body.plates, &body.com_m, &(c * to_sun.normalize()), solar_pressure_pa(&body.r_gcrf_m, &ambient.sun_gcrf_m, ambient.illumination));
    Wrench { force_n: Vector3::zeros(), torque_nm: gg } + drag + srp
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::orbit::EARTH_MU_M3_S2;

    /// Two plates: 1 m^2 facing +x at (0.5, 0, 0) with s = 0.3, d = 0.2, a = 0.5;
    /// 2 m^2 facing +y at (0, 0.2, 0.1), black (a = 1). Reference point (0.1, 0, 0).
    fn craft() -> (Vec<Plate>, Vector3<f64>) {
        (
            vec![
                Plate::new(1.0, Vector3::x(), Vector3::new(0.5, 0.0, 0.0), 0.3, 0.2, 0.5).unwrap(),
                Plate::new(2.0, Vector3::new(0.0, 2.0, 0.0), Vector3::new(0.0, 0.2, 0.1), 0.0, 0.0, 1.0).unwrap(),
            ],
            Vector3::new(0.1, 0.0, 0.0),
        )
    }

    #[test]
    fn srp_on_two_plates_by_hand() {
        let (plates, com) = craft();
        let p = 4.5e-6;
        let u = Vector3::new(1.0, 1.0, 0.0) / 2f64.sqrt();
        let w = srp_wrench(&plates, &com, &u, p);
        // Plate 1: cos = 1/sqrt2; F1 = -P (1/sqrt2) [0.7 u + 2 (0.3/sqrt2 + 0.2/3) x]
        //   = -P [0.35 + 0.3 + 0.2 sqrt2/3, 0.35, 0] = -P [0.744281, 0.35, 0].
        // Plate 2: cos = 1/sqrt2, A = 2: F2 = -2 P (1/sqrt2) u = -P [1, 1, 0].
        let f1 = -p * Vector3::new(0.65 + 0.2 * 2f64.sqrt() / 3.0, 0.35, 0.0);
        let f2 = -p * Vector3::new(1.0, 1.0, 0.0);
        assert!((w.force_n - (f1 + f2)).norm() < 1e-18);
        // Torques about (0.1, 0, 0): arm1 = (0.4, 0, 0), arm2 = (-0.1, 0.2, 0.1).
        // arm1 x F1 = (0, 0, 0.4 F1y); arm2 x F2 = (0.2*0 - 0.1*F2y, 0.1*F2x - (-0.1)*0, -0.1*F2y - 0.2*F2x).
        let t = Vector3::new(-0.1 * f2.y, 0.1 * f2.x, 0.4 * f1.y - 0.1 * f2.y - 0.2 * f2.x);
        assert!((w.torque_nm - t).norm() < 1e-18, "{} {}", w.torque_nm, t);
        // From behind nothing is lit.
        assert_eq!(srp_wrench(&plates, &com, &(-u), p), Wrench::default());
    }

    #[test]
    fn drag_on_two_plates_by_hand() {
        let (plates, com) = craft();
        let v = Vector3::new(7_000.0, 0.0, -1_000.0);
        let (rho, cd) = (4.709e-13, 2.2);
        let w = drag_wrench(&plates, &com, &v, rho, cd);
        // Only plate 1 faces the flow: cos = 7000/|v|; F = -0.5 rho cd (1 m^2) cos |v| v = -0.5 rho cd 7000 v.
        let f = -0.5 * rho * cd * 7_000.0 * v;
        assert!((w.force_n - f).norm() < 1e-20);
        assert!((w.torque_nm - Vector3::new(0.4, 0.0, 0.0).cross(&f)).norm() < 1e-20);
        assert_eq!(drag_wrench(&plates, &com, &Vector3::zeros(), rho, cd), Wrench::default());
    }

    #[test]
    fn gravity_gradient_closed_form_and_point_masses() {
        let inertia = Matrix3::new(10.0, 0.5, -0.2, 0.5, 8.0, 0.1, -0.2, 0.1, 5.0);
        let r = Vector3::new(4.0e6, -3.0e6, 4.5e6);
        let tau = gravity_gradient_torque(EARTH_MU_M3_S2, &r, &inertia);
        let u = r.normalize();
        let closed = 3.0 * EARTH_MU_M3_S2 / r.norm().powi(3) * u.cross(&(inertia * u));
        assert!((tau - closed).norm() < 1e-15 * closed.norm());
        // The same torque from Newtonian gravity on six point masses with this inertia.
        let eig = inertia.symmetric_eigen();
        let (mut total, mass) = (Vector3::zeros(), 1.0);
        for k in 0..3 {
            // Principal moments J_k = sum over pairs on other axes: pair on axis k at +-d_k with mass/2 each.
            let (ja, jb, jc) = (eig.eigenvalues[k], eig.eigenvalues[(k + 1) % 3], eig.eigenvalues[(k + 2) % 3]);
            let d2 = (jb + jc - ja) / (2.0 * mass);
            let axis = eig.eigenvectors.column(k).into_owned() * d2.sqrt();
            for s in [-1.0, 1.0] {
                let rho = s * axis;
                let g = -EARTH_MU_M3_S2 * (mass / 2.0) * (r + rho) / (r + rho).norm().powi(3);
                total += rho.cross(&g);
            }
        }
        assert!((total - tau).norm() < 1e-5 * tau.norm(), "{total} {tau}");
    }

    #[test]
    fn body_wrench_sums_the_three_loads() {
        let (plates, com) = craft();
        let inertia = Matrix3::from_diagonal(&Vector3::new(3.0, 2.0, 1.0));
        let c = crate::frames::rot3(0.3) * crate::frames::rot1(-0.2);
        let body = BodyState { c_b_gcrf: c, r_gcrf_m: Vector3::new(6.9e6, 1.0e5, -2.0e5), v_gcrf_m_s: Vector3::new(100.0, 7.5e3, 500.0), com_m: com, inertia_kg_m2: &inertia, plates: &plates };
        let ambient = Ambient { sun_gcrf_m: Vector3::new(AU_M, 1e9, 0.0), illumination: 0.5, density_kg_m3: 4.7e-13, drag_coefficient: 2.2, mu_m3_s2: EARTH_MU_M3_S2 };
        let w = body_wrench(&body, &ambient);
        let gg = gravity_gradient_torque(EARTH_MU_M3_S2, &(c * body.r_gcrf_m), &inertia);
        let drag = drag_wrench(&plates, &com, &(c * air_relative_velocity(&body.r_gcrf_m, &body.v_gcrf_m_s)), 4.7e-13, 2.2);
        let p = solar_pressure_pa(&body.r_gcrf_m, &ambient.sun_gcrf_m, 0.5);
        assert!((p - 0.5 * 1361.0 / SPEED_OF_LIGHT_M_S * (AU_M / (ambient.sun_gcrf_m - body.r_gcrf_m).norm()).powi(2)).abs() < 1e-18);
        let srp = srp_wrench(&plates, &com, &(c * (ambient.sun_gcrf_m - body.r_gcrf_m).normalize()), p);
        assert!((w.torque_nm - (gg + drag.torque_nm + srp.torque_nm)).norm() < 1e-20);
        assert!((w.force_n - (drag.force_n + srp.force_n)).norm() < 1e-20);
        assert!(w.force_n.norm() > 0.0 && gg.norm() > 0.0);
    }

    #[test]
    fn plate_validation_names_fields() {
        let e = Plate::new(1.0, Vector3::x(), Vector3::zeros(), 0.5, 0.5, 0.5).unwrap_err();
        assert!(e.to_string().starts_with("absorption"));
        assert!(Plate::new(0.0, Vector3::x(), Vector3::zeros(), 0.0, 0.0, 1.0).unwrap_err().to_string().starts_with("area_m2"));
        assert!(Plate::new(1.0, Vector3::zeros(), Vector3::zeros(), 0.0, 0.0, 1.0).unwrap_err().to_string().starts_with("normal_b"));
        assert_eq!(magnetic_torque(&Vector3::x(), &Vector3::y()), Vector3::z());
    }
}
