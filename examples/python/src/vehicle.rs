//! `Vehicle` (embedded, from a file, TOML text or a dict), `Model` (every configuration's
//! `M`, `G`, `W`, `c(ω)`, reach) and the analysis and certificates of a vehicle.

use std::path::PathBuf;

use numpy::{PyArray1, PyArray2, PyArray3, PyArrayMethods};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};

use crate::convert::{self, matrix3, matrix4, vector};
use crate::errors;
use crate::rust::{
    analysis_report, certify_design, check_certificate_text, parse_vehicle, to_toml,
    AllocationProblem, AllocationSettings, CheckError, Configuration, ExactParams,
    FoldingBoundSettings, ForceModel, InertiaFinding, MultibodyModel, Shape, Vehicle, VehicleModel,
    VehicleParams,
};

/// A vehicle: its name and complete parameter set (validated: a `Vehicle` always has a
/// model).
#[pyclass(
    name = "Vehicle",
    module = "hinged_quad",
    frozen,
    eq,
    skip_from_py_object
)]
#[derive(Clone, PartialEq)]
pub struct PyVehicle {
    pub vehicle: Vehicle,
}

impl PyVehicle {
    /// The vehicle, checked: its model derives.
    fn checked(py: Python<'_>, vehicle: Vehicle) -> PyResult<Self> {
        vehicle.model().map_err(|e| errors::model(py, &e))?;
        Ok(PyVehicle { vehicle })
    }

    /// The vehicle of an optional argument (default: the embedded experimental vehicle).
    pub fn or_experimental(v: Option<&PyVehicle>) -> Vehicle {
        v.map_or_else(Vehicle::experimental, |v| v.vehicle.clone())
    }
}

/// The numbers of one field read from a Python value of its shape (scalar, `[x, y, z]`,
/// rows of a 3×3 matrix), into `out` (matrices in column order, as the library keeps them).
fn read_field(
    py: Python<'_>,
    path: &str,
    shape: Shape,
    value: &Bound<'_, PyAny>,
    out: &mut [f64],
) -> PyResult<()> {
    let bad = |what: &str| {
        errors::named(
            py,
            "VehicleError",
            format!("{path}: expected {what}"),
            path,
            "format",
        )
    };
    match shape {
        Shape::Scalar => out[0] = value.extract::<f64>().map_err(|_| bad("a number"))?,
        Shape::Vector3 => {
            let v: Vec<f64> = value.extract().map_err(|_| bad("[x, y, z]"))?;
            if v.len() != 3 {
                return Err(bad("a vector of 3"));
            }
            out.copy_from_slice(&v);
        }
        Shape::Matrix3 => {
            let rows: Vec<Vec<f64>> = value.extract().map_err(|_| bad("3 rows of 3"))?;
            if rows.len() != 3 || rows.iter().any(|r| r.len() != 3) {
                return Err(bad("3 rows of 3"));
            }
            for i in 0..3 {
                for j in 0..3 {
                    out[j * 3 + i] = rows[i][j];
                }
            }
        }
    }
    Ok(())
}

/// The value at a dotted path of nested dicts (or the path as one flat key).
fn lookup<'py>(d: &Bound<'py, PyDict>, path: &str) -> PyResult<Option<Bound<'py, PyAny>>> {
    if let Some(v) = d.get_item(path)? {
        return Ok(Some(v));
    }
    let mut current = d.clone().into_any();
    for key in path.split('.') {
        let Ok(table) = current.cast::<PyDict>() else {
            return Ok(None);
        };
        match table.get_item(key)? {
            Some(v) => current = v,
            None => return Ok(None),
        }
    }
    Ok(Some(current))
}

/// Every key of `d` (at any depth) must be a known path or a table on the way to one.
fn unknown_keys(
    py: Python<'_>,
    d: &Bound<'_, PyDict>,
    prefix: &str,
    known: &[&str],
) -> PyResult<()> {
    for (key, value) in d.iter() {
        let key: String = key.extract()?;
        let path = if prefix.is_empty() {
            key
        } else {
            format!("{prefix}.{key}")
        };
        if known.contains(&path.as_str()) {
            continue;
        }
        let section = known.iter().any(|k| {
            k.len() > path.len() && k.starts_with(&path) && k[path.len()..].starts_with('.')
        });
        match value.cast::<PyDict>() {
            Ok(t) if section => unknown_keys(py, t, &path, known)?,
            _ => {
                return Err(errors::named(
                    py,
                    "VehicleError",
                    format!("unknown field `{path}`"),
                    &path,
                    "unknown",
                ))
            }
        }
    }
    Ok(())
}

