//! The `[drive]` table: what a real arm puts between the controller and its links, in the
//! units of a drive's datasheet (ms, Hz, degrees, counts), and the preset of the paper's arm.
//! Every key is optional and every effect off until it is given (or a preset gives it), so a
//! scenario without the table runs on the ideal arm, bit for bit as before the table was.

use serde::{Deserialize, Serialize};

use crate::robot::JOINT_COUNT;
use crate::world::{DriveConfig, JointDrives, ServoTuning};

/// A set of `[drive]` values for a known arm, each key of it overridden by the same key
/// given beside it.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum DrivePreset {
    /// The paper's SCORBOT-ER VII, its servos driven from a PC through D/A boards:
    /// [`DrivePreset::spec`] gives each value and its source (docs/world.md).
    ScorbotEr7Pc,
}

impl DrivePreset {
    /// The value of `drive.preset` that selects it.
    pub fn key(self) -> &'static str {
        match self {
            Self::ScorbotEr7Pc => "scorbot_er7_pc",
        }
    }

    /// The preset's values. Sources: the ER VII's joint encoders (46 080 counts a joint
    /// revolution on J1–J3, 19 200 on J4, 9 600 on J5, counted by an ER VII controller in the
    /// field), the ER IX manual's overall gear ratios (214, 244, 213, 180, 100:1, taken as
    /// the ER VII's), the paper rig's 12-bit PCL-726 D/A board. Assumed, since no public
    /// source gives them: one control period (10 ms) from a command to its D/A output plus up
    /// to 1 ms of a PC timer's jitter, a 2 ms old sensor reading (the A/D board's sampling
    /// and the amplifier), position loops of 10 Hz (J1–J3) and 15 Hz (J4, J5) at ζ = 0.7, a
    /// Pittman 9000-series rotor of 5·10⁻⁶ kg·m² through those ratios, 90°/s (J1–J3) and
    /// 120°/s (J4, J5) top joint speeds, a 1° following-error trip, a harmonic drive's
    /// lost motion of 1 arcmin (J1–J3) and 2 arcmin (J4, J5) and its catalogue stiffness for
    /// sizes 25, 25, 20, 17 and 14, with 10 % of critical damping.
    pub fn spec(self) -> DriveSpec {
        match self {
            Self::ScorbotEr7Pc => {
                let rotor_kg_m2 = 5.0e-6;
                let ratios = [214.0, 244.0, 213.0, 180.0, 100.0];
                DriveSpec {
                    preset: None,
                    command_delay_ms: Some(10.0),
                    command_jitter_ms: Some(1.0),
                    sensor_delay_ms: Some(2.0),
                    sensor_jitter_ms: Some(0.0),
                    servo_bandwidth_hz: Some([10.0, 10.0, 10.0, 15.0, 15.0]),
                    servo_damping_ratio: Some([0.7; JOINT_COUNT]),
                    motor_inertia_kg_m2: Some(ratios.map(|r: f64| rotor_kg_m2 * r * r)),
                    max_torque_n_m: None,
                    max_rate_deg_s: Some([90.0, 90.0, 90.0, 120.0, 120.0]),
                    following_error_trip_deg: Some([1.0; JOINT_COUNT]),
                    encoder_counts: Some([46080.0, 46080.0, 46080.0, 19200.0, 9600.0]),
                    dac_bits: Some(12),
                    backlash_deg: Some([
                        1.0 / 60.0,
                        1.0 / 60.0,
                        1.0 / 60.0,
                        2.0 / 60.0,
                        2.0 / 60.0,
                    ]),
                    joint_stiffness_n_m_per_rad: Some([2.5e4, 2.5e4, 1.3e4, 4.7e3, 2.9e3]),
                    joint_damping_ratio: Some(0.1),
                }
            }
        }
    }
}

