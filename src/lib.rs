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
//!
//! Conventions everywhere: actuator vectors are ordered (left, right), joint vectors
//! (pitch, roll), all angles in radians.

pub mod mapping;
pub mod network;
pub mod train;
