//! The poses a clip replays, read from a run's `trace.csv`: per controller, the true joint
//! angles (`<c>_pitch_true_rad`, `<c>_roll_true_rad`) and the motor angles (the true ones,
//! `<c>_psi_left_true_rad`, where sensor effects logged them apart from what the controller
//! saw, else `<c>_psi_left_rad`), at every tick.

use std::path::{Path, PathBuf};

use nalgebra::Vector2;

use super::RenderError;

/// One instant of the mechanism: motor angles psi (left, right) and joint angles q (pitch,
/// roll), rad.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Pose {
    /// Motor angles (left, right), rad.
    pub psi: Vector2<f64>,
    /// Joint angles (pitch, roll), rad.
    pub q: Vector2<f64>,
}

/// One controller's logged poses.
#[derive(Debug, Clone)]
pub struct ControllerPoses {
    /// The controller's name (the trace's column prefix).
    pub name: String,
    /// Per tick: pitch, roll, psi left, psi right.
    rows: Vec<[f64; 4]>,
}

/// The poses of several controllers on one time base.
#[derive(Debug, Clone)]
pub struct TracePoses {
    /// The file read.
    pub path: PathBuf,
    /// Tick times, s, increasing.
    pub t: Vec<f64>,
    /// The controllers, in the order asked for.
    pub controllers: Vec<ControllerPoses>,
}

fn problem(path: &Path, what: impl Into<String>) -> RenderError {
    RenderError::Trace {
        path: path.to_path_buf(),
        problem: what.into(),
    }
}

impl TracePoses {
    /// Reads the poses of `controllers` from `path`.
    ///
    /// # Errors
    /// [`RenderError::Trace`] for a missing or unreadable file, a missing column (naming it
    /// and the controllers the file has), a non-numeric cell or times that do not increase.
    pub fn read(path: &Path, controllers: &[String]) -> Result<Self, RenderError> {
        let file = std::fs::File::open(path).map_err(|e| problem(path, e.to_string()))?;
        let mut reader = csv::Reader::from_reader(std::io::BufReader::new(file));
        let header = reader
            .headers()
            .map_err(|e| problem(path, e.to_string()))?
            .clone();
        let col = |name: &str| header.iter().position(|h| h == name);
        let present: Vec<&str> = header
            .iter()
            .filter_map(|h| h.strip_suffix("_pitch_true_rad"))
            .collect();
        let time = col("t_s").ok_or_else(|| problem(path, "no column t_s: not a run's trace"))?;
        let mut wanted = Vec::new();
        for c in controllers {
            let need = |signal: &str| {
                col(&format!("{c}_{signal}")).ok_or_else(|| {
                    problem(
                        path,
                        format!(
                            "no column {c}_{signal}: the trace holds the controllers {}",
                            present.join(", ")
                        ),
                    )
                })
            };
            let psi = |leg: &str| {
                col(&format!("{c}_psi_{leg}_true_rad"))
                    .map_or_else(|| need(&format!("psi_{leg}_rad")), Ok)
            };
            wanted.push([
                need("pitch_true_rad")?,
                need("roll_true_rad")?,
                psi("left")?,
                psi("right")?,
            ]);
        }
        let mut t = Vec::new();
        let mut rows: Vec<Vec<[f64; 4]>> = vec![Vec::new(); controllers.len()];
        for (line, record) in reader.records().enumerate() {
            let record = record.map_err(|e| problem(path, e.to_string()))?;
            let cell = |i: usize| -> Result<f64, RenderError> {
                let text = record.get(i).unwrap_or("");
                text.parse::<f64>()
                    .ok()
                    .filter(|v| v.is_finite())
                    .ok_or_else(|| {
                        problem(
                            path,
                            format!(
                                "row {}: '{text}' in column {} is not a finite number",
                                line + 2,
                                &header[i]
                            ),
                        )
                    })
            };
            let now = cell(time)?;
            if t.last().is_some_and(|&last| now <= last) {
                return Err(problem(
                    path,
                    format!("row {}: the time {now} s does not increase", line + 2),
                ));
            }
            t.push(now);
            for (k, cols) in wanted.iter().enumerate() {
                rows[k].push([
                    cell(cols[0])?,
                    cell(cols[1])?,
                    cell(cols[2])?,
                    cell(cols[3])?,
                ]);
            }
        }
        if t.len() < 2 {
            return Err(problem(path, "fewer than two rows"));
        }
        let controllers = controllers
            .iter()
            .zip(rows)
            .map(|(name, rows)| ControllerPoses {
                name: name.clone(),
                rows,
            })
            .collect();
        Ok(Self {
            path: path.to_path_buf(),
            t,
            controllers,
        })
    }

