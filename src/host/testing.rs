//! The shared test helper (feature `testing`): the reference-vehicle fixture, proptest
//! strategies, and invariant checkers for allocators, reusable on any vehicle.
//!
//! - [`reference_model`]: the paper's experimental vehicle, built once per process;
//! - [`configuration`], [`thrusts`], [`command`], [`perturbed_vehicle`]: strategies over the
//!   model's inputs;
//! - [`RequestKind`] and [`request_for`]: requests inside the feasible set, on its faces and
//!   vertices, and far outside it, built from a problem's own constraints;
//! - [`requests`]: the proptest strategy over all kinds;
//! - [`RequestGenerator`]: the same distribution from a seeded, dependency-free generator,
//!   for runs of 10⁵ requests and for benchmarks;
//! - `check_*`: the invariants every allocator must keep, returning a description of the
//!   first violation.

use nalgebra::Vector4;
use proptest::prelude::*;

use crate::allocation::{Allocation, AllocationProblem, FoldingOffsets};
use crate::scalar::{to_f64, Real};
use crate::{Configuration, VehicleModel, VehicleParams};

/// The paper's experimental vehicle, built once per process.
pub fn reference_model() -> &'static VehicleModel<f64> {
    static MODEL: std::sync::OnceLock<VehicleModel<f64>> = std::sync::OnceLock::new();
    MODEL.get_or_init(VehicleModel::experimental)
}

/// Any configuration.
pub fn configuration() -> impl Strategy<Value = Configuration> {
    prop::sample::select(Configuration::ALL.to_vec())
}

/// Four thrusts anywhere in `[−5, 9]` N (beyond both propeller limits of the reference).
pub fn thrusts() -> impl Strategy<Value = Vector4<f64>> {
    prop::array::uniform4(-5.0f64..9.0).prop_map(Vector4::from)
}

/// A command `(f_Σ, τ_x, τ_y, τ_z)` spanning the reference's feasible set and beyond.
pub fn command() -> impl Strategy<Value = Vector4<f64>> {
    (-2.0f64..32.0, -1.0f64..1.0, -1.0f64..1.0, -0.3f64..0.3)
        .prop_map(|(f, x, y, z)| Vector4::new(f, x, y, z))
}

/// The reference vehicle with its geometric and inertial parameters scaled by random factors
/// in [0.8, 1.25] and a random arm angle in (−0.3, 0.3) rad, so properties are not tied to its
/// symmetries.
pub fn perturbed_vehicle() -> impl Strategy<Value = VehicleParams<f64>> {
    (prop::array::uniform16(0.8f64..1.25), -0.3f64..0.3).prop_map(|(k, theta)| {
        let mut p = VehicleParams::<f64>::experimental();
        p.arm_mass *= k[0];
        p.body_mass *= k[1];
        p.arm_inertia *= k[2];
        p.propeller_from_arm_com.x *= k[3];
        p.hinge_from_arm_com.x *= k[4];
        p.hinge_from_arm_com.z *= k[5];
        p.body_com_from_hinge_1.x *= k[6];
        p.body_com_from_hinge_1.y *= k[7];
        p.body_com_from_hinge_1.z *= k[8];
        p.propeller.kappa_forward *= k[9];
        p.propeller.kappa_reverse *= k[10];
        p.inertia.unfolded *= k[11];
        p.inertia.two_arms_folded_24 *= k[12];
        p.inertia.two_arms_folded_13 *= k[13];
        p.inertia.four_arms_folded *= k[14];
        if let Some(pl) = p.payload.as_mut() {
            pl.mass *= k[15];
        }
        p.arm_angle = theta;
        p
    })
}

/// Where a test request lies relative to the feasible set.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum RequestKind {
    /// `M u` for `u` inside the thrust box (may still break a folding bound).
    Inside,
    /// `M u` for `u` with one to four thrusts on their bounds: faces, edges and vertices.
    Boundary,
    /// Thrusts far beyond both bounds.
    FarOutside,
    /// A tiny request near the degenerate vertex `u = 0`.
    NearZero,
}

