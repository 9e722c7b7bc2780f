//! Shards: a run split into contiguous blocks of encounters, run apart (on a
//! cluster) and merged. Each shard's output records which shard it is, so a
//! merge can say which shards are missing, repeated or overlapping.

use std::ops::Range;

use serde::{Deserialize, Serialize};

/// Shard `index` of `count` (1-based): the `index`-th of `count` contiguous
/// blocks of a run's encounters. Written `K/N`.
///
/// ```
/// use wellclear_mc::Shard;
/// let shard: Shard = "2/8".parse().unwrap();
/// assert_eq!(shard.range(1000), 125..250);
/// assert_eq!(shard.to_string(), "2/8");
/// assert!("9/8".parse::<Shard>().is_err());
/// ```
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Shard {
    /// Which block, from 1.
    pub index: u64,
    /// Number of blocks.
    pub count: u64,
}

/// A `K/N` that is not a shard.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
#[error("{0}: expected K/N with 1 <= K <= N")]
pub struct ParseShardError(String);

impl std::str::FromStr for Shard {
    type Err = ParseShardError;

    fn from_str(text: &str) -> Result<Self, Self::Err> {
        let parsed = text
            .split_once('/')
            .and_then(|(k, n)| Some((k.trim().parse().ok()?, n.trim().parse().ok()?)));
        match parsed {
            Some((index, count)) if (1..=count).contains(&index) => Ok(Self { index, count }),
            _ => Err(ParseShardError(text.to_owned())),
        }
    }
}

impl std::fmt::Display for Shard {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}/{}", self.index, self.count)
    }
}

impl Shard {
    /// The encounters of this shard in a run of `encounters`: the half-open
    /// range `[(K − 1)·E/N, K·E/N)`. The shards of one `N` partition the run.
    pub fn range(self, encounters: u64) -> Range<u64> {
        let at = |k: u64| {
            let at = u128::from(k) * u128::from(encounters) / u128::from(self.count.max(1));
            // At most `encounters`, so it fits.
            u64::try_from(at).unwrap_or(encounters)
        };
        at(self.index - 1)..at(self.index)
    }
}

/// One input of a merge: its name (the folder) and the shard it holds
/// (`None`: the whole run).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct ShardPart {
    /// How messages name it.
    pub name: String,
    /// The shard it holds.
    pub shard: Option<Shard>,
}

impl ShardPart {
    fn range(&self, encounters: u64) -> Range<u64> {
        self.shard.map_or(0..encounters, |s| s.range(encounters))
    }

    fn describe(&self) -> String {
        match self.shard {
            Some(s) => format!("{} (shard {} of {})", self.name, s.index, s.count),
            None => format!("{} (the whole run)", self.name),
        }
    }
}

/// Why the parts of a merge do not make one run.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
pub enum CoverError {
    /// No part.
    #[error("no shard folder given")]
    Empty,
    /// Shards of one split are absent.
    #[error("{0}")]
    MissingShards(String),
    /// One shard is given twice.
    #[error("shard {index} of {count} is given twice: {first} and {second}")]
    Repeated {
        /// The shard.
        index: u64,
        /// Of how many.
        count: u64,
        /// The first folder holding it.
        first: String,
        /// The second.
        second: String,
    },
    /// Two parts hold the same encounters.
    #[error("{} in both {first} and {second}", are(.encounters, ""))]
    Overlap {
        /// The encounters in both.
        encounters: Range<u64>,
        /// One part.
        first: String,
        /// The other.
        second: String,
    },
    /// A part's shard is not one of a run of this size (`1 ≤ K ≤ N ≤`
    /// encounters): its record was edited or damaged.
    #[error(
        "{name}: shard {shard} is not a shard of a run of {encounters} encounters (1 <= K <= N <= encounters)"
    )]
    NotAShard {
        /// The part.
        name: String,
        /// Its shard.
        shard: Shard,
        /// The run's encounters.
        encounters: u64,
    },
    /// Encounters no part holds.
    #[error("{} missing", are(.encounters, &format!(" of {total}")))]
    MissingEncounters {
        /// The first gap.
        encounters: Range<u64>,
        /// The run's encounters.
        total: u64,
    },
}

/// `a–b` (inclusive) for a non-empty range, `a` for one element.
fn span(range: &Range<u64>) -> String {
    if range.end - range.start == 1 {
        range.start.to_string()
    } else {
        format!("{}–{}", range.start, range.end - 1)
    }
}

/// `encounters 2–3{of} are` or `encounter 2{of} is`.
fn are(range: &Range<u64>, of: &str) -> String {
    if range.end - range.start == 1 {
        format!("encounter {}{of} is", range.start)
    } else {
        format!("encounters {}{of} are", span(range))
    }
}

