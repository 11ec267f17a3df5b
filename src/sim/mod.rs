//! One simulated experiment: the joint reference ([`reference`](mod@reference)), the scenario file that names
//! it with the limits, mapping and controllers ([`scenario`]), the 1 kHz closed loop
//! ([`episode`]) and what it logs ([`trace`]), the closed-loop metrics ([`metrics`]) and what faults did ([`fault_metrics`]), the run
//! of every controller of a scenario with its output files ([`experiment`]), the model and
//! weights files by content ([`inputs`]), the traces' spread over seeds ([`spread`]), the loop one tick at a time with the torque from outside ([`stepper`]), what made a run's outputs ([`provenance`]), and
//! commented scenario files to start from ([`template`]).
//!
//! Imports [`crate::types`], [`crate::plant`], [`crate::mapping`], [`crate::control`] and
//! [`crate::report`].

pub mod bundled;
pub mod episode;
pub mod experiment;
pub mod fault_metrics;
pub mod inputs;
pub mod interrupt;
pub mod metrics;
pub mod os;
pub mod provenance;
pub mod reference;
pub mod scenario;
pub mod spread;
pub mod stepper;
pub mod template;
pub mod trace;
