//! The MPPI controller's settings (N, T, lambda, nu, R, the actuator PD, the sampling scheme,
//! ...) with the paper's values as defaults, and their validation.

use serde::{Deserialize, Serialize};

use super::model::{ActuatorModel, MAX_MODEL_DELAY};
use super::{CONTROL_COST_NAMES, ORIGIN_NAMES, ROLLOUT_MODEL_NAMES, SAMPLING_NAMES, SHIFT_NAMES};
use crate::control::joint_model::OBSERVER_FIELD;
use crate::settings::{FieldType, SettingError, check_fields, field};

crate::settings! {
    /// Settings of the MPPI controller. Defaults are the paper's Sec. IV-B values where it gives
    /// them; the rest are documented choices.
    ///
    /// The sweepable settings come first, in a sweep's grid order (the first varies slowest;
    /// `sampling` last, so the two schemes of a setting sit in adjacent rows).
    #[derive(Debug, Clone, PartialEq, serde::Serialize)]
    pub struct MppiSettings {
        /// Temperature lambda of the path-integral weights, Eq. (4): lower is more selective.
        /// Default 0.1 (the paper's step tests; it used 1.0 against limits to damp vibration).
        pub temperature: f64 = 0.1 => field().symbol("lambda").aliases(&["lambda"]).min(MIN_TEMPERATURE).max(MAX_TEMPERATURE).sweep().search_log(0.01, 10.0),
        /// Rollouts N sampled per tick. Default 200 (paper: as many as fit in 1 kHz).
        pub rollouts: usize = 200 => field().symbol("N").min(1.0).sweep(),
        /// Prediction horizon T in steps. Default 3.
        pub horizon: usize = 3 => field().symbol("T").unit("steps").min(1.0).sweep().search(1.0, 20.0),
        /// Exploration variance nu of the Gaussian perturbation of the desired actuator velocity,
        /// dpsi_dot ~ N(0, nu) per actuator, in rad^2/s^2. The paper uses the same nu in the
        /// (1 - 1/nu) factor of Eq. (3). Default 9 (standard deviation 3 rad/s). From 1e-6 (1 mrad/s)
        /// to 1e6 (1000 rad/s, a radian per tick): beyond, 1/nu or nu itself overflows the
        /// costs, and every rollout is dropped.
        pub exploration_variance: f64 = 9.0 => field().symbol("nu").aliases(&["nu"]).unit("rad^2/s^2").min(1e-6).max(1e6).sweep(),
        /// Diagonal of the control weight R of Eq. (3), (left, right), in s^2/rad^2 (cost per
        /// (rad/s)^2). The paper gives no value. Default 0.06 each, tuned on the MuJoCo ankle
        /// (0.2 rad step of Fig. 4, lambda 0.1, and the limit step of Fig. 5c-d, lambda 1; exact
        /// mapping, kp 2000, kd 20, rollouts from psi^d, antithetic sampling, N = 200; ranges and
        /// largest values over seeds 1-4):
        ///
        /// | R    | settling   | overshoot | steady RMS | violation at a 0.15 rad limit |
        /// |------|------------|-----------|------------|-------------------------------|
        /// | 0.03 | 32-46 ms   | 18 mrad   | 0.05 mrad  | 30 mrad                       |
        /// | 0.05 | 45-50 ms   | 2.0 mrad  | 0.05 mrad  | 9.3 mrad                      |
        /// | 0.06 | 55-59 ms   | 0.4 mrad  | 0.05 mrad  | 0.9 mrad                      |
        /// | 0.07 | 60-67 ms   | 1.8 mrad  | 0.05 mrad  | 0.6 mrad                      |
        /// | 0.08 | 69-369 ms  | 5.0 mrad  | 0.8 mrad   | 1.2 mrad                      |
        /// | 0.1  | 1.2-1.9 s  | 5.4 mrad  | 1.6 mrad   | 0.5 mrad                      |
        ///
        /// R sets the arrival speed: below 0.06 the joints reach a limit at up to ~10 rad/s,
        /// faster than a 3 ms horizon and 45 N m motors can brake for, and the violation depends
        /// on the draw (0-9 mrad at 0.05). From about 0.08 on, u no longer comes to rest: the
        /// joints wander by about 1 mrad (pairs or not) and the step may take a second to stay in
        /// its band. Eq. (3) read as Williams et al.'s control cost with Sigma = lambda R^-1 would
        /// give R = lambda. At most 1e6 (10^7 times the default: past it R du^2 overflows).
        pub control_weight: [f64; 2] = [0.06, 0.06] => field().symbol("R").aliases(&["R"]).unit("s^2/rad^2").non_negative().max(1e6).sweep().search_log(0.01, 0.2),
        /// Weight of the squared joint tracking error |q^d - q|^2 in Eq. (6), per rad^2.
        /// Default 1000, at most 1e9.
        pub tracking_weight: f64 = 1000.0 => field().symbol("w_track").unit("1/rad^2").non_negative().max(1e9).sweep(),
        /// Cost P added per rollout step whose joint state lies outside the limits (the indicator
        /// term of Eq. 6). Default 1e6, at most 1e12.
        pub limit_penalty: f64 = 1e6 => field().symbol("P").non_negative().max(1e12).sweep(),
        /// Depth of the limit cost, 1/rad: a step outside the limits costs P (1 + s e), e how far
        /// outside (rad, summed over the joints). Default 0, the paper's flat indicator of Eq. (6),
        /// bit for bit. With the flat cost a foot already past a limit gets no pull back: every
        /// rollout then pays the same penalty, which cancels in the weights, and the tracking cost
        /// takes the foot on to the target (measured on the ideal sine with the actuator model and
        /// the stiff ideal gains: through the limit by 100 mrad on 1 seed of 4).
        pub limit_slope: f64 = 0.0 => field().symbol("s").unit("1/rad").non_negative().max(1e9),
        /// Actuator PD stiffness Kp in N m/rad, tau = Kp (psi^d - psi) + Kd (psi_dot^d - psi_dot).
        /// Default 2000 (the paper gives no value): a stiff actuator loop (about 240 rad/s with the
        /// 0.03 kg m^2 rotors plus the foot, slightly over-damped with `kd`), so the motors follow
        /// psi^d closely and stop where MPPI stops them at a joint limit. With 300 N m/rad the
        /// motors' lag let the foot run 5-10 mrad past a limit.
        pub kp: f64 = 2000.0 => field().symbol("actuator kp").unit("N m/rad").non_negative().sweep().search_log(50.0, 6000.0),
        /// Actuator PD damping Kd in N m s/rad. Default 20.
        pub kd: f64 = 20.0 => field().symbol("actuator kd").unit("N m s/rad").non_negative().sweep().search_log(1.0, 48.0),
        /// Smooth (low-frequency) exploration: the correlation rho of each rollout's perturbation
        /// from one horizon step to the next, du_h = rho du_{h-1} + sqrt(1 - rho^2) e_h with white
        /// e_h of variance nu (an AR(1) colouring: every du_h keeps variance nu, consecutive steps
        /// move together). In [0, 1); default 0, white noise as in Algorithm 1, bit for bit.
        pub noise_correlation: f64 = 0.0 => field().symbol("rho").min(0.0).below(1.0).sweep(),
        /// Adaptive temperature: the effective sample size of the weights, ESS = 1 / sum w_n^2,
        /// that lambda is steered to, as a fraction of the rollouts used. Each tick
        /// log lambda += `temperature_rate` (`ess_target` - ESS / N): too few rollouts carry the
        /// update, lambda rises. It starts at `temperature` on every reset and stays within
        /// [1e-4, 1e4]. In (0, 1]; 0 (the default) keeps lambda fixed.
        pub ess_target: f64 = 0.0 => field().symbol("ESS/N").min(0.0).max(1.0).sweep(),
        /// The warm start: after each tick u_h <- u_{h+1}, and the last element `"repeat"`s
        /// (the default: a velocity plan carries on past the horizon) or becomes zero
        /// (`"zero"`: Williams et al.'s and pytorch_mppi's shift). From the measured psi with a
        /// small control cost (R = lambda / nu = 0.011) the repeated element winds psi^d up
        /// (0.4-0.76 rad of steady error on the ankle, seeds 1-5): the carried-on tail makes the
        /// nominal sequence a second integrator beside psi^d. The zero fill forgets an update
        /// after T ticks. From psi^d the two are equivalent.
        pub shift: Shift = Shift::Repeat => field().sweep(),
        /// The control cost of a rollout: `"eq3"`, the paper's Eq. (3) as printed with R (the
        /// default), or `"information"`, the information-theoretic form of Williams et al. that
        /// pytorch_mppi and MPPI-Generic use, lambda u^T Sigma^-1 du (only the cross term; R is
        /// then not used).
        pub control_cost: ControlCost = ControlCost::Eq3 => field().symbol("cost").sweep(),
        /// Where each tick's rollouts start (psi_0 of Algorithm 1): `"measured"`, the measured
        /// actuator angles as in the paper, or `"desired"`, the integrated command psi^d, whose
        /// dynamics Eq. (5) describes exactly (the actuator PD's lag then stays out of the model).
        /// Default "desired". The measured cause (`tests/literal.rs`, `results/sweep/literal/`):
        /// from the measured psi MPPI closes its loop around the plant's tick of measurement
        /// latency. With R = 0.06 that ran 50 mrad through the limit below (past the limit every
        /// rollout pays the same flat penalty, so the tracking cost takes the foot to the target),
        /// and with the information-form cost it oscillates by 0.2-0.35 rad. On a plant read
        /// without latency (`plant.sensor.fresh`) the measured origin holds the limit. With the
        /// repeated last element ([`Shift::Repeat`]) and a small control cost it winds psi^d up on
        /// either plant. From psi^d both the latency and the actuator PD's lag stay outside MPPI's
        /// loop. The cost is still evaluated on q(psi) through the mapping, and psi^d is re-anchored
        /// on the measurement at every reset.
        pub rollout_origin: RolloutOrigin = RolloutOrigin::Desired => field().symbol("origin").sweep(),
        /// What the rollouts model between the sampled velocity and the joints:
        /// `"kinematic"`, the paper's Eq. (5), psi_{h+1} = psi_h + u_h dt, the motors following
        /// psi^d at once (the default); or `"actuator"`, the actuator loop of
        /// [`ActuatorModel`] (`[controller.model]` or `model_file`): psi^d integrates the
        /// sampled velocity, this controller's own actuator PD (`kp`, `kd`) gives the command, the
        /// command waits out the dead time, the torque lag, the torque-speed line and the
        /// saturation act, and the motors move with their inertia, friction and load; the cost
        /// is taken on q(psi) of the predicted motor angles. Needs `rollout_origin = "predicted"`.
        pub rollout_model: RolloutModel = RolloutModel::Kinematic => field().symbol("model"),
        /// How the N perturbation sequences are drawn: `"antithetic"` pairs (the default) or
        /// `"independent"` draws. See [`Sampling`].
        pub sampling: Sampling = Sampling::Antithetic => field().sweep(),
        /// Rollout time step dt in seconds, also the control period used to integrate psi^d.
        /// Default 0.001 (1 kHz); from 1e-6 (1 MHz) to 0.1 s (10 Hz).
        pub dt: f64 = 0.001 => field().unit("s").min(1e-6).max(0.1),
        /// Length of one rollout step, s: a whole number of control periods `dt`, each input u_h
        /// held over it (the actuator model still steps at `dt` inside it), so that T steps cover
        /// T `rollout_dt_s` seconds: a horizon over the actuator loop's 10-30 ms without a large
        /// T. The plan is indexed by time: each tick it moves on by dt, u_h <- u_h + (u_{h+1} -
        /// u_h) dt / `rollout_dt_s`. Absent (the default): `dt`, Eq. (5) and the shift of
        /// Algorithm 1, bit for bit.
        pub rollout_dt_s: Option<f64> = None => field().unit("s").positive().max(0.1).example("0.002"),
        /// Shielded MPPI: MPPI's torque through the exponential barrier of `pd_cbf`
        /// ([`crate::control::pd_cbf::Barrier`]) on the joint limits, its rate p in 1/s (k1 = 2 p,
        /// k0 = p^2), with the motors' inertias of `[controller.model]` and a disturbance
        /// observer (`shield_observer_hz`) as its model. Absent (the default): no shield.
        pub shield_rate: Option<f64> = None => field().symbol("p").unit("1/s").positive().example("40.0"),
        /// Cut-off of the shield's disturbance observer, Hz (0 turns it off). Default 20.
        pub shield_observer_hz: f64 = 20.0 => OBSERVER_FIELD,
        /// Wall-time budget of one tick in seconds (the paper's 0.85 ms timeout). Past it the
        /// tick evaluates no further chunk of rollouts and updates u from those it has; the first
        /// chunk is always evaluated, so every tick improves u. `inf` disables it. Default 0.00085.
        pub deadline_s: f64 = 0.00085 => field().unit("s").positive().or_infinite(),
        /// Rollouts per chunk: how many are rolled out, batch-mapped and costed between two
        /// deadline checks. Default 128 (the deadline overshoots by at most one chunk's time, about
        /// 6 us at the paper setting; a chunk's arrays, about 30 KB at T = 3, stay in L1; 32 and 64
        /// cost 0.1-0.3 us a tick more in clock reads and loop set-up).
        pub chunk_rollouts: usize = 128 => field().min(1.0),
        /// Anti-windup bound on |psi^d - psi| per actuator, in radians: psi^d is clamped to within
        /// it of the measured psi after integration, so a blocked or saturated motor does not wind
        /// the reference away. `None` (the default) integrates psi^d freely, as the paper does.
        pub max_position_lead: Option<f64> = None => field().unit("rad").positive().or_infinite().example("0.05"),
        /// Threads that evaluate rollouts, the calling one included: 1 (the default) evaluates
        /// every rollout on the caller; 0 takes every CPU the process may use, and more than
        /// those CPUs is capped at them (with a warning: the extra ones would only wait on each
        /// other, and the commands are the same on any count). Extra threads are
        /// spawned once, in [`Mppi::new`](super::Mppi::new), and used only for ticks with at least
        /// `parallel_min_rollouts` rollouts. The commands do not depend on it.
        pub threads: usize = 1 => field().max(MAX_THREADS as f64),
        /// Fewest rollouts N for which a tick uses the worker threads. Default 2000. Measured by
        /// `ankle-mppi bench` on the 2-CPU bench machine: back to back, where the worker spins
        /// between ticks, two threads are faster from N = 200-500; in a loop paced at 1 kHz the
        /// worker parks between ticks and waking it costs about 50 us, so two threads pay only
        /// from N = 5000 there (at N = 2000: 151 us on one thread, 171 us on two). With
        /// `threads` > 1 in a paced loop, set this to 5000.
        pub parallel_min_rollouts: usize = 2000 => field(),
        /// Follow a moving reference without lag: centre the control cost of Eq. (3) on the
        /// actuator velocity that the reference's own velocity asks for, u_ref = J(psi_0)^-1
        /// q_dot^d (J = dq/dpsi from the mapping at the rollouts' start), so that R penalises
        /// u - u_ref instead of u, and compare rollout step h with the reference extrapolated to
        /// its time, q^d + q_dot^d (h + 1) dt. Default false (the paper's Eqs. 3 and 6).
        ///
        /// Without it R pulls u toward zero at every tick, so a moving reference is followed with
        /// a lag that balances that pull against the tracking cost: on the MuJoCo ankle, 8 mrad at
        /// 0.6 rad/s (about 14 ms) in the spline of Fig. 6, roll RMSE 2.2 mrad (paper 1.2). With
        /// it, 0.24-0.26 mrad; the clipped sine of Fig. 7 is tracked to 3.0 mrad RMS in roll
        /// against the clipped reference instead of 7.6, still without crossing the limits (seeds
        /// 1-3, network mapping; `scenarios/spline_feedforward.toml`, `sine_feedforward.toml`).
        /// While a reference lies beyond a limit, u_ref keeps asking to move into it; the limit
        /// penalty of Eq. (6) holds. A step's reference has no velocity, so steps are unchanged,
        /// bit for bit. Where the mapping gives no invertible Jacobian, u_ref is zero.
        pub velocity_feedforward: bool = false => field(),
        /// Gain of the adaptive temperature's log-lambda step per tick. Default 0.1.
        pub temperature_rate: f64 = 0.1 => field().non_negative(),
    }
    tables {
        /// The actuator-loop model of `rollout_model = "actuator"` ([`ActuatorModel`]).
        pub model: ActuatorModel,
    }
    hidden {
        /// Seed of the perturbations ([`crate::math::noise`]: one SplitMix64 stream per rollout and
        /// tick, keyed by the seed and the ticks since [`Controller::reset`](crate::control::Controller::reset)). Default 0.
        pub seed: u64 = 0,
    }
}

