//! A structured primal-dual interior-point solver for the MPC QP.
//!
//! Mehrotra's predictor-corrector method on
//! min f(z) s.t. C z + s = d, s >= 0 (multipliers lambda >= 0), e' x_P = r (multiplier nu),
//! with the dynamics eliminated: the states are always the simulation of the inputs, so the
//! iterates satisfy the dynamics exactly and only the inequalities and the terminal equality carry
//! residuals. Each iteration factorises the Newton matrix once ([`newton`]: slacks eliminated
//! stage by stage, Riccati recursion over the horizon) and solves it twice, for the affine
//! (predictor) and the combined (corrector) direction, with centring sigma = (mu_aff / mu)^3 and
//! a step of 0.99 of the distance to the boundary.
//!
//! Termination, with eps = 1e-10 (stricter than Clarabel's default 1e-8: on these QPs the first
//! input is flat enough in the cost that 1e-8 leaves it uncertain by up to about 1e-3): primal residual <= eps (1 + max |d|), reduced dual residual <= eps (1 + max |grad f|),
//! complementarity s' lambda <= eps (1 + |f|). Infeasibility: when the multipliers grow beyond
//! 1e6, their normalised direction is tested as a Farkas certificate (C'lambda + nu grad h = 0 in
//! the reduced space and d' lambda + r nu < 0); a terminal constraint that the inputs cannot move
//! (standstill) with a nonzero residual is infeasible too. At most 60 iterations. When round-off
//! makes the residuals grow again (or at the limit), the best iterate is returned as
//! `AlmostSolved` if its residuals are within 1e-6 (Clarabel's reduced accuracy), else `Failed`
//! (or `MaxIterations`).

// Index loops over small fixed-size blocks read like the formulas they implement.
#![allow(clippy::needless_range_loop)]

mod newton;
mod parse;

use newton::Factor;
use parse::{Parsed, RowKind};

use crate::qp::{QpProblem, QpSolution, QpSolver, QpStatus};

/// Tolerance of an `AlmostSolved` answer at the iteration limit (like Clarabel's reduced accuracy).
const EPS_ALMOST: f64 = 1e-6;

/// Weight spread (largest over smallest inequality weight) from which the corrector step is
/// refined once.
const REFINE_SPREAD: f64 = 1e8;

/// Settings of the structured solver.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StructuredSettings {
    /// Relative tolerance of the residuals and the gap (1e-10).
    pub eps: f64,
    /// Iteration limit per solve (60).
    pub max_iter: u32,
    /// Safety rows that hold by more than this along the free response are left out first,
    /// then checked [m] (10).
    pub prune_margin: f64,
}

impl Default for StructuredSettings {
    fn default() -> Self {
        Self { eps: 1e-10, max_iter: 60, prune_margin: 10.0 }
    }
}

/// The structured interior-point solver (needs [`QpProblem::structure`]).
#[derive(Clone, Debug, Default)]
pub struct StructuredSolver {
    pub settings: StructuredSettings,
    /// Solves repeated because a left-out safety row was violated.
    pub resolves: u64,
}

#[derive(Clone)]
struct Point {
    u: Vec<[f64; 2]>,
    x: Vec<[f64; 4]>,
    iota: Vec<f64>,
}

fn forward(p: &Parsed, u: &[[f64; 2]]) -> Vec<[f64; 4]> {
    let mut x = vec![[0.0; 4]; p.h + 1];
    for t in 1..=p.h {
        let s = &p.stages[t];
        let prev = x[t - 1];
        x[t] = std::array::from_fn(|i| {
            (0..4).map(|l| s.a[i][l] * prev[l]).sum::<f64>() + s.b[i][0] * u[t][0] + s.b[i][1] * u[t][1] + s.c[i]
        });
    }
    x
}

fn row_value(p: &Parsed, r: usize, u: &[[f64; 2]], x: &[[f64; 4]], iota: &[f64]) -> f64 {
    let k = p.k;
    match p.rows[r] {
        RowKind::U { t, c } => c[0] * u[t][0] + c[1] * u[t][1],
        RowKind::X { t, c } => (0..4).map(|i| c[i] * x[t][i]).sum(),
        RowKind::Safety { t, c, k: l, a } => (0..4).map(|i| c[i] * x[t][i]).sum::<f64>() + a * iota[t * k + l],
        RowKind::Iota { t, k: l, a } => a * iota[t * k + l],
    }
}

