//! AirSim's structs as msgpack maps keyed by AirSim's field names.
//!
//! The keys and their order are those of AirSim's `MSGPACK_DEFINE_MAP`
//! (`RpcLibAdaptorsBase.hpp`, `MultirotorRpcLibAdaptors.hpp`); the order does
//! not matter to any reader, but matching it makes byte dumps comparable.
//!
//! Floats: the real rpclib server sends float32 (`real_T`) and Python's
//! client sends float64, so there are two encodings, [`FloatWidth::F64`]
//! for the client ([`Vector3r::to_value`] and the like) and
//! [`FloatWidth::F32`] for the stand-in server (`to_value_f32`). Decoding
//! accepts either width and integers too, because Python sends an int where
//! the user typed one.
//!
//! Decoding is as forgiving as Python's `from_msgpack` where that is safe
//! (missing keys take the Python class defaults, unknown keys are ignored)
//! and strict where it is not: a wrong type, or a NaN or infinity anywhere,
//! is a [`TypeError`] naming the dotted path, so nothing non-finite enters.

use nalgebra::{Point3, Quaternion, UnitQuaternion, Vector3};

use crate::rpc::{Value, kind_of};

/// How floats are encoded.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum FloatWidth {
    /// float32, as AirSim's rpclib server sends them.
    F32,
    /// float64, as AirSim's Python client sends them.
    #[default]
    F64,
}

/// A value of the wrong type (or non-finite) at `path` in a decoded struct.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
#[error("{path}: {reason}")]
pub struct TypeError {
    /// Dotted path of the offending field, e.g.
    /// `kinematics_estimated.position.x_val`, or the type's name for the
    /// value itself.
    pub path: String,
    /// What is wrong, e.g. `expected a number, got a string`.
    pub reason: String,
}

/// Where in a nested value decoding is, rendered only for an error.
#[derive(Clone, Copy)]
struct Path<'a> {
    parent: Option<&'a Path<'a>>,
    name: &'a str,
}

impl<'a> Path<'a> {
    fn root(type_name: &'a str) -> Self {
        Self {
            parent: None,
            name: type_name,
        }
    }

    fn child(&'a self, name: &'a str) -> Path<'a> {
        Path {
            parent: Some(self),
            name,
        }
    }

    /// The dotted path, without the root's type name unless it is the root.
    fn render(&self) -> String {
        let mut names = Vec::new();
        let mut at = self;
        while let Some(parent) = at.parent {
            names.push(at.name);
            at = parent;
        }
        if names.is_empty() {
            return at.name.to_owned();
        }
        names.reverse();
        names.join(".")
    }

    fn error(&self, reason: String) -> TypeError {
        TypeError {
            path: self.render(),
            reason,
        }
    }

    fn expected(&self, what: &str, got: &Value) -> TypeError {
        self.error(format!("expected {what}, got {}", kind_of(got)))
    }
}

