//! `wellclear mc` and `wellclear mc merge`.

use std::path::{Path, PathBuf};

use anyhow::Context;
use wellclear_core::assessment::AvoidanceShape;
use wellclear_core::guidance::GuidanceLaw;
use wellclear_io::mc::{
    OutcomeWriter, load_mc_config, markdown_report, read_encounters, read_mc_summary,
    read_outcomes, run_labels, write_encounters, write_mc_plots, write_mc_summary,
};
use wellclear_mc::runner::{Encounters, run_range};
use wellclear_mc::{
    Accumulator, Encounter, EncounterOutcome, McConfig, McError, McSummary, SourceName,
};
use wellclear_sim::TrajectoryRecorder;

use crate::{BadInput, names};

/// Options of `wellclear mc`; each overrides the `--config` file.
#[derive(Debug, clap::Args)]
pub struct McArgs {
    /// A TOML file with the same settings (see docs/monte-carlo.md).
    #[arg(long, value_name = "FILE")]
    config: Option<PathBuf>,
    /// Number of encounters.
    #[arg(long)]
    encounters: Option<u64>,
    /// Intruder source.
    #[arg(long, value_parser = names::named::<SourceName>())]
    model: Option<SourceName>,
    /// Master seed.
    #[arg(long)]
    seed: Option<u64>,
    /// Guidance law.
    #[arg(long, value_parser = names::guidance_law())]
    guidance: Option<GuidanceLaw>,
    /// Avoidance shapes, comma-separated; each is flown on every encounter,
    /// the first is the primary result.
    #[arg(long, value_parser = names::named::<AvoidanceShape>(), value_delimiter = ',')]
    shape: Vec<AvoidanceShape>,
    /// Intruder safe distances X,Y,Z in m.
    #[arg(long, value_name = "X,Y,Z", value_delimiter = ',', num_args = 1)]
    safe_distance_m: Vec<f64>,
    /// Worker threads (default: all cores). Does not change the results.
    #[arg(long)]
    threads: Option<usize>,
    /// Output folder: encounters.csv, summary.json, report.md, plots.
    #[arg(long, value_name = "DIR")]
    out: Option<PathBuf>,
    /// Print summary.json on stdout instead of the report.
    #[arg(long)]
    json: bool,
    /// Run only shard K of N (1-based): a contiguous block of encounters.
    #[arg(long, value_name = "K/N")]
    shard: Option<String>,
    /// Also write the encounters run as JSON Lines, to share or replay.
    #[arg(long, value_name = "FILE")]
    save_encounters: Option<PathBuf>,
    /// Replay the encounters of a JSON Lines file instead of generating them.
    #[arg(long, value_name = "FILE")]
    replay: Option<PathBuf>,
    /// Only fly encounter INDEX (repeatable) and write each of its runs
    /// (trajectory, summary, plots) to `<out>/encounter-INDEX/<run>/`.
    #[arg(long, value_name = "INDEX", requires = "out")]
    inspect: Vec<u64>,
}

/// `wellclear mc merge`.
#[derive(Debug, clap::Args)]
pub struct MergeArgs {
    /// Shard output folders.
    #[arg(required = true)]
    dirs: Vec<PathBuf>,
    /// Output folder of the merged run.
    #[arg(long, value_name = "DIR")]
    out: PathBuf,
    /// The encounter set, when the shards replayed one.
    #[arg(long, value_name = "FILE")]
    replay: Option<PathBuf>,
    /// Print summary.json on stdout instead of the report.
    #[arg(long)]
    json: bool,
}

fn bad(message: impl Into<String>) -> anyhow::Error {
    BadInput(message.into()).into()
}

fn mc_error(error: McError) -> anyhow::Error {
    match error {
        McError::Config { .. } | McError::Path { .. } | McError::Model(_) => bad(error.to_string()),
        other => other.into(),
    }
}

/// Parses `K/N` into the half-open range of shard K.
fn shard_range(shard: &str, encounters: u64) -> anyhow::Result<std::ops::Range<u64>> {
    let parsed = shard
        .split_once('/')
        .and_then(|(k, n)| Some((k.trim().parse::<u64>().ok()?, n.trim().parse::<u64>().ok()?)));
    match parsed {
        Some((k, n)) if n >= 1 && (1..=n).contains(&k) => {
            let start = (k - 1) * encounters / n;
            let end = k * encounters / n;
            Ok(start..end)
        }
        _ => Err(bad(format!(
            "--shard {shard}: expected K/N with 1 <= K <= N"
        ))),
    }
}

