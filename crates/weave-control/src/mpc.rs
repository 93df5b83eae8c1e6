//! The `mpc` controller: every CAV runs the lower-level MPC of `weave_mpc` at every step.
//!
//! Per CAV and step:
//!
//! 1. **Lane logic.** o = lane of the centre of gravity, e = destination lane. A change in
//!    progress (signalled target t != o) continues: only its QP is solved, until the centre of
//!    gravity is in t (a change across the ramp border that has not crossed by the end of the
//!    weaving zone is abandoned, as for HVs). Otherwise one QP (keep) on the destination lane, and
//!    two (keep, change to the adjacent lane toward e where a change is allowed) elsewhere.
//! 2. **Neighbours.** Leader and follower on lane o and on the adjacent lane toward e, within
//!    `sensing_range_m`, plus the nearest leader whose centre of gravity is on each of these
//!    lanes when the nearest occupant ahead is another vehicle (one that overlaps the lane from
//!    the next one, or signals a change into it, would otherwise hide the lane's real leader);
//!    always six slots (absent ones are placed far behind and never bind),
//!    so that every QP has the same sparsity and the solver updates its data in place. Leaders
//!    carry the time gap (the CAV never tailgates), and so does the target-lane follower of a
//!    change (no cutting in); the own follower and the target-lane pair of a keep QP only need
//!    the circle distance.
//! 3. **Trajectories.** HVs from the [`TrajectoryPredictor`] (one batch per step); CAVs from
//!    their plan of the previous step (V2V), shifted by one step; a CAV without a plan yet is
//!    predicted like an HV. The ego's linearisation reference is its own shifted plan, or a
//!    constant-speed one.
//! 4. **Costs and decision.** The impact term alpha_acc max(0, B) with
//!    B = (a_c - a~_c) + p [(a_n - a~_n) + (a_o - a~_o)] from the IDM accelerations of ego, new
//!    and old follower (before and after the change, each clamped to the fleet's acceleration
//!    limits), only for the change; the cheaper candidate wins.
//! 5. **Fallback.** When no QP is solved, the CAV follows by IDM the leaders of every lane it
//!    occupies and steers to the centre of its lane (or of the lane it is already moving to);
//!    no new change starts; the fallback is counted.
//!
//! The CAVs of a step are solved in parallel (rayon); each CAV owns its solver objects, so the
//! result does not depend on the thread count. The QP backend is `MpcSettings::solver`
//! (structured by default, Clarabel as the reference).

use std::collections::BTreeMap;
use std::time::Instant;

use rayon::prelude::*;
use weave_mpc::decision::{decide, LaneOption, Plan};
use weave_mpc::formulation::{constant_speed_reference, LaneProblem, MpcConfig, MpcWeights, Neighbour, Role};
use weave_mpc::{QpSolver, SolverKind};
use weave_sim::driver::{follow_accel, lane_change_accels};
use weave_sim::{Command, Controller, Vehicle, VehicleKind, WorldView};

use crate::predictor::{scenes, ConstantVelocity, Trajectory, TrajectoryPredictor};

/// Neighbour slots of every QP: leader and follower on the own and the target lane, and the
/// in-lane leader of each where the nearest occupant is another vehicle. Always this many, so
/// that all QPs share one sparsity pattern.
pub const NEIGHBOUR_SLOTS: usize = 6;

/// Settings of the MPC controller with their defaults.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MpcSettings {
    pub config: MpcConfig,
    /// Weights used by every CAV (the upper level replaces them per cell).
    pub weights: MpcWeights,
    /// Neighbours farther than this (longitudinally) are ignored [m] (100).
    pub sensing_range_m: f64,
    /// Politeness p of the impact term [-] (0.2).
    pub politeness: f64,
    /// QP solver backend (structured).
    pub solver: SolverKind,
}

impl Default for MpcSettings {
    fn default() -> Self {
        Self {
            config: MpcConfig::default(),
            weights: MpcWeights::CONVENTIONAL,
            sensing_range_m: 100.0,
            politeness: 0.2,
            solver: SolverKind::Structured,
        }
    }
}

