//! The rerun sink: a replay recorded for the rerun viewer (rerun 0.36).
//!
//! [`Recorder::new`] opens the stream (an `.rrd` file, a spawned viewer, or a running viewer
//! at a URL), sends the viewer layout and logs everything static; as an [`Observer`] of
//! [`replay`](crate::replay::replay) it logs every control period; [`Recorder::finish`] logs
//! the finished paths and closes the stream. A file is written under a temporary name next to
//! its final path and renamed onto it only when everything succeeded, so a failed run never
//! leaves a half-written recording behind.
//!
//! The world frame is the robot base frame (z up, m); task-frame data (the tool centre, the
//! force, the contour) go through [`Workpiece::base_from_workpiece`](crate::workpiece::Workpiece::base_from_workpiece).
//! Entity paths (the tests and docs/outputs.md rely on them):
//!
//! | entity | what | logged |
//! |---|---|---|
//! | `world/robot/<link>` | Transform3D: the URDF link frame's simulated pose | every period, rapier plant |
//! | `world/robot/<link>/visual_<i>` | the URDF visual's origin and its box, cylinder, sphere or capsule | static, rapier plant |
//! | `world/tool` | the probe sphere at the measured tool centre | every period |
//! | `world/force` | arrow from the tool centre along the measured in-plane force, 10 mm per N | every period |
//! | `world/friction` | arrow from the tool centre along the force's part along the wall (F − (F·n̂)n̂, n̂ the controller's normal): the friction as the controller sees it, 10 mm per N | every period |
//! | `world/normal` | arrow from the tool centre along the controller's wall normal, 20 mm long | every period |
//! | `world/workpiece/wall` | the exact contour at the floor and at the top of the wall, with vertical ribs every 10 mm and at every junction | static |
//! | `world/workpiece/contour` | the exact contour at the tool height | static |
//! | `world/workpiece/features` | each feature's middle at the tool height, labelled with its name | static |
//! | `world/paths/tool_centre` | the measured tool-centre path, whole | at finish |
//! | `world/paths/tool_centre/live/<k>` | piece `k` of the path as it grows: the points of the `k`-th batch of 200 periods, one every 10 periods, from the last point of the piece before (see [`super::growing`]); cleared at finish | a state every 10 periods, sent every 200 |
//! | `world/paths/compensated` | the kept radius-compensated wall points, at the tool height | at finish |
//! | `plots/force/<law>` | contact force \|F\|, N | every period |
//! | `plots/setpoint` | force set point, N | every period |
//! | `plots/error/<law>` | force error e(k) = F_set − F·n̂, N | every period from the settled contact on (the first contact's swing would flatten the plot) |
//! | `plots/friction/<law>` | the controller's friction estimate μ̂ | every period |
//! | `plots/friction/<law>/steering` | the μ that turned the normal: μ̂ once sure, the reading off the first slide's start before | every period |
//! | `plots/stiffness/<law>` | the controller's contact-stiffness estimate k̂, N/mm | every period with an estimate |
//! | `part/…` | the top-down view of the part, workpiece frame, mm (see [`super::part_view`]) | |
//! | `plots/step/<law>` | normal step Δx, mm (positive toward the wall) | every period |
//!
//! Time is the [`TIMELINE`] timeline, a duration in seconds of simulated time. The per-period
//! data are buffered and sent in column chunks of 200 periods, so a live viewer sees the run
//! advance in steps of 2 s of simulated time. With several runs (a law comparison) the 3D
//! scene follows the first run only, the time series of every run overlay on the same plots,
//! and the finished paths of a later run go to `world/paths/<law>/tool_centre` and
//! `world/paths/<law>/compensated`.

use std::collections::HashMap;
use std::path::PathBuf;
use std::time::Duration;

use nalgebra::{Isometry3, Point2, Point3, Translation3, UnitQuaternion, Vector3};
use rerun::blueprint::components::{PanelState, PlayState};
use rerun::blueprint::{
    Blueprint, Horizontal, Spatial2DView, Spatial3DView, TimePanel, TimeSeriesView, Vertical,
};
use rerun::{
    Arrows3D, Boxes3D, Capsules3D, Color, Cylinders3D, Ellipsoids3D, EntityPath, EntityPathPart,
    FillMode, LineStrips3D, Points3D, Quaternion, RecordingStream, RecordingStreamBuilder,
    RecordingStreamResult, Rgba32, Scalars, SerializationResult, SerializedComponentColumn,
    SeriesLines, TimeColumn, Transform3D, ViewCoordinates,
};

use super::growing::GrowingPath;
use super::part_view::{PART_ROOT, PartView};
use crate::controller::{PhaseKind, SETTLED_FRACTION};
use crate::output;
use crate::replay::{LawRun, Observer};
use crate::report::PathSample;
use crate::robot::UrdfError;
use crate::runner::TraceRow;
use crate::scenario::{PlantKind, Scenario};
use crate::workpiece::Contour;

/// The rerun application id of every recording.
pub const APPLICATION_ID: &str = "scorbot-sim";

/// The timeline every temporal entity is logged on: simulated time, a duration in s.
pub const TIMELINE: &str = "sim_time";

/// Length of the `world/force` arrow per newton of measured force, m/N (10 mm per N: the
/// 5.39 N set point draws a 54 mm arrow).
pub const FORCE_ARROW_M_PER_N: f64 = 0.01;

/// Length of the `world/normal` arrow, m.
const NORMAL_ARROW_M: f64 = 0.02;

