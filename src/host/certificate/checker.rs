//! The independent checker of design certificates: it checks the claims, not the document.
//!
//! From the certificate's vehicle alone it derives the complete list of statements the
//! format defines — every configuration the vehicle has (four, five with a payload), the 17
//! LP claims of each ([`Claim::all`]), the arm-angle conditions of the configurations with
//! arms 2 and 4 folded, `eq:aggregateThrustBound` — and requires exactly those: a missing,
//! unknown or extra field, a duplicate key, a number outside the format's limits
//! ([`super::document`]) or not in its canonical text is refused, with the field's path,
//! the value found and the reason. Then it verifies, in exact arithmetic and without the
//! producer's solver or enclosure routines:
//! - the vehicle: physically meaningful, its digest ([`vehicle_digest`]) the one stated;
//! - the rational rotation: the one rebuilt from `θ`;
//! - every LP claim ([`verify_lp`]): optimality (`x` satisfies every row, `y_le ⪰ 0`,
//!   `A_eqᵀ y_eq + A_leᵀ y_le = c`, `cᵀx = bᵀy`, the stated value `cᵀx`) or infeasibility
//!   (Farkas: `Aᵀy = 0`, `y_le ⪰ 0`, `bᵀy < 0`);
//! - the enclosures: `sin` by its own alternating Taylor sum (first omitted term as the
//!   error), `√` by `lo² ≤ x ≤ hi²`, each no wider than the format's
//!   [`ENCLOSURE_WIDTH_BITS`] (so a verdict cannot be weakened by a loose enclosure); the
//!   tolerance of `eq:armAngleComp` must be the format's ([`design_angle_tolerance`]);
//! - every derived number (the sides of each inequality, `κ⁺ m_Σ g`, `m_Σ g / 2`, `W`'s sign
//!   pattern) recomputed and compared exactly, every verdict recomputed from them;
//! - the aggregate bound: `W M = G` exactly, its equal magnitudes, and a counterexample
//!   exactly when the format requires one ([`AggregateShape`]), with every row `⪰ 0` and the
//!   aggregate `< 0`.
//!
//! [`check_certificate_text`] never panics: every input is either a [`Report`] of what was
//! verified or a [`CheckError`] saying why not.

use std::io::Read;
use std::path::Path;

use num_bigint::BigInt;
use num_traits::{Signed, Zero};
use serde_json::Value;

use super::claims::Claim;
use super::design::{
    design_angle_tolerance, force_model_from_name, AggregateShape, ArmAngleEnclosures,
    ArmAngleSides, ANGLE_CONDITION, ARM_ANGLE_CONFIGURATIONS, DESIGN_ANGLE, FORMAT,
    THRUST_CONDITION,
};
use super::document::{
    common_denominator, parse_strict, CheckError, Failure, Fields, Node, MAX_DIGITS,
    MAX_FILE_BYTES, MAX_NAME_CHARS, MAX_VEHICLE_DIGITS,
};
use super::exact_model::{ExactModel, ExactParams, V3};
use super::lp::{Lp, LpCertificate};
use super::rational::{int, to_f64, Enclosure, Vector, Q};
use super::report::{ConfigurationClaims, Report};
use super::vehicle_digest::vehicle_digest;
use crate::configuration::Configuration;
use crate::folding_bounds::ForceModel;

/// An enclosure may be at most `2^−ENCLOSURE_WIDTH_BITS · max(1, |hi|)` wide.
pub const ENCLOSURE_WIDTH_BITS: usize = 224;

/// The top-level fields of a certificate.
const TOP_FIELDS: [&str; 9] = [
    "format",
    "vehicle_name",
    "vehicle_digest",
    "force_model",
    "vehicle",
    "rotation",
    "configurations",
    "arm_angle",
    "aggregate_bound",
];

/// Checks a certificate file: a regular file (a directory, FIFO or device is refused before
/// it is opened for reading), at most [`MAX_FILE_BYTES`] (at most one byte more is read).
pub fn check_certificate_file(path: &Path) -> Result<Report, CheckError> {
    check_certificate_text(&read_certificate_file(path)?)
}

/// The bytes of a certificate file, with the limits of [`check_certificate_file`].
pub fn read_certificate_file(path: &Path) -> Result<Vec<u8>, CheckError> {
    let unreadable = |e: std::io::Error| CheckError::Unreadable(format!("{}: {e}", path.display()));
    let not_regular = |t: std::fs::FileType| {
        CheckError::refused(Failure::new(
            "(file)",
            path.display().to_string(),
            format!("not a regular file ({})", file_kind(t)),
        ))
    };
    let meta = std::fs::metadata(path).map_err(unreadable)?;
    if !meta.is_file() {
        return Err(not_regular(meta.file_type()));
    }
    let file = std::fs::File::open(path).map_err(unreadable)?;
    // The file opened may not be the one looked at (replaced in between): look again.
    let meta = file.metadata().map_err(unreadable)?;
    if !meta.is_file() {
        return Err(not_regular(meta.file_type()));
    }
    let mut bytes = Vec::new();
    file.take(MAX_FILE_BYTES as u64 + 1)
        .read_to_end(&mut bytes)
        .map_err(unreadable)?;
    if bytes.len() > MAX_FILE_BYTES {
        return Err(CheckError::refused(Failure::new(
            "(file)",
            format!("more than {MAX_FILE_BYTES} bytes"),
            format!("larger than the format's limit of {MAX_FILE_BYTES} bytes"),
        )));
    }
    Ok(bytes)
}

