#![allow(missing_docs, clippy::unwrap_used, clippy::print_stdout)]
use nalgebra::{Point3, Vector3};
use wellclear_core::OwnshipState;
use wellclear_core::assessment::*;
use wellclear_core::ellipsoid::SafetyEllipsoid;
use wellclear_core::guidance::*;
use wellclear_core::planner::*;
use wellclear_sim::scenario::*;
use wellclear_sim::*;

fn obs(id: &str, p: [f64; 3], v: [f64; 3], d: [f64; 3]) -> ObstacleConfig {
    ObstacleConfig { id: id.into(), position_ned_m: Point3::from(p), velocity_ned_mps: Vector3::from(v), safety: SafetyEllipsoid::try_new(Vector3::from(d)).unwrap() }
}

fn base(name: &str, obstacles: Vec<ObstacleConfig>) -> Scenario {
    Scenario {
        name: name.into(), description: String::new(), planner: PlannerOptions::default(),
        simulation: SimulationConfig::default(), sensor: SensorConfig::default(),
        ownship: OwnshipState::new(Point3::origin(), Vector3::new(32.0, 0.5, 0.5)),
        destination: DestinationConfig::at(Point3::new(8000.0, 250.0, -10.0)), obstacles,
    }
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let floor: f64 = args.get(1).map(|s| s.parse().unwrap()).unwrap_or(1.0);
    let latched = args.get(2).map(|s| s == "latched").unwrap_or(false);
    let frozen = args.get(3).map(|s| s == "frozen").unwrap_or(false);
    if args.get(4).is_some() { let mut s = base("S", vec![obs("o1", [2500.0, 100.0, -100.0], [0.0; 3], [300.0, 250.0, 250.0]), obs("o2", [5500.0, -200.0, 200.0], [0.0; 3], [250.0, 370.0, 200.0])]); s.planner.guidance = GuidanceOptions::try_new(floor).unwrap(); if args[4] == "sor" { s.planner.law = GuidanceLaw::OptimalRendezvous; } if latched { s.planner.switching = Switching::Latched; } trace(&s.clone().without_noise()); tail(&s.without_noise(), 90.0); return; }
    if let Some(h) = std::env::var("HA").ok() {
        let v: Vec<f64> = h.split(',').map(|x| x.parse().unwrap()).collect();
        let hz: f64 = std::env::var("HZ").map(|x| x.parse().unwrap()).unwrap_or(0.0); let az: f64 = std::env::var("AZ").map(|x| x.parse().unwrap()).unwrap_or(0.0);
        let mut a = base("A", vec![obs("a", [1500.0, 0.0, az], [-85.0, 0.0, 0.0], [609.6, 609.6, 76.2])]);
        let mut hs = base("H", vec![obs("h", [400.0, 0.0, hz], [0.0; 3], [v[0], v[0], v[1]])]);
        hs.ownship = OwnshipState::new(Point3::origin(), Vector3::new(10.0, 0.0, 0.0));
        hs.destination = DestinationConfig::at(Point3::new(500.0, 0.0, 0.0));
        hs.planner.assessment.t_safe_s = v[2]; if v.len() > 3 { a.obstacles[0].safety = SafetyEllipsoid::try_new(Vector3::new(v[3], v[3], v[4])).unwrap(); }

        a.ownship = OwnshipState::new(Point3::origin(), Vector3::new(10.0, 0.0, 0.0));
        a.destination = DestinationConfig::at(Point3::new(200.0, 0.0, 0.0));
        if std::env::var("TRACE").is_ok() { let mut x = if std::env::var("TRACE").unwrap()=="A" { a.clone() } else { hs.clone() }; x.planner.guidance = GuidanceOptions::try_new(floor).unwrap(); if std::env::var("SOR").is_ok() { x.planner.law = GuidanceLaw::OptimalRendezvous; } if std::env::var("NOISY").is_ok() { x.sensor.position_sigma_m = std::env::var("SIGMA").map(|v| v.parse().unwrap()).unwrap_or(5.0); trace(&x); trace_all(&x, 15); } else { trace_all(&x.without_noise(), 15); } return; }
        let sig: f64 = std::env::var("SIGMA").map(|x| x.parse().unwrap()).unwrap_or(5.0); hs.sensor.position_sigma_m = sig; a.sensor.position_sigma_m = sig;
        for sc in [hs, a] {
            for law in [GuidanceLaw::ProportionalNavigation, GuidanceLaw::OptimalRendezvous] {
                let mut sc = sc.clone();
                sc.planner.law = law;
                sc.planner.guidance = GuidanceOptions::try_new(floor).unwrap();
                
                let nf = run(&sc.clone().without_noise(), &mut NullObserver).unwrap();
                let mut costs = vec![]; let mut mins = vec![]; let mut arr = vec![];
                for seed in 1..=20 { let mut s2 = sc.clone(); s2.sensor.seed = seed; let r = run(&s2, &mut NullObserver).unwrap(); costs.push(r.cost); mins.push(r.min_normalized_separation.unwrap()); arr.push(r.arrival_error_m.unwrap()); }
                let (m, sd) = wellclear_sim::reproduction::mean_std(&costs);
                println!("{} {:>4} nf cost {:8.3} minsep {:.4} arr {:.3} maxacc {:.3} man {:?} | noisy cost {:8.3} ± {:6.3} minsep {:.4} arr max {:.3}",
                    sc.name, law.label(), nf.cost, nf.min_normalized_separation.unwrap(), nf.arrival_error_m.unwrap(), nf.max_acceleration_mps2, nf.first_maneuver_time_s, m, sd,
                    mins.iter().cloned().fold(f64::INFINITY, f64::min), arr.iter().cloned().fold(0.0, f64::max));
            }
        }
        return;
    }
    let s = base("S", vec![obs("o1", [2500.0, 100.0, -100.0], [0.0; 3], [300.0, 250.0, 250.0]), obs("o2", [5500.0, -200.0, 200.0], [0.0; 3], [250.0, 370.0, 200.0])]);
    let d = base("D", vec![obs("i", [12000.0, 0.0, 0.0], [-41.0, 0.0, 0.0], [600.0, 600.0, 250.0])]);
    for sc in [s, d] {
        for law in [GuidanceLaw::ProportionalNavigation, GuidanceLaw::OptimalRendezvous] {
            let mut sc = sc.clone();
            sc.planner.law = law;
            sc.planner.guidance = GuidanceOptions::try_new(floor).unwrap();
            sc.planner.switching = if latched { Switching::Latched } else { Switching::EveryStep };
            sc.planner.assessment.moving_obstacles = if frozen { MovingObstacleModel::Frozen } else { MovingObstacleModel::Relative };
            let nf = run(&sc.clone().without_noise(), &mut NullObserver).unwrap();
            let mut costs = vec![]; let mut mins = vec![]; let mut arr = vec![];
            for seed in 1..=20 { let mut s2 = sc.clone(); s2.sensor.seed = seed; let r = run(&s2, &mut NullObserver).unwrap(); costs.push(r.cost); mins.push(r.min_normalized_separation.unwrap()); arr.push(r.arrival_error_m.unwrap()); }
            let (m, sd) = wellclear_sim::reproduction::mean_std(&costs);
            println!("{} {:>4} nf cost {:8.3} minsep {:.4} arr {:.3} maxacc {:.3} | noisy cost {:8.3} ± {:6.3} minsep {:.4} arr max {:.3}",
                sc.name, law.label(), nf.cost, nf.min_normalized_separation.unwrap(), nf.arrival_error_m.unwrap(), nf.max_acceleration_mps2, m, sd,
                mins.iter().cloned().fold(f64::INFINITY, f64::min), arr.iter().cloned().fold(0.0, f64::max));
        }
    }
}

