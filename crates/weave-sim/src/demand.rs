//! Demand: piecewise-constant flows in bins, Poisson arrivals per origin, OD split, fleet mix.
//!
//! The total demand q(t) [veh/h] of the current bin is split over the origins by the OD shares:
//! the mainline origin receives (ff + fr) q, the on-ramp (rf + rr) q. Arrivals at each origin form
//! a Poisson process whose rate is constant within a bin; because exponential gaps are memoryless,
//! a gap that crosses a bin border is redrawn from the border with the new rate, which samples the
//! piecewise-constant process exactly. Each arrival draws its destination from the conditional OD
//! shares of its origin. The whole arrival list is generated before the run from the demand and
//! driver streams, so the arrival process cannot depend on the controller or the penetration
//! rate; the fleet stream draws one uniform number per arrival and the penetration only decides
//! how that number is read.

use rand::Rng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Exp, Normal};

use crate::bicycle::BicycleParams;
use crate::idm::IdmParams;
use crate::mobil::MobilParams;
use crate::rng::{stream, Stream};
use crate::road::{Destination, Origin};
use crate::spec::{DemandSpec, Dist, DriverSpec, FleetSpec, ScenarioSpec};
use crate::vehicle::{Dimensions, DriverParams};

/// One vehicle arriving at its origin.
#[derive(Clone, Debug, PartialEq)]
pub struct Arrival {
    /// Arrival time [s] (negative during the warm-up).
    pub time: f64,
    pub origin: Origin,
    pub destination: Destination,
    pub driver: DriverParams,
    /// Uniform draw in [0, 1); the vehicle is a CAV when it is below the penetration rate.
    pub fleet_draw: f64,
}

/// Draw one value of `d`.
pub fn sample(d: &Dist, rng: &mut ChaCha8Rng) -> f64 {
    match *d {
        Dist::Fixed { value } => value,
        Dist::Uniform { min, max } => {
            if max > min {
                rng.random_range(min..=max)
            } else {
                min
            }
        }
        Dist::Normal { mean, sd, min, max } => {
            if sd <= 0.0 {
                return mean;
            }
            let n = Normal::new(mean, sd).expect("validated sd");
            for _ in 0..64 {
                let x = n.sample(rng);
                if (min..=max).contains(&x) {
                    return x;
                }
            }
            mean
        }
    }
}

/// Draw one driver's parameters.
pub fn sample_driver(d: &DriverSpec, rng: &mut ChaCha8Rng) -> DriverParams {
    DriverParams {
        idm: IdmParams {
            desired_speed: sample(&d.desired_speed_kmh, rng) / 3.6,
            time_gap: sample(&d.time_gap_s, rng),
            min_gap: sample(&d.min_gap_m, rng),
            max_accel: sample(&d.max_accel, rng),
            comfort_decel: sample(&d.comfort_decel, rng),
            delta: d.delta,
        },
        mobil: MobilParams {
            politeness: sample(&d.politeness, rng),
            threshold: sample(&d.threshold, rng),
            safe_decel: d.safe_decel,
        },
        // Drawn only when the share is strictly between 0 and 1, so that scenarios without
        // yielding keep their random sequences.
        yields: match d.weaving.yield_share {
            s if s <= 0.0 => false,
            s if s >= 1.0 => true,
            s => rng.random::<f64>() < s,
        },
    }
}

/// Vehicle dimensions of the fleet.
pub fn dimensions(f: &FleetSpec) -> Dimensions {
    Dimensions { length: f.length_m, width: f.width_m, bicycle: BicycleParams { lf: f.lf_m, lr: f.lr_m } }
}

/// The piecewise-constant intervals of the demand clipped to [t0, t1): (start, end, rate
/// [veh/h]). Borders come from the bin index (k * bin_s), never from a time recomputed by
/// division, so that rounding cannot stall the arrival loop at a border.
fn intervals(d: &DemandSpec, t0: f64, t1: f64) -> Vec<(f64, f64, f64)> {
    let mut out = Vec::new();
    if t0 < 0.0 {
        out.push((t0, t1.min(0.0), d.warmup_veh_h.unwrap_or(d.total_veh_h[0])));
    }
    let n = d.total_veh_h.len();
    for (k, &q) in d.total_veh_h.iter().enumerate() {
        let start = k as f64 * d.bin_s;
        if start >= t1 {
            break;
        }
        let end = if k + 1 == n { f64::INFINITY } else { (k + 1) as f64 * d.bin_s };
        let (a, b) = (start.max(t0), end.min(t1));
        if a < b {
            out.push((a, b, q));
        }
    }
    out
}

/// Arrivals (time, bound for the off-ramp) of one origin over [t0, t1) with share `share` of the
/// total demand, of which `p_off` goes to the off-ramp. The destination is drawn right after each
/// time, so the first arrivals do not depend on t1.
fn poisson_arrivals(
    d: &DemandSpec,
    share: f64,
    p_off: f64,
    t0: f64,
    t1: f64,
    rng: &mut ChaCha8Rng,
) -> Vec<(f64, bool)> {
    let mut out = Vec::new();
    for (start, end, q) in intervals(d, t0, t1) {
        let rate = q * share / 3600.0;
        if rate <= 0.0 {
            continue;
        }
        let exp = Exp::new(rate).expect("positive rate");
        let mut t = start;
        loop {
            let gap = exp.sample(rng);
            if t + gap >= end {
                break;
            }
            t += gap;
            out.push((t, rng.random::<f64>() < p_off));
        }
    }
    out
}

/// All arrivals of the run, sorted by time (mainline first on ties).
pub fn generate(spec: &ScenarioSpec, seed: u64) -> Vec<Arrival> {
    let Some(d) = &spec.demand else { return Vec::new() };
    let od = d.od;
    let (t0, t1) = (-spec.warmup_s, spec.duration_s);
    let mut drivers = stream(seed, Stream::Drivers);
    let mut fleet = stream(seed, Stream::Fleet);
    let mut all = Vec::new();
    for (origin, st, share, p_off) in [
        (Origin::Mainline, Stream::DemandMainline, od.ff + od.fr, od.fr),
        (Origin::OnRamp, Stream::DemandRamp, od.rf + od.rr, od.rr),
    ] {
        if share <= 0.0 {
            continue;
        }
        let mut rng = stream(seed, st);
        for (t, off) in poisson_arrivals(d, share, p_off / share, t0, t1, &mut rng) {
            all.push((t, origin, if off { Destination::OffRamp } else { Destination::Mainline }));
        }
    }
    all.sort_by(|a, b| a.0.partial_cmp(&b.0).unwrap().then(a.1.cmp(&b.1)));
    all.into_iter()
        .map(|(time, origin, destination)| Arrival {
            time,
            origin,
            destination,
            driver: sample_driver(&spec.drivers, &mut drivers),
            fleet_draw: fleet.random::<f64>(),
        })
        .collect()
}