/// A field type read from a msgpack value.
trait Decode: Sized {
    fn decode(value: &Value, path: &Path<'_>) -> Result<Self, TypeError>;
}

impl Decode for f64 {
    fn decode(value: &Value, path: &Path<'_>) -> Result<Self, TypeError> {
        let number = match value {
            Value::F32(x) => f64::from(*x),
            Value::F64(x) => *x,
            Value::Integer(i) => i.as_f64().unwrap_or(f64::NAN),
            other => return Err(path.expected("a number", other)),
        };
        if number.is_finite() {
            Ok(number)
        } else {
            Err(path.error(format!("expected a finite number, got {number}")))
        }
    }
}

impl Decode for bool {
    fn decode(value: &Value, path: &Path<'_>) -> Result<Self, TypeError> {
        value
            .as_bool()
            .ok_or_else(|| path.expected("a bool", value))
    }
}

impl Decode for u64 {
    fn decode(value: &Value, path: &Path<'_>) -> Result<Self, TypeError> {
        value
            .as_u64()
            .ok_or_else(|| path.expected("a non-negative integer", value))
    }
}

impl Decode for i64 {
    fn decode(value: &Value, path: &Path<'_>) -> Result<Self, TypeError> {
        value
            .as_i64()
            .ok_or_else(|| path.expected("a 64-bit integer", value))
    }
}

impl Decode for String {
    fn decode(value: &Value, path: &Path<'_>) -> Result<Self, TypeError> {
        value
            .as_str()
            .map(str::to_owned)
            .ok_or_else(|| path.expected("a UTF-8 string", value))
    }
}

/// The entries of a map, or a [`TypeError`].
fn map_of<'v>(value: &'v Value, path: &Path<'_>) -> Result<&'v [(Value, Value)], TypeError> {
    match value {
        Value::Map(entries) => Ok(entries),
        other => Err(path.expected("a map", other)),
    }
}

/// The field `key` of `entries`, or `default` if it is missing.
fn field<T: Decode>(
    entries: &[(Value, Value)],
    key: &str,
    path: &Path<'_>,
    default: T,
) -> Result<T, TypeError> {
    match entries.iter().find(|(k, _)| k.as_str() == Some(key)) {
        Some((_, value)) => T::decode(value, &path.child(key)),
        None => Ok(default),
    }
}

fn float(x: f64, width: FloatWidth) -> Value {
    match width {
        // Rounding to float32 is the point: it is what the real server sends.
        FloatWidth::F32 => Value::F32(x as f32),
        FloatWidth::F64 => Value::F64(x),
    }
}

fn map(entries: Vec<(&str, Value)>) -> Value {
    Value::Map(
        entries
            .into_iter()
            .map(|(k, v)| (Value::from(k), v))
            .collect(),
    )
}

/// Implements the public `to_value`, `to_value_f32` and `try_from_value`
/// of a struct from its `encode(width)` and `Decode`.
macro_rules! msgpack_struct {
    ($type:ident, $name:literal) => {
        impl $type {
            /// The struct as a map with AirSim's keys, floats as float64 (as
            /// the Python client sends them).
            #[must_use]
            pub fn to_value(&self) -> Value {
                self.to_value_with(FloatWidth::F64)
            }

            /// The struct as a map with AirSim's keys, floats as float32 (as
            /// the real AirSim server sends them).
            #[must_use]
            pub fn to_value_f32(&self) -> Value {
                self.to_value_with(FloatWidth::F32)
            }

            /// Reads the struct from a map; missing keys take their defaults,
            /// unknown keys are ignored, floats may be any number.
            ///
            /// # Errors
            /// A [`TypeError`] naming the path of a field of the wrong type
            /// or a non-finite number.
            pub fn try_from_value(value: &Value) -> Result<Self, TypeError> {
                <Self as Decode>::decode(value, &Path::root($name))
            }
        }
    };
}

/// A vector, `Vector3r` in AirSim (NED, metres or m/s as the field says).
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct Vector3r {
    /// North (or x).
    pub x_val: f64,
    /// East (or y).
    pub y_val: f64,
    /// Down (or z).
    pub z_val: f64,
}

impl Vector3r {
    /// From a NED vector.
    #[must_use]
    pub fn from_ned(v: &Vector3<f64>) -> Self {
        Self {
            x_val: v.x,
            y_val: v.y,
            z_val: v.z,
        }
    }

    /// As a NED vector.
    ///
    /// ```
    /// use nalgebra::Vector3;
    /// use wellclear_airsim::types::Vector3r;
    /// let v = Vector3::new(1.0, -2.0, 3.5);
    /// assert_eq!(Vector3r::from_ned(&v).to_ned(), v);
    /// ```
    #[must_use]
    pub fn to_ned(&self) -> Vector3<f64> {
        Vector3::new(self.x_val, self.y_val, self.z_val)
    }

    /// The map with the given float width.
    #[must_use]
    pub fn to_value_with(&self, width: FloatWidth) -> Value {
        map(vec![
            ("x_val", float(self.x_val, width)),
            ("y_val", float(self.y_val, width)),
            ("z_val", float(self.z_val, width)),
        ])
    }
}

impl Decode for Vector3r {
    fn decode(value: &Value, path: &Path<'_>) -> Result<Self, TypeError> {
        let m = map_of(value, path)?;
        Ok(Self {
            x_val: field(m, "x_val", path, 0.0)?,
            y_val: field(m, "y_val", path, 0.0)?,
            z_val: field(m, "z_val", path, 0.0)?,
        })
    }
}
msgpack_struct!(Vector3r, "Vector3r");

/// A rotation quaternion, `Quaternionr` in AirSim (body to NED).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Quaternionr {
    /// Scalar part.
    pub w_val: f64,
    /// x of the vector part.
    pub x_val: f64,
    /// y of the vector part.
    pub y_val: f64,
    /// z of the vector part.
    pub z_val: f64,
}

impl Default for Quaternionr {
    /// The identity, as Python's `Quaternionr()`.
    fn default() -> Self {
        Self {
            w_val: 1.0,
            x_val: 0.0,
            y_val: 0.0,
            z_val: 0.0,
        }
    }
}

impl Quaternionr {
    /// From a unit quaternion.
    #[must_use]
    pub fn from_unit(q: &UnitQuaternion<f64>) -> Self {
        Self {
            w_val: q.w,
            x_val: q.i,
            y_val: q.j,
            z_val: q.k,
        }
    }

    /// As a unit quaternion (normalised; a zero quaternion gives the identity).
    ///
    /// ```
    /// use wellclear_airsim::types::Quaternionr;
    /// let q = Quaternionr { w_val: 2.0, x_val: 0.0, y_val: 0.0, z_val: 0.0 };
    /// assert_eq!(q.to_unit(), nalgebra::UnitQuaternion::identity());
    /// ```
    #[must_use]
    pub fn to_unit(&self) -> UnitQuaternion<f64> {
        let q = Quaternion::new(self.w_val, self.x_val, self.y_val, self.z_val);
        UnitQuaternion::try_new(q, f64::EPSILON).unwrap_or_else(UnitQuaternion::identity)
    }