fn file_kind(t: std::fs::FileType) -> &'static str {
    #[cfg(unix)]
    {
        use std::os::unix::fs::FileTypeExt;
        if t.is_fifo() {
            return "a FIFO";
        }
        if t.is_char_device() || t.is_block_device() {
            return "a device";
        }
        if t.is_socket() {
            return "a socket";
        }
    }
    if t.is_dir() {
        "a directory"
    } else {
        "not a plain file"
    }
}

/// Checks a certificate given as bytes (the file's contents): the format's limits, strict
/// JSON, then [`check_document`]. Never panics.
pub fn check_certificate_text(bytes: &[u8]) -> Result<Report, CheckError> {
    let doc = parse_strict(bytes).map_err(CheckError::refused)?;
    check_document(&doc)
}

/// Checks a parsed certificate document (see the module documentation). The JSON must have
/// been read without losing duplicate keys ([`parse_strict`]); this function checks every
/// other rule of the format.
pub fn check_document(doc: &Value) -> Result<Report, CheckError> {
    let parsed = Parsed::read(doc).map_err(CheckError::refused)?;
    let mut failures = Vec::new();
    match parsed.verify(&mut failures) {
        Some(report) if failures.is_empty() => Ok(report),
        _ => Err(CheckError::Refused(failures)),
    }
}

/// One LP claim as read.
struct LpEntry {
    path: String,
    configuration: Configuration,
    claim: Claim,
    certificate: LpCertificate,
}

/// The arm-angle section as read.
struct ArmAngleRead {
    enclosures: ArmAngleEnclosures,
    enclosure_paths: Vec<String>,
    per_configuration: Vec<(Configuration, String, StatedSides)>,
}

/// The numbers and verdicts a certificate states for one configuration's arm angle.
struct StatedSides {
    weight_torque: Q,
    lhs: Enclosure,
    half_weight: Q,
    lower_side: Enclosure,
    upper_side: Enclosure,
    verdicts: [(String, String); 3],
}

/// The aggregate section as read.
struct AggregateRead {
    path: String,
    w: Vec<Vec<Q>>,
    equal_magnitudes: bool,
    row_signs: Vec<[i64; 3]>,
    counterexample: Option<Vec<Q>>,
}

/// A certificate after every structural rule was checked (no arithmetic yet but the
/// limits' own).
struct Parsed {
    name: String,
    stated_digest: String,
    params: ExactParams,
    force: ForceModel,
    rotation: (Q, Q),
    lps: Vec<LpEntry>,
    arm_angle: ArmAngleRead,
    aggregate: AggregateRead,
}

impl Parsed {
    fn read(doc: &Value) -> Result<Parsed, Failure> {
        let root = Node::root(doc);
        // The format first: a certificate of another version is named as such.
        if let Some(format) = doc.get("format") {
            if format.as_str() != Some(FORMAT) {
                return Err(Failure::new(
                    "format",
                    super::document::excerpt(format),
                    format!("not {FORMAT:?} (regenerate the certificate with this version)"),
                ));
            }
        }
        let top = root.fields(&TOP_FIELDS)?;
        top.get("format").constant(FORMAT)?;
        let name = read_name(&top.get("vehicle_name"))?;
        let stated_digest = top.get("vehicle_digest").str()?.to_string();
        let force_node = top.get("force_model");
        let force = force_model_from_name(force_node.str()?)
            .ok_or_else(|| force_node.fail("not \"paper\" or \"full_thrust\""))?;
        let params = read_vehicle(&top.get("vehicle"))?;
        let configurations = vehicle_configurations(&params);
        let rotation = {
            let r = top.get("rotation");
            let f = r.fields(&["half_angle_tangent", "angle_error_bound_rad"])?;
            (
                f.get("half_angle_tangent").rational(MAX_DIGITS)?,
                f.get("angle_error_bound_rad").rational(MAX_DIGITS)?,
            )
        };
        let lps = read_configurations(&top.get("configurations"), &configurations)?;
        // Every vehicle has the unfolded configuration (read_vehicle requires its inertia).
        let arm_angle = read_arm_angle(&top.get("arm_angle"), &configurations)?;
        let aggregate = read_aggregate(&top.get("aggregate_bound"))?;
        Ok(Parsed {
            name,
            stated_digest,
            params,
            force,
            rotation,
            lps,
            arm_angle,
            aggregate,
        })
    }

