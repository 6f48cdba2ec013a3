//! The spacecraft description: bodies (the first is the floating bus),
//! revolute joints forming a tree, and reaction-wheel rotors on the bus.
//!
//! Loaded from TOML (see `examples/spacecraft/reference.toml`) and validated
//! once; every problem is reported with its path.

use nalgebra::{Matrix3, SymmetricEigen, Unit, Vector3};
use toml::Value;

use crate::config::{parse_toml, show, ConfigError, Fields, Problems};

/// A revolute joint attaching a body to its parent.
#[derive(Debug, Clone, PartialEq)]
pub struct Joint {
    /// Index of the parent body (always smaller than the child's index).
    pub parent: usize,
    /// Unit joint axis; same components in the parent and the child frame.
    pub axis: Unit<Vector3<f64>>,
    /// Joint point in the parent frame, from the parent frame's origin [m].
    pub position_m: Vector3<f64>,
    /// Child centre of mass from the joint point, in the child frame [m].
    pub child_com_m: Vector3<f64>,
    /// Torsional spring and damper acting across the joint (a flexible
    /// hinge: a panel's first mode as a hinged sub-body). The torque on the
    /// child about +axis is `-stiffness (theta - rest) - damping theta_dot`,
    /// with the reaction on the parent; both zero for a free joint.
    pub stiffness_nm_rad: f64,
    pub damping_nm_s_rad: f64,
    pub rest_angle_rad: f64,
}

impl Joint {
    /// The spring-damper torque on the child about +axis at `theta_rad`, `theta_dot_rad_s` [N m].
    #[inline]
    pub fn spring_torque_nm(&self, theta_rad: f64, theta_dot_rad_s: f64) -> f64 {
        -self.stiffness_nm_rad * (theta_rad - self.rest_angle_rad) - self.damping_nm_s_rad * theta_dot_rad_s
    }

    /// Whether the joint carries a spring or a damper.
    pub fn is_flexible(&self) -> bool {
        self.stiffness_nm_rad > 0.0 || self.damping_nm_s_rad > 0.0
    }
}

/// A flat surface element of a body for disturbance torques (drag, solar
/// radiation pressure), in the body's own frame; one-sided.
#[derive(Debug, Clone, PartialEq)]
pub struct Plate {
    pub area_m2: f64,
    /// Outward unit normal, body frame.
    pub normal: Unit<Vector3<f64>>,
    /// Plate centre from the body frame's origin, body frame [m].
    pub center_m: Vector3<f64>,
    /// Fractions of incident light reflected specularly, diffusely, and absorbed (sum 1).
    pub specular: f64,
    pub diffuse: f64,
    pub absorption: f64,
}

/// A rigid body. The bus (index 0) has no joint; every other body has one.
#[derive(Debug, Clone, PartialEq)]
pub struct Body {
    pub name: String,
    pub mass_kg: f64,
    /// Inertia tensor about the body's own centre of mass, in its own frame [kg m^2].
    pub inertia_kg_m2: Matrix3<f64>,
    pub joint: Option<Joint>,
    /// Surfaces for disturbance torques (`[[body.plate]]`); may be empty.
    pub plates: Vec<Plate>,
}

/// A balanced axisymmetric reaction-wheel rotor mounted on the bus. Its mass
/// and transverse inertia are included in the bus; only the spin inertia is
/// its own. Its state is the spin rate relative to the bus.
#[derive(Debug, Clone, PartialEq)]
pub struct Wheel {
    pub name: String,
    /// Unit spin axis in the bus frame.
    pub axis_b: Unit<Vector3<f64>>,
    pub spin_inertia_kg_m2: f64,
}

/// A validated spacecraft: bodies in an order that names each parent before
/// its children, and wheels.
#[derive(Debug, Clone, PartialEq)]
pub struct Spacecraft {
    pub bodies: Vec<Body>,
    pub wheels: Vec<Wheel>,
}

impl Spacecraft {
    /// Parses and validates a TOML document.
    pub fn from_toml_str(text: &str) -> Result<Self, ConfigError> {
        Self::from_value(&parse_toml(text)?)
    }

