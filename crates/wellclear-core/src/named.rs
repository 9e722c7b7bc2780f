//! One name per value: the finite enums of wellclear (shapes, standards,
//! switching policies, …) each give every value one fixed name, which their
//! `Display` prints, their `FromStr` parses, files store (with the `serde`
//! feature) and the command line accepts.

use std::fmt;

/// A text that names no value of an enum, or names it with invalid
/// parameters.
///
/// ```
/// use wellclear_core::assessment::AvoidanceShape;
/// let e = "cube".parse::<AvoidanceShape>().unwrap_err();
/// assert_eq!(e.to_string(), "invalid avoidance shape \"cube\": expected ellipsoid or sphere");
/// ```
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
#[error("invalid {kind} {value:?}: {reason}")]
pub struct ParseNameError {
    /// What was being parsed, in words (`"avoidance shape"`).
    pub kind: &'static str,
    /// The rejected text.
    pub value: String,
    /// Why, naming the accepted values.
    pub reason: String,
}

impl ParseNameError {
    /// `value` is not one of `names`.
    pub fn unknown<'a>(
        kind: &'static str,
        value: &str,
        names: impl IntoIterator<Item = &'a str>,
    ) -> Self {
        Self {
            kind,
            value: value.to_owned(),
            reason: format!("expected {}", one_of(names)),
        }
    }
}

/// `a`, `a or b`, `a, b or c`.
pub fn one_of<'a>(names: impl IntoIterator<Item = &'a str>) -> String {
    let names: Vec<&str> = names.into_iter().collect();
    match names.split_last() {
        None => String::new(),
        Some((last, [])) => (*last).to_owned(),
        Some((last, rest)) => format!("{} or {last}", rest.join(", ")),
    }
}

/// An enum with finitely many values, each with one fixed name.
///
/// `ALL[v.index()] == v` for every value `v`, so the values number the slots
/// of an [`EnumMap`](crate::enum_map::EnumMap).
pub trait Named: Copy + Eq + fmt::Debug + 'static {
    /// What the values are, in words, for messages (`"avoidance shape"`).
    const KIND: &'static str;
    /// Every value, in the order of reports and maps.
    const ALL: &'static [Self];

    /// The value's name.
    fn name(self) -> &'static str;

    /// The value's position in [`Self::ALL`].
    fn index(self) -> usize;

    /// The value named `name` (exactly as [`Self::name`] gives it).
    fn from_name(name: &str) -> Result<Self, ParseNameError> {
        Self::ALL
            .iter()
            .copied()
            .find(|value| value.name() == name)
            .ok_or_else(|| {
                ParseNameError::unknown(Self::KIND, name, Self::ALL.iter().map(|v| v.name()))
            })
    }
}

/// `Display` (the name), `FromStr` ([`Named::from_name`]) and, with the
/// `serde` feature of the crate that invokes it, (de)serialization as the
/// name, for a [`Named`] enum (of this crate or of a crate above it, which
/// then needs a `serde` feature and dependency of its own).
#[macro_export]
macro_rules! name_traits {
    ($type:ty) => {
        impl ::std::fmt::Display for $type {
            fn fmt(&self, f: &mut ::std::fmt::Formatter<'_>) -> ::std::fmt::Result {
                f.write_str($crate::named::Named::name(*self))
            }
        }

        impl ::std::str::FromStr for $type {
            type Err = $crate::named::ParseNameError;

            fn from_str(text: &str) -> Result<Self, Self::Err> {
                <$type as $crate::named::Named>::from_name(text)
            }
        }

        #[cfg(feature = "serde")]
        impl ::serde::Serialize for $type {
            fn serialize<S: ::serde::Serializer>(&self, serializer: S) -> Result<S::Ok, S::Error> {
                serializer.serialize_str($crate::named::Named::name(*self))
            }
        }

        #[cfg(feature = "serde")]
        impl<'de> ::serde::Deserialize<'de> for $type {
            fn deserialize<D: ::serde::Deserializer<'de>>(
                deserializer: D,
            ) -> Result<Self, D::Error> {
                $crate::named::deserialize_from_str(deserializer)
            }
        }
    };
}
pub use crate::name_traits;

/// Deserializes a value of `T` from a string by `T::from_str`: how the
/// enums of wellclear are read from files. For `Deserialize` impls of types
/// outside this crate that are written as their `Display` text.
#[cfg(feature = "serde")]
pub fn deserialize_from_str<'de, T, D>(deserializer: D) -> Result<T, D::Error>
where
    T: std::str::FromStr<Err: fmt::Display>,
    D: serde::Deserializer<'de>,
{
    struct Text<T>(std::marker::PhantomData<T>);

    impl<T: std::str::FromStr<Err: fmt::Display>> serde::de::Visitor<'_> for Text<T> {
        type Value = T;

        fn expecting(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
            f.write_str("a string")
        }

        fn visit_str<E: serde::de::Error>(self, text: &str) -> Result<T, E> {
            text.parse().map_err(E::custom)
        }
    }

    deserializer.deserialize_str(Text(std::marker::PhantomData))
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;

    /// Names are unique, `ALL` is indexed by `index`, and `Display` and
    /// `FromStr` round-trip every value.
    pub(crate) fn check_names<T>()
    where
        T: Named + fmt::Display + std::str::FromStr<Err = ParseNameError>,
    {
        for (i, value) in T::ALL.iter().enumerate() {
            assert_eq!(value.index(), i, "{value:?}");
            assert_eq!(value.to_string(), value.name());
            assert_eq!(value.name().parse::<T>(), Ok(*value));
            assert_eq!(
                T::ALL.iter().filter(|v| v.name() == value.name()).count(),
                1,
                "{} is not unique",
                value.name()
            );
        }
        let error = "no such name".parse::<T>().unwrap_err();
        assert_eq!(error.kind, T::KIND);
        for value in T::ALL {
            assert!(error.reason.contains(value.name()), "{error}");
        }
    }

    #[test]
    fn one_of_lists_in_words() {
        assert_eq!(one_of(["a"]), "a");
        assert_eq!(one_of(["a", "b"]), "a or b");
        assert_eq!(one_of(["a", "b", "c"]), "a, b or c");
    }
}
