//! The robot interface between the plant and the controller: what a real robot puts between
//! the mechanism and the control law.
//!
//! ```text
//! MuJoCo -> sensor stage -> Measurement -> controller -> torque -> actuator stage -> MuJoCo
//!   ^                                                                                 |
//!   +--------------------- disturbance torques on the foot ---------------------------+
//! ```
//!
//! The stages are configured by the scenario's `[plant]` table ([`crate::plant::spec`]).
//! What MuJoCo models itself (friction, damping, armature, play, payload, geometry, the
//! torque bandwidth) is put into the model ([`crate::plant::Plant::variant`]); this file does
//! what MuJoCo has no element for:
//!
//! - sensor stage, in order: offset and white noise on the true motor angle, quantisation to
//!   the encoder's count, the velocity estimate (MuJoCo's velocity with noise, or the
//!   backward difference of the quantised angle), a first-order low-pass on it, and the delay
//!   of the whole measurement (a ring buffer);
//! - actuator stage, in order: the command delay (a ring buffer: the drive applies zero until
//!   the first command arrives), the torque-constant error, and the DC motor's torque-speed
//!   limit from the motor's true speed at the time the torque is applied (which MuJoCo's own
//!   actuator `delay` could not give: it delays `ctrl`, after which no user code runs). The
//!   motors' saturation stays the plant's ([`crate::plant::Plant::set_torque`]);
//! - disturbances: pushes (rectangular torque pulses, on the ticks a fault of the same times
//!   takes: [`crate::plant::faults::active_ticks`]) and a low-passed random torque about the
//!   ankle's pitch and roll hinges.
//!
//! With the ideal spec every stage is the identity, bit for bit. Effects that draw random
//! numbers draw them from the robot's own streams, seeded by the scenario's seed under tags of
//! their own ([`ROBOT_STREAM_TAG`], [`DISTURBANCE_STREAM_TAG`]): they never share draws with a
//! controller, and a controller's settings never change the robot's noise. Nothing here
//! allocates per tick: the ring buffers are sized when the robot is built.

use nalgebra::Vector2;
use rand_distr::{Distribution, StandardNormal};

use crate::math::filter::lowpass_coefficient;
use crate::math::noise::{SplitMix64, mix};
use crate::plant::faults::{Faults, active_ticks};
use crate::plant::spec::{PlantSpec, PlantSpecError, VelocityEstimate};
use crate::types::Measurement;

/// Mixed into the scenario's seed to start the sensor noise stream (distinct from every key
/// of the controllers' streams, which start from `mix(seed)`).
pub const ROBOT_STREAM_TAG: u64 = 0x524F_424F_545F_4E5A; // "ROBOT_NZ"
/// Mixed into the scenario's seed to start the random disturbance stream.
pub const DISTURBANCE_STREAM_TAG: u64 = 0x4449_5354_5552_4221; // "DISTURB!"

/// A fixed-size delay line: `push` returns the value pushed `delay` calls before (the
/// initial value until then).
#[derive(Debug, Clone)]
struct DelayLine<T: Copy> {
    buf: Vec<T>,
    next: usize,
}

impl<T: Copy> DelayLine<T> {
    fn new(delay: usize, initial: T) -> Self {
        Self {
            buf: vec![initial; delay + 1],
            next: 0,
        }
    }

    fn fill(&mut self, v: T) {
        self.buf.fill(v);
        self.next = 0;
    }

    #[inline]
    fn push(&mut self, v: T) -> T {
        let n = self.buf.len();
        self.buf[self.next] = v;
        // The oldest entry is the one after the newest.
        let out = self.buf[(self.next + 1) % n];
        self.next = (self.next + 1) % n;
        out
    }
}

/// The robot's stages, ready to run an episode.
#[derive(Debug, Clone)]
pub struct Robot {
    spec: PlantSpec,
    seed: u64,
    dt: f64,
    /// Per motor: the stall torque tau_max of the torque-speed limit (the motor's upper limit).
    stall_torque: [f64; 2],
    /// Subtracted from the true motor angles: where the motors stand with the foot level
    /// (`calibrate_zero`), else zero (and then not applied).
    zero: Option<Vector2<f64>>,
    /// Encoder count, rad (0: continuous).
    count: f64,
    /// Velocity low-pass coefficient (1: none).
    velocity_alpha: f64,
    /// Random disturbance: AR(1) coefficient and innovation scale.
    disturbance_ar: f64,
    /// Sensor noise stream.
    rng: SplitMix64,
    /// Disturbance stream.
    disturbance_rng: SplitMix64,
    /// The last quantised angle (for the difference), None before the first tick.
    last_psi: Option<Vector2<f64>>,
    /// The low-passed velocity.
    velocity: Vector2<f64>,
    /// Random disturbance state.
    random_torque: Vector2<f64>,
    sensor_delay: DelayLine<Measurement>,
    command_delay: DelayLine<Vector2<f64>>,
    /// Tick counter (for pushes).
    tick: usize,
    /// Whether the last [`Robot::actuate`] cut the torque at the torque-speed limit.
    speed_limited: bool,
    /// The scenario's faults ([`crate::plant::faults`]); none by default.
    faults: Faults,
}