    /// The map with the given float width.
    #[must_use]
    pub fn to_value_with(&self, width: FloatWidth) -> Value {
        map(vec![
            ("w_val", float(self.w_val, width)),
            ("x_val", float(self.x_val, width)),
            ("y_val", float(self.y_val, width)),
            ("z_val", float(self.z_val, width)),
        ])
    }
}

impl Decode for Quaternionr {
    fn decode(value: &Value, path: &Path<'_>) -> Result<Self, TypeError> {
        let m = map_of(value, path)?;
        Ok(Self {
            w_val: field(m, "w_val", path, 1.0)?,
            x_val: field(m, "x_val", path, 0.0)?,
            y_val: field(m, "y_val", path, 0.0)?,
            z_val: field(m, "z_val", path, 0.0)?,
        })
    }
}
msgpack_struct!(Quaternionr, "Quaternionr");

/// A position and orientation, `Pose` in AirSim.
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct Pose {
    /// Position, NED, m.
    pub position: Vector3r,
    /// Orientation, body to NED.
    pub orientation: Quaternionr,
}

impl Pose {
    /// A pose at `position_ned_m` with the identity orientation.
    #[must_use]
    pub fn from_position_ned_m(position_ned_m: &Point3<f64>) -> Self {
        Self {
            position: Vector3r::from_ned(&position_ned_m.coords),
            orientation: Quaternionr::default(),
        }
    }

    /// The position, NED, m.
    ///
    /// ```
    /// use nalgebra::Point3;
    /// use wellclear_airsim::types::Pose;
    /// let p = Point3::new(10.0, 20.0, -30.0);
    /// assert_eq!(Pose::from_position_ned_m(&p).position_ned_m(), p);
    /// ```
    #[must_use]
    pub fn position_ned_m(&self) -> Point3<f64> {
        Point3::from(self.position.to_ned())
    }

    /// The map with the given float width.
    #[must_use]
    pub fn to_value_with(&self, width: FloatWidth) -> Value {
        map(vec![
            ("position", self.position.to_value_with(width)),
            ("orientation", self.orientation.to_value_with(width)),
        ])
    }
}

impl Decode for Pose {
    fn decode(value: &Value, path: &Path<'_>) -> Result<Self, TypeError> {
        let m = map_of(value, path)?;
        Ok(Self {
            position: field(m, "position", path, Vector3r::default())?,
            orientation: field(m, "orientation", path, Quaternionr::default())?,
        })
    }
}
msgpack_struct!(Pose, "Pose");

/// How a move command treats yaw, `YawMode` in AirSim.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct YawMode {
    /// `yaw_or_rate` is a rate (deg/s) rather than an angle (deg).
    pub is_rate: bool,
    /// Yaw angle or rate, in degrees or deg/s as AirSim has it.
    pub yaw_or_rate: f64,
}

impl Default for YawMode {
    /// A zero yaw rate, as Python's `YawMode()`.
    fn default() -> Self {
        Self {
            is_rate: true,
            yaw_or_rate: 0.0,
        }
    }
}

impl YawMode {
    /// The map with the given float width.
    #[must_use]
    pub fn to_value_with(&self, width: FloatWidth) -> Value {
        map(vec![
            ("is_rate", Value::from(self.is_rate)),
            ("yaw_or_rate", float(self.yaw_or_rate, width)),
        ])
    }
}

impl Decode for YawMode {
    fn decode(value: &Value, path: &Path<'_>) -> Result<Self, TypeError> {
        let m = map_of(value, path)?;
        Ok(Self {
            is_rate: field(m, "is_rate", path, true)?,
            yaw_or_rate: field(m, "yaw_or_rate", path, 0.0)?,
        })
    }
}
msgpack_struct!(YawMode, "YawMode");

/// Implements the int encoding of a C-like enum.
macro_rules! int_enum {
    ($type:ident, $name:literal, $($variant:ident = $n:literal),+) => {
        impl $type {
            /// The enum as AirSim sends it, a plain integer.
            #[must_use]
            pub fn to_value(self) -> Value {
                Value::from(self as i64)
            }

            /// Reads the enum from an integer.
            ///
            /// # Errors
            /// A [`TypeError`] for anything but one of the enum's integers.
            pub fn try_from_value(value: &Value) -> Result<Self, TypeError> {
                <Self as Decode>::decode(value, &Path::root($name))
            }
        }

        impl Decode for $type {
            fn decode(value: &Value, path: &Path<'_>) -> Result<Self, TypeError> {
                match value.as_i64() {
                    $(Some($n) => Ok(Self::$variant),)+
                    Some(other) => Err(path.error(format!("unknown {} {other}", $name))),
                    None => Err(path.expected("an integer", value)),
                }
            }
        }
    };
}

