//! Dataset extraction: scenes, features against the simulator's own trajectory output, splits,
//! file round trip, determinism, bad input.

use std::collections::BTreeMap;

use weave_control::{surrounding_hvs, Hdm};
use weave_predict::dataset::{
    draw_scenarios, generate, scenario_samples, scenario_spec, split_of, Dataset, DatasetConfig,
};
use weave_predict::features::{Sample, K, SAMPLE_LEN, T_IN, T_OUT};
use weave_predict::PredictError;
use weave_sim::output::TrajectoryWriter;
use weave_sim::Simulation;

fn small() -> DatasetConfig {
    DatasetConfig { scenarios: 3, warmup_s: 40.0, duration_s: 16.0, sample_every: 5, ..DatasetConfig::default() }
}

fn tmp(name: &str) -> std::path::PathBuf {
    std::env::temp_dir().join(format!("weave-predict-{name}-{}", std::process::id()))
}

#[test]
fn features_agree_with_the_recorded_trajectories() {
    let cfg = small();
    let d = &draw_scenarios(&cfg)[0];
    let data = scenario_samples(&cfg, d).unwrap();
    assert!(data.len() / SAMPLE_LEN > 20, "too few samples: {}", data.len() / SAMPLE_LEN);
    // The same run, written by the simulator's trajectory writer.
    let path = tmp("traj.csv");
    let mut sim = Simulation::new(scenario_spec(&cfg, d), d.seed).expect("valid scenario");
    let mut w = TrajectoryWriter::create(&path).unwrap();
    let dt = sim.spec().dt_s;
    let warmup = sim.spec().warmup_s;
    sim.run(&mut Hdm, |s| w.write_step(s).unwrap());
    w.finish().unwrap();
    let text = std::fs::read_to_string(&path).unwrap();
    std::fs::remove_file(&path).ok();
    // (id, time rounded to 0.1 s as written) -> (x, y, heading, speed, signal)
    let mut rows: BTreeMap<(u32, i64), [f64; 5]> = BTreeMap::new();
    for line in text.lines().skip(1) {
        let f: Vec<&str> = line.split(',').collect();
        let t = (f[0].parse::<f64>().unwrap() * 10.0).round() as i64;
        let g = |i: usize| f[i].parse::<f64>().unwrap();
        rows.insert((f[1].parse().unwrap(), t), [g(6), g(7), g(8), g(9), g(12)]);
    }
    let key = |step: u64| ((step as f64 * dt - warmup) * 10.0).round() as i64;
    let mut checked = 0;
    for rec in data.chunks_exact(SAMPLE_LEN) {
        let s = Sample(rec);
        let m = s.meta();
        assert!(s.nodes() >= 1 && s.nodes() <= K);
        for (k, &id) in m.nodes.iter().enumerate() {
            for i in 0..T_IN {
                let r = s.raw(k, i);
                let step = m.step + i as u64 + 1 - T_IN as u64;
                match rows.get(&(id, key(step))) {
                    Some(row) => {
                        assert_eq!(r[5], 1.0, "observed step flagged invalid");
                        assert!((f64::from(r[0]) - row[0]).abs() < 2e-3, "x {} vs {}", r[0], row[0]);
                        assert!((f64::from(r[1]) - row[1]).abs() < 2e-3);
                        assert!((f64::from(r[2]) - row[3]).abs() < 2e-3, "speed");
                        assert!((f64::from(r[3]) - row[2]).abs() < 2e-5, "heading");
                        assert_eq!(f64::from(r[4]), row[4], "turn signal");
                        checked += 1;
                    }
                    None => assert_eq!(r[5], 0.0, "a step the vehicle was not on the road is flagged invalid"),
                }
            }
            for j in 0..T_OUT {
                let step = m.step + 1 + j as u64;
                match (s.future(k, j), rows.get(&(id, key(step)))) {
                    (Some(f), Some(row)) => {
                        assert!((f64::from(f[0]) - row[0]).abs() < 2e-3);
                        assert!((f64::from(f[1]) - row[1]).abs() < 2e-3);
                    }
                    (None, None) => {}
                    (f, r) => panic!("target {f:?} but trajectory row {r:?}"),
                }
            }
        }
        // The ego's position at t.
        let row = rows[&(m.ego, key(m.step))];
        let e = s.ego(T_IN - 1);
        assert!((f64::from(e[0]) - row[0]).abs() < 2e-3 && (f64::from(e[1]) - row[1]).abs() < 2e-3);
    }
    assert!(checked > 500, "only {checked} observations checked");
}

