//! The paper's benchmarks (section V-A) and which of them this build can run.
//!
//! | benchmark | lower level | coordination |
//! |---|---|---|
//! | HDM | IDM + MOBIL for every vehicle | none |
//! | HLC-L | IDM + harmonious lane changing | local, fixed parameters |
//! | HLC-G | the same | upper-level PPO per cell |
//! | MPC | the MPC, conventional weights | none |
//! | Bi-Level-L | the MPC | PPO on a local window of cells |
//! | Bi-Level-G | the MPC | PPO on the global state |

use std::fmt;

use weave_control::ControllerKind;

/// One benchmark of the comparison.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Benchmark {
    Hdm,
    HlcL,
    HlcG,
    Mpc,
    BiLevelL,
    BiLevelG,
    MpcTuned,
}

impl Benchmark {
    /// The paper's six in its order of expected performance (HDM worst), then the tuned MPC
    /// (not the paper's: the best constant weights per CAV share, [`crate::tuned_mpc`]).
    pub const ALL: [Benchmark; 7] = [
        Benchmark::Hdm,
        Benchmark::HlcL,
        Benchmark::HlcG,
        Benchmark::Mpc,
        Benchmark::BiLevelL,
        Benchmark::BiLevelG,
        Benchmark::MpcTuned,
    ];

    /// The paper's six, in its order of expected performance (the ordering check's).
    pub const PAPER: [Benchmark; 6] =
        [Benchmark::Hdm, Benchmark::HlcL, Benchmark::HlcG, Benchmark::Mpc, Benchmark::BiLevelL, Benchmark::BiLevelG];

    /// The name in experiment files and run folders.
    pub fn name(self) -> &'static str {
        match self {
            Benchmark::Hdm => "hdm",
            Benchmark::HlcL => "hlc-l",
            Benchmark::HlcG => "hlc-g",
            Benchmark::Mpc => "mpc",
            Benchmark::BiLevelL => "bi-level-l",
            Benchmark::BiLevelG => "bi-level-g",
            Benchmark::MpcTuned => "mpc-tuned",
        }
    }

    /// The controller of the benchmark.
    pub fn kind(self) -> ControllerKind {
        match self {
            Benchmark::Hdm => ControllerKind::Hdm,
            Benchmark::HlcL => ControllerKind::HlcL,
            Benchmark::HlcG => ControllerKind::HlcG,
            Benchmark::Mpc => ControllerKind::Mpc,
            Benchmark::BiLevelL => ControllerKind::BiLevelL,
            Benchmark::BiLevelG => ControllerKind::BiLevelG,
            Benchmark::MpcTuned => ControllerKind::MpcTuned,
        }
    }

    /// The controller name of `weave simulate --controller` (the bi-level benchmarks are
    /// `bilevel-l` and `bilevel-g` there; `bi-level-*` name only the benchmarks of experiment
    /// files and run folders).
    pub fn controller(self) -> &'static str {
        self.kind().name()
    }

    /// Whether the benchmark runs the MPC as its lower level (and so needs the HV predictor).
    pub fn uses_mpc(self) -> bool {
        self.kind().uses_mpc()
    }

    /// The label of the paper's table.
    pub fn label(self) -> &'static str {
        match self {
            Benchmark::Hdm => "HDM",
            Benchmark::HlcL => "HLC-L",
            Benchmark::HlcG => "HLC-G",
            Benchmark::Mpc => "MPC",
            Benchmark::BiLevelL => "Bi-Level-L",
            Benchmark::BiLevelG => "Bi-Level-G",
            Benchmark::MpcTuned => "MPC-tuned",
        }
    }

    pub fn parse(name: &str) -> Result<Self, String> {
        Self::ALL
            .into_iter()
            .find(|b| b.name() == name)
            .ok_or_else(|| format!("unknown benchmark `{name}`; known: {}", Self::ALL.map(|b| b.name()).join(", ")))
    }

    /// Why this build cannot run the benchmark, if it cannot.
    pub fn not_built(self) -> Option<&'static str> {
        match self {
            Benchmark::Hdm | Benchmark::HlcL | Benchmark::Mpc => None,
            Benchmark::HlcG | Benchmark::BiLevelL | Benchmark::BiLevelG => {
                if crate::shipped::has_policy(self.controller()) {
                    None
                } else {
                    Some("needs a shipped policy (`weave train upper`; none shipped yet)")
                }
            }
            Benchmark::MpcTuned => {
                if crate::tuned_mpc::TunedMpc::is_shipped() {
                    None
                } else {
                    Some("needs shipped tuned weights (`weave study tune-mpc`; none shipped yet)")
                }
            }
        }
    }

    /// Position in the paper's ordering (HDM < HLC-L < HLC-G < MPC < Bi-Level-L < Bi-Level-G),
    /// the tuned MPC after them (also its colour in the charts).
    pub fn rank(self) -> usize {
        Self::ALL.iter().position(|&b| b == self).expect("in ALL")
    }
}

impl fmt::Display for Benchmark {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.label())
    }
}