    /// Every statement, in exact arithmetic: the report, or every failure found (a digest
    /// that is not the vehicle's stops the check before any other arithmetic).
    fn verify(self, failures: &mut Vec<Failure>) -> Option<Report> {
        let digest = vehicle_digest(&self.params);
        if self.stated_digest != digest {
            failures.push(Failure::new(
                "vehicle_digest",
                self.stated_digest.clone(),
                format!("not the digest of the certificate's vehicle, {digest}"),
            ));
            return None;
        }
        let model = match ExactModel::new(self.params, self.force) {
            Ok(m) => m,
            Err(e) => {
                failures.push(Failure::new("vehicle", "", format!("no exact model: {e}")));
                return None;
            }
        };
        let model = &model;
        let rot = &model.rotation;
        for (key, stated, rebuilt) in [
            (
                "half_angle_tangent",
                &self.rotation.0,
                &rot.half_angle_tangent,
            ),
            (
                "angle_error_bound_rad",
                &self.rotation.1,
                &rot.angle_error_bound,
            ),
        ] {
            if stated != rebuilt {
                failures.push(Failure::new(
                    format!("rotation.{key}"),
                    approx(stated),
                    format!("differs from the one rebuilt from θ ({})", approx(rebuilt)),
                ));
            }
        }
        let mut configurations: Vec<ConfigurationClaims> = model
            .configurations
            .iter()
            .map(|c| ConfigurationClaims {
                configuration: c.configuration,
                claims: Vec::new(),
            })
            .collect();
        let mut statements = 0;
        for e in &self.lps {
            let Some(c) = model.configuration(e.configuration) else {
                failures.push(Failure::new(e.path.clone(), "", "no such configuration"));
                continue;
            };
            match verify_lp(&e.claim.lp(&model.params, c), &e.certificate) {
                Ok(value) => {
                    statements += 1;
                    if let Some(c) = configurations
                        .iter_mut()
                        .find(|c| c.configuration == e.configuration)
                    {
                        c.claims.push((e.claim, value));
                    }
                }
                Err(why) => failures.push(Failure::new(e.path.clone(), "", why)),
            }
        }
        let arm_angle = verify_arm_angle(&self.arm_angle, model, failures);
        statements += 3 * arm_angle.len();
        let (aggregate, aggregate_statements) = verify_aggregate(&self.aggregate, model, failures);
        statements += aggregate_statements;
        Some(Report {
            vehicle_name: self.name,
            vehicle_digest: digest,
            force_model: model.force_model,
            params: model.params.clone(),
            configurations,
            arm_angle,
            aggregate,
            statements,
        })
    }
}

/// The nearest `f64` of `x` as text (for messages: the exact number may be long).
fn approx(x: &Q) -> String {
    format!("≈ {:e}", to_f64(x))
}

fn read_name(node: &Node) -> Result<String, Failure> {
    let name = node.str()?;
    if name.is_empty() || name.chars().count() > MAX_NAME_CHARS {
        return Err(node.fail(format!("not 1 to {MAX_NAME_CHARS} characters")));
    }
    if name.chars().any(char::is_control) {
        return Err(node.fail("a control character in the name"));
    }
    Ok(name.to_string())
}

/// The vehicle keys, in the canonical order.
const VEHICLE_FIELDS: [&str; 15] = [
    "gravity",
    "arm_mass",
    "body_mass",
    "arm_inertia",
    "propeller_from_arm_com",
    "hinge_from_arm_com",
    "body_com_from_hinge_1",
    "arm_angle",
    "kappa_forward",
    "kappa_reverse",
    "thrust_min",
    "thrust_max",
    "thrust_design_reverse",
    "vehicle_inertia",
    "payload",
];

fn vehicle_number(f: &Fields, key: &str) -> Result<Q, Failure> {
    f.get(key).rational(MAX_VEHICLE_DIGITS)
}

fn vehicle_vector(node: &Node) -> Result<V3, Failure> {
    let a = node.array(3)?;
    Ok([
        a[0].rational(MAX_VEHICLE_DIGITS)?,
        a[1].rational(MAX_VEHICLE_DIGITS)?,
        a[2].rational(MAX_VEHICLE_DIGITS)?,
    ])
}

fn vehicle_matrix(node: &Node) -> Result<[V3; 3], Failure> {
    let a = node.array(3)?;
    Ok([
        vehicle_vector(&a[0])?,
        vehicle_vector(&a[1])?,
        vehicle_vector(&a[2])?,
    ])
}