/// Checks that `parts` hold every encounter of a run of `encounters` exactly
/// once, and returns their positions in `parts` in the order of their
/// encounters. Shards of one
/// split are named by number ("shards 1, 3–8 of 8 are missing"); a mix of
/// splits by the encounters concerned.
///
/// ```
/// use wellclear_mc::{Shard, ShardPart, check_cover};
/// let part = |name: &str, index| ShardPart { name: name.into(), shard: Some(Shard { index, count: 8 }) };
/// let e = check_cover(&[part("b", 2)], 1000).unwrap_err();
/// assert_eq!(e.to_string(), "shards 1, 3–8 of 8 are missing");
/// let e = check_cover(&[part("b", 2), part("c", 2)], 1000).unwrap_err();
/// assert_eq!(e.to_string(), "shard 2 of 8 is given twice: b and c");
/// ```
pub fn check_cover(parts: &[ShardPart], encounters: u64) -> Result<Vec<usize>, CoverError> {
    if parts.is_empty() {
        return Err(CoverError::Empty);
    }
    for part in parts {
        if let Some(shard) = part.shard
            && !(1 <= shard.index && shard.index <= shard.count && shard.count <= encounters)
        {
            return Err(CoverError::NotAShard {
                name: part.name.clone(),
                shard,
                encounters,
            });
        }
    }
    let mut order: Vec<usize> = (0..parts.len()).collect();
    order.sort_by_key(|&i| {
        let range = parts[i].range(encounters);
        (range.start, range.end)
    });
    let sorted: Vec<&ShardPart> = order.iter().map(|&i| &parts[i]).collect();
    match one_split(parts) {
        Some(count) => check_split_cover(&sorted, count)?,
        None => check_encounter_cover(&sorted, encounters)?,
    }
    Ok(order)
}

/// Checks that `sorted` (in the order of their encounters), shards of one
/// split of `count`, hold each shard exactly once: what is wrong is named
/// by shard number.
fn check_split_cover(sorted: &[&ShardPart], count: u64) -> Result<(), CoverError> {
    for pair in sorted.windows(2) {
        if pair[0].shard == pair[1].shard {
            return Err(CoverError::Repeated {
                index: pair[0].shard.map_or(0, |s| s.index),
                count,
                first: pair[0].name.clone(),
                second: pair[1].name.clone(),
            });
        }
    }
    // The gaps between the shards present (sorted, distinct), as
    // ranges: never a list as long as `count`, which a file gives.
    let mut gaps: Vec<Range<u64>> = Vec::new();
    let mut next = 1;
    for part in sorted {
        let index = part.shard.map_or(next, |s| s.index);
        if index > next {
            gaps.push(next..index);
        }
        next = index + 1;
    }
    if next <= count {
        gaps.push(next..count + 1);
    }
    let missing: u64 = gaps.iter().map(|g| g.end - g.start).sum();
    let listed = gaps.iter().map(span).collect::<Vec<_>>().join(", ");
    match missing {
        0 => Ok(()),
        1 => Err(CoverError::MissingShards(format!(
            "shard {listed} of {count} is missing"
        ))),
        _ => Err(CoverError::MissingShards(format!(
            "shards {listed} of {count} are missing"
        ))),
    }
}

/// Checks that `sorted` (in the order of their encounters), a mix of
/// splits or whole runs, hold every encounter of a run of `encounters`
/// exactly once: what is wrong is named by the encounters concerned.
fn check_encounter_cover(sorted: &[&ShardPart], encounters: u64) -> Result<(), CoverError> {
    let mut covered = 0;
    let mut last: Option<&ShardPart> = None;
    for &part in sorted {
        let range = part.range(encounters);
        if range.is_empty() {
            continue;
        }
        if range.start < covered
            && let Some(previous) = last
        {
            return Err(CoverError::Overlap {
                encounters: range.start..covered.min(range.end),
                first: previous.describe(),
                second: part.describe(),
            });
        }
        if range.start > covered {
            return Err(CoverError::MissingEncounters {
                encounters: covered..range.start,
                total: encounters,
            });
        }
        covered = range.end;
        last = Some(part);
    }
    if covered < encounters {
        return Err(CoverError::MissingEncounters {
            encounters: covered..encounters,
            total: encounters,
        });
    }
    Ok(())
}

