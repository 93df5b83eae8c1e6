//! The Newton system of the interior-point method, solved stage by stage.
//!
//! With inequality weights w = lambda / s the Newton step minimises a quadratic model whose
//! Hessian is the cost Hessian plus C' W C. Every inequality row touches one stage, so that
//! Hessian is block diagonal per stage: a 2 x 2 block for u_{t-1}, a 4 x 4 block for x_t, and for
//! the slacks iota_t a diagonal D plus the rank-one term zeta_w 1 1' (from zeta_t = 1' iota_t),
//! coupled to x_t by X = sum_rows w a g'. The slacks are eliminated first,
//! M = D + zeta_w 1 1' being inverted by the Sherman-Morrison formula, which leaves
//! H_x,eff = H_xx - X' M^-1 X. The remaining problem over (u, x) with the dynamics is solved by a
//! backward Riccati recursion and a forward pass; the terminal equality e' x_P = r is met exactly
//! by superposing the response to a unit terminal multiplier.

use super::parse::{Parsed, RowKind};

pub(super) type M2 = [[f64; 2]; 2];
pub(super) type M4 = [[f64; 4]; 4];

fn mat4_mul(a: &M4, b: &M4) -> M4 {
    std::array::from_fn(|i| std::array::from_fn(|j| (0..4).map(|k| a[i][k] * b[k][j]).sum()))
}
fn mat4_t(a: &M4) -> M4 {
    std::array::from_fn(|i| std::array::from_fn(|j| a[j][i]))
}
fn mv4(a: &M4, v: &[f64; 4]) -> [f64; 4] {
    std::array::from_fn(|i| (0..4).map(|k| a[i][k] * v[k]).sum())
}
fn mtv4(a: &M4, v: &[f64; 4]) -> [f64; 4] {
    std::array::from_fn(|i| (0..4).map(|k| a[k][i] * v[k]).sum())
}
fn bv(b: &[[f64; 2]; 4], u: &[f64; 2]) -> [f64; 4] {
    std::array::from_fn(|i| b[i][0] * u[0] + b[i][1] * u[1])
}
fn btv(b: &[[f64; 2]; 4], v: &[f64; 4]) -> [f64; 2] {
    std::array::from_fn(|j| (0..4).map(|i| b[i][j] * v[i]).sum())
}
fn ktv(k: &[[f64; 4]; 2], v: &[f64; 2]) -> [f64; 4] {
    std::array::from_fn(|i| k[0][i] * v[0] + k[1][i] * v[1])
}
fn kv(k: &[[f64; 4]; 2], x: &[f64; 4]) -> [f64; 2] {
    std::array::from_fn(|j| (0..4).map(|i| k[j][i] * x[i]).sum())
}
fn m2v(m: &M2, v: &[f64; 2]) -> [f64; 2] {
    [m[0][0] * v[0] + m[0][1] * v[1], m[1][0] * v[0] + m[1][1] * v[1]]
}
fn inv2(m: &M2) -> Option<M2> {
    let det = m[0][0] * m[1][1] - m[0][1] * m[1][0];
    if !det.is_finite() || det.abs() <= 1e-300 {
        return None;
    }
    Some([[m[1][1] / det, -m[0][1] / det], [-m[1][0] / det, m[0][0] / det]])
}

/// The factorised Newton matrix for one set of weights.
pub(super) struct Factor {
    huu: Vec<M2>,
    dinv: Vec<f64>,
    zc: Vec<f64>,
    y: Vec<[f64; 4]>,
    ginv: Vec<M2>,
    gain: Vec<[[f64; 4]; 2]>,
    acl: Vec<M4>,
    pb: Vec<[[f64; 2]; 4]>,
    hx_eff: Vec<M4>,
    /// Response to a unit terminal multiplier.
    du1: Vec<[f64; 2]>,
    dx1: Vec<[f64; 4]>,
    et_dx1: f64,
}

/// A Newton direction.
pub(super) struct Step {
    pub du: Vec<[f64; 2]>,
    pub dx: Vec<[f64; 4]>,
    pub di: Vec<f64>,
    /// New terminal multiplier.
    pub nu: f64,
}

