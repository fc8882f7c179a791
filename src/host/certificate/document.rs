//! The certificate document as the checker reads it: the format's limits, strict JSON (a
//! duplicate key is an error, nesting is bounded), and a reader that names the field, the
//! value and the reason of every refusal.
//!
//! **Limits** (format v2; each bounds the checker's work, see `proofs/README.md` for the
//! measured worst case):
//! - the file: at most [`MAX_FILE_BYTES`] bytes, a regular file, UTF-8;
//! - nesting: at most [`MAX_DEPTH`] levels of arrays and objects;
//! - every number is a string `"p"` or `"p/q"` in lowest terms (`q > 1`, no sign but a
//!   leading `-` on `p ≠ 0`, no leading zeros): the canonical text, so one value has one
//!   spelling. `p` and `q` have at most [`MAX_DIGITS`] decimal digits each, the vehicle's
//!   at most [`MAX_VEHICLE_DIGITS`];
//! - the numbers of one group (one LP certificate, `W`, the counterexample) have a common
//!   denominator (their least common multiple) of at most [`MAX_DIGITS`] digits: sums of
//!   products of them then stay within a few times that, whatever the file says;
//! - an enclosure's ends are dyadic, with denominators at most `2^`[`ENCLOSURE_BITS`].

use core::cell::RefCell;
use core::fmt;

use num_bigint::BigInt;
use num_integer::Integer;
use num_traits::{One, Zero};
use serde::de::{DeserializeSeed, Error as _, MapAccess, SeqAccess, Visitor};
use serde_json::{Map, Value};

use super::rational::{is_power_of_two, Q};

/// The largest certificate file read, bytes (the experimental vehicle's is about 170 KB).
pub const MAX_FILE_BYTES: usize = 1 << 20;
/// The most decimal digits of a numerator or denominator, and of a group's common
/// denominator.
pub const MAX_DIGITS: usize = 1500;
/// The most decimal digits of a vehicle parameter's numerator or denominator.
pub const MAX_VEHICLE_DIGITS: usize = 40;
/// The deepest nesting of arrays and objects (the format needs 6).
pub const MAX_DEPTH: usize = 8;
/// The longest vehicle name, characters.
pub const MAX_NAME_CHARS: usize = 200;
/// An enclosure's ends are multiples of `2^−ENCLOSURE_BITS`.
pub const ENCLOSURE_BITS: usize = 256;

/// One reason a certificate is refused: where, what was there, and why.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Failure {
    /// The field's path, e.g. `configurations.unfolded.hover_margin.y_le[3]` (`(file)` for the
    /// file itself, `(document)` where JSON itself is malformed).
    pub path: String,
    /// An excerpt of the value found (compact JSON, at most 80 characters; empty when none).
    pub value: String,
    /// Why it is refused.
    pub reason: String,
}

impl Failure {
    /// A failure of the field at `path`.
    pub fn new(
        path: impl Into<String>,
        value: impl Into<String>,
        reason: impl Into<String>,
    ) -> Self {
        Failure {
            path: path.into(),
            value: value.into(),
            reason: reason.into(),
        }
    }
}

impl fmt::Display for Failure {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        if self.value.is_empty() {
            write!(f, "{}: {}", self.path, self.reason)
        } else {
            write!(f, "{}: {} (found {})", self.path, self.reason, self.value)
        }
    }
}

/// Why a certificate was not verified.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum CheckError {
    /// The file could not be read (it does not exist, no permission, an I/O error).
    Unreadable(String),
    /// The certificate is refused, with every reason found (at least one).
    Refused(Vec<Failure>),
}

impl CheckError {
    /// A refusal for one reason.
    pub fn refused(failure: Failure) -> Self {
        CheckError::Refused(vec![failure])
    }
}

impl fmt::Display for CheckError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            CheckError::Unreadable(why) => write!(f, "cannot read the certificate: {why}"),
            CheckError::Refused(failures) => {
                write!(f, "certificate refused ({} reasons)", failures.len())?;
                for x in failures {
                    write!(f, "\n  {x}")?;
                }
                Ok(())
            }
        }
    }
}

impl std::error::Error for CheckError {}

