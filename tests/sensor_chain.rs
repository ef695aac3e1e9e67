//! The sensor's signal chain against analytic loads: each stage does what its parameter says.

use nalgebra::Vector3;
use scorbot_sim::controller::Wrench;
use scorbot_sim::sensor::{SensorConfig, WrenchSensor};

const DT: f64 = 0.001;
const KGF: f64 = 9.80665;

fn push(force: [f64; 3]) -> Wrench {
    Wrench {
        force: Vector3::from(force),
        torque: Vector3::zeros(),
    }
}

/// A sensor driven at a fixed physics step, keeping its own clock.
struct Bench {
    sensor: WrenchSensor,
    steps: usize,
}

impl Bench {
    fn new(config: SensorConfig, seed: u64) -> Self {
        Self {
            sensor: WrenchSensor::new(config, seed).unwrap(),
            steps: 0,
        }
    }

    /// Runs `steps` more physics steps of `DT` with the load `load(t)`, returning every
    /// reading.
    fn run(&mut self, steps: usize, load: impl Fn(f64) -> Wrench) -> Vec<Wrench> {
        (0..steps)
            .map(|_| {
                self.steps += 1;
                let t = self.steps as f64 * DT;
                self.sensor.step(t, DT, &load(t))
            })
            .collect()
    }
}

#[test]
fn an_ideal_sensor_reads_the_physical_wrench_exactly() {
    let mut bench = Bench::new(SensorConfig::ideal(1000.0), 1);
    let load = Wrench {
        force: Vector3::new(1.5, -5.3937, 0.25),
        torque: Vector3::new(0.01, 0.02, -0.03),
    };
    let readings = bench.run(10, |_| load);
    assert!(readings.iter().all(|r| *r == load));
}

#[test]
fn quantisation_steps_are_exactly_one_hundredth_of_a_kgf() {
    let config = SensorConfig {
        force: scorbot_sim::sensor::ChannelConfig {
            noise_std: 0.0,
            ..SensorConfig::default().force
        },
        ..SensorConfig::default()
    };
    let mut bench = Bench::new(config, 2);
    // A slow ramp from 0 to 2 N sweeps through ~20 counts.
    let readings = bench.run(4000, |t| push([t * 0.5, 0.0, 0.0]));
    let mut counts: Vec<i64> = Vec::new();
    for r in &readings {
        let count = r.force.x / (0.01 * KGF);
        assert!(
            (count - count.round()).abs() < 1e-9,
            "{} N is not on the grid",
            r.force.x
        );
        counts.push(count.round() as i64);
    }
    counts.dedup();
    assert!(
        counts.windows(2).all(|w| w[1] - w[0] == 1),
        "steps of one count: {counts:?}"
    );
    assert!(counts.len() > 15);
}

#[test]
fn noise_has_the_configured_standard_deviation() {
    let mut config = SensorConfig::ideal(1000.0);
    config.force.noise_std = 0.05;
    let mut bench = Bench::new(config, 3);
    let n = 40_000;
    let xs: Vec<f64> = bench
        .run(n, |_| push([5.0, 0.0, 0.0]))
        .iter()
        .map(|r| r.force.x)
        .collect();
    let mean = xs.iter().sum::<f64>() / n as f64;
    let std = (xs.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (n - 1) as f64).sqrt();
    // The sample standard deviation of n normal draws has a relative spread of 1/sqrt(2n)
    // = 0.35 %; 2 % is more than five of those.
    assert!((std - 0.05).abs() < 0.02 * 0.05, "std {std}");
    assert!(
        (mean - 5.0).abs() < 4.0 * 0.05 / (n as f64).sqrt(),
        "mean {mean}"
    );
}