/// The vehicle file's path of the inertia source.
const INERTIA_SOURCE: &str = "inertia.source";

/// The optional key trusting the measured inertias over their findings (absent: false).
const TRUST_MEASURED: &str = "inertia.trust_measured";

/// One inertia finding as a record: configuration, field, row, col, measured, derived,
/// kind and the message.
fn finding_record<'py>(py: Python<'py>, f: &InertiaFinding<f64>) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("configuration", f.configuration.name())?;
    d.set_item("field", f.field)?;
    d.set_item("row", f.row)?;
    d.set_item("col", f.col)?;
    d.set_item("measured", f.measured)?;
    d.set_item("derived", f.derived)?;
    d.set_item("kind", f.kind.name())?;
    d.set_item("message", f.to_string())?;
    Ok(d)
}

#[pymethods]
impl PyVehicle {
    /// The paper's experimental vehicle (embedded: no file needed).
    #[staticmethod]
    fn experimental() -> Self {
        PyVehicle {
            vehicle: Vehicle::experimental(),
        }
    }

    /// A vehicle file (TOML, the format of `vehicles/experimental.toml`). Raises
    /// `VehicleError` naming the field for a malformed or non-physical vehicle, `OSError` if
    /// the file cannot be read.
    #[staticmethod]
    fn from_file(py: Python<'_>, path: PathBuf) -> PyResult<Self> {
        let v = crate::rust::load_vehicle(&path).map_err(|e| errors::vehicle_file(py, &e))?;
        Ok(PyVehicle { vehicle: v })
    }

    /// A vehicle from the text of a vehicle file.
    #[staticmethod]
    fn from_toml(py: Python<'_>, text: &str) -> PyResult<Self> {
        let v = parse_vehicle(text).map_err(|e| errors::vehicle_file(py, &e))?;
        Ok(PyVehicle { vehicle: v })
    }

    /// A vehicle from a dict laid out as the vehicle file (nested tables, or flat dotted
    /// keys such as `"mass.arm_kg"`; matrices as three rows): every field required, the
    /// `payload` table optional as a whole, unknown keys refused. `to_dict` gives one.
    #[staticmethod]
    fn from_dict(py: Python<'_>, d: &Bound<'_, PyDict>) -> PyResult<Self> {
        let fields = VehicleParams::<f64>::fields();
        let mut known: Vec<&str> = vec!["name", INERTIA_SOURCE, TRUST_MEASURED];
        known.extend(fields.iter().map(|f| f.path));
        unknown_keys(py, d, "", &known)?;
        let name: String = match lookup(d, "name")? {
            Some(v) => v.extract().map_err(|_| {
                errors::named(
                    py,
                    "VehicleError",
                    "name: expected a string".into(),
                    "name",
                    "format",
                )
            })?,
            None => {
                return Err(errors::named(
                    py,
                    "VehicleError",
                    "missing field `name`".into(),
                    "name",
                    "missing",
                ))
            }
        };
        let mut params = VehicleParams::<f64>::experimental();
        let has_payload = d.get_item("payload")?.is_some()
            || fields
                .iter()
                .any(|f| f.payload && d.get_item(f.path).ok().flatten().is_some());
        if !has_payload {
            params.payload = None;
        }
        for f in &fields {
            let Some(slot) = (f.get_mut)(&mut params) else {
                continue;
            };
            let value = lookup(d, f.path)?.ok_or_else(|| {
                errors::named(
                    py,
                    "VehicleError",
                    format!("missing field `{}`", f.path),
                    f.path,
                    "missing",
                )
            })?;
            read_field(py, f.path, f.shape, &value, slot)?;
        }
        params.inertia.source = match lookup(d, INERTIA_SOURCE)? {
            None => hinged_quad::InertiaSource::Measured,
            Some(v) => match v.extract::<String>().as_deref() {
                Ok("measured") => hinged_quad::InertiaSource::Measured,
                Ok("derived") => hinged_quad::InertiaSource::Derived,
                _ => {
                    return Err(errors::named(
                        py,
                        "VehicleError",
                        format!("{INERTIA_SOURCE}: expected \"measured\" or \"derived\""),
                        INERTIA_SOURCE,
                        "format",
                    ))
                }
            },
        };
        let trust_measured_inertia = match lookup(d, TRUST_MEASURED)? {
            None => false,
            Some(v) => v.extract::<bool>().map_err(|_| {
                errors::named(
                    py,
                    "VehicleError",
                    format!("{TRUST_MEASURED}: expected True or False"),
                    TRUST_MEASURED,
                    "format",
                )
            })?,
        };
        PyVehicle::checked(
            py,
            Vehicle {
                name,
                params,
                trust_measured_inertia,
            },
        )
    }

