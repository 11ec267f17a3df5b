//! # ankle-mppi
//!
//! Real-time model predictive path integral (MPPI) control of a humanoid parallel ankle, after
//! Park et al., "Real-Time Model Predictive Control of Nonlinear Coupled Joints Using MPPI:
//! Application to Humanoid Ankle Joints".
//!
//! The folders follow the paper's Fig. 1, from the bottom up (each imports only those above it
//! in this table):
//!
//! | folder | owns |
//! |---|---|
//! | [`types`] | the signals between the boxes: measurement, joint reference, joint limits |
//! | [`math`] | the cubic spline and sample statistics |
//! | [`mod@settings`] | one descriptor per settings field; typed values; the `settings!` block |
//! | [`report`] | atomic output files and the PNG renderer |
//! | [`plant`] | the MuJoCo model of the ankle and its exact kinematics |
//! | [`mapping`] | the actuator-to-joint mapping: trait, exact map, network, training, Fig. 3 |
//! | [`control`] | the controller interface, MPPI (Algorithm 1), the PD baseline (Eq. 9) |
//! | [`sim`] | reference, scenario file, the 1 kHz episode loop, trace, metrics, experiment |
//! | [`study`] | sweeps, sampling study, PD tuning, bench, inspect, figures, rendered clips, `reproduce` |
//!
//! Conventions everywhere: actuator vectors are ordered (left, right), joint vectors
//! (pitch, roll), all angles in radians.

// Loops over the two legs or the two joints index several parallel arrays at once; an index
// reads closer to the equations than zipped iterators.
#![allow(clippy::needless_range_loop)]

pub mod control;
pub mod mapping;
pub mod math;
pub mod plant;
pub mod report;
pub mod settings;
pub mod sim;
pub mod study;
pub mod types;