/// Per-CAV memory: its two solvers (keep, change) and its last plan.
struct CavMemory {
    solvers: [Box<dyn QpSolver>; 2],
    plan: Option<Vec<[f64; 4]>>,
}

impl CavMemory {
    fn new(kind: SolverKind) -> Self {
        Self { solvers: [kind.make(), kind.make()], plan: None }
    }
}

/// One CAV's work for a step.
struct Job {
    slot: usize,
    id: u32,
    options: Vec<LaneOption>,
    fallback: Command,
}

/// The MPC controller of all CAVs.
pub struct MpcController {
    settings: MpcSettings,
    predictor: Box<dyn TrajectoryPredictor>,
    memory: BTreeMap<u32, CavMemory>,
    solves: u64,
    failures: u64,
    fallbacks: u64,
    solve_us: Vec<f64>,
    decision_us: Vec<f64>,
    /// Wall time of the batched prediction per step [us].
    predict_us: Vec<f64>,
    max_violation: f64,
    /// Failed solves by status.
    failed_by_status: BTreeMap<String, u64>,
    record_stride: Option<u64>,
    recorded: Vec<LaneProblem>,
}

impl Default for MpcController {
    fn default() -> Self {
        Self::new(MpcSettings::default(), Box::new(ConstantVelocity))
    }
}

fn quantile(v: &[f64], q: f64) -> f64 {
    if v.is_empty() {
        return 0.0;
    }
    let mut s = v.to_vec();
    s.sort_by(f64::total_cmp);
    s[((s.len() - 1) as f64 * q).round() as usize]
}

impl MpcController {
    pub fn new(settings: MpcSettings, predictor: Box<dyn TrajectoryPredictor>) -> Self {
        Self {
            settings,
            predictor,
            memory: BTreeMap::new(),
            solves: 0,
            failures: 0,
            fallbacks: 0,
            solve_us: Vec::new(),
            decision_us: Vec::new(),
            predict_us: Vec::new(),
            max_violation: 0.0,
            failed_by_status: BTreeMap::new(),
            record_stride: None,
            recorded: Vec::new(),
        }
    }

    /// Record the lane problems of every `stride`-th step (for `weave bench mpc`).
    pub fn record_every(&mut self, stride: u64) {
        self.record_stride = Some(stride.max(1));
    }

    /// The recorded lane problems.
    pub fn recorded(&self) -> &[LaneProblem] {
        &self.recorded
    }

    /// QP solves, failed solves and fallbacks so far.
    pub fn counts(&self) -> (u64, u64, u64) {
        (self.solves, self.failures, self.fallbacks)
    }

    /// Wall times of the solves and of the decisions [us].
    pub fn timings(&self) -> (&[f64], &[f64]) {
        (&self.solve_us, &self.decision_us)
    }

    /// Largest constraint violation of any returned QP solution.
    pub fn max_violation(&self) -> f64 {
        self.max_violation
    }

    /// Neighbour slots (vehicle, is leader, is on the target lane): leader and follower on each
    /// lane of `lanes` (own lane first), plus, where it is not the same vehicle, the nearest
    /// leader whose centre of gravity is on that lane: the nearest occupant ahead may be a
    /// vehicle of the next lane that merely overlaps or signals, which would hide the real
    /// leader of the lane.
    fn neighbour_slots(&self, view: &WorldView<'_>, slot: usize, lanes: &[u8]) -> Vec<(Option<usize>, bool, bool)> {
        let me = &view.vehicles[slot];
        let near = |s: Option<usize>| {
            s.filter(|&s| (view.vehicles[s].state.x - me.state.x).abs() <= self.settings.sensing_range_m)
        };
        let mut out = Vec::with_capacity(NEIGHBOUR_SLOTS);
        let mut extra = Vec::new();
        for (i, &l) in lanes.iter().enumerate() {
            let on_target = i > 0;
            let leader = near(view.leader(slot, l));
            out.push((leader, true, on_target));
            out.push((near(view.follower(slot, l)), false, on_target));
            let in_lane = view
                .index
                .lane(l)
                .iter()
                .map(|&s| s as usize)
                .filter(|&s| {
                    let v = &view.vehicles[s];
                    v.id != me.id && (v.state.x, v.id) > (me.state.x, me.id) && v.lane == l
                })
                .min_by(|&a, &b| view.vehicles[a].state.x.total_cmp(&view.vehicles[b].state.x));
            let in_lane = near(in_lane);
            if in_lane.is_some() && in_lane != leader {
                extra.push((in_lane, true, on_target));
            }
        }
        out.extend(extra);
        out
    }

