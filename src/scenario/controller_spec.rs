//! The `[controller]` table: the tracking law's parameters in the units an engineer writes
//! (kgf, N, mm, ms, Hz), converted to the controller's SI configuration.

use nalgebra::Vector2;
use serde::{Deserialize, Serialize};

use crate::controller::{
    AdmittanceGains, AdmittanceLaw, ConfigError, ConstantStep, ContourEstimatorConfig,
    CurvatureConfig, CurvatureLaw, FeedConfig, FrictionCompensation, FrictionConfig, FuzzySets,
    FuzzyStepLaw, LoopClosure, NormalLaw, OperatingPoint, PiGains, PiLaw, StepLaw, StiffnessConfig,
    StiffnessSource, TrackingConfig, TrackingController, Trapezoid, TravelDirection,
};
use crate::units::STANDARD_GRAVITY;

/// Which normal step law drives the contact.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum LawKind {
    /// The self-tuning fuzzy law (Table 1).
    #[default]
    Fuzzy,
    /// The paper's constant-step baseline.
    Constant,
    /// PI force control (`[controller.pi]`).
    Pi,
    /// A virtual mass–damper driven by the force error (`[controller.admittance]`).
    Admittance,
    /// The PI loop (`[controller.pi]`) with the contour's estimated orientation and
    /// curvature fed forward into the tangent and the feed (`[controller.curvature]`).
    Curvature,
}

impl LawKind {
    /// The name as written in a scenario (`controller.law`), and as the law reports itself.
    pub fn name(self) -> &'static str {
        match self {
            Self::Fuzzy => "fuzzy",
            Self::Constant => "constant",
            Self::Pi => "pi",
            Self::Admittance => "admittance",
            Self::Curvature => "curvature",
        }
    }

    /// The law `report.compare_laws` runs beside this one: the constant step beside the fuzzy
    /// law (the paper's Fig. 7), the paper's fuzzy law beside any other.
    pub fn compared(self) -> Self {
        match self {
            Self::Fuzzy => Self::Constant,
            Self::Constant | Self::Pi | Self::Admittance | Self::Curvature => Self::Fuzzy,
        }
    }
}

/// Travel direction, as written in a scenario.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum DirectionSpec {
    /// Counter-clockwise seen from above: the wall on the tool's right.
    #[default]
    CounterClockwise,
    /// Clockwise seen from above: the wall on the tool's left.
    Clockwise,
}

impl From<DirectionSpec> for TravelDirection {
    fn from(spec: DirectionSpec) -> Self {
        match spec {
            DirectionSpec::CounterClockwise => Self::CounterClockwise,
            DirectionSpec::Clockwise => Self::Clockwise,
        }
    }
}

/// How the tracking law finds the wall normal on a wall with friction, as written.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum FrictionCompensationSpec {
    /// The paper's law: the normal is the force direction.
    #[default]
    None,
    /// The normal perpendicular to the measured motion.
    Velocity,
    /// The force turned by atan μ̂ toward the motion, μ̂ estimated online.
    Estimated,
}

impl From<FrictionCompensationSpec> for FrictionCompensation {
    fn from(spec: FrictionCompensationSpec) -> Self {
        match spec {
            FrictionCompensationSpec::None => Self::None,
            FrictionCompensationSpec::Velocity => Self::Velocity,
            FrictionCompensationSpec::Estimated => Self::Estimated,
        }
    }
}

/// Where radius compensation takes the contact stiffness from, as written.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum StiffnessSourceSpec {
    /// The believed stiffness (`plant.calibrated_stiffness_n_per_mm`).
    #[default]
    Believed,
    /// The stiffness the controller identifies online, once sure.
    Estimated,
}

impl From<StiffnessSourceSpec> for StiffnessSource {
    fn from(spec: StiffnessSourceSpec) -> Self {
        match spec {
            StiffnessSourceSpec::Believed => Self::Believed,
            StiffnessSourceSpec::Estimated => Self::Estimated,
        }
    }
}

