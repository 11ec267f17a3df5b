//! The studies the command line runs on top of single experiments: parameter sweeps
//! ([`sweep`]), the sampling study ([`sampling`]), the gain searches ([`tuning`]), the tick
//! benchmark ([`bench`](mod@bench)), the model's facts ([`inspect`]), the paper's figures from runs
//! ([`figures`]) and `reproduce`, which runs them all into `results/` ([`reproduce`], each one a [`study::Study`]), the
//! paper's experiments again under the hardware profile ([`hardware`]), and sets the numbers
//! beside the paper's ([`paper`]) and decides its claims ([`claims`]), and the robustness and
//! model-mismatch sweeps over the plant ([`robustness`]), MPPI's variants ([`variants`]), every controller side by side ([`comparison`]), the fault scenarios ([`faults`]), the actuator-loop model's identification ([`identify`]), and MuJoCo-rendered clips of a run ([`render`]). [`paths`] says where inputs and results live.
//!
//! May import everything below it; nothing below imports it.

pub mod actuator;
pub mod bench;
pub mod check;
pub mod claims;
pub mod comparison;
pub mod faults;
pub mod figures;
pub mod hardware;
pub mod identify;
pub mod inspect;
pub mod literal;
pub mod mapping_study;
pub mod paper;
pub mod paths;
pub mod population;
pub mod protocol;
pub mod realtime;
pub mod render;
pub mod reproduce;
pub mod robustness;
pub mod sampling;
// The trait's module is named after what it declares, inside `study`.
#[allow(clippy::module_inception)]
pub mod study;
pub mod summary;
pub mod sweep;
pub mod timing;
pub mod tuning;
pub mod variants;
