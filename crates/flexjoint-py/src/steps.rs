//! Step-level objects for loops written in Python: the plant, observer and
//! controller of a scenario, the estimate and reference they exchange, and
//! [`PythonLaw`], a Python object as the controller of a Rust closed loop.

use std::cell::RefCell;
use std::rc::Rc;

use flexjoint_core::{ControlInput, Controller, Estimate, FlexState, Measurement, Observer};
use flexjoint_scenario::{Built, ScenarioPlant};
use flexjoint_sim::Sensors;
use nalgebra::DVector;
use numpy::PyArray1;
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::convert::{array1, vector};
use crate::errors::{core_err, input};

/// The value of `obj.<name>` as a vector of `n` values (for estimates and
/// references given as objects or dicts).
fn field(obj: &Bound<'_, PyAny>, name: &str, what: &str, n: usize) -> PyResult<DVector<f64>> {
    let v = if let Ok(d) = obj.cast::<PyDict>() {
        d.get_item(name)?
            .ok_or_else(|| input(format!("{what}: missing {name:?}")))?
    } else {
        obj.getattr(name)
            .map_err(|_| input(format!("{what}: has no attribute {name:?}")))?
    };
    vector(&v, &format!("{what}.{name}"), n)
}

/// An observer's estimate: link position `q` and velocity `q_dot`, motor
/// position `theta` and velocity `theta_dot`, and the motor-side lumped
/// disturbance `sigma` (N·m), each one value per joint.
#[pyclass(name = "Estimate", module = "flexjoint", frozen)]
#[derive(Clone)]
pub struct PyEstimate {
    pub(crate) inner: Estimate,
}

#[pymethods]
impl PyEstimate {
    /// An estimate from arrays (`sigma` zero when omitted).
    #[new]
    #[pyo3(signature = (q, q_dot, theta, theta_dot, sigma = None))]
    fn py_new(
        q: &Bound<'_, PyAny>,
        q_dot: &Bound<'_, PyAny>,
        theta: &Bound<'_, PyAny>,
        theta_dot: &Bound<'_, PyAny>,
        sigma: Option<&Bound<'_, PyAny>>,
    ) -> PyResult<Self> {
        let q = vector(q, "q", q.len()?)?;
        let n = q.len();
        Ok(Self {
            inner: Estimate {
                qd: vector(q_dot, "q_dot", n)?,
                theta: vector(theta, "theta", n)?,
                thetad: vector(theta_dot, "theta_dot", n)?,
                sigma: match sigma {
                    Some(s) => vector(s, "sigma", n)?,
                    None => DVector::zeros(n),
                },
                q,
            },
        })
    }

    /// Link positions q̂ (rad or m).
    #[getter]
    fn q<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        array1(py, self.inner.q.as_slice())
    }

    /// Link velocities.
    #[getter]
    fn q_dot<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        array1(py, self.inner.qd.as_slice())
    }

    /// Motor positions θ̂ (rad).
    #[getter]
    fn theta<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        array1(py, self.inner.theta.as_slice())
    }

    /// Motor velocities (rad/s).
    #[getter]
    fn theta_dot<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        array1(py, self.inner.thetad.as_slice())
    }

    /// Motor-side lumped disturbance σ̂ (N·m).
    #[getter]
    fn sigma<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        array1(py, self.inner.sigma.as_slice())
    }

    fn __repr__(&self) -> String {
        format!(
            "Estimate(q={:?}, q_dot={:?}, theta={:?}, theta_dot={:?}, sigma={:?})",
            self.inner.q.as_slice(),
            self.inner.qd.as_slice(),
            self.inner.theta.as_slice(),
            self.inner.thetad.as_slice(),
            self.inner.sigma.as_slice()
        )
    }
}

impl PyEstimate {
    fn from_any(obj: &Bound<'_, PyAny>, n: usize) -> PyResult<Estimate> {
        if let Ok(e) = obj.cast::<PyEstimate>() {
            let inner = &e.get().inner;
            if inner.q.len() != n {
                return Err(input(format!(
                    "estimate: expected {n} joints, got {}",
                    inner.q.len()
                )));
            }
            return Ok(inner.clone());
        }
        Ok(Estimate {
            q: field(obj, "q", "estimate", n)?,
            qd: field(obj, "q_dot", "estimate", n)?,
            theta: field(obj, "theta", "estimate", n)?,
            thetad: field(obj, "theta_dot", "estimate", n)?,
            sigma: field(obj, "sigma", "estimate", n).unwrap_or_else(|_| DVector::zeros(n)),
        })
    }
}