/// The growing tool-centre path takes one point every this many periods (1 mm apart at
/// 10 mm/s and 100 Hz); the whole path comes at finish.
const PATH_UPDATE_PERIODS: usize = 10;

/// Per-period data are buffered and sent as one column chunk per entity every this many
/// periods (2 s of simulated time at 100 Hz, a fraction of a second of wall time): a log
/// call per entity and period cost about 170 µs a period on the rapier plant, the columns
/// cost about 15 µs.
const CHUNK_PERIODS: usize = 200;

/// Largest chord of the sampled arcs of the drawn contour, m.
const OUTLINE_STEP_M: f64 = 0.5e-3;

/// Spacing of the drawn wall's vertical ribs along the contour, m.
const RIB_SPACING_M: f64 = 0.01;

/// How long `finish` waits for a viewer to take the data.
const VIEWER_FLUSH_TIMEOUT: Duration = Duration::from_secs(10);

/// The entity of the first run's tool-centre path.
const TOOL_CENTRE_PATH: &str = "world/paths/tool_centre";

/// Drawn line radii, m.
const WALL_LINE_M: f32 = 0.3e-3;
const CONTOUR_LINE_M: f32 = 0.25e-3;
const PATH_LINE_M: f32 = 0.25e-3;
const COMPENSATED_POINT_M: f32 = 0.3e-3;
const FEATURE_POINT_M: f32 = 1.5e-3;
const FORCE_ARROW_RADIUS_M: f32 = 0.6e-3;

/// Width of the time-series lines, UI points.
const SERIES_WIDTH: f32 = 1.5;

const WALL_COLOUR: Color = Color(Rgba32::from_rgb(150, 150, 160));
const CONTOUR_COLOUR: Color = Color(Rgba32::from_rgb(40, 40, 40));
/// The contour in the top-down view, on the viewer's dark 2D background.
const PART_CONTOUR_COLOUR: Color = Color(Rgba32::from_rgb(210, 210, 210));
const FEATURE_COLOUR: Color = Color(Rgba32::from_rgb(200, 30, 30));
const TOOL_COLOUR: Color = Color(Rgba32::from_rgb(140, 145, 155));
const FORCE_COLOUR: Color = Color(Rgba32::from_rgb(220, 40, 160));
const FRICTION_COLOUR: Color = Color(Rgba32::from_rgb(230, 140, 20));
const NORMAL_COLOUR: Color = Color(Rgba32::from_rgb(20, 150, 200));
const SETPOINT_COLOUR: Color = Color(Rgba32::from_rgb(120, 120, 120));
/// A link visual without a URDF colour.
const LINK_COLOUR: Color = Color(Rgba32::from_rgb(180, 180, 180));

/// Per run (by index, repeating): the colour of its time series and tool-centre path, and of
/// its compensated points.
const RUN_COLOURS: [(Color, Color); 3] = [
    (
        Color(Rgba32::from_rgb(31, 119, 180)),
        Color(Rgba32::from_rgb(44, 160, 44)),
    ),
    (
        Color(Rgba32::from_rgb(255, 127, 14)),
        Color(Rgba32::from_rgb(214, 39, 40)),
    ),
    (
        Color(Rgba32::from_rgb(148, 103, 189)),
        Color(Rgba32::from_rgb(140, 86, 75)),
    ),
];

/// Where a recording goes.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum RecordingTarget {
    /// An `.rrd` file, written next to this path under a temporary name and renamed onto it
    /// by [`Recorder::finish`]. Its folder must exist.
    File(PathBuf),
    /// A rerun viewer spawned from the `rerun` executable on `PATH` (or one already listening
    /// on the default port).
    Spawn,
    /// A running rerun viewer or server at this gRPC URL, e.g.
    /// `rerun+http://127.0.0.1:9876/proxy`.
    Connect(String),
}

impl RecordingTarget {
    /// How errors name the target: the file path, or the viewer.
    fn describe(&self) -> String {
        match self {
            Self::File(path) => path.display().to_string(),
            Self::Spawn => "spawned rerun viewer".to_owned(),
            Self::Connect(url) => url.clone(),
        }
    }
}

