//! The decision log: a JSON object per tick while a threat exists or while
//! in control, and one per event (a mode change seen, a take-over, a
//! resume, a yield, a failsafe, a command's acknowledgement, an advisory,
//! giving up), each with the state of the last tick (keys: `Decision`).

use nalgebra::{Point3, Vector3};
use serde_json::{Map, Value, json};
use wellclear_core::geodetic::Geodetic;
use wellclear_core::named::Named;

use super::reports::ThreatInfo;
use super::{Companion, Decision, Failsafe};
use crate::modes::FlightMode;

/// Something that happened, logged with the state of the last tick.
#[derive(Clone, Debug, PartialEq)]
pub(super) enum Event {
    /// The autopilot's mode changed (`name`: the autopilot's own name).
    ModeChange {
        from: Option<FlightMode>,
        to: Option<FlightMode>,
        name: String,
    },
    /// The companion took over.
    Takeover,
    /// The mission was resumed.
    Resume,
    /// Control was yielded to a mode set by someone else.
    Yield { to: Option<FlightMode> },
    /// A failsafe acted.
    Failsafe(Failsafe),
    /// The autopilot answered a command.
    CommandAck { command: u16, result: String },
    /// A conflict while advising only (or not allowed to take over).
    Advisory,
    /// Mode changes refused too often: advising only until clear.
    GaveUp,
}

impl Event {
    fn name(&self) -> &'static str {
        match self {
            Self::ModeChange { .. } => "mode",
            Self::Takeover => "takeover",
            Self::Resume => "resume",
            Self::Yield { .. } => "yield",
            Self::Failsafe(_) => "failsafe",
            Self::CommandAck { .. } => "command-ack",
            Self::Advisory => "advisory",
            Self::GaveUp => "gave-up",
        }
    }
}

/// The aiming point (or destination) steered to.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(super) struct TargetPoint {
    pub ned_m: Point3<f64>,
    pub geo: Option<Geodetic>,
    /// The track whose aiming point it is (`None`: the destination).
    pub track_id: Option<u64>,
}

/// What the last tick decided, for the log.
#[derive(Clone, Debug, Default)]
pub(super) struct Snapshot {
    pub threats: Vec<ThreatInfo>,
    pub target: Option<TargetPoint>,
    /// The set-point sent (kind name, NED: m/s, m/s² or the reposition
    /// point in m).
    pub setpoint: Option<(&'static str, Vector3<f64>)>,
}

/// Decisions made and events waiting to be logged.
#[derive(Clone, Debug, Default)]
pub(super) struct Log {
    pub decisions: Vec<Decision>,
    pending: Vec<Event>,
    pub snapshot: Snapshot,
}

impl Log {
    /// Notes `event`, logged at the end of the current handle or tick.
    pub fn event(&mut self, event: Event) {
        self.pending.push(event);
    }
}

fn ned_json(v: &Vector3<f64>) -> Value {
    json!([v.x, v.y, v.z])
}

fn threat_json(t: &ThreatInfo) -> Value {
    json!({
        "icao": t.icao,
        "track_id": t.track_id,
        "range_m": t.range_m,
        "time_to_cpa_s": t.time_to_cpa_s,
        "horizontal_miss_m": t.horizontal_miss_m,
        "vertical_miss_m": t.vertical_miss_m,
        "critical": t.critical,
    })
}

fn target_json(t: &TargetPoint) -> Value {
    let mut object = Map::new();
    object.insert("ned_m".into(), ned_json(&t.ned_m.coords));
    object.insert("track_id".into(), json!(t.track_id));
    if let Some(g) = t.geo {
        object.insert("lat_deg".into(), json!(g.latitude_rad().to_degrees()));
        object.insert("lon_deg".into(), json!(g.longitude_rad().to_degrees()));
        object.insert("alt_m".into(), json!(g.altitude_m()));
    }
    Value::Object(object)
}

fn event_fields(event: &Event, object: &mut Map<String, Value>) {
    let name = |mode: &Option<FlightMode>| json!(mode.map(|m| m.name()));
    match event {
        Event::ModeChange {
            from,
            to,
            name: own,
        } => {
            object.insert("from".into(), name(from));
            object.insert("to".into(), name(to));
            object.insert("autopilot_mode".into(), json!(own));
        }
        Event::Yield { to } => {
            object.insert("to".into(), name(to));
        }
        Event::Failsafe(failsafe) => {
            object.insert("failsafe".into(), json!(failsafe.name()));
        }
        Event::CommandAck { command, result } => {
            object.insert("command".into(), json!(command));
            object.insert("result".into(), json!(result));
        }
        _ => {}
    }
}

impl Companion {
    /// One decision of `event` (`"tick"` when `None`) at `time_s`.
    fn decision(&self, time_s: f64, event: Option<&Event>) -> Decision {
        let snapshot = &self.log.snapshot;
        let mut object = Map::new();
        object.insert("time_s".into(), json!(time_s));
        object.insert("event".into(), json!(event.map_or("tick", Event::name)));
        object.insert("mode".into(), json!(self.autopilot.mode.map(|m| m.name())));
        object.insert("in_control".into(), json!(self.control.in_control));
        let threats = snapshot.threats.iter().map(threat_json).collect();
        object.insert("threats".into(), Value::Array(threats));
        object.insert(
            "target".into(),
            snapshot.target.as_ref().map_or(Value::Null, target_json),
        );
        object.insert(
            "setpoint".into(),
            snapshot.setpoint.map_or(
                Value::Null,
                |(kind, ned)| json!({ "kind": kind, "ned": ned_json(&ned) }),
            ),
        );
        if let Some(event) = event {
            event_fields(event, &mut object);
        }
        Decision {
            time_s,
            json: Value::Object(object),
        }
    }

    /// Logs the tick's decision (when `tick`) and the pending events.
    pub(super) fn flush_log(&mut self, time_s: f64, tick: bool) {
        if tick {
            let decision = self.decision(time_s, None);
            self.log.decisions.push(decision);
        }
        if self.log.pending.is_empty() {
            return;
        }
        let pending = std::mem::take(&mut self.log.pending);
        for event in &pending {
            let decision = self.decision(time_s, Some(event));
            self.log.decisions.push(decision);
        }
        // The buffer back, emptied, for the next events.
        self.log.pending = pending;
        self.log.pending.clear();
    }
}