/// `[controller]`: every field is optional; the defaults are the paper's set-up.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ControllerSpec {
    /// `fuzzy`, `constant`, `pi` or `admittance`. Default `fuzzy`.
    pub law: LawKind,
    /// Contact force set point, kgf. Default 0.55 (the paper's).
    pub setpoint_kgf: f64,
    /// Control rate, Hz. Default 100.
    pub rate_hz: f64,
    /// `counter_clockwise` or `clockwise`. Default `counter_clockwise`.
    pub direction: DirectionSpec,
    /// Direction to search for the wall in, workpiece plane (any length). Default `[0, -1]`.
    pub search_direction: [f64; 2],
    /// Step of the constant-step law, mm per control period. Default 0.02.
    pub constant_step_mm: f64,
    /// Force at which contact is declared, N. Default 0.5.
    pub contact_threshold_n: f64,
    /// Force below which contact counts as lost, N. Default 0.2.
    pub contact_lost_n: f64,
    /// Safety stop above this force, N. Default the larger of 20 N and twice the set point:
    /// room for the spike a sharp corner gives (one period's travel into the next wall).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub max_force_n: Option<f64>,
    /// Safety stop if no wall within this distance, mm. Default 100.
    pub max_approach_distance_mm: f64,
    /// Safety stop if contact stays lost this long, s. Default 1.
    pub max_contact_loss_s: f64,
    /// Safety stop if the tool is reported this far from its start, mm. Default 500.
    pub max_excursion_mm: f64,
    /// Time constant of the approach speed's ramp, ms. Default 50.
    pub approach_smoothing_ms: f64,
    /// `none`, `velocity` or `estimated`. Default `none` (the paper's law).
    pub friction_compensation: FrictionCompensationSpec,
    /// Slowest motion along the wall that gives the tangent and feeds the μ estimate, mm/s.
    /// Default 2.
    pub friction_min_speed_mm_s: f64,
    /// Forgetting factor of the μ estimate per control period. Default 0.995.
    pub friction_forgetting: f64,
    /// `believed` or `estimated`: the contact stiffness radius compensation uses. Default
    /// `believed`.
    pub stiffness: StiffnessSourceSpec,
    /// While the stiffness estimate is unsure, the fastest motion toward the wall (with no
    /// feed along it) until contact first settles, mm/s. Default 1.
    pub stiffness_loading_speed_mm_s: f64,
    /// The stiffness estimate is sure once its standard error is at most this fraction of
    /// it. Default 0.01.
    pub stiffness_sure_relative_error: f64,
    /// Half-width of the window over which radius compensation smooths the probe centres
    /// p + c·F of the kept samples, with no lag, before it adds the radius (a quadratic fit
    /// in time within each stretch, [`crate::controller::PathSmoothing`]), s. Default 0: each
    /// sample on its own, the paper's.
    pub path_smoothing_s: f64,
    /// The adaptive feed.
    pub feed: FeedSpec,
    /// When the run is complete.
    pub loop_closure: LoopClosureSpec,
    /// The fuzzy sets as written; without the table, the paper's sets carried to the
    /// scenario's operating point ([`FuzzySets::for_operating_point`]).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub fuzzy: Option<FuzzySetsSpec>,
    /// The PI law's gains (`law = "pi"`); each unset one is the default for the operating
    /// point ([`PiGains::for_contact`]).
    pub pi: PiSpec,
    /// The admittance law's parameters (`law = "admittance"`); each unset one is the default
    /// for the operating point ([`AdmittanceGains::for_contact`]).
    pub admittance: AdmittanceSpec,
    /// The curvature law's estimator and feed limit (`law = "curvature"`, whose normal loop
    /// takes `[controller.pi]`); each unset one is its default ([`CurvatureConfig`]).
    pub curvature: CurvatureSpec,
}

/// `[controller.curvature]`: the contour's orientation and curvature estimated from the
/// turning of the normal and fed forward; the normal loop is `[controller.pi]`'s.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct CurvatureSpec {
    /// Standard deviation of the measured normal's angle, degrees. Default 1.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub angle_noise_deg: Option<f64>,
    /// Intensity of the curvature's random walk along the arc, 1/mm³: σ_κ grows as √(q·s).
    /// Default 4·10⁻⁴ (4·10⁵ /m³).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub curvature_walk_per_mm3: Option<f64>,
    /// The tightest bend fed forward, mm. Default 2.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub min_radius_mm: Option<f64>,
    /// The largest lateral acceleration the feed may ask on a bend, mm/s². Default 1000.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub max_lateral_accel_mm_s2: Option<f64>,
}

