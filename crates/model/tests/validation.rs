//! Every invalid spacecraft yields a ConfigError listing each problem with its path.

use heliotrope_model::Spacecraft;

const BUS: &str = r#"
[[body]]
name = "bus"
mass_kg = 60.0
inertia_kg_m2 = [[6.0, 0.1, -0.05], [0.1, 7.0, 0.08], [-0.05, 0.08, 5.0]]
"#;

fn array(name: &str, parent: &str, extra: &str) -> String {
    format!(
        r#"
[[body]]
name = "{name}"
mass_kg = 4.0
inertia_kg_m2 = [[0.35, 0.0, 0.0], [0.0, 0.09, 0.0], [0.0, 0.0, 0.43]]
[body.joint]
parent = "{parent}"
kind = "revolute"
axis = [1.0, 0.0, 0.0]
position_m = [0.0, 0.30, 0.10]
child_com_m = [0.0, 0.55, 0.0]
{extra}
"#
    )
}

fn problems(doc: &str) -> Vec<String> {
    match Spacecraft::from_toml_str(doc) {
        Ok(_) => panic!("expected an error for:\n{doc}"),
        Err(e) => e.problems.iter().map(|p| p.to_string()).collect(),
    }
}

fn assert_has(doc: &str, needle: &str) {
    let p = problems(doc);
    assert!(p.iter().any(|s| s.contains(needle)), "no problem containing {needle:?} in {p:#?}");
}

#[test]
fn reference_and_issue_snippet_load() {
    let dir = concat!(env!("CARGO_MANIFEST_DIR"), "/../../examples/spacecraft/");
    let sc = Spacecraft::from_toml_str(&std::fs::read_to_string(format!("{dir}reference.toml")).unwrap()).unwrap();
    assert_eq!(sc.bodies.len(), 3);
    assert_eq!(sc.wheels.len(), 4);
    assert!((sc.wheels[0].axis_b.norm() - 1.0).abs() < 1e-15);
    let deep = Spacecraft::from_toml_str(&std::fs::read_to_string(format!("{dir}deep_tree.toml")).unwrap()).unwrap();
    assert_eq!(deep.n_joints(), 6);
    assert_eq!(deep.joint(6).parent, 2);
}

#[test]
fn mass_and_inertia_problems() {
    assert_has(&BUS.replace("mass_kg = 60.0", "mass_kg = -1.0"), "body[0].mass_kg: must be positive, found -1");
    assert_has(&BUS.replace("mass_kg = 60.0", "mass_kg = 0"), "body[0].mass_kg: must be positive");
    assert_has(&BUS.replace("[0.1, 7.0, 0.08]", "[0.2, 7.0, 0.08]"), "body[0].inertia_kg_m2: not symmetric");
    assert_has(&BUS.replace("[[6.0, 0.1, -0.05], [0.1, 7.0, 0.08], [-0.05, 0.08, 5.0]]", "[[1.0, 0, 0], [0, -2.0, 0], [0, 0, 1.0]]"), "not positive definite");
    assert_has(
        &BUS.replace("[[6.0, 0.1, -0.05], [0.1, 7.0, 0.08], [-0.05, 0.08, 5.0]]", "[[0.1, 0, 0], [0, 0.2, 0], [0, 0, 0.5]]"),
        "body[0].inertia_kg_m2: principal moments (0.1, 0.2, 0.5) violate the triangle inequality",
    );
    assert_has(&BUS.replace("[0.1, 7.0, 0.08]", "[0.1, 7.0]"), "body[0].inertia_kg_m2[1]: expected 3 numbers");
}