/// The certificate's vehicle: exactly the parameters of [`ExactParams`], each within
/// [`MAX_VEHICLE_DIGITS`], with the signs the vehicle file's validation requires (positive
/// gravity, masses and `κ`, `f_min < f_des < 0 < f_max`) and an inertia for exactly the
/// configurations the vehicle has (all four, and the payload's with a payload).
fn read_vehicle(node: &Node) -> Result<ExactParams, Failure> {
    let f = node.fields(&VEHICLE_FIELDS)?;
    let payload_node = f.get("payload");
    let payload = if payload_node.is_null() {
        None
    } else {
        let p = payload_node.fields(&["mass", "com_from_body_com"])?;
        let mass = vehicle_number(&p, "mass")?;
        if !mass.is_positive() {
            return Err(p.get("mass").fail("not positive"));
        }
        Some((mass, vehicle_vector(&p.get("com_from_body_com"))?))
    };
    let configurations: Vec<Configuration> = Configuration::ALL
        .into_iter()
        .filter(|c| !c.holds_payload() || payload.is_some())
        .collect();
    let names: Vec<&str> = configurations.iter().map(|c| c.name()).collect();
    let inertia_node = f.get("vehicle_inertia");
    let inertia = inertia_node.fields(&names)?;
    let mut vehicle_inertia: [Option<[V3; 3]>; 5] = Default::default();
    for (slot, cfg) in vehicle_inertia.iter_mut().zip(Configuration::ALL) {
        if configurations.contains(&cfg) {
            *slot = Some(vehicle_matrix(&inertia.get(cfg.name()))?);
        }
    }
    let p = ExactParams {
        gravity: vehicle_number(&f, "gravity")?,
        arm_mass: vehicle_number(&f, "arm_mass")?,
        body_mass: vehicle_number(&f, "body_mass")?,
        arm_inertia: vehicle_matrix(&f.get("arm_inertia"))?,
        propeller_from_arm_com: vehicle_vector(&f.get("propeller_from_arm_com"))?,
        hinge_from_arm_com: vehicle_vector(&f.get("hinge_from_arm_com"))?,
        body_com_from_hinge_1: vehicle_vector(&f.get("body_com_from_hinge_1"))?,
        arm_angle: vehicle_number(&f, "arm_angle")?,
        kappa_forward: vehicle_number(&f, "kappa_forward")?,
        kappa_reverse: vehicle_number(&f, "kappa_reverse")?,
        thrust_min: vehicle_number(&f, "thrust_min")?,
        thrust_max: vehicle_number(&f, "thrust_max")?,
        thrust_design_reverse: vehicle_number(&f, "thrust_design_reverse")?,
        vehicle_inertia,
        payload,
    };
    for (key, x) in [
        ("gravity", &p.gravity),
        ("arm_mass", &p.arm_mass),
        ("body_mass", &p.body_mass),
        ("kappa_forward", &p.kappa_forward),
        ("kappa_reverse", &p.kappa_reverse),
        ("thrust_max", &p.thrust_max),
    ] {
        if !x.is_positive() {
            return Err(f.get(key).fail("not positive"));
        }
    }
    if !p.thrust_min.is_negative() {
        return Err(f.get("thrust_min").fail("not negative"));
    }
    if !(p.thrust_design_reverse.is_negative() && p.thrust_design_reverse > p.thrust_min) {
        return Err(f
            .get("thrust_design_reverse")
            .fail("not in (thrust_min, 0)"));
    }
    if p.arm_angle.abs() > int(1) {
        return Err(f
            .get("arm_angle")
            .fail("outside [-1, 1] rad, where the enclosures are proven"));
    }
    Ok(p)
}

/// The configurations the vehicle has (as [`ExactModel::new`] builds them): those with an
/// inertia, the payload's only with a payload.
fn vehicle_configurations(p: &ExactParams) -> Vec<Configuration> {
    Configuration::ALL
        .into_iter()
        .zip(&p.vehicle_inertia)
        .filter(|(c, j)| j.is_some() && (!c.holds_payload() || p.payload.is_some()))
        .map(|(c, _)| c)
        .collect()
}

/// Every configuration of the vehicle with exactly its 17 claims, each an LP certificate of
/// the LP's dimensions.
fn read_configurations(
    node: &Node,
    configurations: &[Configuration],
) -> Result<Vec<LpEntry>, Failure> {
    let names: Vec<&str> = configurations.iter().map(|c| c.name()).collect();
    let configs = node.fields(&names)?;
    let claims = Claim::all();
    let keys: Vec<String> = claims.iter().map(Claim::key).collect();
    let key_refs: Vec<&str> = keys.iter().map(String::as_str).collect();
    let mut out = Vec::new();
    for c in configurations {
        let f = configs.get(c.name()).fields(&key_refs)?;
        for (claim, key) in claims.iter().zip(&keys) {
            let cert_node = f.get(key);
            let certificate = read_lp_certificate(&cert_node, claim.dimensions())?;
            out.push(LpEntry {
                path: cert_node.path().to_string(),
                configuration: *c,
                claim: *claim,
                certificate,
            });
        }
    }
    Ok(out)
}

/// An LP certificate with exactly the fields of its status, vectors of the LP's dimensions,
/// and a common denominator within the limits.
fn read_lp_certificate(
    node: &Node,
    (n, m_eq, m_le): (usize, usize, usize),
) -> Result<LpCertificate, Failure> {
    if !node.value().is_object() {
        return Err(node.fail("not an LP certificate (an object)"));
    }
    let status = node.child("status").ok_or_else(|| {
        Failure::new(
            format!("{}.status", node.path()),
            "",
            "missing (the format requires it)",
        )
    })?;
    let certificate = match status.value().as_str() {
        Some("optimal") => {
            let f = node.fields(&["status", "value", "x", "y_eq", "y_le"])?;
            LpCertificate::Optimal {
                value: f.get("value").rational(MAX_DIGITS)?,
                x: f.get("x").rationals(n)?,
                y_eq: f.get("y_eq").rationals(m_eq)?,
                y_le: f.get("y_le").rationals(m_le)?,
            }
        }
        Some("infeasible") => {
            let f = node.fields(&["status", "y_eq", "y_le"])?;
            LpCertificate::Infeasible {
                y_eq: f.get("y_eq").rationals(m_eq)?,
                y_le: f.get("y_le").rationals(m_le)?,
            }
        }
        _ => return Err(status.fail("not \"optimal\" or \"infeasible\"")),
    };
    let group: Vec<&Q> = match &certificate {
        LpCertificate::Optimal {
            value,
            x,
            y_eq,
            y_le,
        } => std::iter::once(value)
            .chain(x)
            .chain(y_eq)
            .chain(y_le)
            .collect(),
        LpCertificate::Infeasible { y_eq, y_le } => y_eq.iter().chain(y_le).collect(),
    };
    common_denominator(node, &group)?;
    Ok(certificate)
}

