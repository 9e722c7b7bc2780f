//! A value per variant of a [`Named`] enum, in an array: results per
//! standard ([`PerStandard`](crate::volume::PerStandard)), per sector, …
//! Adding a variant adds a slot everywhere; nothing is written out by hand.

use std::fmt;
use std::marker::PhantomData;
use std::ops::{Index, IndexMut};

use crate::named::Named;

/// One `T` per value of `K`, stored in `K::ALL` order (`N = K::ALL.len()`,
/// checked at compile time). Indexing is an array access.
///
/// With the `serde` feature it is (de)serialized as a map from each key's
/// name to its value, every key present exactly once.
///
/// ```
/// use wellclear_core::volume::{PerStandard, Standard};
/// let mut events = PerStandard::from_fn(|_| 0u32);
/// events[Standard::Do365] += 1;
/// let names: Vec<String> = events.iter().map(|(s, n)| format!("{s}={n}")).collect();
/// assert_eq!(names, ["nmac=0", "astm-f3442=0", "do365=1"]);
/// ```
#[derive(Clone, Copy, PartialEq, Eq, Hash)]
pub struct EnumMap<K, T, const N: usize> {
    values: [T; N],
    keys: PhantomData<K>,
}

impl<K: Named, T, const N: usize> EnumMap<K, T, N> {
    const SIZE_MATCHES: () = assert!(K::ALL.len() == N, "N must be K::ALL.len()");

    /// The map holding `value(k)` for every key `k`.
    pub fn from_fn(mut value: impl FnMut(K) -> T) -> Self {
        let () = Self::SIZE_MATCHES;
        Self {
            values: std::array::from_fn(|i| value(K::ALL[i])),
            keys: PhantomData,
        }
    }

    /// Every key with its value, in `K::ALL` order.
    pub fn iter(&self) -> impl ExactSizeIterator<Item = (K, &T)> {
        K::ALL.iter().copied().zip(self.values.iter())
    }

    /// Every key with its value, mutable.
    pub fn iter_mut(&mut self) -> impl ExactSizeIterator<Item = (K, &mut T)> {
        K::ALL.iter().copied().zip(self.values.iter_mut())
    }

    /// The values, in `K::ALL` order.
    pub fn values(&self) -> &[T; N] {
        &self.values
    }

    /// The map of `f(key, value)`.
    pub fn map<U>(&self, mut f: impl FnMut(K, &T) -> U) -> EnumMap<K, U, N> {
        EnumMap::from_fn(|key| f(key, &self[key]))
    }
}

impl<K: Named, T, const N: usize> Index<K> for EnumMap<K, T, N> {
    type Output = T;

    #[inline(always)]
    fn index(&self, key: K) -> &T {
        &self.values[key.index()]
    }
}

impl<K: Named, T, const N: usize> IndexMut<K> for EnumMap<K, T, N> {
    #[inline(always)]
    fn index_mut(&mut self, key: K) -> &mut T {
        &mut self.values[key.index()]
    }
}

impl<K: Named, T: Default, const N: usize> Default for EnumMap<K, T, N> {
    fn default() -> Self {
        Self::from_fn(|_| T::default())
    }
}

impl<K: Named, T: fmt::Debug, const N: usize> fmt::Debug for EnumMap<K, T, N> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_map()
            .entries(self.iter().map(|(k, v)| (k.name(), v)))
            .finish()
    }
}

#[cfg(feature = "serde")]
impl<K: Named, T: serde::Serialize, const N: usize> serde::Serialize for EnumMap<K, T, N> {
    fn serialize<S: serde::Serializer>(&self, serializer: S) -> Result<S::Ok, S::Error> {
        use serde::ser::SerializeMap;
        let mut map = serializer.serialize_map(Some(N))?;
        for (key, value) in self.iter() {
            map.serialize_entry(key.name(), value)?;
        }
        map.end()
    }
}