/// A reference sample: `q` (q_d) and its derivatives `q_dot`, `q_ddot`,
/// `q3` (jerk) and `q4` (snap).
#[pyclass(name = "Reference", module = "flexjoint", frozen)]
#[derive(Clone)]
pub struct PyReference {
    inner: flexjoint_core::ReferenceSample,
}

impl PyReference {
    pub(crate) fn from_sample(r: &flexjoint_core::ReferenceSample) -> Self {
        Self { inner: r.clone() }
    }

    fn from_any(obj: &Bound<'_, PyAny>, n: usize) -> PyResult<flexjoint_core::ReferenceSample> {
        if let Ok(r) = obj.cast::<PyReference>() {
            return Ok(r.get().inner.clone());
        }
        let zero = || DVector::zeros(n);
        Ok(flexjoint_core::ReferenceSample {
            q: field(obj, "q", "reference", n)?,
            qd: field(obj, "q_dot", "reference", n).unwrap_or_else(|_| zero()),
            qdd: field(obj, "q_ddot", "reference", n).unwrap_or_else(|_| zero()),
            q3: field(obj, "q3", "reference", n).unwrap_or_else(|_| zero()),
            q4: field(obj, "q4", "reference", n).unwrap_or_else(|_| zero()),
        })
    }
}

#[pymethods]
impl PyReference {
    /// Desired link position q_d.
    #[getter]
    fn q<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        array1(py, self.inner.q.as_slice())
    }

    /// q̇_d.
    #[getter]
    fn q_dot<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        array1(py, self.inner.qd.as_slice())
    }

    /// q̈_d.
    #[getter]
    fn q_ddot<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        array1(py, self.inner.qdd.as_slice())
    }

    /// Third derivative of q_d.
    #[getter]
    fn q3<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        array1(py, self.inner.q3.as_slice())
    }

    /// Fourth derivative of q_d.
    #[getter]
    fn q4<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        array1(py, self.inner.q4.as_slice())
    }

    fn __repr__(&self) -> String {
        format!(
            "Reference(q={:?}, q_dot={:?}, q_ddot={:?})",
            self.inner.q.as_slice(),
            self.inner.qd.as_slice(),
            self.inner.qdd.as_slice()
        )
    }
}

/// A scenario's plant (eq. 1 of the paper, or the rapier plant) with its
/// encoders: `step(tau, dt)` integrates with the torque held, `state` is
/// the true state, `measure()` the encoder readings (quantized, noisy,
/// delayed as the scenario's `[sensors]` say).
#[pyclass(name = "Plant", module = "flexjoint", unsendable)]
pub struct PyPlant {
    plant: Box<dyn ScenarioPlant>,
    sensors: Sensors,
    initial: FlexState,
    tau: DVector<f64>,
    y: Measurement,
    n: usize,
}

impl PyPlant {
    pub(crate) fn from_built(b: Built) -> PyResult<Self> {
        let Built {
            mut plant,
            sensors,
            initial,
            joint_names,
            ..
        } = b;
        plant.reset(&initial).map_err(|e| core_err(&e))?;
        let n = joint_names.len();
        Ok(Self {
            plant,
            sensors,
            initial,
            tau: DVector::zeros(n),
            y: Measurement::zeros(n),
            n,
        })
    }
}

fn state_dict<'py>(py: Python<'py>, s: &FlexState) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("q", array1(py, s.q.as_slice()))?;
    d.set_item("q_dot", array1(py, s.qd.as_slice()))?;
    d.set_item("theta", array1(py, s.theta.as_slice()))?;
    d.set_item("theta_dot", array1(py, s.thetad.as_slice()))?;
    Ok(d)
}

#[pymethods]
impl PyPlant {
    /// Number of joints.
    #[getter]
    fn dof(&self) -> usize {
        self.n
    }

    /// Simulated time, s.
    #[getter]
    fn time(&self) -> f64 {
        self.plant.time()
    }

