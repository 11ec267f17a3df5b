//! The bench the experiments run on: the plant and the robot around it, driven tick by tick
//! exactly as [`crate::sim::episode::run_episode`] drives them (measure, sense, command,
//! actuate, saturate, step), with a control law that sees only the robot's [`Measurement`]s.
//! What the experiments keep is what a drive would log: each tick's reading and command.

use nalgebra::Vector2;

use crate::plant::spec::PlantSpec;
use crate::plant::{Plant, PlantError};
use crate::sim::experiment::Rig;
use crate::types::Measurement;

/// One experiment's log: per tick k the reading the controller saw and the command it sent.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Record {
    /// The experiment's name (a column of `experiments.csv`).
    pub name: String,
    /// The reported motor angles, rad.
    pub psi: Vec<[f64; 2]>,
    /// The reported motor velocities, rad/s.
    pub psi_dot: Vec<[f64; 2]>,
    /// The commands sent, N m.
    pub command: Vec<[f64; 2]>,
}

impl Record {
    /// Ticks logged.
    pub fn len(&self) -> usize {
        self.psi.len()
    }

    /// Whether nothing was logged.
    pub fn is_empty(&self) -> bool {
        self.psi.is_empty()
    }
}

/// The plant (or its variant for the spec) and its robot, as the episodes' [`Rig`] builds
/// them. The spec builds the world; nothing of it reaches the experiments but through the
/// robot's readings.
pub struct Bench<'p> {
    rig: Rig<'p>,
    fresh: bool,
}

impl<'p> Bench<'p> {
    /// The robot of `spec` on `plant`, its random draws seeded by `seed`.
    ///
    /// # Errors
    /// A spec whose variant cannot be built or whose robot stages are invalid.
    pub fn new(plant: &'p mut Plant, spec: &PlantSpec, seed: u64) -> anyhow::Result<Self> {
        Ok(Self {
            rig: Rig::new(plant, spec, seed)?,
            fresh: spec.sensor.fresh,
        })
    }

    /// The tick, s.
    pub fn dt(&mut self) -> f64 {
        self.rig.plant().timestep()
    }

    /// The motors' torque limits as the datasheet gives them (the model's `ctrlrange`), N m.
    pub fn torque_limit(&mut self) -> [f64; 2] {
        let l = self.rig.plant().torque_limit();
        [l[0][1].min(-l[0][0]), l[1][1].min(-l[1][0])]
    }

    /// Runs one experiment of `ticks` ticks from rest at the start pose: each tick `law` gets
    /// the tick and the reading and returns the command.
    ///
    /// # Errors
    /// [`PlantError`] if the simulation diverges or a signal stops it, or the law returns a
    /// torque that is not finite.
    pub fn run(
        &mut self,
        name: &str,
        ticks: usize,
        law: &mut dyn FnMut(usize, &Measurement) -> [f64; 2],
    ) -> Result<Record, PlantError> {
        let fresh = self.fresh;
        let (plant, robot) = self.rig.parts();
        plant.reset();
        robot.reset();
        let dt = plant.timestep();
        let mut rec = Record {
            name: name.to_string(),
            psi: Vec::with_capacity(ticks),
            psi_dot: Vec::with_capacity(ticks),
            command: Vec::with_capacity(ticks),
        };
        for k in 0..ticks {
            if crate::sim::interrupt::interrupted() {
                return Err(PlantError::Interrupted {
                    time: k as f64 * dt,
                });
            }
            let m = robot.sense(plant.measure());
            let u = law(k, &m);
            if !(u[0].is_finite() && u[1].is_finite()) {
                return Err(PlantError::NonFiniteCommand {
                    controller: format!("identify/{name}"),
                    tick: k as u64,
                    time: k as f64 * dt,
                    left: u[0],
                    right: u[1],
                });
            }
            let asked = robot.actuate(Vector2::from(u), plant.motor_velocity());
            plant.set_torque(asked);
            rec.psi.push(m.psi.into());
            rec.psi_dot.push(m.psi_dot.into());
            rec.command.push(u);
            if fresh {
                plant.step_fresh()?;
            } else {
                plant.step()?;
            }
        }
        Ok(rec)
    }
}
