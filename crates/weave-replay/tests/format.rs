//! The replay format: round trips within the documented quantisation, the live measures on
//! hand-computed cases, misses, thinning, bad input (errors naming the field or the data).

mod common;

use std::path::Path;

use weave_replay::{flags, Replay, ReplayBuilder, ReplayConfig, ReplayError, RoadGeometry, RunInfo, VehicleSample};

fn road() -> RoadGeometry {
    RoadGeometry {
        lanes: 3,
        auxiliary: true,
        lane_width_m: 3.75,
        x_start_m: -300.0,
        weaving_end_m: 535.0,
        x_end_m: 735.0,
        cells_per_lane: 4,
        vehicle_length_m: 4.5,
        vehicle_width_m: 1.8,
    }
}

fn run() -> RunInfo {
    RunInfo { scenario: "test".into(), controller: "none".into(), penetration: 0.5, seed: 3, dt_s: 0.5 }
}

fn car(id: u32, lane: u8, x: f64, speed: f64, f: u8) -> VehicleSample {
    VehicleSample { id, lane, x, y: (f64::from(lane) + 0.5) * 3.75, heading: 0.0, speed, flags: f }
}

fn every_step(window_s: f64) -> ReplayConfig {
    ReplayConfig { frame_interval_s: 0.5, live_window_s: window_s }
}

#[test]
fn frames_round_trip_within_the_quantisation() {
    let mut b = ReplayBuilder::new(run(), road(), &every_step(10.0)).unwrap();
    let vehicles = vec![
        VehicleSample { id: 7, lane: 1, x: -299.99, y: 5.123_456, heading: 0.012_34, speed: 27.777, flags: flags::CAV },
        VehicleSample { id: 70_000, lane: 0, x: 734.9, y: 1.8, heading: -0.2, speed: 0.0, flags: flags::OFF_RAMP },
        VehicleSample { id: 9, lane: 2, x: 123.456, y: 9.4, heading: 0.0, speed: 33.3, flags: flags::SIGNAL_LEFT },
    ];
    b.push_step(0.0, &vehicles, Some((&["a".to_string()], &[0.5; 12]))).unwrap();
    b.push_step(0.5, &vehicles[..1], None).unwrap();
    let replay = b.finish();
    let h = &replay.header;
    assert_eq!(h.frames.vehicles, vec![3, 1]);
    assert_eq!(h.frames.has_cell_values, vec![true, false]);
    assert_eq!(replay.data.len(), 13 * 3 + 4 * 12 + 13);
    let text = replay.to_json().unwrap();
    let back = Replay::from_json(&text, Path::new("mem")).unwrap();
    assert_eq!(back, replay);
    let offsets = back.offsets().unwrap();
    let f0 = back.frame(&offsets, 0);
    for (a, b) in f0.vehicles.iter().zip(&vehicles) {
        assert_eq!(a.id, b.id);
        assert_eq!(a.lane, b.lane, "lane from y");
        assert!((a.x - b.x).abs() <= 0.5 * h.x_quantum_m + 1e-9, "x {} vs {}", a.x, b.x);
        assert!(h.x_quantum_m < 0.02, "x resolution under 2 cm on the default road");
        assert!((a.y - b.y).abs() <= 0.5 * h.y_quantum_m + 1e-9);
        assert!((a.heading - b.heading).abs() <= 0.5e-4 + 1e-12);
        assert!((a.speed - b.speed).abs() <= 0.005 + 1e-12);
        assert_eq!(a.flags & !flags::MISSED, b.flags);
    }
    assert_eq!(f0.cell_values, Some(vec![0.5; 12]));
    assert_eq!(back.frame(&offsets, 1).cell_values, None);
}