/// The warm start's last element ([`MppiSettings::shift`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Shift {
    /// Repeat the last element (ours).
    #[default]
    Repeat,
    /// Set it to zero (Williams et al., pytorch_mppi).
    Zero,
}

/// The control cost ([`MppiSettings::control_cost`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ControlCost {
    /// Eq. (3) as printed: (1 - 1/nu)/2 du^T R du + u^T R du + 1/2 u^T R u.
    #[default]
    Eq3,
    /// lambda u^T Sigma^-1 du, Sigma = nu I.
    Information,
}

/// How MPPI draws its N perturbation sequences. Either way each sequence is Gaussian with
/// variance nu per actuator and step, as Algorithm 1 asks; they differ in how the sequences of
/// one tick are correlated, which the paper does not say.
///
/// At rest the costs S_n differ mostly by terms even in the perturbation (the
/// (1 - 1/nu)/2 du^T R du term of Eq. 3 spreads them over several lambda at lambda = 0.1, and
/// the tracking cost is almost flat there), so independent draws make the update
/// sum_n w_n du_n a random vector of size ~ sigma / sqrt(N_eff): psi^d then jitters by about
/// 1 mrad RMS at N = 200 on the ankle, and the jitter falls only as 1 / sqrt(N). Mirrored
/// pairs (antithetic variates; "mirrored sampling" in evolution strategies) give both members
/// of a pair the same even terms, so that part of the update cancels exactly and only the odd
/// part, the cost's slope along du, moves u. Measured on the MuJoCo ankle (0.2 rad step,
/// lambda 0.1, R 0.06, network mapping, seeds 1-5, `scenarios/sweeps/sampling.toml`): roll
/// error after settling 0.013 mrad RMS with pairs at N = 200 to 3000, against 1.2 mrad
/// independent at N = 200 and 0.31 mrad at N = 3000 (the paper reports 0.29 mrad). The
/// information-form cost ([`ControlCost::Information`]) has no even term: its independent
/// draws jitter 0.24-0.29 mrad, the paper's number (`results/sweep/literal/`). At
/// lambda = 0.1 pairs need enough of them: at N = 50 and 100 the foot still wanders by 2 and
/// 0.9 mrad, as the weights are then so selective that a few pairs decide the update; from
/// lambda = 0.3 on, N = 50 holds the rest as well (0.012 mrad; seeds 1-2).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Sampling {
    /// Rollouts come in pairs (du, -du): rollout 2k + 1 is the mirror of rollout 2k, which
    /// draws from stream k. An unpaired last rollout (an odd N, or a deadline that stops
    /// after an odd number) is left out of the update, whose even part would not cancel.
    #[default]
    Antithetic,
    /// Every rollout n draws its own sequence from stream n.
    Independent,
}