    /// The vehicle as a dict in the vehicle file's layout (`from_dict` reads it back).
    fn to_dict<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let root = PyDict::new(py);
        root.set_item("name", &self.vehicle.name)?;
        for f in VehicleParams::<f64>::fields() {
            let Some(x) = (f.get)(&self.vehicle.params) else {
                continue;
            };
            let value: Bound<'py, PyAny> = match f.shape {
                Shape::Scalar => x[0].into_pyobject(py)?.into_any(),
                Shape::Vector3 => PyList::new(py, x)?.into_any(),
                Shape::Matrix3 => {
                    let rows: Vec<Vec<f64>> = (0..3)
                        .map(|i| (0..3).map(|j| x[j * 3 + i]).collect())
                        .collect();
                    PyList::new(py, rows)?.into_any()
                }
            };
            let mut table = root.clone();
            let parts: Vec<&str> = f.path.split('.').collect();
            for key in &parts[..parts.len() - 1] {
                table = match table.get_item(key)? {
                    Some(t) => t.cast_into::<PyDict>()?,
                    None => {
                        let t = PyDict::new(py);
                        table.set_item(key, &t)?;
                        t
                    }
                };
            }
            table.set_item(parts[parts.len() - 1], value)?;
        }
        if let Some(t) = root.get_item("inertia")? {
            t.set_item("source", self.vehicle.params.inertia.source.name())?;
            if self.vehicle.trust_measured_inertia {
                t.set_item("trust_measured", true)?;
            }
        }
        Ok(root)
    }

    /// The vehicle in the vehicle file's format (TOML text).
    fn to_toml(&self) -> String {
        to_toml(&self.vehicle)
    }

    /// The vehicle's name.
    #[getter]
    fn name(&self) -> &str {
        &self.vehicle.name
    }

    /// Whether the vehicle has a payload (the `two_arms_folded_24_payload` configuration).
    #[getter]
    fn has_payload(&self) -> bool {
        self.vehicle.params.payload.is_some()
    }

    /// The model of every configuration with the given folding bounds (`exact` or `paper`).
    #[pyo3(signature = (bounds = "exact"))]
    fn model(&self, py: Python<'_>, bounds: &str) -> PyResult<PyModel> {
        PyModel::build(py, self.vehicle.clone(), convert::bounds(bounds)?)
    }

    /// The simulator's multibody description (what a MuJoCo model is built from), frame
    /// `B` at the central body's centre of mass: the body's mass and inertia `J_B`; per arm
    /// the hinge position, the hinge frame `R^{BH_i}` (the hinge axis is its `y`), the arm's
    /// centre of mass and propeller point in the hinge frame (at β = 0), the arm's mass and
    /// inertia (arm frame) and the propeller's reaction-torque sign; κ±, the thrust range,
    /// gravity and the payload (a point mass), if any.
    fn multibody<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let p = &self.vehicle.params;
        let m = MultibodyModel::new(p).ok_or_else(|| {
            errors::named(
                py,
                "VehicleError",
                "inertia.unfolded_kg_m2 minus the arms' contribution is not positive definite: no central body has it".into(),
                "inertia.unfolded_kg_m2",
                "not_positive_definite",
            )
        })?;
        let d = PyDict::new(py);
        d.set_item("body_mass", p.body_mass)?;
        d.set_item("body_inertia", matrix3(py, &m.body_inertia))?;
        d.set_item("arm_mass", p.arm_mass)?;
        d.set_item("arm_inertia", matrix3(py, &p.arm_inertia))?;
        let hinge: Vec<Vec<f64>> = (0..4)
            .map(|i| (-p.body_com_from_hinge(i)).as_slice().to_vec())
            .collect();
        d.set_item(
            "hinge_position",
            PyArray2::from_vec2(py, &hinge).map_err(|e| PyValueError::new_err(e.to_string()))?,
        )?;
        let frames: Vec<f64> = (0..4)
            .flat_map(|i| {
                let r = m.body_from_arm(i, 0.0);
                (0..9).map(move |k| r[(k / 3, k % 3)])
            })
            .collect();
        d.set_item(
            "hinge_frame",
            PyArray1::from_vec(py, frames).reshape([4, 3, 3])?,
        )?;
        let com_in_hinge = -p.hinge_from_arm_com;
        d.set_item("arm_com_in_hinge", vector(py, com_in_hinge.as_slice()))?;
        let prop = com_in_hinge + p.propeller_from_arm_com;
        d.set_item("propeller_in_hinge", vector(py, prop.as_slice()))?;
        d.set_item("reaction_sign", vec![-1.0, 1.0, -1.0, 1.0])?;
        d.set_item("kappa_forward", p.propeller.kappa_forward)?;
        d.set_item("kappa_reverse", p.propeller.kappa_reverse)?;
        d.set_item("thrust_min", p.propeller.thrust_min)?;
        d.set_item("thrust_max", p.propeller.thrust_max)?;
        d.set_item("gravity", p.gravity)?;
        match &p.payload {
            Some(pl) => {
                let pd = PyDict::new(py);
                pd.set_item("mass", pl.mass)?;
                pd.set_item("position", vector(py, pl.com_from_body_com.as_slice()))?;
                d.set_item("payload", pd)?;
            }
            None => d.set_item("payload", py.None())?,
        }
        Ok(d)
    }

    /// The model and agility analysis of `hinged-quad analyze --json`, as a dict.
    fn analyze<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        let model = self.vehicle.model().map_err(|e| errors::model(py, &e))?;
        convert::to_python(py, &analysis_report(&self.vehicle.name, &model))
    }

    /// The inertia findings (`Vehicle::untrusted_inertia_findings`): every measured
    /// inertia entry its parts contradict, as records (`configuration`, `field`, `row`,
    /// `col`, `measured`, `derived`, `kind`, `message`; a DataFrame takes the list); empty
    /// when the parts agree or the vehicle trusts its measured inertias.
    #[getter]
    fn inertia_findings<'py>(&self, py: Python<'py>) -> PyResult<Vec<Bound<'py, PyDict>>> {
        self.vehicle
            .untrusted_inertia_findings()
            .iter()
            .map(|f| finding_record(py, f))
            .collect()
    }

    /// `inertia.trust_measured` of the vehicle file: the measured inertias are used even
    /// where the parts contradict them (no findings are reported, `certify` accepts it).
    #[getter]
    fn trust_measured_inertia(&self) -> bool {
        self.vehicle.trust_measured_inertia
    }

    /// Exact certificates of the design claims (`hinged-quad certify`): returns
    /// `(certificate, summary)`, the full certificate document and the independent
    /// checker's summary of it (`summary["verified"]`, `summary["statements"]`). `bounds`
    /// is `paper` or `full-thrust`. A vehicle with inertia findings is refused
    /// (`VehicleError` naming the inertia's field) unless it trusts its measured inertias.
    #[pyo3(signature = (bounds = "paper"))]
    fn certify<'py>(
        &self,
        py: Python<'py>,
        bounds: &str,
    ) -> PyResult<(Bound<'py, PyAny>, Bound<'py, PyAny>)> {
        let force = match bounds {
            "paper" => ForceModel::ThrustAlongBodyZ,
            "full-thrust" | "full_thrust" => ForceModel::FullThrustVector,
            other => {
                return Err(errors::unknown_name(
                    "bound",
                    other,
                    &["paper", "full-thrust"],
                ))
            }
        };
        if let Some(f) = self.vehicle.untrusted_inertia_findings().first() {
            return Err(errors::named(
                py,
                "VehicleError",
                format!(
                    "cannot certify this vehicle: inertia finding ({}): {f}; set \
                     inertia.trust_measured = true to certify the measured values",
                    f.configuration
                ),
                f.field,
                "inertia_finding",
            ));
        }
        let params = ExactParams::from_params(&self.vehicle.params).map_err(|e| {
            errors::unnamed(
                py,
                "VehicleError",
                format!("cannot certify this vehicle: {e}"),
            )
        })?;
        let name = self.vehicle.name.clone();
        let doc = py
            .detach(move || certify_design(&name, params, force))
            .map_err(|e| PyValueError::new_err(e.to_string()))?;
        let text = format!("{doc:#}\n");
        let summary = py.detach(move || checked_summary(text.as_bytes()));
        Ok((
            convert::json_to_python(py, &doc)?,
            convert::json_to_python(py, &summary)?,
        ))
    }

    fn __repr__(&self) -> String {
        format!("Vehicle({:?})", self.vehicle.name)
    }
}