#[test]
fn a_force_step_shows_the_configured_low_pass_time_constant() {
    let mut config = SensorConfig::ideal(1000.0);
    config.low_pass_time_constant_s = 0.02;
    let mut bench = Bench::new(config, 4);
    bench.run(5, |_| push([0.0; 3]));
    let readings = bench.run(100, |_| push([0.0, 0.0, 10.0]));
    // Exact discretisation of a first-order lag: after n steps, 10 (1 - exp(-n dt / tau)).
    for (n, r) in readings.iter().enumerate() {
        let expected = 10.0 * (1.0 - (-((n + 1) as f64) * DT / 0.02).exp());
        assert!(
            (r.force.z - expected).abs() < 1e-9,
            "step {n}: {} vs {expected}",
            r.force.z
        );
    }
    // At t = tau the reading has reached 1 - 1/e of the step.
    assert!((readings[19].force.z - 10.0 * (1.0 - (-1.0f64).exp())).abs() < 1e-9);
}

#[test]
fn the_reading_holds_between_samples() {
    let mut bench = Bench::new(SensorConfig::ideal(250.0), 5);
    let readings = bench.run(12, |t| push([t, 0.0, 0.0]));
    let values: Vec<f64> = readings.iter().map(|r| r.force.x).collect();
    // Samples at t = 0, 4, 8, 12 ms; the first step (1 ms) takes the one due at t = 0.
    for (k, value) in values.iter().enumerate() {
        let sampled_at = ((k + 1) / 4 * 4).max(1) as f64 * DT;
        assert!((value - sampled_at).abs() < 1e-12, "{k}: {value}");
    }
}

#[test]
fn saturation_clamps_at_the_range() {
    let mut config = SensorConfig::ideal(1000.0);
    config.force.range = 30.0 * KGF;
    let mut bench = Bench::new(config, 6);
    let readings = bench.run(3, |_| push([-500.0, 100.0, 500.0]));
    assert_eq!(
        readings[2].force,
        Vector3::new(-30.0 * KGF, 100.0, 30.0 * KGF)
    );
}

#[test]
fn bias_and_drift_add_up_and_the_tare_removes_the_static_part() {
    let mut config = SensorConfig::ideal(1000.0);
    config.force.bias = [0.3, -0.2, 0.5];
    config.force.drift_per_s = [0.01, 0.0, -0.02];
    let mut bench = Bench::new(config, 7);
    let readings = bench.run(1000, |_| push([0.0; 3]));
    let last = readings.last().unwrap().force;
    assert!(
        (last - Vector3::new(0.3 + 0.01, -0.2, 0.5 - 0.02)).norm() < 1e-12,
        "{last}"
    );
    // An operator's tare with the tool's weight hanging on the sensor: then a push reads as
    // itself (plus the drift since the tare).
    let weight = push([0.0, 0.0, -2.94]);
    bench.run(10, |_| weight);
    let zero = bench.sensor.raw_reading();
    bench.sensor.tare(&zero);
    let pushed = bench.run(1000, |_| push([5.0, 0.0, -2.94]));
    let f = pushed.last().unwrap().force;
    assert!(
        (f - Vector3::new(5.0 + 0.01, 0.0, -0.02)).norm() < 1e-9,
        "{f}"
    );
}

#[test]
fn the_same_seed_gives_the_same_readings_and_another_seed_others() {
    let load = |t: f64| push([5.0 + t, -1.0, 0.3]);
    let readings = |seed| Bench::new(SensorConfig::default(), seed).run(500, load);
    assert_eq!(readings(11), readings(11));
    assert_ne!(readings(11), readings(12));
}

#[test]
fn bad_parameters_name_themselves() {
    let mut config = SensorConfig::default();
    config.force.noise_std = -1.0;
    let err = WrenchSensor::new(config, 0).unwrap_err();
    assert!(err.to_string().starts_with("force.noise_std:"), "{err}");
    let config = SensorConfig {
        sample_rate_hz: f64::NAN,
        ..SensorConfig::default()
    };
    let err = WrenchSensor::new(config, 0).unwrap_err();
    assert!(err.to_string().starts_with("sample_rate_hz:"), "{err}");
}
