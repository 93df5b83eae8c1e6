//! The gap key and the fixed numbers of exit planning (the module docs of `mpc::exits`).

/// A gap: target lane, id of its follower and of its leader (`NO_ID` when absent).
pub(crate) type GapKey = (u8, u32, u32);

pub(crate) const NO_ID: u32 = u32::MAX;

/// A previously claimed gap must cost more than this factor times a new one to be given up.
pub const CLAIM_HYSTERESIS: f64 = 0.7;

/// Time a lane change takes, for the deadline of gap seeking [s].
pub const CHANGE_TIME_S: f64 = 3.0;

/// Below this speed a gap counts as part of a queue, for `ExitConfig::queue_wait_s` [m/s].
pub const QUEUE_SPEED_MPS: f64 = 5.0;

/// Least speed assumed for a change that starts from a crawl, for the deadline [m/s].
pub const CHANGE_MIN_SPEED_MPS: f64 = 2.0;

/// Road kept free per further lane change after this one, for the deadline [m].
pub const FURTHER_CHANGE_M: f64 = 150.0;

/// A yielder holds its distance to the requester once the clearance exceeds the need by less
/// than this; beyond it, it drives on [m].
pub const OPEN_BUFFER_M: f64 = 10.0;

/// Room a yielder adds to the requester's need, so that the opened window has some width [m].
pub const OPEN_MARGIN_M: f64 = 2.0;
