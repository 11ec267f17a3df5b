//! The identification's part of `reproduce`: the actuator-loop model measured on the ideal
//! plant and on the `hardware` profile (`results/identify/<profile>/`: `model.toml`, which the
//! actuator study's MPPI tables name, and `prediction.png`; the recorded experiments, ~6 MB a
//! profile, only from `ankle-mppi identify` itself).

use std::fmt::Write as _;
use std::time::Instant;

use anyhow::Context as _;
use serde::Serialize;

use crate::control::mppi::ActuatorModel;
use crate::plant::profile::PlantTable;
use crate::report::output::write_atomic;
use crate::report::plot::render_png;
use crate::study::identify::output::{FIGURE_FILE, MODEL_FILE, model_toml, prediction_figure};
use crate::study::identify::{Plan, PredictionError, identify};
use crate::study::study::{Context, Study, WallTime, entry_of};

/// The profiles identified, and the seed of their experiments.
pub const PROFILES: [&str; 2] = ["ideal", "hardware"];
/// See [`PROFILES`].
pub const SEED: u64 = 1;

/// One profile's model.
#[derive(Debug, Clone, Serialize)]
pub struct Identified {
    /// The profile.
    pub profile: String,
    /// The model.
    pub model: ActuatorModel,
    /// Its open-loop error over 20 ms, against the kinematic model's.
    pub prediction_20ms: PredictionError,
}

/// The part ([`Study`]).
#[derive(Debug, Default)]
pub struct Part {
    identified: Vec<Identified>,
    seconds: f64,
}

impl Study for Part {
    fn name(&self) -> &'static str {
        "identify"
    }

    fn run(&mut self, ctx: &mut Context<'_>) -> anyhow::Result<()> {
        let start = Instant::now();
        for profile in PROFILES {
            let spec = PlantTable::profile(profile)?.spec().clone();
            let id = identify(&mut ctx.plant, &spec, SEED, &Plan::standard(), profile)
                .with_context(|| format!("identifying the {profile} profile"))?;
            let dir = ctx.paths.results.join("identify").join(profile);
            render_png(&prediction_figure(&id), &dir.join(FIGURE_FILE))?;
            write_atomic(&dir.join(MODEL_FILE), model_toml(&id)?.as_bytes())?;
            let m = &id.model;
            ctx.log(&format!(
                "identify {profile} -> results/identify/{profile}/ (D {} ticks, I {:.4}/{:.4} kg m^2, Fc {:.3}/{:.3} N m, lag {})",
                m.delay_ticks,
                m.inertia_kgm2.0[0],
                m.inertia_kgm2.0[1],
                m.coulomb_nm.0[0],
                m.coulomb_nm.0[1],
                m.bandwidth_hz.map_or("none".into(), |f| format!("{f:.0} Hz"))
            ));
            self.identified.push(Identified {
                profile: profile.to_string(),
                model: id.model.clone(),
                prediction_20ms: id.fit.prediction_20ms,
            });
        }
        self.seconds = start.elapsed().as_secs_f64();
        Ok(())
    }

    fn entry(&self) -> anyhow::Result<Option<serde_json::Value>> {
        entry_of(&self.identified)
    }

    fn markdown(&self, _ctx: &Context<'_>) -> Option<String> {
        let mut s = String::from(
            "## The robot's actuator loop, identified (`results/identify/`)\n\n`ankle-mppi identify` (docs/identify.md) measures the model of MPPI's actuator-loop rollouts through the robot interface only (torques out, readings in): constant-speed passes over a 5 x 5 pose grid for the load and the Coulomb friction, a multisine and one-sided torque steps for the inertia, the viscous friction, the dead time and the torque lag (windowed output error). Seed 1. The open-loop error is the reading predicted 20 ms ahead from each reading with the commands sent, against the kinematic model's (the motors following psi^d at once).\n\n| profile | D [ticks] | lag | I [kg m^2] | Fc [N m] | b [N m s/rad] | load at level [N m] | 20 ms error, model (RMS / max) [mrad] | kinematic [mrad] |\n|---|---|---|---|---|---|---|---|---|\n",
        );
        for i in &self.identified {
            let (m, p) = (&i.model, &i.prediction_20ms);
            let _ = writeln!(
                s,
                "| {} | {} | {} | {:.4} / {:.4} | {:.3} / {:.3} | {:.3} / {:.3} | {:.3} / {:.3} | {:.2} / {:.2} | {:.1} / {:.1} |",
                i.profile,
                m.delay_ticks,
                m.bandwidth_hz
                    .map_or("none".into(), |f| format!("{f:.0} Hz")),
                m.inertia_kgm2.0[0],
                m.inertia_kgm2.0[1],
                m.coulomb_nm.0[0],
                m.coulomb_nm.0[1],
                m.viscous_nms.0[0],
                m.viscous_nms.0[1],
                m.load_nm.0[0],
                m.load_nm.0[1],
                p.identified_rms_mrad,
                p.identified_max_mrad,
                p.kinematic_rms_mrad,
                p.kinematic_max_mrad
            );
        }
        s.push_str("\nThe hardware profile's truth (measured in `tests/identify.rs` by other experiments): D = 2, a 300 Hz lag, I 0.0361 / 0.0358, Coulomb about 0.53 N m. The lag is the weakest number: the data pin down the total delay (D plus the lag's time constant), and over seeds 1-5 the short plan gave 264-582 Hz.\n");
        Some(s)
    }

    fn wall_times(&self) -> Vec<WallTime> {
        vec![WallTime {
            part: "identification (2 profiles)".into(),
            runs: None,
            seconds: self.seconds,
            threads: None,
        }]
    }
}
