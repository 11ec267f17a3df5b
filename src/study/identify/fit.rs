//! The dynamic fit: inertia and viscous friction per motor, the dead time and the torque
//! bandwidth, by output error over short windows ([`window_error`]).
//!
//! For a dead time D and a bandwidth f the windows' error depends on each motor's (I, b)
//! almost alone (the load's cross slopes are the only coupling), so both motors' pairs are
//! searched at once by golden sections run side by side (each motor's bracket shrinks by its
//! own error), I on a log scale then b, twice. D is searched over 0..=6 and f over a coarse
//! log grid with "no lag" among it, then f is refined by a golden section on log f. Why no
//! optimisation crate: two scalar golden sections and a grid are twenty lines; a general
//! least-squares crate would still need the windowed simulation written here, and its
//! derivatives would be finite differences of it.

use crate::control::mppi::model::ActuatorModel;
use crate::study::identify::drive::Record;
use crate::study::identify::dynamic::{Window, torque_history, window_error};

/// The golden ratio's conjugate, (sqrt 5 - 1) / 2.
const INV_PHI: f64 = 0.618_033_988_749_895;

/// Minimises `f` componentwise on `[lo, hi]` (each component's error depending on its own
/// argument only) by `iters` golden-section steps side by side; returns the best point seen.
pub fn golden2(
    lo: [f64; 2],
    hi: [f64; 2],
    iters: usize,
    f: &mut dyn FnMut([f64; 2]) -> [f64; 2],
) -> [f64; 2] {
    let (mut a, mut b) = (lo, hi);
    let mut c = [0, 1].map(|m| b[m] - INV_PHI * (b[m] - a[m]));
    let mut d = [0, 1].map(|m| a[m] + INV_PHI * (b[m] - a[m]));
    let mut fc = f(c);
    let mut fd = f(d);
    for _ in 0..iters {
        // Each motor moves one end; the next point to evaluate is its new inner point.
        let mut next = [0.0; 2];
        let mut left = [false; 2];
        for m in 0..2 {
            left[m] = fc[m] < fd[m];
            if left[m] {
                b[m] = d[m];
                d[m] = c[m];
                fd[m] = fc[m];
                c[m] = b[m] - INV_PHI * (b[m] - a[m]);
                next[m] = c[m];
            } else {
                a[m] = c[m];
                c[m] = d[m];
                fc[m] = fd[m];
                d[m] = a[m] + INV_PHI * (b[m] - a[m]);
                next[m] = d[m];
            }
        }
        let fv = f(next);
        for m in 0..2 {
            if left[m] {
                fc[m] = fv[m];
            } else {
                fd[m] = fv[m];
            }
        }
    }
    [0, 1].map(|m| if fc[m] < fd[m] { c[m] } else { d[m] })
}

/// Minimises a scalar `f` on `[lo, hi]` by `iters` golden-section steps; returns (x, f(x)).
pub fn golden(lo: f64, hi: f64, iters: usize, f: &mut dyn FnMut(f64) -> f64) -> (f64, f64) {
    let (mut a, mut b) = (lo, hi);
    let mut c = b - INV_PHI * (b - a);
    let mut d = a + INV_PHI * (b - a);
    let (mut fc, mut fd) = (f(c), f(d));
    for _ in 0..iters {
        if fc < fd {
            b = d;
            d = c;
            fd = fc;
            c = b - INV_PHI * (b - a);
            fc = f(c);
        } else {
            a = c;
            c = d;
            fc = fd;
            d = a + INV_PHI * (b - a);
            fd = f(d);
        }
    }
    if fc < fd { (c, fc) } else { (d, fd) }
}

/// The data and the fixed part of a fit.
pub struct Problem<'a> {
    /// The excitation's log.
    pub record: &'a Record,
    /// The windows.
    pub windows: Vec<Window>,
    /// Readings that fit each window's initial velocity.
    pub past: usize,
    /// Readings predicted per window after them.
    pub horizon: usize,
    /// The tick, s.
    pub dt: f64,
    /// Golden-section steps per parameter pass.
    pub iters: usize,
}

/// One candidate's result.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Candidate {
    /// Dead time, ticks.
    pub delay: usize,
    /// Bandwidth, Hz (None: no lag).
    pub bandwidth_hz: Option<f64>,
    /// Fitted inertia per motor, kg m^2.
    pub inertia: [f64; 2],
    /// Fitted viscous friction per motor, N m s/rad.
    pub viscous: [f64; 2],
    /// The windows' RMS error per motor, rad.
    pub error: [f64; 2],
}

impl Candidate {
    /// Both motors' errors together.
    pub fn cost(&self) -> f64 {
        self.error[0].powi(2) + self.error[1].powi(2)
    }
}

impl Problem<'_> {
    /// (I, b) per motor for the dead time and bandwidth of `base`, whose load, Coulomb
    /// friction and torque limit are kept.
    pub fn fit(&self, base: &ActuatorModel, delay: usize, bandwidth_hz: Option<f64>) -> Candidate {
        let mut model = ActuatorModel {
            bandwidth_hz,
            delay_ticks: delay as i64,
            ..base.clone()
        };
        let lag = model.lag_coefficient(self.dt);
        let torque = torque_history(&model, &self.record.command, delay, lag);
        let error = |model: &ActuatorModel| {
            window_error(
                model,
                self.record,
                &torque,
                delay,
                lag,
                self.dt,
                &self.windows,
                (self.past, self.horizon),
            )
        };
        let mut inertia = [0.035; 2];
        let mut viscous = [0.0; 2];
        for _ in 0..2 {
            let ln = golden2(
                [(0.004f64).ln(); 2],
                [(0.3f64).ln(); 2],
                self.iters,
                &mut |x| {
                    model.inertia_kgm2.0 = x.map(f64::exp);
                    model.viscous_nms.0 = viscous;
                    error(&model)
                },
            );
            inertia = ln.map(f64::exp);
            viscous = golden2([0.0; 2], [1.0; 2], self.iters, &mut |x| {
                model.inertia_kgm2.0 = inertia;
                model.viscous_nms.0 = x;
                error(&model)
            });
        }
        model.inertia_kgm2.0 = inertia;
        model.viscous_nms.0 = viscous;
        Candidate {
            delay,
            bandwidth_hz,
            inertia,
            viscous,
            error: error(&model),
        }
    }
}

