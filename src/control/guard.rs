//! What a controller does when the robot's reading is lost: the fallback every controller
//! built by the registry runs behind ([`Guarded`]), so that no NaN reaches the plant.
//!
//! A reading is *lost* for a motor when its angle or velocity is not finite (an encoder
//! dropout, [`crate::plant::faults`]). Then:
//! - **the lost motor gets zero torque** (safe torque off, what a drive does when it loses its
//!   encoder: it does not drive a motor it cannot see);
//! - **the other motor** runs the controller's law on a held reading: the lost motor's last
//!   good angle with zero velocity (its velocity is unknown), through
//!   [`Controller::tick_held`];
//! - the tick's status carries [`TickFault::ReadingHeld`]. Before any good reading there is
//!   nothing to hold: both motors get zero torque, [`TickFault::ReadingLost`].
//!
//! Holding the lost motor's torque at its recent mean instead was measured worse: on the
//! `encoder_dropout` scenario MPPI's foot drifted 47 mrad in 50 ms against 20 mrad with the
//! torque off, because MPPI's torque dithers by about 10 N m at the limit and a 20-tick mean
//! of it is 1 N m off the holding torque, which the 0.03 kg m^2 motor turns into tens of mrad.
//!
//! | controller | on a held reading (the motor that still reads) | when the mapping fails |
//! |---|---|---|
//! | `mppi` | holds psi^d and the nominal sequence (no optimisation on a stale state); the actuator PD pulls toward the held psi^d | the rollouts have no cost: the nominal sequence is kept ([`TickFault::NoFiniteRollout`]), psi^d moves on with it |
//! | `pd`, `pd_clip`, `pd_ramp`, `pd_cbf` | Eq. (9) on the held reading | limp: zero torque for the tick ([`TickFault::OutsideWorkspace`]) |
//! | `mpc` | its QP on the held reading | limp, as the PD |
//!
//! A frozen or jumped encoder reads finite values: no guard can tell it from a real motion,
//! so each controller acts on it as on any reading (that is the fault's test). A torque the
//! controller returns that is not finite stops the run ([`crate::sim::episode`]).

use nalgebra::Vector2;

use crate::control::TickStatus;
use crate::control::pd::limp;
use crate::control::{Command, Controller, JointLimits, JointReference, Measurement, TickFault};

/// The last good reading, per motor.
#[derive(Debug, Clone, Copy, Default)]
pub struct ReadingGuard {
    last: [Option<f64>; 2],
}

/// What the guard makes of a reading.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Screened {
    /// Every value finite: the reading as it came.
    Good(Measurement),
    /// A motor's reading lost: its last good angle, zero velocity; which motors were lost.
    Held(Measurement, [bool; 2]),
    /// A motor's reading lost before any good one.
    Lost,
}

impl ReadingGuard {
    /// Forgets every reading.
    pub fn reset(&mut self) {
        self.last = [None; 2];
    }

    /// Screens one reading.
    #[inline]
    pub fn screen(&mut self, m: &Measurement) -> Screened {
        let mut out = *m;
        let mut lost = [false; 2];
        for i in 0..2 {
            if m.psi[i].is_finite() && m.psi_dot[i].is_finite() {
                self.last[i] = Some(m.psi[i]);
            } else {
                let Some(psi) = self.last[i] else {
                    return Screened::Lost;
                };
                out.psi[i] = psi;
                out.psi_dot[i] = 0.0;
                lost[i] = true;
            }
        }
        if lost.contains(&true) {
            Screened::Held(out, lost)
        } else {
            Screened::Good(out)
        }
    }
}

/// A controller behind the reading guard.
pub struct Guarded {
    inner: Box<dyn Controller>,
    guard: ReadingGuard,
}

impl Guarded {
    /// `inner` behind a fresh guard.
    pub fn new(inner: Box<dyn Controller>) -> Self {
        Self {
            inner,
            guard: ReadingGuard::default(),
        }
    }
}

impl Controller for Guarded {
    fn name(&self) -> &str {
        self.inner.name()
    }

    /// Resets the guard and the controller; a lost value of the first reading is taken as
    /// zero for the controller's start (the guard holds nothing until a good one comes).
    fn reset(&mut self, m: &Measurement) {
        self.guard.reset();
        let clean = |v: Vector2<f64>| v.map(|x| if x.is_finite() { x } else { 0.0 });
        let start = Measurement {
            psi: clean(m.psi),
            psi_dot: clean(m.psi_dot),
        };
        self.inner.reset(&start);
    }

    fn tick(
        &mut self,
        m: &Measurement,
        r: &JointReference,
        limits: Option<&JointLimits>,
    ) -> (Command, TickStatus) {
        match self.guard.screen(m) {
            Screened::Good(m) => self.inner.tick(&m, r, limits),
            Screened::Held(m, lost) => {
                let (mut command, mut status) = self.inner.tick_held(&m, r, limits);
                for i in 0..2 {
                    if lost[i] {
                        // Safe torque off: a drive does not drive a motor it cannot see.
                        command.torque[i] = 0.0;
                    }
                }
                status.fault = Some(TickFault::ReadingHeld);
                (command, status)
            }
            Screened::Lost => (
                limp(),
                TickStatus::direct(std::time::Instant::now(), Some(TickFault::ReadingLost)),
            ),
        }
    }

    fn tick_held(
        &mut self,
        m: &Measurement,
        r: &JointReference,
        limits: Option<&JointLimits>,
    ) -> (Command, TickStatus) {
        self.inner.tick_held(m, r, limits)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn m(l: f64, r: f64) -> Measurement {
        Measurement {
            psi: Vector2::new(l, r),
            psi_dot: Vector2::new(1.0, 2.0),
        }
    }

    #[test]
    fn a_lost_motor_holds_its_last_angle_with_zero_velocity_and_the_other_reads_on() {
        let mut g = ReadingGuard::default();
        assert_eq!(
            g.screen(&m(f64::NAN, 0.2)),
            Screened::Lost,
            "nothing to hold yet"
        );
        assert_eq!(g.screen(&m(0.1, 0.2)), Screened::Good(m(0.1, 0.2)));
        let mut lost = m(f64::NAN, 0.3);
        lost.psi_dot[0] = f64::NAN;
        let Screened::Held(h, which) = g.screen(&lost) else {
            panic!("held")
        };
        assert_eq!(which, [true, false]);
        assert_eq!(h.psi, Vector2::new(0.1, 0.3));
        assert_eq!(h.psi_dot, Vector2::new(0.0, 2.0));
        // A velocity alone lost also holds.
        let mut v = m(0.15, 0.3);
        v.psi_dot[1] = f64::INFINITY;
        let Screened::Held(h, which) = g.screen(&v) else {
            panic!("held")
        };
        assert_eq!(which, [false, true]);
        assert_eq!(h.psi, Vector2::new(0.15, 0.3));
        assert_eq!(h.psi_dot, Vector2::new(1.0, 0.0));
        g.reset();
        assert_eq!(g.screen(&m(0.1, f64::NAN)), Screened::Lost);
    }
}
