//! Exact rational arithmetic for the certificates: the number type, conversions that keep
//! decimal values exact, small dense linear algebra, and rigorous enclosures of the few
//! irrational quantities (`√x`, `sin x`, `cos x`, `π`).
//!
//! Every function here is exact: a result is either the exact rational, or (enclosures) a
//! pair `lo ≤ x ≤ hi` of rationals proven by construction — Newton from above for `√x`
//! (`hi² ≥ x` is checked, `lo = x / hi`), alternating Taylor series with the first omitted
//! term as the bound for `sin` and `cos` (valid for `|x| ≤ 2`, where the terms decrease).

use num_bigint::BigInt;
use num_integer::Integer;
use num_rational::BigRational;
use num_traits::{One, Signed, ToPrimitive, Zero};

/// The exact number type of the certificates.
pub type Q = BigRational;

/// A closed interval `[lo, hi]` of rationals containing an irrational quantity.
#[derive(Clone, Debug, PartialEq)]
pub struct Enclosure {
    /// Lower end.
    pub lo: Q,
    /// Upper end.
    pub hi: Q,
}

impl Enclosure {
    /// `[x, x]`.
    pub fn point(x: Q) -> Self {
        Enclosure {
            lo: x.clone(),
            hi: x,
        }
    }
    /// `hi − lo`.
    pub fn width(&self) -> Q {
        &self.hi - &self.lo
    }
    /// The midpoint.
    pub fn mid(&self) -> Q {
        (&self.lo + &self.hi) / int(2)
    }
    /// The product with another enclosure (interval multiplication).
    pub fn mul(&self, other: &Enclosure) -> Enclosure {
        let c = [
            &self.lo * &other.lo,
            &self.lo * &other.hi,
            &self.hi * &other.lo,
            &self.hi * &other.hi,
        ];
        let lo = c.iter().min().cloned().unwrap_or_else(Q::zero);
        let hi = c.iter().max().cloned().unwrap_or_else(Q::zero);
        Enclosure { lo, hi }
    }
    /// The sum.
    pub fn add(&self, other: &Enclosure) -> Enclosure {
        Enclosure {
            lo: &self.lo + &other.lo,
            hi: &self.hi + &other.hi,
        }
    }
    /// Rounded outward to multiples of `2^−bits` (`lo` down, `hi` up): a shorter enclosure of
    /// the same quantity, `2^−bits` wider at most at each end.
    pub fn rounded_outward(&self, bits: usize) -> Enclosure {
        Enclosure {
            lo: round_down(&self.lo, bits),
            hi: round_up(&self.hi, bits),
        }
    }
    /// Scaled by a rational.
    pub fn scale(&self, k: &Q) -> Enclosure {
        let (a, b) = (&self.lo * k, &self.hi * k);
        if a <= b {
            Enclosure { lo: a, hi: b }
        } else {
            Enclosure { lo: b, hi: a }
        }
    }
}

/// The integer `n` as a rational.
pub fn int(n: i64) -> Q {
    Q::from_integer(BigInt::from(n))
}

/// The exact value of a binary floating-point number (`None` for NaN or infinities).
pub fn from_f64_exact(x: f64) -> Option<Q> {
    Q::from_float(x)
}

/// The decimal a person wrote, recovered from its parsed `f64`: the shortest decimal that
/// rounds to `x` (Rust's `Display`), read exactly. It is the text of the vehicle file for
/// every value written with at most 15 significant digits (and any shortest round-trip one).
pub fn from_f64_decimal(x: f64) -> Option<Q> {
    if !x.is_finite() {
        return None;
    }
    parse_decimal(&format!("{x}"))
}

/// Parses a plain decimal such as `-0.000033` or `12` exactly.
pub fn parse_decimal(s: &str) -> Option<Q> {
    let (neg, digits) = match s.strip_prefix('-') {
        Some(rest) => (true, rest),
        None => (false, s),
    };
    let (whole, frac) = match digits.split_once('.') {
        Some((w, f)) => (w, f),
        None => (digits, ""),
    };
    if whole.is_empty() && frac.is_empty() {
        return None;
    }
    if !whole
        .chars()
        .chain(frac.chars())
        .all(|c| c.is_ascii_digit())
    {
        return None;
    }
    let numerator: BigInt = format!("{whole}{frac}").parse().ok()?;
    let denominator = num_traits::pow(BigInt::from(10), frac.len());
    let q = Q::new(numerator, denominator);
    Some(if neg { -q } else { q })
}

