//! The MIT Lincoln Laboratory uncorrelated encounter models: parsing the
//! parameter files and sampling intruder trajectories from their dynamic
//! Bayesian networks (see `models/FORMAT.md`).
//!
//! Sampling follows the reference tools: the initial network in topological
//! order, then 1 s transitions of the three rates (airspeed rate, vertical
//! rate, turn rate) given their parents; continuous values are drawn
//! uniformly inside their bin when the bin changes, redrawn inside it with the
//! variable's resample rate, and are exactly 0 in the bin that straddles zero.
//! The discrete states G, A, L and v keep their initial bins in the
//! transitions (the transition network has no t+1 node for them); the
//! trajectory integrates the continuous airspeed, its rate, the vertical rate
//! and the turn rate.
//!
//! **Conditioning.** Every second's rates are drawn given the *current*
//! (time t) rates, as the network defines them and as MIT LL's releases up
//! to 1.3 do. MIT LL's MATLAB `dbn_sample` from release 1.4.0 on computes the
//! parent column once, from the initial state, for every transition of the
//! uncorrelated models (its fast path); that is not the model's definition
//! and is deliberately not followed.
//!
//! **Columns without counts.** Some parent configurations have no data (e.g.
//! 1361 of the 3920 vertical-rate transition columns of the fixed-wing
//! model). A transition drawn from such a column keeps the rate's bin at time
//! t (it *holds*): holding is what the data do almost always (a rate keeps
//! its bin with probability 0.977–0.995 per second in the non-empty columns)
//! and, measured over 10⁴ tracks per model, leaves the affected tracks as
//! smooth as the others, where a uniform draw made them flicker between
//! random bins and MIT LL's first bin (its `select_random` of an all-zero
//! column) jumps to the extreme bin (−2 kt/s, −2000 ft/min, −8 °/s); the
//! numbers are in `models/FORMAT.md`. An initial-network column without
//! counts, having no previous bin, takes the first bin as MIT LL's tools do;
//! the embedded files never reach one (the probability is exactly 0, see
//! [`Network::empty_column_probability`]).
//!
//! **Rejection.** [`EncounterModel::sample_bounded_track`] redraws tracks
//! whose airspeed or altitude leaves [`TrackBounds`] (MIT LL's
//! `UncorEncounterModel.track` does the same); [`EncounterModel::sample_track`]
//! is one unconditioned draw.

use nalgebra::{Point3, Vector3};
use rand::Rng;
use wellclear_core::{Named, ParseNameError};

use crate::uniform;

/// Knots to m/s.
pub const KT_MPS: f64 = 1852.0 / 3600.0;
/// Feet per minute to m/s.
pub const FPM_MPS: f64 = 0.3048 / 60.0;
/// Feet to metres.
pub const FT_M: f64 = 0.3048;

/// A model file that cannot be accepted.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
#[error("{origin}: {section}: {reason}")]
pub struct ModelError {
    /// File name.
    pub origin: String,
    /// Section (`# name`) or `file`.
    pub section: String,
    /// Why.
    pub reason: String,
}

/// One Bayesian network (initial or transition).
#[derive(Clone, Debug, PartialEq)]
pub struct Network {
    /// Variable labels.
    pub labels: Vec<String>,
    /// Parents of each variable, ascending.
    pub parents: Vec<Vec<usize>>,
    /// Number of bins of each variable.
    pub bins: Vec<usize>,
    /// Counts of each variable with counts: `bins[i] × q_i`, column-major
    /// (one column per parent configuration). Empty for variables without a
    /// table (the time-t variables of the transition network).
    pub counts: Vec<Vec<f64>>,
    /// A topological order of the variables that have tables.
    pub order: Vec<usize>,
}

impl Network {
    /// Column of variable `i`'s table for the current bins of its parents:
    /// `Σ b_k Π_{l<k} r_{p_l}` (0-based; first parent fastest).
    fn column(&self, i: usize, state: &[usize]) -> usize {
        let mut column = 0;
        let mut stride = 1;
        for &p in &self.parents[i] {
            column += state[p] * stride;
            stride *= self.bins[p];
        }
        column
    }

    /// Draws variable `i`'s bin given `state` (its parents must be set).
    /// A column without counts draws nothing: it gives `hold` (a transition
    /// keeps the rate's bin at time t) or, without one (the initial network),
    /// the first bin, as MIT LL's `select_random` does (see the module docs).
    fn draw<R: Rng + ?Sized>(
        &self,
        i: usize,
        state: &[usize],
        hold: Option<usize>,
        rng: &mut R,
    ) -> usize {
        let r = self.bins[i];
        let start = self.column(i, state) * r;
        let column = &self.counts[i][start..start + r];
        let total: f64 = column.iter().sum();
        if !(total > 0.0) {
            return hold.unwrap_or(0);
        }
        let mut u = uniform(rng) * total;
        for (bin, &count) in column.iter().enumerate() {
            if u < count {
                return bin;
            }
            u -= count;
        }
        // Rounding left u at the very top: the last non-empty bin.
        column.iter().rposition(|c| *c > 0.0).unwrap_or(r - 1)
    }

    /// Probability of each bin of variable `i` marginalised over its
    /// ancestors (exact, by enumeration); for tests and reports.
    pub fn marginal(&self, i: usize) -> Vec<f64> {
        let mut state = vec![0usize; self.bins.len()];
        let mut result = vec![0.0; self.bins[i]];
        let ancestors: Vec<usize> = self.order.iter().copied().take_while(|&v| v != i).collect();
        self.enumerate(&ancestors, 0, 1.0, &mut state, i, &mut result);
        result
    }

    fn enumerate(
        &self,
        ancestors: &[usize],
        depth: usize,
        weight: f64,
        state: &mut Vec<usize>,
        target: usize,
        result: &mut [f64],
    ) {
        if weight == 0.0 {
            return;
        }
        if depth == ancestors.len() {
            let p = self.conditional(target, state);
            for (bin, q) in p.iter().enumerate() {
                result[bin] += weight * q;
            }
            return;
        }
        let v = ancestors[depth];
        let p = self.conditional(v, state);
        for (bin, q) in p.iter().enumerate() {
            state[v] = bin;
            self.enumerate(ancestors, depth + 1, weight * q, state, target, result);
        }
    }

