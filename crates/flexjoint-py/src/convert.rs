//! Conversions between Python values and the crates' types: vectors in
//! (numpy arrays or sequences), arrays out, override dictionaries as
//! `key=value` TOML assignments, and JSON values as Python objects.

use nalgebra::{DMatrix, DVector};
use numpy::{PyArray1, PyArray2, PyArrayMethods, PyReadonlyArray1};
use pyo3::prelude::*;
use pyo3::types::{PyBool, PyDict, PyFloat, PyInt, PyList, PyString, PyTuple};

use crate::errors::input;

/// A vector argument of `n` finite values: a 1-D float array or any
/// sequence of numbers. `name` names the argument in the message.
pub fn vector(obj: &Bound<'_, PyAny>, name: &str, n: usize) -> PyResult<DVector<f64>> {
    let values: Vec<f64> = if let Ok(a) = obj.extract::<PyReadonlyArray1<'_, f64>>() {
        a.as_array().iter().copied().collect()
    } else {
        obj.extract::<Vec<f64>>().map_err(|_| {
            input(format!(
                "{name}: expected a sequence of {n} numbers, got {}",
                type_name(obj)
            ))
        })?
    };
    if values.len() != n {
        return Err(input(format!(
            "{name}: expected {n} values, got {}",
            values.len()
        )));
    }
    if let Some((j, v)) = values.iter().enumerate().find(|(_, v)| !v.is_finite()) {
        return Err(input(format!("{name}[{j}] = {v}: must be finite")));
    }
    Ok(DVector::from_vec(values))
}

fn type_name(obj: &Bound<'_, PyAny>) -> String {
    obj.get_type()
        .name()
        .map_or_else(|_| "an object".to_owned(), |n| n.to_string())
}

/// A 1-D float array holding `v`.
pub fn array1<'py>(py: Python<'py>, v: &[f64]) -> Bound<'py, PyArray1<f64>> {
    PyArray1::from_slice(py, v)
}

/// A 2-D float array (row-major, as numpy expects) holding `m`.
pub fn array2<'py>(py: Python<'py>, m: &DMatrix<f64>) -> PyResult<Bound<'py, PyArray2<f64>>> {
    let (r, c) = m.shape();
    let mut data = Vec::with_capacity(r * c);
    for i in 0..r {
        data.extend(m.row(i).iter());
    }
    PyArray1::from_vec(py, data).reshape([r, c])
}

/// A 2-D array `samples × joints` from per-joint columns.
pub fn columns<'py>(py: Python<'py>, cols: &[Vec<f64>]) -> PyResult<Bound<'py, PyArray2<f64>>> {
    let n = cols.len();
    let len = cols.first().map_or(0, Vec::len);
    let mut data = Vec::with_capacity(n * len);
    for k in 0..len {
        data.extend(cols.iter().map(|c| c.get(k).copied().unwrap_or(f64::NAN)));
    }
    PyArray1::from_vec(py, data).reshape([len, n])
}

/// A Python value as TOML: bool, int, float, str, sequences (lists,
/// tuples, numpy arrays) and dicts (inline tables, which replace a whole
/// table such as `observer`).
pub fn toml_value(obj: &Bound<'_, PyAny>, key: &str) -> PyResult<toml::Value> {
    if obj.is_instance_of::<PyBool>() {
        return Ok(toml::Value::Boolean(obj.extract()?));
    }
    if obj.is_instance_of::<PyInt>() {
        let i: i64 = obj
            .extract()
            .map_err(|_| input(format!("overrides[{key:?}]: integer out of range")))?;
        return Ok(toml::Value::Integer(i));
    }
    if obj.is_instance_of::<PyFloat>() {
        let x: f64 = obj.extract()?;
        return Ok(toml::Value::Float(x));
    }
    if obj.is_instance_of::<PyString>() {
        return Ok(toml::Value::String(obj.extract()?));
    }
    if let Ok(d) = obj.cast::<PyDict>() {
        let mut t = toml::Table::new();
        for (k, v) in d.iter() {
            let k: String = k
                .extract()
                .map_err(|_| input(format!("overrides[{key:?}]: table keys must be strings")))?;
            let sub = format!("{key}.{k}");
            t.insert(k, toml_value(&v, &sub)?);
        }
        return Ok(toml::Value::Table(t));
    }
    // numpy arrays and scalars: through their Python equivalents
    if obj.hasattr("tolist")? {
        let plain = obj.call_method0("tolist")?;
        if !plain.is(obj) {
            return toml_value(&plain, key);
        }
    }
    if obj.is_instance_of::<PyList>() || obj.is_instance_of::<PyTuple>() {
        let mut a = Vec::new();
        for (i, v) in obj.try_iter()?.enumerate() {
            a.push(toml_value(&v?, &format!("{key}[{i}]"))?);
        }
        return Ok(toml::Value::Array(a));
    }
    Err(input(format!(
        "overrides[{key:?}]: {} cannot be written as a scenario value (use a number, bool, \
         string, list or dict)",
        type_name(obj)
    )))
}

/// `{"controller.kp": [..], ...}` as `--set` assignments.
pub fn overrides(d: Option<&Bound<'_, PyDict>>) -> PyResult<Vec<String>> {
    let mut out = Vec::new();
    if let Some(d) = d {
        for (k, v) in d.iter() {
            let key: String = k
                .extract()
                .map_err(|_| input("overrides: keys must be strings such as \"controller.kp\""))?;
            let value = toml_value(&v, &key)?;
            out.push(format!("{key}={}", flexjoint_scenario::value_text(&value)));
        }
    }
    Ok(out)
}

/// A JSON value as Python objects (through the standard `json` module,
/// which keeps every float exactly).
pub fn json<'py>(py: Python<'py>, v: &serde_json::Value) -> PyResult<Bound<'py, PyAny>> {
    let text = serde_json::to_string(v).unwrap_or_else(|_| "null".to_owned());
    py.import("json")?.call_method1("loads", (text,))
}
