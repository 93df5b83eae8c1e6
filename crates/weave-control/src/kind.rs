//! The controllers by name: [`ControllerKind`], one spelling each (the `--controller` values of
//! `weave simulate`, `weave.simulate(controller=...)` in Python, the runner's benchmarks).

use std::fmt;
use std::str::FromStr;

/// Every controller weave can drive its CAVs with.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum ControllerKind {
    /// CAVs drive like human drivers (IDM + MOBIL).
    Hdm,
    /// Harmonious lane changing with fixed parameters.
    HlcL,
    /// Harmonious lane changing with per-cell parameters from a trained upper level.
    HlcG,
    /// The lower-level MPC with the conventional weights.
    Mpc,
    /// The MPC with constant weights tuned per CAV share by a black-box search (`weave study
    /// tune-mpc`), applied inside the weaving zone as an upper level applies its weights.
    MpcTuned,
    /// The MPC with per-cell weights from a policy that sees a local window of cells.
    BiLevelL,
    /// The MPC with per-cell weights from a policy that sees the whole zone.
    BiLevelG,
}

impl ControllerKind {
    /// The paper's six in its order of expected performance (HDM worst), then the tuned MPC.
    pub const ALL: [ControllerKind; 7] = [
        ControllerKind::Hdm,
        ControllerKind::HlcL,
        ControllerKind::HlcG,
        ControllerKind::Mpc,
        ControllerKind::BiLevelL,
        ControllerKind::BiLevelG,
        ControllerKind::MpcTuned,
    ];

    /// The name (`hdm`, `hlc-l`, `hlc-g`, `mpc`, `bilevel-l`, `bilevel-g`, `mpc-tuned`).
    pub fn name(self) -> &'static str {
        match self {
            ControllerKind::Hdm => "hdm",
            ControllerKind::HlcL => "hlc-l",
            ControllerKind::HlcG => "hlc-g",
            ControllerKind::Mpc => "mpc",
            ControllerKind::BiLevelL => "bilevel-l",
            ControllerKind::BiLevelG => "bilevel-g",
            ControllerKind::MpcTuned => "mpc-tuned",
        }
    }

    /// Whether the lower level is the MPC (which needs an HV trajectory predictor).
    pub fn uses_mpc(self) -> bool {
        matches!(
            self,
            ControllerKind::Mpc | ControllerKind::BiLevelL | ControllerKind::BiLevelG | ControllerKind::MpcTuned
        )
    }

    /// Whether a trained upper level sets the lower level's parameters (a policy is needed).
    pub fn has_upper(self) -> bool {
        matches!(self, ControllerKind::HlcG | ControllerKind::BiLevelL | ControllerKind::BiLevelG)
    }
}

impl fmt::Display for ControllerKind {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

impl FromStr for ControllerKind {
    type Err = String;

    fn from_str(s: &str) -> Result<Self, String> {
        Self::ALL.into_iter().find(|k| k.name() == s).ok_or_else(|| {
            format!("unknown controller `{s}`; known: {}", Self::ALL.map(ControllerKind::name).join(", "))
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_name_parses_back_and_a_wrong_one_lists_the_known() {
        for k in ControllerKind::ALL {
            assert_eq!(k.name().parse::<ControllerKind>(), Ok(k));
        }
        let err = "bi-level-g".parse::<ControllerKind>().unwrap_err();
        assert!(err.contains("unknown controller `bi-level-g`") && err.contains("bilevel-g"), "{err}");
    }
}