/// Compact JSON of `v`, cut to 80 characters (control characters escaped by JSON itself).
pub fn excerpt(v: &Value) -> String {
    let s = v.to_string();
    if s.chars().count() <= 80 {
        s
    } else {
        let cut: String = s.chars().take(77).collect();
        format!("{cut}...")
    }
}

/// `path` extended by an object key: `.key` for plain keys, `["key"]` (JSON-escaped) else.
fn child_path(path: &str, key: &str) -> String {
    let plain = !key.is_empty()
        && key
            .chars()
            .all(|c| c.is_ascii_alphanumeric() || matches!(c, '_' | '/' | '-'));
    match (path.is_empty(), plain) {
        (true, true) => key.to_string(),
        (false, true) => format!("{path}.{key}"),
        _ => format!("{path}[{}]", Value::String(key.to_string())),
    }
}

/// Reads `bytes` as one JSON document: UTF-8, at most [`MAX_FILE_BYTES`], no duplicate key in
/// any object, at most [`MAX_DEPTH`] levels. The error names where (the path, and the line
/// and column).
pub fn parse_strict(bytes: &[u8]) -> Result<Value, Failure> {
    if bytes.len() > MAX_FILE_BYTES {
        return Err(Failure::new(
            "(file)",
            format!("{} bytes", bytes.len()),
            format!("larger than the format's limit of {MAX_FILE_BYTES} bytes"),
        ));
    }
    if let Err(e) = core::str::from_utf8(bytes) {
        return Err(Failure::new(
            "(file)",
            "",
            format!("not UTF-8 (at byte {})", e.valid_up_to()),
        ));
    }
    let found = RefCell::new(None);
    let mut de = serde_json::Deserializer::from_slice(bytes);
    let parsed = Strict {
        path: String::new(),
        depth: 0,
        found: &found,
    }
    .deserialize(&mut de)
    .and_then(|v| de.end().map(|()| v));
    parsed.map_err(|e| {
        let at = format!("at line {} column {}", e.line(), e.column());
        match found.into_inner() {
            Some(mut f) => {
                f.reason = format!("{} ({at})", f.reason);
                f
            }
            None => Failure::new("(document)", "", format!("not JSON: {e}")),
        }
    })
}

/// The strict reader's state: where it is, how deep, and the first refusal (the path is
/// known here, not in serde's error).
struct Strict<'c> {
    path: String,
    depth: usize,
    found: &'c RefCell<Option<Failure>>,
}

impl Strict<'_> {
    fn refuse<E: serde::de::Error>(&self, value: &str, reason: String) -> E {
        *self.found.borrow_mut() = Some(Failure::new(self.path.clone(), value, reason.clone()));
        E::custom(reason)
    }

    fn deeper<E: serde::de::Error>(&self) -> Result<(), E> {
        if self.depth >= MAX_DEPTH {
            return Err(self.refuse(
                "",
                format!("nested deeper than the format's {MAX_DEPTH} levels"),
            ));
        }
        Ok(())
    }
}

impl<'de> DeserializeSeed<'de> for Strict<'_> {
    type Value = Value;
    fn deserialize<D: serde::Deserializer<'de>>(self, d: D) -> Result<Value, D::Error> {
        d.deserialize_any(self)
    }
}

