//! Per-lane sorted neighbour index.
//!
//! Every lane keeps the vehicles that occupy it, sorted by (x, id). A vehicle occupies every lane
//! its rotated rectangle overlaps laterally and, while it signals a lane change, the target lane
//! too; so a vehicle in the middle of a change is seen in both lanes. Leaders and followers are
//! found by binary search, O(log n) per query, and the index is rebuilt each step by an insertion
//! sort that is about linear, because the order barely changes between steps.

use crate::road::Road;
use crate::vehicle::Vehicle;

/// Sorted vehicle slots per lane.
#[derive(Clone, Debug, Default)]
pub struct LaneIndex {
    lanes: Vec<Vec<u32>>,
    /// Position of slot s in lane l at `pos[s * lanes + l]` (`ABSENT` when not on it), so that
    /// the neighbours of a vehicle on a lane it occupies cost no search.
    pos: Vec<u32>,
}

const ABSENT: u32 = u32::MAX;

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
        // Slots are in order of entry, so walking them backwards yields nearly ascending x on
        // every lane and the insertion sort below runs in about linear time.
        for (slot, v) in vehicles.iter().enumerate().rev() {
            let (lo, hi) = Self::occupied_lanes(road, v);
            for lane in lo..=hi {
                self.lanes[lane as usize].push(slot as u32);
            }
        }
        for l in &mut self.lanes {
            insertion_sort(l, vehicles);
        }
        self.reindex_positions(vehicles.len());
    }

    fn reindex_positions(&mut self, n: usize) {
        let nl = self.lanes.len();
        self.pos.clear();
        self.pos.resize(n * nl, ABSENT);
        for (l, list) in self.lanes.iter().enumerate() {
            for (p, &s) in list.iter().enumerate() {
                self.pos[s as usize * nl + l] = p as u32;
            }
        }
    }

    /// Position of `slot` in `lane`, if it occupies it.
    fn position(&self, slot: usize, lane: u8) -> Option<usize> {
        match self.pos.get(slot * self.lanes.len() + lane as usize) {
            Some(&p) if p != ABSENT => Some(p as usize),
            _ => None,
        }
    }

    /// Leader of vehicle `slot` on `lane` (no search when it occupies the lane).
    pub fn leader_of(&self, vehicles: &[Vehicle], slot: usize, lane: u8) -> Option<usize> {
        match self.position(slot, lane) {
            Some(p) => self.lanes[lane as usize].get(p + 1).map(|&s| s as usize),
            None => self.leader(vehicles, lane, vehicles[slot].state.x, vehicles[slot].id),
        }
    }

    /// Follower of vehicle `slot` on `lane` (no search when it occupies the lane).
    pub fn follower_of(&self, vehicles: &[Vehicle], slot: usize, lane: u8) -> Option<usize> {
        match self.position(slot, lane) {
            Some(0) => None,
            Some(p) => Some(self.lanes[lane as usize][p - 1] as usize),
            None => self.follower(vehicles, lane, vehicles[slot].state.x, vehicles[slot].id),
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
        let n = self.pos.len() / self.lanes.len().max(1);
        self.reindex_positions(n.max(slot + 1));
    }
}

fn insertion_sort(l: &mut [u32], vehicles: &[Vehicle]) {
    let less = |a: u32, b: u32| {
        let (va, vb) = (&vehicles[a as usize], &vehicles[b as usize]);
        va.state.x < vb.state.x || (va.state.x == vb.state.x && va.id < vb.id)
    };
    for i in 1..l.len() {
        let cur = l[i];
        let mut j = i;
        while j > 0 && less(cur, l[j - 1]) {
            l[j] = l[j - 1];
            j -= 1;
        }
        l[j] = cur;
    }
}

fn key(v: &Vehicle) -> (f64, u32) {
    (v.state.x, v.id)
}
