//! `heliotrope.Spacecraft` and `heliotrope.model`.

use std::sync::Arc;

use heliotrope_model::{config, lumped_inertia, Poses, Spacecraft};
use numpy::{PyArray1, PyArray2, ToPyArray};
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::convert::{floats, to_toml};
use crate::errors::{config_error, guard};

/// The reference spacecraft description, embedded at build time.
pub const REFERENCE_TOML: &str = include_str!("../../../examples/spacecraft/reference.toml");

/// A validated spacecraft description (immutable).
#[pyclass(name = "Spacecraft", module = "heliotrope", frozen)]
pub struct PySpacecraft {
    pub inner: Arc<Spacecraft>,
}

#[pymethods]
impl PySpacecraft {
    /// Loads and validates a spacecraft TOML file; raises `ConfigError` listing every problem.
    #[staticmethod]
    fn from_toml(py: Python<'_>, path: std::path::PathBuf) -> PyResult<Self> {
        guard(|| {
            let text = std::fs::read_to_string(&path).map_err(|e| {
                config_error(py, &config::ConfigError { problems: vec![config::Problem { path: path.display().to_string(), message: format!("cannot read: {e}") }] })
            })?;
            // Problems of the document as a whole (invalid TOML) are named by the file.
            let sc = Spacecraft::from_toml_str(&text).map_err(|mut e| {
                for p in e.problems.iter_mut().filter(|p| p.path.is_empty()) {
                    p.path = path.display().to_string();
                }
                config_error(py, &e)
            })?;
            Ok(PySpacecraft { inner: Arc::new(sc) })
        })
    }

    /// Validates a spacecraft given as a dict with the TOML file's structure.
    #[staticmethod]
    fn from_dict(py: Python<'_>, d: &Bound<'_, PyAny>) -> PyResult<Self> {
        guard(|| {
            let mut problems = Vec::new();
            let value = to_toml(d, "", &mut problems);
            let err = |problems: Vec<(String, String)>| {
                config_error(py, &config::ConfigError { problems: problems.into_iter().map(|(path, message)| config::Problem { path, message }).collect() })
            };
            if !problems.is_empty() {
                return Err(err(problems));
            }
            let value = value.ok_or_else(|| err(vec![(String::new(), "expected a dict".into())]))?;
            let sc = Spacecraft::from_value(&value).map_err(|e| config_error(py, &e))?;
            Ok(PySpacecraft { inner: Arc::new(sc) })
        })
    }

    /// The reference craft of `examples/spacecraft/reference.toml`, embedded in the extension.
    #[staticmethod]
    fn reference(py: Python<'_>) -> PyResult<Self> {
        guard(|| {
            let sc = Spacecraft::from_toml_str(REFERENCE_TOML).map_err(|e| config_error(py, &e))?;
            Ok(PySpacecraft { inner: Arc::new(sc) })
        })
    }

    /// Body names, bus first.
    #[getter]
    fn body_names(&self) -> Vec<String> {
        self.inner.bodies.iter().map(|b| b.name.clone()).collect()
    }

    #[getter]
    fn wheel_names(&self) -> Vec<String> {
        self.inner.wheels.iter().map(|w| w.name.clone()).collect()
    }

    #[getter]
    fn n_joints(&self) -> usize {
        self.inner.n_joints()
    }

    #[getter]
    fn n_wheels(&self) -> usize {
        self.inner.n_wheels()
    }

    /// Length of nu = [omega_b, v_i, theta_dot, wheel_speed].
    #[getter]
    fn n_dof(&self) -> usize {
        self.inner.n_dof()
    }

    #[getter]
    fn total_mass_kg(&self) -> f64 {
        self.inner.total_mass_kg()
    }