fn configure(args: &McArgs) -> anyhow::Result<McConfig> {
    let mut config = match &args.config {
        Some(path) => load_mc_config(path)?,
        None => McConfig::default(),
    };
    if let Some(n) = args.encounters {
        config.encounters = n;
    }
    if let Some(model) = args.model {
        config.model = model;
    }
    if let Some(seed) = args.seed {
        config.seed = seed;
    }
    if let Some(guidance) = args.guidance {
        config.guidance = guidance;
    }
    if !args.shape.is_empty() {
        config.shapes = args.shape.clone();
    }
    if !args.safe_distance_m.is_empty() {
        let [x, y, z] = args.safe_distance_m[..] else {
            return Err(bad(format!(
                "--safe-distance-m: expected X,Y,Z (3 values), got {}",
                args.safe_distance_m.len()
            )));
        };
        config.safe_distance_m = [x, y, z];
    }
    Ok(config)
}

/// Everything collected while folding outcomes in index order.
struct Fold {
    accumulator: Accumulator,
    separations: Vec<Vec<f64>>,
    writer: Option<OutcomeWriter>,
}

impl Fold {
    fn new(config: &McConfig, out: Option<&Path>) -> anyhow::Result<Self> {
        let writer = match out {
            Some(dir) => {
                std::fs::create_dir_all(dir)
                    .with_context(|| format!("creating {}", dir.display()))?;
                Some(OutcomeWriter::create(&dir.join("encounters.csv"), config)?)
            }
            None => None,
        };
        Ok(Self {
            accumulator: Accumulator::new(&config.shapes),
            separations: vec![Vec::new(); config.shapes.len() + 1],
            writer,
        })
    }