/// The cost Hessian applied to z (the gradient without linear terms).
fn gradient_hess(p: &Parsed, z: &Point) -> (Vec<[f64; 2]>, Vec<[f64; 4]>, Vec<f64>) {
    let (h, k) = (p.h, p.k);
    let mut gu = vec![[0.0; 2]; h + 1];
    let mut gx = vec![[0.0; 4]; h + 1];
    let mut gi = vec![0.0; (h + 1) * k];
    for t in 1..=h {
        let s = &p.stages[t];
        gu[t] = std::array::from_fn(|i| s.r_diag[i] * z.u[t][i]);
        gx[t] = std::array::from_fn(|i| s.q_diag[i] * z.x[t][i]);
        let zeta: f64 = z.iota[t * k..(t + 1) * k].iter().sum();
        for l in 0..k {
            gi[t * k + l] = s.iota_diag[l] * z.iota[t * k + l] + s.zeta_w * zeta;
        }
    }
    (gu, gx, gi)
}

/// Full-space gradient of f, per stage: the Hessian part plus the linear costs.
fn gradient(p: &Parsed, z: &Point) -> (Vec<[f64; 2]>, Vec<[f64; 4]>, Vec<f64>) {
    let k = p.k;
    let (mut gu, mut gx, mut gi) = gradient_hess(p, z);
    for t in 1..=p.h {
        let s = &p.stages[t];
        for i in 0..2 {
            gu[t][i] += s.r_lin[i];
        }
        for i in 0..4 {
            gx[t][i] += s.q_lin[i];
        }
        for l in 0..k {
            gi[t * k + l] += s.iota_lin[l] + s.zeta_lin;
        }
    }
    (gu, gx, gi)
}

fn add_ct(p: &Parsed, m: &[f64], gu: &mut [[f64; 2]], gx: &mut [[f64; 4]], gi: &mut [f64]) {
    let k = p.k;
    for (r, row) in p.rows.iter().enumerate() {
        let mr = m[r];
        match *row {
            RowKind::U { t, c } => (0..2).for_each(|i| gu[t][i] += mr * c[i]),
            RowKind::X { t, c } => (0..4).for_each(|i| gx[t][i] += mr * c[i]),
            RowKind::Safety { t, c, k: l, a } => {
                (0..4).for_each(|i| gx[t][i] += mr * c[i]);
                gi[t * k + l] += mr * a;
            }
            RowKind::Iota { t, k: l, a } => gi[t * k + l] += mr * a,
        }
    }
}

/// dst += src for stage-indexed gradients.
fn add_into(dst: (&mut [[f64; 2]], &mut [[f64; 4]], &mut [f64]), src: (&[[f64; 2]], &[[f64; 4]], &[f64])) {
    for (d, s) in dst.0.iter_mut().zip(src.0) {
        d[0] += s[0];
        d[1] += s[1];
    }
    for (d, s) in dst.1.iter_mut().zip(src.1) {
        for i in 0..4 {
            d[i] += s[i];
        }
    }
    for (d, s) in dst.2.iter_mut().zip(src.2) {
        *d += s;
    }
}

/// Reduced (dynamics-eliminated) gradient norm of a full-space gradient plus nu e on x_P.
fn reduced_norm(p: &Parsed, gu: &[[f64; 2]], gx: &[[f64; 4]], gi: &[f64], nu: f64) -> f64 {
    let h = p.h;
    let mut adj: [f64; 4] = std::array::from_fn(|i| gx[h][i] + nu * p.term_e[i]);
    let mut worst = 0.0f64;
    for t in 1..=h {
        for l in 0..p.k {
            if !p.stages[t].iota_fixed[l] {
                worst = worst.max(gi[t * p.k + l].abs());
            }
        }
    }
    for t in (1..=h).rev() {
        let s = &p.stages[t];
        for j in 0..2 {
            let r = gu[t][j] + (0..4).map(|i| s.b[i][j] * adj[i]).sum::<f64>();
            worst = worst.max(r.abs());
        }
        if t > 1 {
            adj = std::array::from_fn(|j| gx[t - 1][j] + (0..4).map(|i| s.a[i][j] * adj[i]).sum::<f64>());
        }
    }
    worst
}

/// Objective value from the stage data.
fn objective(p: &Parsed, z: &Point) -> f64 {
    let k = p.k;
    let mut f = 0.0;
    for t in 1..=p.h {
        let s = &p.stages[t];
        for i in 0..2 {
            f += 0.5 * s.r_diag[i] * z.u[t][i] * z.u[t][i] + s.r_lin[i] * z.u[t][i];
        }
        for i in 0..4 {
            f += 0.5 * s.q_diag[i] * z.x[t][i] * z.x[t][i] + s.q_lin[i] * z.x[t][i];
        }
        let io = &z.iota[t * k..(t + 1) * k];
        let zeta: f64 = io.iter().sum();
        f += 0.5 * s.zeta_w * zeta * zeta + s.zeta_lin * zeta;
        for l in 0..k {
            f += 0.5 * s.iota_diag[l] * io[l] * io[l] + s.iota_lin[l] * io[l];
        }
    }
    f
}

