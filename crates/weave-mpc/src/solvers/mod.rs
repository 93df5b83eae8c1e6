//! The QP solver backends behind [`QpSolver`](crate::qp::QpSolver), interchangeable, and the
//! factory that builds one by name ([`SolverKind`]).
//!
//! | backend | module |
//! |---|---|
//! | structured interior point (Riccati recursion, slacks eliminated per stage), the default | [`structured`] |
//! | Clarabel 0.11 with in-place data updates, the reference | [`clarabel`] |

pub mod clarabel;
pub mod structured;

use crate::qp::QpSolver;

/// The QP solver backends, by name.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum SolverKind {
    /// The structured interior-point solver (the default).
    #[default]
    Structured,
    /// Clarabel, the reference.
    Clarabel,
}

impl SolverKind {
    /// A fresh solver of this kind with its default settings.
    pub fn make(self) -> Box<dyn QpSolver> {
        self.make_with(&structured::StructuredSettings::default())
    }

    /// A fresh solver of this kind; the structured solver gets `settings`.
    pub fn make_with(self, settings: &structured::StructuredSettings) -> Box<dyn QpSolver> {
        match self {
            SolverKind::Structured => {
                let mut s = structured::StructuredSolver::default();
                s.settings = *settings;
                Box::new(s)
            }
            SolverKind::Clarabel => Box::new(clarabel::ClarabelSolver::default()),
        }
    }

    pub fn name(self) -> &'static str {
        match self {
            SolverKind::Structured => "structured",
            SolverKind::Clarabel => "clarabel",
        }
    }
}

impl std::str::FromStr for SolverKind {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        match s {
            "structured" => Ok(SolverKind::Structured),
            "clarabel" => Ok(SolverKind::Clarabel),
            other => Err(format!("unknown QP solver `{other}`; known: structured, clarabel")),
        }
    }
}
