//! What a run and a merge share: folding outcomes in index order, and the
//! outputs and report at the end.

use wellclear_io::OutputError;
use wellclear_io::OutputFolder;
use wellclear_io::mc::{
    OutcomeWriter, markdown_report, run_labels, write_mc_plots, write_mc_summary,
};
use wellclear_mc::runner::Encounters;
use wellclear_mc::{Accumulator, EncounterOutcome, McConfig, McSummary, Shard};

use super::mc_error;

/// Everything collected while folding outcomes in index order.
pub(super) struct Fold {
    accumulator: Accumulator,
    separations: Vec<Vec<f64>>,
    writer: Option<OutcomeWriter>,
}

impl Fold {
    /// An empty fold; with a folder, `encounters.csv` is streamed into it.
    pub(super) fn new(
        config: &McConfig,
        folder: Option<&OutputFolder>,
    ) -> Result<Self, OutputError> {
        let writer = match folder {
            Some(folder) => Some(OutcomeWriter::create(
                &folder.path().join("encounters.csv"),
                config,
            )?),
            None => None,
        };
        Ok(Self {
            accumulator: Accumulator::new(&config.shapes),
            separations: vec![Vec::new(); config.shapes.len() + 1],
            writer,
        })
    }

    /// Adds outcomes, the next in index order.
    pub(super) fn add(&mut self, outcomes: &[EncounterOutcome]) -> Result<(), OutputError> {
        for o in outcomes {
            self.accumulator.add(o);
            self.separations[0].push(o.unmitigated.min_normalized_separation);
            for (k, run) in o.mitigated.iter().enumerate() {
                self.separations[k + 1].push(run.outcome.min_normalized_separation);
            }
        }
        if let Some(w) = &mut self.writer {
            w.write(outcomes)?;
        }
        Ok(())
    }
}

/// How a run or merge ends.
pub(super) struct Ending<'a> {
    pub config: &'a McConfig,
    pub encounters: Encounters<'a>,
    pub replayed: bool,
    pub shard: Option<Shard>,
    pub json: bool,
    /// One trajectory row every this many steps.
    pub trajectory_every: u64,
}

/// The summary of `fold`; with a folder, writes `encounters.csv`,
/// `summary.json`, `report.md`, the plots and the worst encounter's run
/// (flown first, so a failure writes nothing); then prints the report or
/// the JSON summary.
pub(super) fn finish(
    fold: Fold,
    folder: Option<OutputFolder>,
    ending: &Ending<'_>,
) -> anyhow::Result<McSummary> {
    let config = ending.config;
    let mut summary = fold.accumulator.finish(config);
    summary.replayed = ending.replayed;
    summary.shard = ending.shard;
    let report = markdown_report(&summary);
    let written = match folder {
        Some(folder) => {
            let worst = match summary.worst_encounter {
                Some(worst) => {
                    let encounter = ending
                        .encounters
                        .get(config, worst.index)
                        .map_err(mc_error)?;
                    let scenario = config
                        .scenario(&encounter, config.shapes.first().copied())
                        .map_err(mc_error)?;
                    // Its trajectory's size was checked before the run
                    // (`check_trajectories`).
                    let origin = format!("worst encounter {}", worst.index);
                    let every = Some(ending.trajectory_every);
                    let flight = crate::outputs::fly(&scenario, &origin, every, false)?;
                    Some((scenario, flight))
                }
                None => None,
            };
            let dir = folder.path();
            if let Some(w) = fold.writer {
                w.finish()?;
            }
            write_mc_summary(&dir.join("summary.json"), &summary)?;
            wellclear_io::atomic::write_atomically(&dir.join("report.md"), report.as_bytes())?;
            write_mc_plots(dir, &summary, &run_labels(config), &fold.separations)?;
            if let Some((scenario, flight)) = worst {
                wellclear_io::write_run_outputs(
                    &dir.join("worst_encounter"),
                    &scenario,
                    &flight.rows,
                    &flight.summary,
                )?;
            }
            Some(folder.keep())
        }
        None => None,
    };
    if ending.json {
        crate::out!("{}\n", serde_json::to_string_pretty(&summary)?)?;
    } else {
        crate::out!("{report}")?;
        if let Some(dir) = written {
            crate::out!("\noutputs written to {}\n", dir.display())?;
        }
    }
    Ok(summary)
}
