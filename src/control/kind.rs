//! What a controller kind is: the entry a kind's own file defines ([`ControllerKind`]), what
//! every controller of a run shares ([`BuildContext`]), and the one way a kind reads its
//! settings table ([`parse_settings`]). [`crate::control::registry`] lists the kinds.

use std::fmt;
use std::sync::Arc;

use serde::de::DeserializeOwned;

use crate::control::Controller;
use crate::mapping::Mapping;

/// What every controller of a run shares.
#[derive(Clone)]
pub struct BuildContext {
    /// The actuator-joint mapping the controllers see the joints through.
    pub mapping: Arc<dyn Mapping>,
    /// The scenario's seed: every random draw of a controller comes from it.
    pub seed: u64,
    /// Whether the controller stops its work at its wall-clock deadline (MPPI's 0.85 ms
    /// timeout). Off in offline runs, so the commands do not depend on the machine's load;
    /// on under `--realtime` or `enforce_deadline = true`.
    pub enforce_deadline: bool,
}

/// One controller kind.
pub struct ControllerKind {
    /// The `kind` a scenario names it by ("mppi").
    pub kind: &'static str,
    /// How reports name it for people ("MPPI").
    pub label: &'static str,
    /// The colour its first controller in a figure is drawn in, RGB (the paper's: MPPI blue,
    /// PD orange); further controllers of the kind take the next free colour of the palette.
    pub colour: [u8; 3],
    /// Whether its commands depend on the seed (a sweep then runs it once per seed).
    pub seeded: bool,
    /// Checks a settings table (the `[[controller]]` table less `kind` and `name`): parses
    /// it, refusing unknown keys, and validates the values. The message names the key.
    pub check: fn(&toml::Table) -> Result<(), String>,
    /// Builds a controller from a checked settings table.
    pub build: fn(&toml::Table, &BuildContext) -> anyhow::Result<Box<dyn Controller>>,
    /// The settings a sweep may vary, in grid order (the first varies slowest), with their
    /// symbols and what values they take: the one list that sweep files, `--set` paths and
    /// the command line's axis flags are checked against.
    pub settings: &'static [Setting],
    /// Every setting's value in effect for a checked table (the table's, else the default),
    /// as a table: what a sweep writes in its settings columns.
    pub effective: fn(&toml::Table) -> Result<toml::Table, String>,
}

/// What values a sweepable setting takes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SettingValue {
    /// A real number.
    Real,
    /// A whole number >= 1 (N, T).
    Count,
    /// A real number applied to both entries of a pair (e.g. R on both actuators).
    Pair,
    /// One of these names (a categorical setting, e.g. the sampling scheme).
    Choice(&'static [&'static str]),
}

/// One sweepable setting of a kind.
#[derive(Debug, PartialEq)]
pub struct Setting {
    /// Its key in the kind's settings table (the field name).
    pub name: &'static str,
    /// The paper's symbol, for plot labels ("lambda"); the name if it has none.
    pub symbol: &'static str,
    /// What values it takes.
    pub value: SettingValue,
}

/// A kind's settings struct: read from its table by serde (defaults for what is missing) and
/// checked by its own rules. [`check_settings`] and [`effective_settings`] turn it into a
/// kind's `check` and `effective`.
pub trait KindSettings: DeserializeOwned + serde::Serialize {
    /// Checks every value.
    ///
    /// # Errors
    /// A message naming the first bad field.
    fn check(&self) -> Result<(), String>;
}

/// [`ControllerKind::check`] for a settings struct: parsed and checked.
///
/// # Errors
/// The parse's or the check's message.
pub fn check_settings<S: KindSettings>(table: &toml::Table) -> Result<(), String> {
    parse_settings::<S>(table)?.check()
}

/// [`ControllerKind::effective`] for a settings struct: parsed (defaults filled in) and
/// written back as a table.
///
/// # Errors
/// The parse's message, or a struct that cannot be written as TOML.
pub fn effective_settings<S: KindSettings>(table: &toml::Table) -> Result<toml::Table, String> {
    let s: S = parse_settings(table)?;
    toml::Table::try_from(&s).map_err(|e| e.to_string())
}

impl fmt::Debug for ControllerKind {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.kind)
    }
}

/// Parses a settings table into a kind's settings struct (serde, so an unknown key or a value
/// of the wrong type is refused with toml's message, which names the key), refusing `seed`.
///
/// # Errors
/// toml's message, or the `seed` refusal.
pub fn parse_settings<S: DeserializeOwned>(table: &toml::Table) -> Result<S, String> {
    if table.contains_key("seed") {
        return Err(
            "`seed` is not a controller setting: the scenario's top-level `seed` seeds every \
             controller"
                .into(),
        );
    }
    toml::Value::Table(table.clone())
        .try_into()
        .map_err(|e: toml::de::Error| e.to_string().trim_end().to_string())
}