fn read_arm_angle(node: &Node, configurations: &[Configuration]) -> Result<ArmAngleRead, Failure> {
    let f = node.fields(&[
        "sin_theta",
        "sin_theta_minus",
        "sin_theta_plus",
        "half_tenth_degree_lo",
        "sqrt2",
        "adjacent_distances",
        "configurations",
    ])?;
    let tolerance = f.get("half_tenth_degree_lo");
    if tolerance.rational(MAX_DIGITS)? != design_angle_tolerance() {
        return Err(tolerance.fail(
            "not the format's tolerance π_lo/3600 of eq:armAngleComp (a tolerance in the file \
             is not believed)",
        ));
    }
    let enclosure = |n: &Node| n.enclosure().map(|(lo, hi)| Enclosure { lo, hi });
    let distance_nodes = f.get("adjacent_distances").array(4)?;
    let mut distances = Vec::with_capacity(4);
    for d in &distance_nodes {
        distances.push(enclosure(d)?);
    }
    let mut enclosure_paths: Vec<String> =
        ["sin_theta", "sin_theta_minus", "sin_theta_plus", "sqrt2"]
            .iter()
            .map(|k| f.get(k).path().to_string())
            .collect();
    enclosure_paths.extend(distance_nodes.iter().map(|d| d.path().to_string()));
    let enclosures = ArmAngleEnclosures {
        sines: [
            enclosure(&f.get("sin_theta"))?,
            enclosure(&f.get("sin_theta_minus"))?,
            enclosure(&f.get("sin_theta_plus"))?,
        ],
        sqrt2: enclosure(&f.get("sqrt2"))?,
        distances: [
            distances[0].clone(),
            distances[1].clone(),
            distances[2].clone(),
            distances[3].clone(),
        ],
    };
    let present: Vec<Configuration> = ARM_ANGLE_CONFIGURATIONS
        .into_iter()
        .filter(|c| configurations.contains(c))
        .collect();
    let names: Vec<&str> = present.iter().map(|c| c.name()).collect();
    let configs = f.get("configurations").fields(&names)?;
    let mut per_configuration = Vec::new();
    for cfg in present {
        let c = configs.get(cfg.name());
        let cf = c.fields(&[
            "weight_torque",
            "angle_condition",
            "thrust_condition",
            "design_angle",
        ])?;
        let angle = cf.get("angle_condition");
        let angle = angle.fields(&["claim", "lhs", "verdict"])?;
        angle.get("claim").constant(ANGLE_CONDITION)?;
        let thrust = cf.get("thrust_condition");
        let thrust = thrust.fields(&["claim", "half_weight", "verdict"])?;
        thrust.get("claim").constant(THRUST_CONDITION)?;
        let design = cf.get("design_angle");
        let design = design.fields(&["claim", "lower_side", "upper_side", "verdict"])?;
        design.get("claim").constant(DESIGN_ANGLE)?;
        let side = |n: Node| -> Result<Enclosure, Failure> {
            let s = n.fields(&["lo", "hi"])?;
            Ok(Enclosure {
                lo: s.get("lo").rational(MAX_DIGITS)?,
                hi: s.get("hi").rational(MAX_DIGITS)?,
            })
        };
        let verdict = |f: &Fields| -> Result<(String, String), Failure> {
            let n = f.get("verdict");
            Ok((n.path().to_string(), n.str()?.to_string()))
        };
        per_configuration.push((
            cfg,
            c.path().to_string(),
            StatedSides {
                weight_torque: cf.get("weight_torque").rational(MAX_DIGITS)?,
                lhs: side(angle.get("lhs"))?,
                half_weight: thrust.get("half_weight").rational(MAX_DIGITS)?,
                lower_side: side(design.get("lower_side"))?,
                upper_side: side(design.get("upper_side"))?,
                verdicts: [verdict(&angle)?, verdict(&thrust)?, verdict(&design)?],
            },
        ));
    }
    Ok(ArmAngleRead {
        enclosures,
        enclosure_paths,
        per_configuration,
    })
}

fn read_aggregate(node: &Node) -> Result<AggregateRead, Failure> {
    let f = node.fields(&["w", "equal_magnitudes", "row_signs", "counterexample"])?;
    let w_node = f.get("w");
    let mut w = Vec::with_capacity(4);
    for row in w_node.array(4)? {
        w.push(row.rationals(4)?);
    }
    common_denominator(&w_node, &w.iter().flatten().collect::<Vec<_>>())?;
    let mut row_signs = Vec::with_capacity(4);
    for row in f.get("row_signs").array(4)? {
        let s = row.array(3)?;
        row_signs.push([s[0].sign()?, s[1].sign()?, s[2].sign()?]);
    }
    let v_node = f.get("counterexample");
    let counterexample = if v_node.is_null() {
        None
    } else {
        let v = v_node.rationals(4)?;
        common_denominator(&v_node, &v.iter().collect::<Vec<_>>())?;
        Some(v)
    };
    Ok(AggregateRead {
        path: node.path().to_string(),
        w,
        equal_magnitudes: f.get("equal_magnitudes").bool()?,
        row_signs,
        counterexample,
    })
}

fn dot(a: &[Q], b: &[Q]) -> Q {
    a.iter().zip(b).fold(Q::zero(), |s, (x, y)| s + x * y)
}

/// `Σ aᵢ bᵢ − c` as one fraction `num/den` (`den > 0`), accumulated without reducing: the
/// checker's sums, where a gcd after every term costs more than the products.
#[derive(Clone)]
struct Sum {
    num: BigInt,
    den: BigInt,
}

