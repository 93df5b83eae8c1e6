//! The paper's plain formulation must stay as it was before the exit extensions: a 10 s closed
//! loop of the `paper` variant gives the digest pinned here (measured on the code before the
//! `weave` variant existed). The structured solver runs without its carry from one step to the
//! next (`carry_active_bounds`, added later), which leaves the optimum as it was but not the last
//! bits of the iterates; the carry's own test (weave-mpc `structured.rs`) compares its optima.

use weave_control::{ConstantVelocity, MpcController, MpcSettings};
use weave_sim::{ScenarioSpec, Simulation};

fn fnv(h: &mut u64, bytes: &[u8]) {
    for b in bytes {
        *h ^= u64::from(*b);
        *h = h.wrapping_mul(0x0100_0000_01b3);
    }
}

#[test]
fn paper_variant_plans_are_unchanged() {
    let mut s = ScenarioSpec::basel();
    let d = s.demand.as_mut().unwrap();
    d.total_veh_h = vec![4800.0];
    d.warmup_veh_h = Some(4800.0);
    s.warmup_s = 10.0;
    s.duration_s = 10.0;
    s.fleet.penetration = 0.5;
    let mut sim = Simulation::new(s, 5).expect("valid scenario");
    let mut settings = MpcSettings::paper();
    settings.structured.carry_active_bounds = false;
    let mut mpc = MpcController::new(settings, Box::new(ConstantVelocity));
    let mut h = 0xcbf2_9ce4_8422_2325u64;
    let mut steps = 0;
    while !sim.finished() {
        sim.step(&mut mpc);
        steps += 1;
        for v in sim.vehicles() {
            fnv(&mut h, &v.id.to_le_bytes());
            for x in [v.state.x, v.state.y, v.state.heading, v.state.speed, v.accel, v.steer] {
                fnv(&mut h, &x.to_bits().to_le_bytes());
            }
        }
    }
    assert_eq!(steps, 100);
    assert_eq!(h, 0x0db3_aa54_9abb_2396, "digest {h:#018x}");
}
