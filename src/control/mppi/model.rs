//! The robot as MPPI's actuator-loop rollouts see it (`[controller.model]`): per motor an
//! inertia driven by the torque the drive applies, with the loop's dead time, the torque lag,
//! saturation, the torque-speed line, friction and the load of the foot.
//!
//! ```text
//! command tau_k ──(dead time D ticks)──> clamp to the torque-speed line and +-tau_max
//!     ──(first-order lag, bandwidth f)──> applied torque ──> I psi'' = tau + load(psi) - b psi' - Fc sign(psi')
//! ```
//!
//! `D` is the loop's dead time as the motors show it: a command computed from a reading of the
//! state at tick i first moves the motors from tick i + D + 1 on. On this project's plants the
//! reading is one tick old, the bus adds `plant.actuator.delay_ticks` (and the sensor
//! `plant.sensor.delay_ticks`), and a drive with a torque lag (MuJoCo's `filterexact`
//! actuator) applies the filtered torque of the step before, one tick more: D = 2 on the
//! `hardware` profile (one tick of bus delay, the 300 Hz lag), D = 0 on the ideal plant, whose
//! torque acts in the step it is set. `ankle-mppi identify` measures it.
//! The model is decoupled (each motor its own inertia; the linkage couples the two motors'
//! inertias by about 3 %) except for the load, which is affine in both motor angles.
//!
//! The numbers are what the controller knows of its robot: measured on it
//! (`ankle-mppi identify` writes them to a file an MPPI table names with `model_file`), or a
//! datasheet's; never read from the simulator. The defaults describe a motor with no lag, no
//! friction, no load and no dead time.

use serde::{Deserialize, Serialize};

use crate::plant::spec::Pair;
use crate::settings::field;

crate::settings! {
    /// `[controller.model]`: the actuator-loop model of MPPI's rollouts.
    #[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
    #[serde(deny_unknown_fields, default)]
    pub struct ActuatorModel {
        /// Inertia at each motor (left, right), kg m^2: the rotor's reflected inertia and the
        /// linkage's and foot's share. Default 0.035 (the bundled model's rotor armature 0.03
        /// plus about 0.005 of linkage and foot).
        pub inertia_kgm2: Pair = Pair::both(0.035) => field().symbol("I").unit("kg m^2").positive(),
        /// Coulomb friction at each motor, N m (its breakaway torque). Default 0.
        pub coulomb_nm: Pair = Pair::both(0.0) => field().symbol("Fc").unit("N m").min(0.0).max(45.0),
        /// Viscous friction at each motor, N m s/rad. Default 0.
        pub viscous_nms: Pair = Pair::both(0.0) => field().symbol("b").unit("N m s/rad").min(0.0).max(100.0),
        /// Load torque on each motor at psi = 0, N m (the foot's weight through the linkage; it
        /// adds to the motor's torque). Default 0.
        pub load_nm: Pair = Pair::both(0.0) => field().unit("N m").within(45.0),
        /// How the left motor's load changes with (psi_left, psi_right), N m/rad. Default 0.
        pub load_slope_left: Pair = Pair::both(0.0) => field().unit("N m/rad").within(1000.0),
        /// How the right motor's load changes with (psi_left, psi_right), N m/rad. Default 0.
        pub load_slope_right: Pair = Pair::both(0.0) => field().unit("N m/rad").within(1000.0),
        /// Dead time D, ticks: a command computed from a reading of the state at tick i first
        /// moves the motors from tick i + D + 1 on (see the module docs: 2 on the `hardware`
        /// profile, 0 on the ideal plant). Default 0.
        pub delay_ticks: i64 = 0 => field().symbol("D").unit("ticks").min(0.0).max(MAX_MODEL_DELAY as f64),
        /// Bandwidth of the drive's torque loop, Hz: a first-order lag of time constant
        /// 1 / (2 pi f). Absent: the torque follows the command at once.
        pub bandwidth_hz: Option<f64> = None => field().unit("Hz").positive().example("300.0"),
        /// The motors' torque limit tau_max, N m (a datasheet's number). Default 45.
        pub torque_limit_nm: Pair = Pair::both(45.0) => field().unit("N m").above(0.0),
        /// No-load speed omega_max, rad/s: the torque stays in
        /// [-tau_max (1 + omega / omega_max), tau_max (1 - omega / omega_max)]. Absent: no limit.
        pub no_load_speed_rad_s: Option<f64> = None => field().unit("rad/s").positive().example("25.0"),
    }
}

/// The longest dead time a model may have, ticks (each tick of it is a row of the rollouts'
/// state ring).
pub const MAX_MODEL_DELAY: usize = 20;

/// One motor's state in the model.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct MotorState {
    /// Angle, rad.
    pub psi: f64,
    /// Velocity, rad/s.
    pub psi_dot: f64,
    /// The torque the drive applies (the lag's state), N m.
    pub torque: f64,
}

