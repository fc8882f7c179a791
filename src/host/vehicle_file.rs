//! The human-editable vehicle file (TOML) and its loader.
//!
//! The file holds exactly the content of [`VehicleParams`] plus a name, mapped field by field
//! through the one table of [`VehicleParams::fields`] (in and out). Every field is required
//! (the `[payload]` table is optional as a whole); unknown fields are errors, so a typo never
//! silently falls back to a default, and a vector or matrix of the wrong length is an error
//! naming it. Field paths in errors are those of the file, e.g. `mass.arm_kg`.
//! `vehicles/experimental.toml` is the paper's vehicle in this format.

use std::path::Path;

use crate::model::{ModelError, VehicleModel};
use crate::vehicle::{InertiaSource, Shape, VehicleParams};

/// A vehicle read from a file: its name and its parameters.
#[derive(Clone, Debug, PartialEq)]
pub struct Vehicle {
    /// Free-form name of the vehicle.
    pub name: String,
    /// The parameters.
    pub params: VehicleParams<f64>,
    /// `inertia.trust_measured = true` in the file: the measured inertias are to be used even
    /// where they disagree with the parts ([`crate::inertia_consistency`]); `certify` refuses
    /// a vehicle with such findings otherwise.
    pub trust_measured_inertia: bool,
}

impl Vehicle {
    /// A vehicle of these parameters whose inertias are not marked as trusted.
    pub fn new(name: impl Into<String>, params: VehicleParams<f64>) -> Self {
        Vehicle {
            name: name.into(),
            params,
            trust_measured_inertia: false,
        }
    }

    /// The paper's experimental vehicle (the embedded default).
    pub fn experimental() -> Self {
        Vehicle::new(EXPERIMENTAL_NAME, VehicleParams::experimental())
    }

    /// The findings of [`crate::inertia_consistency`] at the default tolerances, unless the
    /// file trusts its measured inertias.
    pub fn untrusted_inertia_findings(&self) -> crate::InertiaFindings<f64> {
        if self.trust_measured_inertia {
            crate::InertiaFindings::empty()
        } else {
            crate::inertia_findings(&self.params, &Default::default())
        }
    }

    /// Derives the model of every configuration.
    pub fn model(&self) -> Result<VehicleModel<f64>, ModelError> {
        VehicleModel::new(self.params)
    }
}

/// Name of the embedded experimental vehicle.
pub const EXPERIMENTAL_NAME: &str = "Bucki-Tang-Mueller experimental vehicle";

/// Why a vehicle file could not be used.
#[derive(Debug)]
pub enum VehicleFileError {
    /// The file could not be read.
    Io {
        /// The path.
        path: String,
        /// The underlying error.
        source: std::io::Error,
    },
    /// The file is not valid TOML or does not have the expected fields (missing, unknown or
    /// mistyped fields are reported with their name and position).
    Format(String),
    /// The values are not a physical vehicle, or a mixer that must be invertible is singular.
    Invalid(ModelError),
}

impl std::fmt::Display for VehicleFileError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            VehicleFileError::Io { path, source } => write!(f, "cannot read {path}: {source}"),
            VehicleFileError::Format(m) => write!(f, "malformed vehicle file: {m}"),
            VehicleFileError::Invalid(e) => write!(f, "invalid vehicle: {e}"),
        }
    }
}

impl std::error::Error for VehicleFileError {}

/// A vehicle from a parsed TOML table, field by field ([`VehicleParams::fields`]): every field
/// required (the `[payload]` table optional as a whole), every number finite-typed, vectors of
/// exactly three and matrices of exactly three rows of three, no unknown key.
fn from_table(table: &toml::Table) -> Result<Vehicle, String> {
    let name = match table.get("name") {
        Some(toml::Value::String(s)) => s.clone(),
        Some(v) => return Err(format!("name = {v}: expected a string")),
        None => return Err("missing field `name`".into()),
    };
    let fields = VehicleParams::<f64>::fields();
    let mut known = vec!["name", INERTIA_SOURCE, TRUST_MEASURED];
    known.extend(fields.iter().map(|f| f.path));
    unknown_keys(table, "", &known)?;
    let mut params = VehicleParams::<f64>::experimental();
    if table.get("payload").is_none() {
        params.payload = None;
    }
    for f in &fields {
        let Some(slot) = (f.get_mut)(&mut params) else {
            continue;
        };
        let value = lookup(table, f.path).ok_or_else(|| format!("missing field `{}`", f.path))?;
        read_numbers(f.path, f.shape, value, slot)?;
    }
    params.inertia.source = match lookup(table, INERTIA_SOURCE) {
        None => InertiaSource::Measured,
        Some(toml::Value::String(s)) if s == "measured" => InertiaSource::Measured,
        Some(toml::Value::String(s)) if s == "derived" => InertiaSource::Derived,
        Some(v) => {
            return Err(format!(
                "{INERTIA_SOURCE} = {v}: expected \"measured\" or \"derived\""
            ))
        }
    };
    let trust_measured_inertia = match lookup(table, TRUST_MEASURED) {
        None => false,
        Some(toml::Value::Boolean(b)) => *b,
        Some(v) => return Err(format!("{TRUST_MEASURED} = {v}: expected true or false")),
    };
    Ok(Vehicle {
        name,
        params,
        trust_measured_inertia,
    })
}