/// The independent checker's summary of a certificate's text (`certify --check --json
/// --any-vehicle`): `report.summary_json()` (`"verified": true`), or `"verified": false`
/// and every failure (`path`, `value`, `reason`).
fn checked_summary(bytes: &[u8]) -> serde_json::Value {
    match check_certificate_text(bytes) {
        Ok(report) => report.summary_json(),
        Err(CheckError::Refused(failures)) => serde_json::json!({
            "verified": false,
            "failures": failures
                .iter()
                .map(|f| serde_json::json!({"path": f.path, "value": f.value, "reason": f.reason}))
                .collect::<Vec<_>>(),
        }),
        Err(CheckError::Unreadable(why)) => serde_json::json!({
            "verified": false,
            "failures": [{"path": "(document)", "value": "", "reason": why}],
        }),
    }
}

/// Checks a certificate (the document `certify` returns, or the text of a
/// `certificate.json`) with the independent checker, not bound to a vehicle; returns its
/// summary: `"verified"` and what was verified, or the checker's failures (`path`,
/// `value`, `reason`).
#[pyfunction]
pub fn check_certificate<'py>(
    py: Python<'py>,
    certificate: &Bound<'py, PyAny>,
) -> PyResult<Bound<'py, PyAny>> {
    let text: String = match certificate.extract::<String>() {
        Ok(t) => t,
        Err(_) => py
            .import("json")?
            .call_method1("dumps", (certificate,))?
            .extract()?,
    };
    let summary = py.detach(move || checked_summary(text.as_bytes()));
    convert::json_to_python(py, &summary)
}