/// Why a recording failed. Each message is one line naming the file, or the viewer.
#[derive(Debug, thiserror::Error)]
pub enum RecordingError {
    /// The stream could not be opened: the file not created, the viewer not spawned, the URL
    /// invalid.
    #[error("{target}: cannot open the recording: {message}")]
    Open {
        /// The file path, or the viewer.
        target: String,
        /// What rerun or the operating system said, on one line.
        message: String,
    },
    /// The arm's URDF, whose link visuals are drawn, could not be read.
    #[error("the recording cannot draw the arm: {0}")]
    Urdf(#[from] UrdfError),
    /// Data could not be logged (the first such error of the run).
    #[error("{target}: cannot log to the recording: {message}")]
    Log {
        /// The file path, or the viewer.
        target: String,
        /// What rerun said, on one line.
        message: String,
    },
    /// The logged data could not be written out to the file or sent to the viewer.
    #[error("{target}: cannot write the recording: {message}")]
    Write {
        /// The file path, or the viewer.
        target: String,
        /// What rerun said, on one line.
        message: String,
    },
    /// The finished file could not be renamed onto its final path (the temporary file is
    /// removed).
    #[error("{target}: cannot move the finished recording from {temp} onto it: {message}")]
    Rename {
        /// The final path.
        target: String,
        /// The temporary file it was written to.
        temp: String,
        /// What the operating system said.
        message: String,
    },
}

/// Records a replay for the rerun viewer: open it with [`Recorder::new`], pass it to
/// [`replay`](crate::replay::replay) as the observer, then call [`Recorder::finish`] with the
/// runs. Dropped without `finish`, it removes its temporary file and leaves no recording.
#[derive(Debug)]
pub struct Recorder {
    stream: RecordingStream,
    /// How errors name the target.
    target: String,
    /// The file being written, until it is renamed onto its final path.
    file: Option<FileOutput>,
    /// Task (workpiece) frame → robot base frame = world frame.
    base_from_task: Isometry3<f64>,
    /// Tool-centre height above the pocket floor, m: where the contour and the compensated
    /// points are drawn.
    tool_centre_height_m: f64,
    /// Force set point, N.
    setpoint_n: f64,
    /// The URDF's fixed joints, to place links the simulation does not report (an empty
    /// leaf such as `tool_centre`) on their parent.
    fixed_mounts: Vec<FixedMount>,
    /// The run being observed.
    run: Option<RunState>,
    /// `plots/setpoint`, buffered.
    setpoint: Track<f64>,
    /// The set point is logged once for each time stamp up to here, s.
    setpoint_until_s: f64,
    /// `world/robot/<link>` poses by link name (base frame), buffered.
    links: HashMap<String, Track<Pose>>,
    /// `world/tool` positions (base frame), buffered.
    tool: Track<[f32; 3]>,
    /// `world/force`, `world/friction` and `world/normal` arrows (origin, vector; base
    /// frame), buffered.
    force_arrow: Track<([f32; 3], [f32; 3])>,
    friction_arrow: Track<([f32; 3], [f32; 3])>,
    normal_arrow: Track<([f32; 3], [f32; 3])>,
    /// The first run's growing tool-centre path, one point every [`PATH_UPDATE_PERIODS`],
    /// world frame.
    tool_path: GrowingPath<[f32; 3]>,
    /// The top-down view of the part (first run).
    part: Option<PartView>,
    /// The first logging error, returned by `finish`.
    error: Option<RecordingError>,
}

/// The file a [`RecordingTarget::File`] is written to, and where it goes when finished.
#[derive(Debug)]
struct FileOutput {
    path: PathBuf,
    temp: PathBuf,
}

/// A URDF fixed joint: `child`'s frame is `origin` in `parent`'s.
#[derive(Debug)]
struct FixedMount {
    child: String,
    parent: String,
    origin: Isometry3<f64>,
}

/// The run being observed.
#[derive(Debug)]
struct RunState {
    /// Its place in the scenario's controllers; only run 0 draws the 3D scene.
    index: usize,
    /// `plots/force/<law>` (N), `plots/error/<law>` (N), `plots/step/<law>` (mm),
    /// `plots/friction/<law>` (μ̂), `plots/friction/<law>/steering` (the μ that turned
    /// the normal), `plots/stiffness/<law>` (k̂, N/mm), buffered.
    force: Track<f64>,
    error: Track<f64>,
    step: Track<f64>,
    friction: Track<f64>,
    steering_mu: Track<f64>,
    stiffness: Track<f64>,
    /// Whether the contact has settled: the error plot starts there.
    settled: bool,
    /// Periods seen so far.
    periods: usize,
}

impl RunState {
    /// Sends the buffered time series.
    fn send_series(&mut self, rec: &RecordingStream) -> RecordingStreamResult<()> {
        self.force.send_scalars(rec)?;
        self.error.send_scalars(rec)?;
        self.step.send_scalars(rec)?;
        self.friction.send_scalars(rec)?;
        self.steering_mu.send_scalars(rec)?;
        self.stiffness.send_scalars(rec)
    }
}

/// A link pose for rerun: translation (m) and rotation quaternion.
type Pose = ([f32; 3], Quaternion);

/// One entity's per-period values on [`TIMELINE`], waiting to be sent as one chunk.
#[derive(Debug)]
struct Track<T> {
    path: EntityPath,
    times_s: Vec<f64>,
    values: Vec<T>,
}

impl<T> Track<T> {
    fn new(path: EntityPath) -> Self {
        Self {
            path,
            times_s: Vec::with_capacity(CHUNK_PERIODS),
            values: Vec::with_capacity(CHUNK_PERIODS),
        }
    }

    fn push(&mut self, time_s: f64, value: T) {
        self.times_s.push(time_s);
        self.values.push(value);
    }