impl Robot {
    /// The ideal robot: every stage the identity.
    pub fn ideal() -> Self {
        Self::new(PlantSpec::default(), 0, 0.001, [f64::INFINITY; 2]).expect("nothing to refuse")
    }

    /// A robot with the given stages, at control step `dt` (s), its random streams seeded by
    /// `seed`; `stall_torque` is each motor's torque limit (the torque-speed limit's tau_max).
    ///
    /// # Errors
    /// [`PlantSpecError`] from [`PlantSpec::validate`].
    pub fn new(
        spec: PlantSpec,
        seed: u64,
        dt: f64,
        stall_torque: [f64; 2],
    ) -> Result<Self, PlantSpecError> {
        spec.validate()?;
        let count = spec
            .sensor
            .encoder_bits
            .map_or(0.0, |b| 2.0 * std::f64::consts::PI / (b as f64).exp2());
        let velocity_alpha = spec
            .sensor
            .velocity_cutoff_hz
            .map_or(1.0, |hz| lowpass_coefficient(hz, dt));
        // The AR(1) pole of the same low-pass, exp(-2 pi f dt).
        let disturbance_ar =
            (-2.0 * std::f64::consts::PI * spec.disturbance.random_cutoff_hz * dt).exp();
        let zero = Measurement {
            psi: Vector2::zeros(),
            psi_dot: Vector2::zeros(),
        };
        Ok(Self {
            sensor_delay: DelayLine::new(spec.sensor.delay_ticks as usize, zero),
            command_delay: DelayLine::new(spec.actuator.delay_ticks as usize, Vector2::zeros()),
            spec,
            seed,
            dt,
            stall_torque,
            zero: None,
            count,
            velocity_alpha,
            disturbance_ar,
            rng: SplitMix64::new(0),
            disturbance_rng: SplitMix64::new(0),
            last_psi: None,
            velocity: Vector2::zeros(),
            random_torque: Vector2::zeros(),
            tick: 0,
            speed_limited: false,
            faults: Faults::default(),
        }
        .restarted())
    }

    /// With `calibrate_zero` set: the encoders read zero at `level` (the motor angles with the
    /// foot level), as a zero calibration on a jig sets them.
    pub fn with_zero_at(mut self, level: Vector2<f64>) -> Self {
        if self.spec.sensor.calibrate_zero {
            self.zero = Some(level);
        }
        self
    }

    /// With the scenario's faults, injected from the next episode on.
    pub fn with_faults(mut self, faults: Faults) -> Self {
        self.faults = faults;
        self.faults.reset();
        self
    }

    /// The faults.
    pub fn faults(&self) -> &Faults {
        &self.faults
    }

    fn restarted(mut self) -> Self {
        self.reset();
        self
    }

    /// The stages.
    pub fn spec(&self) -> &PlantSpec {
        &self.spec
    }

    /// Starts an episode: the random streams from their seeds again, every buffer cleared.
    pub fn reset(&mut self) {
        self.rng = SplitMix64::new(mix(mix(self.seed) ^ ROBOT_STREAM_TAG));
        self.disturbance_rng = SplitMix64::new(mix(mix(self.seed) ^ DISTURBANCE_STREAM_TAG));
        self.last_psi = None;
        self.velocity = Vector2::zeros();
        self.random_torque = Vector2::zeros();
        self.command_delay.fill(Vector2::zeros());
        self.tick = 0;
        self.speed_limited = false;
        self.faults.reset();
        // The sensor delay line is filled with the first measurement when it comes.
    }