#[test]
fn joint_problems() {
    let zero_axis = format!("{BUS}{}", array("a", "bus", "").replace("axis = [1.0, 0.0, 0.0]", "axis = [0.0, 0.0, 0.0]"));
    assert_has(&zero_axis, "body[1].joint.axis: must be a non-zero vector");
    let nan_axis = format!("{BUS}{}", array("a", "bus", "").replace("axis = [1.0, 0.0, 0.0]", "axis = [nan, 0.0, 0.0]"));
    assert_has(&nan_axis, "body[1].joint.axis[0]: must be finite");
    assert_has(&format!("{BUS}{}", array("a", "nobody", "")), "body[1].joint.parent: unknown parent 'nobody'");
    let cycle = format!("{BUS}{}{}", array("a", "b", ""), array("b", "a", ""));
    assert_has(&cycle, "joints form a cycle");
    let order = format!("{BUS}{}{}", array("a", "b", ""), array("b", "bus", ""));
    assert_has(&order, "body[1].joint.parent: parent 'b' must be listed before its child");
    assert_has(&format!("{BUS}{}", array("a", "bus", "").replace("revolute", "prismatic")), "unsupported joint kind 'prismatic'");
    let no_joint = format!("{BUS}{}", array("a", "bus", "")).replace("[body.joint]\nparent = \"bus\"\nkind = \"revolute\"\naxis = [1.0, 0.0, 0.0]\nposition_m = [0.0, 0.30, 0.10]\nchild_com_m = [0.0, 0.55, 0.0]\n", "");
    assert_has(&no_joint, "body[1].joint: missing field");
}

#[test]
fn names_keys_types_and_missing_fields() {
    assert_has(&format!("{BUS}{}", array("bus", "bus", "")), "body[1].name: duplicate name 'bus'");
    assert_has(&format!("{BUS}colour = \"red\"\n"), "body[0].colour: unknown field");
    assert_has(&format!("{BUS}{}", array("a", "bus", "").replace("child_com_m", "child_com")), "body[1].joint.child_com: unknown field");
    assert_has(&BUS.replace("mass_kg = 60.0", "mass_kg = \"heavy\""), "body[0].mass_kg: expected a number, found a string");
    assert_has(&BUS.replace("mass_kg = 60.0\n", ""), "body[0].mass_kg: missing field");
    assert_has("", "body: missing field");
    assert_has(&format!("{BUS}[[wheel]]\nname = \"rw1\"\naxis = [0, 0, 0]\nspin_inertia_kg_m2 = -1.0\n"), "wheel[0].axis: must be a non-zero vector");
    assert_has(&format!("{BUS}[[wheel]]\nname = \"rw1\"\naxis = [0, 0, 1]\nspin_inertia_kg_m2 = -1.0\n"), "wheel[0].spin_inertia_kg_m2: must be positive");
    assert_has("this is = not toml [", "invalid TOML");
}

#[test]
fn every_problem_is_listed_at_once() {
    let doc = format!(
        "{}{}",
        BUS.replace("mass_kg = 60.0", "mass_kg = -1.0").replace("[0.1, 7.0, 0.08]", "[0.2, 7.0, 0.08]"),
        array("a", "ghost", "extra_key = 1").replace("axis = [1.0, 0.0, 0.0]", "axis = [0, 0, 0]")
    );
    let p = problems(&doc);
    for needle in ["body[0].mass_kg", "body[0].inertia_kg_m2", "body[1].joint.parent", "body[1].joint.axis", "body[1].joint.extra_key"] {
        assert!(p.iter().any(|s| s.starts_with(needle)), "{needle} missing from {p:#?}");
    }
}

mod properties {
    use super::*;
    use proptest::prelude::*;

    fn doc(mass: f64, diag: [f64; 3], off: f64, axis: [f64; 3]) -> String {
        format!(
            "[[body]]\nname = \"bus\"\nmass_kg = {mass:?}\ninertia_kg_m2 = [[{:?}, {off:?}, 0.0], [{off:?}, {:?}, 0.0], [0.0, 0.0, {:?}]]\n{}",
            diag[0],
            diag[1],
            diag[2],
            array("a", "bus", "").replace("axis = [1.0, 0.0, 0.0]", &format!("axis = [{:?}, {:?}, {:?}]", axis[0], axis[1], axis[2]))
        )
    }

    proptest! {
        /// Arbitrary numbers never panic the loader; what loads satisfies every invariant.
        #[test]
        fn loader_is_total(mass in -10.0f64..10.0, d in prop::array::uniform3(-1.0f64..10.0), off in -3.0f64..3.0, axis in prop::array::uniform3(-1.0f64..1.0)) {
            match Spacecraft::from_toml_str(&doc(mass, d, off, axis)) {
                Ok(sc) => {
                    prop_assert!(sc.bodies[0].mass_kg > 0.0);
                    let eig = nalgebra::SymmetricEigen::new(sc.bodies[0].inertia_kg_m2).eigenvalues;
                    prop_assert!(eig.min() > 0.0);
                    prop_assert!((sc.joint(1).axis.norm() - 1.0).abs() < 1e-12);
                }
                Err(e) => prop_assert!(!e.problems.is_empty()),
            }
        }
    }
}

