//! One line of `hinged-quad allocate`'s input: a request `v = (f_Σ, τ)` for the allocators as
//! JSON, `{"f_sigma": N, "tau": [x, y, z]}`, with an optional `"omega": [x, y, z]` (the body
//! rate for the exact folding bound's `c(ω)`). Host only (`std`).
//!
//! Frames: `τ` (N m) and `ω` (rad/s) in the body frame `B`; `f_Σ` in N along `z_B`.

use nalgebra::{Vector3, Vector4};

/// A parsed request line.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct AllocationRequest {
    /// `(f_Σ, τ_x, τ_y, τ_z)`, N and N m, frame `B`.
    pub wrench: Vector4<f64>,
    /// `ω`, rad/s, frame `B` (zero when the line has none).
    pub omega: Vector3<f64>,
}

/// `[x, y, z]` of numbers at `key`.
fn three(
    obj: &serde_json::Map<String, serde_json::Value>,
    key: &str,
) -> Result<Option<[f64; 3]>, String> {
    let Some(value) = obj.get(key) else {
        return Ok(None);
    };
    let a = value
        .as_array()
        .filter(|a| a.len() == 3)
        .ok_or_else(|| format!("{key} = {value}: expected [x, y, z]"))?;
    let mut out = [0.0; 3];
    for (k, (slot, x)) in out.iter_mut().zip(a).enumerate() {
        *slot = x
            .as_f64()
            .ok_or_else(|| format!("{key}[{k}] = {x}: not a number"))?;
    }
    Ok(Some(out))
}

/// Parses one request line: a JSON object with exactly the keys `f_sigma` (a number), `tau`
/// (three numbers) and optionally `omega` (three numbers). The error says what was wrong
/// (`unknown field "x"`, `tau = [1]: expected [x, y, z]`, `not JSON: …`).
///
/// An entry point for fuzzing: any text gives `Ok` or an `Err`, never a panic. Any finite
/// request is accepted (JSON has no NaN or infinity): the allocators answer every request,
/// however large.
pub fn parse_request_line(line: &str) -> Result<AllocationRequest, String> {
    let v: serde_json::Value = serde_json::from_str(line).map_err(|e| format!("not JSON: {e}"))?;
    let obj = v
        .as_object()
        .ok_or("expected an object {\"f_sigma\": .., \"tau\": [x, y, z]}")?;
    if let Some(key) = obj
        .keys()
        .find(|k| !matches!(k.as_str(), "f_sigma" | "tau" | "omega"))
    {
        return Err(format!("unknown field {key:?}"));
    }
    let f = obj.get("f_sigma").ok_or("missing field \"f_sigma\"")?;
    let f = f
        .as_f64()
        .ok_or_else(|| format!("f_sigma = {f}: not a number"))?;
    let tau = three(obj, "tau")?.ok_or("missing field \"tau\"")?;
    let omega = three(obj, "omega")?.unwrap_or([0.0; 3]);
    Ok(AllocationRequest {
        wrench: Vector4::new(f, tau[0], tau[1], tau[2]),
        omega: Vector3::from(omega),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_request_line_parses_and_every_mistake_is_named() {
        let r = parse_request_line(r#"{"f_sigma": 6.12, "tau": [0, 0, 0.1], "omega": [1, 2, 3]}"#)
            .unwrap();
        assert_eq!(r.wrench, Vector4::new(6.12, 0.0, 0.0, 0.1));
        assert_eq!(r.omega, Vector3::new(1.0, 2.0, 3.0));
        let r = parse_request_line(r#"{"f_sigma": 1, "tau": [0, 0, 0]}"#).unwrap();
        assert_eq!(r.omega, Vector3::zeros());
        for (line, needle) in [
            ("", "not JSON"),
            ("[1, 2]", "expected an object"),
            (r#"{"tau": [0, 0, 0]}"#, "missing field \"f_sigma\""),
            (r#"{"f_sigma": 1}"#, "missing field \"tau\""),
            (r#"{"f_sigma": "a", "tau": [0, 0, 0]}"#, "f_sigma = \"a\""),
            (r#"{"f_sigma": 1, "tau": [0, 0]}"#, "tau = [0,0]"),
            (r#"{"f_sigma": 1, "tau": [0, 0, null]}"#, "tau[2] = null"),
            (
                r#"{"f_sigma": 1, "tau": [0, 0, 0], "w": 1}"#,
                "unknown field \"w\"",
            ),
        ] {
            let e = parse_request_line(line).unwrap_err();
            assert!(e.contains(needle), "{line}: {e}");
        }
    }
}