/// Builds a request of `kind` from numbers in `[0, 1)` (`unit` has 9 entries).
pub fn request_for(
    problem: &AllocationProblem<f64>,
    kind: RequestKind,
    unit: &[f64; 9],
) -> Vector4<f64> {
    let lo = problem.bounds.lower;
    let hi = problem.bounds.upper;
    let mut u = Vector4::from_fn(|i, _| lo[i] + (hi[i] - lo[i]) * unit[i]);
    match kind {
        RequestKind::Inside => {}
        RequestKind::Boundary => {
            // Pin 1..4 thrusts to a bound, chosen by the remaining numbers.
            let count = 1 + (unit[4] * 4.0) as usize;
            for j in 0..count.min(4) {
                let i = ((unit[5 + j % 4] * 4.0) as usize).min(3);
                u[i] = if unit[(i + j) % 4] < 0.5 {
                    lo[i]
                } else {
                    hi[i]
                };
            }
        }
        RequestKind::FarOutside => {
            for i in 0..4 {
                let span = hi[i] - lo[i];
                u[i] = lo[i] + span * (3.0 * unit[i] - 1.0) * 3.0;
            }
        }
        RequestKind::NearZero => {
            u *= 1e-6 * unit[8];
        }
    }
    let mut v = problem.mixer * u;
    if !problem.thrust_commanded {
        v[0] = 0.0;
    }
    v
}

/// The proptest strategy: every [`RequestKind`] with equal weight.
pub fn requests(problem: AllocationProblem<f64>) -> impl Strategy<Value = Vector4<f64>> {
    let kind = prop_oneof![
        Just(RequestKind::Inside),
        Just(RequestKind::Boundary),
        Just(RequestKind::FarOutside),
        Just(RequestKind::NearZero),
    ];
    (kind, prop::array::uniform9(0.0f64..1.0))
        .prop_map(move |(k, unit)| request_for(&problem, k, &unit))
}

/// A non-finite request: some components NaN or ±∞.
pub fn non_finite_requests() -> impl Strategy<Value = Vector4<f64>> {
    let bad = prop_oneof![Just(f64::NAN), Just(f64::INFINITY), Just(f64::NEG_INFINITY)];
    (prop::array::uniform4(-10.0f64..10.0), 0usize..4, bad).prop_map(|(mut x, i, b)| {
        x[i] = b;
        Vector4::from(x)
    })
}

/// SplitMix64: a seeded generator with no dependencies, for long runs and benchmarks.
#[derive(Clone, Debug)]
pub struct RequestGenerator {
    state: u64,
    count: u64,
}

impl RequestGenerator {
    /// A generator with a seed.
    pub fn new(seed: u64) -> Self {
        RequestGenerator {
            state: seed,
            count: 0,
        }
    }

    fn next_u64(&mut self) -> u64 {
        self.state = self.state.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.state;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }

    /// A number in `[0, 1)`.
    pub fn unit(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 / (1u64 << 53) as f64
    }

    /// The next request, cycling through the kinds.
    pub fn next_request(
        &mut self,
        problem: &AllocationProblem<f64>,
    ) -> (RequestKind, Vector4<f64>) {
        const KINDS: [RequestKind; 4] = [
            RequestKind::Inside,
            RequestKind::Boundary,
            RequestKind::FarOutside,
            RequestKind::NearZero,
        ];
        let kind = KINDS[(self.count % 4) as usize];
        self.count += 1;
        let unit: [f64; 9] = core::array::from_fn(|_| self.unit());
        (kind, request_for(problem, kind, &unit))
    }
}

/// The benchmark's request sequences of one problem (seed `0xbe5eed`), `per_kind` each:
/// **hover**, a slow random walk around `(m g, 0, 0, 0)` (consecutive requests close, as in a
/// control loop, so a warm start works as in flight); **aggressive**, a faster walk reaching
/// well into the thrust box; **saturated**, thrusts pinned to 1–4 bounds (faces, edges,
/// vertices) in random order; **infeasible**, thrusts far beyond both bounds in random order.
/// `weight` is `m g` of the configuration (unused with four arms folded, where the walk is
/// around zero).
pub fn benchmark_requests(
    p: &AllocationProblem<f64>,
    weight: f64,
    per_kind: usize,
) -> Vec<(&'static str, Vec<Vector4<f64>>)> {
    let mut g = RequestGenerator::new(0xbe_5eed);
    let hover0 = if p.thrust_commanded {
        Vector4::new(weight, 0.0, 0.0, 0.0)
    } else {
        Vector4::zeros()
    };
    let walk = |g: &mut RequestGenerator, scale: Vector4<f64>| {
        let mut v = hover0;
        (0..per_kind)
            .map(|_| {
                for k in 0..4 {
                    v[k] = 0.9 * v[k] + 0.1 * hover0[k] + scale[k] * (g.unit() - 0.5);
                }
                v
            })
            .collect::<Vec<_>>()
    };
    let hover = walk(&mut g, Vector4::new(0.2, 0.01, 0.01, 0.005));
    let aggressive = walk(&mut g, Vector4::new(2.0, 0.15, 0.15, 0.04));
    let kind = |g: &mut RequestGenerator, k: RequestKind| {
        (0..per_kind)
            .map(|_| {
                let unit: [f64; 9] = core::array::from_fn(|_| g.unit());
                request_for(p, k, &unit)
            })
            .collect::<Vec<_>>()
    };
    let saturated = kind(&mut g, RequestKind::Boundary);
    let infeasible = kind(&mut g, RequestKind::FarOutside);
    vec![
        ("hover", hover),
        ("aggressive", aggressive),
        ("saturated", saturated),
        ("infeasible", infeasible),
    ]
}