/// The model of every configuration of a vehicle (`VehicleModel`), with the folding bounds
/// `exact` (the locked-arm bound: full thrust vector, `c(ω)`) or `paper`.
#[pyclass(name = "Model", module = "hinged_quad", frozen)]
pub struct PyModel {
    pub vehicle: Vehicle,
    pub settings: FoldingBoundSettings,
    pub model: VehicleModel<f64>,
}

impl PyModel {
    pub fn build(
        py: Python<'_>,
        vehicle: Vehicle,
        settings: FoldingBoundSettings,
    ) -> PyResult<Self> {
        let model = VehicleModel::with_settings(vehicle.params, settings)
            .map_err(|e| errors::model(py, &e))?;
        Ok(PyModel {
            vehicle,
            settings,
            model,
        })
    }
}

#[pymethods]
impl PyModel {
    #[new]
    #[pyo3(signature = (vehicle = None, bounds = "exact"))]
    fn new(py: Python<'_>, vehicle: Option<&PyVehicle>, bounds: &str) -> PyResult<Self> {
        PyModel::build(
            py,
            PyVehicle::or_experimental(vehicle),
            convert::bounds(bounds)?,
        )
    }

    /// `"exact"` or `"paper"`.
    #[getter]
    fn bounds(&self) -> &'static str {
        self.settings.name()
    }

    /// The names of the configurations this vehicle has.
    #[getter]
    fn configurations(&self) -> Vec<&'static str> {
        Configuration::ALL
            .iter()
            .filter(|c| self.model.configuration(**c).is_some())
            .map(|c| c.name())
            .collect()
    }

    /// One configuration's model.
    fn __getitem__(&self, py: Python<'_>, name: &str) -> PyResult<PyConfigurationModel> {
        self.configuration(py, name)
    }

    /// One configuration's model (also `model[name]`).
    fn configuration(&self, py: Python<'_>, name: &str) -> PyResult<PyConfigurationModel> {
        let c = convert::configuration(name)?;
        let cm = self.model.configuration(c).ok_or_else(|| {
            errors::unnamed(
                py,
                "ValidationError",
                format!("the vehicle has no configuration {c} (no payload)"),
            )
        })?;
        let problem = AllocationProblem::new(&self.model, c, &AllocationSettings::default())
            .map_err(|e| errors::allocation(py, &e))?;
        Ok(PyConfigurationModel {
            model: *cm,
            problem,
        })
    }

    fn __repr__(&self) -> String {
        format!(
            "Model({:?}, bounds={:?})",
            self.vehicle.name,
            self.settings.name()
        )
    }
}

