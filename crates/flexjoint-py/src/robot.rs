//! `flexjoint.Robot`: a robot file (URDF plus the flexible-joint data) and
//! the rigid-body algorithms of flexjoint-model on it.

use std::path::PathBuf;

use flexjoint_model::{BaseParameters, Data, Robot};
use numpy::{PyArray1, PyArray2};
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::convert::{array1, array2, vector};
use crate::errors::model_err;

/// A robot: its rigid-body model (from the URDF) and the transmission of
/// every joint (stiffness K, ratio N, motor inertia J, damping B,
/// friction). Link side q, motor side θ; SI units.
#[pyclass(name = "Robot", module = "flexjoint")]
pub struct PyRobot {
    pub(crate) robot: Robot,
    data: Data,
    base: Option<BaseParameters>,
}

impl PyRobot {
    pub(crate) fn new(robot: Robot) -> Self {
        let data = Data::new(&robot.model);
        Self {
            robot,
            data,
            base: None,
        }
    }

    fn n(&self) -> usize {
        self.robot.model.dof()
    }

    fn base(&mut self) -> PyResult<&BaseParameters> {
        if self.base.is_none() {
            self.base =
                Some(BaseParameters::compute(&self.robot.model).map_err(|e| model_err(&e))?);
        }
        Ok(self.base.as_ref().expect("computed above"))
    }
}

#[pymethods]
impl PyRobot {
    /// Reads a robot TOML file (`urdf = "…"` and `[[joints]]`,
    /// docs/robots.md). Raises `InputError` naming the file, element and
    /// value for a bad file.
    #[staticmethod]
    fn from_file(path: PathBuf) -> PyResult<Self> {
        let robot = Robot::from_file(&path).map_err(|e| model_err(&e))?;
        Ok(Self::new(robot))
    }

    /// The robot's name.
    #[getter]
    fn name(&self) -> String {
        self.robot.name.clone()
    }

    /// Number of joints.
    #[getter]
    fn dof(&self) -> usize {
        self.n()
    }

    /// Joint names, in generalized-coordinate order.
    #[getter]
    fn joint_names(&self) -> Vec<String> {
        self.robot.model.joint_names().map(str::to_owned).collect()
    }