/// The returned thrusts hold their per-propeller bounds exactly, and the method's own output
/// before the final projection ([`Allocation::raw_thrusts`]) holds them to `raw_tol` (N), so
/// that a wrong method cannot hide behind the projection. (The pseudoinverse clips by
/// design: check it with an infinite `raw_tol`.)
pub fn check_thrust_bounds<T: Real>(
    problem: &AllocationProblem<T>,
    a: &Allocation<T>,
    raw_tol: f64,
) -> Result<(), String> {
    for i in 0..4 {
        let (lo, hi) = (problem.bounds.lower[i], problem.bounds.upper[i]);
        let u = a.thrusts[i];
        if !(u >= lo && u <= hi) {
            return Err(format!(
                "thrust {} = {} outside [{}, {}]",
                i + 1,
                to_f64(u),
                to_f64(lo),
                to_f64(hi)
            ));
        }
        let raw = to_f64(a.raw_thrusts[i]);
        if !(raw >= to_f64(lo) - raw_tol && raw <= to_f64(hi) + raw_tol) {
            return Err(format!(
                "the method's thrust {} = {raw} is outside [{}, {}] by more than {raw_tol:e} before the final projection",
                i + 1,
                to_f64(lo),
                to_f64(hi)
            ));
        }
    }
    Ok(())
}

/// The folding bounds of the call, `G_i u ≥ c_i + δ` for the held arms, hold to `tol` (N m)
/// on the method's raw output (before the final projection onto the box, which can only
/// move it by the raw tolerance of [`check_thrust_bounds`]).
pub fn check_folding_bounds_with<T: Real>(
    problem: &AllocationProblem<T>,
    offsets: &FoldingOffsets<T>,
    a: &Allocation<T>,
    tol: f64,
) -> Result<(), String> {
    let call = problem.call_bounds(offsets);
    let g = problem.folding * a.raw_thrusts;
    for i in call.enabled.folding().iter() {
        let s = to_f64(g[i] - call.rhs[8 + i]);
        if !(s >= -tol) {
            return Err(format!(
                "folding bound of arm {} violated by {:e} N m (G u = {}, needed {})",
                i + 1,
                -s,
                to_f64(g[i]),
                to_f64(call.rhs[8 + i])
            ));
        }
    }
    Ok(())
}

/// The paper's folding bounds `G u ⪰ δ` hold to `tol` (N m) on the raw output.
pub fn check_folding_bounds<T: Real>(
    problem: &AllocationProblem<T>,
    a: &Allocation<T>,
    tol: f64,
) -> Result<(), String> {
    check_folding_bounds_with(problem, &FoldingOffsets::none(), a, tol)
}

/// Every output number is finite.
pub fn check_finite<T: Real>(a: &Allocation<T>) -> Result<(), String> {
    let all = a
        .thrusts
        .iter()
        .chain(a.raw_thrusts.iter())
        .chain(a.achieved.iter())
        .chain(a.shortfall.iter())
        .chain(core::iter::once(&a.holding_shortfall));
    if all.map(|x| to_f64(*x)).all(f64::is_finite) {
        Ok(())
    } else {
        Err(format!("non-finite output {:?}", a.thrusts))
    }
}

/// `achieved = M u` is consistent with the thrusts.
pub fn check_achieved<T: Real>(
    problem: &AllocationProblem<T>,
    a: &Allocation<T>,
    tol: f64,
) -> Result<(), String> {
    let d = to_f64((problem.mixer * a.thrusts - a.achieved).amax());
    if d <= tol {
        Ok(())
    } else {
        Err(format!("achieved differs from M u by {d:e}"))
    }
}
