//! The allocation QP solved by Clarabel (host reference; feature `clarabel`).
//!
//! The QP of [`qp`](super::qp) is passed in thrust space — `P = Mᵀ S² M + λ I`,
//! `q = −Mᵀ S² v − λ u_ref`, the twelve rows `a_k u ≥ b_k` as `−a_k u + s = −b_k`, `s ≥ 0` —
//! independently of the coordinates the active-set solver uses. The solver is set up once;
//! per request `q` is updated, and `b` when the call's folding offsets change (a released
//! arm's row gets `b = −10³ N m`, which no thrusts in the box can reach).
//!
//! Outcomes: `Solved`/`AlmostSolved` → [`Termination::Optimal`] (polished);
//! primal infeasibility (the call's `c + δ` cannot be met) → the margin LP's thrusts,
//! [`Termination::MarginsUnreachable`]; anything else → the hierarchical clamp's thrusts,
//! [`Termination::SolverFailed`].

use clarabel::algebra::CscMatrix;
use clarabel::solver::{
    DefaultSettings, DefaultSettingsBuilder, DefaultSolver, IPSolver, SolverStatus,
    SupportedConeT::NonnegativeConeT,
};
use nalgebra::{DMatrix, DVector, Vector4};

use super::hierarchical::HierarchicalAllocator;
use super::holding_margin::HoldingMargin;
use super::outcome::{Allocation, Termination};
use super::problem::{
    is_finite_request, AllocationError, AllocationProblem, CallBounds, FoldingOffsets,
};
use super::qp::{QpObjective, QpSettings};
use super::Allocator;

/// Right-hand side of a released folding row (N m): below anything `G u` reaches in the box.
const RELEASED_ROW: f64 = -1e3;

/// Clarabel on the allocation QP.
pub struct ClarabelAllocator {
    problem: AllocationProblem<f64>,
    objective: QpObjective<f64>,
    solver: DefaultSolver<f64>,
    fallback: HierarchicalAllocator<f64>,
    margin: HoldingMargin<f64>,
    multipliers: [f64; 12],
    last_status: Option<SolverStatus>,
    q_buffer: Vec<f64>,
    b_buffer: Vec<f64>,
}

impl std::fmt::Debug for ClarabelAllocator {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("ClarabelAllocator")
            .field("problem", &self.problem)
            .finish()
    }
}

fn settings() -> DefaultSettings<f64> {
    DefaultSettingsBuilder::default()
        .verbose(false)
        .tol_gap_abs(1e-14)
        .tol_gap_rel(1e-14)
        .tol_feas(1e-13)
        .tol_ktratio(1e-12)
        .max_iter(200)
        .static_regularization_constant(1e-12)
        .iterative_refinement_reltol(1e-15)
        .iterative_refinement_abstol(1e-15)
        .iterative_refinement_max_iter(20)
        .build()
        .unwrap_or_default()
}

impl ClarabelAllocator {
    /// The solver for `problem` with `settings`.
    pub fn new(
        problem: AllocationProblem<f64>,
        qp: QpSettings<f64>,
    ) -> Result<Self, AllocationError> {
        qp.validate()?;
        let objective = QpObjective::new(&problem, &qp);
        let h = objective.hessian;
        // Upper triangle of P, column by column.
        let p_dense: Vec<Vec<f64>> = (0..4)
            .map(|i| {
                (0..4)
                    .map(|j| if j >= i { h[(i, j)] } else { 0.0 })
                    .collect()
            })
            .collect();
        let p = CscMatrix::from(&p_dense);
        let a_dense: Vec<Vec<f64>> = (0..12)
            .map(|k| (0..4).map(|j| -problem.rows[k][j]).collect())
            .collect();
        let a = CscMatrix::from(&a_dense);
        let call = problem.call_bounds(&FoldingOffsets::none());
        let b = Self::rhs(&call);
        let q = vec![0.0; 4];
        let cones = [NonnegativeConeT(12)];
        let solver = DefaultSolver::new(&p, &q, &a, &b, &cones, settings())
            .map_err(|_| AllocationError::SolverSetup)?;
        Ok(ClarabelAllocator {
            fallback: HierarchicalAllocator::new(problem),
            margin: HoldingMargin::new(&problem),
            problem,
            objective,
            solver,
            multipliers: [0.0; 12],
            last_status: None,
            q_buffer: vec![0.0; 4],
            b_buffer: b,
        })
    }

    /// Clarabel's `b` of one call: `−b_k`, released rows at [`RELEASED_ROW`].
    fn rhs(call: &CallBounds<f64>) -> Vec<f64> {
        (0..12)
            .map(|k| {
                if call.enabled.contains(k) {
                    -call.rhs[k]
                } else {
                    -RELEASED_ROW
                }
            })
            .collect()
    }

