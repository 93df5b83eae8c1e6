//! Behaviour digests: what a build's simulator and controllers do, as the sha256 of a short
//! canonical run's trajectories, so that a run made by a build that behaves differently counts
//! as stale although every setting is the same ([`crate::runner::Runner::fingerprint`]).
//!
//! The canonical run is the built-in 10-minute peak cut to [`WARMUP_S`] + [`DURATION_S`] at
//! [`PENETRATION`] CAVs and seed [`SEED`] (a calibration seed: nothing is tuned on it through
//! this), long enough for vehicles to enter, weave and leave the zone. Its digest covers every
//! vehicle's id, kind, lane, position, heading, speed, acceleration and steering at every step,
//! bit for bit. Each run's fingerprint holds two digests: the simulator's (its human drivers
//! with the CAVs under HDM) and that of the run's own controller family with the run's settings,
//! predictor and policy. They cost one short run each per process and are cached by what they
//! depend on.

use std::collections::BTreeMap;
use std::path::PathBuf;
use std::sync::{Arc, Mutex};

use weave_control::{ControllerKind, ControllerSettings};
use weave_sim::{Simulation, VehicleKind};

use crate::error::Result;
use crate::setup;

/// Warm-up of the canonical run [s].
pub const WARMUP_S: f64 = 20.0;
/// Measured duration of the canonical run [s].
pub const DURATION_S: f64 = 20.0;
/// CAV share of the canonical run.
pub const PENETRATION: f64 = 0.5;
/// Seed of the canonical run.
pub const SEED: u64 = 120;

/// What a digest depends on besides the build.
#[derive(Clone, Debug, PartialEq)]
pub struct Subject {
    /// The controller.
    pub controller: ControllerKind,
    /// Its settings (for a bi-level controller the policy card's lower level runs instead).
    pub settings: ControllerSettings,
    /// HV predictor of an MPC lower level (`evolve` or `cv`).
    pub predictor: String,
    /// Policy folder of a bi-level controller (None: the shipped one).
    pub policy: Option<PathBuf>,
}

impl Subject {
    /// The cache key: everything the digest depends on, skipped serde fields included (Debug).
    fn key(&self) -> String {
        format!("{self:?}")
    }
}

/// Digests computed in this process, by [`Subject::key`]; shared by clones of a runner.
#[derive(Clone, Debug, Default)]
pub struct DigestCache(Arc<Mutex<BTreeMap<String, String>>>);

impl DigestCache {
    /// The digest of `s`, computed once per process.
    pub fn digest(&self, s: &Subject) -> Result<String> {
        let key = s.key();
        if let Some(d) = self.0.lock().unwrap_or_else(|p| p.into_inner()).get(&key) {
            return Ok(d.clone());
        }
        let d = digest(s)?;
        self.0.lock().unwrap_or_else(|p| p.into_inner()).insert(key, d.clone());
        Ok(d)
    }
}

/// The canonical run's trajectories of `s`, hashed (module docs).
pub fn digest(s: &Subject) -> Result<String> {
    let mut spec = setup::scenario("basel-peak")?;
    spec.warmup_s = WARMUP_S;
    spec.duration_s = DURATION_S;
    spec.fleet.penetration = PENETRATION;
    let source = setup::ControllerSource {
        settings: &s.settings,
        predictor: &s.predictor,
        predictor_model: None,
        policy: s.policy.as_deref(),
        solver: Some(s.settings.mpc.solver),
    };
    let (mut controller, spec) = setup::build_controller(s.controller, &source, spec)?;
    let mut sim = Simulation::new(spec, SEED)?;
    let mut bytes = Vec::new();
    sim.run(controller.as_mut(), |sim| {
        for v in sim.vehicles() {
            bytes.extend(v.id.to_le_bytes());
            bytes.push(match v.kind {
                VehicleKind::Hv => 0,
                VehicleKind::Cav => 1,
                VehicleKind::Scripted => 2,
            });
            bytes.push(v.lane);
            for x in [v.state.x, v.state.y, v.state.heading, v.state.speed, v.accel, v.steer] {
                bytes.extend(x.to_bits().to_le_bytes());
            }
        }
    });
    Ok(weave_predict::store::sha256_hex(&bytes))
}