    /// Validates an already-parsed configuration tree.
    pub fn from_value(value: &Value) -> Result<Self, ConfigError> {
        let mut errs = Problems::default();
        let sc = match Fields::new(value, "", &mut errs) {
            Some(mut top) => {
                let sc = read_spacecraft(&mut top, &mut errs);
                top.finish(&mut errs);
                sc
            }
            None => None,
        };
        match sc {
            Some(sc) if errs.is_empty() => Ok(sc),
            _ => errs.into_result(|| unreachable!("problems were recorded")),
        }
    }

    /// Reads the spacecraft fields of `top` (for documents that embed a
    /// spacecraft among other sections), recording problems in `errs`.
    pub fn read(top: &mut Fields<'_>, errs: &mut Problems) -> Option<Self> {
        read_spacecraft(top, errs)
    }

    /// Number of appendages (bodies other than the bus).
    pub fn n_joints(&self) -> usize {
        self.bodies.len() - 1
    }

    pub fn n_wheels(&self) -> usize {
        self.wheels.len()
    }

    /// Size of the generalized-speed vector nu = [omega_b, v_i, theta_dot, wheel_speed].
    pub fn n_dof(&self) -> usize {
        6 + self.n_joints() + self.n_wheels()
    }

    pub fn total_mass_kg(&self) -> f64 {
        self.bodies.iter().map(|b| b.mass_kg).sum()
    }

    /// The joint of body `k` (k >= 1).
    #[inline]
    pub fn joint(&self, k: usize) -> &Joint {
        self.bodies[k].joint.as_ref().expect("bodies after the bus always have a joint")
    }
}

/// Bounds beyond any spacecraft (the International Space Station is 4.2e5 kg,
/// 110 m across, inertia ~1e8 kg m^2): they keep every product of the
/// dynamics finite.
pub const MAX_MASS_KG: f64 = 1e6;
pub const MAX_LENGTH_M: f64 = 1e3;
pub const MAX_AREA_M2: f64 = 1e4;
pub const MAX_INERTIA_KG_M2: f64 = 1e9;
/// Largest rotor spin inertia (control-moment-gyro rotors are a few kg m^2).
pub const MAX_SPIN_INERTIA_KG_M2: f64 = 1e3;

/// A required positive quantity no larger than `max`.
fn positive(t: &mut Fields<'_>, key: &str, max: f64, errs: &mut Problems) -> Option<f64> {
    let x = t.f64(key, errs)?;
    if x <= 0.0 {
        errs.push(t.key_path(key), format!("must be positive, found {}", show(x)));
        return None;
    }
    if x > max {
        errs.push(t.key_path(key), format!("must be at most {max:e} (beyond any spacecraft), found {}", show(x)));
        return None;
    }
    Some(x)
}

/// A required position whose components are within [`MAX_LENGTH_M`].
fn position(t: &mut Fields<'_>, key: &str, errs: &mut Problems) -> Option<Vector3<f64>> {
    let v = t.vec3(key, errs)?;
    if v.amax() > MAX_LENGTH_M {
        errs.push(t.key_path(key), format!("components must be within +-{MAX_LENGTH_M} m (beyond any spacecraft), found {:?}", v.as_slice()));
        return None;
    }
    Some(v)
}

/// Relative tolerance on the symmetry and triangle-inequality checks: tensors
/// typed with a few significant digits must still load.
const INERTIA_RTOL: f64 = 1e-9;

/// A joint as read, before parent names are resolved; fields that failed to
/// parse are `None` so the remaining checks still run.
struct RawJoint<'a> {
    parent: Option<&'a str>,
    parent_path: String,
    joint: Option<Joint>,
}

/// Most bodies a spacecraft may have: the dense mass-matrix solve of every
/// dynamics step grows as the cube of the degrees of freedom (64 bodies: a
/// few milliseconds per step, a 24 h run at 10 Hz in hours).
pub const MAX_BODIES: usize = 64;
/// Most reaction wheels (same reason; real clusters have 3 to 6).
pub const MAX_WHEELS: usize = 32;