    fn trajectory(&self, view: &WorldView<'_>, s: usize, hv: &BTreeMap<usize, Trajectory>) -> Trajectory {
        let v = &view.vehicles[s];
        if v.kind == VehicleKind::Cav {
            if let Some(plan) = self.memory.get(&v.id).and_then(|m| m.plan.as_ref()) {
                return shifted(plan, view.dt).iter().map(|x| [x[0], x[1], x[2]]).collect();
            }
        }
        hv.get(&s)
            .cloned()
            .unwrap_or_else(|| ConstantVelocity::trajectory(view, s, self.settings.config.horizon, view.dt))
    }

    fn job(&self, view: &WorldView<'_>, slot: usize, hv: &BTreeMap<usize, Trajectory>) -> Job {
        let me = &view.vehicles[slot];
        let road = view.road;
        let cfg = self.settings.config;
        let o = me.lane;
        let e = road.destination_lane(o, me.destination);
        let toward = |l: u8| {
            if e > l {
                Some(l + 1)
            } else if e < l {
                Some(l - 1)
            } else {
                None
            }
        };
        let continuing = me.target_lane.filter(|&t| t != o && t.abs_diff(o) == 1);
        let ramp_closed = |t: u8| road.auxiliary && o.min(t) == 0 && !road.in_weaving_zone(me.state.x);
        let (keep, change) = match continuing {
            Some(t) if ramp_closed(t) => (true, None),
            Some(t) => (false, Some(t)),
            None => (true, toward(o).filter(|&t| road.may_change(me.state.x, o, t))),
        };
        let side = change.or(toward(o)).filter(|&t| t < road.lanes);
        let lanes: Vec<u8> = std::iter::once(o).chain(side).collect();
        let slots = self.neighbour_slots(view, slot, &lanes);
        let reference = self
            .memory
            .get(&me.id)
            .and_then(|m| m.plan.as_ref())
            .map(|p| shifted(p, view.dt))
            .unwrap_or_else(|| constant_speed_reference(me.state_vec(), cfg.horizon, cfg.dt));
        let neighbours = |changing: bool| -> Vec<Neighbour> {
            let mut out: Vec<Neighbour> = slots
                .iter()
                .map(|&(s, is_leader, on_target)| match s {
                    Some(s) => {
                        let nv = &view.vehicles[s];
                        // Time gaps toward leaders, and toward the target-lane follower of a
                        // change (no cutting in); the own follower keeps its own distance.
                        let role = match (on_target, changing, is_leader) {
                            (true, false, _) => Role::Side,
                            (_, _, true) => Role::Leader,
                            (true, true, false) => Role::Follower,
                            (false, _, false) => Role::Side,
                        };
                        Neighbour {
                            traj: self.trajectory(view, s, hv),
                            speed: nv.state.speed,
                            role,
                            lf: nv.dims.bicycle.lf,
                            lr: nv.dims.bicycle.lr,
                        }
                    }
                    None => absent(me, cfg.horizon),
                })
                .collect();
            out.resize_with(NEIGHBOUR_SLOTS, || absent(me, cfg.horizon));
            out
        };
        let w = self.settings.weights;
        let half = 0.5 * me.dims.width;
        let y0 = me.state.y;
        let problem = |target: u8, changing: bool| {
            let (lo, hi) = (o.min(target), o.max(target));
            let (y_lo, _) = road.lane_borders(lo);
            let (_, y_hi) = road.lane_borders(hi);
            LaneProblem {
                x0: me.state_vec(),
                lf: me.dims.bicycle.lf,
                lr: me.dims.bicycle.lr,
                y_terminal: road.lane_centre(target),
                // The body stays within the lane borders; a vehicle already beyond them may not
                // move farther out (widening by a margin would let it ratchet out step by step).
                y_min: (y_lo + half).min(y0),
                y_max: (y_hi - half).max(y0),
                v_max: road.speed_limit.max(me.state.speed),
                u_min: [-view.fleet.max_brake, -view.fleet.max_steer_rad],
                u_max: [view.fleet.max_accel, view.fleet.max_steer_rad],
                px_hat: me.state.x + road.speed_limit * cfg.dt * cfg.horizon as f64,
                y_dest: road.lane_centre(e),
                v_free: road.speed_limit,
                reference: reference.clone(),
                neighbours: neighbours(changing),
                weights: w,
                config: cfg,
            }
        };
        let mut options = Vec::new();
        if keep {
            options.push(LaneOption { problem: problem(o, false), target_lane: None, impact_cost: 0.0 });
        }
        if let Some(t) = change {
            let a = lane_change_accels(view, slot, &me.driver.idm, t);
            let p = self.settings.politeness;
            // IDM asks for unbounded braking behind an overlapping vehicle; the impact term
            // counts physically possible accelerations only.
            let f = view.fleet;
            let c = |x: f64| x.clamp(-f.max_brake, f.max_accel);
            let b = (c(a.own_before) - c(a.own_after))
                + p * ((c(a.new_follower_before) - c(a.new_follower_after))
                    + (c(a.old_follower_before) - c(a.old_follower_after)));
            options.push(LaneOption {
                problem: problem(t, true),
                target_lane: Some(t),
                impact_cost: w.acc * b.max(0.0),
            });
        }
        Job { slot, id: me.id, options, fallback: fallback(view, slot) }
    }
}