/// `[drive]`: every field is optional.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct DriveSpec {
    /// A known arm's values, under the keys given here.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub preset: Option<DrivePreset>,
    /// From a command's write to its ramp's start on the servos, ms. Default 0.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub command_delay_ms: Option<f64>,
    /// Up to this much more, uniform and seeded, on each command, ms. Default 0.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub command_jitter_ms: Option<f64>,
    /// The age of the sensor reading a read hands over, ms. Default 0.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub sensor_delay_ms: Option<f64>,
    /// Up to this much more, uniform and seeded, on each read, ms. Default 0.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub sensor_jitter_ms: Option<f64>,
    /// Each position loop's −3 dB bandwidth from command to encoder, Hz, base … roll.
    /// Default: the ideal arm's fixed stiff gains (50–200 Hz).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub servo_bandwidth_hz: Option<[f64; JOINT_COUNT]>,
    /// Each position loop's damping ratio (with `servo_bandwidth_hz`). Default 0.7.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub servo_damping_ratio: Option<[f64; JOINT_COUNT]>,
    /// Each motor's inertia reflected to its joint, kg·m². Default 0.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub motor_inertia_kg_m2: Option<[f64; JOINT_COUNT]>,
    /// Each drive's torque limit, N·m. Default: the URDF's effort limits.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub max_torque_n_m: Option<[f64; JOINT_COUNT]>,
    /// Each motor's top speed at its joint, °/s. Default: none.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub max_rate_deg_s: Option<[f64; JOINT_COUNT]>,
    /// The lag of an encoder behind its command that stops the arm, °. Default: none.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub following_error_trip_deg: Option<[f64; JOINT_COUNT]>,
    /// Encoder counts per joint revolution (whole numbers). Default: exact encoders.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub encoder_counts: Option<[f64; JOINT_COUNT]>,
    /// Bits of the D/A converter over each drive's ±torque limit. Default: none.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub dac_bits: Option<u32>,
    /// Each joint's dead band between motor and link (total lost motion), °. Default 0.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub backlash_deg: Option<[f64; JOINT_COUNT]>,
    /// Each joint's torsional stiffness between its motor and its link, N·m/rad. Default:
    /// rigid.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub joint_stiffness_n_m_per_rad: Option<[f64; JOINT_COUNT]>,
    /// The transmissions' damping ratio. Default 0.1.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub joint_damping_ratio: Option<f64>,
}

impl DriveSpec {
    /// Whether nothing is given: the ideal arm.
    pub fn is_ideal(&self) -> bool {
        *self == Self::default()
    }

    /// The values in force: the preset's, each overridden by the key given here.
    pub fn resolved(&self) -> Self {
        let Some(preset) = self.preset else {
            return self.clone();
        };
        let base = preset.spec();
        Self {
            preset: None,
            command_delay_ms: self.command_delay_ms.or(base.command_delay_ms),
            command_jitter_ms: self.command_jitter_ms.or(base.command_jitter_ms),
            sensor_delay_ms: self.sensor_delay_ms.or(base.sensor_delay_ms),
            sensor_jitter_ms: self.sensor_jitter_ms.or(base.sensor_jitter_ms),
            servo_bandwidth_hz: self.servo_bandwidth_hz.or(base.servo_bandwidth_hz),
            servo_damping_ratio: self.servo_damping_ratio.or(base.servo_damping_ratio),
            motor_inertia_kg_m2: self.motor_inertia_kg_m2.or(base.motor_inertia_kg_m2),
            max_torque_n_m: self.max_torque_n_m.or(base.max_torque_n_m),
            max_rate_deg_s: self.max_rate_deg_s.or(base.max_rate_deg_s),
            following_error_trip_deg: self
                .following_error_trip_deg
                .or(base.following_error_trip_deg),
            encoder_counts: self.encoder_counts.or(base.encoder_counts),
            dac_bits: self.dac_bits.or(base.dac_bits),
            backlash_deg: self.backlash_deg.or(base.backlash_deg),
            joint_stiffness_n_m_per_rad: self
                .joint_stiffness_n_m_per_rad
                .or(base.joint_stiffness_n_m_per_rad),
            joint_damping_ratio: self.joint_damping_ratio.or(base.joint_damping_ratio),
        }
    }