impl Factor {
    /// Factorise for inequality weights `w` (one per row).
    pub(super) fn new(p: &Parsed, w: &[f64]) -> Option<Factor> {
        let (h, k) = (p.h, p.k);
        let mut f = Factor {
            huu: vec![[[0.0; 2]; 2]; h + 1],
            dinv: vec![0.0; (h + 1) * k],
            zc: vec![0.0; h + 1],
            y: vec![[0.0; 4]; (h + 1) * k],
            ginv: vec![[[0.0; 2]; 2]; h + 1],
            gain: vec![[[0.0; 4]; 2]; h + 1],
            acl: vec![[[0.0; 4]; 4]; h + 1],
            pb: vec![[[0.0; 2]; 4]; h + 1],
            hx_eff: vec![[[0.0; 4]; 4]; h + 1],
            du1: vec![[0.0; 2]; h + 1],
            dx1: vec![[0.0; 4]; h + 1],
            et_dx1: 0.0,
        };
        // Per slack: the weight, coefficient and x-row of its safety row, and the weight of its
        // sign rows (each slack sits in one safety row in the MPC QP; more are rejected).
        let mut ws = vec![0.0f64; k];
        let mut wa = vec![0.0f64; k];
        let mut gk = vec![[0.0f64; 4]; k];
        let mut wb = vec![0.0f64; k];
        let mut seen = vec![false; k];
        for t in 1..=h {
            let s = &p.stages[t];
            let mut huu = [[s.r_diag[0], 0.0], [0.0, s.r_diag[1]]];
            let mut hxx: M4 = std::array::from_fn(|i| std::array::from_fn(|j| if i == j { s.q_diag[i] } else { 0.0 }));
            wb.copy_from_slice(&s.iota_diag);
            seen.iter_mut().for_each(|v| *v = false);
            ws.iter_mut().for_each(|v| *v = 0.0);
            for &r in &s.rows {
                let wr = w[r];
                match p.rows[r] {
                    RowKind::U { c, .. } => {
                        for i in 0..2 {
                            for j in 0..2 {
                                huu[i][j] += wr * c[i] * c[j];
                            }
                        }
                    }
                    RowKind::X { c, .. } => {
                        for i in 0..4 {
                            for j in 0..4 {
                                hxx[i][j] += wr * c[i] * c[j];
                            }
                        }
                    }
                    RowKind::Safety { c, k: l, a, .. } => {
                        if seen[l] {
                            return None;
                        }
                        seen[l] = true;
                        ws[l] = wr;
                        wa[l] = a;
                        gk[l] = c;
                    }
                    RowKind::Iota { k: l, a, .. } => wb[l] += wr * a * a,
                }
            }
            let base = t * k;
            let mut s1 = 0.0;
            let mut v = [0.0; 4];
            for l in 0..k {
                if s.iota_fixed[l] {
                    // Held at zero: no step (M^-1 restricted to the free slacks).
                    f.dinv[base + l] = 0.0;
                    continue;
                }
                let d = ws[l] * wa[l] * wa[l] + wb[l];
                if d.is_nan() || d <= 0.0 {
                    return None;
                }
                let dinv = 1.0 / d;
                f.dinv[base + l] = dinv;
                s1 += dinv;
                // Safety row after eliminating its slack against the slack's own diagonal:
                // w_s g g' - (w_s a g)(w_s a g)' / d = w_s (d - w_s a^2) / d g g', with
                // d - w_s a^2 = w_b written out, so that no two large terms cancel.
                let kappa = ws[l] * wb[l] * dinv;
                let ratio = ws[l] * wa[l] * dinv;
                for i in 0..4 {
                    v[i] += ratio * gk[l][i];
                    for j in 0..4 {
                        hxx[i][j] += kappa * gk[l][i] * gk[l][j];
                    }
                }
            }
            // The rank-one coupling of zeta: M = D + zeta_w 1 1' (Sherman-Morrison).
            let cz = s.zeta_w;
            let zc = cz / (1.0 + cz * s1);
            f.zc[t] = zc;
            for i in 0..4 {
                for j in 0..4 {
                    hxx[i][j] += zc * v[i] * v[j];
                }
            }
            for l in 0..k {
                let ratio = ws[l] * wa[l] * f.dinv[base + l];
                let dl = f.dinv[base + l];
                f.y[base + l] = std::array::from_fn(|i| ratio * gk[l][i] - zc * v[i] * dl);
            }
            f.huu[t] = huu;
            f.hx_eff[t] = hxx;
        }
        // Backward Riccati recursion.
        let mut pm = f.hx_eff[h];
        for t in (1..=h).rev() {
            let s = &p.stages[t];
            let pb: [[f64; 2]; 4] =
                std::array::from_fn(|i| std::array::from_fn(|j| (0..4).map(|l| pm[i][l] * s.b[l][j]).sum()));
            let mut g = f.huu[t];
            for i in 0..2 {
                for j in 0..2 {
                    g[i][j] += (0..4).map(|l| s.b[l][i] * pb[l][j]).sum::<f64>();
                }
            }
            let ginv = inv2(&g)?;
            // K = G^-1 (P B)' A.
            let pba: [[f64; 4]; 2] =
                std::array::from_fn(|i| std::array::from_fn(|j| (0..4).map(|l| pb[l][i] * s.a[l][j]).sum()));
            let gain: [[f64; 4]; 2] =
                std::array::from_fn(|i| std::array::from_fn(|j| ginv[i][0] * pba[0][j] + ginv[i][1] * pba[1][j]));
            let acl: M4 = std::array::from_fn(|i| {
                std::array::from_fn(|j| s.a[i][j] - s.b[i][0] * gain[0][j] - s.b[i][1] * gain[1][j])
            });
            f.ginv[t] = ginv;
            f.gain[t] = gain;
            f.acl[t] = acl;
            f.pb[t] = pb;
            if t > 1 {
                let huu = f.huu[t];
                let kthk: M4 = std::array::from_fn(|i| {
                    std::array::from_fn(|j| {
                        (0..2).map(|a| (0..2).map(|b| gain[a][i] * huu[a][b] * gain[b][j]).sum::<f64>()).sum()
                    })
                });
                let apa = mat4_mul(&mat4_t(&acl), &mat4_mul(&pm, &acl));
                pm = std::array::from_fn(|i| std::array::from_fn(|j| f.hx_eff[t - 1][i][j] + kthk[i][j] + apa[i][j]));
                // Symmetrise against round-off.
                for i in 0..4 {
                    for j in 0..i {
                        let m = 0.5 * (pm[i][j] + pm[j][i]);
                        pm[i][j] = m;
                        pm[j][i] = m;
                    }
                }
            }
        }
        // Response to a unit terminal multiplier.
        let mut p1 = p.term_e;
        let mut k1 = vec![[0.0; 2]; h + 1];
        for t in (1..=h).rev() {
            let s = &p.stages[t];
            let kk = m2v(&f.ginv[t], &btv(&s.b, &p1));
            k1[t] = kk;
            if t > 1 {
                let a = ktv(&f.gain[t], &m2v(&f.huu[t], &kk));
                let pbk = bv(&f.pb[t], &kk);
                let v: [f64; 4] = std::array::from_fn(|i| p1[i] - pbk[i]);
                let b = mtv4(&f.acl[t], &v);
                p1 = std::array::from_fn(|i| a[i] + b[i]);
            }
        }
        let (du1, dx1) = f.rollout(p, &k1);
        let x = dx1[h];
        (f.du1, f.dx1) = (du1, dx1);
        f.et_dx1 = (0..4).map(|i| p.term_e[i] * x[i]).sum();
        Some(f)
    }