    fn conditional(&self, i: usize, state: &[usize]) -> Vec<f64> {
        let r = self.bins[i];
        let start = self.column(i, state) * r;
        let column = &self.counts[i][start..start + r];
        let total: f64 = column.iter().sum();
        if total > 0.0 {
            column.iter().map(|c| c / total).collect()
        } else {
            // The initial network's rule for a column without counts.
            let mut first = vec![0.0; r];
            first[0] = 1.0;
            first
        }
    }

    /// Probability that drawing the variables in topological order meets a
    /// column without counts (exact, by enumeration over the reachable
    /// states); for tests and reports of the initial network.
    pub fn empty_column_probability(&self) -> f64 {
        let mut state = vec![0usize; self.bins.len()];
        self.empty_mass(0, 1.0, &mut state)
    }

    fn empty_mass(&self, depth: usize, weight: f64, state: &mut Vec<usize>) -> f64 {
        let Some(&i) = self.order.get(depth) else {
            return 0.0;
        };
        let r = self.bins[i];
        let start = self.column(i, state) * r;
        let column = &self.counts[i][start..start + r];
        let total: f64 = column.iter().sum();
        if !(total > 0.0) {
            return weight;
        }
        let mut mass = 0.0;
        for (bin, &count) in column.iter().enumerate() {
            if count > 0.0 {
                state[i] = bin;
                mass += self.empty_mass(depth + 1, weight * count / total, state);
            }
        }
        mass
    }
}

/// Which model file.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum ModelKind {
    /// Fixed-wing single-engine, VFR (1200 code), OpenSky-trained, v1.2.
    Fwse,
    /// Rotorcraft, VFR, OpenSky-trained, v1.2.
    Rotorcraft,
    /// The classic radar-trained 1200-code model, v2.1.
    Code1200,
}

impl Named for ModelKind {
    const KIND: &'static str = "encounter model";
    const ALL: &'static [Self] = &[Self::Fwse, Self::Rotorcraft, Self::Code1200];

    /// Command-line and file name: `fwse`, `rotorcraft`, `1200code`.
    fn name(self) -> &'static str {
        match self {
            ModelKind::Fwse => "fwse",
            ModelKind::Rotorcraft => "rotorcraft",
            ModelKind::Code1200 => "1200code",
        }
    }

    fn index(self) -> usize {
        self as usize
    }
}

impl std::fmt::Display for ModelKind {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

impl std::str::FromStr for ModelKind {
    type Err = ParseNameError;

    fn from_str(text: &str) -> Result<Self, Self::Err> {
        Self::from_name(text)
    }
}

impl ModelKind {
    /// The parameter file's name.
    pub fn file_name(self) -> &'static str {
        match self {
            ModelKind::Fwse => "uncor_1200only_fwse_v1p2.txt",
            ModelKind::Rotorcraft => "uncor_1200only_rotorcraft_v1p2.txt",
            ModelKind::Code1200 => "uncor_1200code_v2p1.txt",
        }
    }

    /// The parameter file, embedded in the binary (BSD-2-Clause, see
    /// `models/LICENSE` and `models/DISTRIBUTION.md`).
    pub fn embedded_text(self) -> &'static str {
        match self {
            ModelKind::Fwse => include_str!("../models/uncor_1200only_fwse_v1p2.txt"),
            ModelKind::Rotorcraft => include_str!("../models/uncor_1200only_rotorcraft_v1p2.txt"),
            ModelKind::Code1200 => include_str!("../models/uncor_1200code_v2p1.txt"),
        }
    }
}

/// Index of the variables in both networks.
pub mod var {
    /// Geographic domain.
    pub const G: usize = 0;
    /// Airspace class.
    pub const A: usize = 1;
    /// Altitude layer, ft AGL.
    pub const L: usize = 2;
    /// Airspeed, kt.
    pub const V: usize = 3;
    /// Airspeed rate, kt/s.
    pub const V_DOT: usize = 4;
    /// Vertical rate, ft/min.
    pub const H_DOT: usize = 5;
    /// Turn rate, deg/s.
    pub const PSI_DOT: usize = 6;
    /// Offset of the t+1 rate variables in the transition network.
    pub const NEXT: usize = 3;
}

/// A parsed uncorrelated encounter model.
#[derive(Clone, Debug, PartialEq)]
pub struct EncounterModel {
    /// The initial network (7 variables).
    pub initial: Network,
    /// The transition network (10 variables; tables for the last 3).
    pub transition: Network,
    /// Bin edges of each initial variable; `None` for discrete ones.
    pub boundaries: Vec<Option<Vec<f64>>>,
    /// Probability per second of redrawing each variable inside its bin.
    pub resample_rates: Vec<f64>,
}

/// A sampled intruder trajectory, 1 s apart, SI, NED, starting at the
/// origin with heading 0 (north).
#[derive(Clone, Debug, PartialEq)]
pub struct ModelTrack {
    /// Positions, m.
    pub positions_ned_m: Vec<Point3<f64>>,
    /// Velocities, m/s.
    pub velocities_ned_mps: Vec<Vector3<f64>>,
    /// Heading at each sample, rad from north, clockwise.
    pub headings_rad: Vec<f64>,
    /// Initial airspeed, kt.
    pub initial_airspeed_kt: f64,
    /// Initial altitude, ft AGL.
    pub initial_altitude_ft: f64,
    /// Airspeed at each sample, m/s (the integrated airspeed; the speed of
    /// the velocity unless the vertical rate exceeds it).
    pub airspeeds_mps: Vec<f64>,
}

