//! The training data for the actuator-joint network, swept in the simulator (paper Sec. III-B).
//!
//! Each actuator angle is swept across its full range on a grid; every motor pair that the
//! linkage can assemble inside the joint range is visited in a boustrophedon raster (so that
//! consecutive targets are neighbours) by a stiff servo, the plant settles, and the measured
//! motor angles and the true joint angles that MuJoCo settles to are recorded. Every row is
//! cross-checked against the exact Newton forward map.

use std::path::Path;
use std::time::Instant;

use nalgebra::Vector2;
use serde::{Deserialize, Serialize};

use crate::mapping::Mapping;
use crate::mapping::exact::ExactMapping;
use crate::plant::{Plant, PlantError};
use crate::report::output::{OutputError, write_atomic_with};

/// Where `ankle-mppi dataset` writes and `ankle-mppi train` reads by default.
pub const DEFAULT_DATASET: &str = "assets/mapping_dataset.csv";

/// Settings of the sweep.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct DatasetSettings {
    /// Grid points per actuator axis over the actuator range (default 201: 40,401 pairs in
    /// the box, of which about 16,800 are reachable; the reachable set is a slanted
    /// parallelogram inside the box).
    pub grid: usize,
    /// Steps held at each target before recording (default 40 ms: the servo's settling time).
    pub settle_steps: usize,
    /// Servo stiffness holding the motors, N m/rad (default 400).
    pub servo_kp: f64,
    /// Servo damping, N m s/rad (default 8: about critical with the 0.03 kg m^2 rotors).
    pub servo_kd: f64,
    /// Keep only pairs whose joint angles are this far inside the joint range, rad
    /// (default 0.005), so the foot never rests on a mechanical stop.
    pub margin_rad: f64,
}

impl Default for DatasetSettings {
    fn default() -> Self {
        Self {
            grid: 201,
            settle_steps: 40,
            servo_kp: 400.0,
            servo_kd: 8.0,
            margin_rad: 0.005,
        }
    }
}