    /// The closed-loop forward pass u_t = -K_t x_{t-1} - k_t, x_t = A x_{t-1} + B u_t from
    /// x_0 = 0, for feed-forward terms `kff` (stage-indexed).
    fn rollout(&self, p: &Parsed, kff: &[[f64; 2]]) -> (Vec<[f64; 2]>, Vec<[f64; 4]>) {
        let h = p.h;
        let mut du = vec![[0.0; 2]; h + 1];
        let mut dx = vec![[0.0; 4]; h + 1];
        let mut x = [0.0; 4];
        for t in 1..=h {
            let s = &p.stages[t];
            let gk = kv(&self.gain[t], &x);
            let u = [-gk[0] - kff[t][0], -gk[1] - kff[t][1]];
            let ax = mv4(&s.a, &x);
            let bu = bv(&s.b, &u);
            x = std::array::from_fn(|i| ax[i] + bu[i]);
            du[t] = u;
            dx[t] = x;
        }
        (du, dx)
    }

    /// out = M^-1 v for the slacks of stage t.
    fn minv(&self, t: usize, k: usize, v: &[f64], out: &mut [f64]) {
        let base = t * k;
        let d = &self.dinv[base..base + k];
        let s: f64 = d.iter().zip(v).map(|(d, v)| d * v).sum();
        let zs = self.zc[t] * s;
        for ((o, d), v) in out.iter_mut().zip(d).zip(v) {
            *o = d * v - zs * d;
        }
    }

