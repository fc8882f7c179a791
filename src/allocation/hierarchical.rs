//! The paper's hierarchical clamp (`sec:thrustLimits`), generalised.
//!
//! The paper: when a request breaks the (aggregated) folding bound, first reduce `|τ_z|`
//! toward 0, then raise `f_Σ` as far as the propellers allow, then reduce roll and pitch
//! together, keeping their direction. Here the same priority order — roll and pitch before
//! thrust before yaw — enforces *every* bound at once: the per-propeller bounds
//! (`eq:thrustLimsAsCtrlInputs`) and the individual folding bounds of any configuration (the
//! two-arms-folded ones have no aggregate bound). Working in the coordinates `w` of
//! [`AllocationProblem`] (`u = B w`), with the request `r`:
//!
//! 1. If `B r` satisfies every bound, it is returned (exact).
//! 2. **Yaw, then thrust.** Keep `(τ_x, τ_y)`. The feasible pairs `(f_Σ, y)` with
//!    `τ_z = y r_z`, `y ∈ [0, 1]`, form a convex polygon `Q` (12 half-planes clipping a box:
//!    exact). If `Q` is not empty: `f_Σ` is the point of `Q`'s range closest to `r_f` (thrust
//!    moves only if no yaw reduction alone suffices), and `y` the largest on that line (yaw
//!    reduced as little as possible, never reversed).
//! 3. **Roll and pitch.** Only if `Q` is empty — no change of yaw and thrust could keep
//!    the bounds — scale `(τ_x, τ_y)` by `ρ`: the feasible `(f_Σ, ρ)` with `τ_z = 0` form a
//!    polygon that always contains `ρ = 0` (the problem's zero-torque point); take the largest
//!    `ρ` and the `f_Σ` closest to `r_f` there; finally give back as much yaw as fits (1-D).
//!    The give-back acts under per-call offsets: in 1.46·10⁶ roll/pitch answers over every
//!    configuration, margin and idle margin it gave yaw back 280 times, all with four arms
//!    folded and offsets `c ≠ 0` (up to 97 % of the requested `τ_z`; a unit test pins one
//!    partial and one full give-back), and never with `c = 0`, where the polygon's top
//!    vertex lies on two rows that any yaw breaks.
//!
//! With per-call offsets `c` ([`FoldingOffsets`]) the same steps run on the shifted rows
//! `G u ⪰ c + δ`; only when not even the zero-torque line meets them (step 3's polygon is
//! empty, which `c = 0` rules out) does the clamp fall back on the margin LP
//! ([`HoldingMargin`]): its point pulled toward the request as far as it stays feasible, or,
//! when no thrusts meet the bounds, the largest common holding margin.
//!
//! Every step is closed form (a fixed number of half-plane clips and 1-D reductions; the
//! margin LP has a fixed iteration limit), and the output satisfies every thrust and folding
//! bound for every finite request whose bounds can be met. Compared with
//! the paper's sequence it never gives up more yaw or thrust than needed: where the paper
//! zeroes `τ_z` before moving `f_Σ`, this keeps the largest `τ_z` that the moved `f_Σ` allows.

use nalgebra::Vector4;

use super::holding_margin::HoldingMargin;
use super::outcome::{Allocation, Termination};
use super::polygon::{clip_all, Polygon};
use super::problem::{is_finite_request, AllocationProblem, CallBounds, FoldingOffsets};
use super::Allocator;
use crate::scalar::{c, Real};

/// The generalised hierarchical clamp; closed form, no iteration, no heap.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct HierarchicalAllocator<T> {
    problem: AllocationProblem<T>,
    /// Half-width of the box bounding the first coordinate, from the thrust box.
    span: T,
    /// The margin LP for calls whose folding bounds the zero-torque line cannot meet.
    margin: HoldingMargin<T>,
    /// How often rounding left the polygon's answer outside a bound and the final 1-D pull
    /// toward a feasible point changed it.
    repairs: u64,
    /// The clipping's two polygon buffers, kept between calls so that no call clears or
    /// copies a polygon (their contents carry nothing from one call to the next).
    buffers: [Polygon<T>; 2],
}