    /// Unit wheel spin axes in the bus frame, shape (n_wheels, 3).
    #[getter]
    fn wheel_axes_b<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        let rows: Vec<Vec<f64>> = self.inner.wheels.iter().map(|w| w.axis_b.iter().copied().collect()).collect();
        PyArray2::from_vec2(py, &rows).expect("rows of equal length")
    }

    /// The normalised description as a dict (same structure as the TOML file).
    fn to_dict<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let d = PyDict::new(py);
        let bodies = pyo3::types::PyList::empty(py);
        for b in &self.inner.bodies {
            let bd = PyDict::new(py);
            bd.set_item("name", &b.name)?;
            bd.set_item("mass_kg", b.mass_kg)?;
            let rows: Vec<Vec<f64>> = (0..3).map(|i| (0..3).map(|j| b.inertia_kg_m2[(i, j)]).collect()).collect();
            bd.set_item("inertia_kg_m2", rows)?;
            if let Some(j) = &b.joint {
                let jd = PyDict::new(py);
                jd.set_item("parent", &self.inner.bodies[j.parent].name)?;
                jd.set_item("kind", "revolute")?;
                jd.set_item("axis", j.axis.iter().copied().collect::<Vec<f64>>())?;
                jd.set_item("position_m", j.position_m.iter().copied().collect::<Vec<f64>>())?;
                jd.set_item("child_com_m", j.child_com_m.iter().copied().collect::<Vec<f64>>())?;
                // A flexible hinge's spring and damper (absent keys are the free joint's zeros).
                if j.is_flexible() || j.rest_angle_rad != 0.0 {
                    jd.set_item("stiffness_nm_rad", j.stiffness_nm_rad)?;
                    jd.set_item("damping_nm_s_rad", j.damping_nm_s_rad)?;
                    jd.set_item("rest_angle_deg", j.rest_angle_rad.to_degrees())?;
                }
                bd.set_item("joint", jd)?;
            }
            if !b.plates.is_empty() {
                let plates = pyo3::types::PyList::empty(py);
                for p in &b.plates {
                    let pd = PyDict::new(py);
                    pd.set_item("area_m2", p.area_m2)?;
                    pd.set_item("normal", p.normal.iter().copied().collect::<Vec<f64>>())?;
                    pd.set_item("center_m", p.center_m.iter().copied().collect::<Vec<f64>>())?;
                    pd.set_item("specular", p.specular)?;
                    pd.set_item("diffuse", p.diffuse)?;
                    pd.set_item("absorption", p.absorption)?;
                    plates.append(pd)?;
                }
                bd.set_item("plate", plates)?;
            }
            bodies.append(bd)?;
        }
        d.set_item("body", bodies)?;
        let wheels = pyo3::types::PyList::empty(py);
        for w in &self.inner.wheels {
            let wd = PyDict::new(py);
            wd.set_item("name", &w.name)?;
            wd.set_item("axis", w.axis_b.iter().copied().collect::<Vec<f64>>())?;
            wd.set_item("spin_inertia_kg_m2", w.spin_inertia_kg_m2)?;
            wheels.append(wd)?;
        }
        d.set_item("wheel", wheels)?;
        Ok(d)
    }

    fn __repr__(&self) -> String {
        format!(
            "Spacecraft(bodies={:?}, wheels={:?}, mass_kg={})",
            self.body_names(),
            self.wheel_names(),
            self.inner.total_mass_kg()
        )
    }
}

/// Eq. 26: `(I_sys about c_sys in B [kg m^2], c_sys from the bus CoM in B [m], total mass [kg])`.
#[pyfunction]
fn lumped_inertia_py<'py>(py: Python<'py>, sc: &PySpacecraft, theta: &Bound<'py, PyAny>) -> PyResult<(Bound<'py, PyArray2<f64>>, Bound<'py, PyArray1<f64>>, f64)> {
    guard(|| {
        let theta = floats(theta, "theta", Some(sc.inner.n_joints()))?;
        let li = lumped_inertia(&sc.inner, &Poses::at(&sc.inner, &theta));
        let rows: Vec<Vec<f64>> = (0..3).map(|i| (0..3).map(|j| li.inertia_b_kg_m2[(i, j)]).collect()).collect();
        Ok((PyArray2::from_vec2(py, &rows).expect("3x3"), li.com_b_m.as_slice().to_pyarray(py), li.mass_kg))
    })
}

pub fn register_model(m: &Bound<'_, PyModule>) -> PyResult<()> {
    let f = wrap_pyfunction!(lumped_inertia_py, m)?;
    m.add("lumped_inertia", f)?;
    Ok(())
}