    /// Sends the buffered values, one row each, as the components `columns` makes of them.
    fn send<C>(
        &mut self,
        rec: &RecordingStream,
        columns: impl FnOnce(Vec<T>) -> SerializationResult<C>,
    ) -> RecordingStreamResult<()>
    where
        C: IntoIterator<Item = SerializedComponentColumn>,
    {
        if self.times_s.is_empty() {
            return Ok(());
        }
        let times = TimeColumn::new_duration_secs(TIMELINE, self.times_s.drain(..));
        let values = std::mem::replace(&mut self.values, Vec::with_capacity(CHUNK_PERIODS));
        rec.send_columns(self.path.clone(), [times], columns(values)?)
    }
}

impl Track<f64> {
    /// Sends the buffered values as `Scalars`.
    fn send_scalars(&mut self, rec: &RecordingStream) -> RecordingStreamResult<()> {
        self.send(rec, |values| Scalars::new(values).columns_of_unit_batches())
    }
}

impl Recorder {
    /// Opens the stream to `target` (application id [`APPLICATION_ID`], recording name = the
    /// scenario's name), sends the viewer layout and logs everything static: the workpiece,
    /// the probe's shape, the styling of the series and, on the rapier plant, the arm's link
    /// visuals from the scenario's URDF.
    ///
    /// Logging is on whatever the `RERUN` environment variable says, and the wall-clock
    /// `log_time` timeline is off, so a recording holds simulated time only.
    pub fn new(scenario: &Scenario, target: RecordingTarget) -> Result<Self, RecordingError> {
        let robot = match scenario.spec.plant.kind {
            PlantKind::Rapier => Some(scenario.urdf.robot_with_probe(scenario.tool_radius_m)?),
            PlantKind::Ideal => None,
        };
        let described = target.describe();
        let open_error = |message: String| RecordingError::Open {
            target: described.clone(),
            message: one_line(&message),
        };
        let builder = RecordingStreamBuilder::new(APPLICATION_ID)
            .recording_name(scenario.name())
            .enabled(true)
            .with_blueprint(blueprint());
        let (stream, file) = match target {
            RecordingTarget::File(path) => {
                let temp = output::temporary_path(&path);
                let stream = builder.save(&temp).map_err(|e| open_error(e.to_string()))?;
                (stream, Some(FileOutput { path, temp }))
            }
            RecordingTarget::Spawn => (
                builder.spawn().map_err(|e| open_error(e.to_string()))?,
                None,
            ),
            RecordingTarget::Connect(url) => (
                builder
                    .connect_grpc_opts(url)
                    .map_err(|e| open_error(e.to_string()))?,
                None,
            ),
        };
        stream.set_log_time_enabled(false);

        let fixed_mounts = robot.iter().flat_map(|robot| {
            robot
                .joints
                .iter()
                .filter(|joint| matches!(joint.joint_type, urdf_rs::JointType::Fixed))
                .map(|joint| FixedMount {
                    child: joint.child.link.clone(),
                    parent: joint.parent.link.clone(),
                    origin: isometry(&joint.origin),
                })
        });
        let mut recorder = Self {
            stream,
            target: described,
            file,
            base_from_task: scenario.workpiece.base_from_workpiece(),
            tool_centre_height_m: scenario.tool_centre_height_m,
            setpoint_n: scenario.setpoint_n(),
            fixed_mounts: fixed_mounts.collect(),
            run: None,
            setpoint: Track::new(EntityPath::from("plots/setpoint")),
            setpoint_until_s: f64::NEG_INFINITY,
            links: HashMap::new(),
            tool: Track::new(EntityPath::from("world/tool")),
            force_arrow: Track::new(EntityPath::from("world/force")),
            friction_arrow: Track::new(EntityPath::from("world/friction")),
            normal_arrow: Track::new(EntityPath::from("world/normal")),
            tool_path: GrowingPath::new(TOOL_CENTRE_PATH, TIMELINE),
            part: None,
            error: None,
        };
        recorder
            .log_static(scenario, robot.as_ref())
            .map_err(|e| recorder.log_error(&e))?;
        let (path_colour, compensated_colour) = RUN_COLOURS[0];
        let part = PartView::new(
            &recorder.stream,
            &scenario.workpiece.contour().polyline(OUTLINE_STEP_M),
            scenario.compensation,
            (PART_CONTOUR_COLOUR, path_colour, compensated_colour),
            TIMELINE,
        )
        .map_err(|e| recorder.log_error(&e))?;
        recorder.part = Some(part);
        Ok(recorder)
    }

    /// Logs, for every finished run, its whole tool-centre path and its kept compensated
    /// points at the run's last time stamp (run 0 on `world/paths/tool_centre` and
    /// `world/paths/compensated`, a later run under `world/paths/<law>/`), flushes, and for a
    /// file target finalises the file and renames it onto its final path.
    ///
    /// Returns the first error of the whole recording, including any a period hit.
    pub fn finish(mut self, runs: &[LawRun]) -> Result<(), RecordingError> {
        if let Some(error) = self.error.take() {
            return Err(error);
        }
        if let Some(mut run) = self.run.take() {
            run.send_series(&self.stream)
                .map_err(|e| self.log_error(&e))?;
        }
        self.send_tracks().map_err(|e| self.log_error(&e))?;
        for (index, run) in runs.iter().enumerate() {
            self.log_finished(index, run)
                .map_err(|e| self.log_error(&e))?;
        }
        let flushed = if self.file.is_some() {
            self.stream.flush_blocking()
        } else {
            self.stream.flush_with_timeout(VIEWER_FLUSH_TIMEOUT)
        };
        flushed.map_err(|e| RecordingError::Write {
            target: self.target.clone(),
            message: one_line(&e.to_string()),
        })?;
        if let Some(file) = self.file.take() {
            // Ends the file sink: its writer thread appends the footer and closes the file.
            self.stream.finalize_deferred_sinks();
            output::commit(&file.temp, &file.path).map_err(|error| RecordingError::Rename {
                target: file.path.display().to_string(),
                temp: file.temp.display().to_string(),
                message: one_line(&error.source.to_string()),
            })?;
        }
        Ok(())
    }

    /// The world (robot base frame) point of a task-frame point, m.
    fn world(&self, p_t: Point3<f64>) -> [f32; 3] {
        let p = self.base_from_task * p_t;
        [p.x as f32, p.y as f32, p.z as f32]
    }

    /// A world vector for rerun.
    fn world_vector(&self, v: Vector3<f64>) -> [f32; 3] {
        [v.x as f32, v.y as f32, v.z as f32]
    }

