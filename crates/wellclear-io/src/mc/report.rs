//! `report.md`: the side-by-side table of a Monte Carlo run.

use wellclear_core::Named;
use wellclear_core::assessment::SafeTime;
use wellclear_core::planner::Switching;
use wellclear_core::steering::{AvoidanceSpeed, Steering};
use wellclear_core::volume::Standard;
use wellclear_mc::{ConfigurationSummary, McSummary, RateSummary};

fn fmt_rate(r: &RateSummary) -> (String, String, String, String) {
    let ratio = r
        .ratio
        .map_or_else(|| "n/a".to_owned(), |v| format!("{v:.3}"));
    let ci = r.ci95.map_or_else(
        || "n/a".to_owned(),
        |[lo, hi]| format!("[{lo:.3}, {hi:.3}]"),
    );
    (
        format!("{:.4}", r.unmitigated),
        format!("{:.4}", r.mitigated),
        format!("{ratio} {ci}"),
        r.induced.to_string(),
    )
}

/// A markdown table header: the `leading` columns, then one per configuration.
fn push_table_header(out: &mut String, leading: &[&str], summary: &McSummary) {
    let shapes: Vec<&str> = summary
        .configurations
        .iter()
        .map(|k| k.shape.name())
        .collect();
    let columns = [leading, &shapes[..]].concat();
    out.push_str(&format!("| {} |\n", columns.join(" | ")));
    out.push_str(&format!("|{}\n", "---|".repeat(columns.len())));
}

/// The side-by-side report: unmitigated, then each configuration; then the
/// events by encounter geometry.
pub fn markdown_report(summary: &McSummary) -> String {
    let c = &summary.config;
    let mut out = format!(
        "Monte Carlo: {} encounters, model {}, seed {}, guidance {} at {} Hz, safe distances {:?} m, sensor {} Hz σ = {} m, {} bootstrap resamples.\n\n",
        summary.encounters,
        summary.model,
        summary.seed,
        c.guidance,
        c.rate_hz,
        c.intruder_safe_distance_m().unwrap_or(c.safe_distance_m),
        c.sensor.rate_hz,
        c.sensor.position_sigma_m,
        c.bootstrap_resamples
    );
    let wind = &c.wind.mean_ned_mps;
    out.push_str(&format!(
        "Ownship: {} vehicle, {} m/s for {} s, heading {}, wind [{}, {}, {}] m/s with gusts σ = {} m/s; unmitigated runs {}.\n\n",
        c.vehicle.model(),
        c.mission.speed_mps,
        c.mission.mission_time_s,
        match c.heading {
            wellclear_mc::heading::MissionHeading::Uniform => "uniform over the compass".to_owned(),
            fixed => format!("{fixed}°"),
        },
        wind.x,
        wind.y,
        wind.z,
        c.wind.gust_sigma_mps,
        if c.shadows_unmitigated() {
            "scored along the mitigated runs (exact for the double integrator in still air)"
        } else {
            "flown"
        }
    ));
    out.push_str(&format!(
        "Avoidance: steering {}, threat time {}, switching {}, arrival {}, t_safe {}, inflation {}, safe distances {}.\n\n",
        match (c.steering, c.avoidance_speed) {
            (Steering::Velocity, AvoidanceSpeed::WithinLimits) => {
                "velocity (at any speed within the vehicle's limits)".to_owned()
            }
            (Steering::Waypoint, AvoidanceSpeed::WithinLimits) => {
                "waypoint (avoidance speed within-limits unused: it applies to velocity steering)"
                    .to_owned()
            }
            (steering, AvoidanceSpeed::Cruise) => steering.to_string(),
        },
        c.threat_time,
        match c.switching {
            Switching::Hysteresis => format!("hysteresis (release margin {})", c.release_margin),
            other => other.to_string(),
        },
        c.arrival,
        match c.safe_time {
            SafeTime::Constant => format!("{} s", c.t_safe_s),
            SafeTime::Maneuver => format!(
                "from the maneuver ({} times its least time, at most {} s)",
                c.safe_time_factor, c.t_safe_s
            ),
        },
        c.inflation,
        match c.protect {
            None => "as given".to_owned(),
            Some(standard) => format!(
                "containing the {standard} cylinder (horizontal share {})",
                c.protect_horizontal_share
            ),
        }
    ));
    out.push_str(&track_rejection_line(summary));
    push_table_header(&mut out, &["metric", "unmitigated"], summary);
    let Some(first) = summary.configurations.first() else {
        return out;
    };
    push_metrics(&mut out, summary, first);
    out.push_str("\nBy encounter geometry (approach angle; event counts unmitigated → mitigated, ratio):\n\n");
    push_table_header(&mut out, &["geometry", "encounters", "event"], summary);
    push_sectors(&mut out, summary, first);
    out
}