impl ModelTrack {
    /// Altitude above ground at sample `k`, m: the sampled initial altitude
    /// plus the climb since (NED: up is −z).
    pub fn altitude_m(&self, k: usize) -> f64 {
        self.initial_altitude_ft * FT_M - self.positions_ned_m[k].z
    }

    /// Whether samples `0..=checked_s` (1 s apart; all samples if the track
    /// is shorter) keep airspeed and altitude inside `bounds`.
    pub fn stays_within(&self, bounds: &TrackBounds, checked_s: usize) -> bool {
        let end = checked_s.min(self.airspeeds_mps.len().saturating_sub(1));
        (0..=end).all(|k| {
            bounds.contains_airspeed(self.airspeeds_mps[k])
                && bounds.contains_altitude(self.altitude_m(k))
        })
    }
}

/// Airspeed and altitude a model track must keep to be accepted (closed
/// intervals, SI). The defaults are MIT LL's `UncorEncounterModel.track`
/// (release 2.1.0 on): see [`TrackBounds::mit_ll`].
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TrackBounds {
    /// Airspeed `[low, high]`, m/s.
    pub airspeed_mps: [f64; 2],
    /// Altitude above ground `[low, high]`, m.
    pub altitude_m: [f64; 2],
}

impl TrackBounds {
    /// MIT LL's bounds for `kind`, as its `UncorEncounterModel.track` rejects
    /// tracks (release 2.1.0 on).
    ///
    /// - Airspeed: from the upper edge of the bin holding the 1st percentile
    ///   of the model's initial airspeed to the upper edge of the bin holding
    ///   the 99th — MIT LL's `getDynamicLimits` rule, here on the
    ///   unconditioned marginal (MIT LL conditions it on the track's G, A and
    ///   L, which narrows the upper bound to 140–165 kt for 28 % of the
    ///   fixed-wing data; the fixed numbers are the ones MIT LL's CHANGELOG
    ///   2.1.0 lists: fixed-wing single-engine [60, 250] kt, rotorcraft
    ///   [30, 165] kt). The same rule gives [60, 250] kt for the 1200-code
    ///   model.
    /// - Altitude: the model's altitude-layer range (its first and last `L`
    ///   edges, where its data end): 50–5000 ft AGL for the OpenSky models,
    ///   500–12 500 ft for the 1200-code model.
    ///
    /// ```
    /// use wellclear_mc::model::{ModelKind, TrackBounds, KT_MPS, FT_M};
    /// let b = TrackBounds::mit_ll(ModelKind::Rotorcraft);
    /// assert_eq!(b.airspeed_mps, [30.0 * KT_MPS, 165.0 * KT_MPS]);
    /// assert_eq!(b.altitude_m, [50.0 * FT_M, 5000.0 * FT_M]);
    /// ```
    pub fn mit_ll(kind: ModelKind) -> Self {
        let (airspeed_kt, altitude_ft) = match kind {
            ModelKind::Fwse => ([60.0, 250.0], [50.0, 5000.0]),
            ModelKind::Rotorcraft => ([30.0, 165.0], [50.0, 5000.0]),
            ModelKind::Code1200 => ([60.0, 250.0], [500.0, 12_500.0]),
        };
        Self {
            airspeed_mps: airspeed_kt.map(|v| v * KT_MPS),
            altitude_m: altitude_ft.map(|h| h * FT_M),
        }
    }

    /// `airspeed_mps` lies within the airspeed bounds.
    pub fn contains_airspeed(&self, airspeed_mps: f64) -> bool {
        (self.airspeed_mps[0]..=self.airspeed_mps[1]).contains(&airspeed_mps)
    }

    /// `altitude_m` lies within the altitude bounds.
    pub fn contains_altitude(&self, altitude_m: f64) -> bool {
        (self.altitude_m[0]..=self.altitude_m[1]).contains(&altitude_m)
    }
}

/// Every attempt of [`EncounterModel::sample_bounded_track`] left the bounds.
#[derive(Clone, Copy, Debug, PartialEq, Eq, thiserror::Error)]
#[error("no sampled track kept the bounds in {attempts} attempts")]
pub struct TrackRejected {
    /// Tracks drawn and rejected.
    pub attempts: u32,
}

/// A track accepted by [`EncounterModel::sample_bounded_track`].
#[derive(Clone, Debug, PartialEq)]
pub struct BoundedTrack {
    /// The accepted track.
    pub track: ModelTrack,
    /// Tracks drawn and rejected before it.
    pub rejected: u32,
}

struct Sections<'a> {
    origin: &'a str,
    sections: Vec<(&'a str, Vec<&'a str>)>,
}

impl<'a> Sections<'a> {
    fn parse(text: &'a str, origin: &'a str) -> Self {
        let mut sections: Vec<(&str, Vec<&str>)> = Vec::new();
        for line in text.lines() {
            if let Some(name) = line.strip_prefix("# ") {
                sections.push((name.trim(), Vec::new()));
            } else if let Some((_, lines)) = sections.last_mut()
                && !line.trim().is_empty()
            {
                lines.push(line.trim());
            }
        }
        Self { origin, sections }
    }

    fn error(&self, section: &str, reason: impl Into<String>) -> ModelError {
        ModelError {
            origin: self.origin.to_owned(),
            section: section.to_owned(),
            reason: reason.into(),
        }
    }

    fn lines(&self, name: &str) -> Result<&[&'a str], ModelError> {
        self.sections
            .iter()
            .find(|(n, _)| *n == name)
            .map(|(_, l)| l.as_slice())
            .ok_or_else(|| self.error(name, "missing section"))
    }

    fn numbers(&self, name: &str, line: &str) -> Result<Vec<f64>, ModelError> {
        line.split_whitespace()
            .map(|t| {
                t.parse::<f64>()
                    .ok()
                    .filter(|v| v.is_finite())
                    .ok_or_else(|| self.error(name, format!("not a finite number: {t:?}")))
            })
            .collect()
    }

    fn all_numbers(&self, name: &str) -> Result<Vec<f64>, ModelError> {
        let mut out = Vec::new();
        for line in self.lines(name)? {
            out.extend(self.numbers(name, line)?);
        }
        Ok(out)
    }

