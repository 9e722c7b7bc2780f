//! Approach-angle sectors: the encounter geometries the summary breaks its
//! events down by.

use wellclear_core::enum_map::EnumMap;
use wellclear_core::named::{Named, ParseNameError};

/// The geometry of an encounter by its approach angle (intruder heading
/// minus ownship heading at the closest approach).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Sector {
    /// Within 45° of 180° (inclusive).
    HeadOn,
    /// Between the two others.
    Crossing,
    /// Within 45° of 0° (exclusive).
    SameDirection,
}

impl Sector {
    /// The sector of an approach angle, degrees (any value; taken modulo
    /// 360°).
    ///
    /// ```
    /// use wellclear_mc::sector::Sector;
    /// assert_eq!(Sector::of(170.0), Sector::HeadOn);
    /// assert_eq!(Sector::of(-90.0), Sector::Crossing);
    /// assert_eq!(Sector::of(350.0), Sector::SameDirection);
    /// ```
    pub fn of(approach_deg: f64) -> Self {
        let from_head_on = (approach_deg.rem_euclid(360.0) - 180.0).abs();
        if from_head_on <= 45.0 {
            Self::HeadOn
        } else if from_head_on < 135.0 {
            Self::Crossing
        } else {
            Self::SameDirection
        }
    }
}

impl Named for Sector {
    const KIND: &'static str = "approach sector";
    const ALL: &'static [Self] = &[Self::HeadOn, Self::Crossing, Self::SameDirection];

    fn name(self) -> &'static str {
        match self {
            Self::HeadOn => "head-on",
            Self::Crossing => "crossing",
            Self::SameDirection => "same-direction",
        }
    }

    fn index(self) -> usize {
        self as usize
    }
}

impl std::fmt::Display for Sector {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

impl std::str::FromStr for Sector {
    type Err = ParseNameError;

    fn from_str(text: &str) -> Result<Self, Self::Err> {
        Self::from_name(text)
    }
}

/// One `T` per [`Sector`]; in files a map keyed by the sector's name.
pub type PerSector<T> = EnumMap<Sector, T, { <Sector as Named>::ALL.len() }>;

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sectors_split_the_circle() {
        assert_eq!(Sector::of(180.0), Sector::HeadOn);
        assert_eq!(Sector::of(-170.0), Sector::HeadOn);
        assert_eq!(Sector::of(135.0), Sector::HeadOn);
        assert_eq!(Sector::of(90.0), Sector::Crossing);
        assert_eq!(Sector::of(270.0), Sector::Crossing);
        assert_eq!(Sector::of(10.0), Sector::SameDirection);
        assert_eq!(Sector::of(350.0), Sector::SameDirection);
        assert_eq!(Sector::of(720.0), Sector::SameDirection);
    }

    #[test]
    fn every_sector_has_one_name() {
        for (i, sector) in Sector::ALL.iter().enumerate() {
            assert_eq!(sector.index(), i);
            assert_eq!(sector.to_string().parse::<Sector>(), Ok(*sector));
        }
        assert!("diagonal".parse::<Sector>().is_err());
    }
}
