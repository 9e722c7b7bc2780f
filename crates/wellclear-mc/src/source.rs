//! Where the intruders of a run come from: the geometric generator or one of
//! the MIT LL encounter models.

use serde::{Deserialize, Serialize};

use crate::model::ModelKind;

/// Where the intruders come from.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum SourceName {
    /// Constant-velocity intruders.
    Geometric,
    /// Fixed-wing single-engine model.
    Fwse,
    /// Rotorcraft model.
    Rotorcraft,
    /// Classic 1200-code model.
    #[serde(rename = "1200code")]
    Code1200,
}

impl SourceName {
    /// The model kind, if any.
    pub fn model(self) -> Option<ModelKind> {
        match self {
            SourceName::Geometric => None,
            SourceName::Fwse => Some(ModelKind::Fwse),
            SourceName::Rotorcraft => Some(ModelKind::Rotorcraft),
            SourceName::Code1200 => Some(ModelKind::Code1200),
        }
    }

    /// Every source.
    pub const ALL: [SourceName; 4] = [
        SourceName::Geometric,
        SourceName::Fwse,
        SourceName::Rotorcraft,
        SourceName::Code1200,
    ];

    /// Name as on the command line.
    pub fn name(self) -> &'static str {
        self.model().map_or("geometric", ModelKind::name)
    }

    /// The source called `name` (as [`Self::name`] gives it).
    pub fn from_name(name: &str) -> Option<Self> {
        Self::ALL.into_iter().find(|s| s.name() == name)
    }
}