/// The rows both polygons of one call clip by: the enabled rows in order (the rows the
/// request breaks first: they are the ones that cut, so the polygon stays small, an empty one
/// is found after fewer clips, and most later rows keep every vertex), and each row's
/// products with the request's roll/pitch part `(0, r_x, r_y, 0)` and yaw part
/// `(0, 0, 0, r_z)` in coordinates.
struct PolygonRows<'a, T> {
    order: [u8; 12],
    len: usize,
    roll_pitch: [T; 12],
    yaw: [T; 12],
    rhs: &'a [T; 12],
    /// `X`: no point of either polygon has `|x|` beyond it ([`PolygonRows::extent`]).
    extent: T,
}

impl<'a, T: Real> PolygonRows<'a, T> {
    fn new(
        p: &AllocationProblem<T>,
        call: &'a CallBounds<T>,
        slacks: &[T; 12],
        tol: T,
        r: &Vector4<T>,
        span: T,
    ) -> Self {
        let enabled = call.enabled.bits();
        let broken = slacks
            .iter()
            .enumerate()
            .fold(0u16, |m, (k, s)| if *s < -tol { m | (1 << k) } else { m });
        let mut order = [0u8; 12];
        let mut len = 0;
        for pass in [broken, !broken] {
            for k in 0..12u8 {
                if enabled & pass & (1 << k) != 0 {
                    if let Some(slot) = order.get_mut(len) {
                        *slot = k;
                        len += 1;
                    }
                }
            }
        }
        let rows = &p.rows_in_coordinates;
        let roll_pitch: [T; 12] = core::array::from_fn(|k| rows[k][1] * r[1] + rows[k][2] * r[2]);
        let yaw: [T; 12] = core::array::from_fn(|k| rows[k][3] * r[3]);
        PolygonRows {
            order,
            len,
            extent: Self::extent(p, call, &roll_pitch, &yaw, span),
            roll_pitch,
            yaw,
            rhs: &call.rhs,
        }
    }

    /// `X`, a bound on `|x|` over both polygons, from the thrust box alone: propeller `i`'s
    /// thrust is `(B)_{i0} x + s (products)` with `s ∈ [0, 1]` and must lie in
    /// `[lo_i, hi_i]`, so `|(B)_{i0} x| ≤ max(|lo_i|, |hi_i|) + |roll/pitch product| +
    /// |yaw product|` in either polygon; the smallest such bound, widened by the planes'
    /// tolerance (relative 1e-3, and `16 ε (1 + span)`), capped at `span`.
    fn extent(
        p: &AllocationProblem<T>,
        call: &CallBounds<T>,
        roll_pitch: &[T; 12],
        yaw: &[T; 12],
        span: T,
    ) -> T {
        let rows = &p.rows_in_coordinates;
        let mut x = span;
        for i in 0..4 {
            let a = rows[i][0].abs();
            let reach = call.rhs[i].abs().larger(call.rhs[i + 4].abs())
                + roll_pitch[i].abs()
                + yaw[i].abs();
            if reach < x * a {
                x = reach / a;
            }
        }
        let eps = T::default_epsilon() * c(16.0);
        (x * c(1.001) + eps * (T::one() + span)).smaller(span)
    }

    /// The rows to clip by, in order.
    fn order(&self) -> impl Iterator<Item = usize> + '_ {
        self.order.iter().take(self.len).map(|k| usize::from(*k))
    }
}

/// The clamp's read-only parts, borrowed for one call (the buffers are borrowed apart).
struct Clamp<'a, T> {
    problem: &'a AllocationProblem<T>,
    span: T,
    margin: &'a HoldingMargin<T>,
}

