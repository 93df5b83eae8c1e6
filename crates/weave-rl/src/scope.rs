//! Which cells a policy sees and sets: the whole corridor (Bi-Level-G, HLC-G) or a window
//! around each cell (Bi-Level-L).

use serde::{Deserialize, Serialize};

/// Which cells a policy sees.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase", tag = "scope")]
pub enum Scope {
    /// Bi-Level-G: one network sees the whole corridor and sets every cell.
    Global,
    /// Bi-Level-L: one network shared by all cells; for cell (lane l, index i) it sees cells
    /// i - window ..= i + window of every lane (zeros beyond the zone ends) and sets that cell.
    Local { window: usize },
}

impl Scope {
    /// The controller name of the scope (`bilevel-g`, `bilevel-l`).
    pub fn controller(&self) -> &'static str {
        match self {
            Scope::Global => "bilevel-g",
            Scope::Local { .. } => "bilevel-l",
        }
    }

    /// The scope of a controller with an upper level (Bi-Level-L with the default window; HLC-G
    /// sees the whole corridor); None for one without.
    pub fn of_controller(kind: weave_control::ControllerKind) -> Option<Self> {
        use weave_control::ControllerKind as K;
        match kind {
            K::BiLevelG | K::HlcG => Some(Scope::Global),
            K::BiLevelL => Some(Scope::Local { window: DEFAULT_WINDOW }),
            K::Hdm | K::HlcL | K::Mpc | K::MpcTuned => None,
        }
    }
}

/// Cells on each side of the own cell that Bi-Level-L sees (2: five cells of about 27 m per
/// lane, 134 m of road, close to the 100 m sensing range of HLC-L's local coordination).
pub const DEFAULT_WINDOW: usize = 2;