    /// The world point of a task-plane point at height `z` above the floor, m.
    fn world_at(&self, p_t: Point2<f64>, z: f64) -> [f32; 3] {
        self.world(Point3::new(p_t.x, p_t.y, z))
    }

    fn log_error(&self, error: &rerun::RecordingStreamError) -> RecordingError {
        RecordingError::Log {
            target: self.target.clone(),
            message: one_line(&error.to_string()),
        }
    }

    /// Keeps the first error of a period, for `finish`.
    fn keep(&mut self, result: RecordingStreamResult<()>) {
        if let Err(error) = result
            && self.error.is_none()
        {
            self.error = Some(self.log_error(&error));
        }
    }

    /// Everything static: the world's axes, the workpiece, the probe, the styling of the
    /// entities logged later, and the arm's link visuals.
    fn log_static(
        &self,
        scenario: &Scenario,
        robot: Option<&urdf_rs::Robot>,
    ) -> RecordingStreamResult<()> {
        let rec = &self.stream;
        rec.log_static("world", &ViewCoordinates::RIGHT_HAND_Z_UP())?;

        let contour = scenario.workpiece.contour();
        let height = scenario.workpiece.wall_height();
        let outline = contour.polyline(OUTLINE_STEP_M);
        let ring =
            |z: f64| -> Vec<[f32; 3]> { outline.iter().map(|p| self.world_at(*p, z)).collect() };
        let mut wall = vec![ring(0.0), ring(height)];
        wall.extend(rib_positions(contour).into_iter().map(|s| {
            let p = contour.point_at(s).position;
            vec![self.world_at(p, 0.0), self.world_at(p, height)]
        }));
        rec.log_static(
            "world/workpiece/wall",
            &LineStrips3D::new(wall)
                .with_colors([WALL_COLOUR])
                .with_radii([WALL_LINE_M]),
        )?;
        rec.log_static(
            "world/workpiece/contour",
            &LineStrips3D::new([ring(self.tool_centre_height_m)])
                .with_colors([CONTOUR_COLOUR])
                .with_radii([CONTOUR_LINE_M]),
        )?;
        let (middles, names): (Vec<[f32; 3]>, Vec<String>) = contour
            .features()
            .iter()
            .map(|feature| {
                let p = contour
                    .point_at(0.5 * (feature.s_start + feature.s_end))
                    .position;
                (
                    self.world_at(p, self.tool_centre_height_m),
                    feature.name.clone(),
                )
            })
            .unzip();
        rec.log_static(
            "world/workpiece/features",
            &Points3D::new(middles)
                .with_labels(names)
                .with_show_labels(true)
                .with_colors([FEATURE_COLOUR])
                .with_radii([FEATURE_POINT_M]),
        )?;

        rec.log_static(
            "world/tool",
            &Ellipsoids3D::from_radii([scenario.tool_radius_m as f32])
                .with_fill_mode(FillMode::Solid)
                .with_colors([TOOL_COLOUR]),
        )?;
        rec.log_static(
            "world/force",
            &Arrows3D::update_fields()
                .with_labels(["force on the tool, 10 mm per N"])
                .with_colors([FORCE_COLOUR])
                .with_radii([FORCE_ARROW_RADIUS_M]),
        )?;
        // Unlabelled: three labels at one point hide each other; the entity names say it.
        for (path, colour) in [
            ("world/friction", FRICTION_COLOUR),
            ("world/normal", NORMAL_COLOUR),
        ] {
            rec.log_static(
                path,
                &Arrows3D::update_fields()
                    .with_colors([colour])
                    .with_radii([FORCE_ARROW_RADIUS_M]),
            )?;
        }
        let (path_colour, _) = RUN_COLOURS[0];
        rec.log_static(
            TOOL_CENTRE_PATH,
            &LineStrips3D::update_fields()
                .with_colors([path_colour])
                .with_radii([PATH_LINE_M]),
        )?;
        rec.log_static(
            "plots/setpoint",
            &SeriesLines::new()
                .with_names(["set point (N)"])
                .with_colors([SETPOINT_COLOUR])
                .with_widths([SERIES_WIDTH]),
        )?;

        if let Some(robot) = robot {
            for link in &robot.links {
                for (i, visual) in link.visual.iter().enumerate() {
                    let path = EntityPath::new(vec![
                        "world".into(),
                        "robot".into(),
                        link.name.as_str().into(),
                        format!("visual_{i}").into(),
                    ]);
                    log_visual(rec, path, robot, visual)?;
                }
            }
        }
        Ok(())
    }

    /// One period of run `run`: its time series, and the 3D scene for run 0; every
    /// [`CHUNK_PERIODS`] the buffered data are sent.
    fn log_period(
        &mut self,
        run: &mut RunState,
        row: &TraceRow,
        links_b: &[(&str, Isometry3<f64>)],
    ) -> RecordingStreamResult<()> {
        let t = row.time_s;
        run.force.push(t, row.contact_force_n());
        run.settled |= row.phase == PhaseKind::Tracking
            && row.error_n.abs() <= SETTLED_FRACTION * self.setpoint_n;
        if run.settled {
            run.error.push(t, row.error_n);
        }
        run.step.push(t, row.normal_step_m * 1e3);
        run.friction.push(t, row.friction.mu);
        run.steering_mu.push(t, row.friction.steering_mu);
        if let Some(k) = row.stiffness.stiffness_n_per_m {
            run.stiffness.push(t, k * 1e-3);
        }
        if t > self.setpoint_until_s {
            self.setpoint.push(t, self.setpoint_n);
            self.setpoint_until_s = t;
        }
        if run.index == 0 {
            self.log_scene(run, row, links_b)?;
        }
        run.periods += 1;
        if run.periods.is_multiple_of(CHUNK_PERIODS) {
            run.send_series(&self.stream)?;
            self.send_tracks()?;
        }
        Ok(())
    }

