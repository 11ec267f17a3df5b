//! A control tick must not touch the heap: a counting global allocator watches `tick`.
//!
//! The count is per thread, so the test harness's own allocations on other threads do not
//! leak into it; everything below runs in one test so nothing else shares this thread.

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;
use std::sync::Arc;

use ankle_mppi::control::mppi::{Mppi, MppiSettings, Sampling};
use ankle_mppi::control::pd::{PdController, PdSettings};
use ankle_mppi::control::{Controller, JointLimits, JointReference, Measurement};
use ankle_mppi::mapping::network::{MappingNetwork, Precision};
use ankle_mppi::mapping::{Mapping, OutsideWorkspace};
use nalgebra::{Matrix2, Vector2};

struct Counting;

thread_local! {
    static ALLOCATIONS: Cell<usize> = const { Cell::new(0) };
}

fn count() {
    // `try_with`: the slot may already be gone while a thread is being torn down.
    let _ = ALLOCATIONS.try_with(|n| n.set(n.get() + 1));
}

// SAFETY: forwards to the system allocator unchanged; only counts calls.
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        count();
        // SAFETY: same contract as the caller's.
        unsafe { System.alloc(layout) }
    }
    unsafe fn alloc_zeroed(&self, layout: Layout) -> *mut u8 {
        count();
        // SAFETY: same contract as the caller's.
        unsafe { System.alloc_zeroed(layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        count();
        // SAFETY: same contract as the caller's.
        unsafe { System.realloc(ptr, layout, new_size) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        // SAFETY: same contract as the caller's.
        unsafe { System.dealloc(ptr, layout) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

fn allocations() -> usize {
    ALLOCATIONS.with(Cell::get)
}

/// q = A psi inside |psi| <= 1 rad, outside the workspace beyond.
struct Linear;

const A: Matrix2<f64> = Matrix2::new(0.5, 0.5, 0.7, -0.7);

impl Mapping for Linear {
    fn name(&self) -> &str {
        "linear"
    }
    fn joint(&self, psi: Vector2<f64>) -> Result<Vector2<f64>, OutsideWorkspace> {
        self.joint_and_jacobian(psi).map(|(q, _)| q)
    }
    fn joint_and_jacobian(
        &self,
        psi: Vector2<f64>,
    ) -> Result<(Vector2<f64>, Matrix2<f64>), OutsideWorkspace> {
        if psi.abs().max() > 1.0 {
            return Err(OutsideWorkspace {
                left: psi[0],
                right: psi[1],
            });
        }
        Ok((A * psi, A))
    }
}

#[test]
fn ticks_do_not_allocate() {
    let mapping: Arc<dyn Mapping> = Arc::new(Linear);
    let limits = JointLimits::new(Vector2::new(-0.3, -0.3), Vector2::new(0.1, 0.05)).unwrap();
    let reference = JointReference {
        q: Vector2::new(0.25, 0.15),
        // A moving reference, for the velocity feedforward's Jacobian.
        q_dot: Vector2::new(0.3, -0.2),
    };
    let at = |psi| Measurement {
        psi,
        psi_dot: Vector2::new(0.5, -0.5),
    };

    // Everything a tick can go through: full ticks, ticks that hit the deadline, limits,
    // rollouts and measurements outside the workspace.
    let settings = [
        MppiSettings {
            deadline_s: f64::INFINITY,
            ..MppiSettings::default()
        },
        MppiSettings {
            deadline_s: 1e-12,
            ..MppiSettings::default()
        },
        MppiSettings {
            rollouts: 1000,
            horizon: 10,
            max_position_lead: Some(0.05),
            ..MppiSettings::default()
        },
        // Independent draws, and the velocity feedforward (one Jacobian per tick).
        MppiSettings {
            sampling: Sampling::Independent,
            velocity_feedforward: true,
            deadline_s: f64::INFINITY,
            ..MppiSettings::default()
        },
        // A horizon read at run time (not one of the unrolled ones), smooth exploration (the
        // AR(1) filter of the draws) and chunks of an odd size (ranges that start with a
        // mirrored rollout, drawn again).
        MppiSettings {
            horizon: 7,
            noise_correlation: 0.5,
            chunk_rollouts: 7,
            deadline_s: f64::INFINITY,
            ..MppiSettings::default()
        },
        // The worker pool: built in `new`, only woken per tick.
        MppiSettings {
            rollouts: 1000,
            threads: 2,
            parallel_min_rollouts: 1,
            deadline_s: f64::INFINITY,
            ..MppiSettings::default()
        },
        // The actuator loop in the rollouts (the predictor, the commands in flight, rollout
        // steps of 2 ms), also shielded, in chunks of an odd size and on the worker pool.
        ankle_mppi::study::bench::actuator_setting(),
        MppiSettings {
            shield_rate: Some(80.0),
            chunk_rollouts: 7,
            limit_slope: 1e4,
            ..ankle_mppi::study::bench::actuator_setting()
        },
        MppiSettings {
            threads: 2,
            parallel_min_rollouts: 1,
            deadline_s: f64::INFINITY,
            ..ankle_mppi::study::bench::actuator_setting()
        },
    ];
    let mut controllers: Vec<Box<dyn Controller>> = settings
        .into_iter()
        .map(|s| Box::new(Mppi::new(s, mapping.clone()).unwrap()) as Box<dyn Controller>)
        .collect();
    controllers.push(Box::new(
        PdController::new(PdSettings::default(), mapping.clone()).unwrap(),
    ));
    // The PD family built through the registry (clipped, ramped, CBF-filtered reference).
    for kind in ["pd_clip", "pd_ramp", "pd_cbf"] {
        let spec = ankle_mppi::control::registry::ControllerSpec::default_of(kind);
        let ctx = ankle_mppi::control::kind::BuildContext {
            mapping: mapping.clone(),
            seed: 1,
            enforce_deadline: false,
        };
        controllers.push(spec.build(&ctx).unwrap());
    }
    // The committed network, through both batch kernels (stack scratch only).
    for precision in [Precision::F64, Precision::F32] {
        let network: Arc<dyn Mapping> = Arc::new(
            MappingNetwork::load(concat!(
                env!("CARGO_MANIFEST_DIR"),
                "/assets/mapping_nn.json"
            ))
            .unwrap()
            .with_batch_precision(precision),
        );
        controllers.push(Box::new(
            Mppi::new(
                MppiSettings {
                    velocity_feedforward: true,
                    ..MppiSettings::default()
                },
                network,
            )
            .unwrap(),
        ));
    }
    let states = [
        Vector2::new(0.0, 0.0),
        Vector2::new(0.1, 0.05),
        Vector2::new(1.0, 0.0),
        Vector2::new(3.0, 0.0),
    ];

    for controller in &mut controllers {
        controller.reset(&at(Vector2::zeros()));
        let before = allocations();
        let mut sink = 0.0;
        for k in 0..200 {
            let m = at(states[k % states.len()]);
            let limits = (k % 2 == 0).then_some(&limits);
            let (command, status) = controller.tick(&m, &reference, limits);
            sink += command.torque[0] + status.compute_s;
        }
        let during = allocations() - before;
        assert!(sink.is_finite());
        assert_eq!(
            during,
            0,
            "{} allocated {during} times in 200 ticks",
            controller.name()
        );
    }

    // The robot's stages (delay lines, quantisation, difference velocity, low-pass, torque
    // limits, pushes and random torques) allocate nothing per tick either.
    let text = "[[disturbance.push]]\ntime_s = 0.05\nduration_s = 0.01\ntorque_nm = [1.0, 0.0]\n\
                [disturbance]\nrandom_torque_nm = 0.2\n";
    let mut table = ankle_mppi::plant::profile::PlantTable::new(text.parse().unwrap()).unwrap();
    table
        .set("profile", toml::Value::String("hardware".into()))
        .unwrap();
    table
        .set("sensor.noise_rad", toml::Value::Float(1e-4))
        .unwrap();
    let mut robot =
        ankle_mppi::plant::robot::Robot::new(table.spec().clone(), 1, 0.001, [45.0, 45.0]).unwrap();
    robot.reset();
    let before = allocations();
    let mut sink = Vector2::zeros();
    for k in 0..500 {
        let m = robot.sense(at(Vector2::new(0.001 * k as f64, 0.0)));
        sink += robot.actuate(m.psi * 100.0, m.psi_dot) + robot.disturbance(k);
    }
    assert!(sink.iter().all(|v| v.is_finite()));
    assert_eq!(allocations() - before, 0, "the robot's stages allocated");

    // The linear MPC: its own data are updated in place and its round-trip predictor keeps a
    // fixed ring, but Clarabel's solve allocates once per call (measured: 1.0 per tick; it is
    // its timers' map of sub-timers, cleared and refilled every solve, in
    // clarabel::timers); the bound makes a change that adds more show. The ideal plant's
    // settings, and the hardware's round trip (2 ticks, a 300 Hz lag) with the soft limits
    // active: the states beyond the upper limits make the slacks positive, and outside the
    // workspace the tick goes limp.
    for (delay_ticks, bandwidth_hz) in [(0usize, 0.0), (2, 300.0)] {
        let spec = ankle_mppi::control::registry::ControllerSpec::default_of("mpc")
            .with_setting("delay_ticks", &toml::Value::Integer(delay_ticks as i64))
            .unwrap()
            .with_setting("bandwidth_hz", &toml::Value::Float(bandwidth_hz))
            .unwrap();
        let ctx = ankle_mppi::control::kind::BuildContext {
            mapping: mapping.clone(),
            seed: 1,
            enforce_deadline: false,
        };
        let mut mpc = spec.build(&ctx).unwrap();
        mpc.reset(&at(Vector2::zeros()));
        // The first tick builds the solver (its matrices, the factorisation's structure).
        let _ = mpc.tick(&at(Vector2::zeros()), &reference, Some(&limits));
        let before = allocations();
        let mut faults = 0;
        for k in 0..60 {
            let m = at(states[k % states.len()]);
            let (command, status) = mpc.tick(&m, &reference, Some(&limits));
            assert!(command.torque.iter().all(|t| t.is_finite()));
            faults += usize::from(status.fault.is_some());
        }
        let during = allocations() - before;
        let solves = 60 - faults;
        println!(
            "mpc (D {delay_ticks}, {bandwidth_hz} Hz): {during} allocations in 60 ticks, {solves} \
             of them solves"
        );
        assert!(
            during <= solves,
            "{during} allocations in {solves} MPC solves"
        );
        assert_eq!(faults, 15, "{faults} faults");
    }

    // The counter does see this thread's allocations.
    let before = allocations();
    let v = std::hint::black_box(vec![1u8; 16]);
    assert!(allocations() > before);
    drop(v);
}