/// `[controller.pi]`: v = Kp·e + Ki·∫e toward the wall, at most `max_speed_mm_s`.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct PiSpec {
    /// Kp, mm/s per N. Default 0.3 / (k·T): a loop gain of 0.3 per period.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub kp_mm_s_per_n: Option<f64>,
    /// Ki, mm/s² per N. Default Kp / (10 T).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub ki_mm_s2_per_n: Option<f64>,
    /// The fastest normal motion, mm/s (the approach speed). Default 20.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub max_speed_mm_s: Option<f64>,
}

/// `[controller.admittance]`: M·a + D·v = e along the normal, at most `max_speed_mm_s`.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct AdmittanceSpec {
    /// Virtual mass M, kg. Default k / (0.3/T)²: ω·T = 0.3 against the contact.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub mass_kg: Option<f64>,
    /// Virtual damping D, N·s/m. Default 2√(k·M): critical damping.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub damping_n_s_per_m: Option<f64>,
    /// The fastest normal motion, mm/s. Default 20.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub max_speed_mm_s: Option<f64>,
}

impl Default for ControllerSpec {
    fn default() -> Self {
        let c = TrackingConfig::default();
        Self {
            law: LawKind::Fuzzy,
            setpoint_kgf: c.setpoint_n / STANDARD_GRAVITY,
            rate_hz: 1.0 / c.period_s,
            direction: DirectionSpec::CounterClockwise,
            search_direction: [c.search_direction_t.x, c.search_direction_t.y],
            constant_step_mm: 0.02,
            contact_threshold_n: c.contact_threshold_n,
            contact_lost_n: c.contact_lost_n,
            max_force_n: None,
            max_approach_distance_mm: c.max_approach_distance_m * 1e3,
            max_contact_loss_s: c.max_contact_loss_s,
            max_excursion_mm: c.max_excursion_m * 1e3,
            approach_smoothing_ms: c.approach_smoothing_s * 1e3,
            friction_compensation: FrictionCompensationSpec::None,
            friction_min_speed_mm_s: c.friction.min_speed_m_s * 1e3,
            friction_forgetting: c.friction.forgetting,
            stiffness: StiffnessSourceSpec::Believed,
            stiffness_loading_speed_mm_s: c.stiffness.loading_speed_m_s * 1e3,
            stiffness_sure_relative_error: c.stiffness.sure_relative_error,
            path_smoothing_s: 0.0,
            feed: FeedSpec::default(),
            loop_closure: LoopClosureSpec::default(),
            fuzzy: None,
            pi: PiSpec::default(),
            admittance: AdmittanceSpec::default(),
            curvature: CurvatureSpec::default(),
        }
    }
}

/// `[controller.feed]`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct FeedSpec {
    /// Full feed on a steady contact, mm/s. Default 10.
    pub max_speed_mm_s: f64,
    /// Force error at which the feed stops, N. Default 2.5 N at the paper's 0.55 kgf,
    /// scaled with the set point like the fuzzy error sets.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub slowdown_error_n: Option<f64>,
    /// Feed smoothing time constant, ms. Default 50.
    pub smoothing_ms: f64,
}

impl Default for FeedSpec {
    fn default() -> Self {
        let f = FeedConfig::default();
        Self {
            max_speed_mm_s: f.max_speed_m_s * 1e3,
            slowdown_error_n: None,
            smoothing_ms: f.smoothing_s * 1e3,
        }
    }
}

/// `[controller.loop_closure]`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct LoopClosureSpec {
    /// Distance from the first contact that arms the closure test, mm. Default 10.
    pub arm_distance_mm: f64,
    /// Return distance that closes the loop, mm. Default 1.
    pub close_distance_mm: f64,
    /// Path length required before a return counts, mm. Default 0.
    pub min_travel_mm: f64,
    /// Finish after this much path even without a return, mm. Default: none.
    pub max_travel_mm: Option<f64>,
}

impl Default for LoopClosureSpec {
    fn default() -> Self {
        let l = LoopClosure::default();
        Self {
            arm_distance_mm: l.arm_distance_m * 1e3,
            close_distance_mm: l.close_distance_m * 1e3,
            min_travel_mm: l.min_travel_m * 1e3,
            max_travel_mm: l.max_travel_m.map(|m| m * 1e3),
        }
    }
}