    /// The 3D scene of one period, buffered: the arm's links, the probe, the force arrow, and
    /// every [`PATH_UPDATE_PERIODS`] a point of the growing tool-centre path.
    fn log_scene(
        &mut self,
        run: &mut RunState,
        row: &TraceRow,
        links_b: &[(&str, Isometry3<f64>)],
    ) -> RecordingStreamResult<()> {
        let t = row.time_s;
        if !links_b.is_empty() {
            let mounted = mounted_poses(&self.fixed_mounts, links_b);
            for (name, pose_b) in links_b.iter().chain(&mounted) {
                let pose = pose(pose_b);
                match self.links.get_mut(*name) {
                    Some(track) => track.push(t, pose),
                    None => {
                        let mut track = Track::new(robot_path(name));
                        track.push(t, pose);
                        self.links.insert((*name).to_owned(), track);
                    }
                }
            }
        }
        let centre = self.world(row.tool_centre_t);
        self.tool.push(t, centre);
        let force_b = self.base_from_task.rotation
            * Vector3::new(row.force_t.x, row.force_t.y, 0.0)
            * FORCE_ARROW_M_PER_N;

        self.force_arrow
            .push(t, (centre, self.world_vector(force_b)));
        let normal = Vector3::new(row.wall_normal_t.x, row.wall_normal_t.y, 0.0);
        let force_t = Vector3::new(row.force_t.x, row.force_t.y, 0.0);
        let along_wall = force_t - normal * force_t.dot(&normal);
        let friction_b = self.base_from_task.rotation * along_wall * FORCE_ARROW_M_PER_N;
        self.friction_arrow
            .push(t, (centre, self.world_vector(friction_b)));
        let normal_b = self.base_from_task.rotation * normal * NORMAL_ARROW_M;
        self.normal_arrow
            .push(t, (centre, self.world_vector(normal_b)));
        let log_paths = run.periods.is_multiple_of(PATH_UPDATE_PERIODS);
        if log_paths {
            self.tool_path.push(centre);
            self.tool_path.update(t);
        }
        if let Some(part) = &mut self.part {
            part.period(row, log_paths);
        }
        Ok(())
    }

    /// Sends the buffered set point and 3D scene.
    fn send_tracks(&mut self) -> RecordingStreamResult<()> {
        let rec = &self.stream;
        self.setpoint.send_scalars(rec)?;
        for track in self.links.values_mut() {
            track.send(rec, |poses| {
                let (translations, rotations): (Vec<_>, Vec<_>) = poses.into_iter().unzip();
                Transform3D::update_fields()
                    .with_many_translation(translations)
                    .with_many_quaternion(rotations)
                    .columns_of_unit_batches()
            })?;
        }
        self.tool.send(rec, |centres| {
            Transform3D::update_fields()
                .with_many_translation(centres)
                .columns_of_unit_batches()
        })?;
        for arrows in [
            &mut self.force_arrow,
            &mut self.friction_arrow,
            &mut self.normal_arrow,
        ] {
            arrows.send(rec, |arrows| {
                let (origins, vectors): (Vec<_>, Vec<_>) = arrows.into_iter().unzip();
                Arrows3D::update_fields()
                    .with_vectors(vectors)
                    .with_origins(origins)
                    .columns_of_unit_batches()
            })?;
        }
        let (path_colour, _) = RUN_COLOURS[0];
        self.tool_path.send(
            rec,
            &LineStrips3D::update_fields()
                .with_colors([path_colour])
                .with_radii([PATH_LINE_M]),
            |pieces| {
                LineStrips3D::update_fields()
                    .with_strips(pieces.into_iter().map(<[[f32; 3]]>::to_vec))
                    .columns_of_unit_batches()
            },
        )?;
        if let Some(part) = &mut self.part {
            part.send(rec)?;
        }
        Ok(())
    }