fn max_step(v: &[f64], dv: &[f64]) -> f64 {
    v.iter().zip(dv).filter(|(_, d)| **d < 0.0).map(|(v, d)| -v / d).fold(1.0, f64::min)
}

impl StructuredSolver {
    fn fail(qp: &QpProblem, status: QpStatus, it: u32) -> QpSolution {
        QpSolution { status, x: vec![0.0; qp.n], objective: f64::NAN, iterations: it }
    }

    fn full_vector(p: &Parsed, z: &Point, n: usize) -> Vec<f64> {
        let (h, k, kf) = (p.h, p.k, p.k_full);
        let mut v = vec![0.0; n];
        for t in 1..=h {
            v[2 * (t - 1)] = z.u[t][0];
            v[2 * (t - 1) + 1] = z.u[t][1];
            for i in 0..4 {
                v[2 * h + 4 * (t - 1) + i] = z.x[t][i];
            }
            let mut zeta = 0.0;
            for l in 0..k {
                if let Some(q) = p.qp_slack(t, l) {
                    v[6 * h + (t - 1) * kf + q] = z.iota[t * k + l];
                }
                zeta += z.iota[t * k + l];
            }
            v[6 * h + kf * h + t - 1] = zeta;
        }
        v
    }
}

impl QpSolver for StructuredSolver {
    fn name(&self) -> &str {
        "structured"
    }
    fn solve(&mut self, qp: &QpProblem) -> QpSolution {
        let Ok(full) = parse::parse(qp) else { return Self::fail(qp, QpStatus::Failed, 0) };
        // Leave out the safety rows that hold by more than `prune_margin` along the free response
        // (inputs zero); after the solve every left-out row is checked (with its slack at zero)
        // and the violated ones are added back for another solve, until none is violated. A
        // left-out row that holds has an inactive, zero slack at the full problem's optimum too,
        // so the optimum is the full problem's.
        let free = forward(&full, &vec![[0.0; 2]; full.h + 1]);
        let zero_iota = vec![0.0; (full.h + 1) * full.k];
        let zero_u = vec![[0.0; 2]; full.h + 1];
        let mut keep: Vec<bool> = (0..full.rows.len())
            .map(|r| match full.rows[r] {
                RowKind::Safety { .. } => {
                    full.rhs[r] - row_value(&full, r, &zero_u, &free, &zero_iota) <= self.settings.prune_margin
                }
                _ => true,
            })
            .collect();
        let mut iterations = 0;
        loop {
            let (sub, _) = full.subset(&keep);
            let mut sol = self.solve_parsed(qp, &sub);
            iterations += sol.iterations;
            sol.iterations = iterations;
            if !sol.status.is_usable() {
                return sol;
            }
            let (u, x, iota) = unpack(&full, &sol.x);
            let mut added = false;
            for r in 0..full.rows.len() {
                if !keep[r] && row_value(&full, r, &u, &x, &iota) > full.rhs[r] + 1e-9 * (1.0 + full.rhs[r].abs()) {
                    keep[r] = true;
                    added = true;
                }
            }
            if !added {
                return sol;
            }
            self.resolves += 1;
        }
    }
}

/// The stage vectors of a full solution vector.
fn unpack(p: &Parsed, v: &[f64]) -> (Vec<[f64; 2]>, Vec<[f64; 4]>, Vec<f64>) {
    let (h, k) = (p.h, p.k);
    let mut u = vec![[0.0; 2]; h + 1];
    let mut x = vec![[0.0; 4]; h + 1];
    let mut iota = vec![0.0; (h + 1) * k];
    for t in 1..=h {
        u[t] = [v[2 * (t - 1)], v[2 * (t - 1) + 1]];
        x[t] = std::array::from_fn(|i| v[2 * h + 4 * (t - 1) + i]);
        for l in 0..k {
            iota[t * k + l] = v[6 * h + (t - 1) * k + l];
        }
    }
    (u, x, iota)
}

