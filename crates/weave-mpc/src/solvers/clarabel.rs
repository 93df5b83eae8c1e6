//! The Clarabel backend of [`QpSolver`].
//!
//! The solver object is kept between solves: when a new QP has the same sparsity pattern as the
//! previous one (every MPC QP of a horizon does: structural zeros are kept), its data are written
//! into the existing solver in place (`update_P/q/A/b`) instead of building a new one. In-place
//! updates need presolve off and structural zeros kept, which these settings guarantee.
//! Tolerances are Clarabel's defaults (gap and feasibility 1e-8).

use clarabel::algebra::CscMatrix;
use clarabel::solver::{
    DefaultSettings, DefaultSettingsBuilder, DefaultSolver, IPSolver, SolverStatus, SupportedConeT,
};

use crate::qp::{QpProblem, QpSolution, QpSolver, QpStatus};

struct Cached {
    solver: DefaultSolver<f64>,
    p_pattern: (Vec<usize>, Vec<usize>),
    a_pattern: (Vec<usize>, Vec<usize>),
    m_eq: usize,
}

/// Clarabel, quiet, presolve off so that data can be updated in place.
pub struct ClarabelSolver {
    settings: DefaultSettings<f64>,
    cached: Option<Cached>,
    /// Solves that reused the solver object.
    pub in_place_updates: u64,
}

impl Default for ClarabelSolver {
    fn default() -> Self {
        Self::with_tolerance(1e-8)
    }
}

impl ClarabelSolver {
    /// Clarabel with feasibility and gap tolerances `eps` (absolute and relative).
    pub fn with_tolerance(eps: f64) -> Self {
        let settings = DefaultSettingsBuilder::default()
            .verbose(false)
            .presolve_enable(false)
            .input_sparse_dropzeros(false)
            .tol_gap_abs(eps)
            .tol_gap_rel(eps)
            .tol_feas(eps)
            .build()
            .expect("valid settings");
        Self { settings, cached: None, in_place_updates: 0 }
    }
}

/// Triplets to CSC, duplicates summed, structural zeros kept.
pub fn to_csc(m: usize, n: usize, entries: &[(usize, usize, f64)]) -> CscMatrix<f64> {
    let mut e: Vec<(usize, usize, f64)> = entries.to_vec();
    e.sort_by_key(|&(i, j, _)| (j, i));
    let mut colptr = vec![0usize; n + 1];
    let mut rowval = Vec::with_capacity(e.len());
    let mut nzval: Vec<f64> = Vec::with_capacity(e.len());
    let mut last: Option<(usize, usize)> = None;
    for (i, j, v) in e {
        if last == Some((i, j)) {
            *nzval.last_mut().expect("entry exists") += v;
            continue;
        }
        rowval.push(i);
        nzval.push(v);
        colptr[j + 1] += 1;
        last = Some((i, j));
    }
    for j in 0..n {
        colptr[j + 1] += colptr[j];
    }
    CscMatrix::new(m, n, colptr, rowval, nzval)
}

fn status_of(s: SolverStatus) -> QpStatus {
    match s {
        SolverStatus::Solved => QpStatus::Solved,
        SolverStatus::AlmostSolved => QpStatus::AlmostSolved,
        SolverStatus::PrimalInfeasible | SolverStatus::AlmostPrimalInfeasible => QpStatus::PrimalInfeasible,
        SolverStatus::DualInfeasible | SolverStatus::AlmostDualInfeasible => QpStatus::DualInfeasible,
        SolverStatus::MaxIterations => QpStatus::MaxIterations,
        _ => QpStatus::Failed,
    }
}

impl ClarabelSolver {
    fn try_update(&mut self, p: &CscMatrix<f64>, a: &CscMatrix<f64>, qp: &QpProblem) -> bool {
        let Some(c) = self.cached.as_mut() else { return false };
        if c.m_eq != qp.m_eq
            || c.p_pattern.0 != p.colptr
            || c.p_pattern.1 != p.rowval
            || c.a_pattern.0 != a.colptr
            || c.a_pattern.1 != a.rowval
        {
            return false;
        }
        let s = &mut c.solver;
        s.update_P(&p.nzval).is_ok()
            && s.update_q(&qp.q).is_ok()
            && s.update_A(&a.nzval).is_ok()
            && s.update_b(&qp.b).is_ok()
    }
}

impl QpSolver for ClarabelSolver {
    fn name(&self) -> &str {
        "clarabel"
    }

    fn solve(&mut self, qp: &QpProblem) -> QpSolution {
        let p = to_csc(qp.n, qp.n, &qp.p);
        let a = to_csc(qp.m(), qp.n, &qp.a);
        if self.try_update(&p, &a, qp) {
            self.in_place_updates += 1;
        } else {
            let mut cones = Vec::new();
            if qp.m_eq > 0 {
                cones.push(SupportedConeT::ZeroConeT(qp.m_eq));
            }
            if qp.m() > qp.m_eq {
                cones.push(SupportedConeT::NonnegativeConeT(qp.m() - qp.m_eq));
            }
            match DefaultSolver::new(&p, &qp.q, &a, &qp.b, &cones, self.settings.clone()) {
                Ok(solver) => {
                    self.cached = Some(Cached {
                        solver,
                        p_pattern: (p.colptr.clone(), p.rowval.clone()),
                        a_pattern: (a.colptr.clone(), a.rowval.clone()),
                        m_eq: qp.m_eq,
                    })
                }
                Err(_) => {
                    self.cached = None;
                    return QpSolution {
                        status: QpStatus::Failed,
                        x: vec![0.0; qp.n],
                        objective: f64::NAN,
                        iterations: 0,
                    };
                }
            }
        }
        let c = self.cached.as_mut().expect("solver present");
        c.solver.solve();
        let s = &c.solver.solution;
        QpSolution { status: status_of(s.status), x: s.x.clone(), objective: s.obj_val, iterations: s.iterations }
    }
}
