//! `wellclear mc merge DIR… --out DIR`: shard outputs into one run's.
//!
//! The shards must share one configuration and hold every encounter once
//! (each shard's `summary.json` says which shard it is, so a gap or a
//! repeat is named by shard); the output must not be one of them. Every row
//! is checked as it is read; the merged files appear only if all are good.

use std::path::{Path, PathBuf};

use wellclear_io::mc::{OutcomeReader, read_mc_summary};
use wellclear_mc::runner::Encounters;
use wellclear_mc::{McConfig, ShardPart, check_cover};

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
    for dir in dirs {
        let path = dir.join("summary.json");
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
                    dirs[0].display()
                )));
            }
            Some(_) => {}
        }
        replayed |= summary.replayed;
        parts.push(ShardPart {
            name: dir.display().to_string(),
            shard: summary.shard,
        });
    }
    let config = config.ok_or_else(|| bad("no shard folder given"))?;
    let order = check_cover(&parts, config.encounters).map_err(|e| bad(e.to_string()))?;
    let parts = order
        .into_iter()
        .map(|i| (dirs[i].clone(), parts[i].clone()))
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

/// `wellclear mc merge`.
pub fn merge(args: &MergeArgs) -> anyhow::Result<()> {
    let Shards {
        mut config,
        replayed,
        parts,
    } = read_shards(&args.dirs)?;
    check_out_is_new(&args.out, &args.dirs)?;
    let set = match (&args.replay, replayed) {
        (Some(path), _) => {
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
    let folder = crate::outputs::prepare_out_dir(&args.out)?;
    let mut fold = Fold::new(&config, Some(&folder))?;
    let bar = Progress::new(config.encounters, "encounters", "merging")?;
    for (dir, part) in &parts {
        let range = part
            .shard
            .map_or(0..config.encounters, |s| s.range(config.encounters));
        for outcome in OutcomeReader::open(&dir.join("encounters.csv"), &config, range)? {
            fold.add(std::slice::from_ref(&outcome?))?;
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
    };
    finish(fold, Some(folder), &ending)?;
    Ok(())
}