    /// The finished paths of run `index`.
    fn log_finished(&self, index: usize, run: &LawRun) -> RecordingStreamResult<()> {
        let rows = &run.record.rows;
        let (tool_path, compensated_path) = if index == 0 {
            (
                EntityPath::from(TOOL_CENTRE_PATH),
                EntityPath::from("world/paths/compensated"),
            )
        } else {
            let under = |leaf: &str| {
                EntityPath::new(vec![
                    "world".into(),
                    "paths".into(),
                    run.law.as_str().into(),
                    leaf.into(),
                ])
            };
            (under("tool_centre"), under("compensated"))
        };
        if let Some(last) = rows.last() {
            self.stream.set_duration_secs(TIMELINE, last.time_s);
        }
        if index == 0 {
            self.tool_path.clear(&self.stream)?;
            if let Some(part) = &self.part {
                part.finish(&self.stream, rows, &run.path.samples)?;
            }
        }
        let (path_colour, compensated_colour) = RUN_COLOURS[index % RUN_COLOURS.len()];
        let strip: Vec<[f32; 3]> = rows.iter().map(|r| self.world(r.tool_centre_t)).collect();
        let strip = LineStrips3D::new([strip]);
        // Run 0's path was styled statically in `new`.
        let strip = if index == 0 {
            strip
        } else {
            strip.with_colors([path_colour]).with_radii([PATH_LINE_M])
        };
        self.stream.log(tool_path, &strip)?;
        let kept: Vec<[f32; 3]> = run
            .path
            .samples
            .iter()
            .filter_map(PathSample::kept_point)
            .map(|p| self.world_at(p, self.tool_centre_height_m))
            .collect();
        self.stream.log(
            compensated_path,
            &Points3D::new(kept)
                .with_colors([compensated_colour])
                .with_radii([COMPENSATED_POINT_M]),
        )
    }
}

impl Observer for Recorder {
    /// Sends what the previous run left buffered and starts the run's time series
    /// (`plots/*/<law>`) with their names, units and colour.
    fn start_run(&mut self, index: usize, law: &str) {
        if let Some(mut previous) = self.run.take() {
            let result = previous.send_series(&self.stream);
            self.keep(result);
        }
        let result = self.send_tracks();
        self.keep(result);
        let plot = |kind: &str| EntityPath::new(vec!["plots".into(), kind.into(), law.into()]);
        let run = RunState {
            index,
            force: Track::new(plot("force")),
            error: Track::new(plot("error")),
            step: Track::new(plot("step")),
            friction: Track::new(plot("friction")),
            steering_mu: Track::new(EntityPath::new(vec![
                "plots".into(),
                "friction".into(),
                law.into(),
                "steering".into(),
            ])),
            stiffness: Track::new(plot("stiffness")),
            settled: false,
            periods: 0,
        };
        let (colour, _) = RUN_COLOURS[index % RUN_COLOURS.len()];
        let styles = [
            (&run.force.path, format!("|F| {law} (N)")),
            (&run.error.path, format!("e(k) {law} (N)")),
            (&run.step.path, format!("Δx {law} (mm)")),
            (&run.friction.path, format!("μ̂ {law}")),
            (&run.steering_mu.path, format!("μ steering {law}")),
            (&run.stiffness.path, format!("k̂ {law} (N/mm)")),
        ];
        let result = styles.into_iter().try_for_each(|(path, name)| {
            self.stream.log_static(
                path.clone(),
                &SeriesLines::new()
                    .with_names([name])
                    .with_colors([colour])
                    .with_widths([SERIES_WIDTH]),
            )
        });
        self.keep(result);
        self.run = Some(run);
    }