/// A plan shifted by one step, its last state extended at constant speed.
fn shifted(plan: &[[f64; 4]], dt: f64) -> Vec<[f64; 4]> {
    let mut s: Vec<[f64; 4]> = plan[1..].to_vec();
    let l = *plan.last().expect("plans are not empty");
    s.push([l[0] + l[3] * dt, l[1], l[2], l[3]]);
    s
}

/// A neighbour slot that never binds: far behind on the ego's lane.
fn absent(me: &Vehicle, horizon: usize) -> Neighbour {
    Neighbour {
        traj: vec![[me.state.x - 1000.0, me.state.y, 0.0]; horizon],
        speed: 0.0,
        role: Role::Side,
        lf: 1.4,
        lr: 1.4,
    }
}

/// Safe control when no QP is solved: follow by IDM the nearest leader on every lane the CAV
/// occupies (both lanes in the middle of a change), and steer to the centre of the lane it is
/// moving to (the signalled lane, else its own): no new lane change starts.
fn fallback(view: &WorldView<'_>, slot: usize) -> Command {
    let me = &view.vehicles[slot];
    let (lo, hi) = weave_sim::index::LaneIndex::occupied_lanes(view.road, me);
    let accel = (lo..=hi)
        .map(|l| follow_accel(&me.driver.idm, me.state.speed, view.leader(slot, l).map(|s| view.gap(slot, s))))
        .fold(f64::INFINITY, f64::min);
    let target = me.target_lane.filter(|&t| t != me.lane);
    let steer = view.steer_to_lane(slot, target.unwrap_or(me.lane));
    Command { accel, steer, target_lane: target, request_lane: None }
}

trait StateVec {
    fn state_vec(&self) -> [f64; 4];
}
impl StateVec for Vehicle {
    fn state_vec(&self) -> [f64; 4] {
        [self.state.x, self.state.y, self.state.heading, self.state.speed]
    }
}

impl Controller for MpcController {
    fn name(&self) -> &str {
        "mpc"
    }

