//! Numerics that no subsystem owns: a clamped cubic spline (the references and the mapping
//! report's trajectories) and sample statistics. Imports nothing of ours.

pub mod spline;
pub mod stats;