    /// The sensor stage: what the controller is shown this tick, from what MuJoCo's encoders
    /// read (the true motor angles and velocities).
    #[inline]
    pub fn sense(&mut self, truth: Measurement) -> Measurement {
        let faulty = !self.faults.is_empty();
        let truth = if faulty {
            self.faults.begin_tick(self.tick);
            self.faults.raw_reading(truth)
        } else {
            truth
        };
        let s = &self.spec.sensor;
        let mut psi = match self.zero {
            Some(z) => truth.psi - z,
            None => truth.psi,
        };
        psi += Vector2::from(s.offset_rad.0);
        let noisy_angle = !s.noise_rad.is_zero();
        let noisy_velocity =
            !s.velocity_noise_rad_s.is_zero() && s.velocity == VelocityEstimate::Exact;
        let mut vel = truth.psi_dot;
        if noisy_angle || noisy_velocity {
            for i in 0..2 {
                // Two draws per motor every tick, whatever is used, so that the stream's use
                // does not depend on which noises are set.
                let (a, b): (f64, f64) = (
                    StandardNormal.sample(&mut self.rng),
                    StandardNormal.sample(&mut self.rng),
                );
                psi[i] += s.noise_rad.0[i] * a;
                vel[i] += s.velocity_noise_rad_s.0[i] * b;
            }
        }
        if self.count > 0.0 {
            psi = psi.map(|p| (p / self.count).round() * self.count);
        }
        if s.velocity == VelocityEstimate::Difference {
            vel = match self.last_psi {
                Some(last) => (psi - last) / self.dt,
                None => Vector2::zeros(),
            };
        }
        self.last_psi = Some(psi);
        if self.velocity_alpha < 1.0 {
            if self.tick == 0 {
                self.velocity = vel;
            } else {
                self.velocity += self.velocity_alpha * (vel - self.velocity);
            }
            vel = self.velocity;
        }
        let mut m = Measurement { psi, psi_dot: vel };
        if faulty {
            m = self.faults.reading(m);
        }
        self.tick += 1;
        if self.spec.sensor.delay_ticks == 0 {
            return m;
        }
        if self.tick == 1 {
            // Before the bus has delivered anything newer, the drive holds its first reading.
            self.sensor_delay.fill(m);
        }
        self.sensor_delay.push(m)
    }

    /// The actuator stage: the torque the motors are asked for this tick, from the
    /// controller's command and each motor's true speed `omega` (rad/s). The plant saturates
    /// it after.
    #[inline]
    pub fn actuate(&mut self, command: Vector2<f64>, omega: Vector2<f64>) -> Vector2<f64> {
        let a = &self.spec.actuator;
        let mut tau = if a.delay_ticks == 0 {
            command
        } else {
            self.command_delay.push(command)
        };
        tau.component_mul_assign(&Vector2::from(a.torque_scale.0));
        self.speed_limited = false;
        if let Some(w_max) = a.no_load_speed_rad_s {
            for i in 0..2 {
                let t_max = self.stall_torque[i];
                let r = omega[i] / w_max;
                let limited = tau[i].clamp(-t_max * (1.0 + r), t_max * (1.0 - r));
                self.speed_limited |= limited != tau[i];
                tau[i] = limited;
            }
        }
        if self.faults.is_empty() {
            tau
        } else {
            self.faults.torque(tau)
        }
    }

    /// Whether the last [`Robot::actuate`] cut a motor's torque at the torque-speed limit (a
    /// motor at its limit, as much as one at its `ctrlrange`).
    pub fn speed_limited(&self) -> bool {
        self.speed_limited
    }