/// One configuration's model: geometry, mixer, folding bounds, thrust box.
#[pyclass(name = "ConfigurationModel", module = "hinged_quad", frozen)]
pub struct PyConfigurationModel {
    model: hinged_quad::ConfigurationModel<f64>,
    problem: AllocationProblem<f64>,
}

#[pymethods]
impl PyConfigurationModel {
    /// The configuration's name.
    #[getter]
    fn name(&self) -> &'static str {
        self.model.configuration.name()
    }

    /// Which arms are folded (arm 1 first).
    #[getter]
    fn folded(&self) -> [bool; 4] {
        self.model.configuration.fold_pattern().0
    }

    /// `M` (4×4): thrusts (N) → `(f_Σ, τ_x, τ_y, τ_z)` (N, N m, frame B).
    #[getter(M)]
    fn mixer<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        matrix4(py, &self.model.mixer.matrix)
    }

    /// `M⁻¹`, or `None` with four arms folded.
    #[getter(M_inv)]
    fn mixer_inverse<'py>(&self, py: Python<'py>) -> Option<Bound<'py, PyArray2<f64>>> {
        self.model.mixer_inverse.as_ref().map(|m| matrix4(py, m))
    }

    /// `M_τ⁺` (4×3): the minimum-norm thrusts of a torque.
    #[getter]
    fn torque_pseudoinverse<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        let m = &self.model.torque_pseudoinverse;
        convert::matrix(py, 4, 3, |i, j| m[(i, j)])
    }

    /// `G` (4×4, N m / N): `G u ⪰ c(ω)` keeps every arm on its stop.
    #[getter(G)]
    fn folding<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        matrix4(py, &self.model.folding_bounds.thrust_space)
    }

    /// `W = G M⁻¹` (`eq:foldingLimitIneqs`), or `None` with four arms folded.
    #[getter(W)]
    fn command_space<'py>(&self, py: Python<'py>) -> Option<Bound<'py, PyArray2<f64>>> {
        self.model
            .command_space_folding_bounds()
            .map(|w| matrix4(py, &w))
    }

    /// `H` (4×4): thrusts → each arm's hinge torque with the paper's sign.
    #[getter(H)]
    fn hinge_torque<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        matrix4(py, &self.model.folding_bounds.hinge_torque)
    }

    /// `C_i` (4×3×3, kg m², frame B): `c_i(ω) = ωᵀ C_i ω` (zero for the paper's bound).
    #[getter(C)]
    fn angular_velocity_terms<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray3<f64>>> {
        let c = &self.model.folding_bounds.angular_velocity;
        let data: Vec<f64> = (0..36).map(|k| c[k / 9][((k % 9) / 3, k % 3)]).collect();
        PyArray1::from_vec(py, data).reshape([4, 3, 3])
    }

    /// `c(ω)` (N m) at body rates `omega` (rad/s, frame B): `(3,)` → `(4,)`, `(n, 3)` →
    /// `(n, 4)`.
    fn c<'py>(&self, py: Python<'py>, omega: &Bound<'py, PyAny>) -> PyResult<Bound<'py, PyAny>> {
        let (w, single) = convert::rows("omega", omega, 3)?;
        let fb = &self.model.folding_bounds;
        let out: Vec<f64> = w
            .chunks_exact(3)
            .flat_map(|r| {
                let c = fb.offsets(&nalgebra::Vector3::new(r[0], r[1], r[2]));
                [c[0], c[1], c[2], c[3]]
            })
            .collect();
        batch_or_single(py, out, 4, single)
    }

    /// `G u − c(ω)`: each hinge's holding torque (N m) at thrusts `u` (`(4,)` or `(n, 4)`)
    /// and body rates `omega` (default zero).
    #[pyo3(signature = (thrusts, omega = None))]
    fn holding_torques<'py>(
        &self,
        py: Python<'py>,
        thrusts: &Bound<'py, PyAny>,
        omega: Option<&Bound<'py, PyAny>>,
    ) -> PyResult<Bound<'py, PyAny>> {
        let (u, single) = convert::rows("thrusts", thrusts, 4)?;
        let n = u.len() / 4;
        let w = match omega {
            Some(o) => {
                let (w, _) = convert::rows("omega", o, 3)?;
                if w.len() / 3 != n {
                    return Err(PyValueError::new_err(
                        "thrusts and omega: different numbers of rows",
                    ));
                }
                w
            }
            None => vec![0.0; 3 * n],
        };
        let fb = &self.model.folding_bounds;
        let out: Vec<f64> = u
            .chunks_exact(4)
            .zip(w.chunks_exact(3))
            .flat_map(|(u, w)| {
                let h = fb.holding_torques(
                    &nalgebra::Vector4::new(u[0], u[1], u[2], u[3]),
                    &nalgebra::Vector3::new(w[0], w[1], w[2]),
                );
                [h[0], h[1], h[2], h[3]]
            })
            .collect();
        batch_or_single(py, out, 4, single)
    }

    /// `J_Σ` (3×3, kg m², at the vehicle's centre of mass, frame B) the model uses.
    #[getter]
    fn inertia<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        matrix3(py, &self.model.vehicle_inertia)
    }

    /// `m_Σ`, kg (with the payload where it is held).
    #[getter]
    fn total_mass(&self) -> f64 {
        self.model.geometry.total_mass
    }

    /// The per-propeller thrust bounds (lower, upper), N: forward `[0, f_max]`, reversed
    /// `[f_min, 0]`.
    #[getter]
    fn thrust_bounds<'py>(
        &self,
        py: Python<'py>,
    ) -> (Bound<'py, PyArray1<f64>>, Bound<'py, PyArray1<f64>>) {
        let b = &self.problem.bounds;
        (
            vector(py, b.lower.as_slice()),
            vector(py, b.upper.as_slice()),
        )
    }

    /// The reach of the thrust box per command coordinate: the largest `|f_Σ|`, `|τ_x|`,
    /// `|τ_y|`, `|τ_z|` any thrusts in the box produce (with four arms folded the first is
    /// the collective `Σ u`).
    #[getter]
    fn reach<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        vector(py, self.problem.reach.as_slice())
    }

    /// Zero-torque thrusts inside every bound (hover thrust where the vehicle can hover).
    #[getter]
    fn safe_thrusts<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        vector(py, self.problem.safe_thrusts.as_slice())
    }

    fn __repr__(&self) -> String {
        format!("ConfigurationModel({:?})", self.name())
    }
}

/// `data` (rows of `width`) as a `(width,)` array when the input was one row, else
/// `(n, width)`.
pub fn batch_or_single<'py>(
    py: Python<'py>,
    data: Vec<f64>,
    width: usize,
    single: bool,
) -> PyResult<Bound<'py, PyAny>> {
    if single {
        Ok(PyArray1::from_vec(py, data).into_any())
    } else {
        Ok(convert::vec_to_2d(py, data, width).into_any())
    }
}
