//! `ankle-mppi identify` (src/study/identify/): the identified actuator-loop model against what
//! the plant really has. The identification reads nothing but the robot's readings; these
//! tests may read the truth (MuJoCo's applied torques, the exact kinematics) to check it.

use std::path::{Path, PathBuf};
use std::sync::OnceLock;

use ankle_mppi::mapping::Mapping;
use ankle_mppi::mapping::exact::ExactMapping;
use ankle_mppi::plant::Plant;
use ankle_mppi::plant::kinematics::AnkleGeometry;
use ankle_mppi::plant::profile::PlantTable;
use ankle_mppi::plant::spec::PlantSpec;
use ankle_mppi::sim::scenario::Scenario;
use ankle_mppi::study::identify::drive::Bench;
use ankle_mppi::study::identify::{self, Identification, Plan, output};
use nalgebra::Vector2;

fn nominal() -> Plant {
    Plant::load(Path::new(env!("CARGO_MANIFEST_DIR")).join(ankle_mppi::plant::DEFAULT_MODEL))
        .expect("the bundled model loads")
}

fn spec(text: &str) -> PlantSpec {
    PlantTable::new(text.parse().unwrap())
        .unwrap()
        .spec()
        .clone()
}

/// The hardware robot without its friction and play: the same masses, geometry and stages.
const FRICTIONLESS_HARDWARE: &str = "profile = 'hardware'\n[mechanism]\nmotor_friction_nm = 0.0\n\
joint_friction_nm = 0.0\nbacklash_rad = 0.0\n";

/// The hardware profile's identification, shared by the tests that read it.
fn hardware() -> &'static Identification {
    static ID: OnceLock<Identification> = OnceLock::new();
    ID.get_or_init(|| identified("hardware", 1))
}

fn identified(profile: &str, seed: u64) -> Identification {
    let mut plant = nominal();
    let table = PlantTable::profile(profile).unwrap();
    identify::identify(&mut plant, table.spec(), seed, &Plan::quick(), profile).unwrap()
}

/// The true effective inertia at each motor: equal and opposite torque steps on one motor
/// from rest (the other free), the velocity difference after `n` ticks against the impulse
/// difference MuJoCo applied (gravity and the load cancel in the difference).
fn true_inertia(plant: &mut Plant) -> [f64; 2] {
    let n = 10;
    [0, 1].map(|i| {
        let mut run = |tau: f64| {
            plant.reset();
            let mut impulse = 0.0;
            let mut u = Vector2::zeros();
            u[i] = tau;
            for _ in 0..n {
                plant.set_torque(u);
                plant.step_fresh().unwrap();
                impulse += plant.actuator_force()[i] * plant.timestep();
            }
            (impulse, plant.measure().psi_dot[i])
        };
        let (a, va) = run(2.0);
        let (b, vb) = run(-2.0);
        (a - b) / (va - vb)
    })
}

/// The command that holds the reported pose near `target` at rest on the frictionless robot
/// (a PD, then the mean over the last 200 ms): (mean reading, mean command). `plant` is the
/// loaded model; the bench builds the spec's variant of it.
fn holding(plant: &mut Plant, spec: &PlantSpec, target: [f64; 2]) -> ([f64; 2], [f64; 2]) {
    let mut bench = Bench::new(plant, spec, 1).unwrap();
    let ticks = 800;
    let rec = bench
        .run("hold", ticks, &mut |k, m| {
            let w = (k as f64 / 300.0).min(1.0);
            [0, 1].map(|i| 300.0 * (w * target[i] - m.psi[i]) - 6.0 * m.psi_dot[i])
        })
        .unwrap();
    let mean = |f: &dyn Fn(usize) -> f64| (ticks - 200..ticks).map(f).sum::<f64>() / 200.0;
    (
        [0, 1].map(|i| mean(&|k| rec.psi[k][i])),
        [0, 1].map(|i| mean(&|k| rec.command[k][i])),
    )
}

#[test]
fn the_hardware_profile_gives_back_its_own_numbers() {
    let id = hardware();
    let m = &id.model;
    eprintln!("hardware: {m:?}\n{:?}", id.fit);
    assert_eq!(
        m.delay_ticks, 2,
        "1 tick of reading age + 1 tick of bus delay"
    );
    let f = m.bandwidth_hz.expect("a torque lag");
    assert!(
        (f / 300.0 - 1.0).abs() < 0.25,
        "bandwidth {f} Hz, the profile's 300 Hz"
    );

    let mut truth_plant = nominal().variant(&spec(FRICTIONLESS_HARDWARE)).unwrap();
    let inertia = true_inertia(&mut truth_plant);
    for (i, (&fitted, &truth)) in m.inertia_kgm2.0.iter().zip(&inertia).enumerate() {
        assert!(
            (fitted / truth - 1.0).abs() < 0.10,
            "motor {i}: I {fitted} vs {truth} true"
        );
    }

    // Coulomb: the motor's 0.5 N m plus the ankle joints' 0.05 N m seen through J = dq/dpsi
    // (between none and all of it, depending on the motion).
    let plant = nominal();
    let exact = ExactMapping::new(AnkleGeometry::from_model(plant.model()).unwrap());
    let (_, j) = exact
        .joint_and_jacobian(plant.start_motor_angles())
        .unwrap();
    for i in 0..2 {
        let share = 0.05 * (j[(0, i)].abs() + j[(1, i)].abs());
        let truth = 0.5 + 0.5 * share;
        let fc = m.coulomb_nm.0[i];
        eprintln!(
            "motor {i}: I {} true {}, Fc {fc} true {truth}",
            m.inertia_kgm2.0[i], inertia[i]
        );
        assert!(
            (fc / truth - 1.0).abs() < 0.30,
            "motor {i}: Fc {fc} vs {truth}"
        );
    }

    // The load at test poses off the grid against the holding torque measured there.
    let frictionless = spec(FRICTIONLESS_HARDWARE);
    let mut loaded = nominal();
    for target in [[0.05, -0.05], [-0.07, 0.03], [0.08, 0.08], [-0.04, -0.09]] {
        let (psi, command) = holding(&mut loaded, &frictionless, target);
        let load = m.load(psi);
        eprintln!("at {psi:?}: holds with {command:?}, load {load:?}");
        for i in 0..2 {
            assert!(
                (command[i] + load[i]).abs() < 0.05,
                "at {psi:?} motor {i}: holds with {} N m, the model's load {}",
                command[i],
                load[i]
            );
        }
    }
}

