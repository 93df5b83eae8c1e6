//! The default scenario stays on the paper's human-driven baseline (docs/scenario.md): seeds 1 and
//! 2 are pinned with tolerances, so that a change of behaviour is noticed. The tolerances are
//! far tighter than the spread between seeds, and a deliberate recalibration updates them.

mod common;

use weave_sim::capacity::capacity_drop;
use weave_sim::detectors::AggregateRow;
use weave_sim::{Controller, Metrics, ScenarioSpec, Simulation};

struct Humans;
impl Controller for Humans {
    fn name(&self) -> &str {
        "hdm"
    }
    fn control(&mut self, view: &weave_sim::WorldView<'_>, cavs: &[usize], out: &mut [weave_sim::Command]) {
        for (k, &s) in cavs.iter().enumerate() {
            out[k] = weave_sim::driver::human_command(view, s);
        }
    }
}

fn default_hour(seed: u64) -> Metrics {
    let mut sim = Simulation::new(ScenarioSpec::basel(), seed).expect("valid scenario");
    sim.run(&mut Humans, |_| {});
    sim.metrics(&Humans, 0.0)
}

/// (seed, speed km/h, exit flow veh/(lane h), miss share, capacity drop) from
/// `weave calibrate --seeds 1-5` at the calibration.
const PINNED: [(u64, f64, f64, f64, f64); 2] = [(1, 56.55, 1662.0, 0.080, 0.141), (2, 58.99, 1692.0, 0.108, 0.117)];

#[test]
fn default_hour_stays_on_the_calibrated_baseline() {
    for (seed, speed, flow, share, drop) in PINNED {
        let m = default_hour(seed);
        assert!((m.space_mean_speed_kmh - speed).abs() < 0.5, "seed {seed}: speed {}", m.space_mean_speed_kmh);
        assert!((m.exit_flow_veh_per_lane_h - flow).abs() < 10.0, "seed {seed}: flow {}", m.exit_flow_veh_per_lane_h);
        assert!((m.miss_share - share).abs() < 0.01, "seed {seed}: miss share {}", m.miss_share);
        let c = m.capacity.unwrap_or_else(|| panic!("seed {seed}: no breakdown"));
        assert!((c.capacity_drop - drop).abs() < 0.02, "seed {seed}: drop {}", c.capacity_drop);
        assert!((0.03..=0.20).contains(&c.capacity_drop));
        assert_eq!(m.collisions, 0, "seed {seed}");
        assert_eq!(m.arrived, m.departed + m.in_network_end + m.queued_end, "seed {seed}: vehicles lost");
        assert!(m.weaving_vehicles > 1000 && m.misses <= m.weaving_vehicles);
        assert_eq!(m.misses, m.misses_hv + m.misses_cav);
        assert_eq!(m.misses_cav, 0);
    }
}

fn rows(speeds: &[f64], exit_flow: &[f64]) -> Vec<AggregateRow> {
    speeds
        .iter()
        .zip(exit_flow)
        .enumerate()
        .map(|(m, (&v, &q))| AggregateRow {
            t_start_s: 60.0 * m as f64,
            // Edie: the estimator smooths TTD / TTS, so flow = v * density with density 1.
            flow_veh_h_lane: v,
            density_veh_km_lane: 1.0,
            speed_kmh: v,
            exit_flow_veh_h_lane: q,
            misses: 0,
        })
        .collect()
}

#[test]
fn capacity_drop_takes_the_pre_queue_flow_and_skips_short_dips() {
    // Exit flow rising from 1500 to 2000 veh/(lane h) by minute 10; a 3-minute dip to 20 km/h at
    // minutes 12-14; congestion at 30 km/h and 1600 veh/(lane h) from minute 20 to the end.
    let mut v = vec![90.0; 40];
    let mut q: Vec<f64> = (0..40).map(|m| 1500.0 + 50.0 * (m.min(10) as f64)).collect();
    v[12..15].fill(20.0);
    v[20..].fill(30.0);
    q[20..].fill(1600.0);
    let c = capacity_drop(&rows(&v, &q)).expect("a breakdown");
    // The 5-minute average first falls below 60 km/h at minute 14 but recovers at 17, too soon
    // for an estimate: the breakdown is the one the average detects at minute 22.
    assert_eq!(c.breakdown_time_s, 22.0 * 60.0);
    // Pre-queue flow: the highest 5-minute mean in the 10 minutes before (2000), not the plain
    // mean of those minutes (1920).
    assert_eq!(c.pre_breakdown_flow_veh_per_lane_h, 2000.0);
    assert_eq!(c.discharge_flow_veh_per_lane_h, 1600.0);
    assert!((c.capacity_drop - 0.2).abs() < 1e-12);
    assert_eq!(c.congested_minutes, 15);
    // A single short dip is no breakdown at all.
    let mut v2 = vec![90.0; 40];
    v2[15..17].fill(10.0);
    assert!(capacity_drop(&rows(&v2, &q)).is_none());
}

fn peak_metrics(yield_share: f64, safe_decel_urgent: Option<f64>, seed: u64) -> Metrics {
    let mut s = common::peak(10.0);
    s.drivers.weaving.yield_share = yield_share;
    s.drivers.weaving.safe_decel_urgent = safe_decel_urgent;
    let mut sim = Simulation::new(s, seed).expect("valid scenario");
    let mut requests = 0;
    sim.run(&mut Humans, |sim| {
        for v in sim.vehicles() {
            if let Some(r) = v.requested_lane {
                requests += 1;
                // A request is a signal toward the destination lane, never during a change.
                assert!(v.target_lane.is_none());
                assert_eq!(r.abs_diff(v.lane), 1);
                assert!(sim.road().lanes_to_go(r, v.destination) < sim.road().lanes_to_go(v.lane, v.destination));
                assert_eq!(v.turn_signal(), if r > v.lane { 1 } else { -1 });
            }
        }
    });
    assert!(requests > 0, "nobody signalled a request in a congested peak");
    let m = sim.metrics(&Humans, 0.0);
    assert_eq!(m.collisions, 0);
    m
}

#[test]
fn yielding_and_urgent_gap_acceptance_lower_the_misses() {
    for seed in [101, 102] {
        let plain = peak_metrics(0.0, None, seed);
        let calibrated = peak_metrics(1.0, Some(8.0), seed);
        assert!(
            calibrated.miss_share < 0.7 * plain.miss_share,
            "seed {seed}: {} with yielding vs {} without",
            calibrated.miss_share,
            plain.miss_share
        );
    }
}