impl<'de> Visitor<'de> for Strict<'_> {
    type Value = Value;

    fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
        f.write_str("a JSON value")
    }
    fn visit_bool<E>(self, v: bool) -> Result<Value, E> {
        Ok(Value::Bool(v))
    }
    fn visit_i64<E>(self, v: i64) -> Result<Value, E> {
        Ok(Value::from(v))
    }
    fn visit_u64<E>(self, v: u64) -> Result<Value, E> {
        Ok(Value::from(v))
    }
    fn visit_f64<E: serde::de::Error>(self, v: f64) -> Result<Value, E> {
        serde_json::Number::from_f64(v)
            .map(Value::Number)
            .ok_or_else(|| self.refuse("", "a non-finite number".into()))
    }
    fn visit_str<E>(self, v: &str) -> Result<Value, E> {
        Ok(Value::String(v.to_string()))
    }
    fn visit_string<E>(self, v: String) -> Result<Value, E> {
        Ok(Value::String(v))
    }
    fn visit_unit<E>(self) -> Result<Value, E> {
        Ok(Value::Null)
    }
    fn visit_seq<A: SeqAccess<'de>>(self, mut seq: A) -> Result<Value, A::Error> {
        self.deeper()?;
        let mut out = Vec::new();
        loop {
            let seed = Strict {
                path: format!("{}[{}]", self.path, out.len()),
                depth: self.depth + 1,
                found: self.found,
            };
            match seq.next_element_seed(seed)? {
                Some(v) => out.push(v),
                None => return Ok(Value::Array(out)),
            }
        }
    }
    fn visit_map<A: MapAccess<'de>>(self, mut map: A) -> Result<Value, A::Error> {
        self.deeper()?;
        let mut out = Map::new();
        while let Some(key) = map.next_key::<String>()? {
            let path = child_path(&self.path, &key);
            if out.contains_key(&key) {
                *self.found.borrow_mut() = Some(Failure::new(
                    path,
                    "",
                    "a duplicate key (JSON readers disagree on which one counts)",
                ));
                return Err(A::Error::custom("duplicate key"));
            }
            let seed = Strict {
                path,
                depth: self.depth + 1,
                found: self.found,
            };
            let v = map.next_value_seed(seed)?;
            out.insert(key, v);
        }
        Ok(Value::Object(out))
    }
}

/// A value of the document and its path: the typed, limit-checked reads of the checker.
#[derive(Clone)]
pub struct Node<'a> {
    value: &'a Value,
    path: String,
}

/// The fields of an object whose keys were checked to be exactly the expected ones.
pub struct Fields<'a> {
    map: &'a Map<String, Value>,
    path: String,
}

static NULL: Value = Value::Null;

impl<'a> Node<'a> {
    /// The document's root (path `""`).
    pub fn root(value: &'a Value) -> Self {
        Node {
            value,
            path: String::new(),
        }
    }