/// What the ideal plant's dead time is in [`ActuatorModel::step`]'s convention: its reading
/// is a tick old, its command acts on the step it is sent in, and the model's step (with or
/// without a lag) applies a command from the step after the one that takes it.
const IDEAL_DELAY: i64 = 0;

#[test]
fn the_ideal_plant_has_its_reading_tick_and_no_friction_and_reruns_bit_for_bit() {
    let a = identified("ideal", 7);
    eprintln!("ideal: {:?}\n{:?}", a.model, a.fit);
    assert_eq!(a.model.delay_ticks, IDEAL_DELAY);
    let inertia = true_inertia(&mut nominal());
    for (i, (&fitted, &truth)) in a.model.inertia_kgm2.0.iter().zip(&inertia).enumerate() {
        eprintln!("ideal motor {i}: I {fitted} true {truth}");
        assert!(
            (fitted / truth - 1.0).abs() < 0.10,
            "motor {i}: I {fitted} vs {truth}"
        );
    }
    assert!(
        a.model.coulomb_nm.0.iter().all(|&c| c < 0.05),
        "{:?}",
        a.model.coulomb_nm
    );
    let b = identified("ideal", 7);
    let dirs = [tempfile::tempdir().unwrap(), tempfile::tempdir().unwrap()];
    let files: Vec<Vec<PathBuf>> = [&a, &b]
        .iter()
        .zip(&dirs)
        .map(|(id, d)| output::write(d.path(), id).unwrap())
        .collect();
    assert_eq!(files[0].len(), 3);
    for (x, y) in files[0].iter().zip(&files[1]) {
        let (x, y) = (std::fs::read(x).unwrap(), std::fs::read(y).unwrap());
        assert!(!x.is_empty());
        assert!(x == y, "the same seed writes the same bytes");
    }
}

fn scenario(controller: &str) -> String {
    format!(
        "name = \"identified\"\nduration_s = 0.1\nseed = 3\nmapping = \"exact\"\n\
         [reference]\nkind = \"step\"\nstart = [0.0, 0.0]\ntarget = [0.1, 0.1]\ntime_s = 0.05\n\
         [[controller]]\nkind = \"mppi\"\n{controller}"
    )
}

#[test]
fn a_model_file_is_the_same_as_its_numbers_written_by_hand() {
    let id = hardware();
    let model = &id.model;
    let dir = tempfile::tempdir().unwrap();
    let path = output::write(dir.path(), id).unwrap().remove(0);
    assert!(path.ends_with(output::MODEL_FILE));
    let p = |v: [f64; 2]| format!("[{:?}, {:?}]", v[0], v[1]);
    let mut by_hand = format!(
        "[controller.model]\ninertia_kgm2 = {}\ncoulomb_nm = {}\nviscous_nms = {}\nload_nm = {}\n\
         load_slope_left = {}\nload_slope_right = {}\ndelay_ticks = {}\ntorque_limit_nm = {}\n",
        p(model.inertia_kgm2.0),
        p(model.coulomb_nm.0),
        p(model.viscous_nms.0),
        p(model.load_nm.0),
        p(model.load_slope_left.0),
        p(model.load_slope_right.0),
        model.delay_ticks,
        p(model.torque_limit_nm.0),
    );
    if let Some(f) = model.bandwidth_hz {
        by_hand.push_str(&format!("bandwidth_hz = {f:?}\n"));
    }
    let from_file = format!("model_file = {:?}\n", path.to_str().unwrap());
    let (a, _) = Scenario::parse(&scenario(&from_file), Path::new("file.toml")).unwrap();
    let (b, _) = Scenario::parse(&scenario(&by_hand), Path::new("hand.toml")).unwrap();
    assert!(
        a.controllers[0] == b.controllers[0],
        "{:?}\n{:?}",
        a.controllers[0].config.to_table(),
        b.controllers[0].config.to_table()
    );
    let (c, _) = Scenario::parse(&scenario(""), Path::new("default.toml")).unwrap();
    assert!(
        a.controllers[0] != c.controllers[0],
        "the file's model is not the default"
    );
}
