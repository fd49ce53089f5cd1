//! The package's exceptions and the mapping of the Rust errors onto them.

use pyo3::create_exception;
use pyo3::exceptions::{PyException, PyOSError};
use pyo3::prelude::*;

use flexjoint_scenario::ScenarioError;

create_exception!(
    flexjoint,
    FlexjointError,
    PyException,
    "Base class of the errors flexjoint raises."
);
create_exception!(
    flexjoint,
    InputError,
    FlexjointError,
    "Bad input: a robot, scenario or sweep file, an override, or an argument. The message is \
     the one line the CLI prints (file, key, value)."
);
create_exception!(
    flexjoint,
    DivergedError,
    FlexjointError,
    "A run left the finite or configured range. Attributes: `time` (s), `joint`, `quantity`, \
     `value`, `message`, and `result`, the run up to the failure (a RunResult)."
);

/// A scenario error as the exception the CLI's exit code corresponds to:
/// bad input (exit 2) → `InputError`; a file that could not be written →
/// `OSError`; anything else → `FlexjointError`.
pub fn scenario_err(e: &ScenarioError) -> PyErr {
    if e.is_input() {
        InputError::new_err(e.to_string())
    } else if matches!(
        e,
        ScenarioError::Output { .. } | ScenarioError::CreateDir { .. }
    ) {
        PyOSError::new_err(e.to_string())
    } else {
        FlexjointError::new_err(e.to_string())
    }
}

/// A model error (robot file, dimensions) as `InputError`.
pub fn model_err(e: &flexjoint_model::ModelError) -> PyErr {
    InputError::new_err(e.to_string())
}

/// A core error (dimensions, parameters) as `InputError`.
pub fn core_err(e: &flexjoint_core::Error) -> PyErr {
    InputError::new_err(e.to_string())
}

/// A `DivergedError` with its attributes set.
pub fn diverged(
    py: Python<'_>,
    message: String,
    time: f64,
    joint: &str,
    quantity: &str,
    value: f64,
    result: Py<PyAny>,
) -> PyErr {
    let err = DivergedError::new_err(message.clone());
    let v = err.value(py);
    // setting attributes on a fresh exception instance cannot fail short of
    // memory exhaustion; the message carries the same facts regardless
    let _ = v.setattr("time", time);
    let _ = v.setattr("joint", joint);
    let _ = v.setattr("quantity", quantity);
    let _ = v.setattr("value", value);
    let _ = v.setattr("message", message);
    let _ = v.setattr("result", result);
    err
}

/// An argument error as `InputError`.
pub fn input(message: impl Into<String>) -> PyErr {
    InputError::new_err(message.into())
}
