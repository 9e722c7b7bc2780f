//! The reproduction table printed by `wellclear demo` and pasted in the
//! README.

use wellclear_sim::reproduction::ReproductionRow;

fn fmt_opt(value: Option<f64>, digits: usize) -> String {
    value.map_or_else(|| "-".to_owned(), |v| format!("{v:.digits$}"))
}

/// The table as GitHub-flavoured Markdown, one row per scenario and law.
///
/// ```
/// use wellclear_core::guidance::GuidanceLaw;
/// use wellclear_sim::reproduction::ReproductionRow;
/// let row = ReproductionRow {
///     scenario: "S".into(), guidance: GuidanceLaw::ProportionalNavigation, seeds: 20,
///     cost_mean: 17.2, cost_std: 3.1, cost_noise_free: 1.84, paper_cost: Some(26.211),
///     min_normalized_separation_noise_free: Some(1.01),
///     min_normalized_separation_noisy: Some(1.02),
///     max_arrival_error_m: Some(0.002), all_reached: true,
/// };
/// let table = wellclear_io::report::markdown_table(&[row]);
/// assert!(table.contains("| S | spn | 17.200 ± 3.100 | 1.840 | 26.211 |"));
/// ```
pub fn markdown_table(rows: &[ReproductionRow]) -> String {
    let mut out = String::from(
        "| scenario | guidance | cost, noisy (mean ± std) | cost, noise-free | paper's cost | min normalized separation (noise-free / worst noisy) | max arrival error [m] | all reached |\n\
         |---|---|---|---|---|---|---|---|\n",
    );
    for r in rows {
        out.push_str(&format!(
            "| {} | {} | {:.3} ± {:.3} | {:.3} | {} | {} / {} | {} | {} |\n",
            r.scenario,
            r.guidance,
            r.cost_mean,
            r.cost_std,
            r.cost_noise_free,
            fmt_opt(r.paper_cost, 3),
            fmt_opt(r.min_normalized_separation_noise_free, 4),
            fmt_opt(r.min_normalized_separation_noisy, 4),
            fmt_opt(r.max_arrival_error_m, 3),
            if r.all_reached { "yes" } else { "no" },
        ));
    }
    out
}
