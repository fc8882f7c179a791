//! Conversions between the library's types and Python: numpy arrays in and out, names of
//! configurations, methods and bounds, JSON documents as Python objects.

use nalgebra::{Matrix3, Matrix4, UnitQuaternion, Vector3};
use numpy::{PyArray1, PyArray2, PyArrayMethods, PyReadonlyArray1, PyReadonlyArrayDyn};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;

use crate::errors::unknown_name;
use crate::rust::{Configuration, FoldingBoundSettings, Method};

/// A configuration by its name (`unfolded`, `two_arms_folded_24`, ...).
pub fn configuration(name: &str) -> PyResult<Configuration> {
    Configuration::from_name(name.trim()).ok_or_else(|| {
        let names: Vec<&str> = Configuration::ALL.iter().map(|c| c.name()).collect();
        unknown_name("configuration", name, &names)
    })
}

/// An allocation method by its name (dashes or underscores).
pub fn method(name: &str) -> PyResult<Method> {
    Method::parse(name).map_err(|_| {
        let names: Vec<&str> = Method::ALL.iter().map(|m| m.name()).collect();
        unknown_name("allocator", name, &names)
    })
}

/// The folding-bound model by name: `exact` or `paper`.
pub fn bounds(name: &str) -> PyResult<FoldingBoundSettings> {
    match name.trim() {
        "exact" => Ok(FoldingBoundSettings::EXACT),
        "paper" => Ok(FoldingBoundSettings::PAPER),
        other => Err(unknown_name("folding bound", other, &["exact", "paper"])),
    }
}

/// A 4×4 matrix as a `(4, 4)` array (rows as in the paper).
pub fn matrix4<'py>(py: Python<'py>, m: &Matrix4<f64>) -> Bound<'py, PyArray2<f64>> {
    matrix(py, 4, 4, |i, j| m[(i, j)])
}

/// A 3×3 matrix as a `(3, 3)` array.
pub fn matrix3<'py>(py: Python<'py>, m: &Matrix3<f64>) -> Bound<'py, PyArray2<f64>> {
    matrix(py, 3, 3, |i, j| m[(i, j)])
}

/// A `rows × cols` array from a function of the indices.
pub fn matrix<'py>(
    py: Python<'py>,
    rows: usize,
    cols: usize,
    f: impl Fn(usize, usize) -> f64,
) -> Bound<'py, PyArray2<f64>> {
    let data: Vec<f64> = (0..rows * cols).map(|k| f(k / cols, k % cols)).collect();
    vec_to_2d(py, data, cols)
}

/// A row-major `Vec` of `n × cols` numbers as an `(n, cols)` array (no copy).
pub fn vec_to_2d<T: numpy::Element>(
    py: Python<'_>,
    data: Vec<T>,
    cols: usize,
) -> Bound<'_, PyArray2<T>> {
    let rows = data.len().checked_div(cols).unwrap_or(0);
    let flat = PyArray1::from_vec(py, data);
    match flat.reshape([rows, cols]) {
        Ok(a) => a,
        Err(_) => unreachable!("the length is rows × cols"),
    }
}

/// A vector as a 1-D array.
pub fn vector<'py>(py: Python<'py>, v: &[f64]) -> Bound<'py, PyArray1<f64>> {
    PyArray1::from_slice(py, v)
}

/// Exactly `N` numbers from a sequence or array.
pub fn fixed<const N: usize>(what: &str, x: &Bound<'_, PyAny>) -> PyResult<[f64; N]> {
    let v: Vec<f64> = match x.extract::<PyReadonlyArray1<f64>>() {
        Ok(a) => a.as_array().to_vec(),
        Err(_) => x
            .extract::<Vec<f64>>()
            .map_err(|_| PyValueError::new_err(format!("{what}: expected {N} numbers")))?,
    };
    v.try_into().map_err(|v: Vec<f64>| {
        PyValueError::new_err(format!("{what}: expected {N} numbers, got {}", v.len()))
    })
}

/// `[x, y, z]`.
pub fn vector3(what: &str, x: &Bound<'_, PyAny>) -> PyResult<Vector3<f64>> {
    fixed::<3>(what, x).map(Vector3::from)
}

/// A unit quaternion from `(w, x, y, z)`; it must have unit norm to 1e-6 (it is then
/// normalised).
pub fn quaternion(what: &str, x: &Bound<'_, PyAny>) -> PyResult<UnitQuaternion<f64>> {
    let [w, a, b, c] = fixed::<4>(what, x)?;
    let q = nalgebra::Quaternion::new(w, a, b, c);
    let n = q.norm();
    if n.is_nan() || (n - 1.0).abs() > 1e-6 {
        return Err(PyValueError::new_err(format!(
            "{what}: (w, x, y, z) must be a unit quaternion (norm {n})"
        )));
    }
    Ok(UnitQuaternion::new_normalize(q))
}

/// `(w, x, y, z)` of a unit quaternion.
pub fn wxyz(q: &UnitQuaternion<f64>) -> [f64; 4] {
    [q.w, q.i, q.j, q.k]
}

/// A batch of `width`-vectors: a `(width,)` array is one row, a `(n, width)` array `n` rows.
/// Returns the rows (row-major) and whether the input was a single row.
pub fn rows(what: &str, x: &Bound<'_, PyAny>, width: usize) -> PyResult<(Vec<f64>, bool)> {
    let arr: PyReadonlyArrayDyn<f64> = match x.extract() {
        Ok(a) => a,
        Err(_) => {
            let np = x.py().import("numpy")?;
            np.call_method1("asarray", (x, "float64"))?
                .extract()
                .map_err(|_| {
                    PyValueError::new_err(format!("{what}: expected an array of numbers"))
                })?
        }
    };
    let view = arr.as_array();
    let shape = view.shape().to_vec();
    let single = match shape.as_slice() {
        [w] if *w == width => true,
        [_, w] if *w == width => false,
        _ => {
            return Err(PyValueError::new_err(format!(
                "{what}: expected shape ({width},) or (n, {width}), got {shape:?}"
            )))
        }
    };
    Ok((view.iter().copied().collect(), single))
}

/// A JSON document as Python objects (through the standard `json` module).
pub fn json_to_python<'py>(
    py: Python<'py>,
    value: &serde_json::Value,
) -> PyResult<Bound<'py, PyAny>> {
    let text = value.to_string();
    py.import("json")?.call_method1("loads", (text,))
}

/// A serialisable value as Python objects.
pub fn to_python<'py, T: serde::Serialize>(
    py: Python<'py>,
    value: &T,
) -> PyResult<Bound<'py, PyAny>> {
    let v = serde_json::to_value(value)
        .map_err(|e| PyValueError::new_err(format!("cannot convert: {e}")))?;
    json_to_python(py, &v)
}