    /// Solution polishing (as in OSQP): take the constraints whose dual exceeds their slack as
    /// active, solve that equality-constrained QP exactly (dense LU on the KKT system, in
    /// thrust space) and keep the result if it is primal and dual feasible. Interior-point
    /// iterates stop a small distance from the boundary; along the yaw direction, where the
    /// objective's curvature is small, that distance shows up in the thrusts.
    fn polish(
        &mut self,
        request: &Vector4<f64>,
        call: &CallBounds<f64>,
        u: &Vector4<f64>,
        z: &[f64],
    ) -> Option<Vector4<f64>> {
        let p = &self.problem;
        let slacks = p.call_slacks(u, call);
        let active: Vec<usize> = call
            .enabled
            .iter()
            .filter(|k| z[*k] > slacks[*k].max(0.0))
            .collect();
        let n = 4 + active.len();
        let mut kkt = DMatrix::<f64>::zeros(n, n);
        let mut rhs = DVector::<f64>::zeros(n);
        let h = &self.objective.hessian;
        let q = self.objective.linear_term(request);
        for i in 0..4 {
            for j in 0..4 {
                kkt[(i, j)] = h[(i, j)];
            }
            rhs[i] = -q[i];
        }
        for (r, k) in active.iter().enumerate() {
            for j in 0..4 {
                kkt[(4 + r, j)] = p.rows[*k][j];
                kkt[(j, 4 + r)] = -p.rows[*k][j];
            }
            rhs[4 + r] = call.rhs[*k];
        }
        let x = kkt.lu().solve(&rhs)?;
        let polished = Vector4::new(x[0], x[1], x[2], x[3]);
        let tol = 1e-12 * (1.0 + polished.amax());
        let feasible = p.is_feasible_for(&polished, call, tol);
        let dual_ok = (0..active.len()).all(|r| x[4 + r] >= -1e-12);
        if !(feasible && dual_ok && x.iter().all(|v| v.is_finite())) {
            return None;
        }
        self.multipliers = [0.0; 12];
        for (r, k) in active.iter().enumerate() {
            self.multipliers[*k] = x[4 + r].max(0.0);
        }
        Some(polished)
    }

    /// Multipliers of the last allocation (Clarabel's dual `z`, polished), in constraint
    /// order.
    pub fn multipliers(&self) -> &[f64; 12] {
        &self.multipliers
    }

    /// Clarabel's status for the last allocation.
    pub fn last_status(&self) -> Option<SolverStatus> {
        self.last_status
    }

    /// The objective.
    pub fn objective(&self) -> &QpObjective<f64> {
        &self.objective
    }
}

impl Allocator<f64> for ClarabelAllocator {
    fn problem(&self) -> &AllocationProblem<f64> {
        &self.problem
    }

    fn allocate_with(
        &mut self,
        request: &Vector4<f64>,
        offsets: &FoldingOffsets<f64>,
    ) -> Allocation<f64> {
        self.multipliers = [0.0; 12];
        if !is_finite_request(request) || !offsets.is_finite() {
            self.last_status = None;
            return self.problem.non_finite();
        }
        let v = self.problem.within_reach(request);
        let call = self.problem.call_bounds(offsets);
        let b = Self::rhs(&call);
        let mut ok = true;
        if b != self.b_buffer {
            self.b_buffer = b;
            ok &= self.solver.update_b(&self.b_buffer).is_ok();
        }
        let q = self.objective.linear_term(&v);
        self.q_buffer.copy_from_slice(q.as_slice());
        ok &= self.solver.update_q(&self.q_buffer).is_ok();
        if ok {
            self.solver.solve();
        }
        let sol = &self.solver.solution;
        self.last_status = Some(sol.status);
        let iterations = u16::try_from(sol.iterations).unwrap_or(u16::MAX);
        let raw = Vector4::new(sol.x[0], sol.x[1], sol.x[2], sol.x[3]);
        let finite = raw.iter().all(|x| x.is_finite());
        match sol.status {
            SolverStatus::Solved | SolverStatus::AlmostSolved if ok && finite => {
                for k in 0..12 {
                    self.multipliers[k] = sol.z[k];
                }
                let z: Vec<f64> = sol.z.clone();
                let u = self.polish(&v, &call, &raw, &z).unwrap_or(raw);
                self.problem
                    .finish(request, u, &call, iterations, Termination::Optimal)
            }
            SolverStatus::PrimalInfeasible | SolverStatus::AlmostPrimalInfeasible if ok => {
                let (u, _) = self.margin.maximise(&self.problem, &call);
                self.problem.finish(
                    request,
                    u,
                    &call,
                    iterations,
                    Termination::MarginsUnreachable,
                )
            }
            _ => {
                let mut out = self.fallback.allocate_with(request, offsets);
                out.termination = Termination::SolverFailed;
                out.iterations = iterations;
                out
            }
        }
    }
}
