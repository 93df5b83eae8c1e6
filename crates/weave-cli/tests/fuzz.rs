//! Seeded mutation fuzzing of every input file the tool reads: the shipped scenarios, a small
//! predictor dataset, a recorded QP set and the shipped model card. Each mutated input must end
//! in `Ok` (and then be usable: simulated, solved, run through the model) or in an error with a
//! message, within a time bound: never a panic, a hang or an abort.

use std::path::Path;
use std::sync::mpsc::{channel, RecvTimeoutError};
use std::time::{Duration, Instant};

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use weave_sim::{ScenarioSpec, Simulation};

/// Time bound of one case (generous: debug-free test profile, two shared cores).
const BOUND: Duration = Duration::from_secs(60);

/// Run `f` on its own thread; fail the test on a panic or when it outlives [`BOUND`].
fn bounded<T: Send + 'static>(label: &str, f: impl FnOnce() -> T + Send + 'static) -> T {
    let (tx, rx) = channel();
    std::thread::spawn(move || {
        let _ = tx.send(f());
    });
    match rx.recv_timeout(BOUND) {
        Ok(v) => v,
        Err(RecvTimeoutError::Timeout) => panic!("{label}: no result within {BOUND:?} (a hang)"),
        Err(RecvTimeoutError::Disconnected) => panic!("{label}: panicked (message above)"),
    }
}

const NASTY_NUMBERS: [&str; 16] = [
    "0",
    "-1",
    "1e308",
    "-1e308",
    "nan",
    "inf",
    "1e-300",
    "0.7",
    "29.9",
    "4294967295",
    "18446744073709551615",
    "2.5",
    "-0.0",
    "100000",
    "1e9",
    "7",
];

/// One text mutation: a number replaced by a nasty one, a line dropped or doubled, a byte
/// replaced, or the text cut.
fn mutate_text(text: &str, rng: &mut ChaCha8Rng) -> String {
    let b = text.as_bytes();
    match rng.random_range(0..10) {
        0..=5 => {
            // Spans of number literals.
            let mut spans = Vec::new();
            let mut i = 0;
            while i < b.len() {
                if b[i].is_ascii_digit() && (i == 0 || !(b[i - 1].is_ascii_alphanumeric() || b[i - 1] == b'_')) {
                    let start = if i > 0 && b[i - 1] == b'-' { i - 1 } else { i };
                    let mut j = i;
                    while j < b.len() && (b[j].is_ascii_digit() || matches!(b[j], b'.' | b'e' | b'E' | b'-' | b'+')) {
                        j += 1;
                    }
                    spans.push((start, j));
                    i = j;
                } else {
                    i += 1;
                }
            }
            if spans.is_empty() {
                return text.to_string();
            }
            let (s, e) = spans[rng.random_range(0..spans.len())];
            let v = NASTY_NUMBERS[rng.random_range(0..NASTY_NUMBERS.len())];
            format!("{}{v}{}", &text[..s], &text[e..])
        }
        6 | 7 => {
            let lines: Vec<&str> = text.lines().collect();
            let k = rng.random_range(0..lines.len());
            let mut out: Vec<&str> = Vec::with_capacity(lines.len() + 1);
            for (i, l) in lines.iter().enumerate() {
                if i != k || rng.random_bool(0.5) {
                    out.push(l);
                }
                if i == k {
                    out.push(l);
                }
            }
            out.join("\n")
        }
        8 => {
            let mut v = b.to_vec();
            let k = rng.random_range(0..v.len());
            v[k] = b" =[]{}\"',.#0123456789abcxyz\n"[rng.random_range(0..29)];
            String::from_utf8_lossy(&v).to_string()
        }
        _ => {
            let mut k = rng.random_range(0..b.len());
            while !text.is_char_boundary(k) {
                k -= 1;
            }
            text[..k].to_string()
        }
    }
}

/// One byte mutation: flipped bytes, a nasty u32 or f64 at a random place or at `targets`, or a
/// cut.
fn mutate_bytes(bytes: &[u8], targets: &[usize], rng: &mut ChaCha8Rng) -> Vec<u8> {
    let mut v = bytes.to_vec();
    let n = v.len();
    match rng.random_range(0..8) {
        0 | 1 => {
            for _ in 0..rng.random_range(1..8) {
                let k = rng.random_range(0..n);
                v[k] ^= 1 << rng.random_range(0..8);
            }
        }
        2 | 3 => {
            let at = if targets.is_empty() || rng.random_bool(0.3) {
                rng.random_range(0..n - 4)
            } else {
                targets[rng.random_range(0..targets.len())]
            };
            let u: u32 = [0, 1, u32::MAX, i32::MAX as u32, 1000, 1001, 7][rng.random_range(0..7)];
            v[at..at + 4].copy_from_slice(&u.to_le_bytes());
        }
        4 | 5 => {
            let at = if targets.is_empty() || rng.random_bool(0.3) {
                rng.random_range(0..n - 8)
            } else {
                targets[rng.random_range(0..targets.len())].min(n - 8)
            };
            let f: f64 = [f64::NAN, f64::INFINITY, 1e308, -0.0, 1e-310, -1e9][rng.random_range(0..6)];
            if rng.random_bool(0.5) {
                v[at..at + 8].copy_from_slice(&f.to_le_bytes());
            } else {
                v[at..at + 4].copy_from_slice(&(f as f32).to_le_bytes());
            }
        }
        6 => v.truncate(rng.random_range(0..n)),
        _ => {
            let k = rng.random_range(0..n);
            v.insert(k, rng.random());
        }
    }
    v
}