/// The coarse bandwidths searched with every dead time, Hz (None: no lag).
pub const COARSE_BANDWIDTHS: [Option<f64>; 7] = [
    None,
    Some(75.0),
    Some(150.0),
    Some(300.0),
    Some(600.0),
    Some(1200.0),
    Some(2400.0),
];

/// The largest dead time searched, ticks.
pub const MAX_SEARCH_DELAY: usize = 6;

/// Searches D and f on `coarse` (every window: the dead time shows best where the torque
/// reverses), then, with that D, f again on `fine` (the one-sided windows, where the gearbox's
/// play does not blur the lag): the coarse grid, then a golden section on log f between the
/// best one's neighbours. Returns every coarse candidate and the best of the fine fit.
pub fn search(
    coarse: &Problem<'_>,
    fine: &Problem<'_>,
    base: &ActuatorModel,
) -> (Vec<Candidate>, Candidate) {
    let mut all = Vec::new();
    for delay in 0..=MAX_SEARCH_DELAY {
        for f in COARSE_BANDWIDTHS {
            all.push(coarse.fit(base, delay, f));
        }
    }
    let delay = all
        .iter()
        .min_by(|a, b| a.cost().total_cmp(&b.cost()))
        .expect("candidates")
        .delay;
    let on_fine: Vec<Candidate> = COARSE_BANDWIDTHS
        .iter()
        .map(|&f| fine.fit(base, delay, f))
        .collect();
    let mut best = *on_fine
        .iter()
        .min_by(|a, b| a.cost().total_cmp(&b.cost()))
        .expect("candidates");
    if let Some(f) = best.bandwidth_hz {
        // Between the coarse neighbours (a factor 2 each way).
        let (ln, _) = golden((f / 2.0).ln(), (f * 2.0).ln(), fine.iters, &mut |x| {
            fine.fit(base, delay, Some(x.exp())).cost()
        });
        let candidate = fine.fit(base, delay, Some(ln.exp()));
        if candidate.cost() < best.cost() {
            best = candidate;
        }
    }
    (all, best)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::control::mppi::model::MotorState;
    use crate::plant::spec::Pair;
    use crate::study::identify::dynamic::command_at;

    #[test]
    fn golden_sections_side_by_side_find_each_motors_own_minimum() {
        let x = golden2([0.0; 2], [10.0; 2], 40, &mut |x| {
            [(x[0] - 2.0).powi(2), (x[1] - 7.5).powi(2)]
        });
        assert!(
            (x[0] - 2.0).abs() < 1e-6 && (x[1] - 7.5).abs() < 1e-6,
            "{x:?}"
        );
        let (x, _) = golden(-1.0, 3.0, 40, &mut |x| (x - 0.25).abs());
        assert!((x - 0.25).abs() < 1e-6);
    }

    /// A record the model itself makes: readings one tick old, the command of tick k taken
    /// into the loop at tick k - 1 + D, as the module's convention says.
    fn synthetic(model: &ActuatorModel, ticks: usize) -> Record {
        let dt = 0.001;
        let lag = model.lag_coefficient(dt);
        let delay = model.delay() as isize;
        let command: Vec<[f64; 2]> = (0..ticks)
            .map(|k| {
                let t = k as f64 * dt;
                let square = |p: f64| if (t / p).fract() < 0.5 { 4.0 } else { -4.0 };
                [square(0.031), square(0.047)]
            })
            .collect();
        let mut motors = [MotorState::default(); 2];
        let mut rec = Record::default();
        // The reading of tick 0 and of tick 1 both show the state of tick 0.
        rec.psi.push([0.0; 2]);
        for t in 0..ticks - 1 {
            rec.psi.push([motors[0].psi, motors[1].psi]);
            model.step(
                &mut motors,
                command_at(&command, t as isize + 1 - delay),
                dt,
                lag,
            );
        }
        rec.psi_dot = vec![[0.0; 2]; ticks];
        rec.command = command;
        rec
    }

    #[test]
    fn the_fit_finds_the_dead_time_and_lag_of_a_record_the_model_made() {
        let truth = ActuatorModel {
            inertia_kgm2: Pair([0.036, 0.034]),
            viscous_nms: Pair([0.05, 0.05]),
            delay_ticks: 2,
            bandwidth_hz: Some(300.0),
            ..ActuatorModel::default()
        };
        let rec = synthetic(&truth, 600);
        let problem = Problem {
            record: &rec,
            windows: (20..570)
                .step_by(5)
                .map(|tick| Window {
                    tick,
                    motors: [true; 2],
                })
                .collect(),
            past: 6,
            horizon: 15,
            dt: 0.001,
            iters: 30,
        };
        let base = ActuatorModel::default();
        let (_, best) = search(&problem, &problem, &base);
        assert_eq!(best.delay, 2);
        let f = best.bandwidth_hz.expect("a lag");
        assert!((f / 300.0 - 1.0).abs() < 0.02, "{f} Hz");
        for m in 0..2 {
            let e = best.inertia[m] / truth.inertia_kgm2.0[m] - 1.0;
            assert!(e.abs() < 0.01, "motor {m}: I {}", best.inertia[m]);
        }
    }
}