    /// The value.
    pub fn value(&self) -> &'a Value {
        self.value
    }

    /// The path.
    pub fn path(&self) -> &str {
        &self.path
    }

    /// A failure of this field.
    pub fn fail(&self, reason: impl Into<String>) -> Failure {
        let path = if self.path.is_empty() {
            "(document)"
        } else {
            &self.path
        };
        Failure::new(path, excerpt(self.value), reason)
    }

    /// The field `key` of an object, whatever its other fields (`None` if absent or not an
    /// object).
    pub fn child(&self, key: &str) -> Option<Node<'a>> {
        Some(Node {
            value: self.value.as_object()?.get(key)?,
            path: child_path(&self.path, key),
        })
    }

    /// The object's fields, which must be exactly `keys` (any order): a missing or an
    /// unknown key is refused, naming it.
    pub fn fields(&self, keys: &[&str]) -> Result<Fields<'a>, Failure> {
        let Value::Object(map) = self.value else {
            return Err(self.fail(format!(
                "not an object (the format has the fields {keys:?})"
            )));
        };
        if let Some(k) = keys.iter().find(|k| !map.contains_key(**k)) {
            return Err(Failure::new(
                child_path(&self.path, k),
                "",
                "missing (the format requires it)",
            ));
        }
        if let Some((k, v)) = map.iter().find(|(k, _)| !keys.contains(&k.as_str())) {
            return Err(Failure::new(
                child_path(&self.path, k),
                excerpt(v),
                format!("an unknown field (the format has {keys:?} here)"),
            ));
        }
        Ok(Fields {
            map,
            path: self.path.clone(),
        })
    }

    /// The array's elements, which must be exactly `len`.
    pub fn array(&self, len: usize) -> Result<Vec<Node<'a>>, Failure> {
        match self.value {
            Value::Array(a) if a.len() == len => Ok(a
                .iter()
                .enumerate()
                .map(|(i, value)| Node {
                    value,
                    path: format!("{}[{i}]", self.path),
                })
                .collect()),
            Value::Array(a) => {
                Err(self.fail(format!("{} elements, the format has {len} here", a.len())))
            }
            _ => Err(self.fail(format!("not an array (the format has {len} elements here)"))),
        }
    }

    /// The string.
    pub fn str(&self) -> Result<&'a str, Failure> {
        self.value.as_str().ok_or_else(|| self.fail("not a string"))
    }

    /// The string, which must be `expected` (a constant of the format).
    pub fn constant(&self, expected: &str) -> Result<(), Failure> {
        if self.value.as_str() == Some(expected) {
            Ok(())
        } else {
            Err(self.fail(format!("the format has {expected:?} here")))
        }
    }

    /// The boolean.
    pub fn bool(&self) -> Result<bool, Failure> {
        self.value
            .as_bool()
            .ok_or_else(|| self.fail("not true or false"))
    }

    /// The JSON integer `1` or `-1`.
    pub fn sign(&self) -> Result<i64, Failure> {
        match self.value.as_i64() {
            Some(s @ (1 | -1)) => Ok(s),
            _ => Err(self.fail("not the integer 1 or -1")),
        }
    }

    /// Whether the value is `null`.
    pub fn is_null(&self) -> bool {
        self.value.is_null()
    }

    /// A number in the canonical text, numerator and denominator of at most `max_digits`
    /// digits each.
    pub fn rational(&self, max_digits: usize) -> Result<Q, Failure> {
        let s = self
            .value
            .as_str()
            .ok_or_else(|| self.fail("not a number string \"p\" or \"p/q\""))?;
        parse_canonical(s, max_digits).map_err(|why| self.fail(why))
    }

    /// `len` numbers, each within [`MAX_DIGITS`].
    pub fn rationals(&self, len: usize) -> Result<Vec<Q>, Failure> {
        self.array(len)?
            .iter()
            .map(|n| n.rational(MAX_DIGITS))
            .collect()
    }

    /// An enclosure `{"lo", "hi"}`: dyadic ends (denominators at most `2^ENCLOSURE_BITS`),
    /// `lo ≤ hi`.
    pub fn enclosure(&self) -> Result<(Q, Q), Failure> {
        let f = self.fields(&["lo", "hi"])?;
        let mut ends = Vec::with_capacity(2);
        for key in ["lo", "hi"] {
            let node = f.get(key);
            let end = node.rational(MAX_DIGITS)?;
            let d = end.denom();
            if !is_power_of_two(d) || d.bits() > ENCLOSURE_BITS as u64 + 1 {
                return Err(node.fail(format!(
                    "an enclosure's end must be a multiple of 2^-{ENCLOSURE_BITS}"
                )));
            }
            ends.push(end);
        }
        let hi = ends.pop().unwrap_or_else(Q::zero);
        let lo = ends.pop().unwrap_or_else(Q::zero);
        if lo > hi {
            return Err(self.fail("lo > hi"));
        }
        Ok((lo, hi))
    }
}

impl<'a> Fields<'a> {
    /// The field `key` (one of the expected keys).
    pub fn get(&self, key: &str) -> Node<'a> {
        Node {
            value: self.map.get(key).unwrap_or(&NULL),
            path: child_path(&self.path, key),
        }
    }

    /// The keys present (exactly the expected ones).
    pub fn keys(&self) -> impl Iterator<Item = &'a String> {
        self.map.keys()
    }
}

/// Parses the canonical text of a rational: `0`, `-?[1-9][0-9]*`, or that `/[1-9][0-9]*` with a
/// denominator above 1 and coprime to the numerator; each part at most `max_digits` digits
/// (checked on the text, before any arithmetic).
pub fn parse_canonical(s: &str, max_digits: usize) -> Result<Q, String> {
    let (p, q) = match s.split_once('/') {
        Some((p, q)) => (p, Some(q)),
        None => (s, None),
    };
    let digits = p.strip_prefix('-').unwrap_or(p);
    let bad_int = |t: &str| t.is_empty() || !t.bytes().all(|b| b.is_ascii_digit());
    if bad_int(digits) || q.is_some_and(bad_int) {
        return Err("not a number string \"p\" or \"p/q\" (decimal digits only)".into());
    }
    let longest = digits.len().max(q.map_or(0, str::len));
    if longest > max_digits {
        return Err(format!(
            "{longest} digits, the format allows at most {max_digits}"
        ));
    }
    let leading_zero = |t: &str| t.len() > 1 && t.starts_with('0');
    if leading_zero(digits) || q.is_some_and(leading_zero) || p == "-0" {
        return Err("not canonical: a leading zero or -0".into());
    }
    let numer: BigInt = p.parse().map_err(|_| "not a number".to_string())?;
    let Some(q) = q else {
        return Ok(Q::from_integer(numer));
    };
    let denom: BigInt = q.parse().map_err(|_| "not a number".to_string())?;
    if denom.is_zero() {
        return Err("a zero denominator".into());
    }
    if denom.is_one() {
        return Err("not canonical: the denominator 1 (write the integer)".into());
    }
    if !numer.gcd(&denom).is_one() {
        return Err("not canonical: not in lowest terms".into());
    }
    Ok(Q::new_raw(numer, denom))
}

