//! The heading of each encounter's mission: uniform over the compass by
//! default, so that no encounter is aligned with an axis of the world, or
//! fixed.

use crate::derive_seed;

/// Largest fixed heading accepted, degrees, either way.
pub const MAX_HEADING_DEG: f64 = 360.0;

/// How the heading of each encounter's mission is chosen.
///
/// ```
/// use wellclear_mc::heading::MissionHeading;
/// assert_eq!("uniform".parse(), Ok(MissionHeading::Uniform));
/// assert_eq!("37.5".parse(), Ok(MissionHeading::Fixed(37.5)));
/// assert_eq!(MissionHeading::Fixed(0.0).to_string(), "0");
/// assert!("east".parse::<MissionHeading>().is_err());
/// assert!("400".parse::<MissionHeading>().is_err());
/// ```
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub enum MissionHeading {
    /// Drawn uniformly in [0°, 360°) per encounter, from its own stream of
    /// the master seed (the rest of the encounter does not change with it).
    #[default]
    Uniform,
    /// The same heading for every encounter, degrees clockwise from north
    /// (0: the missions fly north, the world's x, as before issue 9).
    Fixed(f64),
}

/// The stream of an encounter's seed its heading is drawn from (0 is the
/// geometry's, 1 the sensors').
const HEADING_STREAM: u64 = 2;

impl MissionHeading {
    /// The heading of encounter `index` of the set seeded by `master_seed`,
    /// degrees.
    pub fn heading_deg(self, master_seed: u64, index: u64) -> f64 {
        match self {
            Self::Fixed(heading_deg) => heading_deg,
            Self::Uniform => {
                // Top 53 bits of the stream's seed, as a uniform in [0, 1).
                let bits = derive_seed(master_seed, index, HEADING_STREAM) >> 10;
                360.0 * (bits as f64 / (1u64 << 53) as f64)
            }
        }
    }

    /// Checks a fixed heading (finite, within ±360°).
    pub fn validate(self) -> Result<(), String> {
        match self {
            Self::Fixed(h) if !(h.is_finite() && h.abs() <= MAX_HEADING_DEG) => Err(format!(
                "{h}: must be \"uniform\" or degrees in [-{MAX_HEADING_DEG}, {MAX_HEADING_DEG}]"
            )),
            _ => Ok(()),
        }
    }
}

impl std::fmt::Display for MissionHeading {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Self::Uniform => f.write_str("uniform"),
            Self::Fixed(h) => write!(f, "{h}"),
        }
    }
}

impl std::str::FromStr for MissionHeading {
    type Err = String;

    fn from_str(text: &str) -> Result<Self, Self::Err> {
        if text == "uniform" {
            return Ok(Self::Uniform);
        }
        let heading = text
            .parse::<f64>()
            .map(Self::Fixed)
            .map_err(|_| format!("{text:?}: must be \"uniform\" or a heading in degrees"))?;
        heading.validate()?;
        Ok(heading)
    }
}

impl serde::Serialize for MissionHeading {
    fn serialize<S: serde::Serializer>(&self, serializer: S) -> Result<S::Ok, S::Error> {
        match self {
            Self::Uniform => serializer.serialize_str("uniform"),
            Self::Fixed(h) => serializer.serialize_f64(*h),
        }
    }
}

impl<'de> serde::Deserialize<'de> for MissionHeading {
    /// `"uniform"` or a number of degrees.
    fn deserialize<D: serde::Deserializer<'de>>(deserializer: D) -> Result<Self, D::Error> {
        struct Visitor;
        impl serde::de::Visitor<'_> for Visitor {
            type Value = MissionHeading;
            fn expecting(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
                f.write_str("\"uniform\" or a heading in degrees")
            }
            fn visit_str<E: serde::de::Error>(self, text: &str) -> Result<Self::Value, E> {
                text.parse().map_err(E::custom)
            }
            fn visit_f64<E: serde::de::Error>(self, value: f64) -> Result<Self::Value, E> {
                let heading = MissionHeading::Fixed(value);
                heading.validate().map_err(E::custom)?;
                Ok(heading)
            }
            fn visit_i64<E: serde::de::Error>(self, value: i64) -> Result<Self::Value, E> {
                self.visit_f64(value as f64)
            }
            fn visit_u64<E: serde::de::Error>(self, value: u64) -> Result<Self::Value, E> {
                self.visit_f64(value as f64)
            }
        }
        deserializer.deserialize_any(Visitor)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn uniform_headings_cover_the_compass_and_depend_on_seed_and_index() {
        let headings: Vec<f64> = (0..4000)
            .map(|i| MissionHeading::Uniform.heading_deg(9, i))
            .collect();
        assert!(headings.iter().all(|h| (0.0..360.0).contains(h)));
        for quadrant in 0..4 {
            let low = 90.0 * quadrant as f64;
            let share = headings
                .iter()
                .filter(|h| (low..low + 90.0).contains(*h))
                .count();
            assert!((900..1100).contains(&share), "{quadrant}: {share}");
        }
        assert_eq!(headings[17], MissionHeading::Uniform.heading_deg(9, 17));
        assert_ne!(headings[17], MissionHeading::Uniform.heading_deg(10, 17));
        assert_eq!(MissionHeading::Fixed(12.5).heading_deg(9, 17), 12.5);
    }

    #[test]
    fn headings_read_from_files_as_a_name_or_a_number() {
        let read = |text: &str| serde_json::from_str::<MissionHeading>(text);
        assert_eq!(read("\"uniform\"").unwrap(), MissionHeading::Uniform);
        assert_eq!(read("90").unwrap(), MissionHeading::Fixed(90.0));
        assert_eq!(read("-45.5").unwrap(), MissionHeading::Fixed(-45.5));
        assert!(
            read("\"north\"")
                .unwrap_err()
                .to_string()
                .contains("uniform")
        );
        assert!(
            read("1000")
                .unwrap_err()
                .to_string()
                .contains("[-360, 360]")
        );
        for heading in [MissionHeading::Uniform, MissionHeading::Fixed(33.0)] {
            let text = serde_json::to_string(&heading).unwrap();
            assert_eq!(read(&text).unwrap(), heading);
        }
    }
}
