//! The viewer in headless Chromium: it loads without console errors or network requests, the
//! canvas shows vehicles at their recorded positions in their colours (pixels read back), the
//! road where there is none, the heat map of the cell values, and Play advances the time.
//!
//! Needs `node`, Chromium (`/usr/bin/chromium` or `WEAVE_CHROMIUM`) and `npm ci` in
//! `tests/browser/`; without them the test prints why and passes, unless
//! `WEAVE_REQUIRE_BROWSER=1` (set by `.ci/run`, which installs them).

mod common;

use std::path::{Path, PathBuf};
use std::process::Command;

use serde_json::json;
use weave_replay::{flags, Replay};

// The viewer's palette (src/viewer/viewer.js), pinned here on purpose.
const HV_MAIN: [u8; 3] = [0x8c, 0x96, 0xa0];
const HV_OFF: [u8; 3] = [0xe3, 0x9b, 0x2d];
const CAV_MAIN: [u8; 3] = [0x2f, 0x6f, 0xdb];
const CAV_OFF: [u8; 3] = [0x14, 0xa4, 0x4d];
const ZONE: [u8; 3] = [0x4b, 0x51, 0x5a];
const HEAT: [[f64; 3]; 3] = [[44.0, 123.0, 182.0], [255.0, 255.0, 191.0], [215.0, 25.0, 28.0]];

fn heat(u: f64) -> [u8; 3] {
    let v = u.clamp(0.0, 1.0) * 2.0;
    let i = (v.floor() as usize).min(1);
    let f = v - i as f64;
    std::array::from_fn(|j| (HEAT[i][j] + f * (HEAT[i + 1][j] - HEAT[i][j])).round() as u8)
}

fn colour(f: u8) -> [u8; 3] {
    match (f & flags::CAV != 0, f & flags::OFF_RAMP != 0) {
        (false, false) => HV_MAIN,
        (false, true) => HV_OFF,
        (true, false) => CAV_MAIN,
        (true, true) => CAV_OFF,
    }
}

/// Why the browser check cannot run here, if it cannot.
fn missing_tools(dir: &Path) -> Option<String> {
    let chromium = std::env::var("WEAVE_CHROMIUM").unwrap_or_else(|_| "/usr/bin/chromium".into());
    if !Path::new(&chromium).exists() {
        return Some(format!("no Chromium at {chromium} (apt-get install chromium, or set WEAVE_CHROMIUM)"));
    }
    if Command::new("node").arg("--version").output().is_err() {
        return Some("no `node` on PATH".into());
    }
    if !dir.join("node_modules/playwright-core").is_dir() {
        return Some(format!("no playwright-core (run `npm ci --prefix {}`)", dir.display()));
    }
    None
}

