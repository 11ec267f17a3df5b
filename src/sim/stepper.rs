//! The closed loop one tick at a time, with the torque given from outside: what a learning
//! agent or an outside controller drives (the Python package's Gymnasium environment).
//!
//! Each [`Stepper::step`] does what one tick of [`run_episode`](crate::sim::episode::run_episode)
//! does after the controller has answered: the torque through the robot's actuator stage, the
//! plant's saturation, the disturbance, one MuJoCo step, the loop-closure check; then the next
//! reading through the sensor stage. The caller sees what the robot measures
//! ([`Measurement`]) and the reference; the true joint state comes beside it for evaluation.
//! Driven with the torques a controller computes from those readings, it runs the same
//! episode as `run_episode` with that controller, bit for bit.
//!
//! The reward is the negative of MPPI's running cost on the true joint angles after the step
//! ([`StepCost`]): `-(w_track |q^d - q|^2 + [q outside the limits] P (1 + s excess))`.

use std::path::Path;
use std::sync::Arc;

use nalgebra::Vector2;

use crate::control::mppi::MppiSettings;
use crate::control::{JointLimits, Measurement};
use crate::mapping::Mapping;
use crate::plant::faults::Faults;
use crate::plant::robot::Robot;
use crate::plant::{JointState, Plant, PlantError};
use crate::sim::episode::{advance, apply_torque};
use crate::sim::experiment::{Experiment, arm_faults, scenario_mapping};
use crate::sim::reference::Reference;
use crate::sim::scenario::Scenario;

/// The weights of the step's cost, MPPI's running cost's by default.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StepCost {
    /// w_track, 1/rad^2.
    pub tracking_weight: f64,
    /// P, the cost of a state outside the limits.
    pub limit_penalty: f64,
    /// s, 1/rad: the penalty's growth with the distance outside.
    pub limit_slope: f64,
}

impl Default for StepCost {
    fn default() -> Self {
        let s = MppiSettings::default();
        Self {
            tracking_weight: s.tracking_weight,
            limit_penalty: s.limit_penalty,
            limit_slope: s.limit_slope,
        }
    }
}

impl StepCost {
    /// The cost of joint angles `q` against the target `q_d` and the limits, if any.
    pub fn of(&self, q: Vector2<f64>, q_d: Vector2<f64>, limits: Option<&JointLimits>) -> f64 {
        let e = q_d - q;
        let mut cost = self.tracking_weight * e.norm_squared();
        if let Some(l) = limits {
            let excess: f64 = (0..2)
                .map(|i| (q[i] - l.upper()[i]).max(0.0) + (l.lower()[i] - q[i]).max(0.0))
                .sum();
            if excess > 0.0 {
                cost += self.limit_penalty * (1.0 + self.limit_slope * excess);
            }
        }
        cost
    }
}

/// What the caller sees after a reset or a step.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Observation {
    /// The tick the reading is for (0 after a reset).
    pub tick: usize,
    /// Simulated time, s.
    pub t: f64,
    /// What the robot measures: the motor angles and velocities through the sensor stage.
    pub reading: Measurement,
    /// The joint reference q^d(t), rad.
    pub q_desired: Vector2<f64>,
    /// Its rate q_dot^d(t), rad/s.
    pub q_dot_desired: Vector2<f64>,
    /// The true joint state, for evaluation only.
    pub truth: JointState,
    /// The true motor angles, rad.
    pub psi_true: Vector2<f64>,
}

/// What one step did.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Step {
    /// The state after it.
    pub observation: Observation,
    /// The torque the motors applied, N m (after the actuator stage and the saturation).
    pub applied: Vector2<f64>,
    /// Whether the torque was cut (saturation or the torque-speed limit).
    pub saturated: bool,
    /// The cost of the state after it ([`StepCost`]).
    pub cost: f64,
    /// Whether the episode's duration is reached.
    pub done: bool,
}

/// One scenario's plant and robot, stepped by the caller.
pub struct Stepper {
    plant: Plant,
    robot: Robot,
    scenario: Scenario,
    reference: Reference,
    mapping: Arc<dyn Mapping>,
    /// The scenario's faults as armed, unstarted: each reseed's robot gets a copy (sharing
    /// the mapping fault's switch).
    faults: Faults,
    cost: StepCost,
    ticks: usize,
    tick: usize,
    reading: Measurement,
}

