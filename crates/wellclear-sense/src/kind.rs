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
