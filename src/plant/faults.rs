//! Faults as scenarios: the scenario's `[[faults]]` tables, events that a real robot's
//! hardware (or its compute) suffers for a while, injected by the robot interface
//! ([`crate::plant::robot::Robot`]) between MuJoCo and the controller.
//!
//! ```toml
//! [[faults]]
//! kind = "encoder_dropout"   # see the table below
//! motor = "left"             # "left", "right" or "both" (the default); not for mapping_fail
//! start_s = 1.5              # when it starts, s (inside the run)
//! duration_s = 0.05          # how long it lasts, s (to the end of the run at most)
//! ```
//!
//! | kind | what happens on the faulty motor(s) | its key |
//! |---|---|---|
//! | `encoder_freeze` | the encoder stops: angle and velocity read their value of the tick before the fault (the drive's velocity difference then reads 0) | |
//! | `encoder_dropout` | the reading is lost: the controller is shown NaN for that motor's angle and velocity | |
//! | `encoder_jump` | the angle reads `size_rad` off (a miscount, a glitch); the stages after it (count, difference) see it | `size_rad` |
//! | `torque_loss` | the motor applies no torque (a tripped drive) | |
//! | `torque_scale` | the motor applies `scale` times the torque asked (0.5: a phase lost) | `scale` |
//! | `torque_spike` | `torque_nm` is added to the torque asked (the motor's saturation still applies) | `torque_nm` |
//! | `mapping_fail` | the controllers' actuator-joint mapping returns no value (every call, the rollouts' batch too) | |
//!
//! Encoder freeze and jump act on the raw reading, before the sensor stage; a dropout acts on
//! what the sensor stage hands the controller (its filters keep running on the encoder), so
//! a dropout of the *reading* never poisons a filter with NaN. The torque faults act after the
//! actuator stage, before the plant's saturation. A fault is active from the tick nearest
//! `start_s` to the one nearest `start_s + duration_s` (excluded), at least one tick; it starts
//! at [`MIN_START_S`] at the earliest.
//!
//! What each controller does about a fault is the controller's: see
//! [`crate::control::guard`]. Nothing here allocates per tick.

use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};

use nalgebra::Vector2;
use serde::Serialize;

use crate::types::Measurement;

/// The earliest a fault may start, s: after the first tick at 1 kHz, so that every controller
/// starts from a real reading.
pub const MIN_START_S: f64 = 0.001;
/// Largest encoder jump accepted, rad (beyond it the encoder reads another revolution).
pub const MAX_JUMP_RAD: f64 = 1.0;
/// Largest torque scale accepted.
pub const MAX_TORQUE_SCALE: f64 = 10.0;
/// Largest torque spike accepted, N m.
pub const MAX_SPIKE_NM: f64 = 1000.0;

/// What goes wrong.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum FaultKind {
    /// The encoder's reading stops at its last value.
    EncoderFreeze,
    /// The reading is lost (NaN).
    EncoderDropout,
    /// The angle reads `size_rad` off.
    EncoderJump {
        /// The offset, rad.
        size_rad: f64,
    },
    /// No torque.
    TorqueLoss,
    /// The torque scaled.
    TorqueScale {
        /// The factor (0.5: halved).
        scale: f64,
    },
    /// A torque added.
    TorqueSpike {
        /// The torque added, N m.
        torque_nm: f64,
    },
    /// The mapping returns no value.
    MappingFail,
}

impl FaultKind {
    /// The kind's name as a file writes it.
    pub fn name(&self) -> &'static str {
        match self {
            Self::EncoderFreeze => "encoder_freeze",
            Self::EncoderDropout => "encoder_dropout",
            Self::EncoderJump { .. } => "encoder_jump",
            Self::TorqueLoss => "torque_loss",
            Self::TorqueScale { .. } => "torque_scale",
            Self::TorqueSpike { .. } => "torque_spike",
            Self::MappingFail => "mapping_fail",
        }
    }

    /// Every kind's name, for messages.
    pub const NAMES: &'static str = "encoder_freeze, encoder_dropout, encoder_jump, torque_loss, \
                                     torque_scale, torque_spike, mapping_fail";
}

