//! Plausibility of ADS-B reports: whether a checked report
//! ([`super::report_from_adsb`]) could come from the aircraft its address
//! claims, before the tracker sees it.
//!
//! ADS-B is unauthenticated: anyone with a transmitter can place a target
//! anywhere, and two transponders may carry the same address. The rule
//! below refuses what no single aircraft could have flown. It keeps, per
//! 24-bit ICAO address, the last **accepted** report and the last
//! **received** report (accepted or not, once past the field checks), and
//! checks each new report `r` at its time `t` in this order:
//!
//! 1. **Finite.** A report with a non-finite time, position or velocity
//!    is rejected (`Stale`, `NoPosition`, `NoVelocity`) and changes no
//!    state. NaN is never accepted.
//! 2. **On the ownship.** Closer than `on_ownship_horizontal_m` (30 m)
//!    horizontally *and* `on_ownship_vertical_m` (15 m) vertically to the
//!    ownship's position (when the ownship is known): `OnOwnship`, a
//!    spoofed target placed on us (our own transponder echoed, or an
//!    attack that would make the planner swerve). No state changes.
//! 3. **Jump gate.** Between a report `o` and `r`, with `dt = t − t_o`,
//!    `r` is *consistent* with `o` when
//!    `|p_r − (p_o + v_o·dt)| ≤ gate(dt)`, with
//!    `gate(dt) = max(min_gate_m, n_sigma·(√2·σ_p + σ_v·|dt|) + a_max·dt²/2)`:
//!    the position noise of two reports (√2·σ_p), the velocity error over
//!    `dt`, and a manoeuvre of at most `a_max` away from the prediction by
//!    the old report's own velocity. Defaults: `min_gate_m` 300 m,
//!    `n_sigma` 3, `σ_p` 15 m, `σ_v` 1.5 m/s, `a_max` 10 m/s² (1 g).
//! 4. **Held address.** An address held for a duplicate (below) is
//!    rejected `DuplicateAddress` until its hold ends; a report that is
//!    again at two places at once during the hold extends it. When the
//!    hold ends, the address is forgotten and starts anew.
//! 5. **Duplicate address.** When the address's last received report is
//!    less than `duplicate_window_s` (2 s) older than `r`, `r` is not
//!    consistent with it, but `r` *is* consistent with the address's other
//!    known position (the last accepted report, or the suspect candidate
//!    of 6.), the address is at two places at once: `DuplicateAddress`,
//!    and the address is held `duplicate_hold_s` (10 s): everything it
//!    reports is rejected, since which of the two is real cannot be told.
//! 6. **Jump and suspect re-acceptance.** A report not consistent with
//!    the last accepted one is a `Jump`: rejected, and the address becomes
//!    *suspect*, the jumping report the first of a *candidate* track. While
//!    suspect, a report consistent with the last accepted one clears the
//!    suspicion and is accepted (a lone glitch); one consistent with the
//!    candidate's last report extends the candidate; any other starts a new
//!    candidate. All are rejected `Jump` until the candidate holds
//!    `reacceptance_reports` (3) reports each consistent with the one
//!    before, the jumping one included: the third is accepted and becomes
//!    the last accepted report.
//! 7. **Otherwise** the report is accepted. The first report of an
//!    unknown (or forgotten) address is accepted, unless `max_addresses`
//!    (1024) are remembered already: then it is `TooManyAddresses` (a flood
//!    of made-up addresses).
//!
//! Addresses not heard (received) for `forget_after_s` (60 s) are forgotten
//! ([`Plausibility::forget_older_than`], also swept by
//! [`Plausibility::check`] once per second of report time).

use std::collections::HashMap;

use nalgebra::{Point3, Vector3};
use wellclear_core::OwnshipState;
use wellclear_core::all_finite_values;

use super::{AdsbRejection, AdsbReport};

