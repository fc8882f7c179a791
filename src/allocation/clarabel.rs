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
use nalgebra::Vector4;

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
        f.debug_struct("ClarabelAllocator").field("problem", &self.problem).finish()
    }
}

fn settings() -> DefaultSettings<f64> {
    DefaultSettingsBuilder::default()
        .verbose(false)
        .tol_gap_abs(1e-11)
        .tol_gap_rel(1e-11)
        .tol_feas(1e-11)
        .tol_ktratio(1e-9)
        .max_iter(200)
        .build()
        .unwrap_or_default()
}

impl ClarabelAllocator {
    /// The solver for `problem` with `settings`.
    pub fn new(problem: AllocationProblem<f64>, qp: QpSettings<f64>) -> Result<Self, AllocationError> {
        qp.validate()?;
        let objective = QpObjective::new(&problem, &qp);
        let h = objective.hessian;
        // Upper triangle of P, column by column.
        let p_dense: Vec<Vec<f64>> =
            (0..4).map(|i| (0..4).map(|j| if j >= i { h[(i, j)] } else { 0.0 }).collect()).collect();
        let p = CscMatrix::from(&p_dense);
        let a_dense: Vec<Vec<f64>> =
            (0..12).map(|k| (0..4).map(|j| -problem.rows[k][j]).collect()).collect();
        let a = CscMatrix::from(&a_dense);
        let b: Vec<f64> = problem.rhs.iter().map(|x| -x).collect();
        let q = vec![0.0; 4];
        let cones = [NonnegativeConeT(12)];
        let solver = DefaultSolver::new(&p, &q, &a, &b, &cones, settings())
            .map_err(|_| AllocationError::SettingOutOfRange { field: "clarabel", value: f64::NAN })?;
        Ok(ClarabelAllocator {
            problem,
            objective,
            solver,
            multipliers: [0.0; 12],
            last_status: None,
            q_buffer: vec![0.0; 4],
        })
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
        let solved = ok && matches!(sol.status, SolverStatus::Solved | SolverStatus::AlmostSolved);
        let raw = Vector4::new(sol.x[0], sol.x[1], sol.x[2], sol.x[3]);
        if !solved || !raw.iter().all(|x| x.is_finite()) {
            let mut out = self.problem.finish(request, self.problem.safe_thrusts, sol.iterations as u16);
            out.iteration_limit = true;
            return out;
        }
        for k in 0..12 {
            self.multipliers[k] = sol.z[k];
        }
        let u = self.problem.bounds.clamp(&raw);
        self.problem.finish(request, u, sol.iterations as u16)
    }
}