    fn labels(&self, name: &str) -> Result<Vec<String>, ModelError> {
        let line = self.lines(name)?.join(" ");
        Ok(line
            .split(',')
            .map(|l| l.trim().trim_matches('"').to_owned())
            .filter(|l| !l.is_empty())
            .collect())
    }

    fn counts_as_usize(&self, name: &str, values: &[f64]) -> Result<Vec<usize>, ModelError> {
        values
            .iter()
            .map(|v| {
                (v.fract() == 0.0 && *v >= 1.0 && *v <= 1e6)
                    .then_some(*v as usize)
                    .ok_or_else(|| {
                        self.error(name, format!("bin count {v} is not a positive integer"))
                    })
            })
            .collect()
    }

    fn network(&self, suffix: &str, tables_from: usize) -> Result<Network, ModelError> {
        let labels = self.labels(&format!("labels_{suffix}"))?;
        let n = labels.len();
        let g_name = format!("G_{suffix}");
        let parents = self.parents(&g_name, n)?;
        let r_name = format!("r_{suffix}");
        let bins = self.counts_as_usize(&r_name, &self.all_numbers(&r_name)?)?;
        if bins.len() != n {
            return Err(self.error(
                &r_name,
                format!("{} bin counts for {n} variables", bins.len()),
            ));
        }
        let n_name = format!("N_{suffix}");
        let counts = self.count_tables(&n_name, &parents, &bins, tables_from)?;
        let order = topological_order(&parents, tables_from);
        if order.len() != n - tables_from {
            return Err(self.error(&g_name, "the graph has a cycle"));
        }
        Ok(Network {
            labels,
            parents,
            bins,
            counts,
            order,
        })
    }

    /// The parents of each of `n` variables, from the adjacency matrix of
    /// section `g_name` (entry `(i, j)` is 1 when `i` is a parent of `j`).
    fn parents(&self, g_name: &str, n: usize) -> Result<Vec<Vec<usize>>, ModelError> {
        let g_lines = self.lines(g_name)?;
        if g_lines.len() != n {
            return Err(self.error(g_name, format!("{} rows for {n} variables", g_lines.len())));
        }
        let mut parents = vec![Vec::new(); n];
        for (i, line) in g_lines.iter().enumerate() {
            let row = self.numbers(g_name, line)?;
            if row.len() != n {
                return Err(self.error(
                    g_name,
                    format!("row {} has {} entries, expected {n}", i + 1, row.len()),
                ));
            }
            for (j, entry) in row.iter().enumerate() {
                match *entry {
                    0.0 => {}
                    1.0 => parents[j].push(i),
                    other => {
                        return Err(self.error(g_name, format!("entry {other} is not 0 or 1")));
                    }
                }
            }
        }
        Ok(parents)
    }

    /// The count tables of section `n_name`, one per variable from
    /// `tables_from` on (the others' stay empty), each sized by the bins of
    /// the variable and of its parents; the section must hold exactly them.
    fn count_tables(
        &self,
        n_name: &str,
        parents: &[Vec<usize>],
        bins: &[usize],
        tables_from: usize,
    ) -> Result<Vec<Vec<f64>>, ModelError> {
        let raw = self.all_numbers(n_name)?;
        if raw.iter().any(|c| *c < 0.0) {
            return Err(self.error(n_name, "negative count"));
        }
        let mut counts = vec![Vec::new(); parents.len()];
        let mut offset = 0;
        for (i, table) in counts.iter_mut().enumerate().skip(tables_from) {
            let q: usize = parents[i].iter().map(|p| bins[*p]).product();
            let size = bins[i] * q;
            let end = offset + size;
            if end > raw.len() {
                return Err(self.error(
                    n_name,
                    format!("{} counts, fewer than the tables need", raw.len()),
                ));
            }
            *table = raw[offset..end].to_vec();
            offset = end;
        }
        if offset != raw.len() {
            return Err(self.error(
                n_name,
                format!("{} counts, the tables need {offset}", raw.len()),
            ));
        }
        Ok(counts)
    }
}

/// Topological order of the variables with tables (Kahn), those before
/// `tables_from` counting as placed: shorter than them when the graph has
/// a cycle.
fn topological_order(parents: &[Vec<usize>], tables_from: usize) -> Vec<usize> {
    let n = parents.len();
    let mut order = Vec::new();
    let mut placed = vec![false; n];
    for p in placed.iter_mut().take(tables_from) {
        *p = true;
    }
    loop {
        let next = (tables_from..n).find(|&i| !placed[i] && parents[i].iter().all(|p| placed[*p]));
        match next {
            Some(i) => {
                placed[i] = true;
                order.push(i);
            }
            None => break,
        }
    }
    order
}

impl EncounterModel {
    /// Parses a model parameter file; `origin` names it in errors.
    pub fn parse(text: &str, origin: &str) -> Result<Self, ModelError> {
        let sections = Sections::parse(text, origin);
        let initial = sections.network("initial", 0)?;
        let transition = sections.network("transition", 7)?;
        if initial.labels.len() != 7 || transition.labels.len() != 10 {
            return Err(sections.error(
                "labels",
                format!(
                    "expected 7 initial and 10 transition variables, found {} and {}",
                    initial.labels.len(),
                    transition.labels.len()
                ),
            ));
        }
        if transition.bins[..7] != initial.bins[..] || transition.bins[7..] != initial.bins[4..] {
            return Err(sections.error("r_transition", "bin counts disagree with r_initial"));
        }
        let mut boundaries = Vec::new();
        let boundary_lines = sections.lines("boundaries")?;
        if boundary_lines.len() != 7 {
            return Err(sections.error(
                "boundaries",
                format!("{} lines, expected 7", boundary_lines.len()),
            ));
        }
        for (i, line) in boundary_lines.iter().enumerate() {
            if line.trim() == "*" {
                boundaries.push(None);
                continue;
            }
            let edges = sections.numbers("boundaries", line)?;
            if edges.len() != initial.bins[i] + 1 || edges.windows(2).any(|w| !(w[0] < w[1])) {
                return Err(sections.error(
                    "boundaries",
                    format!(
                        "line {}: {} edges, expected {} increasing",
                        i + 1,
                        edges.len(),
                        initial.bins[i] + 1
                    ),
                ));
            }
            boundaries.push(Some(edges));
        }
        for i in [var::L, var::V, var::V_DOT, var::H_DOT, var::PSI_DOT] {
            if boundaries[i].is_none() {
                return Err(sections.error(
                    "boundaries",
                    format!("variable {} must be continuous", i + 1),
                ));
            }
        }
        let resample_rates = sections.all_numbers("resample_rates")?;
        if resample_rates.len() != 7 || resample_rates.iter().any(|r| !(0.0..=1.0).contains(r)) {
            return Err(sections.error("resample_rates", "expected 7 probabilities in [0, 1]"));
        }
        Ok(Self {
            initial,
            transition,
            boundaries,
            resample_rates,
        })
    }

