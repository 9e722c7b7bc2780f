//! The keys of a file format, read from the deserializers serde derives for
//! it, so that documentation and examples can be checked against the format
//! itself: a key added to a section is listed without more code.
//!
//! A probing deserializer walks the format: every struct it meets reports
//! its field names (`deserialize_struct` receives them), and each field is
//! then entered in turn to find the structs below it. Leaf values (numbers,
//! strings, names) are not built: the probe refuses them, which ends that
//! branch.

use std::cell::RefCell;

use serde::Deserialize;
use serde::de::{self, DeserializeSeed, Deserializer, MapAccess, SeqAccess, Visitor};

/// Every leaf key of the format `T`, as a dotted path (`sensor.seed`); the
/// elements of an array of tables are named by the array (`obstacle.id`).
/// In the order of the fields.
///
/// ```
/// let keys = wellclear_io::keys::keys_of::<wellclear_io::ScenarioFile>();
/// assert_eq!(keys[0], "name");
/// assert!(keys.contains(&"sensor.seed".to_owned()));
/// assert!(keys.contains(&"obstacle.safe_distance_m".to_owned()));
/// assert!(keys.contains(&"sensors.nacp".to_owned()), "arrays of tables by the array");
/// assert!(!keys.contains(&"sensor".to_owned()), "sections are not leaves");
/// ```
pub fn keys_of<T: for<'de> Deserialize<'de>>() -> Vec<String> {
    let tables: RefCell<Vec<(String, &'static [&'static str])>> = RefCell::new(Vec::new());
    let mut explored = 0;
    let _ = T::deserialize(Probe {
        path: &[],
        here: String::new(),
        tables: &tables,
    });
    // Enter every field of every table found, breadth first.
    while explored < tables.borrow().len() {
        let (here, fields) = tables.borrow()[explored].clone();
        explored += 1;
        for field in fields {
            let path: Vec<&str> = here
                .split('.')
                .filter(|p| !p.is_empty())
                .chain(std::iter::once(*field))
                .collect();
            let _ = T::deserialize(Probe {
                path: &path,
                here: String::new(),
                tables: &tables,
            });
        }
    }
    let tables = tables.into_inner();
    let is_table = |key: &str| tables.iter().any(|(here, _)| here == key);
    let mut keys = Vec::new();
    for (here, fields) in &tables {
        for field in *fields {
            let key = if here.is_empty() {
                (*field).to_owned()
            } else {
                format!("{here}.{field}")
            };
            if !is_table(&key) && !keys.contains(&key) {
                keys.push(key);
            }
        }
    }
    keys
}

/// Why the probe stops: it builds no leaf value.
#[derive(Debug)]
struct Stop;

impl std::fmt::Display for Stop {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str("probe")
    }
}

impl std::error::Error for Stop {}

impl de::Error for Stop {
    fn custom<M: std::fmt::Display>(_: M) -> Self {
        Stop
    }
}

/// The deserializer of the value at `here`, on its way down `path`.
struct Probe<'a> {
    path: &'a [&'a str],
    here: String,
    tables: &'a RefCell<Vec<(String, &'static [&'static str])>>,
}

impl<'de> Deserializer<'de> for Probe<'_> {
    type Error = Stop;

    fn deserialize_any<V: Visitor<'de>>(self, _: V) -> Result<V::Value, Stop> {
        Err(Stop)
    }

    fn deserialize_struct<V: Visitor<'de>>(
        self,
        _name: &'static str,
        fields: &'static [&'static str],
        visitor: V,
    ) -> Result<V::Value, Stop> {
        {
            let mut tables = self.tables.borrow_mut();
            if !tables.iter().any(|(here, _)| *here == self.here) {
                tables.push((self.here.clone(), fields));
            }
        }
        visitor.visit_map(OneKey { probe: Some(self) })
    }

    fn deserialize_option<V: Visitor<'de>>(self, visitor: V) -> Result<V::Value, Stop> {
        visitor.visit_some(self)
    }

    fn deserialize_newtype_struct<V: Visitor<'de>>(
        self,
        _name: &'static str,
        visitor: V,
    ) -> Result<V::Value, Stop> {
        visitor.visit_newtype_struct(self)
    }

    fn deserialize_seq<V: Visitor<'de>>(self, visitor: V) -> Result<V::Value, Stop> {
        visitor.visit_seq(OneElement { probe: Some(self) })
    }

    serde::forward_to_deserialize_any! {
        bool i8 i16 i32 i64 i128 u8 u16 u32 u64 u128 f32 f64 char str string
        bytes byte_buf unit unit_struct tuple tuple_struct map enum
        identifier ignored_any
    }
}