/// Which step decided the output (for tests and diagnostics).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ClampStep {
    /// The request was not finite: the safe thrusts were returned.
    NonFiniteRequest,
    /// The request was feasible.
    Exact,
    /// Yaw and/or thrust gave way.
    YawThenThrust,
    /// Roll and pitch had to be reduced.
    RollPitch,
    /// Not even zero torque meets the call's folding bounds (large offsets `c`): the thrusts
    /// of the margin LP, pulled toward the request as far as they stay feasible (or, when no
    /// thrusts meet the bounds, the largest common holding margin).
    HoldingMargin,
}

impl<T: Real> HierarchicalAllocator<T> {
    /// The clamp for `problem`.
    pub fn new(problem: AllocationProblem<T>) -> Self {
        HierarchicalAllocator {
            span: problem.reach[0] + T::one(),
            margin: HoldingMargin::new(&problem),
            problem,
            repairs: 0,
            buffers: [Polygon::empty(); 2],
        }
    }

    /// How many outputs the final rounding repair changed so far (0 in `f64` in every test;
    /// `f32` rounding can need it).
    pub fn repairs(&self) -> u64 {
        self.repairs
    }

    /// The allocation and the step that produced it, without offsets.
    pub fn allocate_with_step(&mut self, request: &Vector4<T>) -> (Allocation<T>, ClampStep) {
        self.allocate_step(request, &FoldingOffsets::none())
    }

    /// The allocation and the step that produced it.
    pub fn allocate_step(
        &mut self,
        request: &Vector4<T>,
        offsets: &FoldingOffsets<T>,
    ) -> (Allocation<T>, ClampStep) {
        let mut step = ClampStep::Exact;
        let out = self.allocate_counting(request, offsets, &mut step);
        (out, step)
    }

    /// The allocation, the step that produced it in `step`, and the repair counted.
    #[inline(always)]
    fn allocate_counting(
        &mut self,
        request: &Vector4<T>,
        offsets: &FoldingOffsets<T>,
        step: &mut ClampStep,
    ) -> Allocation<T> {
        let mut repaired = false;
        let HierarchicalAllocator {
            problem,
            span,
            margin,
            repairs,
            buffers,
        } = self;
        let clamp = Clamp {
            problem,
            span: *span,
            margin,
        };
        let out = clamp.step(request, offsets, step, &mut repaired, buffers);
        if repaired {
            *repairs += 1;
        }
        out
    }
}