/// `[controller.fuzzy]`: each set as its trapezoid breakpoints `[a, b, c, d]`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct FuzzySetsSpec {
    /// Half-width of the error universe, N.
    pub error_universe_n: f64,
    /// NB, N.
    pub nb_n: [f64; 4],
    /// NM, N.
    pub nm_n: [f64; 4],
    /// ZO, N.
    pub zo_n: [f64; 4],
    /// PM, N.
    pub pm_n: [f64; 4],
    /// PB, N.
    pub pb_n: [f64; 4],
    /// S, mm per control period.
    pub s_mm: [f64; 4],
    /// M, mm per control period.
    pub m_mm: [f64; 4],
    /// B, mm per control period.
    pub b_mm: [f64; 4],
}

impl Default for FuzzySetsSpec {
    fn default() -> Self {
        let sets = FuzzySets::default();
        let mm = |t: &Trapezoid| t.breakpoints_x().map(|x| x * 1e3);
        let [nb, nm, zo, pm, pb] = sets.error_sets_n.map(|t| t.breakpoints_x());
        let [s, m, b] = &sets.step_sets_m;
        Self {
            error_universe_n: sets.error_universe_n,
            nb_n: nb,
            nm_n: nm,
            zo_n: zo,
            pm_n: pm,
            pb_n: pb,
            s_mm: mm(s),
            m_mm: mm(m),
            b_mm: mm(b),
        }
    }
}

impl FuzzySetsSpec {
    /// The sets in SI units.
    pub fn to_sets(&self) -> FuzzySets {
        let trapezoid = |[a, b, c, d]: [f64; 4]| Trapezoid::new(a, b, c, d);
        let metres = |v: [f64; 4]| trapezoid(v.map(|x| x * 1e-3));
        FuzzySets {
            error_universe_n: self.error_universe_n,
            error_sets_n: [self.nb_n, self.nm_n, self.zo_n, self.pm_n, self.pb_n].map(trapezoid),
            step_sets_m: [self.s_mm, self.m_mm, self.b_mm].map(metres),
        }
    }
}

/// A controller parameter the scenario got wrong: the key (relative to `[controller]`) and
/// what is wrong with it, in the key's own unit.
#[derive(Debug, Clone, PartialEq)]
pub struct ControllerSpecError {
    /// Dotted key, e.g. `feed.max_speed_mm_s`.
    pub key: String,
    /// What is wrong.
    pub message: String,
}

impl ControllerSpec {
    /// Where the controller runs against a contact of `stiffness_n_per_m`.
    pub fn operating_point(&self, stiffness_n_per_m: f64) -> OperatingPoint {
        OperatingPoint {
            setpoint_n: self.setpoint_kgf * STANDARD_GRAVITY,
            stiffness_n_per_m,
            rate_hz: self.rate_hz,
        }
    }

    /// The fuzzy sets in force: the table's, or the paper's carried to the operating point.
    pub fn fuzzy_sets(&self, stiffness_n_per_m: f64) -> FuzzySets {
        match &self.fuzzy {
            Some(sets) => sets.to_sets(),
            None => FuzzySets::for_operating_point(self.operating_point(stiffness_n_per_m)),
        }
    }

