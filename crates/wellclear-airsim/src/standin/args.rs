//! A request's positional arguments, read as rpclib's msgpack-c would, and
//! the error strings rpclib answers when they do not fit.
//!
//! rpclib's messages (`dispatcher.cc`): an unknown name is
//! `rpclib: server could not find function 'X' with argument count N.`; a
//! known name with the wrong count is `rpclib: client error C0002:
//! Function 'X' was called with an invalid number of arguments. Expected:
//! E, got: N`; an exception in the function, including msgpack-c's failed
//! conversion of an argument (`std::bad_cast`), is `rpclib: function 'X'
//! (called with N arg(s)) threw an exception. The exception contained this
//! information: WHAT.` The stand-in adds to `std::bad_cast` which argument
//! was wrong and why.

use nalgebra::{Point3, Quaternion};

use crate::rpc::Value;
use crate::types::YawMode;

/// Why a call failed, before its method's name and argument count are
/// known to format rpclib's message.
#[derive(Clone, Debug, PartialEq)]
pub(crate) enum CallError {
    /// No method of that name.
    UnknownMethod,
    /// The wrong number of arguments; the method takes `expected`.
    Arity {
        /// The count the method takes.
        expected: usize,
    },
    /// An argument msgpack-c could not convert.
    BadArgument {
        /// Its position, from 0.
        index: usize,
        /// Its name in AirSim's signature.
        name: &'static str,
        /// What was wrong.
        reason: String,
    },
    /// The method threw this.
    Exception(String),
}

impl CallError {
    /// rpclib's error string for a call of `method` with `argc` arguments.
    pub(crate) fn message(&self, method: &str, argc: usize) -> String {
        match self {
            Self::UnknownMethod => {
                format!(
                    "rpclib: server could not find function '{method}' with argument count {argc}."
                )
            }
            Self::Arity { expected } => format!(
                "rpclib: client error C0002: Function '{method}' was called with an invalid \
                 number of arguments. Expected: {expected}, got: {argc}"
            ),
            Self::BadArgument {
                index,
                name,
                reason,
            } => exception(
                method,
                argc,
                &format!("std::bad_cast (argument {index}, {name}: {reason})"),
            ),
            Self::Exception(what) => exception(method, argc, what),
        }
    }
}

/// rpclib's message for an exception `what` thrown by `method`.
fn exception(method: &str, argc: usize, what: &str) -> String {
    format!(
        "rpclib: function '{method}' (called with {argc} arg(s)) threw an exception. \
         The exception contained this information: {what}."
    )
}

/// A pose as sent, NaNs kept (simSetVehiclePose's "leave this as it is").
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct RawPose {
    /// Position, NED, m (may hold NaN).
    pub(crate) position_ned_m: Point3<f64>,
    /// Orientation (may hold NaN).
    pub(crate) orientation: Quaternion<f64>,
}

impl RawPose {
    /// Whether every component is finite.
    pub(crate) fn is_finite(&self) -> bool {
        self.position_ned_m
            .iter()
            .chain(self.orientation.coords.iter())
            .all(|x| x.is_finite())
    }
}

/// The arguments of one call, checked for count on creation.
pub(crate) struct Args<'a> {
    params: &'a [Value],
}

impl<'a> Args<'a> {
    /// `params` if there are `expected` of them.
    pub(crate) fn exactly(params: &'a [Value], expected: usize) -> Result<Self, CallError> {
        Self::between(params, expected, expected)
    }

    /// `params` if there are `min` to `max` of them (rpclib has one count
    /// per name; AirSim's and Cosys-AirSim's simGetObjectPose differ, and
    /// the stand-in takes both). The count expected in the error is `min`.
    pub(crate) fn between(params: &'a [Value], min: usize, max: usize) -> Result<Self, CallError> {
        if (min..=max).contains(&params.len()) {
            Ok(Self { params })
        } else {
            Err(CallError::Arity { expected: min })
        }
    }

    /// How many arguments there are.
    pub(crate) fn len(&self) -> usize {
        self.params.len()
    }