impl<T: Real> Clamp<'_, T> {
    /// [`HierarchicalAllocator::allocate_step`] without the repair count (the problem is
    /// borrowed, never copied: it is most of the allocator's size); `repaired` says whether
    /// the final repair changed the output. The answer is returned alone (not in a tuple) so
    /// that it is built in the caller's slot, not copied.
    fn step(
        &self,
        request: &Vector4<T>,
        offsets: &FoldingOffsets<T>,
        step: &mut ClampStep,
        repaired: &mut bool,
        buffers: &mut [Polygon<T>; 2],
    ) -> Allocation<T> {
        let p = self.problem;
        if !is_finite_request(request) || !offsets.is_finite() {
            *step = ClampStep::NonFiniteRequest;
            return p.non_finite();
        }
        let call = p.call_bounds(offsets);
        let r = p.within_reach(request);
        let direct = p.basis * r;
        let direct_slacks = p.call_slacks(&direct, &call);
        let tol = self.repair_tolerance(&direct);
        if direct_slacks.iter().all(|s| *s >= -tol) {
            *step = ClampStep::Exact;
            return self.finish(request, &direct, &call, Some(&direct_slacks), repaired);
        }
        // The planes of both polygons: the enabled rows, those the request breaks first; each
        // row's products with the request's roll/pitch and yaw parts, once.
        let rows = PolygonRows::new(p, &call, &direct_slacks, tol, &r, self.span);
        let tol = T::default_epsilon() * c(16.0);
        // Step 2: polygon in (f, y), w = (f, r_x, r_y, y r_z).
        let yaw = Vector4::new(T::zero(), T::zero(), T::zero(), r[3]);
        let q = self.polygon(buffers, &rows, |k| (rows.yaw[k], rows.roll_pitch[k]), tol);
        if !q.is_empty() {
            let (lo, hi) = q.x_range();
            let f = r[0].larger(lo).smaller(hi);
            let y = q.max_y_at(f).larger(T::zero()).smaller(T::one());
            let w = Vector4::new(f, r[1], r[2], y * r[3]);
            *step = ClampStep::YawThenThrust;
            return self.finish(request, &(p.basis * w), &call, None, repaired);
        }
        // Step 3: polygon in (f, ρ), w = (f, ρ r_x, ρ r_y, 0).
        let q = self.polygon(buffers, &rows, |k| (rows.roll_pitch[k], T::zero()), tol);
        if q.is_empty() {
            // With c = 0 the zero-torque safe point lies in this polygon; only offsets can
            // empty it.
            let (u, _) = self.margin.maximise(p, &call);
            *step = ClampStep::HoldingMargin;
            return if p.is_feasible_for(&u, &call, self.repair_tolerance(&u)) {
                let t = p
                    .segment_interval(&call, &u, &(direct - u))
                    .map_or(T::zero(), |(_, hi)| hi.larger(T::zero()).smaller(T::one()));
                self.finish(request, &(u + (direct - u) * t), &call, None, repaired)
            } else {
                p.finish(request, u, &call, 0, Termination::MarginsUnreachable)
            };
        }
        let (rho, lo, hi) = q.top(tol);
        let (rho, f) = (
            rho.larger(T::zero()).smaller(T::one()),
            r[0].larger(lo).smaller(hi),
        );
        let w = Vector4::new(f, rho * r[1], rho * r[2], T::zero());
        let u0 = p.basis * w;
        // `B (0, 0, 0, r_z)`: the basis' last column times `r_z`.
        let dir = p.basis.column(3) * yaw[3];
        let y = p
            .segment_interval(&call, &u0, &dir)
            .map_or(T::zero(), |(_, hi)| hi.larger(T::zero()).smaller(T::one()));
        *step = ClampStep::RollPitch;
        self.finish(request, &(u0 + dir * y), &call, None, repaired)
    }

    /// Feasible `(x, y)` with `w = base + x dx + y dy`, `y ∈ [0, 1]`, `|x| ≤ X`: clipped
    /// in the two buffers, the one holding the result returned. Row `k`'s plane is
    /// `a_k x + b_k y + c_k ≥ 0` with `a_k` the row's first coordinate, `(b_k, β_k) =
    /// products(k)` its products with `dy` and `base` ([`PolygonRows`]) and `c_k = β_k −`
    /// its right-hand side.
    ///
    /// **Scale.** Each plane is clipped with the tolerance `tol (1 + |a_k| X + |b_k| + |c_k|)`
    /// — the rounding of its side at the rectangle's corners — where `X` bounds `|x|` over
    /// the polygon ([`PolygonRows::extent`], from the thrust box), not the `span` of every
    /// thrust the box can make. Where `M` is nearly singular a unit of `f_Σ` moves a thrust
    /// by hundreds of newtons (`|a_k|` large) while the box pins `f_Σ` to a few millinewtons:
    /// clipped from `|x| ≤ span`, the corners' sides were `|a_k| span ≈ 2·10⁴ N` and their
    /// `f32` rounding put a vertex 14 mN outside a thrust bound
    /// (`tests/allocation_perturbed.rs`' committed seed 27c9…); from `|x| ≤ X` the same
    /// answer is 2.4e-5 N outside.
    fn polygon<'b>(
        &self,
        buffers: &'b mut [Polygon<T>; 2],
        rows: &PolygonRows<'_, T>,
        products: impl Fn(usize) -> (T, T),
        tol: T,
    ) -> &'b Polygon<T> {
        let p = self.problem;
        let extent = rows.extent;
        let [poly, scratch] = buffers;
        poly.set_rectangle(-extent, extent, T::zero(), T::one());
        let planes = rows.order().filter_map(|k| {
            let (row, rhs) = (p.rows_in_coordinates.get(k)?, rows.rhs.get(k)?);
            // dx is the first coordinate axis.
            let a = row[0];
            let (b, base) = products(k);
            let c0 = base - *rhs;
            let scale = T::one() + a.abs() * extent + b.abs() + c0.abs();
            Some((a, b, c0, tol * scale))
        });
        clip_all(poly, scratch, planes)
    }

    /// The violation the clamp accepts before it repairs: the polygons' own clipping
    /// tolerance, `16 ε (1 + span + ‖u‖∞)`.
    fn repair_tolerance(&self, u: &Vector4<T>) -> T {
        T::default_epsilon() * c(16.0) * (T::one() + self.span + crate::scalar::amax(u))
    }

    /// The answer for the chosen thrusts `u` (with their call slacks when already known);
    /// `repaired` is set when the rounding repair changed it.
    fn finish(
        &self,
        request: &Vector4<T>,
        u: &Vector4<T>,
        call: &CallBounds<T>,
        known_slacks: Option<&[T; 12]>,
        repaired: &mut bool,
    ) -> Allocation<T> {
        let p = self.problem;
        // Rounding (in f32 mostly) can leave the chosen point slightly outside a bound. Pull
        // it toward a feasible point just far enough: a 1-D reduction whose accuracy does not
        // depend on the polygon's.
        let raw = *u;
        let clamped = p.bounds.clamp(u);
        let tol = self.repair_tolerance(&clamped);
        let slacks = match known_slacks {
            Some(s) if clamped == raw => *s,
            _ => p.call_slacks(&clamped, call),
        };
        if slacks.iter().all(|s| *s >= -tol) {
            return p.finish_at(request, raw, clamped, &slacks, 0, Termination::ClosedForm);
        }
        let mut termination = Termination::ClosedForm;
        let start = if p.is_feasible_for(&p.safe_thrusts, call, tol) {
            p.safe_thrusts
        } else {
            let (m, _) = self.margin.maximise(p, call);
            if !p.is_feasible_for(&m, call, self.repair_tolerance(&m)) {
                termination = Termination::MarginsUnreachable;
            }
            m
        };
        let d = clamped - start;
        let t = p
            .segment_interval(call, &start, &d)
            .map_or(T::zero(), |(_, hi)| hi.larger(T::zero()).smaller(T::one()));
        let mut out = p.finish(request, start + d * t, call, 0, termination);
        out.raw_thrusts = raw;
        *repaired = true;
        out
    }
}

