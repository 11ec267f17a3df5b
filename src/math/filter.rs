//! The first-order low-pass, y += a (x - y), that the robot's velocity estimate, its random
//! disturbance and the controllers' disturbance observer share.

/// The coefficient a of a first-order low-pass with cut-off `hz`, sampled every `dt` seconds:
/// a = 1 - exp(-2 pi hz dt) (the exact discretisation of 1 / (1 + s / (2 pi hz))).
pub fn lowpass_coefficient(hz: f64, dt: f64) -> f64 {
    1.0 - (-2.0 * std::f64::consts::PI * hz * dt).exp()
}
