//! The `weave` binary end to end: simulate writes the promised files and keys, validate names the
//! offending field.

use std::process::Command;

fn weave() -> Command {
    Command::new(env!("CARGO_BIN_EXE_weave"))
}

#[test]
fn simulate_writes_outputs_with_the_documented_keys() {
    let out = std::env::temp_dir().join(format!("weave-cli-{}", std::process::id()));
    let st = weave()
        .args([
            "simulate",
            "--duration",
            "60",
            "--seed",
            "3",
            "--penetration",
            "0.2",
            "--trajectories",
            "--quiet",
            "--out",
        ])
        .arg(&out)
        .status()
        .unwrap();
    assert!(st.success());
    let m: serde_json::Value = serde_json::from_slice(&std::fs::read(out.join("metrics.json")).unwrap()).unwrap();
    for k in [
        "space_mean_speed_kmh",
        "exit_flow_veh_per_lane_h",
        "misses",
        "collisions",
        "arrived",
        "entered",
        "departed",
        "in_network_end",
        "queued_end",
        "vehicle_updates",
        "seed",
        "scenario",
        "controller",
        "penetration",
        "misses_hv",
        "misses_cav",
        "weaving_vehicles",
        "miss_share",
    ] {
        assert!(m.get(k).is_some(), "metrics.json lacks {k}");
    }
    assert_eq!(m["seed"], 3);
    assert_eq!(m["controller"], "hdm");
    assert_eq!(m["duration_s"], 60.0);
    let traj = std::fs::read_to_string(out.join("trajectories.csv")).unwrap();
    let header = traj.lines().next().unwrap();
    for c in ["time", "id", "kind", "lane", "x", "y", "heading", "speed", "accel", "turn_signal"] {
        assert!(header.split(',').any(|h| h == c), "trajectories.csv lacks {c}");
    }
    assert!(traj.lines().count() > 1000);
    for f in ["cumulative.csv", "aggregates.csv"] {
        assert!(out.join(f).exists());
    }
    std::fs::remove_dir_all(&out).ok();
}

#[test]
#[cfg(unix)]
fn a_closed_stdout_ends_the_run_without_a_panic() {
    // `weave validate FILE | true`: the reading end is closed before the child starts, so its
    // one line of output meets a broken pipe.
    let (reader, writer) = std::io::pipe().unwrap();
    drop(reader);
    let scenario = concat!(env!("CARGO_MANIFEST_DIR"), "/../../scenarios/basel.toml");
    let out = weave().args(["validate", scenario]).stdout(writer).output().unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(!stderr.contains("panicked"), "stderr: {stderr}");
    // Ended by the signal, as `head` leaves other tools, not by an error exit of its own.
    use std::os::unix::process::ExitStatusExt;
    const SIGPIPE: i32 = 13; // Linux and the BSDs
    assert_eq!(out.status.signal(), Some(SIGPIPE), "status: {:?}", out.status);
}

