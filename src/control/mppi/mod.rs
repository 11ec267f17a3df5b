//! The MPPI actuation controller of the paper (Sec. III-C, Algorithm 1).
//!
//! The MPPI state is the actuator angle pair psi = (psi_left, psi_right) and the control input
//! u is the desired actuator velocity psi_dot^d. Each control tick:
//!
//! 1. psi_0 <- measured psi; draw perturbations dpsi_dot_{n,h} ~ N(0, nu) for every rollout
//!    n < N and step h < T. By default they come in antithetic pairs, dpsi_dot_{2k+1} =
//!    -dpsi_dot_{2k} (see [`Sampling`]): every sequence is still N(0, nu), and the noise that
//!    independent draws leave in the update of step 5 cancels at rest.
//! 2. Roll out, Eq. (5): psi_{n,h+1} = psi_{n,h} + (u_h + dpsi_dot_{n,h}) dt, where u is the
//!    nominal sequence warm-started from the previous tick.
//! 3. Map every rollout state to the joint space, q_{n,h+1} = f(psi_{n,h+1})
//!    ([`Mapping::joint_batch`](crate::mapping::Mapping::joint_batch)): rollouts are judged in joint space, not actuator space.
//! 4. Cost, Eqs. (6) and (3), summed over the horizon into S_n:
//!
//!    l = w_track |q^d - q(psi)|^2 + P * I[q(psi) outside the limits]
//!      + (1 - 1/nu)/2 du^T R du + u^T R du + 1/2 u^T R u,
//!
//!    with u replaced by u - u_ref, u_ref = J^-1 q_dot^d, under
//!    [`MppiSettings::velocity_feedforward`] (off by default).
//!
//!    A rollout state the mapping cannot evaluate (NaN: outside its workspace) makes
//!    S_n = +inf, and so does any other non-finite cost.
//!
//! 5. Update, Eq. (4): w_n = exp(-(S_n - S_min)/lambda) / sum_m exp(-(S_m - S_min)/lambda),
//!    u_h <- u_h + sum_n w_n du_{n,h}.
//! 6. Output psi_dot^d = u_0, psi^d <- psi^d + u_0 dt, and the actuator PD
//!    tau = Kp (psi^d - psi) + Kd (psi_dot^d - psi_dot), psi^d starting at the measured psi
//!    on reset; then shift u one step for the next tick's warm start, u_h <- u_{h+1} with the
//!    last element repeated (or zero, [`MppiSettings::shift`]).
//!
//! Each departure from the literal Algorithm 1 is a setting (`rollout_origin`, `sampling`,
//! `shift`, `control_cost`), and `preset = "paper_literal"` sets all four to the literal
//! reading ([`PRESETS`]).
//!
//! Rollouts are evaluated in chunks (sample, roll out, batch-map, cost), and the wall clock is
//! checked between chunks: past the deadline (the paper's 0.85 ms timeout) the tick stops and
//! updates u from the rollouts it has (an "anytime" MPPI). Every buffer lives in a cache
//! allocated once in [`Mppi::new`]; a tick allocates nothing (`tests/mppi_alloc.rs` counts).
//! With `threads` > 1 the chunks are shared out over a worker pool built once with the
//! controller ([`crate::control::pool`]). Rollout n's draws depend only on (seed, tick k, n) (its
//! own random stream, or its pair's, [`crate::math::noise`]), so neither the chunk size nor the
//! thread count changes a command.

mod actuator;
mod controller;
pub mod model;
#[cfg(test)]
mod reference_tests;
mod rollout;
mod settings;
#[cfg(test)]
mod tests;
mod weights;

pub use controller::Mppi;
pub use model::ActuatorModel;
pub use rollout::TickPhases;
pub use settings::{
    ControlCost, MAX_ROLLOUT_REACH_RAD, MAX_ROLLOUT_STEPS, MAX_TEMPERATURE, MAX_THREADS,
    MIN_TEMPERATURE, MppiSettings, RolloutModel, RolloutOrigin, Sampling, Shift,
};

use crate::control::kind::{BuildContext, ControllerKind, KindSettings, parse_config};
use crate::settings::{SettingError, Settings};

/// The names of the sampling schemes ([`Sampling`]), as scenario files write them.
pub const SAMPLING_NAMES: [&str; 2] = ["antithetic", "independent"];
/// The names of the warm starts ([`Shift`]).
pub const SHIFT_NAMES: [&str; 2] = ["repeat", "zero"];
/// The names of the control-cost forms ([`ControlCost`]).
pub const CONTROL_COST_NAMES: [&str; 2] = ["eq3", "information"];
/// The names of the rollout origins ([`RolloutOrigin`]).
pub const ORIGIN_NAMES: [&str; 3] = ["desired", "measured", "predicted"];
/// The names of the rollout models ([`RolloutModel`]).
pub const ROLLOUT_MODEL_NAMES: [&str; 2] = ["kinematic", "actuator"];

