//! How often each bound row of the MPC QP binds at the structured solver's optimum on a recorded
//! QP set (which bounds are worth leaving out first, docs/structured-solver.md).
//!
//! cargo run --release -p weave-cli --example active_bounds -- runs/bench_mpc/qps.bin

use weave_mpc::formulation::build;
use weave_mpc::record::read_set;
use weave_mpc::{QpSolver, StructuredSolver};

fn main() -> anyhow::Result<()> {
    let path = std::env::args().nth(1).ok_or_else(|| anyhow::anyhow!("usage: active_bounds SET"))?;
    let (header, problems) = read_set(&mut std::fs::File::open(&path)?)?;
    // The bound rows in the order `formulation::build` writes them: four per input step, then
    // six per state step.
    let names = ["a_x <=", "a_x >=", "delta <=", "delta >=", "v <=", "v >= 0", "p_y <=", "p_y >=", "psi <=", "psi >="];
    let (mut rows, mut qps, mut solved) = ([0usize; 10], [0usize; 10], 0);
    let mut solver = StructuredSolver::default();
    for p in &problems {
        let (qp, _) = build(p);
        let h = qp.structure.map_or(0, |s| s.horizon);
        let r = solver.solve(&qp);
        if !r.status.is_usable() {
            continue;
        }
        solved += 1;
        let mut ax = vec![0.0; qp.m()];
        for &(i, j, v) in &qp.a {
            ax[i] += v * r.x[j];
        }
        let mut any = [false; 10];
        for i in 0..10 * h {
            let kind = if i < 4 * h { i % 4 } else { 4 + (i - 4 * h) % 6 };
            let row = qp.m_eq + i;
            if qp.b[row] - ax[row] < 1e-5 {
                rows[kind] += 1;
                any[kind] = true;
            }
        }
        (0..10).filter(|&k| any[k]).for_each(|k| qps[k] += 1);
    }
    println!("{path} ({header}): {solved} solved QPs");
    for k in 0..10 {
        println!(
            "{:9} binding rows {:6}, in {:5} QPs ({:.1} %)",
            names[k],
            rows[k],
            qps[k],
            100.0 * qps[k] as f64 / solved.max(1) as f64
        );
    }
    Ok(())
}