    /// The external torque on the ankle's (pitch, roll) hinges at tick `k` (time k dt), N m:
    /// every push active then, plus the random torque. Call once per tick, in order.
    #[inline]
    pub fn disturbance(&mut self, k: usize) -> Vector2<f64> {
        let d = &self.spec.disturbance;
        let mut tau = Vector2::zeros();
        for p in &d.push {
            // The ticks a fault of the same times would take: from the tick nearest time_s to
            // the one nearest its end, at least one (a push shorter than half a tick used to
            // be dropped).
            if active_ticks(p.time_s, p.duration_s, self.dt).contains(&k) {
                tau += Vector2::from(p.torque_nm);
            }
        }
        if !d.random_torque_nm.is_zero() {
            let a = self.disturbance_ar;
            let scale = (1.0 - a * a).sqrt();
            for i in 0..2 {
                let n: f64 = StandardNormal.sample(&mut self.disturbance_rng);
                let std = d.random_torque_nm.0[i];
                // A stationary start: the first value already has the full deviation.
                self.random_torque[i] = if k == 0 {
                    std * n
                } else {
                    a * self.random_torque[i] + scale * std * n
                };
            }
            tau += self.random_torque;
        }
        tau
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::plant::profile::PlantTable;

    fn m(psi: [f64; 2]) -> Measurement {
        Measurement {
            psi: Vector2::from(psi),
            psi_dot: Vector2::new(0.5, -0.25),
        }
    }

    fn robot(text: &str, seed: u64) -> Robot {
        let spec = PlantTable::new(text.parse().unwrap())
            .unwrap()
            .spec()
            .clone();
        Robot::new(spec, seed, 0.001, [45.0, 45.0]).unwrap()
    }

    #[test]
    fn the_ideal_robot_is_the_identity() {
        let mut r = Robot::ideal();
        let x = m([0.1, -0.2]);
        assert_eq!(r.sense(x), x);
        assert_eq!(
            r.actuate(Vector2::new(3.0, -4.0), Vector2::new(100.0, 1.0)),
            Vector2::new(3.0, -4.0)
        );
        assert_eq!(r.disturbance(0), Vector2::zeros());
    }

    #[test]
    fn offset_and_torque_scale_touch_only_their_signal() {
        let mut r = robot(
            "[sensor]\noffset_rad = [0.01, -0.02]\n[actuator]\ntorque_scale = [0.5, 2.0]\n",
            1,
        );
        let seen = r.sense(m([0.1, 0.1]));
        // 1e-15: one f64 addition each.
        assert!((seen.psi - Vector2::new(0.11, 0.08)).abs().max() < 1e-15);
        assert_eq!(seen.psi_dot, m([0.0, 0.0]).psi_dot, "velocities untouched");
        assert_eq!(
            r.actuate(Vector2::new(4.0, 4.0), Vector2::zeros()),
            Vector2::new(2.0, 8.0)
        );
    }

    #[test]
    fn readings_are_whole_counts_and_the_difference_velocity_is_counts_per_tick() {
        let mut r = robot("[sensor]\nencoder_bits = 14\nvelocity = 'difference'\n", 1);
        let count = 2.0 * std::f64::consts::PI / 16384.0;
        let mut last = None;
        for k in 0..200 {
            let truth = m([0.001 * k as f64 + 0.3, -0.0007 * k as f64]);
            let seen = r.sense(truth);
            for i in 0..2 {
                let n = seen.psi[i] / count;
                assert!((n - n.round()).abs() < 1e-9, "a whole count: {n}");
                assert!((seen.psi[i] - truth.psi[i]).abs() <= 0.5 * count + 1e-15);
                let v = seen.psi_dot[i] * 0.001 / count;
                assert!((v - v.round()).abs() < 1e-6, "whole counts per tick: {v}");
            }
            if let Some(l) = last {
                assert_eq!(seen.psi_dot, (seen.psi - l) / 0.001);
            } else {
                assert_eq!(
                    seen.psi_dot,
                    Vector2::zeros(),
                    "no difference on the first tick"
                );
            }
            last = Some(seen.psi);
        }
    }

    #[test]
    fn the_velocity_low_pass_has_its_time_constant() {
        let fc = 50.0;
        let mut r = robot(&format!("[sensor]\nvelocity_cutoff_hz = {fc}\n"), 1);
        let rest = Measurement {
            psi: Vector2::zeros(),
            psi_dot: Vector2::zeros(),
        };
        r.sense(rest);
        let step = Measurement {
            psi: Vector2::zeros(),
            psi_dot: Vector2::new(1.0, 1.0),
        };
        let tau_ticks = (1.0 / (2.0 * std::f64::consts::PI * fc) / 0.001).round() as usize;
        let mut y = 0.0;
        for _ in 0..tau_ticks {
            y = r.sense(step).psi_dot[0];
        }
        // After one time constant a first-order lag has risen to 1 - 1/e (0.632), within the
        // rounding of the time constant to whole ticks (3.2 ms to 3 ticks: 0.61).
        assert!((y - (1.0 - (-1.0f64).exp())).abs() < 0.03, "{y}");
    }

    #[test]
    fn a_delay_of_k_ticks_shifts_the_measurement_and_the_command_by_k() {
        let mut r = robot(
            "[sensor]\ndelay_ticks = 3\n[actuator]\ndelay_ticks = 2\n",
            1,
        );
        let seen: Vec<f64> = (0..10)
            .map(|k| r.sense(m([k as f64, 0.0])).psi[0])
            .collect();
        assert_eq!(seen, [0.0, 0.0, 0.0, 0.0, 1.0, 2.0, 3.0, 4.0, 5.0, 6.0]);
        let applied: Vec<f64> = (1..=6)
            .map(|k| r.actuate(Vector2::new(k as f64, 0.0), Vector2::zeros())[0])
            .collect();
        assert_eq!(applied, [0.0, 0.0, 1.0, 2.0, 3.0, 4.0]);
        r.reset();
        assert_eq!(
            r.actuate(Vector2::new(9.0, 0.0), Vector2::zeros())[0],
            0.0,
            "reset clears"
        );
        assert_eq!(
            r.sense(m([7.0, 0.0])).psi[0],
            7.0,
            "the first reading is held"
        );
    }

    #[test]
    fn the_torque_speed_limit_follows_the_dc_motor_line() {
        let mut r = robot("[actuator]\nno_load_speed_rad_s = 20.0\n", 1);
        // At half the no-load speed, half the stall torque is left in the direction of motion
        // and braking is not limited below the stall torque.
        let t = r.actuate(Vector2::new(40.0, -40.0), Vector2::new(10.0, 10.0));
        assert_eq!(t, Vector2::new(22.5, -40.0));
        assert!(r.speed_limited(), "the left motor's torque was cut");
        // Beyond the no-load speed the back EMF exceeds the supply: the torque can only brake
        // (45 (1 - 1.25) = -11.25 N m at most); against the motion the command passes.
        let t = r.actuate(Vector2::new(5.0, 5.0), Vector2::new(25.0, -10.0));
        assert_eq!(t, Vector2::new(-11.25, 5.0));
        assert!(r.speed_limited());
        // Inside the line nothing is cut, and the flag says so.
        let t = r.actuate(Vector2::new(5.0, -5.0), Vector2::new(10.0, 10.0));
        assert_eq!(t, Vector2::new(5.0, -5.0));
        assert!(!r.speed_limited());
    }

    #[test]
    fn noise_comes_from_the_robots_own_seeded_stream() {
        let text = "[sensor]\nnoise_rad = [0.001, 0.0]\nvelocity_noise_rad_s = [0.0, 0.1]\n";
        let draws = |seed: u64| {
            let mut r = robot(text, seed);
            (0..4000)
                .map(|_| r.sense(m([0.0, 0.0])))
                .collect::<Vec<_>>()
        };
        let (a, b, c) = (draws(1), draws(1), draws(2));
        assert_eq!(a, b, "the same seed gives the same noise");
        assert_ne!(a, c);
        let std = |f: &dyn Fn(&Measurement) -> f64| {
            (a.iter().map(|x| f(x).powi(2)).sum::<f64>() / a.len() as f64).sqrt()
        };
        // 4000 draws: the sample std is within ~3.4% (3 sigma of 1/sqrt(2n)) of the true one.
        assert!((std(&|x| x.psi[0]) / 0.001 - 1.0).abs() < 0.034);
        assert!((std(&|x| x.psi_dot[1] - (-0.25)) / 0.1 - 1.0).abs() < 0.034);
        assert!(
            a.iter().all(|x| x.psi[1] == 0.0 && x.psi_dot[0] == 0.5),
            "zero std: no noise"
        );
        let mut r = robot(text, 1);
        let first = r.sense(m([0.0, 0.0]));
        r.reset();
        assert_eq!(
            r.sense(m([0.0, 0.0])),
            first,
            "a reset starts the stream again"
        );
    }

    #[test]
    fn pushes_land_on_their_ticks_and_the_random_torque_has_its_deviation() {
        let mut r = robot(
            "[[disturbance.push]]\ntime_s = 0.005\nduration_s = 0.003\ntorque_nm = [2.0, -1.0]\n",
            1,
        );
        let on: Vec<usize> = (0..20)
            .filter(|&k| r.disturbance(k) != Vector2::zeros())
            .collect();
        assert_eq!(on, [5, 6, 7]);
        assert_eq!(r.disturbance(6), Vector2::new(2.0, -1.0));
        let text = "[disturbance]\nrandom_torque_nm = [1.5, 0.0]\nrandom_cutoff_hz = 20.0\n";
        let series = |seed| {
            let mut r = robot(text, seed);
            (0..200_000).map(|k| r.disturbance(k)).collect::<Vec<_>>()
        };
        let (a, b) = (series(3), series(3));
        assert_eq!(a, b);
        assert!(a.iter().all(|t| t[1] == 0.0));
        let std = (a.iter().map(|t| t[0] * t[0]).sum::<f64>() / a.len() as f64).sqrt();
        // 200 s of a 20 Hz process: ~25,000 correlation times, so the sample deviation is
        // within a few percent of 1.5.
        assert!((std / 1.5 - 1.0).abs() < 0.05, "{std}");
        // Low-passed: consecutive values are close (lag-1 correlation e^{-2 pi 20 / 1000}).
        let lag1 = a.windows(2).map(|w| w[0][0] * w[1][0]).sum::<f64>()
            / a.iter().map(|t| t[0] * t[0]).sum::<f64>();
        assert!(
            (lag1 - (-2.0 * std::f64::consts::PI * 0.02f64).exp()).abs() < 0.01,
            "{lag1}"
        );
    }
}