    /// The true state: a dict of `q`, `q_dot`, `theta`, `theta_dot`.
    #[getter]
    fn state<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        state_dict(py, self.plant.state())
    }

    /// Integrates over `dt` seconds with the motor torque `tau` held
    /// (zero-order hold). Raises `DivergedError` when the state leaves the
    /// finite range, `InputError` for a wrong length.
    fn step(&mut self, py: Python<'_>, tau: &Bound<'_, PyAny>, dt: f64) -> PyResult<()> {
        if !(dt.is_finite() && dt > 0.0) {
            return Err(input(format!(
                "dt = {dt}: must be a finite positive number"
            )));
        }
        let tau = vector(tau, "tau", self.n)?;
        self.tau.copy_from(&tau);
        match self.plant.step(&self.tau, dt) {
            Ok(()) => Ok(()),
            Err(flexjoint_core::Error::Diverged {
                time,
                joint,
                quantity,
                value,
            }) => {
                let msg =
                    format!("diverged at t = {time} s: {quantity} of joint {joint} = {value}");
                Err(crate::errors::diverged(
                    py,
                    msg,
                    time,
                    &joint,
                    &quantity,
                    value,
                    py.None(),
                ))
            }
            Err(e) => Err(core_err(&e)),
        }
    }

    /// The encoder readings at the current time: `(q, theta)` arrays.
    fn measure<'py>(
        &mut self,
        py: Python<'py>,
    ) -> (Bound<'py, PyArray1<f64>>, Bound<'py, PyArray1<f64>>) {
        let t = self.plant.time();
        self.sensors.measure(t, self.plant.state(), &mut self.y);
        (
            array1(py, self.y.q.as_slice()),
            array1(py, self.y.theta.as_slice()),
        )
    }

    /// Back to the scenario's initial state (or the given one) at t = 0,
    /// encoders reset.
    #[pyo3(signature = (q = None, q_dot = None, theta = None, theta_dot = None))]
    fn reset(
        &mut self,
        q: Option<&Bound<'_, PyAny>>,
        q_dot: Option<&Bound<'_, PyAny>>,
        theta: Option<&Bound<'_, PyAny>>,
        theta_dot: Option<&Bound<'_, PyAny>>,
    ) -> PyResult<()> {
        let mut s = self.initial.clone();
        let n = self.n;
        if let Some(v) = q {
            s.q = vector(v, "q", n)?;
        }
        if let Some(v) = q_dot {
            s.qd = vector(v, "q_dot", n)?;
        }
        if let Some(v) = theta {
            s.theta = vector(v, "theta", n)?;
        }
        if let Some(v) = theta_dot {
            s.thetad = vector(v, "theta_dot", n)?;
        }
        self.plant.reset(&s).map_err(|e| core_err(&e))?;
        self.sensors.reset();
        Ok(())
    }
}

/// A scenario's observer: `reset(q, theta)` with the first encoder
/// reading, then `update(q, theta, tau, dt)` with each reading and the
/// torque held over the previous period; `estimate` is an `Estimate`.
#[pyclass(name = "Observer", module = "flexjoint", unsendable)]
pub struct PyObserver {
    observer: Box<dyn Observer>,
    y: Measurement,
    tau: DVector<f64>,
    n: usize,
    dt: f64,
}

impl PyObserver {
    pub(crate) fn new(observer: Box<dyn Observer>, n: usize, dt: f64) -> Self {
        Self {
            observer,
            y: Measurement::zeros(n),
            tau: DVector::zeros(n),
            n,
            dt,
        }
    }

    fn reading(&mut self, q: &Bound<'_, PyAny>, theta: &Bound<'_, PyAny>, t: f64) -> PyResult<()> {
        self.y.t = t;
        self.y.q.copy_from(&vector(q, "q", self.n)?);
        self.y.theta.copy_from(&vector(theta, "theta", self.n)?);
        Ok(())
    }
}

#[pymethods]
impl PyObserver {
    /// The scenario's control period, s.
    #[getter]
    fn control_period(&self) -> f64 {
        self.dt
    }

    /// Starts from the first encoder reading.
    #[pyo3(signature = (q, theta, t = 0.0))]
    fn reset(&mut self, q: &Bound<'_, PyAny>, theta: &Bound<'_, PyAny>, t: f64) -> PyResult<()> {
        self.reading(q, theta, t)?;
        self.observer.reset(&self.y);
        Ok(())
    }

    /// One update with the reading `(q, theta)` at time `t` and the torque
    /// `tau` held over the last `dt` seconds.
    #[pyo3(signature = (q, theta, tau, dt, t = 0.0))]
    fn update(
        &mut self,
        q: &Bound<'_, PyAny>,
        theta: &Bound<'_, PyAny>,
        tau: &Bound<'_, PyAny>,
        dt: f64,
        t: f64,
    ) -> PyResult<()> {
        if !(dt.is_finite() && dt > 0.0) {
            return Err(input(format!(
                "dt = {dt}: must be a finite positive number"
            )));
        }
        self.reading(q, theta, t)?;
        self.tau.copy_from(&vector(tau, "tau", self.n)?);
        self.observer.update(&self.y, &self.tau, dt);
        Ok(())
    }

    /// The current estimate.
    #[getter]
    fn estimate(&self) -> PyEstimate {
        PyEstimate {
            inner: self.observer.estimate().clone(),
        }
    }
}