/// One fault of a scenario.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct FaultSpec {
    /// What goes wrong.
    #[serde(flatten)]
    pub kind: FaultKind,
    /// Which motors: `[left, right]` (both false for `mapping_fail`).
    pub motors: [bool; 2],
    /// When it starts, s.
    pub start_s: f64,
    /// How long it lasts, s.
    pub duration_s: f64,
}

impl FaultSpec {
    /// Reads one `[[faults]]` table, refusing unknown keys and bad values (the message names
    /// the key); `duration_s` is the run's, which the fault must start inside.
    ///
    /// # Errors
    /// A message naming the key.
    pub fn from_table(mut table: toml::Table, run_duration_s: f64) -> Result<Self, String> {
        let kind_name = match table.remove("kind") {
            Some(toml::Value::String(s)) => s,
            Some(v) => {
                return Err(format!(
                    "kind = {v} is not a fault kind (one of: {})",
                    FaultKind::NAMES
                ));
            }
            None => return Err(format!("no `kind` (one of: {})", FaultKind::NAMES)),
        };
        let mut number = |key: &str| -> Result<Option<f64>, String> {
            match table.remove(key) {
                None => Ok(None),
                Some(toml::Value::Float(v)) => Ok(Some(v)),
                Some(toml::Value::Integer(v)) => Ok(Some(v as f64)),
                Some(v) => Err(format!("{key} = {v} is not a number")),
            }
        };
        let start_s = number("start_s")?.ok_or("no `start_s` (when the fault starts, s)")?;
        let duration_s = number("duration_s")?;
        let required = |v: Option<f64>, key: &str, what: &str| {
            v.ok_or_else(|| format!("a {kind_name} fault needs `{key}` ({what})"))
        };
        let kind = match kind_name.as_str() {
            "encoder_freeze" => FaultKind::EncoderFreeze,
            "encoder_dropout" => FaultKind::EncoderDropout,
            "encoder_jump" => {
                let size_rad = required(number("size_rad")?, "size_rad", "the offset, rad")?;
                if !(size_rad.is_finite() && size_rad.abs() <= MAX_JUMP_RAD && size_rad != 0.0) {
                    return Err(format!(
                        "size_rad = {size_rad} must be non-zero and within +-{MAX_JUMP_RAD} rad"
                    ));
                }
                FaultKind::EncoderJump { size_rad }
            }
            "torque_loss" => FaultKind::TorqueLoss,
            "torque_scale" => {
                let scale = required(number("scale")?, "scale", "the factor, e.g. 0.5")?;
                if !(scale.is_finite() && (0.0..=MAX_TORQUE_SCALE).contains(&scale)) {
                    return Err(format!(
                        "scale = {scale} must be 0 to {MAX_TORQUE_SCALE} (0 is torque_loss)"
                    ));
                }
                FaultKind::TorqueScale { scale }
            }
            "torque_spike" => {
                let torque_nm =
                    required(number("torque_nm")?, "torque_nm", "the torque added, N m")?;
                if !(torque_nm.is_finite() && torque_nm.abs() <= MAX_SPIKE_NM && torque_nm != 0.0) {
                    return Err(format!(
                        "torque_nm = {torque_nm} must be non-zero and within +-{MAX_SPIKE_NM} N m"
                    ));
                }
                FaultKind::TorqueSpike { torque_nm }
            }
            "mapping_fail" => FaultKind::MappingFail,
            other => {
                return Err(format!(
                    "kind = \"{other}\" is not a fault kind (one of: {})",
                    FaultKind::NAMES
                ));
            }
        };
        let motor = match table.remove("motor") {
            None => None,
            Some(toml::Value::String(s)) => Some(s),
            Some(v) => {
                return Err(format!(
                    "motor = {v} must be \"left\", \"right\" or \"both\""
                ));
            }
        };
        let motors = match (kind, motor.as_deref()) {
            (FaultKind::MappingFail, None) => [false, false],
            (FaultKind::MappingFail, Some(_)) => {
                return Err("a mapping_fail fault has no `motor`: the mapping serves both".into());
            }
            (_, None | Some("both")) => [true, true],
            (_, Some("left")) => [true, false],
            (_, Some("right")) => [false, true],
            (_, Some(other)) => {
                return Err(format!(
                    "motor = \"{other}\" must be \"left\", \"right\" or \"both\""
                ));
            }
        };
        if let Some(key) = table.keys().next() {
            return Err(format!(
                "unknown key `{key}` for a {kind_name} fault (its keys: kind, start_s, duration_s{}{})",
                if kind == FaultKind::MappingFail {
                    ""
                } else {
                    ", motor"
                },
                match kind {
                    FaultKind::EncoderJump { .. } => ", size_rad",
                    FaultKind::TorqueScale { .. } => ", scale",
                    FaultKind::TorqueSpike { .. } => ", torque_nm",
                    _ => "",
                }
            ));
        }
        // A mapping failure lasts one tick unless told otherwise.
        let duration_s = match (kind, duration_s) {
            (_, Some(d)) => d,
            (FaultKind::MappingFail, None) => 0.001,
            (_, None) => return Err("no `duration_s` (how long the fault lasts, s)".into()),
        };
        if !(start_s.is_finite() && start_s < run_duration_s) {
            return Err(format!(
                "start_s = {start_s} is not inside the run (0 to {run_duration_s} s): the fault \
                 would never happen"
            ));
        }
        if start_s < MIN_START_S {
            return Err(format!(
                "start_s = {start_s} is before {MIN_START_S} s: the controllers start from the \
                 first reading, which a fault must not replace"
            ));
        }
        if !(duration_s.is_finite() && duration_s > 0.0) {
            return Err(format!(
                "duration_s = {duration_s} must be a positive number of seconds"
            ));
        }
        Ok(Self {
            kind,
            motors,
            start_s,
            // A fault that outlasts the run lasts to its end.
            duration_s: duration_s.min(run_duration_s - start_s),
        })
    }

