//! The harmonious lane-change decision of one CAV.
//!
//! For each admissible adjacent lane t (the simulator's rules: toward the destination when a
//! change is still needed, between lanes that both lead to it otherwise) the incentive is
//!
//! I = (a~_c - a_c) + p (1 - u_m) [(a~_n - a_n) + (a~_o - a_o)] + eta Delta v_bar / T_h + b
//!
//! with MOBIL's IDM accelerations before (a) and after (a~) the change of the CAV c, its new
//! follower n and its old follower o, the harmony term of `hlc::harmony`, and for a mandatory
//! change the bias b = b_0 + b_u u and u_m = u (urgency u = clamp(1 - d / (n D), 0, 1), d the
//! distance to the zone end, n the changes still needed); b = 0 and u_m = 0 for a discretionary
//! change. The change is a candidate when MOBIL's safety criterion holds, a~_n >= -b_safe and
//! a~_c >= -b_safe (b_safe growing with urgency to `safe_decel_urgent` for a mandatory change),
//! and I > Delta a_th; the larger incentive wins when both lanes qualify. With eta = 0 this is
//! MOBIL's rule with politeness p, bias b and threshold Delta a_th.
//!
//! | symbol | field | unit |
//! |---|---|---|
//! | eta | `params.harmony_weight` | - |
//! | Delta a_th | `params.threshold` | m/s^2 |
//! | D | `params.urgency_distance_m` | m |
//! | p | `politeness` | - |
//! | b_0, b_u | `bias`, `bias_urgent` | m/s^2 |
//! | b_safe | `safe_decel`, `safe_decel_urgent` | m/s^2 |
//! | T_h | `anticipation_s` | s |

use weave_sim::driver::{admissible_change, lane_change_accels};
use weave_sim::idm::IdmParams;
use weave_sim::mobil::{LaneChangeAccels, MobilParams};
use weave_sim::{VehicleId, WorldView};

use super::config::{HlcConfig, HlcParams};
use super::harmony::{mean_speed_change, HarmonyInputs};

/// The named terms of an incentive [m/s^2].
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Incentive {
    /// a~_c - a_c.
    pub own: f64,
    /// p (1 - u_m) [(a~_n - a_n) + (a~_o - a_o)].
    pub followers: f64,
    /// eta Delta v_bar / T_h.
    pub harmony: f64,
    /// b.
    pub bias: f64,
}

impl Incentive {
    /// I, summed in MOBIL's order so that eta = 0 gives MOBIL's incentive bit for bit.
    pub fn total(&self) -> f64 {
        self.own + self.followers + self.harmony + self.bias
    }
}

/// Incentive terms of a change with accelerations `a`, politeness `p`, harmony weight `eta`,
/// predicted mean-speed change `dv_mean` [m/s] over `horizon` [s] and bias `bias` [m/s^2].
pub fn incentive(a: &LaneChangeAccels, p: f64, eta: f64, dv_mean: f64, horizon: f64, bias: f64) -> Incentive {
    Incentive {
        own: a.own_after - a.own_before,
        followers: p
            * ((a.new_follower_after - a.new_follower_before) + (a.old_follower_after - a.old_follower_before)),
        harmony: if eta == 0.0 { 0.0 } else { eta * dv_mean / horizon },
        bias,
    }
}

/// A change a CAV wants to start, with the gap it goes into (for the coordination).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Candidate {
    /// Slot of the CAV in the world view.
    pub slot: usize,
    pub id: VehicleId,
    /// Longitudinal position [m].
    pub x: f64,
    pub target: u8,
    /// Urgency u of the CAV [-].
    pub urgency: f64,
    pub incentive: Incentive,
    /// Ids of the vehicles ahead of and behind the gap on the target lane.
    pub gap: (Option<VehicleId>, Option<VehicleId>),
}

/// The change (if any) CAV `slot` wants to start now, driving with IDM parameters `p`, urgency
/// `u`, decision parameters `params`; other CAVs are assumed to drive with `cav`.
pub fn choose(
    view: &WorldView<'_>,
    slot: usize,
    cfg: &HlcConfig,
    params: &HlcParams,
    p: &IdmParams,
    cav: &IdmParams,
    u: f64,
) -> Option<Candidate> {
    let me = &view.vehicles[slot];
    let mut best: Option<Candidate> = None;
    for target in [me.lane.wrapping_sub(1), me.lane + 1] {
        let Some(mandatory) = admissible_change(view, me, target) else { continue };
        let a = lane_change_accels(view, slot, p, target);
        let mut safe_decel = cfg.safe_decel;
        let (bias, polite) = if mandatory {
            safe_decel += u * (cfg.safe_decel_urgent - cfg.safe_decel);
            (cfg.bias + cfg.bias_urgent * u, cfg.politeness * (1.0 - u))
        } else {
            (0.0, cfg.politeness)
        };
        let mobil = MobilParams { politeness: polite, threshold: params.threshold, safe_decel };
        if !mobil.is_safe(&a) {
            continue;
        }
        let dv = if params.harmony_weight == 0.0 {
            0.0
        } else {
            let h = HarmonyInputs { subject: p, cav, range: cfg.sensing_range_m, horizon: cfg.anticipation_s };
            mean_speed_change(view, slot, target, &h)
        };
        let inc = incentive(&a, polite, params.harmony_weight, dv, cfg.anticipation_s, bias);
        if inc.total() > params.threshold && best.is_none_or(|b| inc.total() > b.incentive.total()) {
            let id_of = |s: Option<usize>| s.map(|s| view.vehicles[s].id);
            let gap = (id_of(view.leader(slot, target)), id_of(view.follower(slot, target)));
            best = Some(Candidate { slot, id: me.id, x: me.state.x, target, urgency: u, incentive: inc, gap });
        }
    }
    best
}
