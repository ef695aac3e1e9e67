//! The ideal plant: a kinematic tool pressed against an exact wall through a linear spring,
//! F = k·X — the paper's own contact model (Eq. 7), with a perfect servo and a perfect
//! sensor.
//!
//! It implements the controller's [`HardwareInterface`], like ros2_control's mock hardware:
//! the controller can be exercised, tuned and tested on it with no physics engine at all, and
//! its results are the reference the rapier world must approach.

use std::convert::Infallible;

use nalgebra::{Isometry3, Point2, Point3, Vector2, Vector3};

use crate::clock::SimClock;
use crate::controller::{CartesianCommand, HardwareInterface, Measurement, Wrench};
use crate::workpiece::{Contour, Workpiece};
use crate::world::{CommandDelay, DriveConfig, SensorDelay, ToolPosition};

/// An exact wall in the task plane, as seen by a spherical tool.
pub trait Wall {
    /// The summed penetration of a ball (centre, radius, task plane, m) into the wall:
    /// Σ depth·n̂ over the ball's contacts, with n̂ the unit normal from the wall into the
    /// pocket and depth = radius − distance. Zero when the ball is clear of the wall.
    fn penetration(&self, centre: Point2<f64>, radius: f64) -> Vector2<f64>;
}

/// A kinematic tool mount that moves exactly as commanded, its probe pressed against the
/// wall through a spring, sensing F = k · penetration, and with Coulomb friction μ the friction of the sliding probe:
/// F = F_n (n̂ − μ ŝ), F_n = k·|penetration|, ŝ the direction the last command slid the
/// probe along the wall. A command with no motion along the wall gives no friction (the
/// model is quasi-static: it keeps no stuck shear).
///
/// Time advances by each command's duration; the tool runs in the task plane z = 0, and the
/// sensor frame is aligned with the task frame, so the reported wrench is already in T.
///
/// With latency ([`Self::with_latency`]) a command's ramp acts from its delay after the
/// write on (the mount moves by the part of the ramps that acts within each period), and a
/// read hands over the force of its sensor delay before (as of the end of a period).
#[derive(Debug, Clone)]
pub struct SpringWallPlant<W> {
    wall: W,
    stiffness_n_per_m: f64,
    tool_radius_m: f64,
    friction: f64,
    clock: SimClock,
    tool_centre_t: Point2<f64>,
    /// The last period's displacement, m.
    last_displacement_t: Vector2<f64>,
    /// The commands on their way, when they are delayed.
    command_delay: Option<CommandDelay>,
    /// The forces kept for a delayed read.
    sensor_delay: Option<SensorDelay>,
    /// What a read reports as the tool centre: the commanded mount, or the probe.
    tool_position: ToolPosition,
}

impl<W: Wall> SpringWallPlant<W> {
    /// A tool of `tool_radius_m` starting at `start_t` (task plane, m), against `wall`
    /// through a contact of stiffness `stiffness_n_per_m`.
    pub fn new(wall: W, stiffness_n_per_m: f64, tool_radius_m: f64, start_t: Point2<f64>) -> Self {
        Self {
            wall,
            stiffness_n_per_m,
            tool_radius_m,
            friction: 0.0,
            clock: SimClock::new(),
            tool_centre_t: start_t,
            last_displacement_t: Vector2::zeros(),
            command_delay: None,
            sensor_delay: None,
            tool_position: ToolPosition::Encoders,
        }
    }

    /// The same plant reporting `tool_position` as its reads' tool centre: the commanded
    /// mount (its encoders, the default) or the probe's own centre.
    pub fn with_tool_position(self, tool_position: ToolPosition) -> Self {
        Self {
            tool_position,
            ..self
        }
    }

    /// The same plant with the interface latency of `drive` (its joint drives do not apply:
    /// the plant has no joints), the jitter seeded by `seed`.
    pub fn with_latency(self, drive: &DriveConfig, seed: u64) -> Self {
        let mut sensor_delay = drive
            .delays_sensor()
            .then(|| SensorDelay::new(drive.sensor_delay_s, drive.sensor_jitter_s, seed));
        let mut plant = Self {
            command_delay: drive
                .delays_commands()
                .then(|| CommandDelay::new(drive.command_delay_s, drive.command_jitter_s, seed)),
            ..self
        };
        if let Some(delay) = &mut sensor_delay {
            delay.record(plant.clock.now_s(), plant.force_reading());
        }
        plant.sensor_delay = sensor_delay;
        plant
    }

    /// The same plant with Coulomb friction `friction` (μ ≥ 0) between probe and wall.
    pub fn with_friction(self, friction: f64) -> Self {
        Self { friction, ..self }
    }

    /// The wall.
    pub fn wall(&self) -> &W {
        &self.wall
    }

    /// The commanded tool-centre position (what the encoders read), m; the probe itself sits
    /// at [`Self::probe_centre_t`].
    pub fn tool_centre_t(&self) -> Point2<f64> {
        self.tool_centre_t
    }