    fn control(&mut self, view: &WorldView<'_>, cavs: &[usize], out: &mut [Command]) {
        let horizon = self.settings.config.horizon;
        // One batched prediction for the scenes of all CAVs; each CAV uses the predictions made
        // for its own scene (an HV it needs outside its scene is predicted at constant velocity).
        let scenes = scenes(view, cavs);
        let t = Instant::now();
        let preds = self.predictor.predict(view, &scenes, horizon, view.dt);
        self.predict_us.push(t.elapsed().as_secs_f64() * 1e6);
        let hv: Vec<BTreeMap<usize, Trajectory>> =
            scenes.into_iter().zip(preds).map(|(sc, p)| sc.hvs.into_iter().zip(p).collect()).collect();

        let jobs: Vec<Job> = cavs.iter().zip(&hv).map(|(&s, hv)| self.job(view, s, hv)).collect();
        if let Some(stride) = self.record_stride {
            if view.step.is_multiple_of(stride) {
                self.recorded.extend(jobs.iter().flat_map(|j| j.options.iter().map(|o| o.problem.clone())));
            }
        }
        let kind = self.settings.solver;
        let mut mems: Vec<CavMemory> =
            jobs.iter().map(|j| self.memory.remove(&j.id).unwrap_or_else(|| CavMemory::new(kind))).collect();
        let results: Vec<(weave_mpc::decision::Decision, f64)> = jobs
            .par_iter()
            .zip(mems.par_iter_mut())
            .map(|(job, mem)| {
                let t = Instant::now();
                let [s0, s1] = &mut mem.solvers;
                let mut solvers: [&mut dyn QpSolver; 2] = [s0.as_mut(), s1.as_mut()];
                let d = decide(&job.options, &mut solvers, |_| {});
                (d, t.elapsed().as_secs_f64() * 1e6)
            })
            .collect();
        for (k, ((job, mut mem), (d, us))) in jobs.into_iter().zip(mems).zip(results).enumerate() {
            self.solves += u64::from(d.solves);
            self.failures += u64::from(d.failures);
            for st in &d.failed_statuses {
                *self.failed_by_status.entry(format!("{st:?}")).or_default() += 1;
            }
            self.solve_us.extend(&d.solve_us);
            self.decision_us.push(us);
            debug_assert_eq!(cavs[k], job.slot);
            out[k] = match d.plan {
                Some(Plan { states, inputs, target_lane, violation, .. }) => {
                    self.max_violation = self.max_violation.max(violation);
                    mem.plan = Some(states);
                    Command { accel: inputs[0][0], steer: inputs[0][1], target_lane, request_lane: None }
                }
                None => {
                    self.fallbacks += 1;
                    mem.plan = None;
                    job.fallback
                }
            };
            self.memory.insert(job.id, mem);
        }
        // Forget CAVs that left the road.
        let present: std::collections::BTreeSet<u32> = cavs.iter().map(|&s| view.vehicles[s].id).collect();
        self.memory.retain(|id, _| present.contains(id));
    }

    fn stats(&self) -> Vec<(String, f64)> {
        [
            ("mpc_solves".to_string(), self.solves as f64),
            ("mpc_failed_solves".into(), self.failures as f64),
            ("mpc_fallbacks".into(), self.fallbacks as f64),
            ("mpc_solve_us_median".into(), quantile(&self.solve_us, 0.5)),
            ("mpc_solve_us_p99".into(), quantile(&self.solve_us, 0.99)),
            ("mpc_decision_us_median".into(), quantile(&self.decision_us, 0.5)),
            ("mpc_decision_us_p99".into(), quantile(&self.decision_us, 0.99)),
            ("mpc_max_violation".into(), self.max_violation),
            ("predictor_us_per_step_median".into(), quantile(&self.predict_us, 0.5)),
            ("predictor_us_per_step_p99".into(), quantile(&self.predict_us, 0.99)),
        ]
        .into_iter()
        .chain(self.failed_by_status.iter().map(|(k, v)| (format!("mpc_failed_{k}"), *v as f64)))
        .collect()
    }
}