fn read_spacecraft(top: &mut Fields<'_>, errs: &mut Problems) -> Option<Spacecraft> {
    let body_path = top.key_path("body");
    let wheel_path = top.key_path("wheel");
    let before = errs.len();
    let body_tables = top.tables("body", errs);
    if top.raw("body").is_none() {
        errs.push(body_path.clone(), "missing field: at least one [[body]] (the bus) is required");
    } else if body_tables.is_empty() && errs.len() == before {
        errs.push(body_path.clone(), "at least one [[body]] (the bus) is required");
    }
    let wheel_tables = top.tables("wheel", errs);
    let too_many = |what: &str, path: &str, n: usize, max: usize, errs: &mut Problems| {
        if n > max {
            errs.push(path, format!("at most {max} {what} are supported (the dense dynamics solve grows as the cube of the degrees of freedom), found {n}"));
        }
        n > max
    };
    if too_many("bodies", &body_path, body_tables.len(), MAX_BODIES, errs) | too_many("wheels", &wheel_path, wheel_tables.len(), MAX_WHEELS, errs) {
        return None;
    }
    let mut bodies: Vec<ReadBody> = Vec::new();
    for (i, mut t) in body_tables.into_iter().enumerate() {
        bodies.push(read_body(&mut t, i, errs));
        t.finish(errs);
    }
    let wheels: Vec<(Option<&str>, Option<Wheel>)> = wheel_tables
        .into_iter()
        .map(|mut t| {
            let w = read_wheel(&mut t, errs);
            t.finish(errs);
            w
        })
        .collect();

    check_unique_names(bodies.iter().enumerate().filter_map(|(i, b)| b.name.map(|n| (format!("{body_path}[{i}].name"), n))), errs);
    check_unique_names(wheels.iter().enumerate().filter_map(|(i, w)| w.0.map(|n| (format!("{wheel_path}[{i}].name"), n))), errs);
    // A body whose name could not be read may be the parent a joint names:
    // "unknown parent" would then follow from a problem already reported.
    let all_named = bodies.iter().all(|b| b.name.is_some());
    let mut parents: Vec<Option<usize>> = vec![None; bodies.len()];
    for (i, b) in bodies.iter().enumerate() {
        let Some(RawJoint { parent: Some(parent), parent_path, .. }) = &b.joint else { continue };
        match bodies.iter().position(|x| x.name == Some(*parent)) {
            Some(p) if p == i => errs.push(parent_path.clone(), format!("body '{parent}' cannot be its own parent")),
            Some(p) => parents[i] = Some(p),
            None if all_named => errs.push(parent_path.clone(), format!("unknown parent '{parent}'")),
            None => {}
        }
    }
    check_tree(&bodies, &parents, errs);

    if errs.len() != before {
        return None;
    }
    let bodies: Vec<Body> = bodies
        .into_iter()
        .zip(parents)
        .map(|(b, parent)| {
            let mut body = b.body.expect("no problems recorded");
            body.joint = b.joint.map(|r| Joint { parent: parent.expect("parent resolved"), ..r.joint.expect("no problems recorded") });
            body
        })
        .collect();
    let wheels: Vec<Wheel> = wheels.into_iter().map(|w| w.1.expect("no problems recorded")).collect();
    check_rotors_in_bus(&bodies[0].inertia_kg_m2, &wheels, &wheel_path, errs);
    if errs.len() != before {
        return None;
    }
    Some(Spacecraft { bodies, wheels })
}

/// The wheel rotors are part of the bus, whose inertia includes them: the
/// bus's inertia less each rotor's spin inertia about its axis is the
/// inertia of the rest of the bus and must stay positive definite, as the
/// mass matrix needs.
fn check_rotors_in_bus(bus_inertia: &Matrix3<f64>, wheels: &[Wheel], wheel_path: &str, errs: &mut Problems) {
    let before = errs.len();
    let mut rest = *bus_inertia;
    for (i, w) in wheels.iter().enumerate() {
        let e = w.axis_b.into_inner();
        let about_axis = e.dot(&(bus_inertia * e));
        if w.spin_inertia_kg_m2 >= about_axis {
            errs.push(
                format!("{wheel_path}[{i}].spin_inertia_kg_m2"),
                format!("{} kg m^2 is not below the bus's inertia about the wheel's axis, {about_axis:.4} kg m^2 (the bus's inertia includes its rotors)", show(w.spin_inertia_kg_m2)),
            );
        }
        rest -= e * e.transpose() * w.spin_inertia_kg_m2;
    }
    if errs.len() == before && rest.cholesky().is_none() {
        errs.push(wheel_path, "the rotors' spin inertias together exceed the bus's inertia, which includes them: the bus's inertia less each rotor's spin inertia about its axis must stay positive definite");
    }
}