    /// The embedded model of `kind`.
    pub fn embedded(kind: ModelKind) -> Result<Self, ModelError> {
        Self::parse(kind.embedded_text(), kind.file_name())
    }

    fn edges(&self, variable: usize) -> &[f64] {
        self.boundaries[variable].as_deref().unwrap_or(&[])
    }

    /// A continuous value in `bin` of `variable`: uniform between its edges,
    /// exactly 0 in the bin that straddles zero.
    fn dediscretize<R: Rng + ?Sized>(&self, variable: usize, bin: usize, rng: &mut R) -> f64 {
        let edges = self.edges(variable);
        let (lo, hi) = (edges[bin], edges[bin + 1]);
        if lo < 0.0 && hi > 0.0 {
            0.0
        } else {
            lo + (hi - lo) * uniform(rng)
        }
    }

    /// Samples the initial bins of the 7 variables.
    pub fn sample_initial_bins<R: Rng + ?Sized>(&self, rng: &mut R) -> [usize; 7] {
        let mut state = [0usize; 7];
        for &i in &self.initial.order {
            state[i] = self.initial.draw(i, &state, None, rng);
        }
        state
    }

    /// Samples a trajectory of `duration_s` seconds (`duration_s + 1`
    /// samples, 1 s apart), starting at the origin heading north: one
    /// unconditioned draw of the model (no rejection; the airspeed is held
    /// inside the model's airspeed range).
    pub fn sample_track<R: Rng + ?Sized>(&self, duration_s: usize, rng: &mut R) -> ModelTrack {
        let initial = self.sample_initial_bins(rng);
        let mut state = [0usize; 10];
        state[..7].copy_from_slice(&initial);
        let rates = [var::V_DOT, var::H_DOT, var::PSI_DOT];
        let mut rate_values = rates.map(|v| self.dediscretize(v, state[v], rng));
        let airspeed_edges = self.edges(var::V);
        let (v_min, v_max) = (airspeed_edges[0], airspeed_edges[airspeed_edges.len() - 1]);
        let initial_airspeed_kt = self.dediscretize(var::V, state[var::V], rng);
        let initial_altitude_ft = self.dediscretize(var::L, state[var::L], rng);

        let mut airspeed_kt = initial_airspeed_kt;
        let mut heading_rad: f64 = 0.0;
        let mut position = Point3::origin();
        let velocity = |airspeed_kt: f64, vertical_fpm: f64, heading: f64| {
            let speed = airspeed_kt * KT_MPS;
            let climb = vertical_fpm * FPM_MPS;
            let horizontal = (speed * speed - climb * climb).max(0.0).sqrt();
            Vector3::new(
                horizontal * heading.cos(),
                horizontal * heading.sin(),
                -climb,
            )
        };
        let mut track = ModelTrack {
            positions_ned_m: Vec::with_capacity(duration_s + 1),
            velocities_ned_mps: Vec::with_capacity(duration_s + 1),
            headings_rad: Vec::with_capacity(duration_s + 1),
            initial_airspeed_kt,
            initial_altitude_ft,
            airspeeds_mps: Vec::with_capacity(duration_s + 1),
        };
        let mut v = velocity(airspeed_kt, rate_values[1], heading_rad);
        for step in 0..=duration_s {
            track.positions_ned_m.push(position);
            track.velocities_ned_mps.push(v);
            track.headings_rad.push(heading_rad);
            track.airspeeds_mps.push(airspeed_kt * KT_MPS);
            if step == duration_s {
                break;
            }
            // Integrate the rates held over the second.
            airspeed_kt = (airspeed_kt + rate_values[0]).clamp(v_min, v_max);
            heading_rad += rate_values[2].to_radians();
            // Transition: draw the t+1 rates given their parents.
            for &i in &self.transition.order {
                // An empty column holds the rate's bin at time t.
                let hold = state[i - var::NEXT];
                state[i] = self.transition.draw(i, &state, Some(hold), rng);
            }
            for (k, &r) in rates.iter().enumerate() {
                let next = state[r + var::NEXT];
                // A new bin draws a new value; an unchanged one is redrawn
                // with the resample rate (no draw is spent on a new bin).
                if next != state[r] || uniform(rng) < self.resample_rates[r] {
                    rate_values[k] = self.dediscretize(r, next, rng);
                }
                state[r] = next;
            }
            let v_next = velocity(airspeed_kt, rate_values[1], heading_rad);
            position += (v + v_next) * 0.5;
            v = v_next;
        }
        track
    }