/// The constants of the plausibility rule (module doc).
///
/// ```
/// let o = wellclear_mavlink::traffic::plausibility::PlausibilityOptions::default();
/// // The jump gate after 1 s: max(300, 3·(√2·15 + 1.5) + 10/2) = 300 m.
/// assert_eq!(o.gate_m(1.0), 300.0);
/// // After 20 s: 3·(21.2 + 30) + 2000 = 2153.6 m.
/// assert!((o.gate_m(20.0) - 2153.64).abs() < 0.01);
/// ```
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PlausibilityOptions {
    /// Smallest jump gate, m. Default 300 m.
    pub min_gate_m: f64,
    /// Number of σ of the gate's noise terms. Default 3.
    pub n_sigma: f64,
    /// Position σ per axis of one report, m. Default 15 m (as
    /// [`super::AdsbOptions`]).
    pub position_sigma_m: f64,
    /// Velocity σ per axis of one report, m/s. Default 1.5 m/s.
    pub velocity_sigma_mps: f64,
    /// Largest acceleration away from the predicted path, m/s². Default
    /// 10 m/s².
    pub max_acceleration_mps2: f64,
    /// Horizontal distance to the ownship below which a report is on it,
    /// m. Default 30 m.
    pub on_ownship_horizontal_m: f64,
    /// Vertical distance to the ownship below which (with the horizontal
    /// one) a report is on it, m. Default 15 m.
    pub on_ownship_vertical_m: f64,
    /// How recent the last received report must be for an inconsistent
    /// one to make a duplicate, s. Default 2 s.
    pub duplicate_window_s: f64,
    /// How long a duplicated address is rejected, s. Default 10 s.
    pub duplicate_hold_s: f64,
    /// Consistent reports in a row that re-accept a suspect address (the
    /// last of them accepted). Default 3.
    pub reacceptance_reports: u32,
    /// Addresses not heard for this long are forgotten, s. Default 60 s.
    pub forget_after_s: f64,
    /// Addresses the state is sized for at [`Plausibility::new`]. Default
    /// 256.
    pub capacity: usize,
    /// The most addresses remembered at once: a report from a new address
    /// beyond them is refused ([`AdsbRejection::TooManyAddresses`]), so that
    /// a flood of made-up addresses costs neither unbounded memory nor an
    /// unbounded tracker. Default 1024 (a receiver hears a few hundred
    /// aircraft in the busiest airspace).
    pub max_addresses: usize,
}

impl Default for PlausibilityOptions {
    fn default() -> Self {
        Self {
            min_gate_m: 300.0,
            n_sigma: 3.0,
            position_sigma_m: 15.0,
            velocity_sigma_mps: 1.5,
            max_acceleration_mps2: 10.0,
            on_ownship_horizontal_m: 30.0,
            on_ownship_vertical_m: 15.0,
            duplicate_window_s: 2.0,
            duplicate_hold_s: 10.0,
            reacceptance_reports: 3,
            forget_after_s: 60.0,
            capacity: 256,
            max_addresses: 1024,
        }
    }
}

impl PlausibilityOptions {
    /// The jump gate after `dt_s` (either sign), m:
    /// `max(min_gate_m, n_sigma·(√2·σ_p + σ_v·|dt|) + a_max·dt²/2)`.
    pub fn gate_m(&self, dt_s: f64) -> f64 {
        let dt = dt_s.abs();
        let noise_m = self.n_sigma
            * (std::f64::consts::SQRT_2 * self.position_sigma_m + self.velocity_sigma_mps * dt);
        self.min_gate_m
            .max(noise_m + 0.5 * self.max_acceleration_mps2 * dt * dt)
    }

    /// Whether `new` is consistent with `old` (within the gate of `old`
    /// predicted by its own velocity to `new`'s time).
    pub fn consistent(&self, old: &Sample, new: &Sample) -> bool {
        let dt = new.time_s - old.time_s;
        let predicted = old.position_ned_m + old.velocity_ned_mps * dt;
        // `<=` rejects NaN.
        (new.position_ned_m - predicted).norm() <= self.gate_m(dt)
    }
}