/// A body as read: its name on its own (so joints naming it resolve even
/// when another of its fields is bad), the body when every field read, and its joint.
struct ReadBody<'a> {
    name: Option<&'a str>,
    body: Option<Body>,
    joint: Option<RawJoint<'a>>,
}

fn check_unique_names<'a>(names: impl Iterator<Item = (String, &'a str)>, errs: &mut Problems) {
    let mut seen: Vec<&str> = Vec::new();
    for (path, name) in names {
        if seen.contains(&name) {
            errs.push(path, format!("duplicate name '{name}'"));
        } else {
            seen.push(name);
        }
    }
}

/// Parents must form a tree rooted at the bus and be listed before their children.
fn check_tree(bodies: &[ReadBody<'_>], parents: &[Option<usize>], errs: &mut Problems) {
    let name = |k: usize| bodies[k].name.unwrap_or("?").to_string();
    for i in 1..bodies.len() {
        let Some(p) = parents[i] else { continue };
        let Some(path) = bodies[i].joint.as_ref().map(|r| r.parent_path.clone()) else { continue };
        // Walk up the parent chain looking for a cycle through i.
        let mut chain = vec![i];
        let mut cur = p;
        let mut cycle = false;
        while let Some(next) = parents[cur] {
            chain.push(cur);
            if next == i {
                cycle = true;
                break;
            }
            if chain.contains(&next) {
                break; // a cycle that does not include i: reported from its own members
            }
            cur = next;
        }
        if cycle {
            let mut names: Vec<String> = chain.iter().map(|&k| name(k)).collect();
            names.push(name(i));
            errs.push(path, format!("joints form a cycle: {}", names.join(" -> ")));
        } else if p > i {
            errs.push(path, format!("parent '{}' must be listed before its child", name(p)));
        }
    }
}

fn read_body<'a>(t: &mut Fields<'a>, index: usize, errs: &mut Problems) -> ReadBody<'a> {
    let name = t.name("name", errs);
    let mass = positive(t, "mass_kg", MAX_MASS_KG, errs);
    let inertia = t.mat3("inertia_kg_m2", errs);
    if let Some(i) = inertia {
        check_inertia(&i, &t.key_path("inertia_kg_m2"), errs);
    }
    let joint_path = t.key_path("joint");
    let joint = match t.opt_table("joint", errs) {
        Some(mut jt) => {
            let j = read_joint(&mut jt, errs);
            jt.finish(errs);
            if index == 0 {
                errs.push(joint_path, "the first body is the floating bus and cannot have a joint");
            }
            Some(j)
        }
        None => {
            if index > 0 && t.raw("joint").is_none() {
                errs.push(joint_path, "missing field: every body after the bus needs a [body.joint]");
            }
            None
        }
    };
    let plates: Vec<Option<Plate>> = t
        .tables("plate", errs)
        .into_iter()
        .map(|mut pt| {
            let p = read_plate(&mut pt, errs);
            pt.finish(errs);
            p
        })
        .collect();
    let body = match (name, mass, inertia, plates.iter().all(Option::is_some)) {
        (Some(name), Some(mass_kg), Some(inertia_kg_m2), true) => {
            Some(Body { name: name.to_string(), mass_kg, inertia_kg_m2, joint: None, plates: plates.into_iter().flatten().collect() })
        }
        _ => None,
    };
    ReadBody { name, body, joint }
}

fn read_plate(t: &mut Fields<'_>, errs: &mut Problems) -> Option<Plate> {
    let area = positive(t, "area_m2", MAX_AREA_M2, errs);
    let normal = t.direction("normal", errs);
    let center = position(t, "center_m", errs);
    let mut fractions = [0.0; 3];
    let mut ok = true;
    for (i, key) in ["specular", "diffuse", "absorption"].into_iter().enumerate() {
        match t.f64(key, errs) {
            Some(x) if (0.0..=1.0).contains(&x) => fractions[i] = x,
            Some(x) => {
                errs.push(t.key_path(key), format!("must be in [0, 1], found {}", show(x)));
                ok = false;
            }
            None => ok = false,
        }
    }
    let sum: f64 = fractions.iter().sum();
    if ok && (sum - 1.0).abs() > 1e-6 {
        errs.push(t.path().to_string(), format!("specular + diffuse + absorption must be 1, found {sum}"));
        ok = false;
    }
    let [specular, diffuse, absorption] = fractions;
    match (area, normal, center, ok) {
        (Some(area_m2), Some(normal), Some(center_m), true) if area_m2 > 0.0 => Some(Plate { area_m2, normal, center_m, specular, diffuse, absorption }),
        _ => None,
    }
}