    /// The true contact force on the tool, from the wall into the pocket, N: the normal
    /// push k·penetration and the friction against the probe's sliding.
    pub fn contact_force_t(&self) -> Vector2<f64> {
        let normal = self.normal_force_t();
        normal - self.sliding_direction(normal) * (self.friction * normal.norm())
    }

    /// Where the probe's centre really is: out of the wall by the penetration, and behind
    /// the commanded centre along the wall by the shear μ·F_n/k its mount carries.
    pub fn probe_centre_t(&self) -> Point2<f64> {
        // The mount's spring carries the whole contact force: F/k apart.
        self.tool_centre_t + self.contact_force_t() / self.stiffness_n_per_m
    }

    /// What the perfect sensor reads now: the contact force, task frame.
    fn force_reading(&self) -> Wrench {
        let force = self.contact_force_t();
        Wrench {
            force: Vector3::new(force.x, force.y, 0.0),
            torque: Vector3::zeros(),
        }
    }

    fn normal_force_t(&self) -> Vector2<f64> {
        self.wall
            .penetration(self.tool_centre_t, self.tool_radius_m)
            * self.stiffness_n_per_m
    }

    /// The unit direction the last command slid the probe along the wall whose push is
    /// `normal_force_t`, or zero (no contact, no friction, or no motion along the wall).
    fn sliding_direction(&self, normal_force_t: Vector2<f64>) -> Vector2<f64> {
        let push = normal_force_t.norm();
        if self.friction == 0.0 || push == 0.0 {
            return Vector2::zeros();
        }
        let n = normal_force_t / push;
        let along = self.last_displacement_t - n * self.last_displacement_t.dot(&n);
        let length = along.norm();
        if length > 1e-12 {
            along / length
        } else {
            Vector2::zeros()
        }
    }
}

impl<W: Wall> crate::runner::GroundTruth for SpringWallPlant<W> {
    fn true_contact_force_t(&self) -> Vector3<f64> {
        let force = self.contact_force_t();
        Vector3::new(force.x, force.y, 0.0)
    }

    fn true_probe_centre_t(&self) -> Point3<f64> {
        let centre = self.probe_centre_t();
        Point3::new(centre.x, centre.y, 0.0)
    }
}

impl<W: Wall> HardwareInterface for SpringWallPlant<W> {
    type Error = Infallible;

    fn read(&mut self) -> Result<Measurement, Infallible> {
        let now_s = self.clock.now_s();
        let wrench_s = match self.sensor_delay.as_mut() {
            Some(delay) => delay.reading_at(now_s),
            None => self.force_reading(),
        };
        let tool_centre_t = match self.tool_position {
            ToolPosition::Encoders => self.tool_centre_t,
            ToolPosition::Probe => self.probe_centre_t(),
        };
        Ok(Measurement {
            time_s: now_s,
            tool_centre_t: Point3::new(tool_centre_t.x, tool_centre_t.y, 0.0),
            pose_t_s: Isometry3::identity(),
            wrench_s,
        })
    }

    fn write(&mut self, command: &CartesianCommand) -> Result<(), Infallible> {
        let displacement_t = command.displacement_t.xy();
        self.last_displacement_t = match &mut self.command_delay {
            None => displacement_t,
            Some(delay) => {
                let start_s = self.clock.now_s();
                let end_s = start_s + command.duration_s;
                delay.push(start_s, command.duration_s, command.displacement_t);
                let before = delay.acting_at(start_s);
                (delay.acting_at(end_s) - before).xy()
            }
        };
        self.tool_centre_t += self.last_displacement_t;
        self.clock.advance(1, command.duration_s);
        let (now_s, reading) = (self.clock.now_s(), self.force_reading());
        if let Some(delay) = &mut self.sensor_delay {
            delay.record(now_s, reading);
        }
        Ok(())
    }
}

/// A workpiece's wall as a rigid probe on a compliant mount meets it: the probe cannot enter
/// the material, so it stops on the ideal tool path (the contour offset inward by the probe
/// radius), and the mount deflects by however far beyond it the commanded centre lies. The
/// penetration is the vector from the commanded centre back to its nearest tool-path point:
/// in a sharp concave corner that is the corner of the tool path, where both walls hold the
/// probe. It holds at any depth, also where F/k exceeds the probe radius (a high set point on
/// a soft contact), where a ball sunk into the wall would have its centre in the material.
#[derive(Debug, Clone)]
pub struct ToolPathWall {
    tool_path: Contour,
}

impl ToolPathWall {
    /// The wall of `workpiece` for the tool it was built for.
    pub fn new(workpiece: &Workpiece) -> Self {
        Self {
            tool_path: workpiece.tool_path().clone(),
        }
    }
}

impl Wall for ToolPathWall {
    /// `radius` is the workpiece's tool radius, already in the tool path.
    fn penetration(&self, centre: Point2<f64>, _radius: f64) -> Vector2<f64> {
        let closest = self.tool_path.closest_point(centre);
        if closest.signed_distance > 0.0 {
            closest.point - centre
        } else {
            Vector2::zeros()
        }
    }
}
