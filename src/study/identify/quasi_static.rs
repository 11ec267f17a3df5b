//! The quasi-static experiment: the load and the Coulomb friction at each motor from the
//! torque it takes to pass slowly through each pose of a grid, once from below and once from
//! above.
//!
//! A stiff PD on the measured motor angles moves both motors to a point `approach` below (or
//! above) the pose, holds, then moves them through it at a constant `speed`. While the motors
//! move at constant speed they do not accelerate, so the command balances the load and the
//! friction: `u = -load(psi) + sign(v) (Fc + b |v|)`. The command averaged over the readings
//! within `window` of the pose, from both sides, gives per motor one least-squares fit
//! `u = -(l0 + a psi) + s c` over the grid (`s` = +-1 the direction): the load affine in psi,
//! and `c = Fc + b speed`, from which the dynamic fit's viscous term is taken out afterwards.
//! The pose order and each pose's first direction are drawn from the seeded stream.

use nalgebra::{DMatrix, DVector};
use rand::RngExt;

use crate::math::noise::SplitMix64;
use crate::plant::PlantError;
use crate::study::identify::drive::{Bench, Record};

/// How the grid is run.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GridPlan {
    /// Poses per motor (n x n in all).
    pub points: usize,
    /// Half the grid's span in each motor angle about the start pose, rad.
    pub half_span_rad: f64,
    /// The speed through each pose, rad/s.
    pub speed_rad_s: f64,
    /// How far before the pose the constant-speed pass starts, rad.
    pub approach_rad: f64,
    /// The readings within this distance of the pose (both motors) are averaged, rad.
    pub window_rad: f64,
    /// The time to move to an approach point, s.
    pub move_s: f64,
    /// The hold there before the pass, s.
    pub hold_s: f64,
    /// The PD's stiffness, N m/rad, and damping, N m s/rad.
    pub kp: f64,
    /// See `kp`.
    pub kd: f64,
}

/// One pass through a pose: the averages over its window.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Pass {
    /// The grid pose, rad (reported motor angles).
    pub pose: [f64; 2],
    /// The direction of the pass (+1 up, -1 down).
    pub sign: f64,
    /// The mean reading over the window, rad.
    pub psi: [f64; 2],
    /// The mean command over the window, N m.
    pub command: [f64; 2],
    /// Readings averaged.
    pub samples: usize,
}

/// What the grid found.
#[derive(Debug, Clone, PartialEq)]
pub struct GridFit {
    /// The load at psi = 0, N m, per motor.
    pub load_nm: [f64; 2],
    /// d load_i / d(psi_left, psi_right), N m/rad, per motor i.
    pub slope: [[f64; 2]; 2],
    /// Half the difference between the two directions, N m: Fc + b speed.
    pub friction_nm: [f64; 2],
    /// The fit's residual RMS, N m, per motor.
    pub residual_nm: [f64; 2],
    /// The passes.
    pub passes: Vec<Pass>,
    /// The speed of the passes, rad/s.
    pub speed_rad_s: f64,
}

/// The reference of one tick: angle and velocity per motor, and the pass it belongs to.
#[derive(Debug, Clone, Copy)]
struct Target {
    psi: [f64; 2],
    psi_dot: [f64; 2],
    pass: Option<usize>,
}

/// The per-tick reference of the whole experiment, and its passes' poses and directions.
fn schedule(
    plan: &GridPlan,
    centre: [f64; 2],
    dt: f64,
    rng: &mut SplitMix64,
) -> (Vec<Target>, Vec<([f64; 2], f64)>) {
    let n = plan.points.max(1);
    let mut poses: Vec<[f64; 2]> = Vec::with_capacity(n * n);
    for i in 0..n {
        for j in 0..n {
            let at = |k: usize| {
                if n == 1 {
                    0.0
                } else {
                    -plan.half_span_rad + 2.0 * plan.half_span_rad * k as f64 / (n - 1) as f64
                }
            };
            poses.push([centre[0] + at(i), centre[1] + at(j)]);
        }
    }
    // Fisher-Yates from the seeded stream.
    for i in (1..poses.len()).rev() {
        let j = rng.random_range(0..=i);
        poses.swap(i, j);
    }
    let mut passes = Vec::with_capacity(2 * poses.len());
    for p in poses {
        let first = if rng.random::<bool>() { 1.0 } else { -1.0 };
        passes.push((p, first));
        passes.push((p, -first));
    }
    let ticks = |s: f64| (s / dt).round() as usize;
    let mut out = Vec::new();
    let mut at = centre;
    for (index, &(pose, sign)) in passes.iter().enumerate() {
        let start = [
            pose[0] - sign * plan.approach_rad,
            pose[1] - sign * plan.approach_rad,
        ];
        let m = ticks(plan.move_s).max(1);
        for k in 0..m {
            // A cosine blend: no step in the reference, zero velocity at both ends.
            let x = k as f64 / m as f64;
            let w = 0.5 - 0.5 * (std::f64::consts::PI * x).cos();
            let wd = 0.5 * std::f64::consts::PI * (std::f64::consts::PI * x).sin() / plan.move_s;
            out.push(Target {
                psi: [
                    at[0] + w * (start[0] - at[0]),
                    at[1] + w * (start[1] - at[1]),
                ],
                psi_dot: [wd * (start[0] - at[0]), wd * (start[1] - at[1])],
                pass: None,
            });
        }
        for _ in 0..ticks(plan.hold_s) {
            out.push(Target {
                psi: start,
                psi_dot: [0.0; 2],
                pass: None,
            });
        }
        let travel = 1.5 * plan.approach_rad;
        let r = ticks(travel / plan.speed_rad_s);
        let v = sign * plan.speed_rad_s;
        for k in 0..r {
            let s = v * k as f64 * dt;
            out.push(Target {
                psi: [start[0] + s, start[1] + s],
                psi_dot: [v, v],
                pass: Some(index),
            });
        }
        at = [start[0] + sign * travel, start[1] + sign * travel];
    }
    (out, passes)
}

