//! # wellclear-sim
//!
//! The paper's simulation (§4.1) around the pure core: a double-integrator
//! ownship integrated exactly at the guidance rate, obstacles in
//! constant-velocity motion measured by a noisy periodic sensor with seeded
//! streams, and the metrics of a run (cost, arrival error, normalized
//! separation). The same seed gives bit-identical results.

pub mod monitor;
pub mod plausibility;
pub mod reproduction;
pub mod run;
pub mod scenario;
pub mod sensor;
pub mod trajectory;
pub mod validation;

pub use run::{NullObserver, RunSummary, SimError, StepObserver, StepRecord, run};
pub use scenario::Scenario;
pub use trajectory::TrajectoryRecorder;
