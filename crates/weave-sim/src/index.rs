//! Per-lane sorted neighbour index.
//!
//! Every lane keeps the vehicles that occupy it, sorted by (x, id). A vehicle occupies every lane
//! its rotated rectangle overlaps laterally and, while it signals a lane change, the target lane
//! too; so a vehicle in the middle of a change is seen in both lanes. Leaders and followers are
//! found by binary search, O(log n) per query, and the index is rebuilt each step in O(n log n)
//! on nearly sorted data (cheap in practice: the order barely changes between steps).

use crate::road::Road;
use crate::vehicle::Vehicle;

/// Sorted vehicle slots per lane.
#[derive(Clone, Debug, Default)]
pub struct LaneIndex {
    lanes: Vec<Vec<u32>>,
}

impl LaneIndex {
    /// Lanes (at most three) occupied by vehicle `v`, as an inclusive range.
    pub fn occupied_lanes(road: &Road, v: &Vehicle) -> (u8, u8) {
        let h = v.half_lateral_extent();
        let (mut lo, mut hi) = road.lanes_overlapped(v.state.y - h, v.state.y + h);
        if let Some(t) = v.target_lane {
            lo = lo.min(t);
            hi = hi.max(t);
        }
        (lo, hi)
    }

    /// Rebuild from the current vehicle positions.
    pub fn rebuild(&mut self, road: &Road, vehicles: &[Vehicle]) {
        self.lanes.resize(road.lanes as usize, Vec::new());
        for l in &mut self.lanes {
            l.clear();
        }
        for (slot, v) in vehicles.iter().enumerate() {
            let (lo, hi) = Self::occupied_lanes(road, v);
            for lane in lo..=hi {
                self.lanes[lane as usize].push(slot as u32);
            }
        }
        for l in &mut self.lanes {
            l.sort_by(|&a, &b| key(&vehicles[a as usize]).partial_cmp(&key(&vehicles[b as usize])).unwrap());
        }
    }

    /// Vehicle slots on `lane`, rear to front.
    pub fn lane(&self, lane: u8) -> &[u32] {
        &self.lanes[lane as usize]
    }

    /// First position in `lane` strictly ahead of (x, id) in the index order.
    fn split(&self, vehicles: &[Vehicle], lane: u8, x: f64, id: u32) -> usize {
        self.lanes[lane as usize].partition_point(|&s| key(&vehicles[s as usize]) <= (x, id))
    }

    /// Nearest vehicle ahead of position (x, id) on `lane`.
    pub fn leader(&self, vehicles: &[Vehicle], lane: u8, x: f64, id: u32) -> Option<usize> {
        let l = &self.lanes[lane as usize];
        l.get(self.split(vehicles, lane, x, id)).map(|&s| s as usize)
    }

    /// Nearest vehicle behind position (x, id) on `lane` (the vehicle `id` itself excluded).
    pub fn follower(&self, vehicles: &[Vehicle], lane: u8, x: f64, id: u32) -> Option<usize> {
        let l = &self.lanes[lane as usize];
        let mut p = self.split(vehicles, lane, x, id);
        while p > 0 {
            p -= 1;
            let s = l[p] as usize;
            if vehicles[s].id != id {
                return Some(s);
            }
        }
        None
    }

    /// Rearmost vehicle of `lane`.
    pub fn rearmost(&self, lane: u8) -> Option<usize> {
        self.lanes[lane as usize].first().map(|&s| s as usize)
    }

    /// Register a vehicle just inserted at the rear of the road (it is the rearmost of `lane`).
    pub fn push_rear(&mut self, lane: u8, slot: usize) {
        self.lanes[lane as usize].insert(0, slot as u32);
    }
}

fn key(v: &Vehicle) -> (f64, u32) {
    (v.state.x, v.id)
}