fn scenario_case(text: String) -> Result<String, String> {
    let spec = ScenarioSpec::from_toml(&text).map_err(|e| e.to_string())?;
    // The arrival process over the whole (validated, hence bounded) run, then a short run.
    let arrivals = weave_sim::demand::generate(&spec, 11).len();
    let mut short = spec.clone();
    short.warmup_s = short.warmup_s.min(5.0);
    short.duration_s = short.duration_s.min(5.0);
    let mut sim = Simulation::new(short, 11).map_err(|e| e.to_string())?;
    let mut hdm = weave_control::Hdm;
    sim.run(&mut hdm, |_| {});
    Ok(format!("{arrivals} arrivals, {} vehicles", sim.vehicles().len()))
}

/// Count one case's outcome into (ok, errors); an error must carry a message.
fn tally<T>(label: &str, r: Result<T, String>, counts: &mut (u32, u32)) {
    match r {
        Ok(_) => counts.0 += 1,
        Err(e) => {
            assert!(!e.trim().is_empty(), "{label}: an error without a message");
            counts.1 += 1;
        }
    }
}

#[test]
fn mutated_scenarios_end_in_ok_or_a_named_error() {
    let root = concat!(env!("CARGO_MANIFEST_DIR"), "/../../scenarios");
    let mut rng = ChaCha8Rng::seed_from_u64(2026);
    let mut counts = (0, 0);
    let start = Instant::now();
    for name in ["basel.toml", "basel_peak.toml", "platoon.toml"] {
        let text = std::fs::read_to_string(Path::new(root).join(name)).unwrap();
        for k in 0..80 {
            let mutated = mutate_text(&text, &mut rng);
            let label = format!("{name} mutation {k}");
            tally(&label, bounded(&label, move || scenario_case(mutated)), &mut counts);
        }
    }
    let (ok, err) = counts;
    eprintln!("scenarios: {} cases, {ok} ok, {err} errors, {:.1} s", ok + err, start.elapsed().as_secs_f64());
    assert!(ok > 20 && err > 20, "the mutations reach both outcomes: {ok} ok, {err} errors");
}

#[test]
fn mutated_qp_sets_end_in_ok_or_an_error_and_solve_without_panic() {
    let mut spec = ScenarioSpec::basel();
    spec.fleet.penetration = 0.5;
    spec.warmup_s = 10.0;
    spec.duration_s = 2.0;
    let mut sim = Simulation::new(spec, 4).unwrap();
    let mut mpc = weave_control::MpcController::new(Default::default(), Box::new(weave_control::ConstantVelocity));
    mpc.record_every(5);
    sim.run(&mut mpc, |_| {});
    let problems: Vec<_> = mpc.recorded().iter().take(6).cloned().collect();
    assert!(problems.len() >= 3, "recorded {} problems", problems.len());
    let mut bytes = Vec::new();
    weave_mpc::record::write_set(&mut bytes, "fuzz", &problems).unwrap();
    // Offsets of each record's horizon field: magic (8), header length (4) + "fuzz", then per
    // record its length (4), its stream (8) and 25 f64 before the horizon.
    let mut targets = Vec::new();
    let mut at = 8 + 4 + 4;
    for p in &problems {
        let len = u32::from_le_bytes(bytes[at..at + 4].try_into().unwrap()) as usize;
        targets.push(at + 4 + 8 + 25 * 8);
        targets.push(at + 4 + 8 + 25 * 8 + 4 + 8 * (8 + 4 * p.config.horizon));
        targets.push(at);
        at += 4 + len;
    }
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    let mut counts = (0, 0);
    let start = Instant::now();
    for k in 0..80 {
        let mutated = mutate_bytes(&bytes, &targets, &mut rng);
        let label = format!("QP set mutation {k}");
        let r = bounded(&label, move || -> Result<usize, String> {
            let (_, set) = weave_mpc::record::read_set(&mut mutated.as_slice()).map_err(|e| e.to_string())?;
            let mut solver = weave_mpc::SolverKind::Structured.make();
            for p in &set {
                let (qp, _) = weave_mpc::formulation::build(p);
                let _ = solver.solve(&qp);
            }
            Ok(set.len())
        });
        tally(&label, r, &mut counts);
    }
    // The horizon of 0 and of 2^32 - 1 from the issue, directly.
    for h in [0u32, u32::MAX] {
        let mut v = bytes.clone();
        v[targets[0]..targets[0] + 4].copy_from_slice(&h.to_le_bytes());
        let e = weave_mpc::record::read_set(&mut v.as_slice()).unwrap_err().to_string();
        assert!(e.contains("config.horizon") && e.contains("byte offset"), "{e}");
    }
    let (ok, err) = counts;
    eprintln!("QP sets: {} cases, {ok} ok, {err} errors, {:.1} s", ok + err, start.elapsed().as_secs_f64());
    assert!(ok > 5 && err > 20, "{ok} ok, {err} errors");
}