#[test]
fn live_speed_and_exit_flow_match_a_hand_computed_case() {
    // Cars in the zone at 20, 10 and 15 m/s: TTD/TTS = (20 + 10 + 15) dt / (3 dt) = 15 m/s =
    // 54 km/h, and still 15 m/s once the third has left: (20 + 10) dt / (2 dt).
    // One more car passes x = L at the third step: one passage in a 1.5 s window on 3 lanes =
    // 1 / (1.5 / 3600) / 3 = 800 veh/(lane h).
    let mut b = ReplayBuilder::new(run(), road(), &every_step(1.5)).unwrap();
    let main = 0;
    for (k, x3) in [530.0, 533.0, 536.0, 539.0].into_iter().enumerate() {
        let t = 0.5 * k as f64;
        let cars = [car(1, 1, 100.0, 20.0, main), car(2, 2, 200.0, 10.0, main), car(3, 1, x3, 15.0, main)];
        b.push_step(t, &cars, None).unwrap();
    }
    let h = b.finish().header;
    for s in &h.frames.speed_kmh {
        assert!((s - 54.0).abs() < 1e-9, "{s}");
    }
    assert_eq!(h.frames.exit_flow_veh_per_lane_h[1], 0.0);
    assert!((h.frames.exit_flow_veh_per_lane_h[2] - 1.0 / (1.5 / 3600.0) / 3.0).abs() < 1e-9);
    assert!((h.frames.exit_flow_veh_per_lane_h[3] - 800.0).abs() < 1e-9);
    assert_eq!(h.frames.misses, vec![0, 0, 0, 0], "a mainline car on lane 1 reached its lane");
    assert_eq!(h.frames.correct_exit_flow_veh_per_lane_h, h.frames.exit_flow_veh_per_lane_h, "no miss");
}

#[test]
fn a_vehicle_past_the_zone_end_outside_its_lane_is_a_miss_once() {
    let mut b = ReplayBuilder::new(run(), road(), &every_step(10.0)).unwrap();
    // Car 5 is bound for the off-ramp but on lane 1; car 6 is already past L at the start.
    b.push_step(0.0, &[car(5, 1, 534.0, 10.0, flags::OFF_RAMP), car(6, 2, 600.0, 10.0, flags::OFF_RAMP)], None)
        .unwrap();
    b.push_step(0.5, &[car(5, 1, 536.0, 10.0, flags::OFF_RAMP), car(6, 2, 605.0, 10.0, flags::OFF_RAMP)], None)
        .unwrap();
    b.push_step(1.0, &[car(5, 0, 540.0, 10.0, flags::OFF_RAMP)], None).unwrap();
    let replay = b.finish();
    assert_eq!(replay.header.frames.misses, vec![0, 1, 1], "car 6 was past L before the replay began");
    // The miss counts in the exit flow but not in the correct-exit flow.
    let f = &replay.header.frames;
    assert!(f.exit_flow_veh_per_lane_h[1] > 0.0);
    assert_eq!(f.correct_exit_flow_veh_per_lane_h, vec![0.0, 0.0, 0.0]);
    let o = replay.offsets().unwrap();
    let f0 = replay.frame(&o, 0);
    assert_eq!(f0.vehicles[1].flags & flags::MISSED, flags::MISSED, "car 6 is still shown as missed");
    assert_eq!(f0.vehicles[0].flags & flags::MISSED, 0);
    // The miss stays marked although the car drifts onto lane 0 afterwards.
    assert_eq!(replay.frame(&o, 2).vehicles[0].flags & flags::MISSED, flags::MISSED);
}

#[test]
fn frames_are_thinned_to_whole_steps() {
    let config = ReplayConfig { frame_interval_s: 1.2, live_window_s: 5.0 };
    let mut b = ReplayBuilder::new(run(), road(), &config).unwrap();
    for k in 0..10 {
        b.push_step(0.5 * f64::from(k), &[car(1, 1, f64::from(k), 1.0, 0)], None).unwrap();
    }
    let h = b.finish().header;
    assert_eq!(h.frame_interval_s, 1.0, "1.2 s rounds to two steps of 0.5 s");
    assert_eq!(h.frames.time_s, vec![0.0, 1.0, 2.0, 3.0, 4.0]);
    let auto = ReplayConfig::auto(3600.0, 0.2);
    assert_eq!(auto.frame_interval_s, 1.0, "an hour is thinned to about 3600 frames");
    assert_eq!(ReplayConfig::auto(600.0, 0.2).frame_interval_s, 0.2, "10 minutes keep every step");
}