/// Where MPPI's rollouts start each tick.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum RolloutOrigin {
    /// The measured actuator angles psi (the paper's psi_init, read literally).
    Measured,
    /// The desired actuator angles psi^d that the actuator PD tracks (the default).
    #[default]
    Desired,
    /// The reading brought forward over the loop's dead time with the commands already sent
    /// (a Smith predictor), under [`RolloutModel::Actuator`]: the rollouts start at the state
    /// the reading describes, replay the commands in flight through the model, and only then
    /// let the sampled inputs act.
    Predicted,
}

/// What MPPI's rollouts model ([`MppiSettings::rollout_model`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum RolloutModel {
    /// Eq. (5): psi_{h+1} = psi_h + u_h dt.
    #[default]
    Kinematic,
    /// The actuator loop of [`ActuatorModel`].
    Actuator,
}

/// The most threads a controller may start (a pool of 100,000 would exhaust the process).
pub const MAX_THREADS: usize = 256;
/// The least temperature, the adaptive temperature's own floor.
pub const MIN_TEMPERATURE: f64 = 1e-4;
/// The greatest temperature, the adaptive temperature's own ceiling.
pub const MAX_TEMPERATURE: f64 = 1e4;
/// The farthest a rollout may reach, rad: its perturbation's standard deviation sqrt(nu) over
/// the horizon, sqrt(nu) T `rollout_dt_s`. The motors move within about 1.6 rad; at 100 rad
/// (16 turns) the f32 rollout kernel resolves no better than 1e-5 rad and the mapped joint
/// states mean nothing, and further on they overflow it (every rollout dropped: psi^d never
/// moves). The paper's setting reaches 0.009 rad, the actuator-model scenarios 0.035.
pub const MAX_ROLLOUT_REACH_RAD: f64 = 100.0;
/// The most rollout steps N * T a tick may have: its buffers (ten 8-byte arrays of N T:
/// perturbations, counters, normals, states, joint states, step costs) stay under 320 MB, and
/// a tick then takes about a tenth of a second, far past any real-time use.
pub const MAX_ROLLOUT_STEPS: usize = 4_000_000;