    /// Per joint: stiffness K (inf for a rigid joint), gear ratio N, motor
    /// inertia J, motor damping B (a dict of arrays).
    #[getter]
    fn transmission<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let d = PyDict::new(py);
        let j = &self.robot.joints;
        let col = |f: &dyn Fn(&flexjoint_core::JointParams) -> f64| -> Vec<f64> {
            j.iter().map(f).collect()
        };
        d.set_item(
            "stiffness",
            array1(py, &col(&|p| p.stiffness().unwrap_or(f64::INFINITY))),
        )?;
        d.set_item("gear_ratio", array1(py, &col(&|p| p.gear_ratio)))?;
        d.set_item("motor_inertia", array1(py, &col(&|p| p.motor_inertia)))?;
        d.set_item("motor_damping", array1(py, &col(&|p| p.motor_damping)))?;
        Ok(d)
    }

    /// Joint-space mass matrix `M(q)` (composite-rigid-body algorithm,
    /// Featherstone 2008 §6.2), `dof × dof`, symmetric positive definite.
    fn mass_matrix<'py>(
        &mut self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let q = vector(q, "q", self.n())?;
        let m = flexjoint_model::crba(&self.robot.model, &mut self.data, &q)
            .map_err(|e| model_err(&e))?;
        array2(py, m)
    }

    /// Coriolis matrix `C(q, q̇)` with `Ṁ − 2C` skew-symmetric (Christoffel
    /// form), so that `C q̇` is the velocity term of the dynamics.
    fn coriolis_matrix<'py>(
        &mut self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
        v: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let n = self.n();
        let (q, v) = (vector(q, "q", n)?, vector(v, "v", n)?);
        let c = flexjoint_model::coriolis_matrix(&self.robot.model, &mut self.data, &q, &v)
            .map_err(|e| model_err(&e))?;
        array2(py, c)
    }

    /// Gravity torque `G(q)` (N·m or N per joint).
    fn gravity<'py>(
        &mut self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let q = vector(q, "q", self.n())?;
        let g = flexjoint_model::gravity(&self.robot.model, &mut self.data, &q)
            .map_err(|e| model_err(&e))?;
        Ok(array1(py, g.as_slice()))
    }

    /// Inverse dynamics `τ = M(q) a + C(q, v) v + G(q)` by the recursive
    /// Newton–Euler algorithm (Featherstone 2008 §5.3), link side, without
    /// the joint friction.
    fn rnea<'py>(
        &mut self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
        v: &Bound<'py, PyAny>,
        a: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let n = self.n();
        let (q, v, a) = (vector(q, "q", n)?, vector(v, "v", n)?, vector(a, "a", n)?);
        let t = flexjoint_model::rnea(&self.robot.model, &mut self.data, &q, &v, &a)
            .map_err(|e| model_err(&e))?;
        Ok(array1(py, t.as_slice()))
    }

    /// Slotine–Li regressor `Y(q, q̇, q̇_r, q̈_r)` (`dof × 10·dof`) with
    /// `Y π = M(q) q̈_r + C(q, q̇) q̇_r + G(q)` for the standard inertial
    /// parameters `π` (`Robot.parameters()`). Without `v_r`, `v_r = v`
    /// (then `Y π` is the inverse dynamics at `a`).
    #[pyo3(signature = (q, v, a, v_r = None))]
    fn regressor<'py>(
        &mut self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
        v: &Bound<'py, PyAny>,
        a: &Bound<'py, PyAny>,
        v_r: Option<&Bound<'py, PyAny>>,
    ) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let n = self.n();
        let (q, v, a) = (vector(q, "q", n)?, vector(v, "v", n)?, vector(a, "a", n)?);
        let vr = match v_r {
            Some(x) => vector(x, "v_r", n)?,
            None => v.clone(),
        };
        let y = flexjoint_model::regressor(&self.robot.model, &mut self.data, &q, &v, &vr, &a)
            .map_err(|e| model_err(&e))?;
        array2(py, y)
    }

    /// The standard inertial parameters `π`, ten per body:
    /// `m, m c_x, m c_y, m c_z, I_xx, I_xy, I_yy, I_xz, I_yz, I_zz` (inertia
    /// about the joint frame's origin), in the order of
    /// `Robot.parameter_names()`.
    fn parameters<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        array1(py, self.robot.model.inertial_parameters().as_slice())
    }

    /// Names of the standard inertial parameters (`link.m`, `link.mx`, …).
    fn parameter_names(&self) -> Vec<String> {
        flexjoint_model::parameter_names(&self.robot.model)
    }

    /// The base parameters: the identifiable combinations `β = P π` of the
    /// standard parameters (numerical QR of a stacked regressor, Gautier
    /// 1991). A dict with `names`, `values` (β of this robot), `projection`
    /// (P, `len × 10·dof`) and `columns` (the standard columns kept).
    fn base_parameters<'py>(&mut self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let pi = self.robot.model.inertial_parameters();
        let base = self.base()?.clone();
        let beta = base.from_standard(&pi).map_err(|e| model_err(&e))?;
        let d = PyDict::new(py);
        d.set_item("names", base.names().to_vec())?;
        d.set_item("values", array1(py, beta.as_slice()))?;
        d.set_item("projection", array2(py, base.projection())?)?;
        d.set_item("columns", base.columns().to_vec())?;
        Ok(d)
    }

    fn __repr__(&self) -> String {
        format!(
            "Robot(name={:?}, dof={}, joints={:?}, source={:?})",
            self.robot.name,
            self.n(),
            self.joint_names(),
            self.robot.source.display().to_string()
        )
    }
}
