//! The canonical vehicle and its digest: what binds a certificate to a vehicle.
//!
//! The **canonical text** of the exact parameters ([`ExactParams`], the fields the claims
//! depend on — nothing else of the vehicle file: not its name, the attitude costs or the
//! transition times) is, in this order, one line per field, each ended by `\n`:
//!
//! ```text
//! hinged-quad canonical vehicle v1
//! gravity G
//! arm_mass M
//! body_mass M
//! arm_inertia J11 J12 J13 J21 J22 J23 J31 J32 J33
//! propeller_from_arm_com X Y Z
//! hinge_from_arm_com X Y Z
//! body_com_from_hinge_1 X Y Z
//! arm_angle T
//! kappa_forward K
//! kappa_reverse K
//! thrust_min F
//! thrust_max F
//! thrust_design_reverse F
//! vehicle_inertia.unfolded J11 ... J33          (then two_arms_folded_24, two_arms_folded_13,
//! ...                                             four_arms_folded, two_arms_folded_24_payload;
//!                                                 "none" for a configuration the vehicle lacks)
//! payload none | payload MASS X Y Z
//! ```
//!
//! with single spaces between the values, and each value the exact rational in lowest terms
//! as `p` or `p/q` (`q > 1`): the file's decimals exactly (`0.067` is `67/1000`), never a
//! float's formatting. The **digest** is `sha256:` and the lowercase hexadecimal SHA-256
//! (FIPS 180-4; the `sha2` crate) of the text's UTF-8 bytes.

use sha2::{Digest, Sha256};

use super::exact_model::{ExactParams, V3};
use super::rational::to_text;
use crate::configuration::Configuration;

/// The first line of the canonical text (its version).
pub const CANONICAL_HEADER: &str = "hinged-quad canonical vehicle v1";

/// The canonical text of `p` (see the module documentation).
pub fn canonical_text(p: &ExactParams) -> String {
    let mut out = String::new();
    let mut line = |key: &str, values: Vec<String>| {
        out.push_str(key);
        for v in values {
            out.push(' ');
            out.push_str(&v);
        }
        out.push('\n');
    };
    let one = |x| vec![to_text(x)];
    let v3 = |v: &V3| v.iter().map(to_text).collect::<Vec<_>>();
    let m33 = |m: &[V3; 3]| m.iter().flat_map(v3).collect::<Vec<_>>();
    line(CANONICAL_HEADER, vec![]);
    line("gravity", one(&p.gravity));
    line("arm_mass", one(&p.arm_mass));
    line("body_mass", one(&p.body_mass));
    line("arm_inertia", m33(&p.arm_inertia));
    line("propeller_from_arm_com", v3(&p.propeller_from_arm_com));
    line("hinge_from_arm_com", v3(&p.hinge_from_arm_com));
    line("body_com_from_hinge_1", v3(&p.body_com_from_hinge_1));
    line("arm_angle", one(&p.arm_angle));
    line("kappa_forward", one(&p.kappa_forward));
    line("kappa_reverse", one(&p.kappa_reverse));
    line("thrust_min", one(&p.thrust_min));
    line("thrust_max", one(&p.thrust_max));
    line("thrust_design_reverse", one(&p.thrust_design_reverse));
    for (cfg, j) in Configuration::ALL.into_iter().zip(&p.vehicle_inertia) {
        let values = j.as_ref().map_or_else(|| vec!["none".into()], m33);
        line(&format!("vehicle_inertia.{}", cfg.name()), values);
    }
    match &p.payload {
        None => line("payload", vec!["none".into()]),
        Some((m, d)) => line("payload", [vec![to_text(m)], v3(d)].concat()),
    }
    out
}

/// `sha256:` and the hex SHA-256 of [`canonical_text`].
pub fn vehicle_digest(p: &ExactParams) -> String {
    let hash = Sha256::digest(canonical_text(p).as_bytes());
    let hex: String = hash.iter().map(|b| format!("{b:02x}")).collect();
    format!("sha256:{hex}")
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::VehicleParams;

    fn experimental() -> ExactParams {
        ExactParams::from_params(&VehicleParams::experimental()).unwrap()
    }

    #[test]
    fn the_hash_is_sha_256() {
        // FIPS 180-4's example "abc".
        let hex: String = Sha256::digest(b"abc")
            .iter()
            .map(|b| format!("{b:02x}"))
            .collect();
        assert_eq!(
            hex,
            "ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad"
        );
    }

    #[test]
    fn the_canonical_text_holds_the_files_decimals_exactly() {
        let text = canonical_text(&experimental());
        let lines: Vec<&str> = text.lines().collect();
        assert_eq!(lines[0], CANONICAL_HEADER);
        assert_eq!(lines[1], "gravity 981/100");
        assert_eq!(lines[2], "arm_mass 67/1000");
        assert_eq!(lines[8], "arm_angle 10358529/50000000");
        assert_eq!(lines[12], "thrust_max 39/5");
        assert_eq!(
            lines[17],
            "vehicle_inertia.four_arms_folded 353/100000 0 0 0 237/100000 0 0 0 11/3125"
        );
        assert_eq!(lines[19], "payload 83/1000 0 0 -157/1000");
        assert_eq!(lines.len(), 20);
        assert!(text.ends_with('\n'));
    }

    #[test]
    fn every_parameter_changes_the_digest() {
        let base = experimental();
        let d = vehicle_digest(&base);
        assert!(d.starts_with("sha256:") && d.len() == 7 + 64, "{d}");
        let mut variants: Vec<ExactParams> = Vec::new();
        let tweak = |f: &dyn Fn(&mut ExactParams)| {
            let mut p = base.clone();
            f(&mut p);
            p
        };
        let tenth = crate::certificate::rational::int(1) / crate::certificate::rational::int(10);
        variants.push(tweak(&|p| {
            p.thrust_max *= crate::certificate::rational::int(10)
        }));
        variants.push(tweak(&|p| p.gravity += &tenth));
        variants.push(tweak(&|p| p.arm_inertia[2][1] += &tenth));
        variants.push(tweak(&|p| p.vehicle_inertia[1] = None));
        variants.push(tweak(&|p| p.payload = None));
        variants.push(tweak(&|p| {
            if let Some((_, d)) = p.payload.as_mut() {
                d[2] += &tenth;
            }
        }));
        variants.push(tweak(&|p| p.arm_angle = -p.arm_angle.clone()));
        for (k, v) in variants.iter().enumerate() {
            assert_ne!(vehicle_digest(v), d, "variant {k}");
        }
    }
}