/// Runs the grid on the bench.
///
/// # Errors
/// [`PlantError`] from the plant.
pub fn run(
    bench: &mut Bench<'_>,
    plan: &GridPlan,
    rng: &mut SplitMix64,
) -> Result<(Record, GridFit), PlantError> {
    let dt = bench.dt();
    // The grid is centred on the start pose as the first reading reports it (one tick).
    let first = bench.run("grid-start", 1, &mut |_, _| [0.0; 2])?;
    let (targets, passes) = schedule(plan, first.psi[0], dt, rng);
    let (kp, kd) = (plan.kp, plan.kd);
    let record = bench.run("grid", targets.len(), &mut |k, m| {
        let r = targets[k];
        [
            kp * (r.psi[0] - m.psi[0]) + kd * (r.psi_dot[0] - m.psi_dot[0]),
            kp * (r.psi[1] - m.psi[1]) + kd * (r.psi_dot[1] - m.psi_dot[1]),
        ]
    })?;
    let mut sums = vec![([0.0; 2], [0.0; 2], 0usize); passes.len()];
    for (k, target) in targets.iter().enumerate() {
        let Some(i) = target.pass else { continue };
        let (pose, _) = passes[i];
        let psi = record.psi[k];
        if (psi[0] - pose[0]).abs() <= plan.window_rad
            && (psi[1] - pose[1]).abs() <= plan.window_rad
        {
            let s = &mut sums[i];
            for m in 0..2 {
                s.0[m] += psi[m];
                s.1[m] += record.command[k][m];
            }
            s.2 += 1;
        }
    }
    let passes: Vec<Pass> = passes
        .iter()
        .zip(&sums)
        .filter(|(_, s)| s.2 > 0)
        .map(|(&(pose, sign), s)| {
            let n = s.2 as f64;
            Pass {
                pose,
                sign,
                psi: [s.0[0] / n, s.0[1] / n],
                command: [s.1[0] / n, s.1[1] / n],
                samples: s.2,
            }
        })
        .collect();
    let fit = fit(passes, plan.speed_rad_s);
    Ok((record, fit))
}

/// The least-squares fit of the passes: per motor `u = -(l0 + a psi) + s c`.
fn fit(passes: Vec<Pass>, speed_rad_s: f64) -> GridFit {
    let n = passes.len();
    let x = DMatrix::from_fn(n, 4, |r, c| match c {
        0 => 1.0,
        1 => passes[r].psi[0],
        2 => passes[r].psi[1],
        _ => passes[r].sign,
    });
    let mut out = GridFit {
        load_nm: [f64::NAN; 2],
        slope: [[f64::NAN; 2]; 2],
        friction_nm: [f64::NAN; 2],
        residual_nm: [f64::NAN; 2],
        passes,
        speed_rad_s,
    };
    if n < 4 {
        return out;
    }
    for m in 0..2 {
        let y = DVector::from_fn(n, |r, _| out.passes[r].command[m]);
        let Ok(theta) = x.clone().svd(true, true).solve(&y, 1e-12) else {
            continue;
        };
        out.load_nm[m] = -theta[0];
        out.slope[m] = [-theta[1], -theta[2]];
        out.friction_nm[m] = theta[3];
        let r = &y - &x * &theta;
        out.residual_nm[m] = (r.norm_squared() / n as f64).sqrt();
    }
    out
}