#[allow(dead_code)]
pub fn trace(sc: &Scenario) {
    let mut rec = TrajectoryRecorder::new();
    let r = run(sc, &mut rec).unwrap();
    println!("cost {}", r.cost);
    let mut last_target = None;
    let mut seg_cost = 0.0;
    let mut seg_start = 0.0;
    for row in &rec.rows {
        let t = match row.target { Target::Destination => "dest".to_string(), Target::Obstacle { index, kind } => format!("o{index} {kind:?}") };
        if Some(t.clone()) != last_target {
            if let Some(lt) = &last_target { println!("  {seg_start:8.3}-{:8.3} {lt:30} cost {seg_cost:.4}", row.time_s); }
            last_target = Some(t.clone()); seg_cost = 0.0; seg_start = row.time_s;
        }
        seg_cost += row.command_ned_mps2.norm_squared() / 75.0;
    }
    println!("  {seg_start:8.3}-end {:30} cost {seg_cost:.4}", last_target.unwrap());
}

#[allow(dead_code)]
pub fn tail(sc: &Scenario, secs: f64) {
    let mut rec = TrajectoryRecorder::new();
    let r = run(sc, &mut rec).unwrap();
    let end = rec.rows.last().unwrap().time_s;
    for row in rec.rows.iter().filter(|r| r.time_s > end - secs).step_by(15) {
        let e = row.waypoint_ned_m - row.position_ned_m;
        println!("t {:8.3} tgo {:7.3} err y {:8.3} z {:8.3} v y {:7.3} z {:7.3} u {:7.3} {:7.3} {:?}", row.time_s, row.time_to_go_s, e.y, e.z, row.velocity_ned_mps.y, row.velocity_ned_mps.z, row.command_ned_mps2.y, row.command_ned_mps2.z, row.target);
    }
    println!("arrival {:?}", r.arrival_error_m);
}

#[allow(dead_code)]
pub fn trace_all(sc: &Scenario, every: usize) {
    let mut rec = TrajectoryRecorder::new();
    let r = run(sc, &mut rec).unwrap();
    for row in rec.rows.iter().step_by(every) {
        println!("t {:7.3} x {:8.2} y {:7.2} z {:8.2} vz {:7.2} uz {:8.3} tgo {:7.3} sep {:6.3} wp {:8.1} {:6.1} {:6.1} {:?}", row.time_s, row.position_ned_m.x, row.position_ned_m.y, row.position_ned_m.z, row.velocity_ned_mps.z, row.command_ned_mps2.z, row.time_to_go_s, row.normalized_separation[0], row.waypoint_ned_m.x, row.waypoint_ned_m.y, row.waypoint_ned_m.z, row.target);
    }
    println!("{:?}", r);
}