    /// Solve for gradients (gu, gx, gi) (stage-indexed, 1..=P) and terminal residual r_e:
    /// minimise the quadratic model subject to the linearised dynamics and e' dx_P = -r_e.
    /// Returns None when the terminal constraint cannot be met.
    pub(super) fn solve(&self, p: &Parsed, gu: &[[f64; 2]], gx: &[[f64; 4]], gi: &[f64], r_e: f64) -> Option<Step> {
        let (h, k) = (p.h, p.k);
        let mut mg = vec![0.0; (h + 1) * k];
        let mut gxe = vec![[0.0; 4]; h + 1];
        for t in 1..=h {
            let base = t * k;
            self.minv(t, k, &gi[base..base + k], &mut mg[base..base + k]);
            let mut g = gx[t];
            for l in 0..k {
                for i in 0..4 {
                    g[i] -= self.y[base + l][i] * gi[base + l];
                }
            }
            gxe[t] = g;
        }
        let mut pv = gxe[h];
        let mut kk = vec![[0.0; 2]; h + 1];
        for t in (1..=h).rev() {
            let s = &p.stages[t];
            let btp = btv(&s.b, &pv);
            let kt = m2v(&self.ginv[t], &[btp[0] + gu[t][0], btp[1] + gu[t][1]]);
            kk[t] = kt;
            if t > 1 {
                let hk = m2v(&self.huu[t], &kt);
                let a = ktv(&self.gain[t], &[hk[0] - gu[t][0], hk[1] - gu[t][1]]);
                let pbk = bv(&self.pb[t], &kt);
                let v: [f64; 4] = std::array::from_fn(|i| pv[i] - pbk[i]);
                let b = mtv4(&self.acl[t], &v);
                pv = std::array::from_fn(|i| gxe[t - 1][i] + a[i] + b[i]);
            }
        }
        let (mut du, mut dx) = self.rollout(p, &kk);
        let x = dx[h];
        let has_terminal = p.term_e.iter().any(|&e| e != 0.0);
        let mut nu = 0.0;
        if has_terminal {
            let miss = -r_e - (0..4).map(|i| p.term_e[i] * x[i]).sum::<f64>();
            if self.et_dx1.abs() < 1e-12 {
                if miss.abs() > 1e-9 {
                    return None;
                }
            } else {
                nu = miss / self.et_dx1;
            }
        }
        let mut di = vec![0.0; (h + 1) * k];
        for t in 1..=h {
            for i in 0..2 {
                du[t][i] += nu * self.du1[t][i];
            }
            for i in 0..4 {
                dx[t][i] += nu * self.dx1[t][i];
            }
            let base = t * k;
            for l in 0..k {
                di[base + l] = -(mg[base + l] + (0..4).map(|i| self.y[base + l][i] * dx[t][i]).sum::<f64>());
            }
        }
        Some(Step { du, dx, di, nu })
    }
}
