//! Road geometry: lanes side by side on one longitudinal axis, with lane-change permissions.
//!
//! | symbol | meaning | unit |
//! |---|---|---|
//! | x | longitudinal position, 0 at the start of the weaving zone | m |
//! | y | lateral position, 0 at the right edge of lane 0 | m |
//! | w | lane width | m |
//! | L | weaving-zone length | m |
//!
//! Lane i has its centre at y = (i + 1/2) w and its borders at i w and (i + 1) w. Because every
//! lane spans the whole axis, neighbour search never has blind spots at segment joins.

use crate::spec::RoadSpec;

/// Where a vehicle wants to leave the road.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Destination {
    /// Continue on the main lanes.
    Mainline,
    /// Leave by the off-ramp (lane 0 downstream of the weaving zone).
    OffRamp,
}

/// Where a vehicle entered the road.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Origin {
    Mainline,
    OnRamp,
}

/// Immutable road description derived from a [`RoadSpec`].
#[derive(Clone, Debug)]
pub struct Road {
    /// Number of lanes, auxiliary lane included.
    pub lanes: u8,
    /// Whether lane 0 is an auxiliary (ramp) lane.
    pub auxiliary: bool,
    /// Lane width w [m].
    pub lane_width: f64,
    /// Speed limit = free-flow speed v_f [m/s].
    pub speed_limit: f64,
    /// Start of the road [m] (negative: upstream of the weaving zone).
    pub x_start: f64,
    /// End of the weaving zone L [m].
    pub weaving_end: f64,
    /// End of the road [m].
    pub x_end: f64,
    /// Cells per lane of the weaving zone.
    pub cells_per_lane: usize,
}

impl Road {
    pub fn from_spec(s: &RoadSpec) -> Self {
        Road {
            lanes: s.main_lanes + u8::from(s.auxiliary_lane),
            auxiliary: s.auxiliary_lane,
            lane_width: s.lane_width_m,
            speed_limit: s.speed_limit_kmh / 3.6,
            x_start: -s.upstream_m,
            weaving_end: s.weaving_m,
            x_end: s.weaving_m + s.downstream_m,
            cells_per_lane: s.cells_per_lane as usize,
        }
    }

    /// Index of the rightmost main lane.
    pub fn first_main_lane(&self) -> u8 {
        u8::from(self.auxiliary)
    }

    /// Lateral position of the centre line of `lane` [m].
    pub fn lane_centre(&self, lane: u8) -> f64 {
        (f64::from(lane) + 0.5) * self.lane_width
    }

    /// Right and left border of `lane` [m].
    pub fn lane_borders(&self, lane: u8) -> (f64, f64) {
        (f64::from(lane) * self.lane_width, f64::from(lane + 1) * self.lane_width)
    }

    /// The lane containing lateral position y (clamped to the road).
    pub fn lane_at(&self, y: f64) -> u8 {
        // At most five lanes: counting the borders below y beats a division and a saturating cast.
        let mut lane = 0u8;
        let mut border = self.lane_width;
        while lane + 1 < self.lanes && y >= border {
            lane += 1;
            border += self.lane_width;
        }
        lane
    }

    /// Lanes overlapped by the lateral interval [lo, hi] (at most two for a car on a normal lane).
    pub fn lanes_overlapped(&self, lo: f64, hi: f64) -> (u8, u8) {
        (self.lane_at(lo), self.lane_at(hi))
    }

    /// Whether x lies in the weaving zone [0, L).
    pub fn in_weaving_zone(&self, x: f64) -> bool {
        (0.0..self.weaving_end).contains(&x)
    }

    /// Whether a change from lane `from` to the adjacent lane `to` may start at position x.
    pub fn may_change(&self, x: f64, from: u8, to: u8) -> bool {
        if to >= self.lanes || from.abs_diff(to) != 1 {
            return false;
        }
        if self.auxiliary && from.min(to) == 0 {
            return self.in_weaving_zone(x);
        }
        true
    }

    /// Whether `lane` is acceptable for a vehicle heading to `dest` when it leaves the weaving zone.
    pub fn is_destination_lane(&self, lane: u8, dest: Destination) -> bool {
        match dest {
            Destination::OffRamp => lane == 0,
            Destination::Mainline => lane >= self.first_main_lane(),
        }
    }

    /// Destination lane e of a vehicle on `lane`: lane 0 for the off-ramp, the nearest main lane
    /// for the mainline.
    pub fn destination_lane(&self, lane: u8, dest: Destination) -> u8 {
        match dest {
            Destination::OffRamp => 0,
            Destination::Mainline => lane.max(self.first_main_lane()),
        }
    }

    /// Whether an origin-destination pair is a weaving movement (mainline to off-ramp, on-ramp to
    /// mainline): one that must change across the lane 0/1 border inside the weaving zone.
    pub fn is_weaving_movement(&self, origin: Origin, dest: Destination) -> bool {
        self.auxiliary
            && matches!(
                (origin, dest),
                (Origin::Mainline, Destination::OffRamp) | (Origin::OnRamp, Destination::Mainline)
            )
    }

    /// Lane changes still needed to reach the destination lane.
    pub fn lanes_to_go(&self, lane: u8, dest: Destination) -> u8 {
        lane.abs_diff(self.destination_lane(lane, dest))
    }

    /// Weaving-zone cell index of (lane, x), or None outside the zone.
    pub fn cell_of(&self, lane: u8, x: f64) -> Option<usize> {
        if !self.in_weaving_zone(x) {
            return None;
        }
        let c = ((x / self.weaving_end) * self.cells_per_lane as f64) as usize;
        Some(lane as usize * self.cells_per_lane + c.min(self.cells_per_lane - 1))
    }

    /// Number of cells of the weaving zone, all lanes.
    pub fn cell_count(&self) -> usize {
        self.lanes as usize * self.cells_per_lane
    }
}
