//! How the structured solver's stopping rule trades iterations for first-input accuracy on a
//! recorded QP set (`weave bench mpc` writes one): each rule against Clarabel at 1e-12.
//!
//! cargo run --release -p weave-cli --example structured_tolerances -- runs/bench_mpc/qps.bin

use weave_mpc::formulation::build;
use weave_mpc::record::read_set;
use weave_mpc::{ClarabelSolver, QpSolver, StructuredSolver};

fn main() -> anyhow::Result<()> {
    let path = std::env::args().nth(1).ok_or_else(|| anyhow::anyhow!("usage: structured_tolerances SET"))?;
    let (header, problems) = read_set(&mut std::fs::File::open(&path)?)?;
    println!("{path} ({header}): {} QPs", problems.len());
    let built: Vec<_> = problems.iter().map(build).collect();
    let mut reference = ClarabelSolver::with_tolerance(1e-12);
    let refs: Vec<_> = built.iter().map(|(qp, _)| reference.solve(qp)).collect();
    // (eps, eps_settled, input_tol); eps_settled = eps turns the settled-input rule off.
    let rules = [(1e-10, 1e-10, 0.0), (1e-11, 1e-11, 0.0), (1e-12, 1e-12, 0.0), (1e-11, 1e-8, 3e-6)];
    for (eps, settled, tol) in rules {
        let mut s = StructuredSolver::default();
        s.settings.eps = eps;
        s.settings.eps_settled = settled;
        s.settings.input_tol = tol;
        let (mut worst_u, mut worst_obj, mut iters) = (0.0f64, 0.0f64, Vec::new());
        for ((qp, lay), r) in built.iter().zip(&refs) {
            let b = s.solve(qp);
            iters.push(b.iterations);
            if r.status.is_usable() && b.status.is_usable() {
                let d = (0..2).map(|k| (r.x[lay.u(0, k)] - b.x[lay.u(0, k)]).abs()).fold(0.0, f64::max);
                worst_u = worst_u.max(d);
                worst_obj = worst_obj.max((r.objective - b.objective).abs() / (1.0 + r.objective.abs()));
            }
        }
        let mean = iters.iter().map(|&i| f64::from(i)).sum::<f64>() / iters.len() as f64;
        iters.sort_unstable();
        println!(
            "eps {eps:.0e}, settled {settled:.0e} at input step {tol:.0e}: iterations median {} mean {mean:.2}; worst first-input diff {worst_u:.2e}, worst rel. objective diff {worst_obj:.1e}",
            iters[iters.len() / 2]
        );
    }
    Ok(())
}