/// Whether a move may turn the vehicle freely, `DrivetrainType` in AirSim.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum DrivetrainType {
    /// Yaw is independent of the direction of travel.
    #[default]
    MaxDegreeOfFreedom = 0,
    /// The vehicle faces its direction of travel.
    ForwardOnly = 1,
}
int_enum!(
    DrivetrainType,
    "DrivetrainType",
    MaxDegreeOfFreedom = 0,
    ForwardOnly = 1
);

/// Whether a multirotor is on the ground, `LandedState` in AirSim.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum LandedState {
    /// On the ground.
    #[default]
    Landed = 0,
    /// In the air.
    Flying = 1,
}
int_enum!(LandedState, "LandedState", Landed = 0, Flying = 1);

/// A geodetic position, `GeoPoint` in AirSim.
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct GeoPoint {
    /// Latitude, degrees.
    pub latitude: f64,
    /// Longitude, degrees.
    pub longitude: f64,
    /// Altitude, m.
    pub altitude: f64,
}

impl GeoPoint {
    /// The map with the given float width.
    #[must_use]
    pub fn to_value_with(&self, width: FloatWidth) -> Value {
        // AirSim sends latitude and longitude as double even from the C++
        // server, but altitude as float; F32 everywhere would lose ~1 m of
        // latitude, so only altitude follows `width`.
        map(vec![
            ("latitude", Value::F64(self.latitude)),
            ("longitude", Value::F64(self.longitude)),
            ("altitude", float(self.altitude, width)),
        ])
    }
}

impl Decode for GeoPoint {
    fn decode(value: &Value, path: &Path<'_>) -> Result<Self, TypeError> {
        let m = map_of(value, path)?;
        Ok(Self {
            latitude: field(m, "latitude", path, 0.0)?,
            longitude: field(m, "longitude", path, 0.0)?,
            altitude: field(m, "altitude", path, 0.0)?,
        })
    }
}
msgpack_struct!(GeoPoint, "GeoPoint");

/// Position, orientation and their rates, `KinematicsState` in AirSim.
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct KinematicsState {
    /// Position, NED, m.
    pub position: Vector3r,
    /// Orientation, body to NED.
    pub orientation: Quaternionr,
    /// Velocity, NED, m/s.
    pub linear_velocity: Vector3r,
    /// Angular velocity, body, rad/s.
    pub angular_velocity: Vector3r,
    /// Acceleration, NED, m/s².
    pub linear_acceleration: Vector3r,
    /// Angular acceleration, body, rad/s².
    pub angular_acceleration: Vector3r,
}

impl KinematicsState {
    /// The map with the given float width.
    #[must_use]
    pub fn to_value_with(&self, width: FloatWidth) -> Value {
        map(vec![
            ("position", self.position.to_value_with(width)),
            ("orientation", self.orientation.to_value_with(width)),
            ("linear_velocity", self.linear_velocity.to_value_with(width)),
            (
                "angular_velocity",
                self.angular_velocity.to_value_with(width),
            ),
            (
                "linear_acceleration",
                self.linear_acceleration.to_value_with(width),
            ),
            (
                "angular_acceleration",
                self.angular_acceleration.to_value_with(width),
            ),
        ])
    }
}

impl Decode for KinematicsState {
    fn decode(value: &Value, path: &Path<'_>) -> Result<Self, TypeError> {
        let m = map_of(value, path)?;
        let zero = Vector3r::default();
        Ok(Self {
            position: field(m, "position", path, zero)?,
            orientation: field(m, "orientation", path, Quaternionr::default())?,
            linear_velocity: field(m, "linear_velocity", path, zero)?,
            angular_velocity: field(m, "angular_velocity", path, zero)?,
            linear_acceleration: field(m, "linear_acceleration", path, zero)?,
            angular_acceleration: field(m, "angular_acceleration", path, zero)?,
        })
    }
}
msgpack_struct!(KinematicsState, "KinematicsState");

/// The last collision, `CollisionInfo` in AirSim.
#[derive(Clone, Debug, PartialEq)]
pub struct CollisionInfo {
    /// Whether the vehicle has collided (since the last reset).
    pub has_collided: bool,
    /// How deep the vehicle penetrated, m.
    pub penetration_depth: f64,
    /// When, AirSim's clock in ns (`TTimePoint`).
    pub time_stamp: u64,
    /// Contact normal, NED.
    pub normal: Vector3r,
    /// Contact point, NED, m.
    pub impact_point: Vector3r,
    /// Vehicle position at contact, NED, m.
    pub position: Vector3r,
    /// What was hit.
    pub object_name: String,
    /// AirSim's id of what was hit (-1: none).
    pub object_id: i64,
}

