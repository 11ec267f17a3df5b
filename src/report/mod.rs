//! Output that no experiment owns: atomic file writes ([`output`]: a reader never sees half a
//! file), the one writer of CSV files with a time axis ([`series`]) and the PNG figure
//! renderer ([`plot`]), and what an output records of what made it ([`provenance`]). Imports
//! nothing of ours.

pub mod folder;
pub mod lock;
pub mod measured;
pub mod output;
pub mod plot;
pub mod provenance;
pub mod series;