impl Sum {
    fn of(c: &Q) -> Sum {
        Sum {
            num: -c.numer(),
            den: c.denom().clone(),
        }
    }

    fn add_product(&mut self, a: &Q, b: &Q) {
        if a.is_zero() || b.is_zero() {
            return;
        }
        let d = a.denom() * b.denom();
        let p = a.numer() * b.numer();
        if d == self.den {
            self.num += p;
        } else {
            self.num = &self.num * &d + p * &self.den;
            self.den *= d;
        }
    }

    /// `Σ aᵢ bᵢ − c` over `a`, `b`.
    fn residual(a: &[Q], b: &[Q], c: &Q) -> Sum {
        let mut s = Sum::of(c);
        for (x, y) in a.iter().zip(b) {
            s.add_product(x, y);
        }
        s
    }

    fn value(&self) -> Q {
        Q::new(self.num.clone(), self.den.clone())
    }
}

/// Verifies one LP certificate against `lp`: `Ok(value)` (the optimum, or `None` when the
/// certificate proves infeasibility) or every reason it fails. Every quantity is computed
/// whatever the others show, so the work does not depend on where a forgery errs.
pub fn verify_lp(lp: &Lp, cert: &LpCertificate) -> Result<Option<Q>, String> {
    let n = lp.objective.len();
    let (y_eq, y_le) = match cert {
        LpCertificate::Optimal { y_eq, y_le, .. } | LpCertificate::Infeasible { y_eq, y_le } => {
            (y_eq, y_le)
        }
    };
    if y_eq.len() != lp.equalities.len()
        || y_le.len() != lp.inequalities.len()
        || lp
            .equalities
            .iter()
            .chain(&lp.inequalities)
            .any(|(a, _)| a.len() != n)
    {
        return Err("multiplier count differs from the LP's rows".into());
    }
    let mut why: Vec<String> = Vec::new();
    if let Some(k) = y_le.iter().position(|y| y.is_negative()) {
        why.push(format!(
            "inequality multiplier {k} is negative ({}): y_le ⪰ 0 fails",
            approx(&y_le[k])
        ));
    }
    let rows: Vec<(&(Vector, Q), &Q)> = lp
        .equalities
        .iter()
        .zip(y_eq)
        .chain(lp.inequalities.iter().zip(y_le))
        .collect();
    // Aᵀy − c (optimality) or Aᵀy (Farkas), column by column, and bᵀy.
    let zero = Q::zero();
    let objective = match cert {
        LpCertificate::Optimal { .. } => lp.objective.iter().collect::<Vec<_>>(),
        LpCertificate::Infeasible { .. } => vec![&zero; n],
    };
    let aty_minus_c: Vec<Sum> = (0..n)
        .map(|j| {
            let mut s = Sum::of(objective[j]);
            for ((a, _), y) in &rows {
                s.add_product(&a[j], y);
            }
            s
        })
        .collect();
    let mut by = Sum::of(&zero);
    for ((_, b), y) in &rows {
        by.add_product(b, y);
    }
    let columns_hold = aty_minus_c.iter().all(|s| s.num.is_zero());
    match cert {
        LpCertificate::Optimal { value, x, .. } => {
            if x.len() != n {
                return Err("wrong number of variables".into());
            }
            for (k, (a, b)) in lp.equalities.iter().enumerate() {
                let r = Sum::residual(a, x, b);
                if !r.num.is_zero() {
                    why.push(format!(
                        "equality {k} does not hold at x (a·x − b {})",
                        approx(&r.value())
                    ));
                }
            }
            for (k, (a, b)) in lp.inequalities.iter().enumerate() {
                let r = Sum::residual(a, x, b);
                if r.num.is_positive() {
                    why.push(format!(
                        "inequality {k} is violated at x (a·x − b {})",
                        approx(&r.value())
                    ));
                }
            }
            if !columns_hold {
                why.push("the multipliers do not reproduce the objective (Aᵀy ≠ c)".into());
            }
            let cx = dot(&lp.objective, x);
            let by = by.value();
            if cx != by {
                why.push(format!("duality gap: cᵀx − bᵀy {}", approx(&(&cx - &by))));
            }
            if *value != cx {
                why.push(format!(
                    "the stated optimum {} is not cᵀx {}",
                    approx(value),
                    approx(&cx)
                ));
            }
            if why.is_empty() {
                Ok(Some(cx))
            } else {
                Err(why.join("; "))
            }
        }
        LpCertificate::Infeasible { .. } => {
            if !columns_hold {
                why.push("Farkas: Aᵀy ≠ 0".into());
            }
            if !by.num.is_negative() {
                why.push(format!(
                    "Farkas: bᵀy {} is not negative",
                    approx(&by.value())
                ));
            }
            if why.is_empty() {
                Ok(None)
            } else {
                Err(why.join("; "))
            }
        }
    }
}

/// Terms of the checker's sine sum.
const SINE_TERMS: u32 = 45;