    /// The normal law this spec selects, against a contact of `stiffness_n_per_m`. A fuzzy
    /// law must regulate that contact without overshoot (see
    /// [`FuzzyStepLaw::gain_range`]): the scaled defaults do by construction, sets written
    /// in the scenario are checked.
    pub fn normal_law(&self, stiffness_n_per_m: f64) -> Result<NormalLaw, ControllerSpecError> {
        let period_s = 1.0 / self.rate_hz;
        let mm = |value: Option<f64>, default_si: f64| value.map_or(default_si, |v| v * 1e-3);
        let pi_gains = || {
            let default = PiGains::for_contact(stiffness_n_per_m, period_s);
            PiGains {
                kp_m_per_s_n: mm(self.pi.kp_mm_s_per_n, default.kp_m_per_s_n),
                ki_m_per_s2_n: mm(self.pi.ki_mm_s2_per_n, default.ki_m_per_s2_n),
                max_speed_m_s: mm(self.pi.max_speed_mm_s, default.max_speed_m_s),
            }
        };
        match self.law {
            LawKind::Pi => PiLaw::new(pi_gains(), period_s)
                .map(NormalLaw::Pi)
                .map_err(translate),
            LawKind::Curvature => CurvatureLaw::new(pi_gains(), self.curvature_config(), period_s)
                .map(NormalLaw::Curvature)
                .map_err(translate),
            LawKind::Admittance => {
                let default = AdmittanceGains::for_contact(stiffness_n_per_m, period_s);
                let spec = &self.admittance;
                let gains = AdmittanceGains {
                    mass_kg: spec.mass_kg.unwrap_or(default.mass_kg),
                    damping_n_s_per_m: spec.damping_n_s_per_m.unwrap_or(default.damping_n_s_per_m),
                    max_speed_m_s: mm(spec.max_speed_mm_s, default.max_speed_m_s),
                };
                AdmittanceLaw::new(gains, period_s)
                    .map(NormalLaw::Admittance)
                    .map_err(translate)
            }
            LawKind::Fuzzy | LawKind::Constant => self.step_law(stiffness_n_per_m).map(Into::into),
        }
    }

    /// The curvature law's estimator and feed limit in SI units, each unset key its default.
    fn curvature_config(&self) -> CurvatureConfig {
        let default = CurvatureConfig::default();
        let spec = &self.curvature;
        CurvatureConfig {
            estimator: ContourEstimatorConfig {
                angle_noise_rad: spec
                    .angle_noise_deg
                    .map_or(default.estimator.angle_noise_rad, f64::to_radians),
                curvature_walk_per_m3: spec
                    .curvature_walk_per_mm3
                    .map_or(default.estimator.curvature_walk_per_m3, |q| q * 1e9),
                min_radius_m: spec
                    .min_radius_mm
                    .map_or(default.estimator.min_radius_m, |r| r * 1e-3),
            },
            max_lateral_accel_m_s2: spec
                .max_lateral_accel_mm_s2
                .map_or(default.max_lateral_accel_m_s2, |a| a * 1e-3),
        }
    }

    /// The memoryless step law (fuzzy or constant) this spec selects.
    fn step_law(&self, stiffness_n_per_m: f64) -> Result<StepLaw, ControllerSpecError> {
        match self.law {
            LawKind::Fuzzy => {
                let law =
                    FuzzyStepLaw::new(self.fuzzy_sets(stiffness_n_per_m)).map_err(translate)?;
                let point = self.operating_point(stiffness_n_per_m);
                let floor = point.gain_floor_n();
                let gain = law.gain_range(stiffness_n_per_m, floor);
                if !gain.is_overshoot_free() {
                    let (value, at) = if gain.max.0 >= 1.0 {
                        gain.max
                    } else {
                        gain.min
                    };
                    return Err(ControllerSpecError {
                        key: "fuzzy".to_owned(),
                        message: format!(
                            "against the {:.4} N/mm contact these sets give k·Δ(e)/|e| = {value:.3} at e = {at:.4} N; it must stay within (0, 1) for |e| ≥ {floor:.4} N or the force overshoots (leave out [controller.fuzzy] to have the paper's sets scaled to this operating point)",
                            stiffness_n_per_m * 1e-3
                        ),
                    });
                }
                Ok(StepLaw::Fuzzy(law))
            }
            LawKind::Constant | LawKind::Pi | LawKind::Admittance | LawKind::Curvature => {
                ConstantStep::new(self.constant_step_mm * 1e-3)
                    .map(StepLaw::Constant)
                    .map_err(translate)
            }
        }
    }