#[test]
fn validate_names_the_offending_field() {
    let dir = std::env::temp_dir().join(format!("weave-val-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let bad = dir.join("bad.toml");
    std::fs::write(&bad, weave_sim::spec::BASEL_TOML.replace("lane_width_m = 3.75", "lane_width_m = -3.75")).unwrap();
    let o = weave().arg("validate").arg(&bad).output().unwrap();
    assert!(!o.status.success());
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("road.lane_width_m"), "{err}");
    assert!(!err.contains("panicked"), "{err}");
    let good = weave()
        .args(["validate", concat!(env!("CARGO_MANIFEST_DIR"), "/../../scenarios/basel.toml")])
        .output()
        .unwrap();
    assert!(good.status.success());
    let unknown = weave()
        .args(["simulate", "--controller", "nope", "--duration", "1", "--quiet", "--out"])
        .arg(dir.join("o"))
        .output()
        .unwrap();
    assert!(!unknown.status.success());
    assert!(String::from_utf8_lossy(&unknown.stderr).contains("unknown controller"));
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn mpc_controller_and_bench_mpc_report_their_numbers() {
    let dir = std::env::temp_dir().join(format!("weave-mpc-cli-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let sc = dir.join("short.toml");
    std::fs::write(&sc, weave_sim::spec::BASEL_TOML.replace("warmup_s = 600.0", "warmup_s = 8.0")).unwrap();
    let st = weave()
        .args(["simulate", "--controller", "mpc", "--penetration", "0.5", "--duration", "4", "--quiet", "--scenario"])
        .arg(&sc)
        .arg("--out")
        .arg(dir.join("run"))
        .status()
        .unwrap();
    assert!(st.success());
    let m: serde_json::Value = serde_json::from_slice(&std::fs::read(dir.join("run/metrics.json")).unwrap()).unwrap();
    for k in ["mpc_solves", "mpc_fallbacks"] {
        assert!(m.get(k).is_some(), "metrics.json lacks {k}");
    }
    let t: serde_json::Value = serde_json::from_slice(&std::fs::read(dir.join("run/timings.json")).unwrap()).unwrap();
    for k in ["mpc_solve_us_median", "mpc_solve_us_p99", "wall_seconds"] {
        assert!(t.get(k).is_some() && m.get(k).is_none(), "{k} belongs in timings.json only");
    }
    assert!(m["mpc_solves"].as_f64().unwrap() > 0.0);
    assert_eq!(m["controller"], "mpc");
    assert!(m.get("misses_cav").is_some() && m.get("misses_hv").is_some());
    let st = weave()
        .args(["simulate", "--controller", "mpc", "--mpc-variant", "paper", "--penetration", "0.5", "--duration", "2"])
        .args(["--quiet", "--scenario"])
        .arg(&sc)
        .arg("--out")
        .arg(dir.join("paper"))
        .status()
        .unwrap();
    assert!(st.success());
    let m: serde_json::Value = serde_json::from_slice(&std::fs::read(dir.join("paper/metrics.json")).unwrap()).unwrap();
    assert_eq!(m["controller"], "mpc-paper");
    let bad = weave().args(["simulate", "--controller", "mpc", "--mpc-variant", "plain", "--quiet"]).output().unwrap();
    assert!(!bad.status.success());
    assert!(
        String::from_utf8_lossy(&bad.stderr).contains("unknown MPC variant"),
        "{}",
        String::from_utf8_lossy(&bad.stderr)
    );
    let set = dir.join("qps.bin");
    let o = weave().args(["bench", "mpc", "--duration", "1", "--warmup", "6", "--out"]).arg(&set).output().unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let text = String::from_utf8_lossy(&o.stdout);
    assert!(text.contains("per QP") && text.contains("per CAV decision") && text.contains("wall end to end"), "{text}");
    let (_, problems) = weave_mpc::record::read_set(&mut std::fs::File::open(&set).unwrap()).unwrap();
    assert!(!problems.is_empty());
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn calibrate_prints_the_table_beside_the_paper_and_writes_it() {
    let dir = std::env::temp_dir().join(format!("weave-cal-{}", std::process::id()));
    let o = weave().args(["calibrate", "--seeds", "101-102", "--duration", "600", "--out"]).arg(&dir).output().unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let text = String::from_utf8_lossy(&o.stdout);
    assert!(text.contains("paper (HDM, 0 %)") && text.contains("55.45") && text.contains("1663"), "{text}");
    assert!(text.contains("mean +- sd") && text.contains("miss share"), "{text}");
    let csv = std::fs::read_to_string(dir.join("calibration.csv")).unwrap();
    let rows: Vec<&str> = csv.lines().collect();
    assert_eq!(rows.len(), 3, "{csv}");
    assert!(rows[1].starts_with("101,") && rows[2].starts_with("102,"));
    // The table's numbers are those of the runs: seed 101 equals `weave simulate --seed 101`.
    let run = dir.join("run101");
    let st = weave()
        .args(["simulate", "--seed", "101", "--duration", "600", "--quiet", "--out"])
        .arg(&run)
        .status()
        .unwrap();
    assert!(st.success());
    let m: serde_json::Value = serde_json::from_slice(&std::fs::read(run.join("metrics.json")).unwrap()).unwrap();
    let speed: f64 = rows[1].split(',').nth(1).unwrap().parse().unwrap();
    assert!((speed - m["space_mean_speed_kmh"].as_f64().unwrap()).abs() < 1e-5);
    let bad = weave().args(["calibrate", "--seeds", "9-3"]).output().unwrap();
    assert!(!bad.status.success());
    assert!(String::from_utf8_lossy(&bad.stderr).contains("--seeds"));
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn replay_pages_come_from_simulate_and_from_a_trajectory_folder() {
    let base = std::env::temp_dir().join(format!("weave-cli-replay-{}", std::process::id()));
    let (direct, rebuilt) = (base.join("direct"), base.join("rebuilt"));
    let run = |out: &std::path::Path, flag: &str| {
        let o = weave()
            .args(["simulate", "--duration", "20", "--seed", "4", "--penetration", "0.5", "--quiet", flag, "--out"])
            .arg(out)
            .output()
            .unwrap();
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        String::from_utf8_lossy(&o.stdout).to_string()
    };
    let said = run(&direct, "--replay");
    assert!(said.contains("replay.html") && said.contains("101 frames"), "{said}");
    assert!(direct.join("replay.json").is_file() && direct.join("scenario.toml").is_file());
    run(&rebuilt, "--trajectories");
    assert!(!rebuilt.join("replay.html").exists());
    let o = weave().arg("replay").arg(&rebuilt).output().unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let page = std::fs::read_to_string(rebuilt.join("replay.html")).unwrap();
    assert!(page.contains("weave-replay/1") && page.contains("basel / hdm / 50 % CAV / seed 4"));
    // The page of the replay.json folder can be rewritten too (after a viewer update).
    let o = weave().arg("replay").arg(&direct).arg("--out").arg(base.join("again.html")).output().unwrap();
    assert!(o.status.success());
    assert_eq!(std::fs::read(base.join("again.html")).unwrap(), std::fs::read(direct.join("replay.html")).unwrap());
    // A folder without either file says what to run.
    let empty = base.join("empty");
    std::fs::create_dir_all(&empty).unwrap();
    let o = weave().arg("replay").arg(&empty).output().unwrap();
    assert!(!o.status.success());
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("neither replay.json nor trajectories.csv"), "{err}");
    // A corrupt replay.json is an error naming the file, not a panic.
    std::fs::write(empty.join("replay.json"), "{\"header\": 1").unwrap();
    let o = weave().arg("replay").arg(&empty).output().unwrap();
    assert_eq!(o.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&o.stderr).contains("replay.json"));
    std::fs::remove_dir_all(&base).ok();
}

#[test]
fn an_mpc_run_writes_the_same_bytes_for_the_same_seed_with_one_or_two_threads() {
    let base = std::env::temp_dir().join(format!("weave-cli-determinism-{}", std::process::id()));
    std::fs::create_dir_all(&base).unwrap();
    let sc = base.join("short.toml");
    std::fs::write(&sc, weave_sim_basel().replace("warmup_s = 600.0", "warmup_s = 20.0")).unwrap();
    let run = |name: &str, threads: &str| {
        let out = base.join(name);
        let o = weave()
            .env("RAYON_NUM_THREADS", threads)
            .args(["simulate", "--controller", "mpc", "--penetration", "0.5", "--duration", "6", "--seed", "9"])
            .args(["--trajectories", "--replay", "--quiet", "--scenario"])
            .arg(&sc)
            .arg("--out")
            .arg(&out)
            .output()
            .unwrap();
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        out
    };
    let a = run("a", "1");
    let files: Vec<String> = {
        let mut v: Vec<String> =
            std::fs::read_dir(&a).unwrap().map(|e| e.unwrap().file_name().to_string_lossy().to_string()).collect();
        v.sort();
        v
    };
    for f in ["metrics.json", "timings.json", "trajectories.csv", "replay.json", "replay.html", "scenario.toml"] {
        assert!(files.iter().any(|x| x == f), "{f} written: {files:?}");
    }
    for (other, threads) in [("b", "1"), ("c", "2")] {
        let b = run(other, threads);
        for f in files.iter().filter(|f| *f != "timings.json") {
            let (x, y) = (std::fs::read(a.join(f)).unwrap(), std::fs::read(b.join(f)).unwrap());
            assert!(x == y, "{f} differs between two runs of seed 9 (1 thread and {threads})");
        }
    }
    std::fs::remove_dir_all(&base).ok();
}

fn weave_sim_basel() -> String {
    std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/../../scenarios/basel.toml")).unwrap()
}

/// `weave simulate --controller mpc` on `scenario`: refused with the learned predictor, with an
/// error naming `field` and pointing to `--predictor cv`, and no outputs; run with `cv`.
fn assert_refused_by_the_learned_predictor(scenario: &std::path::Path, base: &std::path::Path, field: &str) {
    let run = |predictor: &str| {
        weave()
            .args(["simulate", "--controller", "mpc", "--penetration", "0.5", "--duration", "2", "--quiet"])
            .args(["--predictor", predictor, "--scenario"])
            .arg(scenario)
            .arg("--out")
            .arg(base.join(predictor))
            .output()
            .unwrap()
    };
    let o = run("evolve");
    assert!(!o.status.success());
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains(field) && err.contains("--predictor cv"), "{err}");
    assert!(!base.join("evolve").join("metrics.json").exists(), "no outputs for a refused run");
    assert!(run("cv").status.success());
}

#[test]
fn the_learned_predictor_refuses_a_scenario_step_it_was_not_trained_for() {
    let base = std::env::temp_dir().join(format!("weave-cli-dt-{}", std::process::id()));
    std::fs::create_dir_all(&base).unwrap();
    let sc = base.join("fine.toml");
    let text = weave_sim_basel().replace("warmup_s = 600.0", "warmup_s = 4.0").replace("dt_s = 0.2", "dt_s = 0.1");
    std::fs::write(&sc, text).unwrap();
    assert_refused_by_the_learned_predictor(&sc, &base, "dt_s");
    std::fs::remove_dir_all(&base).ok();
}

#[test]
fn the_learned_predictor_refuses_a_road_it_was_not_trained_on() {
    // The platoon check runs on one lane: the shipped model knows the Basel road only.
    let base = std::env::temp_dir().join(format!("weave-cli-road-{}", std::process::id()));
    let platoon = concat!(env!("CARGO_MANIFEST_DIR"), "/../../scenarios/platoon.toml");
    assert_refused_by_the_learned_predictor(std::path::Path::new(platoon), &base, "road.main_lanes");
    std::fs::remove_dir_all(&base).ok();
}

#[test]
fn train_upper_validates_against_action_zero_and_ships_the_best_validated_policy() {
    let dir = std::env::temp_dir().join(format!("weave-cli-validate-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let cfg = dir.join("train.toml");
    std::fs::write(&cfg, "[validation]\nevery = 2\nseeds = [211, 212]\npenetrations = [0.6]\n").unwrap();
    let pol = dir.join("policy");
    let o = weave()
        .args(["train", "upper", "--controller", "bilevel-g", "--quick", "--predictor", "cv", "--quiet", "--config"])
        .arg(&cfg)
        .arg("--out")
        .arg(&pol)
        .output()
        .unwrap();
    let text = String::from_utf8_lossy(&o.stdout);
    assert!(o.status.success(), "{text}{}", String::from_utf8_lossy(&o.stderr));
    assert!(text.contains("episode 1: penetration") && text.contains("episode 2: penetration"), "{text}");
    assert!(text.contains("shipped: the best of 1 validations, after 2 episodes"), "{text}");
    for f in ["validation.csv", "validation.png", "checkpoint/best_actor.bpk"] {
        assert!(pol.join(f).exists(), "{f} missing");
    }
    let card: serde_json::Value = serde_json::from_slice(&std::fs::read(pol.join("card.json")).unwrap()).unwrap();
    assert_eq!(card["validation"]["episodes"], 2);
    assert_eq!(card["validation"]["cases"], 2);
    assert_eq!(
        std::fs::read(pol.join("policy.bpk")).unwrap(),
        std::fs::read(pol.join("checkpoint/best_actor.bpk")).unwrap()
    );
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn train_upper_quick_writes_a_policy_that_simulate_runs() {
    let dir = std::env::temp_dir().join(format!("weave-cli-upper-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let pol = dir.join("policy");
    let o = weave()
        .args(["train", "upper", "--controller", "bilevel-l", "--quick", "--predictor", "cv", "--quiet", "--out"])
        .arg(&pol)
        .output()
        .unwrap();
    let text = String::from_utf8_lossy(&o.stdout);
    assert!(o.status.success(), "{text}{}", String::from_utf8_lossy(&o.stderr));
    assert!(text.contains("episode 2: penetration"), "{text}");
    for f in ["policy.bpk", "card.json", "train_log.csv", "training.png", "checkpoint/state.json"] {
        assert!(pol.join(f).exists(), "{f} missing");
    }
    let card: serde_json::Value = serde_json::from_slice(&std::fs::read(pol.join("card.json")).unwrap()).unwrap();
    assert_eq!(card["controller"], "bilevel-l");
    assert_eq!(card["episodes"], 2);
    assert_eq!(std::fs::read_to_string(pol.join("train_log.csv")).unwrap().lines().count(), 3);
    // Run again with more episodes: it resumes after the two finished ones.
    let o = weave()
        .args([
            "train",
            "upper",
            "--controller",
            "bilevel-l",
            "--quick",
            "--episodes",
            "3",
            "--predictor",
            "cv",
            "--quiet",
            "--out",
        ])
        .arg(&pol)
        .output()
        .unwrap();
    let text = String::from_utf8_lossy(&o.stdout);
    assert!(
        o.status.success() && text.contains("resumed") && text.contains("episode 3:") && !text.contains("episode 1:"),
        "{text}"
    );

    let run = dir.join("run");
    let st = weave()
        .args(["simulate", "--scenario", "scenarios/basel_peak.toml", "--controller", "bilevel-l", "--predictor", "cv"])
        .args(["--duration", "10", "--penetration", "0.6", "--quiet", "--policy"])
        .arg(&pol)
        .arg("--out")
        .arg(&run)
        .current_dir(concat!(env!("CARGO_MANIFEST_DIR"), "/../.."))
        .status()
        .unwrap();
    assert!(st.success());
    let m: serde_json::Value = serde_json::from_slice(&std::fs::read(run.join("metrics.json")).unwrap()).unwrap();
    assert_eq!(m["controller"], "bilevel-l");
    assert_eq!(m["upper_steps"], 10.0);
    assert!(m["upper_mean_weight_exit_y"].as_f64().unwrap() > 0.0);

    // A policy of the other controller, and a folder without one, are clear errors.
    let o = weave()
        .args(["simulate", "--controller", "bilevel-g", "--predictor", "cv", "--policy"])
        .arg(&pol)
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success() && err.contains("holds a `bilevel-l` policy"), "{err}");
    let o = weave()
        .args(["simulate", "--controller", "bilevel-g", "--predictor", "cv", "--policy"])
        .arg(&dir)
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success() && err.contains("weave train upper"), "{err}");
    std::fs::remove_dir_all(&dir).ok();
}
