//! What the companion tells the ground station: the threats (closest
//! approach of each confirmed track at constant velocities), `COLLISION`
//! once a second per threat, and `STATUSTEXT`.
//!
//! A track is a threat when the planner steers around it, or when its
//! closest approach within [`THREAT_HORIZON_S`] falls inside the ASTM
//! F3442 cylinder (2000 ft, ±250 ft). Its `COLLISION` threat level is HIGH
//! when it is critical (the planner's target, or the approach within
//! `t_safe`), LOW otherwise; its action REPORT while the companion does
//! not fly the vehicle (advising only, or not taken over), else the
//! avoidance's dominant axis for the planner's target (MOVE_HORIZONTALLY
//! or ASCEND_OR_DESCEND).

use mavlink::dialects::common::{
    COLLISION_DATA, MavCollisionAction, MavCollisionSrc, MavCollisionThreatLevel, MavMessage,
    MavSeverity, STATUSTEXT_DATA,
};
use nalgebra::Vector3;
use wellclear_core::OwnshipState;
use wellclear_core::assessment::Obstacle;
use wellclear_core::volume::Cylinder;

use super::CompanionStatus;

/// Closest approaches later than this are no threat, s.
pub(super) const THREAT_HORIZON_S: f64 = 180.0;

/// `COLLISION` is repeated this often per threat, s.
const COLLISION_PERIOD_S: f64 = 1.0;

/// Prefix of every `STATUSTEXT`.
pub(super) const PREFIX: &str = "wellclear: ";

/// The `STATUSTEXT` texts (each ≤ 50 bytes with the prefix).
pub(super) mod text {
    pub const TAKEOVER: &str = "traffic, avoiding";
    pub const RESUME: &str = "clear of traffic, resuming mission";
    pub const YIELD: &str = "mode changed by pilot, yielding";
    pub const STALE: &str = "ownship state stale, setpoints stop";
    pub const REFUSED: &str = "mode change refused";
    pub const GAVE_UP: &str = "mode refused, 3 retries, advising only";
    pub const ADVISORY: &str = "traffic alert";
}

/// One threat as the companion sees it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(super) struct ThreatInfo {
    pub icao: Option<u32>,
    pub track_id: u64,
    /// Distance now, m.
    pub range_m: f64,
    /// Time to the closest approach (0 when receding), s.
    pub time_to_cpa_s: f64,
    /// Horizontal and vertical distances at the closest approach, m.
    pub horizontal_miss_m: f64,
    pub vertical_miss_m: f64,
    /// The planner's target, or the approach within `t_safe`.
    pub critical: bool,
    /// The planner steers around it.
    pub target: bool,
}

/// The closest approach of `obstacle` to `own` at constant velocities, if
/// it is a threat (`target`: the planner's, always one).
pub(super) fn threat_of(
    own: &OwnshipState,
    obstacle: &Obstacle,
    icao: Option<u32>,
    target: bool,
    t_safe_s: f64,
) -> Option<ThreatInfo> {
    let p = obstacle.position_ned_m - own.position_ned_m;
    let v = obstacle.velocity_ned_mps - own.velocity_ned_mps;
    let speed2 = v.norm_squared();
    let t = if speed2 > 1e-9 {
        (-p.dot(&v) / speed2).max(0.0)
    } else {
        0.0
    };
    let at = p + v * t;
    let horizontal_miss_m = at.x.hypot(at.y);
    let vertical_miss_m = at.z.abs();
    let volume = Cylinder::ASTM_F3442;
    let inside = horizontal_miss_m <= volume.radius_m && vertical_miss_m <= volume.half_height_m;
    if !(target || inside && t <= THREAT_HORIZON_S) {
        return None;
    }
    let info = ThreatInfo {
        icao,
        track_id: obstacle.id.0,
        range_m: p.norm(),
        time_to_cpa_s: t,
        horizontal_miss_m,
        vertical_miss_m,
        critical: target || t <= t_safe_s,
        target,
    };
    let finite = [info.range_m, t, horizontal_miss_m, vertical_miss_m]
        .iter()
        .all(|x| x.is_finite());
    finite.then_some(info)
}

/// When `COLLISION` was last sent per threat id.
#[derive(Clone, Debug, Default)]
pub(super) struct Reports {
    sent: Vec<(u32, f64)>,
}

impl Reports {
    /// `COLLISION` for every threat not reported within the last second;
    /// `axis`: the avoidance's (horizontal share of the velocity change
    /// larger) while in control, `None` when only reporting.
    pub fn collisions(
        &mut self,
        time_s: f64,
        threats: &[ThreatInfo],
        axis: Option<&Vector3<f64>>,
        outbox: &mut Vec<MavMessage>,
        status: &mut CompanionStatus,
    ) {
        // Threats gone are forgotten: a new one is reported at once.
        self.sent
            .retain(|(id, _)| threats.iter().any(|t| id_of(t) == *id));
        for threat in threats {
            let id = id_of(threat);
            let last = self.sent.iter_mut().find(|(i, _)| *i == id);
            match last {
                Some((_, last_s)) if time_s - *last_s < COLLISION_PERIOD_S => continue,
                Some((_, last_s)) => *last_s = time_s,
                None => self.sent.push((id, time_s)),
            }
            let action = match axis {
                Some(change) if threat.target => {
                    if change.z.abs() > change.x.hypot(change.y) {
                        MavCollisionAction::MAV_COLLISION_ACTION_ASCEND_OR_DESCEND
                    } else {
                        MavCollisionAction::MAV_COLLISION_ACTION_MOVE_HORIZONTALLY
                    }
                }
                _ => MavCollisionAction::MAV_COLLISION_ACTION_REPORT,
            };
            outbox.push(collision(threat, id, action));
            status.collisions_sent += 1;
        }
    }
}

/// The id `COLLISION` names a threat by: its ICAO address, else its track.
fn id_of(threat: &ThreatInfo) -> u32 {
    threat
        .icao
        .unwrap_or_else(|| u32::try_from(threat.track_id).unwrap_or(u32::MAX))
}

fn collision(threat: &ThreatInfo, id: u32, action: MavCollisionAction) -> MavMessage {
    let threat_level = if threat.critical {
        MavCollisionThreatLevel::MAV_COLLISION_THREAT_LEVEL_HIGH
    } else {
        MavCollisionThreatLevel::MAV_COLLISION_THREAT_LEVEL_LOW
    };
    // Finite (checked) and bounded, so finite as f32 too.
    let f32_of = |x: f64| x.clamp(-1e9, 1e9) as f32;
    MavMessage::COLLISION(COLLISION_DATA {
        id,
        time_to_minimum_delta: f32_of(threat.time_to_cpa_s),
        altitude_minimum_delta: f32_of(threat.vertical_miss_m),
        horizontal_minimum_delta: f32_of(threat.horizontal_miss_m),
        src: MavCollisionSrc::MAV_COLLISION_SRC_ADSB,
        action,
        threat_level,
    })
}

/// A `STATUSTEXT` of `text` with the prefix, counted.
pub(super) fn statustext(
    severity: MavSeverity,
    text: &str,
    outbox: &mut Vec<MavMessage>,
    status: &mut CompanionStatus,
) {
    let mut bytes = [0u8; 50];
    let whole = PREFIX.bytes().chain(text.bytes());
    for (slot, byte) in bytes.iter_mut().zip(whole) {
        *slot = byte;
    }
    outbox.push(MavMessage::STATUSTEXT(STATUSTEXT_DATA {
        severity,
        text: bytes.into(),
    }));
    status.statustexts_sent += 1;
}