/// The shard count when every part is a shard of the same split.
fn one_split(parts: &[ShardPart]) -> Option<u64> {
    let count = parts.first()?.shard?.count;
    parts
        .iter()
        .all(|p| p.shard.is_some_and(|s| s.count == count))
        .then_some(count)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn part(name: &str, shard: &str) -> ShardPart {
        ShardPart {
            name: name.into(),
            shard: Some(shard.parse().unwrap()),
        }
    }

    #[test]
    fn shards_partition_the_encounters() {
        for (n, count) in [(1001, 7), (3, 3), (100_000_000, 64), (5, 1)] {
            let mut covered = Vec::new();
            for k in 1..=count {
                let shard = Shard { index: k, count };
                let range = shard.range(n);
                assert_eq!(range.start, covered.len() as u64);
                covered.extend(range);
            }
            assert_eq!(covered.len() as u64, n);
        }
        let huge = Shard {
            index: u64::MAX,
            count: u64::MAX,
        };
        assert_eq!(huge.range(10).end, 10);
        for bad in ["0/3", "4/3", "x", "1/0", "-1/3", "1/", "1/2/3"] {
            assert!(bad.parse::<Shard>().is_err(), "{bad}");
        }
        assert_eq!(" 2 / 5 ".parse(), Ok(Shard { index: 2, count: 5 }));
    }

    #[test]
    fn a_complete_split_in_any_order_is_returned_in_encounter_order() {
        let parts = [part("c", "3/3"), part("a", "1/3"), part("b", "2/3")];
        assert_eq!(check_cover(&parts, 10).unwrap(), [1, 2, 0]);
        let whole = ShardPart {
            name: "w".into(),
            shard: None,
        };
        assert_eq!(check_cover(&[whole], 10).unwrap(), [0]);
        // Different splits that still partition the run.
        let mixed = [part("h", "1/2"), part("q3", "3/4"), part("q4", "4/4")];
        assert!(check_cover(&mixed, 8).is_ok());
    }

    #[test]
    fn missing_repeated_and_overlapping_parts_are_named() {
        let message = |parts: &[ShardPart], n| check_cover(parts, n).unwrap_err().to_string();
        assert_eq!(
            message(&[part("b", "2/8")], 1000),
            "shards 1, 3–8 of 8 are missing"
        );
        assert_eq!(
            message(&[part("b", "2/8"), part("e", "5/8")], 1000),
            "shards 1, 3–4, 6–8 of 8 are missing"
        );
        let all_but_7: Vec<ShardPart> = (1..=8)
            .filter(|&k| k != 7)
            .map(|k| part(&k.to_string(), &format!("{k}/8")))
            .collect();
        assert_eq!(message(&all_but_7, 1000), "shard 7 of 8 is missing");
        assert_eq!(
            message(&[part("b", "2/2"), part("a", "1/2"), part("c", "2/2")], 10),
            "shard 2 of 2 is given twice: b and c"
        );
        assert_eq!(
            message(&[part("h", "1/2"), part("q", "2/4")], 8),
            "encounters 2–3 are in both h (shard 1 of 2) and q (shard 2 of 4)"
        );
        assert_eq!(
            message(&[part("h", "1/2"), part("q", "4/4")], 8),
            "encounters 4–5 of 8 are missing"
        );
        assert_eq!(
            message(&[part("q", "2/4"), part("q4", "4/4"), part("q3", "3/4")], 8),
            "shard 1 of 4 is missing"
        );
        let whole = ShardPart {
            name: "w".into(),
            shard: None,
        };
        assert_eq!(
            message(&[whole, part("q", "4/4")], 8),
            "encounters 6–7 are in both w (the whole run) and q (shard 4 of 4)"
        );
        assert_eq!(message(&[], 8), "no shard folder given");
        assert_eq!(
            message(&[part("a", "1/2"), part("b", "3/3")], 3),
            "encounter 1 of 3 is missing"
        );
        assert_eq!(
            message(&[part("a", "1/2"), part("b", "1/3")], 3),
            "encounter 0 is in both a (shard 1 of 2) and b (shard 1 of 3)"
        );
    }

    /// Regression (review of issue 7): a `summary.json` edited to shard
    /// 1 of 2⁶⁴ − 1 made the merge list every missing shard (out of
    /// memory), and shard 0 underflowed its range. Shards are checked
    /// against the run, and gaps are counted as ranges.
    #[test]
    fn shards_that_do_not_fit_the_run_are_refused() {
        let raw = |index, count| ShardPart {
            name: "x".into(),
            shard: Some(Shard { index, count }),
        };
        for (index, count) in [(1, u64::MAX), (0, 8), (9, 8), (1, 1001)] {
            let error = check_cover(&[raw(index, count)], 1000).unwrap_err();
            assert!(
                matches!(error, CoverError::NotAShard { .. }),
                "{index}/{count}: {error}"
            );
        }
        assert_eq!(
            check_cover(&[raw(3, 100_000_000)], 100_000_000)
                .unwrap_err()
                .to_string(),
            "shards 1–2, 4–100000000 of 100000000 are missing"
        );
    }
}