impl StructuredSolver {
    fn solve_parsed(&mut self, qp: &QpProblem, p: &Parsed) -> QpSolution {
        let (h, k, m) = (p.h, p.k, p.rows.len());
        let eps = self.settings.eps;
        let u0 = vec![[0.0; 2]; h + 1];
        let x0 = forward(p, &u0);
        let mut z = Point { x: x0.clone(), u: u0, iota: vec![0.0; (h + 1) * k] };
        let zbar_rows: Vec<f64> = (0..m).map(|r| row_value(p, r, &z.u, &z.x, &z.iota)).collect();
        let e_red = p.term_rhs - (0..4).map(|i| p.term_e[i] * x0[h][i]).sum::<f64>();
        let mut s: Vec<f64> = (0..m).map(|r| (p.rhs[r] - zbar_rows[r]).max(1.0)).collect();
        let mut lam = vec![1.0; m];
        let mut nu = 0.0;
        let d_scale = 1.0 + p.rhs.iter().fold(0.0f64, |a, v| a.max(v.abs()));
        let mut best: Option<(f64, Point)> = None;
        for it in 0..self.settings.max_iter {
            let cz: Vec<f64> = (0..m).map(|r| row_value(p, r, &z.u, &z.x, &z.iota)).collect();
            let ri: Vec<f64> = (0..m).map(|r| cz[r] + s[r] - p.rhs[r]).collect();
            let re = (0..4).map(|i| p.term_e[i] * z.x[h][i]).sum::<f64>() - p.term_rhs;
            let (fu, fx, fi) = gradient(p, &z);
            let gscale = 1.0
                + fu.iter().flatten().chain(fx.iter().flatten()).chain(fi.iter()).fold(0.0f64, |a, v| a.max(v.abs()));
            let (mut cu, mut cx, mut ci) = (vec![[0.0; 2]; h + 1], vec![[0.0; 4]; h + 1], vec![0.0; (h + 1) * k]);
            add_ct(p, &lam, &mut cu, &mut cx, &mut ci);
            let ct_scale =
                cu.iter().flatten().chain(cx.iter().flatten()).chain(ci.iter()).fold(0.0f64, |a, v| a.max(v.abs()));
            let gscale = gscale.max(1.0 + ct_scale);
            let (mut gu, mut gx, mut gi) = (fu.clone(), fx.clone(), fi.clone());
            add_into((&mut gu, &mut gx, &mut gi), (&cu, &cx, &ci));
            let dual = reduced_norm(p, &gu, &gx, &gi, nu);
            let primal = ri.iter().fold(re.abs(), |a, v| a.max(v.abs()));
            let gap: f64 = s.iter().zip(&lam).map(|(a, b)| a * b).sum();
            let fval = objective(p, &z);
            let score = (primal / d_scale).max(dual / gscale).max(gap / (1.0 + fval.abs()));
            if score <= eps {
                let full = Self::full_vector(p, &z, qp.n);
                let objective = qp.objective(&full);
                return QpSolution { status: QpStatus::Solved, x: full, objective, iterations: it };
            }
            if best.as_ref().is_none_or(|b: &(f64, Point)| score < b.0) {
                best = Some((score, z.clone()));
            }
            // Round-off can make the dual residual grow again once the gap is tiny; stop then,
            // and answer with the best iterate when it is within the reduced tolerance.
            let diverging = best.as_ref().is_some_and(|b| b.0 <= EPS_ALMOST && score > 1e3 * b.0);
            if diverging || it + 1 == self.settings.max_iter {
                if let Some((b, zb)) = best.take().filter(|b| b.0 <= EPS_ALMOST) {
                    let x = Self::full_vector(p, &zb, qp.n);
                    let objective = qp.objective(&x);
                    let status = if b <= eps { QpStatus::Solved } else { QpStatus::AlmostSolved };
                    return QpSolution { status, x, objective, iterations: it };
                }
                if diverging {
                    return Self::fail(qp, QpStatus::Failed, it);
                }
            }
            // Farkas test on the normalised multipliers.
            let rho = lam.iter().fold(nu.abs(), |a, v| a.max(*v));
            if rho > 1e6 {
                let lh: Vec<f64> = lam.iter().map(|l| l / rho).collect();
                let (mut cu, mut cx, mut ci) = (vec![[0.0; 2]; h + 1], vec![[0.0; 4]; h + 1], vec![0.0; (h + 1) * k]);
                add_ct(p, &lh, &mut cu, &mut cx, &mut ci);
                let res = reduced_norm(p, &cu, &cx, &ci, nu / rho);
                let cert: f64 = (0..m).map(|r| lh[r] * (p.rhs[r] - zbar_rows[r])).sum::<f64>() + nu / rho * e_red;
                if res <= 1e-6 && cert < -1e-6 {
                    return Self::fail(qp, QpStatus::PrimalInfeasible, it);
                }
            }
            let mu = gap / m as f64;
            let w: Vec<f64> = (0..m).map(|r| lam[r] / s[r]).collect();
            let Some(f) = Factor::new(p, &w) else { return Self::fail(qp, QpStatus::Failed, it) };
            let direction = |rc: &[f64], refine: bool| {
                let mult: Vec<f64> = (0..m).map(|r| lam[r] + w[r] * ri[r] - rc[r] / s[r]).collect();
                let (mut gu, mut gx, mut gi) = (fu.clone(), fx.clone(), fi.clone());
                add_ct(p, &mult, &mut gu, &mut gx, &mut gi);
                let mut step = f.solve(p, &gu, &gx, &gi, re)?;
                let mut dcz: Vec<f64> = (0..m).map(|r| row_value(p, r, &step.du, &step.dx, &step.di)).collect();
                let mut dl: Vec<f64> = (0..m).map(|r| w[r] * (dcz[r] + ri[r]) - rc[r] / s[r]).collect();
                if !refine {
                    let ds: Vec<f64> = (0..m).map(|r| -ri[r] - dcz[r]).collect();
                    return Some((step, ds, dl));
                }
                // One step of iterative refinement (for the step taken, not for the predictor that
                // only sizes the centring): near the optimum the weights of active rows
                // are huge and dl loses digits; solve again for the remaining stationarity error
                // e = grad f + H dz + C'(lambda + dl) + nu grad h.
                let zz = Point { u: step.du.clone(), x: step.dx.clone(), iota: step.di.clone() };
                let (mut eu, mut ex, mut ei) = gradient_hess(p, &zz);
                let lnew: Vec<f64> = (0..m).map(|r| lam[r] + dl[r]).collect();
                add_ct(p, &lnew, &mut eu, &mut ex, &mut ei);
                add_into((&mut eu, &mut ex, &mut ei), (&fu, &fx, &fi));
                for i in 0..4 {
                    ex[h][i] += step.nu * p.term_e[i];
                }
                let corr = f.solve(p, &eu, &ex, &ei, 0.0)?;
                for t in 1..=h {
                    for i in 0..2 {
                        step.du[t][i] += corr.du[t][i];
                    }
                    for i in 0..4 {
                        step.dx[t][i] += corr.dx[t][i];
                    }
                }
                for (d, c) in step.di.iter_mut().zip(&corr.di) {
                    *d += c;
                }
                step.nu += corr.nu;
                for r in 0..m {
                    let dc = row_value(p, r, &corr.du, &corr.dx, &corr.di);
                    dcz[r] += dc;
                    dl[r] += w[r] * dc;
                }
                let ds: Vec<f64> = (0..m).map(|r| -ri[r] - dcz[r]).collect();
                Some((step, ds, dl))
            };
            let rc_aff: Vec<f64> = (0..m).map(|r| s[r] * lam[r]).collect();
            let Some((_, ds_a, dl_a)) = direction(&rc_aff, false) else {
                return Self::fail(qp, QpStatus::PrimalInfeasible, it);
            };
            let a_aff = max_step(&s, &ds_a).min(max_step(&lam, &dl_a));
            let mu_aff: f64 =
                (0..m).map(|r| (s[r] + a_aff * ds_a[r]) * (lam[r] + a_aff * dl_a[r])).sum::<f64>() / m as f64;
            let sigma = (mu_aff / mu).clamp(0.0, 1.0).powi(3);
            let rc: Vec<f64> = (0..m).map(|r| s[r] * lam[r] + ds_a[r] * dl_a[r] - sigma * mu).collect();
            // Refinement only pays once the weights spread far apart (near the optimum, where the
            // weights of the active rows grow without bound and dl loses digits).
            let (wmin, wmax) = w.iter().fold((f64::INFINITY, 0.0f64), |(a, b), &v| (a.min(v), b.max(v)));
            let refine = wmax > REFINE_SPREAD * wmin.max(f64::MIN_POSITIVE);
            let Some((step, ds, dl)) = direction(&rc, refine) else {
                return Self::fail(qp, QpStatus::PrimalInfeasible, it);
            };
            let alpha = (0.99 * max_step(&s, &ds).min(max_step(&lam, &dl))).min(1.0);
            for t in 1..=h {
                for i in 0..2 {
                    z.u[t][i] += alpha * step.du[t][i];
                }
                for l in 0..k {
                    z.iota[t * k + l] += alpha * step.di[t * k + l];
                }
            }
            z.x = forward(p, &z.u);
            for r in 0..m {
                s[r] += alpha * ds[r];
                lam[r] += alpha * dl[r];
            }
            nu += alpha * (step.nu - nu);
        }
        Self::fail(qp, QpStatus::MaxIterations, self.settings.max_iter)
    }
}