/// A scenario's controller: `compute(t, estimate, reference)` returns the
/// motor torque (before the actuator limits).
#[pyclass(name = "Controller", module = "flexjoint", unsendable)]
pub struct PyController {
    controller: Box<dyn Controller>,
    tau: DVector<f64>,
    y: Measurement,
    n: usize,
    dt: f64,
}

impl PyController {
    pub(crate) fn new(controller: Box<dyn Controller>, n: usize, dt: f64) -> Self {
        Self {
            controller,
            tau: DVector::zeros(n),
            y: Measurement::zeros(n),
            n,
            dt,
        }
    }
}

#[pymethods]
impl PyController {
    /// The scenario's control period, s.
    #[getter]
    fn control_period(&self) -> f64 {
        self.dt
    }

    /// Clears the controller's internal state (integrators, adapted
    /// parameters back to their initial values).
    fn reset(&mut self) {
        self.controller.reset();
    }

    /// The torque at time `t` from `estimate` (an `Estimate`, or any object
    /// or dict with `q`, `q_dot`, `theta`, `theta_dot`, `sigma`) and
    /// `reference` (a `Reference`, or `q`, `q_dot`, `q_ddot`, `q3`, `q4`).
    /// `dt` defaults to the scenario's control period; the measurement the
    /// law sees is the estimate's positions unless `measurement=(q, theta)`.
    #[pyo3(signature = (t, estimate, reference, dt = None, measurement = None))]
    fn compute<'py>(
        &mut self,
        py: Python<'py>,
        t: f64,
        estimate: &Bound<'py, PyAny>,
        reference: &Bound<'py, PyAny>,
        dt: Option<f64>,
        measurement: Option<(Bound<'py, PyAny>, Bound<'py, PyAny>)>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let n = self.n;
        let est = PyEstimate::from_any(estimate, n)?;
        let r = PyReference::from_any(reference, n)?;
        self.y.t = t;
        match &measurement {
            Some((q, th)) => {
                self.y.q.copy_from(&vector(q, "measurement[0]", n)?);
                self.y.theta.copy_from(&vector(th, "measurement[1]", n)?);
            }
            None => {
                self.y.q.copy_from(&est.q);
                self.y.theta.copy_from(&est.theta);
            }
        }
        let dt = dt.unwrap_or(self.dt);
        let input_ = ControlInput::new(t, dt, &r, &est, &self.y);
        self.controller
            .compute(&input_, &mut self.tau)
            .map_err(|e| core_err(&e))?;
        Ok(array1(py, self.tau.as_slice()))
    }
}

/// A Python object as the controller of a Rust closed loop: at every
/// sample it calls `obj.compute(t, estimate, reference)` with an
/// `Estimate` and a `Reference` and reads back one torque per joint;
/// `obj.reset()` (when present) at the start of a run. An exception stops
/// the run (as a controller error, time named) and is re-raised by
/// `Scenario.run`.
pub(crate) struct PythonLaw {
    obj: Py<PyAny>,
    n: usize,
    raised: Rc<RefCell<Option<PyErr>>>,
}

impl PythonLaw {
    pub(crate) fn new(obj: Py<PyAny>, n: usize, raised: Rc<RefCell<Option<PyErr>>>) -> Self {
        Self { obj, n, raised }
    }
}

impl Controller for PythonLaw {
    fn dof(&self) -> usize {
        self.n
    }

    fn reset(&mut self) {
        Python::attach(|py| {
            let o = self.obj.bind(py);
            if o.hasattr("reset").unwrap_or(false) {
                if let Err(e) = o.call_method0("reset") {
                    self.raised.borrow_mut().get_or_insert(e);
                }
            }
        });
    }

    fn compute(
        &mut self,
        input: &ControlInput<'_>,
        tau: &mut DVector<f64>,
    ) -> Result<(), flexjoint_core::Error> {
        if self.raised.borrow().is_some() {
            return Err(flexjoint_core::Error::Invalid(
                "the Python controller raised an exception".to_owned(),
            ));
        }
        Python::attach(|py| {
            let est = PyEstimate {
                inner: input.estimate.clone(),
            };
            let r = PyReference::from_sample(input.reference);
            let out = self
                .obj
                .bind(py)
                .call_method1("compute", (input.t, est, r))
                .and_then(|v| vector(&v, "compute(...) result", self.n));
            match out {
                Ok(v) => {
                    tau.copy_from(&v);
                    Ok(())
                }
                Err(e) => {
                    let text = e.to_string();
                    self.raised.borrow_mut().get_or_insert(e);
                    Err(flexjoint_core::Error::Invalid(format!(
                        "the Python controller raised: {text}"
                    )))
                }
            }
        })
    }
}
