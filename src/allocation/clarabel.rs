//! The allocation QP solved by Clarabel (host reference; feature `clarabel`).
//!
//! The QP of [`qp`](super::qp) is passed in thrust space — `P = Mᵀ S² M + λ I`,
//! `q = −Mᵀ S² v − λ u_ref`, the twelve rows `a_k u ≥ b_k` as `−a_k u + s = −b_k`, `s ≥ 0` —
//! independently of the coordinates the active-set solver uses. The solver is set up once and
//! only `q` is updated per request.

use clarabel::algebra::CscMatrix;
use clarabel::solver::{
    DefaultSettings, DefaultSettingsBuilder, DefaultSolver, IPSolver, SolverStatus,
    SupportedConeT::NonnegativeConeT,
};
use nalgebra::{DMatrix, DVector, Vector4};

use super::outcome::Allocation;
use super::problem::{is_finite_request, AllocationError, AllocationProblem};
use super::qp::{QpObjective, QpSettings};
use super::Allocator;

/// Clarabel on the allocation QP.
pub struct ClarabelAllocator {
    problem: AllocationProblem<f64>,
    objective: QpObjective<f64>,
    solver: DefaultSolver<f64>,
    multipliers: [f64; 12],
    last_status: Option<SolverStatus>,
    q_buffer: Vec<f64>,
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
        let b: Vec<f64> = problem.rhs.iter().map(|x| -x).collect();
        let q = vec![0.0; 4];
        let cones = [NonnegativeConeT(12)];
        let solver = DefaultSolver::new(&p, &q, &a, &b, &cones, settings()).map_err(|_| {
            AllocationError::SettingOutOfRange {
                field: "clarabel",
                value: f64::NAN,
            }
        })?;
        Ok(ClarabelAllocator {
            problem,
            objective,
            solver,
            multipliers: [0.0; 12],
            last_status: None,
            q_buffer: vec![0.0; 4],
        })
    }

    /// Solution polishing (as in OSQP): take the constraints whose dual exceeds their slack as
    /// active, solve that equality-constrained QP exactly (dense LU on the KKT system, in
    /// thrust space) and keep the result if it is primal and dual feasible. Interior-point
    /// iterates stop a small distance from the boundary; along the yaw direction, where the
    /// objective's curvature is small, that distance shows up in the thrusts.
    fn polish(
        &mut self,
        request: &Vector4<f64>,
        u: &Vector4<f64>,
        z: &[f64],
    ) -> Option<Vector4<f64>> {
        let p = &self.problem;
        let slacks = p.slacks(u);
        let active: Vec<usize> = (0..12).filter(|k| z[*k] > slacks[*k].max(0.0)).collect();
        let n = 4 + active.len();
        let mut kkt = DMatrix::<f64>::zeros(n, n);
        let mut rhs = DVector::<f64>::zeros(n);
        let h = &self.objective.hessian;
        let q = self.objective.linear_term_in_thrusts(request);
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
            rhs[4 + r] = p.rhs[*k];
        }
        let x = kkt.lu().solve(&rhs)?;
        let polished = Vector4::new(x[0], x[1], x[2], x[3]);
        let tol = 1e-12 * (1.0 + polished.amax());
        let feasible = p.slacks(&polished).iter().all(|s| *s >= -tol);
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

    /// Multipliers of the last allocation (Clarabel's dual `z`), in constraint order.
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

    fn allocate(&mut self, request: &Vector4<f64>) -> Allocation<f64> {
        if !is_finite_request(request) {
            self.last_status = None;
            return self.problem.non_finite();
        }
        let q = self.objective.linear_term_in_thrusts(request);
        self.q_buffer.copy_from_slice(q.as_slice());
        let ok = self.solver.update_q(&self.q_buffer).is_ok();
        if ok {
            self.solver.solve();
        }
        let sol = &self.solver.solution;
        self.last_status = Some(sol.status);
        let solved = ok
            && matches!(
                sol.status,
                SolverStatus::Solved | SolverStatus::AlmostSolved
            );
        let raw = Vector4::new(sol.x[0], sol.x[1], sol.x[2], sol.x[3]);
        if !solved || !raw.iter().all(|x| x.is_finite()) {
            let iterations = sol.iterations as u16;
            let mut out = self
                .problem
                .finish(request, self.problem.safe_thrusts, iterations);
            out.iteration_limit = true;
            return out;
        }
        for k in 0..12 {
            self.multipliers[k] = sol.z[k];
        }
        let iterations = sol.iterations as u16;
        let z: Vec<f64> = sol.z.clone();
        let raw = self.polish(request, &raw, &z).unwrap_or(raw);
        let u = self.problem.bounds.clamp(&raw);
        self.problem.finish(request, u, iterations)
    }
}