/// The report's sentence on rejected model tracks (empty without rejection).
fn track_rejection_line(summary: &McSummary) -> String {
    let Some(b) = summary.track_bounds else {
        return String::new();
    };
    let draws = summary.rejected_tracks + summary.encounters;
    format!(
        "Model tracks: {} of {draws} drawn were rejected and redrawn ({:.2} %) for leaving airspeed [{:.1}, {:.1}] m/s or altitude [{:.1}, {:.1}] m during the flight.\n\n",
        summary.rejected_tracks,
        100.0 * summary.rejected_tracks as f64 / draws.max(1) as f64,
        b.airspeed_mps[0],
        b.airspeed_mps[1],
        b.altitude_m[0],
        b.altitude_m[1],
    )
}

/// The rows of the main table: each standard's event, then the maneuvers,
/// costs and arrivals.
fn push_metrics(out: &mut String, summary: &McSummary, first: &ConfigurationSummary) {
    // One row: a label, the unmitigated cell, then one cell per configuration.
    let mut row =
        |label: &str, unmitigated: &str, cell: &dyn Fn(&ConfigurationSummary) -> String| {
            out.push_str(&format!("| {label} | {unmitigated} |"));
            for k in &summary.configurations {
                out.push_str(&format!(" {} |", cell(k)));
            }
            out.push('\n');
        };
    for &standard in Standard::ALL {
        let event = standard.event();
        let rate = |k: &ConfigurationSummary| fmt_rate(&k.by_standard[standard]);
        row(&format!("P({event})"), &rate(first).0, &|k| rate(k).1);
        row(&format!("{event} risk ratio [95 % CI]"), "1", &|k| {
            rate(k).2
        });
        row(&format!("induced {event}"), "0", &|k| rate(k).3);
    }
    row("unnecessary-maneuver rate", "0", &|k| {
        k.unnecessary_maneuver_rate
            .map_or_else(|| "n/a".to_owned(), |r| format!("{r:.4}"))
    });
    row("maneuver rate", "0", &|k| format!("{:.4}", k.maneuver_rate));
    row("mean cost [m²/s³]", "0", &|k| {
        format!("{:.3}", k.mean_cost)
    });
    row("median cost [m²/s³]", "0", &|k| {
        format!("{:.3}", k.median_cost)
    });
    row("reached destination", "1", &|k| {
        format!("{:.4}", k.reached_rate)
    });
}

/// The rows of the geometry table: per sector and standard, the events
/// unmitigated → mitigated of each configuration.
fn push_sectors(out: &mut String, summary: &McSummary, first: &ConfigurationSummary) {
    for (sector, in_sector) in first.by_approach.iter() {
        for &standard in Standard::ALL {
            out.push_str(&format!(
                "| {sector} | {} | {} |",
                in_sector.encounters,
                standard.event()
            ));
            for k in &summary.configurations {
                let c = &k.by_approach[sector].by_standard[standard];
                let ratio = c
                    .ratio
                    .map_or_else(|| "n/a".to_owned(), |r| format!("{r:.3}"));
                out.push_str(&format!(" {} → {} ({ratio}) |", c.unmitigated, c.mitigated));
            }
            out.push('\n');
        }
    }
}