    fn bad(index: usize, name: &'static str, reason: String) -> CallError {
        CallError::BadArgument {
            index,
            name,
            reason,
        }
    }

    /// msgpack-c's failed conversion of `got` to `what`.
    fn mismatch(index: usize, name: &'static str, what: &str, got: &Value) -> CallError {
        let reason = format!("expected {what}, got {}", crate::rpc::kind_of(got));
        Self::bad(index, name, reason)
    }

    fn get(&self, index: usize, name: &'static str) -> Result<&'a Value, CallError> {
        self.params
            .get(index)
            .ok_or_else(|| Self::bad(index, name, "missing".to_owned()))
    }

    /// A number (any width, or an integer: Python sends what was typed).
    pub(crate) fn number(&self, index: usize, name: &'static str) -> Result<f64, CallError> {
        number_of(self.get(index, name)?).map_err(|reason| Self::bad(index, name, reason))
    }

    /// A number that must be finite (NaN or infinity: an exception).
    pub(crate) fn finite(&self, index: usize, name: &'static str) -> Result<f64, CallError> {
        let x = self.number(index, name)?;
        if x.is_finite() {
            Ok(x)
        } else {
            Err(CallError::Exception(format!(
                "argument {name} = {x} is not finite"
            )))
        }
    }

    /// A bool (msgpack-c converts nothing else to one).
    pub(crate) fn bool(&self, index: usize, name: &'static str) -> Result<bool, CallError> {
        let v = self.get(index, name)?;
        v.as_bool()
            .ok_or_else(|| Self::mismatch(index, name, "a bool", v))
    }

    /// A string (msgpack-c also converts bin to `std::string`).
    pub(crate) fn string(&self, index: usize, name: &'static str) -> Result<&'a str, CallError> {
        let v = self.get(index, name)?;
        let text = match v {
            Value::String(s) => s.as_str(),
            Value::Binary(b) => std::str::from_utf8(b).ok(),
            _ => return Err(Self::mismatch(index, name, "a string", v)),
        };
        text.ok_or_else(|| Self::bad(index, name, "not UTF-8".to_owned()))
    }

    /// An integer (DrivetrainType is sent as one).
    pub(crate) fn integer(&self, index: usize, name: &'static str) -> Result<i64, CallError> {
        let v = self.get(index, name)?;
        v.as_i64()
            .ok_or_else(|| Self::mismatch(index, name, "an integer", v))
    }

    /// A YawMode map.
    pub(crate) fn yaw_mode(&self, index: usize, name: &'static str) -> Result<YawMode, CallError> {
        YawMode::try_from_value(self.get(index, name)?)
            .map_err(|e| Self::bad(index, name, e.to_string()))
    }

    /// A Pose map, NaNs kept; missing keys take Python's defaults (origin,
    /// identity), unknown keys are ignored.
    pub(crate) fn pose(&self, index: usize, name: &'static str) -> Result<RawPose, CallError> {
        pose_of(self.get(index, name)?).map_err(|reason| Self::bad(index, name, reason))
    }
}

/// A msgpack number as f64.
fn number_of(v: &Value) -> Result<f64, String> {
    match v {
        Value::F32(x) => Ok(f64::from(*x)),
        Value::F64(x) => Ok(*x),
        Value::Integer(i) => i.as_f64().ok_or_else(|| "integer out of range".to_owned()),
        other => Err(format!(
            "expected a number, got {}",
            crate::rpc::kind_of(other)
        )),
    }
}

/// The entries of a map.
fn entries_of<'v>(v: &'v Value, path: &str) -> Result<&'v [(Value, Value)], String> {
    match v {
        Value::Map(entries) => Ok(entries),
        other => Err(format!(
            "{path}: expected a map, got {}",
            crate::rpc::kind_of(other)
        )),
    }
}

