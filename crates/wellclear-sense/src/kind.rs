//! The kinds of sensor.

use wellclear_core::named::{Named, name_traits};

/// A kind of sensor: the name a scenario's `[[sensors]] kind`, `--sensor`
/// and `summary.json` use.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum SensorKind {
    /// The paper's sensor (§4.1): noisy positions and *exact* velocities,
    /// fed straight to the planner without a tracker, matched to the truth
    /// by index. What the reproduction table flies.
    #[default]
    Paper,
    /// Noisy positions only (the paper's 15 Hz, σ = 5 m); the tracker
    /// estimates the velocity.
    Position,
    /// ADS-B In: cooperative position and velocity reports with NACp/NACv
    /// accuracy, latency and range-dependent reception.
    Adsb,
    /// A passive electro-optical/infrared camera (like PCAS): bearings,
    /// optionally range from apparent size; detection falls with range.
    Camera,
    /// An airborne radar: range, azimuth and elevation.
    Radar,
}

impl Named for SensorKind {
    const KIND: &'static str = "sensor kind";
    const ALL: &'static [Self] = &[
        Self::Paper,
        Self::Position,
        Self::Adsb,
        Self::Camera,
        Self::Radar,
    ];

    fn name(self) -> &'static str {
        match self {
            Self::Paper => "paper",
            Self::Position => "position",
            Self::Adsb => "adsb",
            Self::Camera => "camera",
            Self::Radar => "radar",
        }
    }

    fn index(self) -> usize {
        self as usize
    }
}

name_traits!(SensorKind);

impl SensorKind {
    /// Whether the sensor needs the intruder's cooperation (ADS-B): the
    /// safety targets differ for cooperative and non-cooperative sensors.
    pub fn is_cooperative(self) -> bool {
        self == Self::Adsb
    }
}

/// Several sensor kinds, written joined by `+` (`adsb+camera`), each at
/// most once: what `--sensor` takes.
///
/// ```
/// use wellclear_sense::kind::{SensorKind, SensorSet};
/// let set: SensorSet = "adsb+camera".parse().unwrap();
/// assert_eq!(set.0, [SensorKind::Adsb, SensorKind::Camera]);
/// assert_eq!(set.to_string(), "adsb+camera");
/// assert!("adsb+adsb".parse::<SensorSet>().is_err());
/// assert!("paper+camera".parse::<SensorSet>().is_err());
/// ```
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct SensorSet(pub Vec<SensorKind>);

impl std::str::FromStr for SensorSet {
    type Err = wellclear_core::ParseNameError;

    fn from_str(text: &str) -> Result<Self, Self::Err> {
        let kinds = text
            .split('+')
            .map(|name| name.trim().parse::<SensorKind>())
            .collect::<Result<Vec<_>, _>>()?;
        let refuse = |reason: &str| wellclear_core::ParseNameError {
            kind: "sensor set",
            value: text.to_owned(),
            reason: reason.to_owned(),
        };
        if kinds
            .iter()
            .enumerate()
            .any(|(i, k)| kinds[..i].contains(k))
        {
            return Err(refuse("each sensor kind at most once"));
        }
        if kinds.len() > 1 && kinds.contains(&SensorKind::Paper) {
            return Err(refuse(
                "the paper sensor hands its measurements to the planner directly and cannot be combined",
            ));
        }
        Ok(Self(kinds))
    }
}

impl std::fmt::Display for SensorSet {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        for (i, kind) in self.0.iter().enumerate() {
            if i > 0 {
                f.write_str("+")?;
            }
            write!(f, "{kind}")?;
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_round_trip() {
        for kind in SensorKind::ALL {
            assert_eq!(kind.to_string().parse::<SensorKind>(), Ok(*kind));
            assert_eq!(kind.index(), *kind as usize);
        }
        let error = "lidar".parse::<SensorKind>().unwrap_err();
        assert_eq!(
            error.to_string(),
            "invalid sensor kind \"lidar\": expected paper, position, adsb, camera or radar"
        );
    }
}
