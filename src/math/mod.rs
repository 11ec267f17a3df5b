//! Numerics that no subsystem owns: counter-keyed random streams (MPPI's perturbations, the
//! robot's sensor noise), a vectorised counter-based standard-normal generator (Box-Muller), a
//! vectorisable e^x (MPPI's weights), a clamped cubic spline (the references and the mapping
//! report's trajectories), sample statistics and the first-order low-pass coefficient. Imports
//! nothing of ours.

pub mod exp;
pub mod filter;
pub mod noise;
pub mod normal;
pub mod spline;
pub mod stats;