/// The numbers under `keys` of a map (missing ones from `defaults`).
fn numbers_of<const N: usize>(
    v: &Value,
    path: &str,
    keys: [&str; N],
    defaults: [f64; N],
) -> Result<[f64; N], String> {
    let entries = entries_of(v, path)?;
    let mut out = defaults;
    for (slot, key) in out.iter_mut().zip(keys) {
        if let Some((_, value)) = entries.iter().find(|(k, _)| k.as_str() == Some(key)) {
            *slot = number_of(value).map_err(|reason| format!("{path}.{key}: {reason}"))?;
        }
    }
    Ok(out)
}

/// A Pose map, NaNs kept.
fn pose_of(v: &Value) -> Result<RawPose, String> {
    let entries = entries_of(v, "Pose")?;
    let field = |key: &str| {
        entries
            .iter()
            .find(|(k, _)| k.as_str() == Some(key))
            .map(|(_, v)| v)
    };
    let [x, y, z] = match field("position") {
        Some(p) => numbers_of(p, "position", ["x_val", "y_val", "z_val"], [0.0; 3])?,
        None => [0.0; 3],
    };
    let [w, i, j, k] = match field("orientation") {
        Some(q) => numbers_of(
            q,
            "orientation",
            ["w_val", "x_val", "y_val", "z_val"],
            [1.0, 0.0, 0.0, 0.0],
        )?,
        None => [1.0, 0.0, 0.0, 0.0],
    };
    Ok(RawPose {
        position_ned_m: Point3::new(x, y, z),
        orientation: Quaternion::new(w, i, j, k),
    })
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]
    use super::*;
    use crate::types::Pose;

    #[test]
    fn messages_are_rpclibs() {
        assert_eq!(
            CallError::UnknownMethod.message("fly", 2),
            "rpclib: server could not find function 'fly' with argument count 2."
        );
        assert_eq!(
            CallError::Arity { expected: 1 }.message("hover", 2),
            "rpclib: client error C0002: Function 'hover' was called with an invalid number of \
             arguments. Expected: 1, got: 2"
        );
        assert_eq!(
            CallError::Exception("boom".to_owned()).message("takeoff", 2),
            "rpclib: function 'takeoff' (called with 2 arg(s)) threw an exception. The exception \
             contained this information: boom."
        );
    }

    #[test]
    fn numbers_may_be_any_width_or_an_integer() {
        let params = [
            Value::from(2),
            Value::F32(1.5),
            Value::F64(-0.25),
            Value::from("x"),
        ];
        let args = Args::exactly(&params, 4).unwrap();
        assert_eq!(args.number(0, "a").unwrap(), 2.0);
        assert_eq!(args.number(1, "b").unwrap(), 1.5);
        assert_eq!(args.number(2, "c").unwrap(), -0.25);
        let e = args.number(3, "d").unwrap_err();
        assert_eq!(
            e.message("m", 4),
            "rpclib: function 'm' (called with 4 arg(s)) threw an exception. The exception \
             contained this information: std::bad_cast (argument 3, d: expected a number, got a \
             string)."
        );
        assert!(Args::exactly(&params, 3).is_err());
        assert!(Args::between(&params, 3, 4).is_ok());
    }

    #[test]
    fn poses_keep_nans_and_default_missing_keys() {
        let mut pose = Pose::from_position_ned_m(&Point3::new(1.0, 2.0, 3.0)).to_value();
        let params = [pose.clone(), Value::Map(vec![])];
        let args = Args::exactly(&params, 2).unwrap();
        assert_eq!(
            args.pose(0, "pose").unwrap().position_ned_m,
            Point3::new(1.0, 2.0, 3.0)
        );
        let empty = args.pose(1, "pose").unwrap();
        assert_eq!(empty.orientation, Quaternion::identity());
        if let Value::Map(entries) = &mut pose {
            entries[0].1 = Value::Map(vec![(Value::from("x_val"), Value::F64(f64::NAN))]);
        }
        let params = [pose];
        let nan = Args::exactly(&params, 1).unwrap().pose(0, "pose").unwrap();
        assert!(nan.position_ned_m.x.is_nan() && !nan.is_finite());
    }
}
