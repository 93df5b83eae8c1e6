//! The active-set guess against Clarabel at 1e-12 on a recorded QP set (`weave bench mpc
//! --record-every 1` writes one): one structured solver object per stream, as in the loop, with
//! the guess and without; the worst first-input and objective differences of each, split by
//! whether the guess answered the QP.
//!
//! cargo run --release -p weave-cli --example guess_accuracy -- SET

use std::collections::BTreeMap;

use weave_mpc::formulation::build;
use weave_mpc::record::read_streams;
use weave_mpc::{ClarabelSolver, QpSolver, StructuredSolver};

fn main() -> anyhow::Result<()> {
    let path = std::env::args().nth(1).ok_or_else(|| anyhow::anyhow!("usage: guess_accuracy SET"))?;
    let (header, problems) = read_streams(&mut std::fs::File::open(&path)?)?;
    println!("{path} ({header}): {} QPs", problems.len());
    let mut reference = ClarabelSolver::with_tolerance(1e-12);
    let (mut with, mut without): (BTreeMap<u64, StructuredSolver>, BTreeMap<u64, StructuredSolver>) =
        Default::default();
    // [guess answered, guess not answered, without the guess]: worst first input, worst objective.
    let mut worst = [[0.0f64; 2]; 3];
    let (mut far, mut reference_better) = (0u64, 0u64);
    for (stream, p) in &problems {
        let (qp, lay) = build(p);
        let r = reference.solve(&qp);
        let a = with.entry(*stream).or_insert_with(|| {
            let mut s = StructuredSolver::default();
            s.settings.active_set_guess = true;
            s
        });
        let hits = a.guess_hits;
        let sa = a.solve(&qp);
        let hit = a.guess_hits > hits;
        let sb = without
            .entry(*stream)
            .or_insert_with(|| {
                let mut s = StructuredSolver::default();
                s.settings.active_set_guess = false;
                s
            })
            .solve(&qp);
        if !r.status.is_usable() {
            continue;
        }
        // Where the guess's first input is more than 1e-4 from the reference's, is the
        // reference the better answer (a lower objective at no larger violation)?
        if hit {
            let du = (0..2).map(|k| (r.x[lay.u(0, k)] - sa.x[lay.u(0, k)]).abs()).fold(0.0, f64::max);
            if du > 1e-4 {
                far += 1;
                let better = r.objective < sa.objective - 1e-12 * (1.0 + r.objective.abs());
                reference_better += u64::from(better && qp.max_violation(&r.x) <= qp.max_violation(&sa.x));
            }
        }
        for (s, slot) in [(&sa, usize::from(!hit)), (&sb, 2)] {
            if s.status.is_usable() {
                let du = (0..2).map(|k| (r.x[lay.u(0, k)] - s.x[lay.u(0, k)]).abs()).fold(0.0, f64::max);
                let dobj = (r.objective - s.objective).abs() / (1.0 + r.objective.abs());
                worst[slot][0] = worst[slot][0].max(du);
                worst[slot][1] = worst[slot][1].max(dobj);
            }
        }
    }
    let hits: u64 = with.values().map(|s| s.guess_hits).sum();
    let tries: u64 = with.values().map(|s| s.guesses).sum();
    println!("guess answered {hits} of {tries} tries");
    println!(
        "answered by the guess more than 1e-4 from the reference in the first input: {far}; of those, the reference has the lower objective at no larger violation: {reference_better}"
    );
    for (name, w) in
        ["with the guess, answered by it", "with the guess, by the iteration", "without the guess"].iter().zip(worst)
    {
        println!(
            "{name}: worst first-input diff {:.2e}, worst rel. objective diff {:.1e} (vs clarabel 1e-12)",
            w[0], w[1]
        );
    }
    Ok(())
}