#[test]
fn mutated_datasets_and_model_cards_end_in_ok_or_an_error() {
    use weave_predict::dataset::{generate, Dataset, DatasetConfig};
    let dir = std::env::temp_dir().join(format!("weave-fuzz-{}", std::process::id()));
    let cfg = DatasetConfig { scenarios: 3, duration_s: 12.0, warmup_s: 30.0, ..DatasetConfig::quick() };
    generate(&cfg, "fuzz", &dir, || {}).unwrap();
    let path = dir.join("train.wpd");
    let bytes = std::fs::read(&path).unwrap();
    let header_end = 9 + bytes[9..].iter().position(|&b| b == b'\n').unwrap() + 1;
    let sample_bytes = weave_predict::features::SAMPLE_LEN * 4;
    let samples = (bytes.len() - header_end) / sample_bytes;
    assert!(samples >= 2, "{samples} samples");
    // Node counts of the first records, and values inside them.
    let targets: Vec<usize> = (0..samples.min(4))
        .flat_map(|i| [header_end + i * sample_bytes, header_end + i * sample_bytes + 100])
        .collect();
    let mut rng = ChaCha8Rng::seed_from_u64(8);
    let mut counts = (0, 0);
    let start = Instant::now();
    for k in 0..80 {
        let mutated = mutate_bytes(&bytes, &targets, &mut rng);
        let file = dir.join(format!("m{k}.wpd"));
        std::fs::write(&file, &mutated).unwrap();
        let label = format!("dataset mutation {k}");
        let r = bounded(&label, move || -> Result<usize, String> {
            let ds = Dataset::read(&file).map_err(|e| e.to_string())?;
            // A readable dataset must also run through the features and the model.
            let device = weave_predict::Device::flex();
            let m = weave_predict::model::TrajectoryModel::new(
                &weave_predict::model::ModelConfig::new(weave_predict::model::ModelKind::Evolve),
                &device,
            );
            let n = ds.len().min(4);
            let s: Vec<_> = (0..n).map(|i| ds.sample(i)).collect();
            if n > 0 {
                weave_predict::eval::predict_relative(&m, &s, &device);
            }
            Ok(ds.len())
        });
        tally(&label, r, &mut counts);
    }
    // A record with more than K nodes, named with its offset.
    let mut v = bytes.clone();
    v[header_end..header_end + 4].copy_from_slice(&((weave_predict::features::K + 1) as f32).to_le_bytes());
    std::fs::write(dir.join("k.wpd"), &v).unwrap();
    let e = Dataset::read(&dir.join("k.wpd")).unwrap_err().to_string();
    assert!(e.contains("record 0") && e.contains("byte offset") && e.contains("node count"), "{e}");
    let (ok, err) = counts;
    eprintln!("datasets: {} cases, {ok} ok, {err} errors, {:.1} s", ok + err, start.elapsed().as_secs_f64());
    assert!(ok > 5 && err > 20, "{ok} ok, {err} errors");

    // The shipped model card.
    let root = concat!(env!("CARGO_MANIFEST_DIR"), "/../../models/evolve");
    let card = std::fs::read_to_string(Path::new(root).join("card.json")).unwrap();
    let weights = std::fs::read(Path::new(root).join("model.bpk")).unwrap();
    let mut counts = (0, 0);
    let start = Instant::now();
    for k in 0..60 {
        let mutated = mutate_text(&card, &mut rng);
        let w = weights.clone();
        let label = format!("model card mutation {k}");
        let r = bounded(&label, move || -> Result<(), String> {
            weave_predict::store::model_from_card(
                mutated.as_bytes(),
                w,
                Path::new("card"),
                &weave_predict::Device::flex(),
            )
            .map(|_| ())
            .map_err(|e| e.to_string())
        });
        tally(&label, r, &mut counts);
    }
    let huge = card.replacen("\"hidden\": 16", "\"hidden\": 1000000000000", 1);
    assert_ne!(huge, card);
    let e = weave_predict::store::model_from_card(
        huge.as_bytes(),
        weights,
        Path::new("card"),
        &weave_predict::Device::flex(),
    )
    .err()
    .unwrap()
    .to_string();
    assert!(e.contains("config.hidden"), "{e}");
    let (ok, err) = counts;
    eprintln!("model cards: {} cases, {ok} ok, {err} errors, {:.1} s", ok + err, start.elapsed().as_secs_f64());
    assert!(err > 10, "{ok} ok, {err} errors");
    std::fs::remove_dir_all(&dir).ok();
}