    /// The tracking configuration in SI units.
    pub fn tracking_config(&self) -> TrackingConfig {
        let setpoint_n = self.setpoint_kgf * STANDARD_GRAVITY;
        let paper = OperatingPoint::PAPER;
        let [sx, sy] = self.search_direction;
        TrackingConfig {
            setpoint_n,
            period_s: 1.0 / self.rate_hz,
            direction: self.direction.into(),
            search_direction_t: Vector2::new(sx, sy),
            contact_threshold_n: self.contact_threshold_n,
            contact_lost_n: self.contact_lost_n,
            max_force_n: self
                .max_force_n
                .unwrap_or(TrackingConfig::default().max_force_n.max(2.0 * setpoint_n)),
            max_approach_distance_m: self.max_approach_distance_mm * 1e-3,
            max_contact_loss_s: self.max_contact_loss_s,
            max_excursion_m: self.max_excursion_mm * 1e-3,
            approach_smoothing_s: self.approach_smoothing_ms * 1e-3,
            feed: FeedConfig {
                max_speed_m_s: self.feed.max_speed_mm_s * 1e-3,
                slowdown_error_n: self.feed.slowdown_error_n.unwrap_or(
                    FeedConfig::default().slowdown_error_n * setpoint_n / paper.setpoint_n,
                ),
                smoothing_s: self.feed.smoothing_ms * 1e-3,
            },
            friction: FrictionConfig {
                compensation: self.friction_compensation.into(),
                min_speed_m_s: self.friction_min_speed_mm_s * 1e-3,
                forgetting: self.friction_forgetting,
            },
            stiffness: StiffnessConfig {
                source: self.stiffness.into(),
                loading_speed_m_s: self.stiffness_loading_speed_mm_s * 1e-3,
                sure_relative_error: self.stiffness_sure_relative_error,
                ..StiffnessConfig::default()
            },
            loop_closure: LoopClosure {
                arm_distance_m: self.loop_closure.arm_distance_mm * 1e-3,
                close_distance_m: self.loop_closure.close_distance_mm * 1e-3,
                min_travel_m: self.loop_closure.min_travel_mm * 1e-3,
                max_travel_m: self.loop_closure.max_travel_mm.map(|v| v * 1e-3),
            },
        }
    }

    /// Builds the controller for a contact of `stiffness_n_per_m`, with errors that name
    /// the scenario key.
    pub fn build(&self, stiffness_n_per_m: f64) -> Result<TrackingController, ControllerSpecError> {
        TrackingController::new(self.tracking_config(), self.normal_law(stiffness_n_per_m)?)
            .map_err(translate)
    }
}

/// How a controller parameter is written in a scenario: its key and the factor from the SI
/// value to the key's unit (`None` for the control period, written as a rate).
fn scenario_key(parameter: &str) -> (String, Option<f64>) {
    let known: &[(&str, &str, f64)] = &[
        ("setpoint_n", "setpoint_kgf", 1.0 / STANDARD_GRAVITY),
        ("search_direction_t", "search_direction", 1.0),
        ("search_direction_t.x", "search_direction[0]", 1.0),
        ("search_direction_t.y", "search_direction[1]", 1.0),
        ("constant_step_m", "constant_step_mm", 1e3),
        ("max_approach_distance_m", "max_approach_distance_mm", 1e3),
        ("max_excursion_m", "max_excursion_mm", 1e3),
        ("approach_smoothing_s", "approach_smoothing_ms", 1e3),
        ("friction.min_speed_m_s", "friction_min_speed_mm_s", 1e3),
        ("friction.forgetting", "friction_forgetting", 1.0),
        (
            "stiffness.loading_speed_m_s",
            "stiffness_loading_speed_mm_s",
            1e3,
        ),
        (
            "stiffness.sure_relative_error",
            "stiffness_sure_relative_error",
            1.0,
        ),
        ("feed.max_speed_m_s", "feed.max_speed_mm_s", 1e3),
        ("feed.smoothing_s", "feed.smoothing_ms", 1e3),
        (
            "loop_closure.arm_distance_m",
            "loop_closure.arm_distance_mm",
            1e3,
        ),
        (
            "loop_closure.close_distance_m",
            "loop_closure.close_distance_mm",
            1e3,
        ),
        (
            "loop_closure.min_travel_m",
            "loop_closure.min_travel_mm",
            1e3,
        ),
        (
            "loop_closure.max_travel_m",
            "loop_closure.max_travel_mm",
            1e3,
        ),
        ("error_universe_n", "fuzzy.error_universe_n", 1.0),
        ("pi.kp", "pi.kp_mm_s_per_n", 1e3),
        ("pi.ki", "pi.ki_mm_s2_per_n", 1e3),
        ("pi.max_speed", "pi.max_speed_mm_s", 1e3),
        ("admittance.mass", "admittance.mass_kg", 1.0),
        ("admittance.damping", "admittance.damping_n_s_per_m", 1.0),
        ("admittance.max_speed", "admittance.max_speed_mm_s", 1e3),
    ];
    if parameter == "period_s" {
        return ("rate_hz".to_owned(), None);
    }
    if let Some((_, key, factor)) = known.iter().find(|(p, _, _)| *p == parameter) {
        return ((*key).to_owned(), Some(*factor));
    }
    // Fuzzy sets are named by their term, possibly with a breakpoint index: `PM`, `ZO[1]`.
    let (term, index) = match parameter.split_once('[') {
        Some((term, rest)) => (term, Some(rest.trim_end_matches(']'))),
        None => (parameter, None),
    };
    let set_key = match term {
        "NB" | "NM" | "ZO" | "PM" | "PB" => Some((format!("fuzzy.{}_n", term.to_lowercase()), 1.0)),
        "S" | "M" | "B" => Some((format!("fuzzy.{}_mm", term.to_lowercase()), 1e3)),
        _ => None,
    };
    match (set_key, index) {
        (Some((key, factor)), Some(i)) => (format!("{key}[{i}]"), Some(factor)),
        (Some((key, factor)), None) => (key, Some(factor)),
        (None, _) => (parameter.to_owned(), Some(1.0)),
    }
}

