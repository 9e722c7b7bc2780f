//! `wellclear mc merge DIR… --out DIR`: shard outputs into one run's.
//!
//! The shards must share one configuration and hold every encounter once
//! (each shard's `summary.json` says which shard it is, so a gap or a
//! repeat is named by shard); the output must not be one of them. Every row
//! is checked as it is read; the merged files appear only if all are good.

use std::path::{Path, PathBuf};

use wellclear_io::mc::{OutcomeReader, read_mc_summary};
use wellclear_mc::runner::Encounters;
use wellclear_mc::{Encounter, EncounterOutcome, McConfig, ShardPart, check_cover};

use super::outputs::{Ending, Fold, finish};
use super::run::replay_set;
use super::{MergeArgs, bad, mc_error};
use crate::progress::Progress;

/// The shards' common configuration, whether they replayed a set, and their
/// folders in the order of their encounters.
struct Shards {
    config: McConfig,
    replayed: bool,
    parts: Vec<(PathBuf, ShardPart)>,
}

fn read_shards(dirs: &[PathBuf]) -> anyhow::Result<Shards> {
    let mut config: Option<McConfig> = None;
    let mut replayed = false;
    let mut parts = Vec::new();
    let mut used: Vec<PathBuf> = Vec::new();
    // Folders a shard left without its summary (killed by a time limit
    // before its end): named with the shards they leave missing.
    let mut unfinished = Vec::new();
    for dir in dirs {
        let path = dir.join("summary.json");
        if dir.is_dir() && !path.exists() {
            unfinished.push(dir.display().to_string());
            continue;
        }
        let summary = read_mc_summary(&path)?;
        summary
            .config
            .validate()
            .map_err(|e| bad(format!("{}: config: {e}", path.display())))?;
        match &config {
            None => config = Some(summary.config.clone()),
            Some(c) if *c != summary.config => {
                return Err(bad(format!(
                    "{}: its configuration differs from {}",
                    dir.display(),
                    used[0].display()
                )));
            }
            Some(_) => {}
        }
        replayed |= summary.replayed;
        parts.push(ShardPart {
            name: dir.display().to_string(),
            shard: summary.shard,
        });
        used.push(dir.clone());
    }
    let unfinished_note = || {
        format!(
            "{} holds no summary.json (the shard did not finish: run it again)",
            unfinished.join(", ")
        )
    };
    let Some(config) = config else {
        return Err(bad(if unfinished.is_empty() {
            "no shard folder given".to_owned()
        } else {
            unfinished_note()
        }));
    };
    let order = match check_cover(&parts, config.encounters) {
        Ok(order) if unfinished.is_empty() => order,
        Ok(_) => return Err(bad(unfinished_note())),
        Err(e) if unfinished.is_empty() => return Err(bad(e.to_string())),
        Err(e) => return Err(bad(format!("{e}; {}", unfinished_note()))),
    };
    let parts = order
        .into_iter()
        .map(|i| (used[i].clone(), parts[i].clone()))
        .collect();
    Ok(Shards {
        config,
        replayed,
        parts,
    })
}

/// Refuses an output folder that is one of the inputs (it would overwrite
/// the shard's own files).
fn check_out_is_new(out: &Path, dirs: &[PathBuf]) -> anyhow::Result<()> {
    let Ok(out_canonical) = out.canonicalize() else {
        // It does not exist yet, so it is none of the inputs.
        return Ok(());
    };
    for dir in dirs {
        if dir.canonicalize().is_ok_and(|d| d == out_canonical) {
            return Err(bad(format!(
                "--out {}: is one of the inputs ({}); merge into another folder",
                out.display(),
                dir.display()
            )));
        }
    }
    Ok(())
}

/// Refuses a shard row whose sampled geometry is not that of the set's
/// encounter: the shards replayed another set (of the same size and
/// model), and the merged worst encounter would be one they never flew.
/// The CSV holds the numbers exactly, so they compare equal.
fn check_replayed(
    path: &Path,
    outcome: &EncounterOutcome,
    set: &[Encounter],
) -> anyhow::Result<()> {
    let given = usize::try_from(outcome.index).ok().and_then(|i| set.get(i));
    let same = given.is_some_and(|e| {
        e.cpa_time_s == outcome.cpa_time_s
            && e.hmd_m == outcome.hmd_m
            && e.vmd_m == outcome.vmd_m
            && e.approach_deg == outcome.approach_deg
            && e.intruder_speed_mps == outcome.intruder_speed_mps
    });
    if same {
        Ok(())
    } else {
        Err(bad(format!(
            "{}: encounter {}: its geometry differs from the --replay set's: the shards replayed another set",
            path.display(),
            outcome.index
        )))
    }
}

/// `wellclear mc merge`.
pub fn merge(args: &MergeArgs) -> anyhow::Result<()> {
    let Shards {
        mut config,
        replayed,
        parts,
    } = read_shards(&args.dirs)?;
    check_out_is_new(&args.out, &args.dirs)?;
    let set = match (&args.replay, replayed) {
        (Some(path), false) => {
            return Err(bad(format!(
                "--replay {}: the shards generated their encounters; pass --replay only for shards that replayed a set",
                path.display()
            )));
        }
        (Some(path), true) => {
            let shards_config = config.clone();
            let set = replay_set(path, &mut config)?;
            if config != shards_config {
                return Err(bad(format!(
                    "--replay {}: holds {} {} encounters, the shards ran {} {}",
                    path.display(),
                    config.encounters,
                    config.model,
                    shards_config.encounters,
                    shards_config.model
                )));
            }
            Some(set)
        }
        (None, true) => {
            return Err(bad(
                "the shards replayed an encounter set: pass it with --replay",
            ));
        }
        (None, false) => None,
    };
    let source = config.source().map_err(mc_error)?;
    let encounters = match &set {
        Some(s) => Encounters::Given(s),
        None => Encounters::Generated(&source),
    };
    let every = args.trajectory.trajectory_every;
    super::check_trajectories(&config, encounters, 0..config.encounters, every)?;
    let folder = crate::outputs::prepare_out_dir(&args.out)?;
    let mut fold = Fold::new(&config, Some(&folder))?;
    let bar = Progress::new(config.encounters, "encounters", "merging")?;
    for (dir, part) in &parts {
        let range = part
            .shard
            .map_or(0..config.encounters, |s| s.range(config.encounters));
        let path = dir.join("encounters.csv");
        for outcome in OutcomeReader::open(&path, &config, range)? {
            let outcome = outcome?;
            if let Some(set) = &set {
                check_replayed(&path, &outcome, set)?;
            }
            fold.add(std::slice::from_ref(&outcome))?;
            bar.inc();
        }
    }
    bar.finish();
    let ending = Ending {
        config: &config,
        encounters,
        replayed,
        shard: None,
        json: args.json,
        trajectory_every: every,
    };
    finish(fold, Some(folder), &ending)?;
    Ok(())
}