/// `"p/q"` (or `"p"` for an integer): the exact string form of the certificates.
pub fn to_text(x: &Q) -> String {
    if x.denom().is_one() {
        x.numer().to_string()
    } else {
        format!("{}/{}", x.numer(), x.denom())
    }
}

/// Reads `"p/q"` or `"p"` (integers of any length, `q > 0`).
pub fn from_text(s: &str) -> Option<Q> {
    match s.split_once('/') {
        Some((p, q)) => {
            let p: BigInt = p.trim().parse().ok()?;
            let q: BigInt = q.trim().parse().ok()?;
            (q.is_positive()).then(|| Q::new(p, q))
        }
        None => Some(Q::from_integer(s.trim().parse().ok()?)),
    }
}

/// The number of decimal digits of `n`'s magnitude (`0` has one).
pub fn decimal_digits(n: &BigInt) -> usize {
    n.magnitude().to_string().len()
}

/// Whether `n` is `2^k` for some `k ≥ 0`.
pub fn is_power_of_two(n: &BigInt) -> bool {
    n.is_positive() && n.trailing_zeros() == Some(n.bits() - 1)
}

/// The nearest `f64` (for display; never used in a proof).
pub fn to_f64(x: &Q) -> f64 {
    x.to_f64().unwrap_or(f64::NAN)
}

/// `x` rounded down to a multiple of `2^−bits`.
pub fn round_down(x: &Q, bits: usize) -> Q {
    let scale = BigInt::one() << bits;
    let n = (x.numer() * &scale).div_floor(x.denom());
    Q::new(n, scale)
}

/// `x` rounded up to a multiple of `2^−bits`.
pub fn round_up(x: &Q, bits: usize) -> Q {
    -round_down(&-x, bits)
}

/// An enclosure of `√x` (`x ≥ 0`) of width at most about `2^−bits · x`.
pub fn sqrt_enclosure(x: &Q, bits: usize) -> Option<Enclosure> {
    if x.is_negative() {
        return None;
    }
    if x.is_zero() {
        return Some(Enclosure::point(Q::zero()));
    }
    // A start above √x: from the f64 root, raised until its square exceeds x.
    let mut hi = from_f64_exact(to_f64(x).sqrt() * 1.0001 + f64::MIN_POSITIVE)?;
    while &hi * &hi < *x {
        hi = &hi * int(2);
    }
    // Newton from above stays above (AM–GM); rounding up keeps it there.
    for _ in 0..8 {
        let next = round_up(&((&hi + x / &hi) / int(2)), bits + 8);
        if next >= hi {
            break;
        }
        hi = next;
    }
    while &hi * &hi < *x {
        hi = round_up(
            &(&hi * (int(1) + Q::new(BigInt::one(), BigInt::one() << bits))),
            bits,
        );
    }
    let lo = x / &hi;
    Some(Enclosure { lo, hi })
}

/// Enclosures of `(sin x, cos x)` for `|x| ≤ 2`: alternating series summed to `terms` terms,
/// the first omitted term bounding the error.
pub fn sin_cos_enclosure(x: &Q, terms: usize) -> Option<(Enclosure, Enclosure)> {
    if x.abs() > int(2) || terms < 2 {
        return None;
    }
    let x2 = x * x;
    // sin: t_k = (−1)^k x^{2k+1} / (2k+1)!;  cos: t_k = (−1)^k x^{2k} / (2k)!.
    let mut sin_sum = Q::zero();
    let mut cos_sum = Q::zero();
    let mut sin_term = x.clone();
    let mut cos_term = Q::one();
    for k in 0..terms {
        sin_sum += &sin_term;
        cos_sum += &cos_term;
        let a = int(2 * k as i64 + 2);
        let b = int(2 * k as i64 + 3);
        cos_term = -(&cos_term * &x2) / (int(2 * k as i64 + 1) * &a);
        sin_term = -(&sin_term * &x2) / (&a * &b);
    }
    // |x| ≤ 2 and 2k+2 > 2 make the remaining terms decrease: the error is below the next.
    let s = sin_term.abs();
    let c = cos_term.abs();
    Some((
        Enclosure {
            lo: &sin_sum - &s,
            hi: &sin_sum + &s,
        },
        Enclosure {
            lo: &cos_sum - &c,
            hi: &cos_sum + &c,
        },
    ))
}

/// `π` to 40 digits (the digits of π are known: these bracket it).
pub fn pi_enclosure() -> Enclosure {
    let lo = parse_decimal("3.1415926535897932384626433832795028841971");
    let hi = parse_decimal("3.1415926535897932384626433832795028841972");
    match (lo, hi) {
        (Some(lo), Some(hi)) => Enclosure { lo, hi },
        _ => Enclosure {
            lo: int(3),
            hi: int(4),
        },
    }
}

