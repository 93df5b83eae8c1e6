//! A training folder's files: the checkpoint a run resumes from (`checkpoint/`), and the
//! policy it ships with its card and `train_log.csv` (crate::train).

use std::path::Path;

use crate::agent::Agent;
use crate::config::TrainConfig;
use crate::error::RlError;
use crate::nets::Actor;
use crate::run_state::{RunInfo, TrainState};
use crate::store::{actor_bytes, module_bytes, read, sha256_hex, write_atomic, PolicyCard, CARD, POLICY};
use crate::validation::ValidationRow;

/// The best validated actor in `checkpoint/` (what `policy.bpk` ships once a validation ran).
pub const BEST: &str = "best_actor.bpk";

/// The index of the validation with the highest mean paired gain (the first of equals; a gain
/// that is not a number, as with one case, counts as the lowest).
pub fn best_index(rows: &[ValidationRow]) -> Option<usize> {
    let key = |r: &ValidationRow| if r.gain.is_nan() { f64::NEG_INFINITY } else { r.gain };
    (0..rows.len()).reduce(|b, i| if key(&rows[i]) > key(&rows[b]) { i } else { b })
}

/// The validation with the highest mean paired gain ([`best_index`]).
pub fn best_validation(rows: &[ValidationRow]) -> Option<&ValidationRow> {
    best_index(rows).map(|i| &rows[i])
}

type Optim = burn::optim::ModuleOptimizer;

pub(crate) fn checkpoint(
    ck: &Path,
    agent: &Agent,
    (opt_a, opt_c): (&Optim, &Optim),
    baseline: Option<&(Actor, Optim)>,
    st: &TrainState,
) -> Result<(), RlError> {
    let p = ck.join("actor.bpk");
    write_atomic(&p, &module_bytes(&agent.actor, &p)?)?;
    let p = ck.join("critic.bpk");
    write_atomic(&p, &module_bytes(&agent.critic, &p)?)?;
    let mut optims = vec![(opt_a, "actor_optim.bpk"), (opt_c, "critic_optim.bpk")];
    if let Some((net, opt_b)) = baseline {
        let p = ck.join("baseline.bpk");
        write_atomic(&p, &module_bytes(net, &p)?)?;
        optims.push((opt_b, "baseline_optim.bpk"));
    }
    for (opt, name) in optims {
        let p = ck.join(name);
        let bytes = opt.into_bytes().map_err(|e| RlError::Format { path: p.clone(), why: format!("{e:?}") })?;
        write_atomic(&p, &bytes)?;
    }
    // state.json last: a run interrupted before it resumes from the previous episode.
    write_atomic(&ck.join("state.json"), &serde_json::to_vec_pretty(st).expect("state serialises"))
}

pub(crate) fn write_policy(
    out: &Path,
    cfg: &TrainConfig,
    st: &TrainState,
    agent: &Agent,
    info: &RunInfo,
) -> Result<PolicyCard, RlError> {
    let wp = out.join(POLICY);
    // Once a validation ran, the folder ships the best validated actor, not the last.
    let best = best_validation(&st.validation);
    let bytes = match best {
        Some(_) => read(&out.join("checkpoint").join(BEST))?,
        None => actor_bytes(&agent.actor, &wp)?,
    };
    write_atomic(&wp, &bytes)?;
    let returns: Vec<f64> = st.log.iter().map(|l| l.episode_return).collect();
    let last5 = &returns[returns.len().saturating_sub(5)..];
    let card = PolicyCard {
        version: crate::store::CARD_VERSION,
        controller: if info.controller.is_empty() { cfg.scope.controller().into() } else { info.controller.clone() },
        scope: cfg.scope,
        layout: st.layout,
        nets: cfg.nets.clone(),
        training: cfg.clone(),
        env: info.env.clone(),
        scenario: info.scenario.clone(),
        predictor: info.predictor.clone(),
        command: info.command.clone(),
        episodes: st.episodes_done,
        final_return: returns.last().copied().unwrap_or(f64::NAN),
        mean_return_last5: if last5.is_empty() { f64::NAN } else { last5.iter().sum::<f64>() / last5.len() as f64 },
        wall_s: st.log.iter().map(|l| l.wall_s).sum(),
        sha256: sha256_hex(&bytes),
        validation: best.cloned(),
    };
    write_atomic(&out.join(CARD), &serde_json::to_vec_pretty(&card).expect("card serialises"))?;
    let mut w = csv::Writer::from_writer(Vec::new());
    for row in &st.log {
        w.serialize(row).map_err(|e| RlError::Format { path: out.join("train_log.csv"), why: e.to_string() })?;
    }
    let csv_bytes =
        w.into_inner().map_err(|e| RlError::Format { path: out.join("train_log.csv"), why: e.to_string() })?;
    write_atomic(&out.join("train_log.csv"), &csv_bytes)?;
    Ok(card)
}