/// A value turned back into its key's unit, rounded to 12 significant digits: the
/// conversion's last-bit residue (0.9 mm → 0.0009 m → 0.9000000000000001 mm) is not the
/// user's number.
fn in_key_unit(value: f64) -> f64 {
    format!("{value:.11e}").parse().unwrap_or(value)
}

/// Restates a controller error in the scenario's keys and units.
fn translate(error: ConfigError) -> ControllerSpecError {
    let restate = |parameter: &str, message: String| {
        let (key, _) = scenario_key(parameter);
        ControllerSpecError { key, message }
    };
    match &error {
        ConfigError::NonFinite { parameter } => {
            restate(parameter, "must be a finite number".into())
        }
        ConfigError::OutOfRange {
            parameter,
            value,
            expected,
        } => {
            let (key, factor) = scenario_key(parameter);
            let shown = in_key_unit(match factor {
                Some(f) => value * f,
                None => 1.0 / value,
            });
            ControllerSpecError {
                key,
                message: format!("{shown} is out of range ({expected})"),
            }
        }
        ConfigError::OutOfDerivedRange {
            parameter,
            value,
            relation,
            bound,
            what,
            set_by,
        } => {
            let (key, factor) = scenario_key(parameter);
            let (shown, bound) = match factor {
                Some(f) => (in_key_unit(value * f), in_key_unit(bound * f)),
                None => (in_key_unit(1.0 / value), in_key_unit(1.0 / bound)),
            };
            let keys: Vec<String> = set_by
                .iter()
                .map(|p| format!("controller.{}", scenario_key(p).0))
                .collect();
            ControllerSpecError {
                key,
                message: format!(
                    "{shown} must be {} {bound} ({what}, set by {})",
                    relation.words(),
                    keys.join(" and ")
                ),
            }
        }
        ConfigError::UnsortedBreakpoints { set, .. }
        | ConfigError::EmptySupport { set }
        | ConfigError::NegativeStep { set, .. } => {
            let text = error.to_string();
            let message = text
                .split_once(": ")
                .map_or(text.clone(), |(_, m)| m.to_owned());
            restate(set, message)
        }
        ConfigError::Uncovered { .. } => ControllerSpecError {
            key: "fuzzy".to_owned(),
            message: error.to_string(),
        },
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_law_s_name_is_how_a_scenario_writes_it_and_how_the_law_reports_itself() {
        #[derive(Deserialize)]
        struct Written {
            law: LawKind,
        }
        for kind in [
            LawKind::Fuzzy,
            LawKind::Constant,
            LawKind::Pi,
            LawKind::Admittance,
            LawKind::Curvature,
        ] {
            let written: Written = toml::from_str(&format!("law = \"{}\"", kind.name())).unwrap();
            assert_eq!(written.law, kind);
            let spec = ControllerSpec {
                law: kind,
                ..ControllerSpec::default()
            };
            assert_eq!(spec.normal_law(5000.0).unwrap().name(), kind.name());
        }
    }
}