/// A vector of rationals.
pub type Vector = Vec<Q>;
/// A dense matrix of rationals, row major.
pub type Matrix = Vec<Vec<Q>>;

/// `a · b`.
pub fn dot(a: &[Q], b: &[Q]) -> Q {
    a.iter().zip(b).fold(Q::zero(), |s, (x, y)| s + x * y)
}

/// `A x`.
pub fn mat_vec(a: &[Vec<Q>], x: &[Q]) -> Vector {
    a.iter().map(|row| dot(row, x)).collect()
}

/// `A B`.
pub fn mat_mul(a: &[Vec<Q>], b: &[Vec<Q>]) -> Matrix {
    let n = b.first().map_or(0, |r| r.len());
    a.iter()
        .map(|row| {
            (0..n)
                .map(|j| {
                    row.iter()
                        .zip(b)
                        .fold(Q::zero(), |s, (x, brow)| s + x * &brow[j])
                })
                .collect()
        })
        .collect()
}

/// `Aᵀ`.
pub fn transpose(a: &[Vec<Q>]) -> Matrix {
    let n = a.first().map_or(0, |r| r.len());
    (0..n)
        .map(|j| a.iter().map(|row| row[j].clone()).collect())
        .collect()
}

/// The solution of the square system `A x = b` by exact Gaussian elimination, `None` when
/// `A` is singular (or not square).
pub fn solve(a: &[Vec<Q>], b: &[Q]) -> Option<Vector> {
    let n = a.len();
    if b.len() != n || a.iter().any(|r| r.len() != n) {
        return None;
    }
    let mut m: Vec<Vec<Q>> = a
        .iter()
        .zip(b)
        .map(|(row, bi)| {
            let mut r = row.clone();
            r.push(bi.clone());
            r
        })
        .collect();
    for col in 0..n {
        let pivot = (col..n).find(|&r| !m[r][col].is_zero())?;
        m.swap(col, pivot);
        let p = m[col][col].clone();
        for v in m[col].iter_mut() {
            *v = &*v / &p;
        }
        let pivot_row = m[col].clone();
        for (r, row) in m.iter_mut().enumerate() {
            if r != col && !row[col].is_zero() {
                let f = row[col].clone();
                for (v, pv) in row.iter_mut().zip(&pivot_row) {
                    *v -= &f * pv;
                }
            }
        }
    }
    Some(
        m.into_iter()
            .map(|mut r| r.pop().unwrap_or_else(Q::zero))
            .collect(),
    )
}

/// `A⁻¹` of a square matrix, `None` when singular.
pub fn inverse(a: &[Vec<Q>]) -> Option<Matrix> {
    let n = a.len();
    let columns: Option<Vec<Vector>> = (0..n)
        .map(|j| {
            let e: Vector = (0..n)
                .map(|i| if i == j { Q::one() } else { Q::zero() })
                .collect();
            solve(a, &e)
        })
        .collect();
    Some(transpose(&columns?))
}

/// A basis of the null space `{y : A y = 0}` of `A` (m × n), by exact row reduction.
pub fn null_space(a: &[Vec<Q>], n: usize) -> Vec<Vector> {
    let mut m: Vec<Vec<Q>> = a.to_vec();
    let mut pivots = Vec::new();
    let mut row = 0;
    for col in 0..n {
        let Some(p) = (row..m.len()).find(|&r| !m[r][col].is_zero()) else {
            continue;
        };
        m.swap(row, p);
        let pv = m[row][col].clone();
        for v in m[row].iter_mut() {
            *v = &*v / &pv;
        }
        let pivot_row = m[row].clone();
        for (r, other) in m.iter_mut().enumerate() {
            if r != row && !other[col].is_zero() {
                let f = other[col].clone();
                for (v, p) in other.iter_mut().zip(&pivot_row) {
                    *v -= &f * p;
                }
            }
        }
        pivots.push(col);
        row += 1;
    }
    (0..n)
        .filter(|c| !pivots.contains(c))
        .map(|free| {
            let mut y = vec![Q::zero(); n];
            y[free] = Q::one();
            for (r, &pc) in pivots.iter().enumerate() {
                y[pc] = -m[r][free].clone();
            }
            y
        })
        .collect()
}