#[test]
fn scenes_hold_the_nearest_hvs_of_the_adjacent_lanes_only() {
    let cfg = small();
    let d = &draw_scenarios(&cfg)[1];
    let mut sim = Simulation::new(scenario_spec(&cfg, d), d.seed).expect("valid scenario");
    for _ in 0..300 {
        sim.step(&mut Hdm);
    }
    let view = sim.view();
    let mut seen = 0;
    for (slot, v) in view.vehicles.iter().enumerate().filter(|(_, v)| v.kind == weave_sim::VehicleKind::Cav) {
        let hvs = surrounding_hvs(&view, slot);
        assert!(hvs.len() <= K);
        for &h in &hvs {
            let n = &view.vehicles[h];
            assert_ne!(n.kind, weave_sim::VehicleKind::Cav);
            assert!(n.lane.abs_diff(v.lane) <= 1 || n.target_lane.is_some_and(|t| t.abs_diff(v.lane) <= 1));
            assert!((n.state.x - v.state.x).abs() <= 100.0);
        }
        let mut u = hvs.clone();
        u.sort_unstable();
        u.dedup();
        assert_eq!(u.len(), hvs.len(), "no HV twice");
        seen += hvs.len();
    }
    assert!(seen > 0);
}

#[test]
fn splits_are_whole_scenarios_and_files_round_trip_byte_for_byte() {
    assert_eq!((0..10).map(|i| split_of(i, 10)).filter(|s| *s == "test").count(), 1);
    assert_eq!((0..6).map(|i| split_of(i, 6)).collect::<Vec<_>>(), ["train", "train", "train", "train", "val", "test"]);
    let cfg = small();
    let (a, b) = (tmp("ds-a"), tmp("ds-b"));
    let sa = generate(&cfg, "test a", &a, || {}).unwrap();
    generate(&cfg, "test a", &b, || {}).unwrap();
    let mut total = 0;
    for split in ["train", "val", "test"] {
        let fa = std::fs::read(a.join(format!("{split}.wpd"))).unwrap();
        let fb = std::fs::read(b.join(format!("{split}.wpd"))).unwrap();
        assert_eq!(fa, fb, "same seed, same bytes ({split})");
        let ds = Dataset::read(&a.join(format!("{split}.wpd"))).unwrap();
        assert_eq!(ds.header.command, "test a");
        assert_eq!(ds.header.split, split);
        assert!(ds.header.scenarios.iter().all(|d| d.split == split));
        assert_eq!(ds.len(), ds.header.scenarios.iter().map(|d| d.samples).sum::<usize>());
        total += ds.len();
    }
    assert_eq!(total, sa.files.iter().map(|f| f.2).sum::<usize>());
    // A truncated file is a clear error, not a panic.
    let p = a.join("train.wpd");
    let bytes = std::fs::read(&p).unwrap();
    std::fs::write(&p, &bytes[..bytes.len() - 3]).unwrap();
    let e = Dataset::read(&p).unwrap_err();
    assert!(matches!(e, PredictError::Format { .. }), "{e}");
    assert!(e.to_string().contains("train.wpd"), "{e}");
    std::fs::remove_dir_all(&a).ok();
    std::fs::remove_dir_all(&b).ok();
}

#[test]
fn bad_dataset_settings_name_the_field() {
    let e = DatasetConfig { scenarios: 2, ..small() }.validate().unwrap_err();
    assert!(e.to_string().contains("`scenarios`"), "{e}");
    let e = DatasetConfig { penetration: [0.5, 1.5], ..small() }.validate().unwrap_err();
    assert!(e.to_string().contains("`penetration`"), "{e}");
    let e = DatasetConfig { controller: "nope".into(), ..small() };
    let d = &draw_scenarios(&e)[0];
    let err = scenario_samples(&e, d).unwrap_err();
    assert!(err.to_string().contains("`controller`"), "{err}");
}