/// The key of an MPPI table that names a preset ([`PRESETS`]); read, and removed, before the
/// table is parsed into [`MppiSettings`], so it is not one of its fields.
pub const PRESET_KEY: &str = "preset";

/// The presets an MPPI table may name (`preset = "..."`): each a set of settings the table's
/// own keys then override.
///
/// `paper_literal`: Algorithm 1 as the paper and the reference implementations write it:
/// rollouts from the measured psi, independent draws, the zero-fill shift and the
/// information-theoretic control cost (offline the deadline is off, as for every MPPI).
pub const PRESETS: [(&str, &str); 1] = [(
    "paper_literal",
    "rollout_origin = \"measured\"\nsampling = \"independent\"\nshift = \"zero\"\ncontrol_cost = \"information\"\n",
)];

/// The table with its `preset` (if any) expanded: the preset's settings, then the table's
/// own keys (the paper's symbols, `lambda = 1.0` for `temperature`, are the fields' aliases).
///
/// # Errors
/// An unknown preset, naming the valid ones.
pub fn with_preset(table: &toml::Table) -> Result<toml::Table, SettingError> {
    let mut own = table.clone();
    let Some(preset) = own.remove(PRESET_KEY) else {
        return Ok(own);
    };
    let names: Vec<&str> = PRESETS.iter().map(|(n, _)| *n).collect();
    let Some((_, text)) = PRESETS.iter().find(|(n, _)| preset.as_str() == Some(n)) else {
        return Err(SettingError::Other(format!(
            "preset = {preset} is not an MPPI preset (one of: {})",
            names.join(", ")
        )));
    };
    let mut base: toml::Table = text.parse().expect("a valid preset");
    base.extend(own);
    Ok(base)
}

/// The key of an MPPI table that names a model file (`model_file = "path"`, relative to the
/// working directory): its `[model]` table, as `ankle-mppi identify` writes it, becomes the
/// table's `[controller.model]`, whose own keys then override the file's. Read, and removed,
/// before the table is parsed, like [`PRESET_KEY`].
pub const MODEL_FILE_KEY: &str = "model_file";

/// The table with its `model_file` (if any) read into its `model` table.
///
/// # Errors
/// A file that cannot be read, is no TOML, or has no `[model]` table, naming the file.
pub fn with_model_file(table: &toml::Table) -> Result<toml::Table, SettingError> {
    let mut own = table.clone();
    let Some(path) = own.remove(MODEL_FILE_KEY) else {
        return Ok(own);
    };
    let Some(path) = path.as_str() else {
        return Err(SettingError::Other(format!(
            "{MODEL_FILE_KEY} = {path} must be a file's path (a string)"
        )));
    };
    let text = std::fs::read_to_string(path).map_err(|e| {
        SettingError::Other(format!(
            "{MODEL_FILE_KEY} = \"{path}\": cannot read it: {e}"
        ))
    })?;
    let file: toml::Table = text.parse().map_err(|e| {
        SettingError::Other(format!("{MODEL_FILE_KEY} = \"{path}\": not TOML: {e}"))
    })?;
    let Some(toml::Value::Table(mut model)) = file.get("model").cloned() else {
        return Err(SettingError::Other(format!(
            "{MODEL_FILE_KEY} = \"{path}\": the file has no [model] table"
        )));
    };
    match own.remove("model") {
        Some(toml::Value::Table(keys)) => model.extend(keys),
        Some(other) => {
            return Err(SettingError::WrongType {
                path: "model".into(),
                value: other.to_string(),
                expected: "a table".into(),
            });
        }
        None => {}
    }
    own.insert("model".into(), toml::Value::Table(model));
    Ok(own)
}

impl KindSettings for MppiSettings {
    fn kind() -> &'static ControllerKind {
        &KIND
    }
    fn check(&self) -> Result<(), SettingError> {
        self.validate()
    }
    /// The scenario's seed seeds the perturbations; with the deadline not enforced (offline
    /// runs) every rollout is evaluated.
    fn build(&self, ctx: &BuildContext) -> anyhow::Result<Box<dyn crate::control::Controller>> {
        let mut s = self.clone();
        s.seed = ctx.seed;
        if !ctx.enforce_deadline {
            s.deadline_s = f64::INFINITY;
        }
        Ok(Box::new(Mppi::new(s, std::sync::Arc::clone(&ctx.mapping))?))
    }
}

/// MPPI in the [controller registry](crate::control::registry): `kind = "mppi"`, the table's
/// keys are the fields of [`MppiSettings`] (or the paper's symbols, their aliases) and
/// `preset`.
pub static KIND: ControllerKind = ControllerKind {
    kind: "mppi",
    label: "MPPI",
    colour: [31, 119, 180],
    seeded: true,
    parse: |table| parse_config::<MppiSettings>(&with_model_file(&with_preset(table)?)?),
    fields: MppiSettings::FIELDS,
};