/// Whether the symmetric matrix `A` is positive definite (every pivot of the exact `LDLᵀ`
/// positive; Sylvester's criterion).
pub fn is_positive_definite(a: &[Vec<Q>]) -> bool {
    let n = a.len();
    let mut m = a.to_vec();
    for k in 0..n {
        if !m[k][k].is_positive() {
            return false;
        }
        let pivot_row = m[k].clone();
        for row in m.iter_mut().skip(k + 1) {
            let f = &row[k] / &pivot_row[k];
            for (v, p) in row.iter_mut().zip(&pivot_row) {
                *v -= &f * p;
            }
        }
    }
    true
}

#[cfg(test)]
mod tests {
    use super::*;

    fn q(s: &str) -> Q {
        parse_decimal(s).unwrap()
    }

    #[test]
    fn decimals_are_read_exactly() {
        assert_eq!(
            q("-0.000033"),
            Q::new(BigInt::from(-33), BigInt::from(1_000_000))
        );
        assert_eq!(from_f64_decimal(0.20717058).unwrap(), q("0.20717058"));
        assert_eq!(from_f64_decimal(3.3e-5).unwrap(), q("0.000033"));
        assert!(parse_decimal("1e5").is_none());
        assert!(parse_decimal("-").is_none());
    }

    #[test]
    fn text_form_round_trips() {
        let x = Q::new(BigInt::from(-1234), BigInt::from(5678));
        assert_eq!(from_text(&to_text(&x)).unwrap(), x);
        assert_eq!(to_text(&int(7)), "7");
        assert!(from_text("1/0").is_none());
        assert!(from_text("a/2").is_none());
        assert_eq!(decimal_digits(&BigInt::from(-12345)), 5);
        assert_eq!(decimal_digits(&BigInt::from(0)), 1);
        assert!(is_power_of_two(&BigInt::from(1)) && is_power_of_two(&BigInt::from(64)));
        assert!(!is_power_of_two(&BigInt::from(6)) && !is_power_of_two(&BigInt::from(-4)));
    }

    #[test]
    fn outward_rounding_keeps_the_quantity_and_makes_dyadics() {
        let e = sqrt_enclosure(&int(2), 300).unwrap();
        let r = e.rounded_outward(64);
        assert!(r.lo <= e.lo && e.hi <= r.hi);
        for end in [&r.lo, &r.hi] {
            assert!(end.denom() <= &(BigInt::one() << 64));
            assert!(is_power_of_two(end.denom()));
        }
        assert!(r.width() <= e.width() + Q::new(BigInt::from(2), BigInt::one() << 64));
    }

    #[test]
    fn square_root_of_two_is_bracketed_tightly() {
        let e = sqrt_enclosure(&int(2), 120).unwrap();
        assert!(&e.lo * &e.lo <= int(2) && &e.hi * &e.hi >= int(2));
        assert!(e.width() < Q::new(BigInt::one(), BigInt::one() << 110));
        assert!((to_f64(&e.mid()) - 2f64.sqrt()).abs() < 1e-15);
    }

    #[test]
    fn sine_and_cosine_of_one_are_bracketed() {
        let (s, c) = sin_cos_enclosure(&int(1), 30).unwrap();
        assert!((to_f64(&s.mid()) - 1f64.sin()).abs() < 1e-15);
        assert!((to_f64(&c.mid()) - 1f64.cos()).abs() < 1e-15);
        assert!(s.width() < q("0.0000000000000000000000000000000000000001"));
        // sin² + cos² = 1 within the enclosures.
        let one = s.mul(&s).add(&c.mul(&c));
        assert!(one.lo <= int(1) && one.hi >= int(1));
    }

    #[test]
    fn gaussian_elimination_solves_and_detects_singularity() {
        let a = vec![vec![int(2), int(1)], vec![int(1), int(3)]];
        let x = solve(&a, &[int(3), int(5)]).unwrap();
        assert_eq!(x, vec![q("0.8"), q("1.4")]);
        let singular = vec![vec![int(1), int(2)], vec![int(2), int(4)]];
        assert!(solve(&singular, &[int(1), int(1)]).is_none());
        let inv = inverse(&a).unwrap();
        assert_eq!(
            mat_mul(&a, &inv),
            vec![vec![int(1), int(0)], vec![int(0), int(1)]]
        );
        let ns = null_space(&singular, 2);
        assert_eq!(ns.len(), 1);
        assert!(mat_vec(&singular, &ns[0]).iter().all(|v| v.is_zero()));
    }

    #[test]
    fn positive_definiteness_is_decided_exactly() {
        let a = vec![vec![int(2), int(1)], vec![int(1), int(2)]];
        assert!(is_positive_definite(&a));
        let b = vec![vec![int(1), int(1)], vec![int(1), int(1)]];
        assert!(!is_positive_definite(&b));
    }
}