impl Default for CollisionInfo {
    /// No collision, as Python's `CollisionInfo()` (`object_id` -1).
    fn default() -> Self {
        Self {
            has_collided: false,
            penetration_depth: 0.0,
            time_stamp: 0,
            normal: Vector3r::default(),
            impact_point: Vector3r::default(),
            position: Vector3r::default(),
            object_name: String::new(),
            object_id: -1,
        }
    }
}

impl CollisionInfo {
    /// The map with the given float width.
    #[must_use]
    pub fn to_value_with(&self, width: FloatWidth) -> Value {
        map(vec![
            ("has_collided", Value::from(self.has_collided)),
            ("penetration_depth", float(self.penetration_depth, width)),
            ("time_stamp", Value::from(self.time_stamp)),
            ("normal", self.normal.to_value_with(width)),
            ("impact_point", self.impact_point.to_value_with(width)),
            ("position", self.position.to_value_with(width)),
            ("object_name", Value::from(self.object_name.as_str())),
            ("object_id", Value::from(self.object_id)),
        ])
    }
}

impl Decode for CollisionInfo {
    fn decode(value: &Value, path: &Path<'_>) -> Result<Self, TypeError> {
        let m = map_of(value, path)?;
        let zero = Vector3r::default();
        Ok(Self {
            has_collided: field(m, "has_collided", path, false)?,
            penetration_depth: field(m, "penetration_depth", path, 0.0)?,
            time_stamp: field(m, "time_stamp", path, 0)?,
            normal: field(m, "normal", path, zero)?,
            impact_point: field(m, "impact_point", path, zero)?,
            position: field(m, "position", path, zero)?,
            object_name: field(m, "object_name", path, String::new())?,
            object_id: field(m, "object_id", path, -1)?,
        })
    }
}
msgpack_struct!(CollisionInfo, "CollisionInfo");

/// A multirotor's state, `MultirotorState` in AirSim.
#[derive(Clone, Debug, PartialEq)]
pub struct MultirotorState {
    /// The last collision.
    pub collision: CollisionInfo,
    /// The estimated kinematics (AirSim's ground truth with simple_flight).
    pub kinematics_estimated: KinematicsState,
    /// Geodetic position.
    pub gps_location: GeoPoint,
    /// AirSim's clock, ns.
    pub timestamp: u64,
    /// On the ground or flying.
    pub landed_state: LandedState,
    /// The RC inputs, kept opaque (wellclear does not use them).
    pub rc_data: Value,
}

impl Default for MultirotorState {
    /// A vehicle at rest at the origin; `rc_data` all zeros, as AirSim
    /// sends for a vehicle without RC.
    fn default() -> Self {
        Self {
            collision: CollisionInfo::default(),
            kinematics_estimated: KinematicsState::default(),
            gps_location: GeoPoint::default(),
            timestamp: 0,
            landed_state: LandedState::Landed,
            rc_data: rc_data_zero(FloatWidth::F32),
        }
    }
}

/// AirSim's `RCData` with every field zero, false or empty, as the rpclib
/// server sends it for a vehicle without RC: the server's keys
/// (`RpcLibAdaptorsBase.hpp`: `left_z`, `right_z`, `switches`, `vendor_id`),
/// not the Python class's (`switch1`..`switch8`), which Python never reads
/// from a map anyway.
#[must_use]
pub fn rc_data_zero(width: FloatWidth) -> Value {
    let mut entries = vec![("timestamp", Value::from(0_u64))];
    for axis in ["pitch", "roll", "throttle", "yaw", "left_z", "right_z"] {
        entries.push((axis, float(0.0, width)));
    }
    entries.push(("switches", Value::from(0_u64)));
    entries.push(("vendor_id", Value::from("")));
    entries.push(("is_initialized", Value::from(false)));
    entries.push(("is_valid", Value::from(false)));
    map(entries)
}

impl MultirotorState {
    /// The map with the given float width (`rc_data` is sent as it is).
    #[must_use]
    pub fn to_value_with(&self, width: FloatWidth) -> Value {
        map(vec![
            ("collision", self.collision.to_value_with(width)),
            (
                "kinematics_estimated",
                self.kinematics_estimated.to_value_with(width),
            ),
            ("gps_location", self.gps_location.to_value_with(width)),
            ("timestamp", Value::from(self.timestamp)),
            ("landed_state", self.landed_state.to_value()),
            ("rc_data", self.rc_data.clone()),
        ])
    }
}