/// Probes of one frame: vehicles of every kind and destination at their centres, the bare road,
/// and (with `heat`) free cell areas in their heat colours.
fn probes(replay: &Replay, k: usize, heat_name: Option<&str>) -> Vec<serde_json::Value> {
    let offsets = replay.offsets().unwrap();
    let frame = replay.frame(&offsets, k);
    let h = &replay.header;
    let road = &h.road;
    let w = road.lane_width_m;
    let t = frame.time_s;
    let mut out = Vec::new();
    let free =
        |x: f64, y: f64, dx: f64, dy: f64| frame.vehicles.iter().all(|v| (v.x - x).abs() > dx || (v.y - y).abs() > dy);
    let mut per_class = [0usize; 4];
    for v in &frame.vehicles {
        let class = usize::from(v.flags & flags::CAV != 0) * 2 + usize::from(v.flags & flags::OFF_RAMP != 0);
        let inside = v.x > road.x_start_m + 60.0 && v.x < road.x_end_m - 60.0;
        if per_class[class] < 2 && inside && v.heading.abs() < 0.05 && v.flags & flags::SCRIPTED == 0 {
            per_class[class] += 1;
            out.push(json!({
                "label": format!("vehicle {} ({:?} flags {})", v.id, class, v.flags),
                "t": t, "heat": "", "focus": v.x, "span": 100, "x": v.x, "y": v.y, "rgb": colour(v.flags),
            }));
        }
    }
    assert!(
        per_class.iter().filter(|&&n| n > 0).count() >= 3,
        "the run shows at least three vehicle classes: {per_class:?}"
    );
    // Bare road in the weaving zone, away from vehicles and cell borders.
    let cell_len = road.weaving_end_m / f64::from(road.cells_per_lane);
    let mut road_probes = 0;
    for c in 0..road.cells_per_lane {
        let x = (f64::from(c) + 0.5) * cell_len;
        let y = 2.5 * w;
        if road_probes < 3 && free(x, y, 8.0, 2.5) {
            road_probes += 1;
            out.push(json!({"label": format!("road at x = {x:.1}"), "t": t, "heat": "", "focus": x, "span": 100,
                "x": x, "y": y, "rgb": ZONE}));
        }
    }
    assert!(road_probes > 0, "a free stretch of lane 2 at t = {t}");
    if let Some(name) = heat_name {
        let j = h.cell_value_names.iter().position(|n| n == name).expect("component");
        let m = h.cell_value_names.len();
        let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
        for kk in 0..h.frames.len() {
            if let Some(cv) = replay.frame(&offsets, kk).cell_values {
                for c in cv.chunks(m) {
                    lo = lo.min(f64::from(c[j]));
                    hi = hi.max(f64::from(c[j]));
                }
            }
        }
        let cv = frame.cell_values.as_ref().expect("frame has cell values");
        let mut n = 0;
        for lane in 0..road.lanes {
            for c in 0..road.cells_per_lane {
                let x = (f64::from(c) + 0.5) * cell_len;
                let y = f64::from(lane) * w + 0.3;
                let cell = usize::from(lane) * road.cells_per_lane as usize + c as usize;
                let value = f64::from(cv[cell * m + j]);
                if free(x, y, 4.0, 1.8) && (c % 3 == 0) {
                    n += 1;
                    out.push(json!({"label": format!("heat of cell {cell} ({value})"), "t": t, "heat": name,
                        "focus": x, "span": 100, "x": x, "y": y, "rgb": heat((value - lo) / (hi - lo))}));
                }
            }
        }
        assert!(n >= 4, "free cells to probe the heat map");
    }
    out
}

#[test]
fn viewer_shows_the_recorded_run_in_headless_chromium() {
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/browser");
    if let Some(why) = missing_tools(&dir) {
        if std::env::var("WEAVE_REQUIRE_BROWSER").is_ok_and(|v| v == "1") {
            panic!("browser check required (WEAVE_REQUIRE_BROWSER=1) but cannot run: {why}");
        }
        eprintln!("skipped: the browser check cannot run here: {why}");
        return;
    }
    let (_, replay) = common::recorded_run(40.0, true, None);
    let n = replay.header.frames.len();
    let mut all = probes(&replay, n / 2, Some("w_speed"));
    all.extend(probes(&replay, n / 5, None));
    let tmp = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("replay-browser");
    std::fs::create_dir_all(&tmp).unwrap();
    let page = tmp.join("replay.html");
    weave_replay::write_html(&replay, &page).unwrap();
    let spec = tmp.join("probes.json");
    std::fs::write(&spec, serde_json::to_vec(&json!({"probes": all, "play": true})).unwrap()).unwrap();
    let out = Command::new("node").arg(dir.join("check.mjs")).arg(&page).arg(&spec).output().expect("node runs");
    let stdout = String::from_utf8_lossy(&out.stdout);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "browser check failed:\n{stdout}\n{stderr}");
    let report: serde_json::Value = serde_json::from_str(stdout.trim()).expect("one JSON report");
    assert_eq!(report["probes"].as_u64(), Some(all.len() as u64));
    assert!(report["console_errors"].as_array().unwrap().is_empty());
    eprintln!("browser check: {stdout}");
}