#[test]
fn bad_settings_and_files_name_the_field_or_the_data() {
    let bad = ReplayConfig { frame_interval_s: f64::NAN, live_window_s: 60.0 };
    let e = ReplayBuilder::new(run(), road(), &bad).err().unwrap().to_string();
    assert!(e.contains("frame_interval_s"), "{e}");
    let bad = ReplayConfig { frame_interval_s: 1.0, live_window_s: 0.1 };
    let e = ReplayBuilder::new(run(), road(), &bad).err().unwrap().to_string();
    assert!(e.contains("live_window_s"), "{e}");
    let mut r = run();
    r.dt_s = 0.0;
    assert!(ReplayBuilder::new(r, road(), &every_step(1.0)).err().unwrap().to_string().contains("run.dt_s"));

    let mut b = ReplayBuilder::new(run(), road(), &every_step(1.0)).unwrap();
    let e = b.push_step(0.0, &[], Some((&["a".to_string()], &[1.0; 5]))).unwrap_err().to_string();
    assert!(e.contains("cell_values.values"), "{e}");

    let mut b = ReplayBuilder::new(run(), road(), &every_step(1.0)).unwrap();
    b.push_step(0.0, &[car(1, 1, 0.0, 1.0, 0)], None).unwrap();
    let good = b.finish();
    let text = good.to_json().unwrap();
    let wrong_tag = text.replace("weave-replay/1", "weave-replay/9");
    let e = Replay::from_json(&wrong_tag, Path::new("f.json")).unwrap_err().to_string();
    assert!(e.contains("format"), "{e}");
    // An index that promises more vehicles than the data holds.
    let lying = text.replace("\"vehicles\":[1]", "\"vehicles\":[4000000000]");
    assert_ne!(lying, text);
    let e = Replay::from_json(&lying, Path::new("f.json")).unwrap_err();
    assert!(matches!(e, ReplayError::Data(_)), "{e}");
    let e = Replay::from_json("{\"header\": 3}", Path::new("f.json")).unwrap_err().to_string();
    assert!(e.starts_with("f.json: "), "{e}");
    let e = Replay::from_json(&text.replace("\"data\":\"", "\"data\":\"!!"), Path::new("f.json")).unwrap_err();
    assert!(e.to_string().contains("base64"), "{e}");
}

#[test]
fn a_recorded_run_has_every_vehicle_and_the_same_bytes_for_the_same_seed() {
    let (sim, a) = common::recorded_run(20.0, true, None);
    let (_, b) = common::recorded_run(20.0, true, None);
    assert_eq!(a.to_json().unwrap(), b.to_json().unwrap(), "same seed, same bytes");
    let h = &a.header;
    assert_eq!(h.frames.len(), 101, "every 0.2 s step of 20 s, t = 0 included");
    assert_eq!(*h.frames.time_s.last().unwrap(), sim.time());
    assert_eq!(*h.frames.vehicles.last().unwrap() as usize, sim.vehicles().len());
    assert_eq!(h.cell_value_names, vec!["w_speed", "w_exit"]);
    let o = a.offsets().unwrap();
    let last = a.frame(&o, h.frames.len() - 1);
    for (r, v) in last.vehicles.iter().zip(sim.vehicles()) {
        assert_eq!(r.id, v.id);
        assert!((r.x - v.state.x).abs() < h.x_quantum_m);
        assert_eq!(r.flags & flags::CAV != 0, v.kind == weave_sim::VehicleKind::Cav);
    }
}

#[test]
fn the_page_is_self_contained() {
    let (_, replay) = common::recorded_run(5.0, false, None);
    let page = weave_replay::render(&replay).unwrap();
    assert!(page.starts_with("<!doctype html>"));
    assert!(!page.contains("{{"), "every placeholder filled");
    for remote in ["http://", "https://", "src=\"", "<link"] {
        assert!(!page.contains(remote), "no external resource: {remote}");
    }
    // The data block cannot end its script element early.
    let start = page.find("id=\"weave-replay-data\"").unwrap();
    let block = &page[start..];
    let end = block.find("</script>").unwrap();
    assert!(block[..end].contains("\"format\":\"weave-replay/1\""));
}
