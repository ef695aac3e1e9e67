//! The fast plant (`arm = "chain"`) held against the reference (`arm = "multibody"`).
//!
//! Open loop, the two plants are driven by one command sequence (the reference's own closed
//! loop) and must read and deflect alike: the plant-level comparison, free of the closed
//! loop's sensitivity. Closed loop, `scorbot_sim::equivalence` runs each scenario on both and
//! holds the figures to the bands issue #14 names.

use std::path::Path;

use nalgebra::Vector3;
use scorbot_sim::controller::{CartesianCommand, HardwareInterface};
use scorbot_sim::equivalence::{self, SENSOR_COUNT_N};
use scorbot_sim::runner::GroundTruth;
use scorbot_sim::scenario::Scenario;
use scorbot_sim::world::{ArmPlant, World};

fn scenario(name: &str) -> Scenario {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join(format!("scenarios/{name}.toml"));
    Scenario::load(&path).unwrap()
}

fn world(scenario: &Scenario, arm: ArmPlant) -> World {
    World::new(
        scenario.world_config_on(arm),
        &scenario.workpiece,
        scenario.tool_start_t(),
    )
    .unwrap()
}

/// What one period of an open-loop replay leaves behind.
struct Period {
    /// The controlled force as the sensor reads it, N.
    reading_n: f64,
    /// The true contact force's magnitude, N.
    true_force_n: f64,
    /// The servos' tool-centre tracking error, m.
    servo_error_t: Vector3<f64>,
}

fn replay(scenario: &Scenario, arm: ArmPlant, commands: &[CartesianCommand]) -> Vec<Period> {
    let mut world = world(scenario, arm);
    commands
        .iter()
        .map(|command| {
            world.write(command).unwrap();
            let measurement = world.read().unwrap();
            Period {
                reading_n: measurement.force_t().xy().norm(),
                true_force_n: world.true_contact_force_t().xy().norm(),
                servo_error_t: world.servo_tracking_error_t(),
            }
        })
        .collect()
}

/// The reference's closed loop for `periods` periods, as the commands it sent.
fn reference_commands(scenario: &Scenario, periods: usize) -> Vec<CartesianCommand> {
    let mut world = world(scenario, ArmPlant::Multibody);
    let mut controller = scenario.controller.clone();
    (0..periods)
        .map(|_| {
            let measurement = world.read().unwrap();
            let command = controller.update(&measurement).command;
            world.write(&command).unwrap();
            command
        })
        .collect()
}

/// Periods of the open-loop comparison: the approach, the first contact and 5 s of tracking,
/// all on a straight wall on fig07 and fig08 (fig08 reaches corner A at about 6.5 s). In a
/// sharp corner open loop turns chaotic: a micrometre decides how the load shares between
/// the two walls the probe touches, and nothing corrects it (fig08's true forces drift 17 mN
/// apart by 10 s).
const STRAIGHT_WALL_PERIODS: usize = 600;

/// The same commands give the same sensor counts on ≥ 99 % of the periods and never more than one count apart; the
/// true force stays within a tenth of a count, and the servos' tracking error within 0.1 µm
/// RMS of each other's (it is several µm under the contact load, so the arm's load path is
/// compared too). The residual is rapier's f32 arithmetic: a position ulp at the arm's reach
/// (6e-8 m) is 0.3 mN on the 5 kN/m flexure.
#[test]
fn the_same_commands_read_and_deflect_alike_on_both_plants() {
    for name in ["fig07_fuzzy_vs_constant", "fig08_path"] {
        let scenario = scenario(name);
        let commands = reference_commands(&scenario, STRAIGHT_WALL_PERIODS);
        let reference = replay(&scenario, ArmPlant::Multibody, &commands);
        let candidate = replay(&scenario, ArmPlant::Chain, &commands);
        let pairs = || reference.iter().zip(&candidate);
        let same = pairs()
            .filter(|(r, c)| (r.reading_n - c.reading_n).abs() < 1e-6)
            .count();
        assert!(
            same as f64 >= 0.99 * commands.len() as f64,
            "{name}: equal counts on {same} of {} periods",
            commands.len()
        );
        let worst_reading = pairs()
            .map(|(r, c)| (r.reading_n - c.reading_n).abs())
            .fold(0.0, f64::max);
        assert!(
            worst_reading <= SENSOR_COUNT_N * 1.001,
            "{name}: readings {worst_reading} N apart"
        );
        for (k, (r, c)) in pairs().enumerate() {
            if (r.true_force_n - c.true_force_n).abs() > 0.005 {
                eprintln!(
                    "{name} {k}: true {} {} read {} {}",
                    r.true_force_n, c.true_force_n, r.reading_n, c.reading_n
                );
            }
        }
        let worst_true = pairs()
            .map(|(r, c)| (r.true_force_n - c.true_force_n).abs())
            .fold(0.0, f64::max);
        assert!(
            worst_true <= 0.1 * SENSOR_COUNT_N,
            "{name}: true forces {worst_true} N apart"
        );
        let servo_rms = (pairs()
            .map(|(r, c)| (r.servo_error_t - c.servo_error_t).norm_squared())
            .sum::<f64>()
            / commands.len() as f64)
            .sqrt();
        let loaded = reference
            .iter()
            .map(|r| r.servo_error_t.norm())
            .fold(0.0, f64::max);
        assert!(
            loaded > 1e-6,
            "{name}: the servos must be loaded: {loaded} m"
        );
        assert!(
            servo_rms <= 1e-7,
            "{name}: servo errors {servo_rms} m RMS apart"
        );
    }
}

/// Runs the closed-loop comparison of scenario `name` and asserts every band of it.
fn assert_equivalent(name: &str) {
    let comparison = equivalence::compare(&scenario(name)).unwrap();
    assert!(
        comparison.failures().is_empty(),
        "{}",
        comparison.table_row()
    );
}

/// Closed loop on fig08, the paper's own run: every band of the comparison holds.
#[test]
fn fig08_is_equivalent_on_both_plants() {
    assert_equivalent("fig08_path");
}

/// Closed loop on fig07, the straight wall: every band holds, the mean force RMS error over
/// eight seeds included. (It stood 8 % apart until the controller took a reading at the set
/// point's count for no error: the sign of a 10⁻¹⁶ residue had been choosing its steps.)
#[test]
fn fig07_is_equivalent_on_both_plants() {
    assert_equivalent("fig07_fuzzy_vs_constant");
}