    fn add(&mut self, outcomes: &[EncounterOutcome]) -> Result<(), wellclear_io::OutputError> {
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

/// Writes the summary, report, plots and the worst encounter, and prints.
fn finish(
    fold: Fold,
    config: &McConfig,
    encounters: Encounters<'_>,
    replayed: bool,
    out: Option<&Path>,
    json: bool,
) -> anyhow::Result<McSummary> {
    let mut summary = fold.accumulator.finish(config);
    summary.replayed = replayed;
    let report = markdown_report(&summary);
    if let Some(dir) = out {
        if let Some(w) = fold.writer {
            w.finish()?;
        }
        write_mc_summary(&dir.join("summary.json"), &summary)?;
        std::fs::write(dir.join("report.md"), &report)
            .with_context(|| format!("writing {}", dir.join("report.md").display()))?;
        write_mc_plots(dir, &summary, &run_labels(config), &fold.separations)?;
        if let Some(worst) = summary.worst_encounter {
            let encounter = encounters.get(config, worst.index).map_err(mc_error)?;
            let scenario = config
                .scenario(&encounter, config.shapes.first().copied())
                .map_err(mc_error)?;
            let mut recorder = TrajectoryRecorder::new();
            let run = wellclear_sim::run(&scenario, &mut recorder)?;
            wellclear_io::write_run_outputs(
                &dir.join("worst_encounter"),
                &scenario,
                &recorder.rows,
                &run,
            )?;
        }
    }
    if json {
        crate::out!("{}\n", serde_json::to_string_pretty(&summary)?)?;
    } else {
        crate::out!("{report}")?;
        if let Some(dir) = out {
            crate::out!("\noutputs written to {}\n", dir.display())?;
        }
    }
    Ok(summary)
}

fn replay_set(path: &Path, config: &mut McConfig) -> anyhow::Result<Vec<Encounter>> {
    let set = read_encounters(path)?;
    config.encounters = set.len() as u64;
    config.model = set.first().map_or(SourceName::Geometric, |e| e.model);
    Ok(set)
}

/// `wellclear mc`.
pub fn run(args: &McArgs) -> anyhow::Result<()> {
    let mut config = configure(args)?;
    let replayed = match &args.replay {
        Some(path) => Some(replay_set(path, &mut config)?),
        None => None,
    };
    config.validate().map_err(mc_error)?;
    let range = match &args.shard {
        Some(shard) => shard_range(shard, config.encounters)?,
        None => 0..config.encounters,
    };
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
        for &index in &args.inspect {
            if index >= config.encounters {
                return Err(bad(format!(
                    "--inspect {index}: there are {} encounters",
                    config.encounters
                )));
            }
            inspect(&config, encounters, index, dir)?;
        }
        return Ok(());
    }
    if let Some(path) = &args.save_encounters {
        let set: Vec<Encounter> = range
            .clone()
            .map(|i| encounters.get(&config, i))
            .collect::<Result<_, _>>()
            .map_err(mc_error)?;
        write_encounters(path, &set)?;
    }
    let pool = {
        let mut builder = rayon::ThreadPoolBuilder::new();
        if let Some(threads) = args.threads {
            if threads == 0 {
                return Err(bad("--threads must be at least 1"));
            }
            builder = builder.num_threads(threads);
        }
        builder.build().context("starting the thread pool")?
    };
    let bar = crate::progress::Progress::new(range.end - range.start, "encounters", "encounters")?;
    let mut fold = Fold::new(&config, args.out.as_deref())?;
    // Chunks bound the memory and keep the CSV in index order.
    let chunk = 256 * pool.current_num_threads() as u64;
    pool.install(|| {
        run_range(
            &config,
            encounters,
            range,
            chunk,
            |outcomes| fold.add(outcomes),
            &|| bar.inc(),
        )
    })
    .map_err(|e| match e {
        wellclear_mc::runner::RunError::Mc(e) => mc_error(e),
        wellclear_mc::runner::RunError::Sink(e) => e.into(),
    })?;
    bar.finish();
    finish(
        fold,
        &config,
        encounters,
        replayed.is_some(),
        args.out.as_deref(),
        args.json,
    )?;
    Ok(())
}

/// Writes every run of encounter `index`.
fn inspect(
    config: &McConfig,
    encounters: Encounters<'_>,
    index: u64,
    dir: &Path,
) -> anyhow::Result<()> {
    let encounter = encounters.get(config, index).map_err(mc_error)?;
    let shapes = std::iter::once(None).chain(config.shapes.iter().copied().map(Some));
    for (label, shape) in run_labels(config).into_iter().zip(shapes) {
        let scenario = config.scenario(&encounter, shape).map_err(mc_error)?;
        let mut recorder = TrajectoryRecorder::new();
        let run = wellclear_sim::run(&scenario, &mut recorder)?;
        let out = dir.join(format!("encounter-{index}")).join(&label);
        wellclear_io::write_run_outputs(&out, &scenario, &recorder.rows, &run)?;
        crate::out!(
            "encounter {index} {label}: cost {:.3}, min normalized separation {:.4}, reached {}, written to {}\n",
            run.cost,
            run.min_normalized_separation.unwrap_or(f64::INFINITY),
            run.reached_destination,
            out.display()
        )?;
    }
    Ok(())
}

/// `wellclear mc merge`.
pub fn merge(args: &MergeArgs) -> anyhow::Result<()> {
    let mut config: Option<McConfig> = None;
    let mut replayed = false;
    let mut outcomes: Vec<EncounterOutcome> = Vec::new();
    for dir in &args.dirs {
        let summary = read_mc_summary(&dir.join("summary.json"))?;
        match &config {
            None => config = Some(summary.config.clone()),
            Some(c) if *c != summary.config => {
                return Err(bad(format!(
                    "{}: its configuration differs from {}",
                    dir.display(),
                    args.dirs[0].display()
                )));
            }
            Some(_) => {}
        }
        replayed |= summary.replayed;
        read_outcomes(&dir.join("encounters.csv"), &summary.config, |o| {
            outcomes.push(o);
            Ok(())
        })?;
    }
    let mut config = config.ok_or_else(|| bad("no shard folder given"))?;
    outcomes.sort_by_key(|o| o.index);
    for (expected, o) in outcomes.iter().enumerate() {
        if o.index != expected as u64 {
            let problem = if o.index < expected as u64 {
                "appears twice"
            } else {
                "is missing"
            };
            let index = if o.index < expected as u64 {
                o.index
            } else {
                expected as u64
            };
            return Err(bad(format!(
                "encounter {index} {problem} across the shards"
            )));
        }
    }
    if outcomes.len() as u64 != config.encounters {
        return Err(bad(format!(
            "the shards hold {} of {} encounters",
            outcomes.len(),
            config.encounters
        )));
    }
    let set = match (&args.replay, replayed) {
        (Some(path), _) => Some(replay_set(path, &mut config)?),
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
    let mut fold = Fold::new(&config, Some(&args.out))?;
    fold.add(&outcomes)?;
    finish(
        fold,
        &config,
        encounters,
        replayed,
        Some(&args.out),
        args.json,
    )?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shards_partition_the_encounters() {
        let n = 1001;
        let mut covered = Vec::new();
        for k in 1..=7 {
            covered.extend(shard_range(&format!("{k}/7"), n).unwrap());
        }
        assert_eq!(covered, (0..n).collect::<Vec<_>>());
        assert!(shard_range("0/3", n).is_err());
        assert!(shard_range("4/3", n).is_err());
        assert!(shard_range("x", n).is_err());
    }
}