impl MppiSettings {
    /// Checks every field against its descriptor's range, and the rules across fields (N T at
    /// most [`MAX_ROLLOUT_STEPS`], the rollouts' reach at most [`MAX_ROLLOUT_REACH_RAD`]).
    ///
    /// # Errors
    /// [`SettingError::Invalid`] naming the first bad field.
    ///
    /// ```
    /// use ankle_mppi::control::mppi::MppiSettings;
    /// use ankle_mppi::settings::SettingError;
    /// let s = MppiSettings { temperature: 0.0, ..MppiSettings::default() };
    /// let SettingError::Invalid { path, .. } = s.validate().unwrap_err() else { panic!() };
    /// assert_eq!(path, "temperature");
    /// ```
    pub fn validate(&self) -> Result<(), SettingError> {
        check_fields(self)?;
        let invalid = |path: &str, value: String, expected: &str| SettingError::Invalid {
            path: path.into(),
            value,
            expected: expected.into(),
        };
        let actuator = self.rollout_model == RolloutModel::Actuator;
        let predicted = self.rollout_origin == RolloutOrigin::Predicted;
        if actuator != predicted {
            return Err(invalid(
                "rollout_origin",
                FieldType::to_value(&self.rollout_origin).to_string(),
                if actuator {
                    "\"predicted\" with rollout_model = \"actuator\" (its rollouts start from \
                     the reading brought forward over the dead time)"
                } else {
                    "\"desired\" or \"measured\" with rollout_model = \"kinematic\" (\"predicted\" \
                     needs the actuator model)"
                },
            ));
        }
        if self.model.delay() > MAX_MODEL_DELAY {
            return Err(invalid(
                "model.delay_ticks",
                self.model.delay_ticks.to_string(),
                "at most 20",
            ));
        }
        if self.substeps().is_none() {
            return Err(invalid(
                "rollout_dt_s",
                format!("{:?}", self.rollout_dt_s.unwrap_or(self.dt)),
                &format!(
                    "a whole number (1 to 100) of control periods dt = {} s",
                    self.dt
                ),
            ));
        }
        let reach = self.exploration_variance.sqrt() * self.horizon as f64 * self.rollout_dt();
        // NaN never arises: each factor is checked finite and in range above.
        if reach > MAX_ROLLOUT_REACH_RAD {
            return Err(invalid(
                "exploration_variance",
                format!(
                    "{} (with horizon = {} and a rollout step of {} s: a reach of {reach:e} rad)",
                    self.exploration_variance,
                    self.horizon,
                    self.rollout_dt()
                ),
                &format!(
                    "such that sqrt(exploration_variance) x horizon x the rollout step (dt, or \
                     rollout_dt_s) <= {MAX_ROLLOUT_REACH_RAD} rad: the motors move within 1.6 rad, \
                     and past it the f32 rollout kernel neither resolves nor holds the states"
                ),
            ));
        }
        if self
            .rollouts
            .checked_mul(self.horizon)
            .is_none_or(|n| n > MAX_ROLLOUT_STEPS)
        {
            return Err(SettingError::Invalid {
                path: "rollouts".into(),
                value: self.rollouts.to_string(),
                expected: "such that rollouts * horizon <= 4,000,000 (the tick's buffers would \
                           pass 320 MB; the paper's tick has 600 rollout steps, the largest \
                           that fits 0.85 ms here ~40,000)"
                    .into(),
            });
        }
        Ok(())
    }
}

crate::settings::choice_type!(Shift, SHIFT_NAMES, [Repeat, Zero]);
crate::settings::choice_type!(ControlCost, CONTROL_COST_NAMES, [Eq3, Information]);
crate::settings::choice_type!(Sampling, SAMPLING_NAMES, [Antithetic, Independent]);
crate::settings::choice_type!(RolloutOrigin, ORIGIN_NAMES, [Desired, Measured, Predicted]);
crate::settings::choice_type!(RolloutModel, ROLLOUT_MODEL_NAMES, [Kinematic, Actuator]);

impl MppiSettings {
    /// Control periods per rollout step (`rollout_dt_s` / `dt`, 1 without it), if whole.
    pub fn substeps(&self) -> Option<usize> {
        let Some(step) = self.rollout_dt_s else {
            return Some(1);
        };
        let m = (step / self.dt).round();
        ((1.0..=100.0).contains(&m) && (m * self.dt - step).abs() <= 1e-9 * step)
            .then_some(m as usize)
    }

    /// The length of a rollout step, s.
    pub fn rollout_dt(&self) -> f64 {
        self.rollout_dt_s.unwrap_or(self.dt)
    }
}
