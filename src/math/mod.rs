//! Numerics that no subsystem owns: counter-keyed random streams (MPPI's perturbations, the
//! robot's sensor noise), a clamped cubic spline (the references and the mapping report's
//! trajectories) and sample statistics. Imports nothing of ours.

pub mod noise;
pub mod spline;
pub mod stats;