impl ActuatorModel {
    /// The dead time, ticks.
    pub fn delay(&self) -> usize {
        self.delay_ticks.max(0) as usize
    }

    /// The torque lag's coefficient per tick of `dt` seconds, 1 - exp(-2 pi f dt) (1 without
    /// a lag): torque += a (command - torque).
    pub fn lag_coefficient(&self, dt: f64) -> f64 {
        self.bandwidth_hz
            .map_or(1.0, |f| 1.0 - (-2.0 * std::f64::consts::PI * f * dt).exp())
    }

    /// The command `command` of motor `i` as the drive can apply it at velocity `omega`: on the
    /// torque-speed line, then within +-tau_max.
    #[inline]
    pub fn admissible(&self, i: usize, command: f64, omega: f64) -> f64 {
        let limit = self.torque_limit_nm.0[i];
        let (lo, hi) = match self.no_load_speed_rad_s {
            Some(w) => (-limit * (1.0 + omega / w), limit * (1.0 - omega / w)),
            None => (-limit, limit),
        };
        command.min(hi.min(limit)).max(lo.max(-limit))
    }

    /// The load torque on each motor at `psi`, N m.
    #[inline]
    pub fn load(&self, psi: [f64; 2]) -> [f64; 2] {
        let (a, b) = (self.load_slope_left.0, self.load_slope_right.0);
        [
            self.load_nm.0[0] + a[0] * psi[0] + a[1] * psi[1],
            self.load_nm.0[1] + b[0] * psi[0] + b[1] * psi[1],
        ]
    }

    /// One tick of `dt` seconds for both motors, with `command` (N m) entering the torque
    /// loop now (its dead time already waited out): the applied torque of this tick moves
    /// the motors ([`ActuatorModel::advance`]), then the lag takes the command as the drive can
    /// apply it at the speed the tick started with ([`ActuatorModel::admissible`]).
    #[inline]
    pub fn step(&self, motors: &mut [MotorState; 2], command: [f64; 2], dt: f64, lag: f64) {
        let admissible = [0, 1].map(|i| self.admissible(i, command[i], motors[i].psi_dot));
        self.advance(motors, dt);
        for (m, a) in motors.iter_mut().zip(admissible) {
            m.torque += lag * (a - m.torque);
        }
    }

    /// One tick of `dt` seconds of motion under the applied torque: semi-implicit Euler, with
    /// Coulomb friction as an impulse that can stop a motor but never reverse it (so a torque
    /// below the breakaway holds a motor at rest).
    #[inline]
    pub fn advance(&self, motors: &mut [MotorState; 2], dt: f64) {
        let load = self.load([motors[0].psi, motors[1].psi]);
        for (i, m) in motors.iter_mut().enumerate() {
            let inverse = 1.0 / self.inertia_kgm2.0[i];
            let free =
                m.psi_dot + (m.torque + load[i] - self.viscous_nms.0[i] * m.psi_dot) * inverse * dt;
            let stop = self.coulomb_nm.0[i] * inverse * dt;
            m.psi_dot = free.signum() * (free.abs() - stop).max(0.0);
            m.psi += m.psi_dot * dt;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_torque_step_waits_for_the_lag_and_friction_holds_below_breakaway() {
        let model = ActuatorModel {
            coulomb_nm: Pair::both(0.5),
            bandwidth_hz: Some(300.0),
            ..ActuatorModel::default()
        };
        let lag = model.lag_coefficient(0.001);
        assert!((lag - (1.0 - (-0.6 * std::f64::consts::PI).exp())).abs() < 1e-15);
        let mut motors = [MotorState::default(); 2];
        // Below the breakaway torque nothing moves, however long it is held.
        for _ in 0..100 {
            model.step(&mut motors, [0.4, -0.4], 0.001, lag);
        }
        assert_eq!(motors[0].psi, 0.0);
        assert_eq!(motors[1].psi_dot, 0.0);
        assert!((motors[0].torque - 0.4).abs() < 1e-9);
        // Above it the motor accelerates at (tau - Fc) / I.
        let mut motors = [MotorState {
            torque: 1.5,
            ..MotorState::default()
        }; 2];
        model.step(&mut motors, [1.5, 1.5], 0.001, lag);
        assert!((motors[0].psi_dot - 1.0 / 0.035 * 0.001).abs() < 1e-12);
    }

    #[test]
    fn the_torque_speed_line_and_the_limit_bound_the_command() {
        let model = ActuatorModel {
            no_load_speed_rad_s: Some(25.0),
            ..ActuatorModel::default()
        };
        assert_eq!(model.admissible(0, 100.0, 0.0), 45.0);
        assert_eq!(model.admissible(0, 100.0, 12.5), 22.5);
        assert_eq!(model.admissible(0, -100.0, 12.5), -45.0);
        assert!((model.admissible(1, 10.0, 30.0) + 9.0).abs() < 1e-12);
        assert_eq!(model.load([1.0, 2.0]), [0.0, 0.0]);
    }
}
