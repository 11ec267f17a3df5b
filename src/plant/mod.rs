//! The robot as the simulator has it: the MuJoCo model of a closed-chain ankle
//! (`assets/ankle_fourbar.xml` by default; any two-motor ankle through its manifest,
//! [`manifest`], checked as [`model_check`] says) stepped at 1 kHz ([`mujoco`]), and the exact kinematics read
//! from the compiled model ([`kinematics`]: the closed-form inverse map, its Jacobian, Newton's
//! forward map), and the robot interface between the plant and the controller ([`robot`]:
//! the sensor and actuator stages a real robot puts between mechanism and control law, and
//! the disturbances; [`faults`]: the faults a scenario injects through it), the scenario's `[plant]` table that configures them ([`spec`]: its keys;
//! [`profile`]: the table as written, the `ideal` and `hardware` profiles), and the MuJoCo model variant that puts the mechanism's
//! effects into the model (`variant`: [`Plant::variant`]).
//!
//! The plant reports what a real robot measures (motor angles and velocities) apart from the
//! ground truth that only the evaluation reads (the passive joints, the loop-closure gap).
//! Imports only [`crate::types`] and [`crate::math`].

pub mod faults;
pub mod kinematics;
pub mod manifest;
pub mod model_check;
pub mod mujoco;
pub mod population;
pub mod profile;
pub mod robot;
pub mod spec;
mod variant;

pub use manifest::{RobotManifest, RobotNames};
pub use mujoco::{
    BUNDLED_MODEL_XML, DEFAULT_MODEL, JointState, MAX_JOINT_RAD, MAX_LOOP_GAP_M,
    MAX_PAST_RANGE_RAD, ModelSource, Plant, PlantError,
};
pub use variant::play_joint;
