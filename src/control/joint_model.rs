//! The simplest model of the ankle a controller can know, shared by the CBF filter
//! ([`crate::control::pd_cbf`]) and the linear MPC ([`crate::control::mpc`]): in joint space a
//! double integrator q'' = J B tau + d, with J the mapping's Jacobian at the measured psi,
//! B = diag(1 / I) each motor an inertia (the bundled model's effective inertia at a motor is
//! 0.035 kg m^2, measured from the first-step acceleration under a torque step; the rotor's
//! 0.03 armature dominates and the motors are decoupled to 2.5%), and d what the model leaves
//! out (gravity above all), estimated by a disturbance observer.

use nalgebra::{Matrix2, Vector2};

use crate::settings::{Field, field};

/// The loop's control period, s (1 kHz).
pub const DT: f64 = 0.001;

/// The default motor inertia of the model, kg m^2 (see the module docs).
pub const DEFAULT_INERTIA_KGM2: [f64; 2] = [0.035, 0.035];

/// J B: joint acceleration per motor torque at Jacobian `jacobian` and motor inertias
/// `inertia` (kg m^2).
pub fn input_matrix(jacobian: &Matrix2<f64>, inertia: [f64; 2]) -> Matrix2<f64> {
    jacobian * Matrix2::from_diagonal(&Vector2::new(1.0 / inertia[0], 1.0 / inertia[1]))
}

/// A disturbance observer: the low-passed joint acceleration that the model did not explain,
/// measured q'' (from successive q_dot) minus the model's J B tau for the torque sent.
#[derive(Debug, Clone, Copy)]
pub struct Observer {
    /// First-order low-pass coefficient per tick (0: off).
    alpha: f64,
    /// The last q_dot, the model's acceleration for the torque sent then, and the estimate.
    last: Option<(Vector2<f64>, Vector2<f64>, Vector2<f64>)>,
}

impl Observer {
    /// An observer with cut-off `hz` (0 turns it off: the estimate stays zero).
    pub fn new(hz: f64) -> Self {
        let alpha = if hz > 0.0 {
            crate::math::filter::lowpass_coefficient(hz, DT)
        } else {
            0.0
        };
        Self { alpha, last: None }
    }

    /// Forgets everything (a new episode).
    pub fn reset(&mut self) {
        self.last = None;
    }

    /// The estimate at this tick's q_dot (zero on the first tick or when off).
    pub fn estimate(&self, q_dot: Vector2<f64>) -> Vector2<f64> {
        match self.last {
            Some((v, modelled, d)) if self.alpha > 0.0 => {
                d + self.alpha * ((q_dot - v) / DT - modelled - d)
            }
            _ => Vector2::zeros(),
        }
    }

    /// The model's acceleration for the torque sent last tick, if any.
    pub fn modelled(&self) -> Option<Vector2<f64>> {
        self.last.map(|(_, m, _)| m)
    }

    /// Records this tick: its q_dot, the model's acceleration for the torque sent, and the
    /// estimate used.
    pub fn record(&mut self, q_dot: Vector2<f64>, modelled: Vector2<f64>, estimate: Vector2<f64>) {
        self.last = Some((q_dot, modelled, estimate));
    }
}

/// The descriptor of a model's motor inertias (left, right), kg m^2 (the CBF filter's and the
/// MPC's).
pub const INERTIA_FIELD: Field = field().symbol("I").unit("kg m^2").positive();

/// The descriptor of a disturbance observer's cut-off, Hz: >= 0 (0 turns it off) and below
/// half the 1 kHz control rate.
pub const OBSERVER_FIELD: Field = field().unit("Hz").min(0.0).below(500.0);

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_observer_converges_to_a_constant_unmodelled_acceleration() {
        // A joint accelerating at 2 rad/s^2 with no torque: the model explains nothing.
        let mut o = Observer::new(20.0);
        let mut v = Vector2::zeros();
        let mut d = Vector2::zeros();
        for _ in 0..500 {
            d = o.estimate(v);
            o.record(v, Vector2::zeros(), d);
            v += Vector2::new(2.0, -1.0) * DT;
        }
        assert!((d - Vector2::new(2.0, -1.0)).abs().max() < 1e-6, "{d}");
        assert_eq!(Observer::new(0.0).estimate(v), Vector2::zeros());
    }
}