/// A table holding only the next key of the probe's path (or none).
struct OneKey<'a> {
    probe: Option<Probe<'a>>,
}

impl<'de> MapAccess<'de> for OneKey<'_> {
    type Error = Stop;

    fn next_key_seed<K: DeserializeSeed<'de>>(
        &mut self,
        seed: K,
    ) -> Result<Option<K::Value>, Stop> {
        match self.probe.as_ref().and_then(|p| p.path.first()) {
            Some(key) => seed
                .deserialize(de::value::StrDeserializer::<Stop>::new(key))
                .map(Some),
            None => Ok(None),
        }
    }

    fn next_value_seed<S: DeserializeSeed<'de>>(&mut self, seed: S) -> Result<S::Value, Stop> {
        let probe = self.probe.take().ok_or(Stop)?;
        let (key, rest) = probe.path.split_first().ok_or(Stop)?;
        let here = if probe.here.is_empty() {
            (*key).to_owned()
        } else {
            format!("{}.{key}", probe.here)
        };
        seed.deserialize(Probe {
            path: rest,
            here,
            tables: probe.tables,
        })
    }
}

/// An array holding one element (an array of tables names its element's
/// keys by the array).
struct OneElement<'a> {
    probe: Option<Probe<'a>>,
}

impl<'de> SeqAccess<'de> for OneElement<'_> {
    type Error = Stop;

    fn next_element_seed<S: DeserializeSeed<'de>>(
        &mut self,
        seed: S,
    ) -> Result<Option<S::Value>, Stop> {
        match self.probe.take() {
            Some(probe) => seed.deserialize(probe).map(Some),
            None => Ok(None),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_scenario_format_has_these_keys() {
        let keys = keys_of::<crate::ScenarioFile>();
        assert_eq!(
            keys.join(" "),
            "name description guidance.law guidance.m guidance.n guidance.min_time_to_go_s guidance.frame guidance.arrival \
             avoidance.t_safe_s avoidance.inflation avoidance.shape avoidance.moving_obstacles \
             avoidance.switching avoidance.release_margin avoidance.escape_lead_time_s avoidance.uncertainty \
             avoidance.confidence_sigmas avoidance.probability_threshold avoidance.steering avoidance.avoidance_speed \
             avoidance.threat_time avoidance.safe_time avoidance.safe_time_factor avoidance.protect avoidance.protect_horizontal_share simulation.rate_hz \
             simulation.max_time_s simulation.avoidance sensor.rate_hz sensor.position_sigma_m \
             sensor.velocity_sigma_mps sensor.seed sensor.extrapolate sensors.kind \
             sensors.rate_hz sensors.position_sigma_m sensors.velocity_sigma_mps \
             sensors.extrapolate sensors.sigma_m sensors.nacp sensors.nacv sensors.latency_s \
             sensors.reception_range_m sensors.max_range_m sensors.dropout_probability \
             sensors.sigma_rad sensors.azimuth_field_deg sensors.elevation_field_deg \
             sensors.half_detection_range_m sensors.max_detection_probability \
             sensors.range_from_size sensors.size_prior_sigma sensors.size_sigma_rad \
             sensors.images sensors.range_sigma_m sensors.azimuth_sigma_deg \
             sensors.elevation_sigma_deg sensors.detection_probability \
             tracker.acceleration_psd_m2ps3 tracker.gate_probability tracker.confirm_hits \
             tracker.confirm_window tracker.delete_after_s tracker.max_position_sigma_m \
             tracker.initial_velocity_sigma_mps tracker.bearing_range_prior_m \
             tracker.bearing_range_prior_sigma_m ownship.position_m ownship.velocity_mps \
             vehicle.model vehicle.response_time_s vehicle.max_horizontal_acceleration_mps2 \
             vehicle.max_vertical_acceleration_mps2 vehicle.max_speed_mps \
             vehicle.max_climb_rate_mps vehicle.max_descent_rate_mps vehicle.max_bank_deg \
             vehicle.min_speed_mps vehicle.speed_response_time_s vehicle.bank_response_time_s \
             vehicle.flight_path_response_time_s wind.velocity_mps wind.gust_sigma_mps \
             wind.gust_length_m destination.position_m destination.tolerance_m obstacle.id obstacle.position_m \
             obstacle.velocity_mps obstacle.safe_distance_m obstacle.wingspan_m \
             obstacle.adsb_equipped obstacle.known"
        );
    }
}
