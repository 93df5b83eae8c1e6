//! The Clarabel backend of [`QpSolver`].

use clarabel::algebra::CscMatrix;
use clarabel::solver::{
    DefaultSettings, DefaultSettingsBuilder, DefaultSolver, IPSolver, SolverStatus, SupportedConeT,
};

use crate::qp::{QpProblem, QpSolution, QpSolver, QpStatus};

/// Clarabel with its default tolerances (feasibility and gap 1e-8), quiet.
pub struct ClarabelSolver {
    settings: DefaultSettings<f64>,
}

impl Default for ClarabelSolver {
    fn default() -> Self {
        let settings = DefaultSettingsBuilder::default().verbose(false).build().expect("valid settings");
        Self { settings }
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

impl QpSolver for ClarabelSolver {
    fn name(&self) -> &str {
        "clarabel"
    }

    fn solve(&mut self, qp: &QpProblem) -> QpSolution {
        let p = to_csc(qp.n, qp.n, &qp.p);
        let a = to_csc(qp.m(), qp.n, &qp.a);
        let mut cones = Vec::new();
        if qp.m_eq > 0 {
            cones.push(SupportedConeT::ZeroConeT(qp.m_eq));
        }
        if qp.m() > qp.m_eq {
            cones.push(SupportedConeT::NonnegativeConeT(qp.m() - qp.m_eq));
        }
        let failed =
            |it| QpSolution { status: QpStatus::Failed, x: vec![0.0; qp.n], objective: f64::NAN, iterations: it };
        let Ok(mut solver) = DefaultSolver::new(&p, &qp.q, &a, &qp.b, &cones, self.settings.clone()) else {
            return failed(0);
        };
        solver.solve();
        let s = &solver.solution;
        let status = match s.status {
            SolverStatus::Solved => QpStatus::Solved,
            SolverStatus::AlmostSolved => QpStatus::AlmostSolved,
            SolverStatus::PrimalInfeasible | SolverStatus::AlmostPrimalInfeasible => QpStatus::PrimalInfeasible,
            SolverStatus::DualInfeasible | SolverStatus::AlmostDualInfeasible => QpStatus::DualInfeasible,
            SolverStatus::MaxIterations => QpStatus::MaxIterations,
            _ => QpStatus::Failed,
        };
        QpSolution { status, x: s.x.clone(), objective: s.obj_val, iterations: s.iterations }
    }
}