    /// Samples tracks of `duration_s` seconds until one keeps `bounds` over
    /// its first `checked_s` seconds, at most `max_attempts` tracks (MIT LL's
    /// rejection sampling, bounded). The attempts draw from `rng` one after
    /// the other, so a seeded `rng` gives the same track and count.
    ///
    /// ```
    /// use rand::SeedableRng;
    /// use wellclear_mc::model::{EncounterModel, ModelKind, TrackBounds};
    /// let model = EncounterModel::embedded(ModelKind::Fwse).unwrap();
    /// let bounds = TrackBounds::mit_ll(ModelKind::Fwse);
    /// let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
    /// let accepted = model.sample_bounded_track(420, 200, &bounds, 1000, &mut rng).unwrap();
    /// assert!(accepted.track.stays_within(&bounds, 200));
    /// assert_eq!(accepted.track.positions_ned_m.len(), 421);
    /// ```
    pub fn sample_bounded_track<R: Rng + ?Sized>(
        &self,
        duration_s: usize,
        checked_s: usize,
        bounds: &TrackBounds,
        max_attempts: u32,
        rng: &mut R,
    ) -> Result<BoundedTrack, TrackRejected> {
        for rejected in 0..max_attempts {
            let track = self.sample_track(duration_s, rng);
            if track.stays_within(bounds, checked_s) {
                return Ok(BoundedTrack { track, rejected });
            }
        }
        Err(TrackRejected {
            attempts: max_attempts,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;

    #[test]
    fn the_three_real_files_parse() {
        for kind in [ModelKind::Fwse, ModelKind::Rotorcraft, ModelKind::Code1200] {
            let m = EncounterModel::embedded(kind).unwrap();
            assert_eq!(m.initial.labels[3], "v");
            assert_eq!(m.transition.labels[9], "\\dot \\psi(t+1)");
            assert_eq!(m.initial.order.len(), 7);
            assert_eq!(m.transition.order, vec![7, 8, 9]);
            assert_eq!(m.boundaries[var::V].as_ref().unwrap()[8], 300.0);
            // v̇ and ḣ's parents in the transition network (row order of G).
            assert_eq!(m.transition.parents[8], vec![1, 2, 4, 5, 6]);
        }
        let fwse = EncounterModel::embedded(ModelKind::Fwse).unwrap();
        assert_eq!(fwse.initial.bins, vec![5, 4, 4, 8, 5, 7, 7]);
        assert_eq!(fwse.initial.counts[0][0], 504_656_544.0);
        assert!((fwse.resample_rates[6] - 0.116801).abs() < 1e-12);
    }

    #[test]
    fn malformed_files_are_clear_errors() {
        let text = ModelKind::Fwse.embedded_text();
        let cases = [
            (
                text.replacen("# resample_rates", "# resample_ratez", 1),
                "resample_rates: missing section",
            ),
            (
                text.replacen(
                    "5 4 4 8 5 7 7 \n# N_initial",
                    "5 4 4 8 5 7 \n# N_initial",
                    1,
                ),
                "r_initial: 6 bin counts",
            ),
            (
                text.replacen("-8 -6 -4.5", "-8 -6 -4.5 -5", 1),
                "boundaries: line 7",
            ),
            (
                text.replacen("504656544", "504656544 1", 1),
                "N_initial: 183146 counts, the tables need 183145",
            ),
            (
                text.replacen("504656544", "-3", 1),
                "N_initial: negative count",
            ),
            (
                text.replacen("504656544", "abc", 1),
                "N_initial: not a finite number: \"abc\"",
            ),
        ];
        for (bad, expected) in cases {
            let e = EncounterModel::parse(&bad, "m.txt")
                .unwrap_err()
                .to_string();
            assert!(e.starts_with("m.txt: "), "{e}");
            assert!(e.contains(expected), "{e} lacks {expected}");
        }
    }

    /// χ² critical values at p = 0.001 for 1–10 degrees of freedom.
    const CHI2_999: [f64; 10] = [
        10.83, 13.82, 16.27, 18.47, 20.52, 22.46, 24.32, 26.12, 27.88, 29.59,
    ];

    /// The unconditioned initial draw (no rejection: rejecting tracks
    /// conditions the marginal on the track staying within its bounds, by
    /// design).
    #[test]
    fn initial_airspeed_histogram_matches_the_model() {
        for kind in [ModelKind::Fwse, ModelKind::Rotorcraft, ModelKind::Code1200] {
            let m = EncounterModel::embedded(kind).unwrap();
            let expected = m.initial.marginal(var::V);
            assert!((expected.iter().sum::<f64>() - 1.0).abs() < 1e-9);
            let mut rng = ChaCha8Rng::seed_from_u64(2026);
            let n = 20_000;
            let mut observed = [0usize; 8];
            let edges = m.boundaries[var::V].clone().unwrap();
            for _ in 0..n {
                let track = m.sample_track(0, &mut rng);
                // Bin the dediscretized airspeed, as a user of the tracks sees it.
                let bin = edges
                    .windows(2)
                    .position(|w| track.initial_airspeed_kt < w[1])
                    .unwrap_or(7);
                observed[bin] += 1;
            }
            let mut chi2 = 0.0;
            let mut dof = 0usize;
            for (o, p) in observed.iter().zip(&expected) {
                let e = p * n as f64;
                if e >= 5.0 {
                    chi2 += (*o as f64 - e).powi(2) / e;
                    dof += 1;
                } else {
                    assert!(*o <= 40, "{kind:?}: {o} samples in a bin of expected {e}");
                }
            }
            assert!(
                chi2 < CHI2_999[dof - 2],
                "{kind:?}: chi2 {chi2} with {} dof",
                dof - 1
            );
        }
    }

    /// A two-variable network: `a` (2 bins) is the parent of `b` (3 bins),
    /// whose column for `a = 1` has no counts.
    fn network_with_an_empty_column() -> Network {
        Network {
            labels: vec!["a".into(), "b".into()],
            parents: vec![vec![], vec![0]],
            bins: vec![2, 3],
            counts: vec![vec![1.0, 3.0], vec![2.0, 5.0, 1.0, 0.0, 0.0, 0.0]],
            order: vec![0, 1],
        }
    }

    #[test]
    fn an_empty_column_holds_or_gives_the_first_bin_without_a_draw() {
        let n = network_with_an_empty_column();
        let mut rng = ChaCha8Rng::seed_from_u64(1);
        let reference = rng.clone();
        for _ in 0..100 {
            assert_eq!(n.draw(1, &[1, 0], None, &mut rng), 0);
            assert_eq!(n.draw(1, &[1, 0], Some(2), &mut rng), 2);
            assert_eq!(n.draw(1, &[1, 0], Some(1), &mut rng), 1);
        }
        // No random number is spent on an empty column.
        assert_eq!(rng, reference);
        // A column with counts is drawn from, whatever `hold` says.
        let drawn: Vec<usize> = (0..400)
            .map(|_| n.draw(1, &[0, 0], Some(2), &mut rng))
            .collect();
        for bin in 0..3 {
            assert!(drawn.contains(&bin));
        }
        // The marginal and the exact probability of meeting the empty column
        // follow the same rule: P(a = 1) = 3/4 goes to b's first bin.
        let marginal = n.marginal(1);
        let expected = [0.25 * 2.0 / 8.0 + 0.75, 0.25 * 5.0 / 8.0, 0.25 / 8.0];
        for (m, e) in marginal.iter().zip(expected) {
            assert!((m - e).abs() < 1e-12, "{marginal:?}");
        }
        assert!((n.empty_column_probability() - 0.75).abs() < 1e-12);
    }

    #[test]
    fn the_embedded_initial_networks_never_meet_an_empty_column() {
        // So the initial network's rule (first bin) never applies to them:
        // their tables hold the joint counts of one data set.
        for kind in [ModelKind::Fwse, ModelKind::Rotorcraft, ModelKind::Code1200] {
            let m = EncounterModel::embedded(kind).unwrap();
            let empty_columns = m.initial.counts[var::PSI_DOT]
                .chunks(m.initial.bins[var::PSI_DOT])
                .filter(|c| c.iter().all(|v| *v == 0.0))
                .count();
            assert!(empty_columns > 0, "{kind:?} has empty columns");
            assert_eq!(m.initial.empty_column_probability(), 0.0, "{kind:?}");
        }
    }

    /// The vertical-rate bin of each sample of `track` (its values lie
    /// inside their bins; the bin straddling zero gives exactly 0).
    fn vertical_rate_bins(m: &EncounterModel, track: &ModelTrack) -> Vec<usize> {
        let edges = m.boundaries[var::H_DOT].as_ref().unwrap();
        track
            .velocities_ned_mps
            .iter()
            .map(|v| {
                let climb_fpm = -v.z / FPM_MPS;
                edges
                    .windows(2)
                    .position(|w| climb_fpm < w[1])
                    .unwrap_or(edges.len() - 2)
            })
            .collect()
    }

    #[test]
    fn a_rate_without_transition_data_keeps_its_bin() {
        // Every vertical-rate transition column emptied: each track keeps
        // its initial vertical-rate bin (values are still redrawn inside it).
        let mut m = EncounterModel::embedded(ModelKind::Rotorcraft).unwrap();
        let h_next = var::H_DOT + var::NEXT;
        m.transition.counts[h_next]
            .iter_mut()
            .for_each(|c| *c = 0.0);
        let mut rng = ChaCha8Rng::seed_from_u64(4);
        let mut redrawn = 0;
        for _ in 0..300 {
            let track = m.sample_track(100, &mut rng);
            let bins = vertical_rate_bins(&m, &track);
            assert!(bins.iter().all(|b| *b == bins[0]), "{bins:?}");
            // Mostly level (the bin straddling zero, always exactly 0).
            redrawn += track
                .velocities_ned_mps
                .windows(2)
                .filter(|w| w[0].z != w[1].z)
                .count();
        }
        assert!(redrawn > 0, "values are redrawn inside the bin");
    }

    /// Longest run of consecutive seconds in which the vertical-rate bin
    /// changed.
    fn longest_run_of_bin_changes(bins: &[usize]) -> usize {
        let mut longest = 0;
        let mut run = 0;
        for w in bins.windows(2) {
            run = if w[0] != w[1] { run + 1 } else { 0 };
            longest = longest.max(run);
        }
        longest
    }

    #[test]
    fn rotorcraft_tracks_do_not_flicker_between_vertical_rate_bins() {
        // Regression: an empty transition column used to draw a uniform
        // bin, so the ~2 % of rotorcraft tracks that meet one changed their
        // vertical-rate bin every second for up to 14 s in a row
        // (+1500 → −1800 ft/min in one second). Tracks of the data change
        // it at most 3–4 s in a row (10⁴ tracks of 420 s).
        let m = EncounterModel::embedded(ModelKind::Rotorcraft).unwrap();
        let mut rng = ChaCha8Rng::seed_from_u64(2026);
        let longest = (0..1500)
            .map(|_| {
                longest_run_of_bin_changes(&vertical_rate_bins(&m, &m.sample_track(420, &mut rng)))
            })
            .max()
            .unwrap();
        assert!(
            longest <= 5,
            "{longest} consecutive vertical-rate bin changes"
        );
    }

    #[test]
    fn the_default_bounds_follow_mit_lls_rule() {
        // Airspeed: upper edges of the bins holding the 1st and 99th
        // percentiles of the initial airspeed; altitude: the layer range.
        for kind in [ModelKind::Fwse, ModelKind::Rotorcraft, ModelKind::Code1200] {
            let m = EncounterModel::embedded(kind).unwrap();
            let marginal = m.initial.marginal(var::V);
            let edges = m.boundaries[var::V].as_ref().unwrap();
            let percentile_bin = |q: f64| {
                let mut cumulative = 0.0;
                marginal
                    .iter()
                    .position(|p| {
                        cumulative += p;
                        cumulative >= q
                    })
                    .unwrap()
            };
            let airspeed_kt = [
                edges[percentile_bin(0.01) + 1],
                edges[percentile_bin(0.99) + 1],
            ];
            let layers = m.boundaries[var::L].as_ref().unwrap();
            let altitude_ft = [layers[0], layers[layers.len() - 1]];
            let b = TrackBounds::mit_ll(kind);
            assert_eq!(b.airspeed_mps, airspeed_kt.map(|v| v * KT_MPS), "{kind:?}");
            assert_eq!(b.altitude_m, altitude_ft.map(|h| h * FT_M), "{kind:?}");
        }
        // MIT LL's CHANGELOG 2.1.0: fixed-wing single-engine [60, 250] kt,
        // rotorcraft [30, 165] kt.
        assert_eq!(
            TrackBounds::mit_ll(ModelKind::Fwse).airspeed_mps,
            [60.0 * KT_MPS, 250.0 * KT_MPS]
        );
        assert_eq!(
            TrackBounds::mit_ll(ModelKind::Rotorcraft).airspeed_mps,
            [30.0 * KT_MPS, 165.0 * KT_MPS]
        );
    }

    #[test]
    fn bounded_sampling_redraws_from_the_same_stream_and_counts() {
        let m = EncounterModel::embedded(ModelKind::Fwse).unwrap();
        let bounds = TrackBounds::mit_ll(ModelKind::Fwse);
        let mut rejected_total = 0;
        for seed in 0..60 {
            let accepted = m
                .sample_bounded_track(
                    420,
                    200,
                    &bounds,
                    1000,
                    &mut ChaCha8Rng::seed_from_u64(seed),
                )
                .unwrap();
            assert!(accepted.track.stays_within(&bounds, 200));
            for k in 0..=200 {
                assert!(bounds.contains_airspeed(accepted.track.airspeeds_mps[k]));
                assert!(bounds.contains_altitude(accepted.track.altitude_m(k)));
            }
            // The same as drawing unconditioned tracks until one passes.
            let mut rng = ChaCha8Rng::seed_from_u64(seed);
            let mut rejected = 0;
            let track = loop {
                let t = m.sample_track(420, &mut rng);
                if t.stays_within(&bounds, 200) {
                    break t;
                }
                rejected += 1;
            };
            assert_eq!((accepted.rejected, &accepted.track), (rejected, &track));
            rejected_total += rejected;
        }
        // About 29 % of fixed-wing tracks leave the bounds within 200 s.
        assert!(rejected_total > 5, "{rejected_total} rejected");
    }

    #[test]
    fn tracks_leaving_their_bounds_are_caught() {
        let m = EncounterModel::embedded(ModelKind::Fwse).unwrap();
        let track = m.sample_track(50, &mut ChaCha8Rng::seed_from_u64(8));
        let altitude_m = track.initial_altitude_ft * FT_M;
        let airspeed_mps = track.airspeeds_mps[0];
        let wide = TrackBounds {
            airspeed_mps: [0.0, 1e3],
            altitude_m: [-1e5, 1e5],
        };
        assert!(track.stays_within(&wide, 50));
        // Bounds excluding the first sample's airspeed or altitude reject it.
        let slow = TrackBounds {
            airspeed_mps: [airspeed_mps + 1e-6, 1e3],
            ..wide
        };
        let low = TrackBounds {
            altitude_m: [-1e5, altitude_m - 1e-6],
            ..wide
        };
        assert!(!track.stays_within(&slow, 0) && !track.stays_within(&low, 0));
        // Only the checked span counts.
        let k = 30;
        let later = TrackBounds {
            altitude_m: [track.altitude_m(k) + 1e-6, 1e5],
            ..wide
        };
        let reached_later = (0..k).all(|i| later.contains_altitude(track.altitude_m(i)));
        if reached_later {
            assert!(track.stays_within(&later, k - 1) && !track.stays_within(&later, k));
        }
        assert!(
            track.stays_within(&wide, 10_000),
            "a longer span checks what exists"
        );
    }

    #[test]
    fn unreachable_bounds_are_a_typed_error() {
        let m = EncounterModel::embedded(ModelKind::Code1200).unwrap();
        let space = TrackBounds {
            airspeed_mps: [0.0, 200.0],
            altitude_m: [1e6, 2e6],
        };
        let e = m
            .sample_bounded_track(100, 100, &space, 7, &mut ChaCha8Rng::seed_from_u64(1))
            .unwrap_err();
        assert_eq!(e, TrackRejected { attempts: 7 });
        assert_eq!(
            e.to_string(),
            "no sampled track kept the bounds in 7 attempts"
        );
    }

    #[test]
    fn a_fixed_seed_gives_the_same_track() {
        let m = EncounterModel::embedded(ModelKind::Fwse).unwrap();
        let a = m.sample_track(200, &mut ChaCha8Rng::seed_from_u64(5));
        let b = m.sample_track(200, &mut ChaCha8Rng::seed_from_u64(5));
        let c = m.sample_track(200, &mut ChaCha8Rng::seed_from_u64(6));
        assert_eq!(a, b);
        assert_ne!(a, c);
        assert_eq!(a.positions_ned_m.len(), 201);
    }

    #[test]
    fn tracks_are_physical() {
        let m = EncounterModel::embedded(ModelKind::Fwse).unwrap();
        let mut rng = ChaCha8Rng::seed_from_u64(9);
        let mut turned = 0;
        for _ in 0..200 {
            let t = m.sample_track(120, &mut rng);
            for (k, v) in t.velocities_ned_mps.iter().enumerate() {
                assert!(v.norm() <= 300.0 * KT_MPS + 1e-9, "faster than the top bin");
                assert!(
                    v.z.abs() <= 2000.0 * FPM_MPS + 1e-9,
                    "climbs beyond the top bin"
                );
                if k > 0 {
                    let step = t.positions_ned_m[k] - t.positions_ned_m[k - 1];
                    let mean = (t.velocities_ned_mps[k] + t.velocities_ned_mps[k - 1]) * 0.5;
                    assert!((step - mean).norm() < 1e-9);
                }
            }
            if (t.headings_rad[120] - t.headings_rad[0]).abs() > 0.5 {
                turned += 1;
            }
        }
        assert!(
            turned > 10,
            "the model turns ({turned} of 200 turned by > 30°)"
        );
    }
}