    /// Whether the fault is active on tick `k` of a run at tick `dt` (s): [`active_ticks`].
    #[inline]
    pub fn active_on(&self, k: usize, dt: f64) -> bool {
        active_ticks(self.start_s, self.duration_s, dt).contains(&k)
    }

    /// When it ends, s.
    pub fn end_s(&self) -> f64 {
        self.start_s + self.duration_s
    }

    /// One line for people: "encoder_dropout on the left motor, 1.500-1.550 s".
    pub fn describe(&self) -> String {
        let on = match self.motors {
            [true, true] => " on both motors",
            [true, false] => " on the left motor",
            [false, true] => " on the right motor",
            [false, false] => "",
        };
        let size = match self.kind {
            FaultKind::EncoderJump { size_rad } => format!(" by {:+} mrad", size_rad * 1e3),
            FaultKind::TorqueScale { scale } => format!(" x{scale}"),
            FaultKind::TorqueSpike { torque_nm } => format!(" {torque_nm:+} N m"),
            _ => String::new(),
        };
        format!(
            "{}{size}{on}, {:.3}-{:.3} s",
            self.kind.name(),
            self.start_s,
            self.end_s()
        )
    }
}

/// The ticks (at tick `dt`, s) of something that starts at `start_s` and lasts `duration_s`
/// (a fault, a push): from the tick nearest `start_s` to the one nearest its end (excluded),
/// at least one, so that one shorter than a tick still happens.
#[inline]
pub fn active_ticks(start_s: f64, duration_s: f64, dt: f64) -> std::ops::Range<usize> {
    let first = (start_s / dt).round() as usize;
    let last = (((start_s + duration_s) / dt).round() as usize).max(first + 1);
    first..last
}

/// The switch a faulty mapping reads (set while a `mapping_fail` fault is active).
pub type MappingSwitch = Arc<AtomicBool>;

