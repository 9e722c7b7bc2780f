//! Where the intruders of a run come from: the geometric generator or one of
//! the MIT LL encounter models.

use wellclear_core::{Named, ParseNameError};

use crate::model::ModelKind;

/// The intruder source of a run: `geometric`, or an MIT LL model by its
/// [`ModelKind`] name (`fwse`, `rotorcraft`, `1200code`). Written as its name
/// in files.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum SourceName {
    /// Constant-velocity intruders.
    Geometric,
    /// Tracks sampled from an MIT LL uncorrelated encounter model.
    Model(ModelKind),
}

impl SourceName {
    /// The model, if any.
    pub fn model(self) -> Option<ModelKind> {
        match self {
            SourceName::Geometric => None,
            SourceName::Model(kind) => Some(kind),
        }
    }
}

impl Named for SourceName {
    const KIND: &'static str = "intruder source";
    const ALL: &'static [Self] = &[
        SourceName::Geometric,
        SourceName::Model(ModelKind::Fwse),
        SourceName::Model(ModelKind::Rotorcraft),
        SourceName::Model(ModelKind::Code1200),
    ];

    fn name(self) -> &'static str {
        self.model().map_or("geometric", ModelKind::name)
    }

    fn index(self) -> usize {
        self.model().map_or(0, |kind| 1 + kind.index())
    }
}

impl std::fmt::Display for SourceName {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

impl std::str::FromStr for SourceName {
    type Err = ParseNameError;

    fn from_str(text: &str) -> Result<Self, Self::Err> {
        Self::from_name(text)
    }
}

impl serde::Serialize for SourceName {
    fn serialize<S: serde::Serializer>(&self, serializer: S) -> Result<S::Ok, S::Error> {
        serializer.serialize_str(self.name())
    }
}

impl<'de> serde::Deserialize<'de> for SourceName {
    fn deserialize<D: serde::Deserializer<'de>>(deserializer: D) -> Result<Self, D::Error> {
        wellclear_core::named::deserialize_from_str(deserializer)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_source_and_model_has_one_name() {
        for (i, source) in SourceName::ALL.iter().enumerate() {
            assert_eq!(source.index(), i);
            assert_eq!(source.to_string().parse::<SourceName>(), Ok(*source));
        }
        // The sources are geometric and every model, named as the model.
        for kind in ModelKind::ALL {
            assert_eq!(kind.to_string().parse::<ModelKind>(), Ok(*kind));
            assert_eq!(SourceName::Model(*kind).to_string(), kind.to_string());
            assert!(SourceName::ALL.contains(&SourceName::Model(*kind)));
        }
        assert_eq!(SourceName::ALL.len(), 1 + ModelKind::ALL.len());
        assert_eq!(
            "1200code".parse(),
            Ok(SourceName::Model(ModelKind::Code1200))
        );
        let e = "glider".parse::<SourceName>().unwrap_err();
        assert_eq!(
            e.to_string(),
            "invalid intruder source \"glider\": expected geometric, fwse, rotorcraft or 1200code"
        );
        assert_eq!(
            serde_json::to_string(&SourceName::Geometric).unwrap(),
            "\"geometric\""
        );
        assert_eq!(
            serde_json::from_str::<SourceName>("\"rotorcraft\"").unwrap(),
            SourceName::Model(ModelKind::Rotorcraft)
        );
    }
}