    /// The first joint-drive key (all but the latency and the preset) the values set, if
    /// any.
    fn first_joint_key(&self) -> Option<&'static str> {
        [
            ("servo_bandwidth_hz", self.servo_bandwidth_hz.is_some()),
            ("servo_damping_ratio", self.servo_damping_ratio.is_some()),
            ("motor_inertia_kg_m2", self.motor_inertia_kg_m2.is_some()),
            ("max_torque_n_m", self.max_torque_n_m.is_some()),
            ("max_rate_deg_s", self.max_rate_deg_s.is_some()),
            (
                "following_error_trip_deg",
                self.following_error_trip_deg.is_some(),
            ),
            ("encoder_counts", self.encoder_counts.is_some()),
            ("dac_bits", self.dac_bits.is_some()),
            ("backlash_deg", self.backlash_deg.is_some()),
            (
                "joint_stiffness_n_m_per_rad",
                self.joint_stiffness_n_m_per_rad.is_some(),
            ),
            ("joint_damping_ratio", self.joint_damping_ratio.is_some()),
        ]
        .into_iter()
        .find_map(|(key, set)| set.then_some(key))
    }

    /// The drive in SI units, checked (the ranges are checked before): `has_joints` says
    /// whether the plant has joint drives to set (the chain arm) or only the interface's
    /// latency (the ideal plant, the multibody reference, named by `plant`). An error names
    /// the `[drive]` key.
    pub fn to_config(
        &self,
        has_joints: bool,
        plant: &str,
    ) -> Result<DriveConfig, (String, String)> {
        let values = self.resolved();
        let key = |name: &str| format!("drive.{name}");
        let ms = |value: Option<f64>| value.unwrap_or(0.0) * 1e-3;
        let joints = match values.first_joint_key() {
            None => None,
            Some(first) if !has_joints => {
                let named = if self.preset.is_some() && self.first_joint_key().is_none() {
                    "preset".to_owned()
                } else {
                    first.to_owned()
                };
                return Err((
                    key(&named),
                    format!(
                        "{plant} has no joint drives to set; only the latency keys (command_delay_ms, command_jitter_ms, sensor_delay_ms, sensor_jitter_ms) apply to it"
                    ),
                ));
            }
            Some(_) => Some(values.joint_drives()?),
        };
        Ok(DriveConfig {
            command_delay_s: ms(values.command_delay_ms),
            command_jitter_s: ms(values.command_jitter_ms),
            sensor_delay_s: ms(values.sensor_delay_ms),
            sensor_jitter_s: ms(values.sensor_jitter_ms),
            joints,
        })
    }

    /// The joint drives of the resolved values, checked against each other.
    fn joint_drives(&self) -> Result<JointDrives, (String, String)> {
        let none = JointDrives::NONE;
        let indexed = |name: &str, i: usize| format!("drive.{name}[{i}]");
        if self.servo_damping_ratio.is_some() && self.servo_bandwidth_hz.is_none() {
            return Err((
                "drive.servo_damping_ratio".to_owned(),
                "needs drive.servo_bandwidth_hz: the damping ratio tunes a loop of a given bandwidth".to_owned(),
            ));
        }
        let damping = self.servo_damping_ratio.unwrap_or([0.7; JOINT_COUNT]);
        let servo = self.servo_bandwidth_hz.map(|bandwidth| {
            std::array::from_fn(|i| ServoTuning {
                bandwidth_hz: bandwidth[i],
                damping_ratio: damping[i],
            })
        });
        let counts = self.encoder_counts.unwrap_or(none.encoder_counts_per_rev);
        if let Some(i) = counts.iter().position(|c| c.fract() != 0.0) {
            return Err((
                indexed("encoder_counts", i),
                format!("{} must be a whole number of counts", counts[i]),
            ));
        }
        let backlash_rad = self
            .backlash_deg
            .map_or(none.backlash_rad, |b| b.map(f64::to_radians));
        let stiffness = self
            .joint_stiffness_n_m_per_rad
            .unwrap_or(none.joint_stiffness_n_m_per_rad);
        if let Some(i) =
            (0..JOINT_COUNT).find(|&i| backlash_rad[i] > 0.0 && !stiffness[i].is_finite())
        {
            return Err((
                indexed("backlash_deg", i),
                "needs drive.joint_stiffness_n_m_per_rad: the transmission's stiffness where its dead band closes".to_owned(),
            ));
        }
        let motor_inertia = self.motor_inertia_kg_m2.unwrap_or(none.motor_inertia_kg_m2);
        let drives = JointDrives {
            servo,
            motor_inertia_kg_m2: motor_inertia,
            max_torque_n_m: self.max_torque_n_m,
            max_rate_rad_s: self
                .max_rate_deg_s
                .map_or(none.max_rate_rad_s, |r| r.map(f64::to_radians)),
            following_error_trip_rad: self
                .following_error_trip_deg
                .map_or(none.following_error_trip_rad, |t| t.map(f64::to_radians)),
            encoder_counts_per_rev: counts,
            dac_bits: self.dac_bits.unwrap_or(0),
            backlash_rad,
            joint_stiffness_n_m_per_rad: stiffness,
            joint_damping_ratio: self.joint_damping_ratio.unwrap_or(none.joint_damping_ratio),
        };
        if let Some(i) =
            (0..JOINT_COUNT).find(|&i| drives.is_compliant(i) && motor_inertia[i] <= 0.0)
        {
            return Err((
                indexed("motor_inertia_kg_m2", i),
                "must be > 0 where the joint has give or backlash: the motor moves apart from the link".to_owned(),
            ));
        }
        Ok(drives)
    }
}