/// The part of a report the rule keeps.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Sample {
    /// Time, s.
    pub time_s: f64,
    /// Position, NED, m.
    pub position_ned_m: Point3<f64>,
    /// Velocity, NED, m/s.
    pub velocity_ned_mps: Vector3<f64>,
}

impl From<&AdsbReport> for Sample {
    fn from(r: &AdsbReport) -> Self {
        Self {
            time_s: r.time_s,
            position_ned_m: r.position_ned_m,
            velocity_ned_mps: r.velocity_ned_mps,
        }
    }
}

/// What is known of one address.
#[derive(Clone, Copy, Debug)]
struct Address {
    /// The last accepted report (none while held or after a hold).
    accepted: Option<Sample>,
    /// The last report received past the field checks.
    last: Sample,
    /// The suspect candidate's last report and its length.
    candidate: Option<(Sample, u32)>,
    /// Rejected as a duplicate until this time, s.
    held_until_s: Option<f64>,
}

/// The plausibility state of every address heard (module doc).
#[derive(Clone, Debug)]
pub struct Plausibility {
    options: PlausibilityOptions,
    addresses: HashMap<u32, Address>,
    /// The report time of the last sweep of forgotten addresses, s.
    last_sweep_s: f64,
}

impl Plausibility {
    /// An empty state, sized for `options.capacity` addresses.
    pub fn new(options: PlausibilityOptions) -> Self {
        Self {
            options,
            addresses: HashMap::with_capacity(options.capacity),
            last_sweep_s: f64::NEG_INFINITY,
        }
    }

    /// The options.
    pub fn options(&self) -> &PlausibilityOptions {
        &self.options
    }

    /// How many addresses are remembered.
    pub fn len(&self) -> usize {
        self.addresses.len()
    }

    /// Whether no address is remembered.
    pub fn is_empty(&self) -> bool {
        self.addresses.is_empty()
    }

    /// Checks `report` against its address's history and the ownship, and
    /// records it (module doc); `Ok` when the tracker may use it.
    ///
    /// ```
    /// use nalgebra::{Point3, Vector3};
    /// use wellclear_mavlink::traffic::{AdsbRejection, AdsbReport};
    /// use wellclear_mavlink::traffic::plausibility::{Plausibility, PlausibilityOptions};
    ///
    /// let mut p = Plausibility::new(PlausibilityOptions::default());
    /// let at = |time_s: f64, north_m: f64| AdsbReport {
    ///     icao: 0xABCDEF,
    ///     time_s,
    ///     position_ned_m: Point3::new(north_m, 0.0, -50.0),
    ///     velocity_ned_mps: Vector3::new(-20.0, 0.0, 0.0),
    /// };
    /// assert_eq!(p.check(&at(0.0, 3000.0), None), Ok(()));
    /// assert_eq!(p.check(&at(1.0, 2980.0), None), Ok(()));
    /// // 2 km away one second later: no aircraft flies that.
    /// assert_eq!(p.check(&at(2.0, 960.0), None), Err(AdsbRejection::Jump));
    /// ```
    pub fn check(
        &mut self,
        report: &AdsbReport,
        ownship: Option<&OwnshipState>,
    ) -> Result<(), AdsbRejection> {
        check_finite(report)?;
        if ownship.is_some_and(|own| self.is_on_ownship(report, own)) {
            return Err(AdsbRejection::OnOwnship);
        }
        self.sweep(report.time_s);
        let sample = Sample::from(report);
        let options = self.options;
        let full = self.addresses.len() >= options.max_addresses;
        match self.addresses.get_mut(&report.icao) {
            None if full => Err(AdsbRejection::TooManyAddresses),
            None => {
                self.addresses.insert(report.icao, Address::first(sample));
                Ok(())
            }
            Some(address) => {
                let verdict = address.judge(&options, &sample);
                if verdict == Verdict::Forget {
                    self.addresses.insert(report.icao, Address::first(sample));
                    return Ok(());
                }
                verdict.into_result()
            }
        }
    }