/// The optional key choosing where the flight model's inertias come from
/// ([`InertiaSource`]; absent: measured).
const INERTIA_SOURCE: &str = "inertia.source";

/// The optional key saying that the measured inertias are to be trusted where they disagree
/// with the parts (absent: false).
const TRUST_MEASURED: &str = "inertia.trust_measured";

/// The value at a dotted path (`"mass.arm_kg"`).
fn lookup<'a>(table: &'a toml::Table, path: &str) -> Option<&'a toml::Value> {
    let mut parts = path.split('.');
    let mut value = table.get(parts.next()?)?;
    for key in parts {
        value = value.as_table()?.get(key)?;
    }
    Some(value)
}

/// Refuses any key (at any depth) that is not a known path or a table on the way to one.
fn unknown_keys(table: &toml::Table, prefix: &str, known: &[&str]) -> Result<(), String> {
    for (key, value) in table {
        let path = if prefix.is_empty() {
            key.clone()
        } else {
            format!("{prefix}.{key}")
        };
        if known.contains(&path.as_str()) {
            continue;
        }
        let is_section = known.iter().any(|k| {
            k.len() > path.len() && k.starts_with(&path) && k[path.len()..].starts_with('.')
        });
        match value {
            toml::Value::Table(t) if is_section => unknown_keys(t, &path, known)?,
            _ => return Err(format!("unknown field `{path}`")),
        }
    }
    Ok(())
}

fn number(path: &str, v: &toml::Value) -> Result<f64, String> {
    match v {
        toml::Value::Float(x) => Ok(*x),
        toml::Value::Integer(i) => Ok(*i as f64),
        other => Err(format!("{path} = {other}: expected a number")),
    }
}

fn array<'a>(
    path: &str,
    v: &'a toml::Value,
    len: usize,
    what: &str,
) -> Result<&'a [toml::Value], String> {
    match v.as_array() {
        Some(a) if a.len() == len => Ok(a),
        Some(a) => Err(format!(
            "{path} has {} entries: expected {what} of {len}",
            a.len()
        )),
        None => Err(format!("{path} = {v}: expected {what} of {len}")),
    }
}

/// Reads a scalar, `[x, y, z]` or `[[..], [..], [..]]` (rows) into the field's numbers
/// (matrices in column order).
fn read_numbers(path: &str, shape: Shape, v: &toml::Value, out: &mut [f64]) -> Result<(), String> {
    match shape {
        Shape::Scalar => out[0] = number(path, v)?,
        Shape::Vector3 => {
            for (k, x) in array(path, v, 3, "a vector")?.iter().enumerate() {
                out[k] = number(&format!("{path}[{k}]"), x)?;
            }
        }
        Shape::Matrix3 => {
            for (i, row) in array(path, v, 3, "a matrix of rows")?.iter().enumerate() {
                let row_path = format!("{path}[{i}]");
                for (j, x) in array(&row_path, row, 3, "a row")?.iter().enumerate() {
                    out[j * 3 + i] = number(&format!("{row_path}[{j}]"), x)?;
                }
            }
        }
    }
    Ok(())
}

fn write_numbers(shape: Shape, x: &[f64]) -> toml::Value {
    let f = toml::Value::Float;
    match shape {
        Shape::Scalar => f(x[0]),
        Shape::Vector3 => toml::Value::Array(x.iter().map(|v| f(*v)).collect()),
        Shape::Matrix3 => toml::Value::Array(
            (0..3)
                .map(|i| toml::Value::Array((0..3).map(|j| f(x[j * 3 + i])).collect()))
                .collect(),
        ),
    }
}

