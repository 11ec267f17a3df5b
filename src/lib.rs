//! # ankle-mppi
//!
//! Real-time model predictive path integral (MPPI) control of a humanoid parallel ankle, after
//! Park et al., "Real-Time Model Predictive Control of Nonlinear Coupled Joints Using MPPI:
//! Application to Humanoid Ankle Joints". The modules follow the paper's Fig. 1:
//!
//! - [`plant`]: the MuJoCo simulation of the closed four-bar ankle (`assets/ankle_fourbar.xml`).
//! - [`kinematics`]: the exact kinematics read from the compiled model (inverse map in closed
//!   form, its Jacobian, forward map by Newton-Raphson).
//! - [`mapping`]: the actuator-to-joint mapping interface, with the exact map and the neural
//!   network ([`network`]) behind it.
//! - [`controller`]: the small interface the actuation controllers share (measurement in,
//!   torque command and tick status out).
//! - [`mppi`]: the MPPI actuation controller (Algorithm 1, Eqs. 3-6).
//! - [`pd`]: the Jacobian-transpose PD baseline (Eq. 9).
//! - [`sweep`]: parameter sweeps of the MPPI settings against PD, parallel and sharded.
//!
//! Conventions everywhere: actuator vectors are ordered (left, right), joint vectors
//! (pitch, roll), all angles in radians.

// Loops over the two legs or the two joints index several parallel arrays at once; an index
// reads closer to the equations than zipped iterators.
#![allow(clippy::needless_range_loop)]

pub mod bench;
pub mod controller;
pub mod dataset;
pub mod episode;
pub mod experiment;
pub mod figures;
pub mod inspect;
pub mod kinematics;
pub mod mapping;
pub mod mapping_report;
pub mod metrics;
pub mod mppi;
pub mod network;
pub mod noise;
pub mod output;
pub mod pd;
pub mod plant;
pub mod plot;
pub mod pool;
pub mod reference;
pub mod reproduce;
pub mod sampling_study;
pub mod scenario;
pub mod sweep;
pub mod train;
pub mod tuning;