impl Decode for MultirotorState {
    fn decode(value: &Value, path: &Path<'_>) -> Result<Self, TypeError> {
        let m = map_of(value, path)?;
        let rc_data = m
            .iter()
            .find(|(k, _)| k.as_str() == Some("rc_data"))
            .map_or_else(|| rc_data_zero(FloatWidth::F32), |(_, v)| v.clone());
        Ok(Self {
            collision: field(m, "collision", path, CollisionInfo::default())?,
            kinematics_estimated: field(
                m,
                "kinematics_estimated",
                path,
                KinematicsState::default(),
            )?,
            gps_location: field(m, "gps_location", path, GeoPoint::default())?,
            timestamp: field(m, "timestamp", path, 0)?,
            landed_state: field(m, "landed_state", path, LandedState::Landed)?,
            rc_data,
        })
    }
}
msgpack_struct!(MultirotorState, "MultirotorState");

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn keys(value: &Value) -> Vec<&str> {
        value
            .as_map()
            .unwrap()
            .iter()
            .map(|(k, _)| k.as_str().unwrap())
            .collect()
    }

    fn get<'v>(value: &'v Value, key: &str) -> &'v Value {
        value
            .as_map()
            .unwrap()
            .iter()
            .find(|(k, _)| k.as_str() == Some(key))
            .map(|(_, v)| v)
            .unwrap()
    }

    fn obj(entries: Vec<(&str, Value)>) -> Value {
        map(entries)
    }

    /// Exactly representable in float32, so both widths round-trip.
    fn sample_state() -> MultirotorState {
        let v = |x: f64| Vector3r {
            x_val: x,
            y_val: -2.5 * x,
            z_val: 0.125 + x,
        };
        MultirotorState {
            collision: CollisionInfo {
                has_collided: true,
                penetration_depth: 0.25,
                time_stamp: 1_700_000_000_123_456_789,
                normal: v(1.0),
                impact_point: v(2.0),
                position: v(3.0),
                object_name: "Intruder".to_owned(),
                object_id: 42,
            },
            kinematics_estimated: KinematicsState {
                position: v(4.0),
                orientation: Quaternionr {
                    w_val: 0.5,
                    x_val: -0.5,
                    y_val: 0.5,
                    z_val: -0.5,
                },
                linear_velocity: v(5.0),
                angular_velocity: v(6.0),
                linear_acceleration: v(7.0),
                angular_acceleration: v(8.0),
            },
            gps_location: GeoPoint {
                latitude: 47.641468,
                longitude: -122.140165,
                altitude: 122.5,
            },
            timestamp: 1_700_000_000_987_654_321,
            landed_state: LandedState::Flying,
            rc_data: rc_data_zero(FloatWidth::F32),
        }
    }

    #[test]
    fn every_type_round_trips_in_both_widths() {
        let state = sample_state();
        for width in [FloatWidth::F32, FloatWidth::F64] {
            let k = &state.kinematics_estimated;
            let pose = Pose {
                position: k.position,
                orientation: k.orientation,
            };
            let yaw = YawMode {
                is_rate: false,
                yaw_or_rate: 90.0,
            };
            assert_eq!(
                Vector3r::try_from_value(&k.position.to_value_with(width)),
                Ok(k.position)
            );
            assert_eq!(
                Quaternionr::try_from_value(&k.orientation.to_value_with(width)),
                Ok(k.orientation)
            );
            assert_eq!(Pose::try_from_value(&pose.to_value_with(width)), Ok(pose));
            assert_eq!(YawMode::try_from_value(&yaw.to_value_with(width)), Ok(yaw));
            assert_eq!(
                GeoPoint::try_from_value(&state.gps_location.to_value_with(width)),
                Ok(state.gps_location)
            );
            assert_eq!(
                KinematicsState::try_from_value(&k.to_value_with(width)),
                Ok(*k)
            );
            assert_eq!(
                CollisionInfo::try_from_value(&state.collision.to_value_with(width)),
                Ok(state.collision.clone())
            );
            assert_eq!(
                MultirotorState::try_from_value(&state.to_value_with(width)),
                Ok(state.clone())
            );
        }
        for d in [
            DrivetrainType::MaxDegreeOfFreedom,
            DrivetrainType::ForwardOnly,
        ] {
            assert_eq!(DrivetrainType::try_from_value(&d.to_value()), Ok(d));
        }
        for l in [LandedState::Landed, LandedState::Flying] {
            assert_eq!(LandedState::try_from_value(&l.to_value()), Ok(l));
        }
        assert_eq!(DrivetrainType::ForwardOnly.to_value(), Value::from(1));
    }

    #[test]
    fn widths_and_key_orders_are_airsims() {
        let q = Quaternionr::default();
        assert_eq!(keys(&q.to_value()), ["w_val", "x_val", "y_val", "z_val"]);
        assert_eq!(get(&q.to_value(), "w_val"), &Value::F64(1.0));
        assert_eq!(get(&q.to_value_f32(), "w_val"), &Value::F32(1.0));
        let state = sample_state().to_value_f32();
        assert_eq!(
            keys(&state),
            [
                "collision",
                "kinematics_estimated",
                "gps_location",
                "timestamp",
                "landed_state",
                "rc_data"
            ]
        );
        assert_eq!(
            keys(get(&state, "collision")),
            [
                "has_collided",
                "penetration_depth",
                "time_stamp",
                "normal",
                "impact_point",
                "position",
                "object_name",
                "object_id"
            ]
        );
        assert_eq!(
            keys(get(&state, "kinematics_estimated")),
            [
                "position",
                "orientation",
                "linear_velocity",
                "angular_velocity",
                "linear_acceleration",
                "angular_acceleration"
            ]
        );
        // latitude and longitude are double even on the real server
        let gps = get(&state, "gps_location");
        assert_eq!(get(gps, "latitude"), &Value::F64(47.641468));
        assert_eq!(get(gps, "altitude"), &Value::F32(122.5));
        assert_eq!(get(&state, "landed_state"), &Value::from(1));
        assert_eq!(
            keys(&YawMode::default().to_value()),
            ["is_rate", "yaw_or_rate"]
        );
        assert_eq!(
            keys(&rc_data_zero(FloatWidth::F32)),
            [
                "timestamp",
                "pitch",
                "roll",
                "throttle",
                "yaw",
                "left_z",
                "right_z",
                "switches",
                "vendor_id",
                "is_initialized",
                "is_valid"
            ]
        );
    }

    #[test]
    fn python_ints_and_server_floats_are_numbers() {
        // Python's simSetVehiclePose(Pose(Vector3r(1, 2, 3))) sends ints.
        let pose = obj(vec![
            (
                "position",
                obj(vec![
                    ("x_val", Value::from(1)),
                    ("y_val", Value::from(-2)),
                    ("z_val", Value::F32(3.5)),
                ]),
            ),
            (
                "orientation",
                obj(vec![("x_val", Value::F64(0.0)), ("w_val", Value::F64(1.0))]),
            ),
        ]);
        let got = Pose::try_from_value(&pose).unwrap();
        assert_eq!(
            got.position,
            Vector3r {
                x_val: 1.0,
                y_val: -2.0,
                z_val: 3.5
            }
        );
        assert_eq!(got.orientation, Quaternionr::default());
        // float32 from the server widens exactly
        let v = obj(vec![("x_val", Value::F32(0.1))]);
        assert_eq!(
            Vector3r::try_from_value(&v).unwrap().x_val,
            f64::from(0.1_f32)
        );
    }

    #[test]
    fn real_server_state_without_python_only_fields() {
        // As rpclib sends it: float32, uint64 timestamps, the server's RCData,
        // no ready / ready_message / can_arm; plus a key nobody knows.
        let mut state = sample_state().to_value_f32();
        if let Value::Map(entries) = &mut state {
            entries.push((
                Value::from("future_field"),
                obj(vec![("nested", Value::from(1))]),
            ));
        }
        let got = MultirotorState::try_from_value(&state).unwrap();
        assert_eq!(got, sample_state());
        assert_eq!(got.timestamp, 1_700_000_000_987_654_321);
    }

    #[test]
    fn missing_keys_take_pythons_defaults() {
        let empty = obj(vec![]);
        assert_eq!(
            Quaternionr::try_from_value(&empty),
            Ok(Quaternionr::default())
        );
        assert_eq!(Quaternionr::default().to_unit(), UnitQuaternion::identity());
        assert_eq!(
            YawMode::try_from_value(&empty),
            Ok(YawMode {
                is_rate: true,
                yaw_or_rate: 0.0
            })
        );
        assert_eq!(CollisionInfo::try_from_value(&empty).unwrap().object_id, -1);
        let state = MultirotorState::try_from_value(&empty).unwrap();
        assert_eq!(state, MultirotorState::default());
        assert_eq!(state.kinematics_estimated.orientation.w_val, 1.0);
        let partial = obj(vec![(
            "kinematics_estimated",
            obj(vec![("position", obj(vec![("z_val", Value::from(-5))]))]),
        )]);
        let state = MultirotorState::try_from_value(&partial).unwrap();
        assert_eq!(
            state.kinematics_estimated.position,
            Vector3r {
                x_val: 0.0,
                y_val: 0.0,
                z_val: -5.0
            }
        );
    }

    #[test]
    fn wrong_types_name_the_dotted_path() {
        let bad = obj(vec![(
            "kinematics_estimated",
            obj(vec![("position", obj(vec![("x_val", Value::from("a"))]))]),
        )]);
        let err = MultirotorState::try_from_value(&bad).unwrap_err();
        assert_eq!(
            err.to_string(),
            "kinematics_estimated.position.x_val: expected a number, got a string"
        );
        let cases: Vec<(Value, &str)> = vec![
            (
                obj(vec![(
                    "collision",
                    obj(vec![("has_collided", Value::from(1))]),
                )]),
                "collision.has_collided: expected a bool, got an integer",
            ),
            (
                obj(vec![("timestamp", Value::from(-1))]),
                "timestamp: expected a non-negative integer, got an integer",
            ),
            (
                obj(vec![("landed_state", Value::from(2))]),
                "landed_state: unknown LandedState 2",
            ),
            (
                obj(vec![("landed_state", Value::F64(1.0))]),
                "landed_state: expected an integer, got a float",
            ),
            (
                obj(vec![(
                    "collision",
                    obj(vec![("object_name", Value::Binary(vec![]))]),
                )]),
                "collision.object_name: expected a UTF-8 string, got binary",
            ),
            (
                obj(vec![(
                    "collision",
                    obj(vec![("object_id", Value::from(u64::MAX))]),
                )]),
                "collision.object_id: expected a 64-bit integer, got an integer",
            ),
            (
                obj(vec![("gps_location", Value::Array(vec![]))]),
                "gps_location: expected a map, got an array",
            ),
            (Value::Nil, "MultirotorState: expected a map, got nil"),
        ];
        for (value, message) in cases {
            assert_eq!(
                MultirotorState::try_from_value(&value)
                    .unwrap_err()
                    .to_string(),
                message
            );
        }
        assert_eq!(
            Pose::try_from_value(&Value::from(1)).unwrap_err().path,
            "Pose"
        );
        assert_eq!(
            DrivetrainType::try_from_value(&Value::from(5))
                .unwrap_err()
                .to_string(),
            "DrivetrainType: unknown DrivetrainType 5"
        );
    }

    #[test]
    fn non_finite_numbers_are_refused() {
        for bad in [
            Value::F64(f64::NAN),
            Value::F32(f32::INFINITY),
            Value::F64(f64::NEG_INFINITY),
        ] {
            let pose = obj(vec![("orientation", obj(vec![("w_val", bad.clone())]))]);
            let err = Pose::try_from_value(&pose).unwrap_err();
            assert_eq!(err.path, "orientation.w_val");
            assert!(err.reason.starts_with("expected a finite number"), "{err}");
            let yaw = obj(vec![("yaw_or_rate", bad)]);
            assert!(YawMode::try_from_value(&yaw).is_err());
        }
    }

    #[test]
    fn conversions() {
        let q = UnitQuaternion::from_euler_angles(0.1, -0.2, 0.3);
        let back = Quaternionr::from_unit(&q).to_unit();
        assert!(back.angle_to(&q) < 1e-12);
        let p = Point3::new(1.0, 2.0, -3.0);
        let pose = Pose::from_position_ned_m(&p);
        assert_eq!(pose.orientation, Quaternionr::default());
        assert_eq!(pose.position_ned_m(), p);
        let zero = Quaternionr {
            w_val: 0.0,
            x_val: 0.0,
            y_val: 0.0,
            z_val: 0.0,
        };
        assert_eq!(zero.to_unit(), UnitQuaternion::identity());
    }

    fn finite() -> impl Strategy<Value = f64> {
        -1e12..1e12_f64
    }

    fn vector() -> impl Strategy<Value = Vector3r> {
        (finite(), finite(), finite()).prop_map(|(x_val, y_val, z_val)| Vector3r {
            x_val,
            y_val,
            z_val,
        })
    }

    proptest! {
        #[test]
        fn f64_maps_round_trip_exactly(
            p in vector(), v in vector(), a in vector(),
            q in (finite(), finite(), finite(), finite()),
            timestamp in any::<u64>(), object_id in any::<i64>(), name in ".{0,20}",
            collided in any::<bool>(), flying in any::<bool>(),
        ) {
            let orientation = Quaternionr { w_val: q.0, x_val: q.1, y_val: q.2, z_val: q.3 };
            let state = MultirotorState {
                collision: CollisionInfo {
                    has_collided: collided, penetration_depth: a.x_val, time_stamp: timestamp,
                    normal: v, impact_point: a, position: p, object_name: name, object_id,
                },
                kinematics_estimated: KinematicsState {
                    position: p, orientation, linear_velocity: v, angular_velocity: a,
                    linear_acceleration: p, angular_acceleration: v,
                },
                gps_location: GeoPoint { latitude: p.x_val, longitude: p.y_val, altitude: p.z_val },
                timestamp,
                landed_state: if flying { LandedState::Flying } else { LandedState::Landed },
                rc_data: rc_data_zero(FloatWidth::F64),
            };
            prop_assert_eq!(MultirotorState::try_from_value(&state.to_value()), Ok(state));
        }

        #[test]
        fn f32_maps_round_trip_to_float32(p in vector()) {
            let rounded = Vector3r {
                x_val: f64::from(p.x_val as f32),
                y_val: f64::from(p.y_val as f32),
                z_val: f64::from(p.z_val as f32),
            };
            prop_assert_eq!(Vector3r::try_from_value(&p.to_value_f32()), Ok(rounded));
        }
    }
}
