//! Named, independent random streams derived from one master seed.
//!
//! Each stream is a ChaCha8 generator seeded with the master seed and its own stream number, so
//! drawing more numbers from one stream (say, the fleet mix) never shifts another (the arrivals).

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

/// The streams of a run.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[repr(u64)]
pub enum Stream {
    /// Arrival times and destinations at the mainline origin.
    DemandMainline = 1,
    /// Arrival times and destinations at the on-ramp origin.
    DemandRamp = 2,
    /// Driver parameters.
    Drivers = 3,
    /// HV / CAV draw per vehicle.
    Fleet = 4,
    /// Free for controllers (exploration noise and the like).
    Controller = 5,
    /// Driver parameters of the vehicles placed by the scenario at the start.
    Initial = 6,
}

/// A generator for `stream` under master seed `seed`.
pub fn stream(seed: u64, stream: Stream) -> ChaCha8Rng {
    let mut r = ChaCha8Rng::seed_from_u64(seed);
    r.set_stream(stream as u64);
    r
}