impl<T: Real> Allocator<T> for HierarchicalAllocator<T> {
    fn problem(&self) -> &AllocationProblem<T> {
        &self.problem
    }

    fn allocate_with(
        &mut self,
        request: &Vector4<T>,
        offsets: &FoldingOffsets<T>,
    ) -> Allocation<T> {
        let mut step = ClampStep::Exact;
        self.allocate_counting(request, offsets, &mut step)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::allocation::{AllocationSettings, Status};
    use crate::{Configuration, VehicleModel};
    use nalgebra::Vector4;

    fn clamp(cfg: Configuration) -> HierarchicalAllocator<f64> {
        let m = VehicleModel::experimental();
        HierarchicalAllocator::new(
            AllocationProblem::new(&m, cfg, &AllocationSettings::default()).unwrap(),
        )
    }

    #[test]
    fn hover_is_exact() {
        let mut a = clamp(Configuration::Unfolded);
        let (out, step) = a.allocate_with_step(&Vector4::new(0.624 * 9.81, 0.0, 0.0, 0.0));
        assert_eq!(step, ClampStep::Exact);
        assert_eq!(out.status, Status::Exact);
    }

    #[test]
    fn excess_yaw_at_hover_is_cut_to_the_hinged_authority() {
        // sec:vehicleAgility: at hover the folding bounds allow |τ_z| ≤ 0.0675 N m.
        let mut a = clamp(Configuration::Unfolded);
        let (out, step) = a.allocate_with_step(&Vector4::new(0.624 * 9.81, 0.0, 0.0, 0.1));
        assert_eq!(step, ClampStep::YawThenThrust);
        assert!((out.achieved[0] - 0.624 * 9.81).abs() < 1e-9, "thrust kept");
        assert!((out.achieved[3] - 0.0675).abs() < 1e-3, "{}", out.achieved);
        assert!(out.folding_violated.is_empty());
    }

    #[test]
    fn without_folding_bounds_the_yaw_authority_is_the_conventional_one() {
        // The 36 % reduction of sec:vehicleAgility: 0.0675 N m hinged is 64 % of the
        // thrust-only authority, ≈ 0.105 N m; a conventional quadcopter meets 0.1 N m exactly
        // (and the same request on the hinged vehicle folds an arm if forced through).
        let model = VehicleModel::experimental();
        let problem = AllocationProblem::new(
            &model,
            Configuration::Unfolded,
            &AllocationSettings::default(),
        )
        .unwrap()
        .without_folding_bounds();
        let mut a = HierarchicalAllocator::new(problem);
        let request = Vector4::new(0.624 * 9.81, 0.0, 0.0, 0.1);
        let out = a.allocate(&request);
        assert_eq!(out.status, Status::Exact);
        assert!((out.achieved - request).amax() < 1e-9);
        assert!(out.active.is_empty(), "{:?}", out.active);
        let hinged = clamp(Configuration::Unfolded).problem().folding * out.thrusts;
        assert!(
            hinged.min() < 0.0,
            "the conventional answer would fold an arm: {hinged}"
        );
        let limit = a
            .allocate(&Vector4::new(0.624 * 9.81, 0.0, 0.0, 1.0))
            .achieved[3];
        assert!(
            (limit * 0.641 - 0.0675).abs() < 2e-3,
            "conventional authority {limit}"
        );
    }

    #[test]
    fn once_roll_and_pitch_gave_way_as_much_yaw_as_fits_is_given_back() {
        // Four arms folded, δ = 5 mN m, offsets as the exact bound's c(ω) gives them.
        let m = VehicleModel::<f64>::experimental();
        let settings = AllocationSettings {
            folding_margin: 0.005,
            ..AllocationSettings::default()
        };
        let p = AllocationProblem::new(&m, Configuration::FourArmsFolded, &settings).unwrap();
        let mut a = HierarchicalAllocator::new(p);
        let offsets = FoldingOffsets::new(Vector4::new(0.0288, 0.0272, 0.0183, 0.0096));
        let call = p.call_bounds(&offsets);
        // With four arms folded the achieved torque is the coordinates (ρ r_x, ρ r_y, y r_z).
        let v = Vector4::new(0.0, 0.4, -3.7, -0.00115);
        let (out, step) = a.allocate_step(&v, &offsets);
        assert_eq!(step, ClampStep::RollPitch);
        let rho = out.achieved[2] / v[2];
        assert!(rho > 0.01 && rho < 0.1, "roll and pitch gave way: {rho}");
        assert!((out.achieved[1] / v[1] - rho).abs() < 1e-9, "together");
        let y = out.achieved[3] / v[3];
        assert!((y - 0.63).abs() < 0.01, "a part of the yaw came back: {y}");
        assert!(p.is_feasible_for(&out.raw_thrusts, &call, 1e-12));
        // It is all that fits: 1 % more of the requested yaw breaks a bound.
        let more = p.basis.column(3) * (v[3] * 0.01);
        assert!(!p.is_feasible_for(&(out.raw_thrusts + more), &call, 1e-9));
        // A smaller yaw request comes back whole while roll and pitch still give way.
        let v = Vector4::new(0.0, 0.1, -1.0, -0.002);
        let (out, step) = a.allocate_step(&v, &offsets);
        assert_eq!(step, ClampStep::RollPitch);
        assert!(out.achieved[2] / v[2] < 0.2);
        assert!((out.achieved[3] - v[3]).abs() < 1e-12, "{}", out.achieved);
        assert!(p.is_feasible_for(&out.raw_thrusts, &call, 1e-12));
    }
}