impl Stepper {
    /// The scenario's plant (its `[plant]` table's variant of `plant`) and robot, its faults
    /// armed, seeded by the scenario's seed, reset. `path` names the scenario in errors.
    ///
    /// # Errors
    /// As [`Experiment::check`]; missing weights; a `[plant]` table whose variant or robot
    /// cannot be built.
    pub fn new(
        mut plant: Plant,
        scenario: Scenario,
        reference: Reference,
        path: &Path,
    ) -> anyhow::Result<Self> {
        let geometry = Experiment::check(&mut plant, &scenario, &reference, path)?;
        // The robot's own network unless the scenario names one, as `run_scenario` has it.
        let default_weights = plant.manifest().network.clone();
        let mapping = scenario_mapping(&scenario, &default_weights, &geometry)?;
        let (mapping, faults) = arm_faults(&mapping, &scenario.faults, plant.timestep());
        let plant = plant.variant_for(scenario.plant.spec())?.unwrap_or(plant);
        let ticks = (scenario.duration_s / plant.timestep()).round() as usize;
        let robot = Robot::ideal();
        let mut stepper = Self {
            plant,
            robot,
            reference,
            mapping,
            faults,
            cost: StepCost::default(),
            ticks,
            tick: 0,
            reading: Measurement {
                psi: Vector2::zeros(),
                psi_dot: Vector2::zeros(),
            },
            scenario,
        };
        stepper.reseed(stepper.scenario.seed)?;
        Ok(stepper)
    }

    /// With these cost weights.
    pub fn with_cost(mut self, cost: StepCost) -> Self {
        self.cost = cost;
        self
    }

    /// A robot seeded by `seed` (its random draws: sensor noise, disturbances), then a reset.
    ///
    /// # Errors
    /// A robot spec that does not validate.
    pub fn reseed(&mut self, seed: u64) -> anyhow::Result<Observation> {
        self.robot = self
            .plant
            .robot(self.scenario.plant.spec(), seed)?
            .with_faults(self.faults.clone());
        Ok(self.reset())
    }

    /// Back to rest at the start pose, the robot's streams restarted: the reading of tick 0.
    pub fn reset(&mut self) -> Observation {
        self.plant.reset();
        self.robot.reset();
        self.tick = 0;
        self.reading = self.robot.sense(self.plant.measure());
        self.observe()
    }

    fn observe(&self) -> Observation {
        let t = self.tick as f64 * self.plant.timestep();
        let (q_desired, q_dot_desired) = self.reference.at(t);
        Observation {
            tick: self.tick,
            t,
            reading: self.reading,
            q_desired,
            q_dot_desired,
            truth: self.plant.joint_truth(),
            psi_true: self.plant.measure().psi,
        }
    }

    /// One tick with motor torques `torque` (N m, left and right, before the actuator stage
    /// and the saturation).
    ///
    /// # Errors
    /// A torque that is not finite; a diverging simulation or an open loop (the plant's
    /// checks). The episode is then over: [`Stepper::reset`] before the next step.
    pub fn step(&mut self, torque: Vector2<f64>) -> Result<Step, PlantError> {
        let t = self.tick as f64 * self.plant.timestep();
        if !(torque[0].is_finite() && torque[1].is_finite()) {
            return Err(PlantError::NonFiniteCommand {
                controller: "the caller".to_string(),
                tick: self.tick as u64,
                time: t,
                left: torque[0],
                right: torque[1],
            });
        }
        let disturbed = self.robot.spec().disturbance.is_active();
        let (asked, applied, _) = apply_torque(
            &mut self.plant,
            &mut self.robot,
            torque,
            self.tick,
            disturbed,
        );
        let saturated = self.robot.speed_limited() || applied != asked;
        advance(&mut self.plant, self.robot.spec().sensor.fresh)?;
        self.plant.check_loop_gap()?;
        self.tick += 1;
        self.reading = self.robot.sense(self.plant.measure());
        let observation = self.observe();
        let cost = self.cost.of(
            observation.truth.q,
            observation.q_desired,
            self.scenario.limits.as_ref(),
        );
        Ok(Step {
            observation,
            applied,
            saturated,
            cost,
            done: self.tick >= self.ticks,
        })
    }

    /// The ticks of an episode (its duration at the plant's rate).
    pub fn ticks(&self) -> usize {
        self.ticks
    }

    /// The mapping a controller of this scenario sees the joints through (behind the
    /// `mapping_fail` fault's switch, if the scenario has one).
    pub fn mapping(&self) -> &Arc<dyn Mapping> {
        &self.mapping
    }

    /// The plant stepped.
    pub fn plant(&self) -> &Plant {
        &self.plant
    }

    /// The scenario.
    pub fn scenario(&self) -> &Scenario {
        &self.scenario
    }

    /// The cost weights.
    pub fn cost(&self) -> StepCost {
        self.cost
    }
}