/// Parses and validates a vehicle file's text; the model is built once to check the mixers.
///
/// An entry point for fuzzing: any text gives `Ok` or an error naming the field and value,
/// never a panic.
pub fn parse_vehicle(text: &str) -> Result<Vehicle, VehicleFileError> {
    let table: toml::Table = text
        .parse()
        .map_err(|e: toml::de::Error| VehicleFileError::Format(e.to_string()))?;
    vehicle_from_table(&table)
}

/// A vehicle from the file's table (as [`to_table`] writes it), validated like
/// [`parse_vehicle`]: every field, the plausible ranges, the mixers.
pub fn vehicle_from_table(table: &toml::Table) -> Result<Vehicle, VehicleFileError> {
    let vehicle = from_table(table).map_err(VehicleFileError::Format)?;
    vehicle.model().map_err(VehicleFileError::Invalid)?;
    Ok(vehicle)
}

/// Reads, parses and validates a vehicle file.
pub fn load_vehicle(path: &Path) -> Result<Vehicle, VehicleFileError> {
    let text = std::fs::read_to_string(path).map_err(|source| VehicleFileError::Io {
        path: path.display().to_string(),
        source,
    })?;
    parse_vehicle(&text)
}

/// Writes a vehicle in the file format (without comments).
pub fn to_toml(vehicle: &Vehicle) -> String {
    toml::to_string(&to_table(vehicle)).unwrap_or_default()
}

/// The vehicle as the file's table: its name and every parameter (every number as a float,
/// `inertia.source` only when derived). Two vehicles have equal tables exactly when they
/// are the same vehicle, so the table is the vehicle's canonical description (a campaign's
/// fingerprint records it).
pub fn to_table(vehicle: &Vehicle) -> toml::Table {
    let mut root = toml::Table::new();
    root.insert("name".into(), toml::Value::String(vehicle.name.clone()));
    for f in VehicleParams::<f64>::fields() {
        let Some(x) = (f.get)(&vehicle.params) else {
            continue;
        };
        let mut parts = f.path.split('.').peekable();
        let mut table = &mut root;
        while let Some(key) = parts.next() {
            if parts.peek().is_none() {
                table.insert(key.into(), write_numbers(f.shape, x));
            } else {
                let entry = table
                    .entry(key)
                    .or_insert_with(|| toml::Value::Table(toml::Table::new()));
                let toml::Value::Table(next) = entry else {
                    break;
                };
                table = next;
            }
        }
    }
    if let Some(toml::Value::Table(t)) = root.get_mut("inertia") {
        if vehicle.params.inertia.source != InertiaSource::Measured {
            let name = vehicle.params.inertia.source.name();
            t.insert("source".into(), toml::Value::String(name.into()));
        }
        if vehicle.trust_measured_inertia {
            t.insert("trust_measured".into(), toml::Value::Boolean(true));
        }
    }
    root
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_inertia_source_is_read_written_and_checked() {
        let text = std::fs::read_to_string(concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/vehicles/experimental.toml"
        ))
        .unwrap();
        let derived = text.replace("[inertia]\n", "[inertia]\nsource = \"derived\"\n");
        let v = parse_vehicle(&derived).unwrap();
        assert_eq!(v.params.inertia.source, InertiaSource::Derived);
        let again = parse_vehicle(&to_toml(&v)).unwrap();
        assert_eq!(again.params, v.params);
        let bad = text.replace("[inertia]\n", "[inertia]\nsource = \"cad\"\n");
        let e = parse_vehicle(&bad).unwrap_err().to_string();
        assert!(e.contains("inertia.source") && e.contains("cad"), "{e}");
    }

    #[test]
    fn a_written_vehicle_reads_back_identically() {
        let v = Vehicle::experimental();
        let back = parse_vehicle(&to_toml(&v)).expect("round trip");
        assert_eq!(back, v);
    }

    #[test]
    fn the_shipped_experimental_file_equals_the_embedded_vehicle() {
        let path = concat!(env!("CARGO_MANIFEST_DIR"), "/vehicles/experimental.toml");
        let v = load_vehicle(Path::new(path)).expect("shipped file is valid");
        let built_in = Vehicle::experimental();
        assert_eq!(v.name, built_in.name);
        // Costs are written as decimals of 1/(15°)² and 1/(30°)²: equal to the last bit is not
        // promised, 1e-12 relative is.
        let (a, b) = (v.params.attitude_costs, built_in.params.attitude_costs);
        assert!((a.roll_pitch - b.roll_pitch).abs() < 1e-12 * b.roll_pitch);
        assert!((a.yaw - b.yaw).abs() < 1e-12 * b.yaw);
        let mut same = v.params;
        same.attitude_costs = b;
        assert_eq!(same, built_in.params);
    }
}