/// Whether `[lo, hi]` contains `sin x` (`|x| ≤ 2`), by the checker's own alternating Taylor
/// sum `S = Σ_{k<K} (−1)^k x^{2k+1}/(2k+1)!` (`K` = 45) with the first omitted term
/// `E = |x|^{2K+1}/(2K+1)!` as the error (the terms decrease for `|x| ≤ 2`): `lo ≤ S − E` and
/// `S + E ≤ hi`. In integers over the common denominator `D = q^{2K+1} (2K+1)!` of
/// `x = p/q`, with no reduction on the way.
fn sine_contained(x: &Q, e: &Enclosure) -> bool {
    if x.abs() > int(2) {
        return false;
    }
    let (p, q) = (x.numer(), x.denom());
    let k_max = SINE_TERMS as usize;
    let p2 = p * p;
    let q2 = q * q;
    // p^{2k+1}, q^{2k}, F_k = (2K+1)!/(2k+1)!, k = 0..=K.
    let mut p_pow = vec![p.clone()];
    let mut q_pow = vec![BigInt::from(1)];
    for k in 0..k_max {
        p_pow.push(&p_pow[k] * &p2);
        q_pow.push(&q_pow[k] * &q2);
    }
    let mut f = vec![BigInt::from(1); k_max + 1];
    for k in (0..k_max).rev() {
        f[k] = &f[k + 1] * BigInt::from((2 * k + 2) * (2 * k + 3));
    }
    let mut sum = BigInt::from(0);
    for k in 0..k_max {
        let t = &p_pow[k] * &q_pow[k_max - k] * &f[k];
        if k % 2 == 0 {
            sum += t;
        } else {
            sum -= t;
        }
    }
    let err = p_pow[k_max].abs();
    let d = &q_pow[k_max] * q * &f[0];
    // lo ≤ (S − E)/D and (S + E)/D ≤ hi, denominators positive.
    e.lo.numer() * &d <= (&sum - &err) * e.lo.denom()
        && (&sum + &err) * e.hi.denom() <= e.hi.numer() * &d
}

/// Whether `[lo, hi]` contains `√x` (`x ≥ 0`).
fn root_contained(x: &Q, e: &Enclosure) -> bool {
    !x.is_negative()
        && !e.hi.is_negative()
        && &e.hi * &e.hi >= *x
        && (!e.lo.is_positive() || &e.lo * &e.lo <= *x)
}

/// Whether `e` is within the format's width, `2^−224 · max(1, |hi|)`.
fn narrow_enough(e: &Enclosure) -> bool {
    let scale = if e.hi.abs() > int(1) {
        e.hi.abs()
    } else {
        int(1)
    };
    let unit = Q::new(
        1.into(),
        num_bigint::BigInt::from(1) << ENCLOSURE_WIDTH_BITS,
    );
    e.width() <= scale * unit
}

fn verify_arm_angle(
    a: &ArmAngleRead,
    model: &ExactModel,
    failures: &mut Vec<Failure>,
) -> Vec<(Configuration, ArmAngleSides)> {
    let p = &model.params;
    let theta = &p.arm_angle;
    let tol = design_angle_tolerance();
    let e = &a.enclosures;
    let mut fail = |path: &str, e: &Enclosure, why: &str| {
        failures.push(Failure::new(
            path,
            format!("[{}, {}]", approx(&e.lo), approx(&e.hi)),
            why,
        ));
    };
    let sine_args = [theta.clone(), theta - &tol, theta + &tol];
    for ((x, s), path) in sine_args.iter().zip(&e.sines).zip(&a.enclosure_paths) {
        if !sine_contained(x, s) {
            fail(path, s, "does not enclose the sine");
        }
    }
    if !root_contained(&int(2), &e.sqrt2) {
        fail(&a.enclosure_paths[3], &e.sqrt2, "does not enclose √2");
    }
    if let Some(u) = model.configuration(Configuration::Unfolded) {
        let pr = &u.propeller_from_body_com;
        for i in 0..4 {
            let (pa, pb) = (&pr[i], &pr[(i + 1) % 4]);
            let dx = &pa[0] - &pb[0];
            let dy = &pa[1] - &pb[1];
            let sq = &dx * &dx + &dy * &dy;
            if !root_contained(&sq, &e.distances[i]) {
                fail(
                    &a.enclosure_paths[4 + i],
                    &e.distances[i],
                    "does not enclose the distance of adjacent unfolded propellers",
                );
            }
        }
    }
    let all: Vec<&Enclosure> = e
        .sines
        .iter()
        .chain([&e.sqrt2])
        .chain(&e.distances)
        .collect();
    for (s, path) in all.into_iter().zip(&a.enclosure_paths) {
        if !narrow_enough(s) {
            fail(
                path,
                s,
                "wider than the format's 2^-224 · max(1, |hi|): a loose enclosure could hide a verdict",
            );
        }
    }
    let mut out = Vec::new();
    for (cfg, path, stated) in &a.per_configuration {
        let Some(c) = model.configuration(*cfg) else {
            continue;
        };
        let sides = e.sides(p, c);
        let numbers: [(&str, bool, String); 5] = [
            (
                "weight_torque",
                stated.weight_torque == sides.weight_torque,
                approx(&stated.weight_torque),
            ),
            (
                "angle_condition.lhs",
                stated.lhs == sides.lhs,
                approx(&stated.lhs.lo),
            ),
            (
                "thrust_condition.half_weight",
                stated.half_weight == sides.half_weight,
                approx(&stated.half_weight),
            ),
            (
                "design_angle.lower_side",
                stated.lower_side == sides.lower_side,
                approx(&stated.lower_side.lo),
            ),
            (
                "design_angle.upper_side",
                stated.upper_side == sides.upper_side,
                approx(&stated.upper_side.lo),
            ),
        ];
        for (key, same, found) in numbers {
            if !same {
                failures.push(Failure::new(
                    format!("{path}.{key}"),
                    found,
                    "differs from the value recomputed from the vehicle and the enclosures",
                ));
            }
        }
        let want = [
            sides.angle_condition,
            sides.thrust_condition,
            sides.design_angle,
        ];
        for ((vpath, got), want) in stated.verdicts.iter().zip(want) {
            if got != want.name() {
                failures.push(Failure::new(
                    vpath.clone(),
                    format!("{got:?}"),
                    format!("the check gives {:?}", want.name()),
                ));
            }
        }
        out.push((*cfg, sides));
    }
    out
}