/// The least common multiple of the denominators of `group`, refused when it has more than
/// [`MAX_DIGITS`] digits (checked as it grows, so the work stays bounded).
pub fn common_denominator(node: &Node, group: &[&Q]) -> Result<BigInt, Failure> {
    // 10^MAX_DIGITS: the first number with MAX_DIGITS + 1 digits.
    let limit = num_traits::pow(BigInt::from(10), MAX_DIGITS);
    let mut l = BigInt::one();
    for x in group {
        l = l.lcm(x.denom());
        if l >= limit {
            return Err(node.fail(format!(
                "the common denominator of these numbers exceeds {MAX_DIGITS} digits"
            )));
        }
    }
    Ok(l)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn canonical_numbers_are_read_and_every_other_spelling_refused() {
        assert_eq!(parse_canonical("0", 5), Ok(Q::zero()));
        assert_eq!(
            parse_canonical("-3/4", 5),
            Ok(Q::new(BigInt::from(-3), BigInt::from(4)))
        );
        for bad in [
            "", "-", "+1", " 1", "1 ", "1.5", "1e3", "01", "-0", "2/4", "3/1", "1/0", "1/-2",
            "1//2", "0x10", "1/", "/2", "-1/02", "١",
        ] {
            assert!(parse_canonical(bad, 5).is_err(), "{bad:?} accepted");
        }
        assert!(parse_canonical("123456", 5)
            .unwrap_err()
            .contains("6 digits"));
        assert!(parse_canonical("1/123456", 5)
            .unwrap_err()
            .contains("6 digits"));
    }

    #[test]
    fn duplicate_keys_and_deep_nesting_are_refused_with_the_path() {
        let f = parse_strict(br#"{"a": {"b": 1, "b": 2}}"#).unwrap_err();
        assert_eq!(f.path, "a.b");
        assert!(
            f.reason.contains("duplicate key") && f.reason.contains("line 1"),
            "{f}"
        );
        let deep = "[".repeat(MAX_DEPTH + 1) + &"]".repeat(MAX_DEPTH + 1);
        let f = parse_strict(deep.as_bytes()).unwrap_err();
        assert!(f.reason.contains("nested deeper"), "{f}");
        assert!(parse_strict(br#"{"a": 1} x"#).is_err());
        assert!(parse_strict(b"\xff").unwrap_err().reason.contains("UTF-8"));
        let v = parse_strict(br#"{"a": [1, "x", null, true]}"#).unwrap();
        assert_eq!(v["a"][1], "x");
        let big = vec![b' '; MAX_FILE_BYTES + 1];
        assert!(parse_strict(&big)
            .unwrap_err()
            .reason
            .contains("larger than"));
    }

    #[test]
    fn fields_must_be_exactly_the_expected_ones() {
        let v: Value = serde_json::from_str(r#"{"a": "1", "b": "2"}"#).unwrap();
        let n = Node::root(&v);
        assert!(n.fields(&["a", "b"]).is_ok());
        let missing = n.fields(&["a", "b", "c"]).err().unwrap();
        assert_eq!(missing.path, "c");
        let unknown = n.fields(&["a"]).err().unwrap();
        assert_eq!(unknown.path, "b");
        assert!(unknown.reason.contains("unknown field"));
    }
}