/// Errors of the sweep and of dataset files.
#[derive(Debug, thiserror::Error)]
pub enum DatasetError {
    /// A setting is out of range.
    #[error("dataset setting '{field}' {problem}")]
    Setting {
        /// The field.
        field: &'static str,
        /// What is wrong.
        problem: &'static str,
    },
    /// The grid leaves too few reachable pairs to train on.
    #[error(
        "a grid of {grid} points per actuator gives {pairs} reachable pairs (of the {box_pairs} \
         in the actuator box; the rest cannot assemble inside the joint range); training needs \
         at least {needed}: use a grid of at least {suggested} (the default is 201)"
    )]
    TooFewPairs {
        /// Grid points per axis.
        grid: usize,
        /// Reachable pairs found.
        pairs: usize,
        /// grid^2.
        box_pairs: usize,
        /// The fewest `ankle-mppi train` accepts.
        needed: usize,
        /// The smallest grid that gives them.
        suggested: usize,
    },
    /// The plant failed.
    #[error(transparent)]
    Plant(#[from] PlantError),
    /// The model's geometry could not be read.
    #[error(transparent)]
    Kinematics(#[from] crate::plant::kinematics::KinematicsError),
    /// Writing failed.
    #[error(transparent)]
    Output(#[from] OutputError),
    /// The CSV file is unreadable or malformed.
    #[error("dataset {path}: {message}")]
    Csv {
        /// The file.
        path: String,
        /// What is wrong (with the row).
        message: String,
    },
}

/// One recorded pair: measured actuator angles and the joint angles the simulator settled to.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct DatasetRow {
    /// psi_left, rad.
    pub psi_left_rad: f64,
    /// psi_right, rad.
    pub psi_right_rad: f64,
    /// True pitch from MuJoCo, rad.
    pub pitch_rad: f64,
    /// True roll from MuJoCo, rad.
    pub roll_rad: f64,
    /// Pitch from the exact Newton forward map at the measured psi, rad (the cross-check).
    pub pitch_exact_rad: f64,
    /// Roll from the exact forward map, rad.
    pub roll_exact_rad: f64,
}

/// The rows as training samples (measured psi, true q).
pub fn samples(rows: &[DatasetRow]) -> Vec<crate::mapping::train::Sample> {
    rows.iter()
        .map(|r| crate::mapping::train::Sample {
            psi: r.psi(),
            q: r.q(),
        })
        .collect()
}

impl DatasetRow {
    /// Actuator angles (left, right).
    pub fn psi(&self) -> Vector2<f64> {
        Vector2::new(self.psi_left_rad, self.psi_right_rad)
    }
    /// True joint angles (pitch, roll).
    pub fn q(&self) -> Vector2<f64> {
        Vector2::new(self.pitch_rad, self.roll_rad)
    }
}

/// What the sweep did.
#[derive(Debug, Clone, Serialize)]
pub struct DatasetReport {
    /// Pairs in the actuator box (grid^2).
    pub box_pairs: usize,
    /// Pairs kept (reachable inside the joint range).
    pub rows: usize,
    /// Largest |q_sim - q_exact| over all rows and both joints, rad.
    pub max_disagreement_rad: f64,
    /// RMS of the same, rad.
    pub rms_disagreement_rad: f64,
    /// Simulated steps taken.
    pub steps: usize,
    /// Wall time, s.
    pub seconds: f64,
}

impl DatasetSettings {
    /// Checks every field.
    ///
    /// # Errors
    /// [`DatasetError::Setting`] naming the field.
    pub fn validate(&self) -> Result<(), DatasetError> {
        let bad = |field, problem| Err(DatasetError::Setting { field, problem });
        if self.grid < 2 {
            return bad("grid", "must be at least 2");
        }
        if self.settle_steps == 0 {
            return bad("settle_steps", "must be at least 1");
        }
        if !(self.servo_kp.is_finite() && self.servo_kp > 0.0) {
            return bad("servo_kp", "must be positive and finite");
        }
        if !(self.servo_kd.is_finite() && self.servo_kd >= 0.0) {
            return bad("servo_kd", "must be non-negative and finite");
        }
        if !(self.margin_rad.is_finite() && self.margin_rad >= 0.0) {
            return bad("margin_rad", "must be non-negative and finite");
        }
        Ok(())
    }
}

/// The stiff servo that holds the motors at a pair of angles, as a rig's position loop
/// would: the sweep's, and the Jacobian check's ([`crate::mapping::jacobian_check`]).
#[derive(Debug, Clone, Copy)]
pub struct Servo {
    /// Stiffness, N m/rad.
    pub kp: f64,
    /// Damping, N m s/rad.
    pub kd: f64,
    /// Steps held at the target before a reading.
    pub settle_steps: usize,
}

impl Servo {
    /// Setpoint slew: at most 2 mrad of setpoint motion per step, so jumps between targets
    /// stay smooth and the loops stay closed.
    pub const SLEW_RAD: f64 = 0.002;

    /// The sweep's servo.
    pub fn of(settings: &DatasetSettings) -> Self {
        Self {
            kp: settings.servo_kp,
            kd: settings.servo_kd,
            settle_steps: settings.settle_steps,
        }
    }

    /// Moves the setpoint from `*setpoint` to `target` at [`Servo::SLEW_RAD`] per step, then
    /// holds it for `settle_steps`; returns the steps taken. `*setpoint` ends at `target`.
    ///
    /// # Errors
    /// A failing simulation step.
    pub fn hold(
        &self,
        plant: &mut Plant,
        setpoint: &mut Vector2<f64>,
        target: Vector2<f64>,
    ) -> Result<usize, PlantError> {
        let from = *setpoint;
        let ramp = ((target - from).abs().max() / Self::SLEW_RAD).ceil() as usize;
        for k in 1..=ramp + self.settle_steps {
            let f = (k as f64 / ramp.max(1) as f64).min(1.0);
            *setpoint = from + (target - from) * f;
            let m = plant.measure();
            plant.set_torque(self.kp * (*setpoint - m.psi) - self.kd * m.psi_dot);
            plant.step()?;
        }
        Ok(ramp + self.settle_steps)
    }
}

/// Sweeps the actuator box in the plant. `progress(done, total)` is called as it goes.
///
/// # Errors
/// [`DatasetError`] for bad settings or a failing plant.
pub fn sweep(
    plant: &mut Plant,
    settings: &DatasetSettings,
    progress: &mut dyn FnMut(usize, usize),
) -> Result<(Vec<DatasetRow>, DatasetReport), DatasetError> {
    settings.validate()?;
    let start = Instant::now();
    let geometry = plant.geometry()?;
    let exact = ExactMapping::new(geometry.clone());
    let range = geometry.actuator_range();
    let g = settings.grid;
    let inside = |q: Vector2<f64>| geometry.within_joint_range(q, settings.margin_rad);

    // The raster of reachable targets.
    let raster = |g: usize| {
        let at = |leg: usize, k: usize| {
            range[leg][0] + (range[leg][1] - range[leg][0]) * k as f64 / (g - 1) as f64
        };
        let mut targets = Vec::new();
        for i in 0..g {
            for jj in 0..g {
                let j = if i % 2 == 0 { jj } else { g - 1 - jj };
                let psi = Vector2::new(at(0, i), at(1, j));
                if exact.joint(psi).is_ok_and(inside) {
                    targets.push(psi);
                }
            }
        }
        targets
    };
    let targets = raster(g);
    // Too few to train on (a grid of 2 finds none: the box's corners cannot assemble) is
    // refused before the servo sweeps anything, and no file is written.
    let needed = crate::mapping::train::fewest_samples(
        crate::mapping::train::TrainSettings::default().validation_fraction,
    );
    if targets.len() < needed {
        let suggested = (g + 1..=DatasetSettings::default().grid)
            .find(|&n| raster(n).len() >= needed)
            .unwrap_or(DatasetSettings::default().grid);
        return Err(DatasetError::TooFewPairs {
            grid: g,
            pairs: targets.len(),
            box_pairs: g * g,
            needed,
            suggested,
        });
    }

    plant.reset();
    let mut rows = Vec::with_capacity(targets.len());
    let mut steps = 0;
    let mut setpoint = plant.measure().psi;
    let (mut worst, mut sum2) = (0.0_f64, 0.0_f64);
    let servo = Servo::of(settings);
    for (n, &target) in targets.iter().enumerate() {
        steps += servo.hold(plant, &mut setpoint, target)?;
        let psi = plant.measure().psi;
        let q = plant.joint_truth().q;
        let q_exact = exact.joint(psi).unwrap_or(Vector2::new(f64::NAN, f64::NAN));
        let d = (q - q_exact).abs().max();
        worst = worst.max(if d.is_nan() { f64::INFINITY } else { d });
        sum2 += (q - q_exact).norm_squared();
        rows.push(DatasetRow {
            psi_left_rad: psi[0],
            psi_right_rad: psi[1],
            pitch_rad: q[0],
            roll_rad: q[1],
            pitch_exact_rad: q_exact[0],
            roll_exact_rad: q_exact[1],
        });
        if n % 256 == 0 || n + 1 == targets.len() {
            progress(n + 1, targets.len());
        }
    }
    let report = DatasetReport {
        box_pairs: g * g,
        rows: rows.len(),
        max_disagreement_rad: worst,
        rms_disagreement_rad: (sum2 / (2 * rows.len().max(1)) as f64).sqrt(),
        steps,
        seconds: start.elapsed().as_secs_f64(),
    };
    Ok((rows, report))
}

/// A dataset file's columns, in order.
const COLUMNS: [&str; 6] = [
    "psi_left_rad",
    "psi_right_rad",
    "pitch_rad",
    "roll_rad",
    "pitch_exact_rad",
    "roll_exact_rad",
];

/// Writes the rows as CSV with a header (units in the column names), atomically.
///
/// # Errors
/// [`DatasetError::Output`] if the file cannot be written.
pub fn write_csv(path: &Path, rows: &[DatasetRow]) -> Result<(), DatasetError> {
    write_atomic_with(path, |w| {
        let mut csv = csv::Writer::from_writer(w);
        if rows.is_empty() {
            // The header still (serialize writes it with the first row).
            csv.write_record(COLUMNS).map_err(std::io::Error::other)?;
        }
        for r in rows {
            csv.serialize(r).map_err(std::io::Error::other)?;
        }
        csv.flush()
    })?;
    Ok(())
}

/// Reads a dataset CSV, refusing missing columns, unknown columns and non-finite values.
///
/// # Errors
/// [`DatasetError::Csv`] naming the file and the row.
pub fn read_csv(path: &Path) -> Result<Vec<DatasetRow>, DatasetError> {
    let err = |message: String| DatasetError::Csv {
        path: path.display().to_string(),
        message,
    };
    let mut reader = csv::Reader::from_path(path).map_err(|e| err(e.to_string()))?;
    let expected = COLUMNS;
    let header = reader.headers().map_err(|e| err(e.to_string()))?.clone();
    if header.is_empty() {
        return Err(err(
            "the file is empty (no header, no rows): not a dataset; `ankle-mppi dataset` writes \
             one"
            .into(),
        ));
    }
    if header.iter().collect::<Vec<_>>() != expected {
        return Err(err(format!(
            "header is {:?}, expected {:?}",
            header.iter().collect::<Vec<_>>(),
            expected
        )));
    }
    let mut rows = Vec::new();
    for (i, row) in reader.deserialize::<DatasetRow>().enumerate() {
        let row = row.map_err(|e| err(format!("row {}: {e}", i + 1)))?;
        // The exact columns may be NaN where Newton failed; the training columns may not.
        if ![
            row.psi_left_rad,
            row.psi_right_rad,
            row.pitch_rad,
            row.roll_rad,
        ]
        .iter()
        .all(|v| v.is_finite())
        {
            return Err(err(format!("row {}: non-finite value", i + 1)));
        }
        rows.push(row);
    }
    if rows.is_empty() {
        return Err(err(
            "the dataset is empty: a header but no rows; `ankle-mppi dataset` writes one".into(),
        ));
    }
    Ok(rows)
}