#[test]
fn plates_are_read_and_validated() {
    let plate = "[[body.plate]]\narea_m2 = 0.5\nnormal = [0.0, 0.0, 2.0]\ncenter_m = [0.0, 0.1, 0.0]\nspecular = 0.1\ndiffuse = 0.2\nabsorption = 0.7\n";
    let sc = Spacecraft::from_toml_str(&format!("{BUS}{plate}")).unwrap();
    assert_eq!(sc.bodies[0].plates.len(), 1);
    assert!((sc.bodies[0].plates[0].normal.z - 1.0).abs() < 1e-15);
    assert_has(&format!("{BUS}{}", plate.replace("area_m2 = 0.5", "area_m2 = -0.5")), "body[0].plate[0].area_m2: must be positive");
    assert_has(&format!("{BUS}{}", plate.replace("absorption = 0.7", "absorption = 0.5")), "body[0].plate[0]: specular + diffuse + absorption must be 1");
    assert_has(&format!("{BUS}{}", plate.replace("[0.0, 0.0, 2.0]", "[0.0, 0.0, 0.0]")), "body[0].plate[0].normal: must be a non-zero vector");
    assert_has(&format!("{BUS}{}", plate.replace("specular = 0.1", "specular = 1.5")), "body[0].plate[0].specular: must be in [0, 1]");
    assert_has(&format!("{BUS}{}", plate.replace("specular", "mirror")), "body[0].plate[0].mirror: unknown field");
}

#[test]
fn sizes_beyond_any_spacecraft_are_refused_with_the_bound() {
    assert_has(&BUS.replace("mass_kg = 60.0", "mass_kg = 1e300"), "body[0].mass_kg: must be at most 1e6");
    assert_has(&BUS.replace("[[6.0, 0.1, -0.05]", "[[6.0e12, 0.1, -0.05]"), "body[0].inertia_kg_m2: entries must be within");
    assert_has(&format!("{BUS}{}", array("a", "bus", "").replace("child_com_m = [0.0, 0.55, 0.0]", "child_com_m = [-1e308, 0.55, 0.0]")), "body[1].joint.child_com_m: components must be within +-1000 m");
    let bodies: String = (0..100).map(|i| array(&format!("a{i}"), "bus", "")).collect();
    assert_has(&format!("{BUS}{bodies}"), "body: at most 64 bodies are supported");
}

#[test]
fn a_huge_direction_is_still_a_direction_and_names_must_not_be_empty() {
    let plate = "[[body.plate]]\narea_m2 = 0.5\nnormal = [1e308, -1e308, 0.0]\ncenter_m = [0.0, 0.0, 0.0]\nspecular = 0.1\ndiffuse = 0.2\nabsorption = 0.7\n";
    let sc = Spacecraft::from_toml_str(&format!("{BUS}{plate}")).unwrap();
    let n = sc.bodies[0].plates[0].normal;
    assert!((n.x - std::f64::consts::FRAC_1_SQRT_2).abs() < 1e-15 && (n.y + std::f64::consts::FRAC_1_SQRT_2).abs() < 1e-15);
    assert_has(&BUS.replace("name = \"bus\"", "name = \"  \""), "body[0].name: must not be empty");
}

#[test]
fn an_unreadable_parent_name_gives_no_unknown_parent_follow_on() {
    let doc = format!("{}{}", BUS.replace("mass_kg = 60.0", "mass_kg = \"x\""), array("a", "bus", ""));
    assert_eq!(problems(&doc), vec!["body[0].mass_kg: expected a number, found a string".to_string()]);
    let doc = format!("{}{}", BUS.replace("name = \"bus\"", "name = 5"), array("a", "bus", ""));
    assert_eq!(problems(&doc), vec!["body[0].name: expected a string, found an integer".to_string()]);
}
