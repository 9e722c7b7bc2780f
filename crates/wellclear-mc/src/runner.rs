//! The parallel loop: encounters generated or replayed, run in chunks in
//! parallel, handed on in index order.

use std::ops::Range;

use rayon::prelude::*;

use crate::config::{McConfig, McError, config_error};
use crate::encounter::{Encounter, EncounterError, IntruderSource, generate_encounter};
use crate::outcome::EncounterOutcome;
use crate::score::run_encounter;

/// The encounters of a run: generated from the configuration, or given (a
/// replayed set).
#[derive(Clone, Copy, Debug)]
pub enum Encounters<'a> {
    /// Generate encounter `i` from (seed, i).
    Generated(&'a IntruderSource),
    /// Replay these, indexed by position.
    Given(&'a [Encounter]),
}

impl Encounters<'_> {
    /// Encounter `index`.
    pub fn get(&self, config: &McConfig, index: u64) -> Result<Encounter, McError> {
        match self {
            Encounters::Generated(source) => generate_encounter(
                source,
                &config.geometry,
                &config.mission,
                config.seed,
                index,
            )
            .map(|encounter| Encounter {
                heading_deg: config.heading.heading_deg(config.seed, index),
                ..encounter
            })
            .map_err(|e| match e {
                EncounterError::Path(source) => McError::Path { index, source },
                // Unreachable bounds are the configuration's fault.
                EncounterError::Rejected(e) => config_error(
                    "track_bounds",
                    format!("encounter {index}: {e}; widen the bounds or raise max_attempts"),
                ),
            }),
            Encounters::Given(list) => usize::try_from(index)
                .ok()
                .and_then(|i| list.get(i))
                .cloned()
                .ok_or_else(|| {
                    config_error("encounters", format!("no encounter {index} in the set"))
                }),
        }
    }
}

/// Runs encounters `range` in parallel (rayon, on the current pool), in
/// chunks of `chunk` whose outcomes are handed to `sink` in index order, and
/// calls `progress` after each encounter. Memory stays bounded by one chunk
/// of outcomes.
pub fn run_range<E>(
    config: &McConfig,
    encounters: Encounters<'_>,
    range: Range<u64>,
    chunk: u64,
    sink: impl FnMut(&[EncounterOutcome]) -> Result<(), E>,
    progress: &(dyn Fn() + Sync),
) -> Result<(), RunError<E>> {
    in_chunks(
        range,
        chunk,
        |index| {
            encounters
                .get(config, index)
                .and_then(|e| run_encounter(config, &e))
        },
        sink,
        progress,
    )
}

/// Generates (or takes from the given set) encounters `range` as
/// [`run_range`] runs them: in parallel chunks handed to `sink` in index
/// order, calling `progress` after each. (An encounter set is written this
/// way without holding it whole.)
pub fn generate_range<E>(
    config: &McConfig,
    encounters: Encounters<'_>,
    range: Range<u64>,
    chunk: u64,
    sink: impl FnMut(&[Encounter]) -> Result<(), E>,
    progress: &(dyn Fn() + Sync),
) -> Result<(), RunError<E>> {
    in_chunks(
        range,
        chunk,
        |index| encounters.get(config, index),
        sink,
        progress,
    )
}

/// `make(i)` for every `i` of `range`, in parallel chunks of `chunk`, each
/// handed to `sink` in index order.
fn in_chunks<T: Send, E>(
    range: Range<u64>,
    chunk: u64,
    make: impl Fn(u64) -> Result<T, McError> + Sync,
    mut sink: impl FnMut(&[T]) -> Result<(), E>,
    progress: &(dyn Fn() + Sync),
) -> Result<(), RunError<E>> {
    let chunk = chunk.max(1);
    let mut start = range.start;
    while start < range.end {
        let end = start.saturating_add(chunk).min(range.end);
        // Collected whole, then checked in index order: rayon's
        // `collect::<Result<…>>` returns whichever error a thread met first,
        // and the message must not depend on the thread count.
        let results: Vec<Result<T, McError>> = (start..end)
            .into_par_iter()
            .map(|index| {
                let item = make(index);
                progress();
                item
            })
            .collect();
        let items = results
            .into_iter()
            .collect::<Result<Vec<T>, McError>>()
            .map_err(RunError::Mc)?;
        sink(&items).map_err(RunError::Sink)?;
        start = end;
    }
    Ok(())
}

/// An error of [`run_range`]: from the runs or from the sink.
#[derive(Debug, thiserror::Error)]
pub enum RunError<E> {
    /// A run failed.
    #[error(transparent)]
    Mc(McError),
    /// The sink failed.
    #[error("{0}")]
    Sink(E),
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::{config_error, small};

    #[test]
    fn chunked_parallel_runs_do_not_depend_on_threads_or_chunks() {
        let config = small();
        let source = config.source().unwrap();
        let collect = |threads: usize, chunk: u64| {
            let mut all = Vec::new();
            rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .unwrap()
                .install(|| {
                    run_range::<std::convert::Infallible>(
                        &config,
                        Encounters::Generated(&source),
                        0..config.encounters,
                        chunk,
                        |chunk| {
                            all.extend_from_slice(chunk);
                            Ok(())
                        },
                        &|| {},
                    )
                })
                .unwrap();
            all
        };
        let reference = collect(1, 100);
        assert_eq!(reference.len(), 12);
        assert!(
            reference
                .iter()
                .enumerate()
                .all(|(i, o)| o.index == i as u64)
        );
        assert_eq!(collect(2, 5), reference);
        assert_eq!(collect(2, 1), reference);
    }

    /// Regression: with several failing encounters in a chunk, the error
    /// reported was whichever a thread met first (encounter 6 on one run,
    /// 0 on the next); it is the lowest index's.
    #[test]
    fn the_first_failing_encounter_is_reported_whatever_the_threads() {
        let fail_from = |index: u64| -> Result<u64, McError> {
            if index >= 3 {
                Err(config_error("test", format!("encounter {index} failed")))
            } else {
                std::thread::sleep(std::time::Duration::from_millis(2));
                Ok(index)
            }
        };
        for threads in [1, 2, 4] {
            let error = rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .unwrap()
                .install(|| {
                    in_chunks::<u64, std::convert::Infallible>(
                        0..64,
                        64,
                        fail_from,
                        |_| Ok(()),
                        &|| {},
                    )
                })
                .unwrap_err();
            assert_eq!(
                error.to_string(),
                "test: encounter 3 failed",
                "{threads} threads"
            );
        }
    }
}
