//! Local coordination: connected CAVs decide at the same instants, so two of them can pick
//! changes that only work alone. Of the candidates of one decision step, they are granted in order
//! of urgency (then incentive, then id); a candidate is deferred to the next decision when an
//! already granted one within the sensing range R
//!
//! - goes into the same gap (same target lane, same vehicles ahead of and behind it), or
//! - bounds its gap, or is bounded by it (one CAV is the other's new leader or follower: the two
//!   would swap lanes side by side, or one would fill the space the other counts on).

use std::cmp::Ordering;

use super::decision::Candidate;

/// Whether two candidates may not start together (module docs), with sensing range `range` [m].
pub fn conflict(a: &Candidate, b: &Candidate, range: f64) -> bool {
    if (a.x - b.x).abs() > range {
        return false;
    }
    let bounds = |c: &Candidate, id| c.gap.0 == Some(id) || c.gap.1 == Some(id);
    (a.target == b.target && a.gap == b.gap) || bounds(a, b.id) || bounds(b, a.id)
}

/// The candidates granted this step, in the order of `candidates` (the others wait); the number
/// deferred is `candidates.len()` minus the length of the result.
pub fn grant(candidates: &[Candidate], range: f64) -> Vec<Candidate> {
    let mut order: Vec<usize> = (0..candidates.len()).collect();
    order.sort_by(|&i, &j| {
        let (a, b) = (&candidates[i], &candidates[j]);
        b.urgency
            .partial_cmp(&a.urgency)
            .unwrap_or(Ordering::Equal)
            .then(b.incentive.total().partial_cmp(&a.incentive.total()).unwrap_or(Ordering::Equal))
            .then(a.id.cmp(&b.id))
    });
    let mut granted: Vec<usize> = Vec::new();
    for i in order {
        if granted.iter().all(|&g| !conflict(&candidates[g], &candidates[i], range)) {
            granted.push(i);
        }
    }
    granted.sort_unstable();
    granted.into_iter().map(|i| candidates[i]).collect()
}
