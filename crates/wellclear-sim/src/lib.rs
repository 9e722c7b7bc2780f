//! # wellclear-sim
//!
//! The paper's simulation (§4.1) around the pure core: a double-integrator
//! ownship integrated exactly at the guidance rate, obstacles in
//! constant-velocity or sampled motion, sensed by the sensors and tracker of
//! `wellclear-sense` (or the paper's noisy periodic sensor) with seeded
//! streams, and the metrics of a run (cost, arrival error, normalized
//! separation, detection and track quality). The same seed gives
//! bit-identical results.

mod metrics;
pub mod monitor;
pub mod paired;
pub mod perception;
pub mod plausibility;
pub mod reproduction;
pub mod run;
pub mod scenario;
pub mod schedule;
pub mod simulation;
pub mod trajectory;
pub mod validation;
pub mod wind;

pub use run::{NullObserver, RunSummary, SimError, StepObserver, StepRecord, run};
pub use scenario::Scenario;
pub use simulation::{Flight, FlightStep, Simulation, StepOutcome};
pub use trajectory::TrajectoryRecorder;