    /// Logs the period (periods before any `start_run` are ignored). After a logging error
    /// nothing more is logged; `finish` returns the error.
    fn period(&mut self, row: &TraceRow, links_b: &[(&str, Isometry3<f64>)]) {
        if self.error.is_some() {
            return;
        }
        let Some(mut run) = self.run.take() else {
            return;
        };
        let result = self.log_period(&mut run, row, links_b);
        self.run = Some(run);
        self.keep(result);
    }
}

impl Drop for Recorder {
    /// An unfinished file recording is not kept: the stream is closed and its temporary file
    /// removed.
    fn drop(&mut self) {
        if let Some(file) = self.file.take() {
            self.stream.finalize_deferred_sinks();
            // Best effort: nothing can be reported from a drop, and a leftover temporary
            // file is never mistaken for a recording.
            std::fs::remove_file(&file.temp).ok();
        }
    }
}

/// Poses of the URDF links the simulation does not report but that hang on a reported link
/// through the fixed joints `mounts` (rapier drops empty leaf links such as `tool_centre`),
/// base frame.
fn mounted_poses<'a>(
    mounts: &'a [FixedMount],
    links_b: &[(&'a str, Isometry3<f64>)],
) -> Vec<(&'a str, Isometry3<f64>)> {
    let mut mounted: Vec<(&str, Isometry3<f64>)> = Vec::new();
    loop {
        let before = mounted.len();
        for mount in mounts {
            let pose_of = |name: &str| {
                links_b
                    .iter()
                    .chain(&mounted)
                    .find(|(link, _)| *link == name)
                    .map(|(_, pose)| *pose)
            };
            if pose_of(&mount.child).is_none()
                && let Some(parent_b) = pose_of(&mount.parent)
            {
                mounted.push((mount.child.as_str(), parent_b * mount.origin));
            }
        }
        if mounted.len() == before {
            return mounted;
        }
    }
}

/// The viewer layout: the 3D scene of `world` on the left; on the right the force with its
/// set point, the error and the step over time; a time panel that follows the newest data.
fn blueprint() -> Blueprint {
    let scene = Spatial3DView::new("scene (robot base frame, m)").with_origin("world");
    // A view frames what it shows: without the arm, the part fills this one.
    let part_3d = Spatial3DView::new("part, probe and forces (robot base frame, m)")
        .with_origin("world")
        .with_contents([
            "world/workpiece/**",
            "world/tool",
            "world/force",
            "world/friction",
            "world/normal",
            "world/paths/**",
        ]);
    let part_2d = Spatial2DView::new("part from above (workpiece frame, mm, y up): Fig. 8")
        .with_origin(PART_ROOT);
    let force = TimeSeriesView::new("contact force F·n̂ and set point (N)")
        .with_contents(["plots/force/**", "plots/setpoint"]);
    let error =
        TimeSeriesView::new("force error e(k), settled contact (N)").with_origin("plots/error");
    let step = TimeSeriesView::new("normal step Δx (mm)").with_origin("plots/step");
    let friction = TimeSeriesView::new("friction estimate μ̂").with_origin("plots/friction");
    let stiffness =
        TimeSeriesView::new("stiffness estimate k̂ (N/mm)").with_origin("plots/stiffness");
    let views = Vertical::new([scene.into(), part_3d.into()]);
    let plots = Vertical::new([
        force.into(),
        error.into(),
        step.into(),
        friction.into(),
        stiffness.into(),
    ]);
    Blueprint::new(
        Horizontal::new([views.into(), part_2d.into(), plots.into()])
            .with_column_shares([0.35, 0.3, 0.35]),
    )
    .with_auto_views(false)
    .with_time_panel(
        TimePanel::new()
            .with_state(PanelState::Expanded)
            .with_timeline(TIMELINE)
            .with_play_state(PlayState::Following),
    )
}

/// Logs one URDF visual as a static entity: its origin in the link frame and its shape, solid,
/// in its material's colour. Meshes are not drawn.
fn log_visual(
    rec: &RecordingStream,
    path: EntityPath,
    robot: &urdf_rs::Robot,
    visual: &urdf_rs::Visual,
) -> RecordingStreamResult<()> {
    rec.log_static(path.clone(), &transform(&isometry(&visual.origin)))?;
    let colour = visual_colour(robot, visual);
    match &visual.geometry {
        urdf_rs::Geometry::Box { size } => {
            let [x, y, z] = size.0;
            rec.log_static(
                path,
                &Boxes3D::from_sizes([[x as f32, y as f32, z as f32]])
                    .with_fill_mode(FillMode::Solid)
                    .with_colors([colour]),
            )
        }
        // Rerun's cylinders, like URDF's, stand on the local z axis, centred on the origin.
        urdf_rs::Geometry::Cylinder { radius, length } => rec.log_static(
            path,
            &Cylinders3D::from_lengths_and_radii([*length as f32], [*radius as f32])
                .with_fill_mode(FillMode::Solid)
                .with_colors([colour]),
        ),
        urdf_rs::Geometry::Sphere { radius } => rec.log_static(
            path,
            &Ellipsoids3D::from_radii([*radius as f32])
                .with_fill_mode(FillMode::Solid)
                .with_colors([colour]),
        ),
        // URDF centres a capsule on its origin; rerun starts it there and runs along +z.
        urdf_rs::Geometry::Capsule { radius, length } => rec.log_static(
            path,
            &Capsules3D::from_lengths_and_radii([*length as f32], [*radius as f32])
                .with_translations([[0.0, 0.0, -0.5 * *length as f32]])
                .with_fill_mode(FillMode::Solid)
                .with_colors([colour]),
        ),
        urdf_rs::Geometry::Mesh { .. } => Ok(()),
    }
}

/// A visual's colour: its own material's, else the robot's material of that name, else grey.
fn visual_colour(robot: &urdf_rs::Robot, visual: &urdf_rs::Visual) -> Color {
    let material = visual.material.as_ref();
    let rgba = material
        .and_then(|m| m.color.as_ref())
        .or_else(|| {
            let name = &material?.name;
            robot
                .materials
                .iter()
                .find(|m| &m.name == name)?
                .color
                .as_ref()
        })
        .map(|color| color.rgba.0);
    let channel = |v: f64| (v.clamp(0.0, 1.0) * 255.0).round() as u8;
    match rgba {
        Some([r, g, b, a]) => {
            Color::from_unmultiplied_rgba(channel(r), channel(g), channel(b), channel(a))
        }
        None => LINK_COLOUR,
    }
}

/// Arc lengths of the wall's vertical ribs, m: every [`RIB_SPACING_M`] and at every segment
/// junction.
fn rib_positions(contour: &Contour) -> Vec<f64> {
    let perimeter = contour.perimeter();
    let count = (perimeter / RIB_SPACING_M).ceil() as usize;
    let mut positions: Vec<f64> = (0..count).map(|k| k as f64 * RIB_SPACING_M).collect();
    positions.extend(
        (0..contour.segments().len())
            .filter_map(|index| contour.segment_span(index))
            .map(|(s0, _)| s0),
    );
    positions
}

/// An isometry as a rerun translation and quaternion.
fn pose(isometry: &Isometry3<f64>) -> Pose {
    let t = isometry.translation.vector;
    let q = isometry.rotation.quaternion();
    (
        [t.x as f32, t.y as f32, t.z as f32],
        Quaternion::from_xyzw([q.i as f32, q.j as f32, q.k as f32, q.w as f32]),
    )
}

/// A pose as a rerun transform (to the parent entity's frame).
fn transform(isometry: &Isometry3<f64>) -> Transform3D {
    let (translation, rotation) = pose(isometry);
    Transform3D::from_translation_rotation(translation, rotation)
}

/// A URDF `<origin>`: xyz in m, rpy as fixed-axis roll, pitch, yaw, R = Rz(yaw)·Ry(pitch)·Rx(roll).
fn isometry(pose: &urdf_rs::Pose) -> Isometry3<f64> {
    let [x, y, z] = pose.xyz.0;
    let [roll, pitch, yaw] = pose.rpy.0;
    Isometry3::from_parts(
        Translation3::new(x, y, z),
        UnitQuaternion::from_euler_angles(roll, pitch, yaw),
    )
}

/// `world/robot/<link>`.
fn robot_path(link: &str) -> EntityPath {
    EntityPath::new(vec![
        "world".into(),
        "robot".into(),
        EntityPathPart::from(link),
    ])
}

/// `message` with every run of whitespace (newlines included) collapsed to one space.
fn one_line(message: &str) -> String {
    message.split_whitespace().collect::<Vec<_>>().join(" ")
}