    /// Checks that the trace is a run of the scenario on the model: its times those of a run
    /// of `duration_s` at the model's timestep `dt` (from 0, a tick apart, to the run's last
    /// tick, or its end), its joint angles inside `valid` (rows pitch, roll; columns lower,
    /// upper: the angles past which a run stops as diverged,
    /// [`crate::plant::Plant::valid_joint_angles`]) and its motor angles within half a turn.
    /// A trace of another run, or one edited to 1e308 rad, is refused before any drawing.
    ///
    /// # Errors
    /// [`RenderError::Trace`] naming the row, the column or the time, and what a run has.
    pub fn check_run(
        &self,
        valid: [[f64; 2]; 2],
        duration_s: f64,
        dt: f64,
    ) -> Result<(), RenderError> {
        let path = &self.path;
        let half = 0.5 * dt;
        let (first, end) = (self.t[0], self.end_s());
        if first.abs() > half {
            return Err(problem(
                path,
                format!(
                    "the trace starts at t = {first} s, not at 0: not a run of this scenario \
                     (duration_s = {duration_s} s)"
                ),
            ));
        }
        if !(end >= duration_s - dt - half && end <= duration_s + half) {
            return Err(problem(
                path,
                format!(
                    "the trace ends at t = {end} s, and a run of this scenario (duration_s = \
                     {duration_s} s) ends at {:.3} s: a trace of another run?",
                    duration_s - dt
                ),
            ));
        }
        if let Some(w) = self
            .t
            .windows(2)
            .position(|w| (w[1] - w[0] - dt).abs() > half)
        {
            return Err(problem(
                path,
                format!(
                    "row {}: the time steps from {} to {} s, and a run steps by the model's \
                     timestep, {dt} s",
                    w + 3,
                    self.t[w],
                    self.t[w + 1]
                ),
            ));
        }
        let number = |v: f64| {
            if v.abs() >= 1e6 {
                format!("{v:e}")
            } else {
                format!("{v}")
            }
        };
        for c in &self.controllers {
            for (row, values) in c.rows.iter().enumerate() {
                for (k, joint) in ["pitch", "roll"].into_iter().enumerate() {
                    let [lo, hi] = valid[k];
                    let q = values[k];
                    if !(lo..=hi).contains(&q) {
                        return Err(problem(
                            path,
                            format!(
                                "row {}: {}_{joint}_true_rad = {} rad is outside the angles a \
                                 valid run has ([{lo}, {hi}] rad: past them a run stops as \
                                 diverged)",
                                row + 2,
                                c.name,
                                number(q)
                            ),
                        ));
                    }
                }
                for (k, leg) in ["left", "right"].into_iter().enumerate() {
                    let psi = values[2 + k];
                    if psi.abs() > std::f64::consts::PI {
                        return Err(problem(
                            path,
                            format!(
                                "row {}: {}'s {leg} motor angle {} rad is more than half a turn \
                                 from its zero: not a pose of the mechanism",
                                row + 2,
                                c.name,
                                number(psi)
                            ),
                        ));
                    }
                }
            }
        }
        Ok(())
    }

    /// The last logged time, s.
    pub fn end_s(&self) -> f64 {
        *self.t.last().expect("at least two rows")
    }

    /// Controller `k`'s pose at time `t` (clamped to the trace): the logged row where `t` is a
    /// tick, else linear between the two ticks around it.
    pub fn pose(&self, k: usize, t: f64) -> Pose {
        let rows = &self.controllers[k].rows;
        let i = self.t.partition_point(|&x| x <= t);
        let row = if i == 0 {
            rows[0]
        } else if i >= self.t.len() {
            rows[rows.len() - 1]
        } else {
            let (a, b) = (self.t[i - 1], self.t[i]);
            let w = (t - a) / (b - a);
            let mut out = [0.0; 4];
            for j in 0..4 {
                out[j] = rows[i - 1][j] + w * (rows[i][j] - rows[i - 1][j]);
            }
            out
        };
        Pose {
            psi: Vector2::new(row[2], row[3]),
            q: Vector2::new(row[0], row[1]),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn write(text: &str) -> (tempfile::TempDir, PathBuf) {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("trace.csv");
        std::fs::write(&path, text).unwrap();
        (dir, path)
    }

    const TRACE: &str = "t_s,a_pitch_true_rad,a_roll_true_rad,a_psi_left_rad,a_psi_right_rad\n\
                         0.000,0.0,0.0,0.0,0.0\n0.001,0.1,-0.2,0.3,-0.4\n";

    #[test]
    fn poses_are_the_logged_rows_at_ticks_and_linear_between() {
        let (_d, path) = write(TRACE);
        let tr = TracePoses::read(&path, &["a".to_string()]).unwrap();
        assert_eq!(tr.pose(0, 0.001).q, Vector2::new(0.1, -0.2));
        assert_eq!(tr.pose(0, 0.001).psi, Vector2::new(0.3, -0.4));
        let mid = tr.pose(0, 0.0005);
        assert!((mid.q - Vector2::new(0.05, -0.1)).norm() < 1e-12);
        assert_eq!(tr.pose(0, 5.0).q, Vector2::new(0.1, -0.2), "clamped");
    }

    #[test]
    fn a_missing_controller_or_a_bad_cell_is_named() {
        let (_d, path) = write(TRACE);
        let e = TracePoses::read(&path, &["b".to_string()])
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("b_pitch_true_rad") && e.contains("controllers a"),
            "{e}"
        );
        let (_d2, bad) = write(&TRACE.replace("-0.4", "x"));
        let e = TracePoses::read(&bad, &["a".to_string()])
            .unwrap_err()
            .to_string();
        assert!(e.contains("row 3") && e.contains("a_psi_right_rad"), "{e}");
        let e = TracePoses::read(Path::new("/no/such/trace.csv"), &[])
            .unwrap_err()
            .to_string();
        assert!(e.contains("/no/such/trace.csv"), "{e}");
    }
}
