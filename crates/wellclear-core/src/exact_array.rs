//! Fixed-size arrays read from files with their length checked (with the
//! `serde` feature).
//!
//! serde's own `[f64; N]` reads the first `N` elements of a longer array
//! and, through the toml crate, drops the rest without a word, so
//! `position_m = [0, 0, 0, 0]` would pass as `[0, 0, 0]`. Every
//! fixed-length array of a wellclear file is read with
//! `#[serde(deserialize_with = "wellclear_core::exact_array::deserialize")]`
//! (or `deserialize_optional` with `#[serde(default)]`), which refuses any
//! other length: "invalid length 4, expected 3 elements".
//!
//! ```
//! #[derive(Debug, serde::Deserialize)]
//! struct Point {
//!     #[serde(deserialize_with = "wellclear_core::exact_array::deserialize")]
//!     p: [f64; 3],
//! }
//! let ok: Point = serde_json::from_str(r#"{"p": [1, 2, 3]}"#).unwrap();
//! assert_eq!(ok.p, [1.0, 2.0, 3.0]);
//! let long = serde_json::from_str::<Point>(r#"{"p": [1, 2, 3, 4]}"#).unwrap_err();
//! assert!(long.to_string().starts_with("invalid length 4, expected 3 elements"));
//! let short = serde_json::from_str::<Point>(r#"{"p": [1, 2]}"#).unwrap_err();
//! assert!(short.to_string().starts_with("invalid length 2, expected 3 elements"));
//! ```

use serde::de::{Deserialize, Deserializer, Error, IgnoredAny, SeqAccess, Visitor};

struct Exact<T, const N: usize>(std::marker::PhantomData<T>);

impl<'de, T: Deserialize<'de> + Copy + Default, const N: usize> Visitor<'de> for Exact<T, N> {
    type Value = [T; N];

    fn expecting(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{N} elements")
    }

    fn visit_seq<A: SeqAccess<'de>>(self, mut seq: A) -> Result<[T; N], A::Error> {
        let mut values = [T::default(); N];
        for (count, value) in values.iter_mut().enumerate() {
            *value = seq
                .next_element::<T>()?
                .ok_or_else(|| A::Error::invalid_length(count, &self))?;
        }
        let mut count = N;
        while seq.next_element::<IgnoredAny>()?.is_some() {
            count += 1;
        }
        if count == N {
            Ok(values)
        } else {
            Err(A::Error::invalid_length(count, &self))
        }
    }
}

/// An array of exactly `N` elements; any other length is an error.
pub fn deserialize<'de, D, T, const N: usize>(deserializer: D) -> Result<[T; N], D::Error>
where
    D: Deserializer<'de>,
    T: Deserialize<'de> + Copy + Default,
{
    deserializer.deserialize_seq(Exact::<T, N>(std::marker::PhantomData))
}

/// An optional array of exactly `N` elements (with `#[serde(default)]`):
/// absent or `null` is `None`.
///
/// ```
/// #[derive(Debug, serde::Deserialize)]
/// struct Range {
///     #[serde(default, deserialize_with = "wellclear_core::exact_array::deserialize_optional")]
///     r: Option<[f64; 2]>,
/// }
/// let some: Range = serde_json::from_str(r#"{"r": [1, 2]}"#).unwrap();
/// assert_eq!(some.r, Some([1.0, 2.0]));
/// assert_eq!(serde_json::from_str::<Range>(r#"{"r": null}"#).unwrap().r, None);
/// assert_eq!(serde_json::from_str::<Range>("{}").unwrap().r, None);
/// assert!(serde_json::from_str::<Range>(r#"{"r": [1, 2, 3]}"#).is_err());
/// ```
pub fn deserialize_optional<'de, D, T, const N: usize>(
    deserializer: D,
) -> Result<Option<[T; N]>, D::Error>
where
    D: Deserializer<'de>,
    T: Deserialize<'de> + Copy + Default,
{
    deserializer.deserialize_option(Optional::<T, N>(std::marker::PhantomData))
}

struct Optional<T, const N: usize>(std::marker::PhantomData<T>);

impl<'de, T: Deserialize<'de> + Copy + Default, const N: usize> Visitor<'de> for Optional<T, N> {
    type Value = Option<[T; N]>;

    fn expecting(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{N} elements or null")
    }

    fn visit_none<E: Error>(self) -> Result<Self::Value, E> {
        Ok(None)
    }

    fn visit_unit<E: Error>(self) -> Result<Self::Value, E> {
        Ok(None)
    }

    fn visit_some<D: Deserializer<'de>>(self, deserializer: D) -> Result<Self::Value, D::Error> {
        deserialize(deserializer).map(Some)
    }
}
