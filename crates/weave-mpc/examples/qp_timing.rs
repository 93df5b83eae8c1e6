use std::time::Instant;
use weave_mpc::formulation::{build, constant_speed_reference, LaneProblem, MpcConfig, MpcWeights, Neighbour, Role};
use weave_mpc::{ClarabelSolver, QpSolver};
fn main() {
    let c = MpcConfig::default();
    let x0 = [0.0, 1.875, 0.0, 20.0];
    let mut p = LaneProblem {
        x0,
        lf: 1.4,
        lr: 1.4,
        y_terminal: 5.625,
        y_min: 1.0,
        y_max: 6.5,
        v_max: 27.78,
        u_min: [-9.0, -0.5],
        u_max: [3.0, 0.5],
        px_hat: 88.0,
        y_dest: 5.625,
        v_free: 27.78,
        reference: constant_speed_reference(x0, 16, 0.2),
        neighbours: vec![],
        weights: MpcWeights::CONVENTIONAL,
        config: c,
    };
    for (x, y, role) in [
        (30.0, 1.875, Role::Leader),
        (-30.0, 1.875, Role::Follower),
        (20.0, 5.625, Role::Leader),
        (-25.0, 5.625, Role::Follower),
    ] {
        p.neighbours.push(Neighbour {
            traj: (1..=16).map(|t| [x + 20.0 * 0.2 * t as f64, y, 0.0]).collect(),
            speed: 20.0,
            role,
            lf: 1.4,
            lr: 1.4,
        });
    }
    let (qp, _) = build(&p);
    let mut s = ClarabelSolver::default();
    for _ in 0..3 {
        let t = Instant::now();
        let r = s.solve(&qp);
        println!("{:?} it {} {:.0} us", r.status, r.iterations, t.elapsed().as_secs_f64() * 1e6);
    }
    let t = Instant::now();
    let r = ClarabelSolver::default().solve(&qp);
    println!("fresh {:?} it {} {:.0} us", r.status, r.iterations, t.elapsed().as_secs_f64() * 1e6);
}