fn read_joint<'a>(t: &mut Fields<'a>, errs: &mut Problems) -> RawJoint<'a> {
    let parent_path = t.key_path("parent");
    let parent = t.str("parent", errs);
    if let Some(kind) = t.str("kind", errs) {
        if kind != "revolute" {
            errs.push(t.key_path("kind"), format!("unsupported joint kind '{kind}' (supported: \"revolute\")"));
        }
    }
    let axis = t.direction("axis", errs);
    let position_m = position(t, "position_m", errs);
    let child_com_m = position(t, "child_com_m", errs);
    let mut nonneg = |key: &str, errs: &mut Problems| match t.opt_f64(key, errs) {
        Some(x) if !(x >= 0.0 && x.is_finite()) => {
            errs.push(t.key_path(key), format!("must be finite and >= 0, found {}", show(x)));
            None
        }
        x => Some(x.unwrap_or(0.0)),
    };
    let stiffness = nonneg("stiffness_nm_rad", errs);
    let damping = nonneg("damping_nm_s_rad", errs);
    let rest = match t.opt_f64("rest_angle_deg", errs) {
        Some(x) if !x.is_finite() => {
            errs.push(t.key_path("rest_angle_deg"), format!("must be finite, found {}", show(x)));
            None
        }
        x => Some(x.unwrap_or(0.0).to_radians()),
    };
    let joint = match (axis, position_m, child_com_m, stiffness, damping, rest) {
        (Some(axis), Some(position_m), Some(child_com_m), Some(stiffness_nm_rad), Some(damping_nm_s_rad), Some(rest_angle_rad)) => {
            Some(Joint { parent: usize::MAX, axis, position_m, child_com_m, stiffness_nm_rad, damping_nm_s_rad, rest_angle_rad })
        }
        _ => None,
    };
    RawJoint { parent, parent_path, joint }
}

fn read_wheel<'a>(t: &mut Fields<'a>, errs: &mut Problems) -> (Option<&'a str>, Option<Wheel>) {
    let name = t.name("name", errs);
    let axis = t.direction("axis", errs);
    let j = positive(t, "spin_inertia_kg_m2", MAX_SPIN_INERTIA_KG_M2, errs);
    let wheel = match (name, axis, j) {
        (Some(name), Some(axis_b), Some(spin_inertia_kg_m2)) => Some(Wheel { name: name.to_string(), axis_b, spin_inertia_kg_m2 }),
        _ => None,
    };
    (name, wheel)
}

/// Symmetric, positive definite, principal moments obeying the triangle inequality.
fn check_inertia(m: &Matrix3<f64>, path: &str, errs: &mut Problems) {
    let scale = m.abs().max();
    if scale > MAX_INERTIA_KG_M2 {
        errs.push(path, format!("entries must be within +-{MAX_INERTIA_KG_M2:e} kg m^2 (beyond any spacecraft), found {scale:e}"));
        return;
    }
    let asym = (m - m.transpose()).abs().max();
    if asym > INERTIA_RTOL * scale.max(f64::MIN_POSITIVE) {
        errs.push(path, format!("not symmetric (largest |I - I^T| entry {asym:.3e})"));
        return;
    }
    let mut p: Vec<f64> = SymmetricEigen::new(*m).eigenvalues.iter().copied().collect();
    p.sort_by(f64::total_cmp);
    let fmt = |p: &[f64]| p.iter().map(|x| format!("{}", (x * 1e6).round() / 1e6)).collect::<Vec<_>>().join(", ");
    if p[0] <= 0.0 {
        errs.push(path, format!("not positive definite (principal moments ({}))", fmt(&p)));
    } else if p[0] + p[1] < p[2] * (1.0 - INERTIA_RTOL) {
        errs.push(path, format!("principal moments ({}) violate the triangle inequality", fmt(&p)));
    }
}