#[cfg(feature = "serde")]
impl<'de, K: Named, T: serde::Deserialize<'de>, const N: usize> serde::Deserialize<'de>
    for EnumMap<K, T, N>
{
    fn deserialize<D: serde::Deserializer<'de>>(deserializer: D) -> Result<Self, D::Error> {
        struct Entries<K, T, const N: usize>(PhantomData<(K, T)>);

        impl<'de, K: Named, T: serde::Deserialize<'de>, const N: usize> serde::de::Visitor<'de>
            for Entries<K, T, N>
        {
            type Value = EnumMap<K, T, N>;

            fn expecting(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
                write!(f, "a map with one entry per {}", K::KIND)
            }

            fn visit_map<A: serde::de::MapAccess<'de>>(
                self,
                mut access: A,
            ) -> Result<Self::Value, A::Error> {
                use serde::de::Error;
                let mut slots: [Option<T>; N] = std::array::from_fn(|_| None);
                while let Some(name) = access.next_key::<String>()? {
                    let key = K::from_name(&name).map_err(A::Error::custom)?;
                    if slots[key.index()].is_some() {
                        return Err(A::Error::custom(format!(
                            "{} {name:?} appears twice",
                            K::KIND
                        )));
                    }
                    slots[key.index()] = Some(access.next_value()?);
                }
                let mut values = Vec::with_capacity(N);
                for (key, slot) in K::ALL.iter().zip(slots) {
                    match slot {
                        Some(value) => values.push(value),
                        None => {
                            return Err(A::Error::custom(format!(
                                "missing {} {:?}",
                                K::KIND,
                                key.name()
                            )));
                        }
                    }
                }
                let values = <[T; N]>::try_from(values)
                    .map_err(|_| A::Error::custom("wrong number of entries"))?;
                Ok(EnumMap {
                    values,
                    keys: PhantomData,
                })
            }
        }

        deserializer.deserialize_map(Entries::<K, T, N>(PhantomData))
    }
}

#[cfg(test)]
mod tests {
    use crate::named::Named;
    use crate::volume::{PerStandard, Standard};

    #[test]
    fn indexes_iterates_and_maps_in_all_order() {
        let mut map = PerStandard::from_fn(|s| s.name().len());
        assert_eq!(map[Standard::AstmF3442], 10);
        map[Standard::Nmac] += 1;
        assert_eq!(map.values(), &[5, 10, 5]);
        let doubled = map.map(|_, n| n * 2);
        let pairs: Vec<(Standard, usize)> = doubled.iter().map(|(s, n)| (s, *n)).collect();
        assert_eq!(
            pairs,
            [
                (Standard::Nmac, 10),
                (Standard::AstmF3442, 20),
                (Standard::Do365, 10)
            ]
        );
        for (_, n) in map.iter_mut() {
            *n = 0;
        }
        assert_eq!(map, PerStandard::default());
        assert_eq!(
            format!("{map:?}"),
            "{\"nmac\": 0, \"astm-f3442\": 0, \"do365\": 0}"
        );
    }

    #[cfg(feature = "serde")]
    #[test]
    fn serializes_as_a_map_keyed_by_name() {
        let map = PerStandard::from_fn(|s| s.index() as u32);
        let json = serde_json::to_string(&map).unwrap();
        assert_eq!(json, r#"{"nmac":0,"astm-f3442":1,"do365":2}"#);
        let back: PerStandard<u32> =
            serde_json::from_str(r#"{"do365":2,"nmac":0,"astm-f3442":1}"#).unwrap();
        assert_eq!(back, map);
        let missing = serde_json::from_str::<PerStandard<u32>>(r#"{"nmac":0,"do365":2}"#);
        assert!(
            missing
                .unwrap_err()
                .to_string()
                .contains("missing standard \"astm-f3442\"")
        );
        let twice = serde_json::from_str::<PerStandard<u32>>(r#"{"nmac":0,"nmac":1}"#);
        assert!(twice.unwrap_err().to_string().contains("appears twice"));
        let unknown = serde_json::from_str::<PerStandard<u32>>(r#"{"nmax":0}"#);
        assert!(
            unknown
                .unwrap_err()
                .to_string()
                .contains("invalid standard \"nmax\"")
        );
    }
}