/// A run's faults, applied tick by tick: [`Faults::begin_tick`], then the encoder
/// ([`Faults::raw_reading`], [`Faults::reading`]) and torque ([`Faults::torque`]) stages.
#[derive(Debug, Clone, Default)]
pub struct Faults {
    specs: Vec<FaultSpec>,
    /// Per fault: whether it is active this tick.
    active: Vec<bool>,
    /// Per fault: the reading held by a freeze (taken on its first tick).
    held: Vec<Option<Measurement>>,
    /// The switch of the controllers' faulty mapping, when a fault needs it.
    switch: Option<MappingSwitch>,
    /// The encoders' raw reading of the last tick (what a freeze holds).
    last_raw: Option<Measurement>,
    dt: f64,
}

impl Faults {
    /// The faults of a run at tick `dt` (s); `switch` is the faulty mapping's, needed when a
    /// spec is a `mapping_fail`.
    ///
    /// # Panics
    /// A `mapping_fail` spec without a switch (a caller's bug: [`Faults::needs_switch`]).
    pub fn new(specs: &[FaultSpec], dt: f64, switch: Option<MappingSwitch>) -> Self {
        assert!(
            switch.is_some() || !Self::needs_switch(specs),
            "a mapping_fail fault needs the faulty mapping's switch"
        );
        Self {
            specs: specs.to_vec(),
            active: vec![false; specs.len()],
            held: vec![None; specs.len()],
            switch,
            last_raw: None,
            dt,
        }
    }

    /// Whether `specs` need a faulty mapping.
    pub fn needs_switch(specs: &[FaultSpec]) -> bool {
        specs.iter().any(|s| s.kind == FaultKind::MappingFail)
    }

    /// Whether there is any fault.
    pub fn is_empty(&self) -> bool {
        self.specs.is_empty()
    }

    /// The specs.
    pub fn specs(&self) -> &[FaultSpec] {
        &self.specs
    }

    /// Starts an episode: no fault active, nothing held.
    pub fn reset(&mut self) {
        self.active.fill(false);
        self.held.fill(None);
        self.last_raw = None;
        if let Some(s) = &self.switch {
            s.store(false, Ordering::Relaxed);
        }
    }

    /// Marks the faults active at tick `k` and sets the mapping's switch.
    #[inline]
    pub fn begin_tick(&mut self, k: usize) {
        let mut mapping_fails = false;
        for (i, s) in self.specs.iter().enumerate() {
            let on = s.active_on(k, self.dt);
            if !on {
                self.held[i] = None;
            }
            self.active[i] = on;
            mapping_fails |= on && s.kind == FaultKind::MappingFail;
        }
        if let Some(s) = &self.switch {
            s.store(mapping_fails, Ordering::Relaxed);
        }
    }

    /// The encoders' raw reading after a freeze or a jump.
    #[inline]
    pub fn raw_reading(&mut self, truth: Measurement) -> Measurement {
        // A freeze holds the encoder's last reading before it: the previous tick's.
        let previous = self.last_raw.replace(truth).unwrap_or(truth);
        let mut m = truth;
        for (i, s) in self.specs.iter().enumerate() {
            if !self.active[i] {
                continue;
            }
            match s.kind {
                FaultKind::EncoderFreeze => {
                    let held = *self.held[i].get_or_insert(previous);
                    for j in 0..2 {
                        if s.motors[j] {
                            m.psi[j] = held.psi[j];
                            m.psi_dot[j] = held.psi_dot[j];
                        }
                    }
                }
                FaultKind::EncoderJump { size_rad } => {
                    for j in 0..2 {
                        if s.motors[j] {
                            m.psi[j] += size_rad;
                        }
                    }
                }
                _ => {}
            }
        }
        m
    }

    /// What the controller is shown after a dropout.
    #[inline]
    pub fn reading(&self, mut m: Measurement) -> Measurement {
        for (i, s) in self.specs.iter().enumerate() {
            if self.active[i] && s.kind == FaultKind::EncoderDropout {
                for j in 0..2 {
                    if s.motors[j] {
                        m.psi[j] = f64::NAN;
                        m.psi_dot[j] = f64::NAN;
                    }
                }
            }
        }
        m
    }