fn verify_aggregate(
    a: &AggregateRead,
    model: &ExactModel,
    failures: &mut Vec<Failure>,
) -> (Option<super::report::AggregateFinding>, usize) {
    let Some(c) = model.configuration(Configuration::Unfolded) else {
        failures.push(Failure::new("vehicle", "", "no unfolded configuration"));
        return (None, 0);
    };
    let w = &a.w;
    let wm_is_g = (0..4).all(|i| {
        (0..4).all(|j| {
            let s = (0..4).fold(Q::zero(), |s, k| s + &w[i][k] * &c.mixer[k][j]);
            s == c.folding[i][j]
        })
    });
    if !wm_is_g {
        failures.push(Failure::new(
            format!("{}.w", a.path),
            "",
            "W M ≠ G (W is not G M⁻¹ of the unfolded configuration)",
        ));
        return (None, 0);
    }
    let shape = AggregateShape::of(w);
    if a.equal_magnitudes != shape.equal_magnitudes {
        failures.push(Failure::new(
            format!("{}.equal_magnitudes", a.path),
            a.equal_magnitudes.to_string(),
            format!("W's rows give {}", shape.equal_magnitudes),
        ));
    }
    if a.row_signs != shape.row_signs {
        failures.push(Failure::new(
            format!("{}.row_signs", a.path),
            "",
            format!("W's signs are {:?}", shape.row_signs),
        ));
    }
    let mut statements = usize::from(shape.equal_magnitudes);
    let path = format!("{}.counterexample", a.path);
    match (
        &a.counterexample,
        shape.counterexample(w, &c.weight(&model.params)),
    ) {
        (Some(_), None) => failures.push(Failure::new(
            path,
            "",
            "the format has no counterexample for this W (null expected): an invented claim",
        )),
        (None, Some(_)) => failures.push(Failure::new(
            path,
            "null",
            "missing: W has equal magnitudes and a sign pattern no row opposes",
        )),
        (Some(v), Some(format_v)) => {
            // The statement: every row ≥ 0 and the aggregate < 0 at v.
            let rows_hold = w.iter().all(|row| !dot(row, v).is_negative());
            let cf = &w[0][0];
            let aggregate =
                cf * &v[0] - (1..4).fold(Q::zero(), |s, k| s + w[0][k].abs() * v[k].abs());
            if !(rows_hold && aggregate.is_negative()) {
                failures.push(Failure::new(
                    path,
                    "",
                    "not a counterexample (every row ≥ 0 with the aggregate < 0)",
                ));
            } else if *v != format_v {
                failures.push(Failure::new(
                    path,
                    "",
                    "not the format's counterexample (m g, ε p_k / c_k), ε = c_f m g / 2",
                ));
            } else {
                statements += 1;
            }
        }
        (None, None) => {}
    }
    let finding = super::report::AggregateFinding {
        implies_per_arm_rows: shape.equal_magnitudes,
        converse_counterexample: a.counterexample.clone(),
    };
    (Some(finding), statements)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::certificate::rational::{parse_decimal, sin_cos_enclosure};

    fn q(s: &str) -> Q {
        parse_decimal(s).unwrap()
    }

    #[test]
    fn the_checkers_sine_sum_contains_only_enclosures_of_the_sine() {
        for x in ["0.20717058", "-0.2", "0", "1", "-1.0009", "2"] {
            let x = q(x);
            // The producer's enclosure (40 terms, rounded outward) contains the checker's.
            let (s, _) = sin_cos_enclosure(&x, 40).unwrap();
            let s = s.rounded_outward(256);
            assert!(sine_contained(&x, &s), "{x}");
            // Moved by more than its width, or narrowed past the sine, it is refused.
            let w = s.width() + q("0.0000000000000000000000000000000000000001");
            let above = Enclosure {
                lo: &s.lo + &w,
                hi: &s.hi + &w,
            };
            assert!(!sine_contained(&x, &above), "{x}");
            let mid = s.mid();
            assert!(
                x.is_zero()
                    || !sine_contained(
                        &x,
                        &Enclosure {
                            lo: mid.clone(),
                            hi: mid
                        }
                    )
            );
        }
        assert!(!sine_contained(&q("2.1"), &Enclosure::point(q("0.86"))));
    }

    #[test]
    fn square_roots_are_checked_by_squaring() {
        let e = |lo: &str, hi: &str| Enclosure {
            lo: q(lo),
            hi: q(hi),
        };
        assert!(root_contained(&int(2), &e("1.414", "1.415")));
        assert!(!root_contained(&int(2), &e("1.415", "1.416")));
        assert!(!root_contained(&int(2), &e("1.413", "1.414")));
        assert!(root_contained(&int(2), &e("-1", "1.5")));
        assert!(!root_contained(&int(-1), &e("-1", "1.5")));
    }
}