    /// Forgets the addresses last heard (received) before `time_s`.
    pub fn forget_older_than(&mut self, time_s: f64) {
        // `>=` keeps nothing with a NaN time (there is none: check refuses).
        self.addresses.retain(|_, a| a.last.time_s >= time_s);
    }

    /// Whether the report is on the ownship (a NaN ownship is never).
    fn is_on_ownship(&self, report: &AdsbReport, own: &OwnshipState) -> bool {
        let d = report.position_ned_m - own.position_ned_m;
        d.xy().norm() < self.options.on_ownship_horizontal_m
            && d.z.abs() < self.options.on_ownship_vertical_m
    }

    /// Forgets silent addresses, at most once per second of report time.
    fn sweep(&mut self, time_s: f64) {
        if time_s - self.last_sweep_s >= 1.0 || time_s < self.last_sweep_s {
            self.last_sweep_s = time_s;
            self.forget_older_than(time_s - self.options.forget_after_s);
        }
    }
}

/// Refuses a report with any non-finite number, by what is missing.
fn check_finite(r: &AdsbReport) -> Result<(), AdsbRejection> {
    let (p, v) = (&r.position_ned_m, &r.velocity_ned_mps);
    if !r.time_s.is_finite() {
        Err(AdsbRejection::Stale)
    } else if !all_finite_values([p.x, p.y, p.z]) {
        Err(AdsbRejection::NoPosition)
    } else if !all_finite_values([v.x, v.y, v.z]) {
        Err(AdsbRejection::NoVelocity)
    } else {
        Ok(())
    }
}

/// The outcome of one report for a known address.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Verdict {
    Accept,
    Reject(AdsbRejection),
    /// The hold is over: start the address anew with this report.
    Forget,
}

impl Verdict {
    fn into_result(self) -> Result<(), AdsbRejection> {
        match self {
            Self::Accept | Self::Forget => Ok(()),
            Self::Reject(rejection) => Err(rejection),
        }
    }
}

impl Address {
    /// An address heard for the first time: its report accepted.
    fn first(sample: Sample) -> Self {
        Self {
            accepted: Some(sample),
            last: sample,
            candidate: None,
            held_until_s: None,
        }
    }

    /// Steps 4–7 of the rule for `new`, updating the state.
    fn judge(&mut self, options: &PlausibilityOptions, new: &Sample) -> Verdict {
        let last = self.last;
        self.last = *new;
        let recent = (new.time_s - last.time_s).abs() < options.duplicate_window_s;
        let split = recent && !options.consistent(&last, new);
        if let Some(until_s) = self.held_until_s {
            if split {
                self.held_until_s = Some(until_s.max(new.time_s + options.duplicate_hold_s));
                return Verdict::Reject(AdsbRejection::DuplicateAddress);
            }
            if new.time_s < until_s {
                return Verdict::Reject(AdsbRejection::DuplicateAddress);
            }
            return Verdict::Forget;
        }
        let fits_accepted = self.accepted.is_some_and(|a| options.consistent(&a, new));
        let fits_candidate = self
            .candidate
            .is_some_and(|(c, _)| options.consistent(&c, new));
        if split && (fits_accepted || fits_candidate) {
            self.hold(new.time_s + options.duplicate_hold_s);
            return Verdict::Reject(AdsbRejection::DuplicateAddress);
        }
        if fits_accepted {
            self.accept(*new);
            return Verdict::Accept;
        }
        let length = match self.candidate {
            Some((_, n)) if fits_candidate => n.saturating_add(1),
            _ => 1,
        };
        if length >= options.reacceptance_reports {
            self.accept(*new);
            return Verdict::Accept;
        }
        self.candidate = Some((*new, length));
        Verdict::Reject(AdsbRejection::Jump)
    }

    fn accept(&mut self, sample: Sample) {
        self.accepted = Some(sample);
        self.candidate = None;
    }

    fn hold(&mut self, until_s: f64) {
        self.held_until_s = Some(until_s);
        self.accepted = None;
        self.candidate = None;
    }
}

#[cfg(test)]
#[path = "plausibility_tests.rs"]
mod tests;