    /// The torque the motors are asked for after a loss, a scale or a spike.
    #[inline]
    pub fn torque(&self, mut tau: Vector2<f64>) -> Vector2<f64> {
        for (i, s) in self.specs.iter().enumerate() {
            if !self.active[i] {
                continue;
            }
            for j in 0..2 {
                if s.motors[j] {
                    match s.kind {
                        FaultKind::TorqueLoss => tau[j] = 0.0,
                        FaultKind::TorqueScale { scale } => tau[j] *= scale,
                        FaultKind::TorqueSpike { torque_nm } => tau[j] += torque_nm,
                        _ => {}
                    }
                }
            }
        }
        tau
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn spec(text: &str) -> Result<FaultSpec, String> {
        FaultSpec::from_table(text.parse().unwrap(), 3.0)
    }

    fn m(l: f64, r: f64) -> Measurement {
        Measurement {
            psi: Vector2::new(l, r),
            psi_dot: Vector2::new(10.0 * l, 10.0 * r),
        }
    }

    #[test]
    fn a_fault_table_is_read_and_its_mistakes_are_named() {
        let s = spec("kind = 'encoder_jump'\nmotor = 'right'\nstart_s = 1.5\nduration_s = 0.05\nsize_rad = 0.02").unwrap();
        assert_eq!(s.kind, FaultKind::EncoderJump { size_rad: 0.02 });
        assert_eq!(s.motors, [false, true]);
        assert_eq!(
            s.describe(),
            "encoder_jump by +20 mrad on the right motor, 1.500-1.550 s"
        );
        // A mapping failure lasts one tick by default and names no motor.
        let f = spec("kind = 'mapping_fail'\nstart_s = 1").unwrap();
        assert_eq!((f.duration_s, f.motors), (0.001, [false, false]));
        // A fault that outlasts the run ends with it.
        assert_eq!(
            spec("kind = 'torque_loss'\nstart_s = 2\nduration_s = 9")
                .unwrap()
                .duration_s,
            1.0
        );
        for (text, needle) in [
            (
                "kind = 'encoder_melt'\nstart_s = 1\nduration_s = 0.1",
                "not a fault kind",
            ),
            ("start_s = 1\nduration_s = 0.1", "no `kind`"),
            ("kind = 'torque_loss'\nduration_s = 0.1", "no `start_s`"),
            ("kind = 'torque_loss'\nstart_s = 1", "no `duration_s`"),
            (
                "kind = 'torque_loss'\nstart_s = 3\nduration_s = 0.1",
                "not inside the run",
            ),
            (
                "kind = 'torque_loss'\nstart_s = -1\nduration_s = 0.1",
                "before 0.001 s",
            ),
            (
                "kind = 'torque_loss'\nstart_s = 0\nduration_s = 0.1",
                "before 0.001 s: the controllers start from the first reading",
            ),
            (
                "kind = 'torque_loss'\nstart_s = 1\nduration_s = 0",
                "positive",
            ),
            (
                "kind = 'torque_loss'\nstart_s = 1\nduration_s = nan",
                "positive",
            ),
            (
                "kind = 'torque_loss'\nstart_s = 1\nduration_s = 0.1\nmotor = 'middle'",
                "\"left\", \"right\" or \"both\"",
            ),
            (
                "kind = 'torque_loss'\nstart_s = 1\nduration_s = 0.1\nscale = 2",
                "unknown key `scale`",
            ),
            (
                "kind = 'torque_scale'\nstart_s = 1\nduration_s = 0.1",
                "needs `scale`",
            ),
            (
                "kind = 'torque_scale'\nstart_s = 1\nduration_s = 0.1\nscale = -1",
                "0 to 10",
            ),
            (
                "kind = 'torque_spike'\nstart_s = 1\nduration_s = 0.1\ntorque_nm = 1e9",
                "within +-1000",
            ),
            (
                "kind = 'encoder_jump'\nstart_s = 1\nduration_s = 0.1\nsize_rad = 7",
                "within +-1",
            ),
            (
                "kind = 'mapping_fail'\nstart_s = 1\nmotor = 'left'",
                "has no `motor`",
            ),
        ] {
            let e = spec(text).unwrap_err();
            assert!(e.contains(needle), "{text}: {e}");
        }
    }

    #[test]
    fn each_fault_acts_on_its_motor_inside_its_window_only() {
        let specs: Vec<FaultSpec> = [
            "kind = 'encoder_freeze'\nmotor = 'left'\nstart_s = 0.002\nduration_s = 0.003",
            "kind = 'encoder_dropout'\nmotor = 'right'\nstart_s = 0.010\nduration_s = 0.002",
            "kind = 'torque_scale'\nstart_s = 0.002\nduration_s = 0.001\nscale = 0.5",
            "kind = 'mapping_fail'\nstart_s = 0.004",
        ]
        .iter()
        .map(|t| spec(t).unwrap())
        .collect();
        let switch = MappingSwitch::default();
        let mut f = Faults::new(&specs, 0.001, Some(Arc::clone(&switch)));
        f.reset();
        let mut seen = Vec::new();
        for k in 0..14 {
            f.begin_tick(k);
            let truth = m(k as f64, -(k as f64));
            let raw = f.raw_reading(truth);
            let shown = f.reading(raw);
            let tau = f.torque(Vector2::new(2.0, 4.0));
            seen.push((raw, shown, tau, switch.load(Ordering::Relaxed)));
        }
        // The freeze holds the left reading of tick 1, the last before it, on ticks 2-4, then
        // lets go.
        for k in 2..5 {
            assert_eq!(seen[k].0.psi[0], 1.0, "tick {k}");
            assert_eq!(seen[k].0.psi_dot[0], 10.0);
            assert_eq!(seen[k].0.psi[1], -(k as f64), "the right motor reads on");
        }
        assert_eq!(seen[5].0.psi[0], 5.0);
        // The dropout hides the right reading on ticks 10-11 only.
        for (k, s) in seen.iter().enumerate() {
            let lost = (10..12).contains(&k);
            assert_eq!(s.1.psi[1].is_nan(), lost, "tick {k}");
            assert_eq!(s.1.psi_dot[1].is_nan(), lost, "tick {k}");
            assert!(s.1.psi[0].is_finite());
            // The scale halves both torques on tick 2 only; the mapping fails on tick 4 only.
            let tau = if k == 2 { [1.0, 2.0] } else { [2.0, 4.0] };
            assert_eq!(s.2, Vector2::from(tau), "tick {k}");
            assert_eq!(s.3, k == 4, "tick {k}");
        }
        // A new episode starts with nothing held and the switch off.
        switch.store(true, Ordering::Relaxed);
        f.reset();
        assert!(!switch.load(Ordering::Relaxed));
    }

    #[test]
    fn loss_and_spike_set_and_add() {
        let loss =
            spec("kind = 'torque_loss'\nmotor = 'right'\nstart_s = 0.001\nduration_s = 1").unwrap();
        let spike = spec(
            "kind = 'torque_spike'\nmotor = 'left'\nstart_s = 0.001\nduration_s = 1\ntorque_nm = -30",
        )
        .unwrap();
        let jump = spec("kind = 'encoder_jump'\nstart_s = 0.001\nduration_s = 1\nsize_rad = 0.25")
            .unwrap();
        let mut f = Faults::new(&[loss, spike, jump], 0.001, None);
        f.begin_tick(0);
        assert_eq!(
            f.torque(Vector2::new(5.0, 5.0)),
            Vector2::new(5.0, 5.0),
            "not yet"
        );
        f.begin_tick(1);
        assert_eq!(f.torque(Vector2::new(5.0, 5.0)), Vector2::new(-25.0, 0.0));
        let raw = f.raw_reading(m(0.5, 1.0));
        assert_eq!(raw.psi, Vector2::new(0.75, 1.25));
        assert_eq!(
            raw.psi_dot,
            Vector2::new(5.0, 10.0),
            "a jump leaves the velocity"
        );
    }
}
