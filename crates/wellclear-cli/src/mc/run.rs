//! `wellclear mc`: generated or replayed encounters, whole or one shard.
//!
//! Everything the user gave is checked before anything is written: the
//! configuration, every encounter of a replayed set, the shard, the thread
//! count, and that the outputs can be written. Files appear whole at the
//! end, so a run that fails leaves nothing half-written.

use std::ops::Range;
use std::path::Path;

use anyhow::Context;
use wellclear_io::OutputFolder;
use wellclear_io::mc::{EncounterSetWriter, load_encounters};
use wellclear_mc::runner::{Encounters, RunError, generate_range, run_range};
use wellclear_mc::{Encounter, McConfig, SourceName};

use super::outputs::{Ending, Fold, finish};
use super::{McArgs, bad, check_trajectories, configure, inspect, mc_error, parse_shard};
use crate::progress::Progress;

/// Most worker threads.
const MAX_THREADS: usize = 1024;

/// Reads a replayed set (`-`: stdin), checking every encounter against
/// `config` (whose number of encounters and model become the set's).
pub(super) fn replay_set(path: &Path, config: &mut McConfig) -> anyhow::Result<Vec<Encounter>> {
    let set = load_encounters(path, |e| {
        if e.index == 0 {
            config.model = e.model;
        }
        config.check_encounter(e)
    })?;
    config.encounters = set.len() as u64;
    config.model = set.first().map_or(SourceName::Geometric, |e| e.model);
    Ok(set)
}

fn thread_pool(threads: Option<usize>) -> anyhow::Result<rayon::ThreadPool> {
    let mut builder = rayon::ThreadPoolBuilder::new();
    if let Some(threads) = threads {
        if !(1..=MAX_THREADS).contains(&threads) {
            return Err(bad(format!(
                "--threads {threads}: must be in [1, {MAX_THREADS}]"
            )));
        }
        builder = builder.num_threads(threads);
    }
    builder.build().context("starting the thread pool")
}

fn run_error(error: RunError<wellclear_io::OutputError>) -> anyhow::Error {
    match error {
        RunError::Mc(e) => mc_error(e),
        RunError::Sink(e) => e.into(),
    }
}

/// `wellclear mc`.
pub fn run(args: &McArgs) -> anyhow::Result<()> {
    let (config, replayed) = configure_run(args)?;
    let source = config.source().map_err(mc_error)?;
    let encounters = match &replayed {
        Some(set) => Encounters::Given(set),
        None => Encounters::Generated(&source),
    };
    if !args.inspect.is_empty() {
        let dir = args
            .out
            .as_deref()
            .ok_or_else(|| bad("--inspect needs --out"))?;
        return inspect::inspect(
            &config,
            encounters,
            &args.inspect,
            dir,
            args.trajectory.trajectory_every,
        );
    }
    let shard = match &args.shard {
        Some(text) => Some(parse_shard(text, config.encounters)?),
        None => None,
    };
    let range = shard.map_or(0..config.encounters, |s| s.range(config.encounters));
    let pool = thread_pool(args.threads)?;
    // The outputs, checked before the run: nothing is written on bad input.
    let mut set_writer = create_set_writer(args)?;
    let folder = prepare_folder(args, &config, encounters, &range)?;
    let mut fold = Fold::new(&config, folder.as_ref())?;
    // Chunks bound the memory and keep the files in index order.
    let chunk = 256 * pool.current_num_threads() as u64;
    if let Some(writer) = &mut set_writer {
        write_set(&pool, &config, encounters, range.clone(), chunk, writer)?;
    }
    fly_range(&pool, &config, encounters, range, chunk, &mut fold)?;
    if let Some(writer) = set_writer {
        writer.commit()?;
    }
    let ending = Ending {
        config: &config,
        encounters,
        replayed: replayed.is_some(),
        shard,
        json: args.json,
        trajectory_every: args.trajectory.trajectory_every,
    };
    finish(fold, folder, &ending)?;
    Ok(())
}

/// The validated configuration and the replayed set, if any: a replayed
/// set gives the number of encounters and their model, so the
/// configuration is validated again after reading it.
fn configure_run(args: &McArgs) -> anyhow::Result<(McConfig, Option<Vec<Encounter>>)> {
    let mut config = configure(args)?;
    config.validate().map_err(mc_error)?;
    let replayed = match &args.replay {
        Some(path) => {
            let set = replay_set(path, &mut config)?;
            config.validate().map_err(mc_error)?;
            Some(set)
        }
        None => None,
    };
    Ok((config, replayed))
}

/// The `--save-encounters` file, created before the run so that a path
/// that cannot be written is refused before anything runs.
fn create_set_writer(args: &McArgs) -> anyhow::Result<Option<EncounterSetWriter>> {
    Ok(match &args.save_encounters {
        Some(path) => Some(
            EncounterSetWriter::create(path).map_err(|e| bad(format!("--save-encounters {e}")))?,
        ),
        None => None,
    })
}

/// The `--out` folder, prepared once the trajectories it will hold are
/// known to fit.
fn prepare_folder(
    args: &McArgs,
    config: &McConfig,
    encounters: Encounters<'_>,
    range: &Range<u64>,
) -> anyhow::Result<Option<OutputFolder>> {
    Ok(match &args.out {
        Some(dir) => {
            // The worst encounter's trajectory is written at the end.
            check_trajectories(
                config,
                encounters,
                range.clone(),
                args.trajectory.trajectory_every,
            )?;
            Some(crate::outputs::prepare_out_dir(dir)?)
        }
        None => None,
    })
}

/// Writes the encounters of `range` to the set, generated without flying
/// them.
fn write_set(
    pool: &rayon::ThreadPool,
    config: &McConfig,
    encounters: Encounters<'_>,
    range: Range<u64>,
    chunk: u64,
    writer: &mut EncounterSetWriter,
) -> anyhow::Result<()> {
    let bar = Progress::new(
        range.end - range.start,
        "encounters",
        "writing the encounter set",
    )?;
    pool.install(|| {
        generate_range(
            config,
            encounters,
            range,
            chunk,
            |set| writer.write(set),
            &|| bar.inc(),
        )
    })
    .map_err(run_error)?;
    bar.finish();
    Ok(())
}

/// Flies the encounters of `range`, folding their outcomes in index order.
fn fly_range(
    pool: &rayon::ThreadPool,
    config: &McConfig,
    encounters: Encounters<'_>,
    range: Range<u64>,
    chunk: u64,
    fold: &mut Fold,
) -> anyhow::Result<()> {
    let bar = Progress::new(range.end - range.start, "encounters", "encounters")?;
    pool.install(|| {
        run_range(
            config,
            encounters,
            range,
            chunk,
            |outcomes| fold.add(outcomes),
            &|| bar.inc(),
        )
    })
    .map_err(run_error)?;
    bar.finish();
    Ok(())
}
