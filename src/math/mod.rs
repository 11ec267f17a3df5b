//! Numerics that no subsystem owns: counter-keyed random streams (MPPI's perturbations, the
//! robot's sensor noise), a clamped cubic spline (the references and the mapping report's
//! trajectories), sample statistics, the first-order low-pass coefficient and a vectorisable e^x (MPPI's
//! weights). Imports nothing of ours.

pub mod exp;
pub mod filter;
pub mod noise;
pub mod spline;
pub mod stats;
