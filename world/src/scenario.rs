//! Scenario files: TOML read through serde with unknown keys rejected, then validated once.
//!
//! Every error names the file, the key (as a dotted path, e.g. `object[1].distance`) and the
//! problem, so an operator can fix a file without reading code.

use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use crate::model::camera::footprint_side;
use crate::model::cuboids::cuboid_count;
use crate::model::dynamics::{MotionLimits, GRAVITY};
use crate::model::geometry::{Aabb, Vec3};

/// A face of an axis-aligned object, named by its outward normal.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Deserialize, Serialize)]
pub enum Face {
    #[serde(rename = "-x")]
    MinusX,
    #[serde(rename = "+x")]
    PlusX,
    #[serde(rename = "-y")]
    MinusY,
    #[serde(rename = "+y")]
    PlusY,
    #[serde(rename = "-z")]
    MinusZ,
    #[serde(rename = "+z")]
    PlusZ,
}

impl Face {
    pub const ALL: [Face; 6] = [Face::MinusX, Face::PlusX, Face::MinusY, Face::PlusY, Face::MinusZ, Face::PlusZ];

    /// Axis of the outward normal (0 = x, 1 = y, 2 = z).
    pub fn axis(self) -> usize {
        match self {
            Face::MinusX | Face::PlusX => 0,
            Face::MinusY | Face::PlusY => 1,
            Face::MinusZ | Face::PlusZ => 2,
        }
    }

    /// Sign of the outward normal along its axis.
    pub fn sign(self) -> f64 {
        match self {
            Face::PlusX | Face::PlusY | Face::PlusZ => 1.0,
            _ => -1.0,
        }
    }

    pub fn name(self) -> &'static str {
        match self {
            Face::MinusX => "-x",
            Face::PlusX => "+x",
            Face::MinusY => "-y",
            Face::PlusY => "+y",
            Face::MinusZ => "-z",
            Face::PlusZ => "+z",
        }
    }
}

/// How search cuboids are sized (see `docs/formulation.md`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Deserialize, Serialize, Default)]
#[cfg_attr(feature = "clap", derive(clap::ValueEnum))]
#[serde(rename_all = "lowercase")]
pub enum CuboidMode {
    /// Cuboid spans its cell laterally, as drawn in the paper's Fig. "tiles".
    Paper,
    /// Cuboid shrunk so that any position inside it images the whole cell.
    #[default]
    Guaranteed,
}

impl CuboidMode {
    pub fn parse(text: &str) -> Result<Self, String> {
        match text {
            "paper" => Ok(CuboidMode::Paper),
            "guaranteed" => Ok(CuboidMode::Guaranteed),
            other => Err(format!("--cuboids: expected paper or guaranteed, got {other:?}")),
        }
    }
}

#[derive(Clone, Debug, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct AgentConfig {
    /// Sampling interval `dT` [s].
    pub dt: f64,
    /// Mass `m` [kg].
    pub mass: f64,
    /// Air resistance `eta` (0 <= eta < 1).
    pub drag: f64,
    /// Per-axis force limit [N].
    pub u_max: f64,
    /// Per-axis speed limit [m/s].
    pub v_max: f64,
    /// Start position [m].
    pub start: Vec3,
    /// Start velocity [m/s].
    #[serde(default)]
    pub start_velocity: Vec3,
    /// Clearance kept from every obstacle and object box [m].
    #[serde(default = "default_safety_margin")]
    pub safety_margin: f64,
    /// A multicopter's limits on top of the per-axis `v_max` / `u_max` (not in the paper; absent:
    /// not limited). Largest horizontal speed, a norm over x and y [m/s].
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub horizontal_speed_max: Option<f64>,
    /// Largest climb rate [m/s].
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub climb_speed_max: Option<f64>,
    /// Largest sink rate, positive [m/s].
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub sink_speed_max: Option<f64>,
    /// Largest tilt [deg], in (0, 90): the horizontal force is at most `m g tan(tilt)`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub tilt_max_deg: Option<f64>,
    /// Largest horizontal acceleration `|u_xy| / m` [m/s^2] (with a tilt: the tighter of the two).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub horizontal_accel_max: Option<f64>,
}

impl AgentConfig {
    /// The multicopter limits this `[agent]` states (the tilt as its acceleration `g tan(tilt)`,
    /// the tighter of it and `horizontal_accel_max`).
    pub fn motion_limits(&self) -> MotionLimits {
        let tilt = self.tilt_max_deg.map(tilt_accel);
        let accel = match (tilt, self.horizontal_accel_max) {
            (Some(a), Some(b)) => Some(a.min(b)),
            (a, b) => a.or(b),
        };
        MotionLimits {
            horizontal_speed: self.horizontal_speed_max,
            climb_speed: self.climb_speed_max,
            sink_speed: self.sink_speed_max,
            horizontal_accel: accel,
        }
    }
}

/// Horizontal acceleration of a tilt [m/s^2]: `g tan(tilt)` (the thrust holds the weight).
pub fn tilt_accel(tilt_deg: f64) -> f64 {
    GRAVITY * tilt_deg.to_radians().tan()
}

fn default_safety_margin() -> f64 {
    1.0
}

#[derive(Clone, Debug, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct CameraConfig {
    /// Field-of-view angle `varphi` [deg], equal horizontally and vertically.
    pub fov_deg: f64,
}

#[derive(Clone, Debug, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct SearchConfig {
    /// MPC horizon `T` [steps].
    pub horizon: usize,
    /// Objective weights `(a, b, c)` of (mission_objective).
    pub weights: [f64; 3],
    /// Search steps before the mission is declared incomplete.
    pub max_steps: usize,
    /// Cuboid sizing mode.
    #[serde(default)]
    pub cuboid_mode: CuboidMode,
    /// Depth of each search cuboid along the face normal [m].
    #[serde(default = "default_cuboid_depth")]
    pub cuboid_depth: f64,
    /// HiGHS time limit per P2 solve [s].
    #[serde(default = "default_search_time_limit")]
    pub time_limit_s: f64,
}

fn default_cuboid_depth() -> f64 {
    2.0
}
fn default_search_time_limit() -> f64 {
    2.0
}

#[derive(Clone, Debug, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct AssessmentConfig {
    /// P1 horizon `T` [steps].
    pub horizon: usize,
    /// Waypoints; default one above each object's top centre (at its search distance).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub waypoints: Option<Vec<Vec3>>,
    /// HiGHS time limit for the P1 solve [s].
    #[serde(default = "default_assessment_time_limit")]
    pub time_limit_s: f64,
    /// Relative MIP gap at which P1 stops.
    #[serde(default = "default_assessment_gap")]
    pub mip_rel_gap: f64,
}

fn default_assessment_time_limit() -> f64 {
    120.0
}
fn default_assessment_gap() -> f64 {
    0.01
}

#[derive(Clone, Debug, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct BoundsConfig {
    pub min: Vec3,
    pub max: Vec3,
}

#[derive(Clone, Debug, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct ObjectConfig {
    pub min: Vec3,
    pub max: Vec3,
    /// Camera distance `d` from each searched face [m].
    pub distance: f64,
    /// Faces to search.
    pub faces: Vec<Face>,
}

#[derive(Clone, Debug, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct ObstacleConfig {
    pub min: Vec3,
    pub max: Vec3,
}

/// The file as written.
#[derive(Clone, Debug, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct ScenarioFile {
    pub name: String,
    pub agent: AgentConfig,
    pub camera: CameraConfig,
    pub search: SearchConfig,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub assessment: Option<AssessmentConfig>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub bounds: Option<BoundsConfig>,
    #[serde(default, rename = "object", skip_serializing_if = "Vec::is_empty")]
    pub objects: Vec<ObjectConfig>,
    #[serde(default, rename = "obstacle", skip_serializing_if = "Vec::is_empty")]
    pub obstacles: Vec<ObstacleConfig>,
}

/// An object of interest after validation.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct ObjectOfInterest {
    pub bounds: Aabb,
    pub distance: f64,
    pub faces: Vec<Face>,
}

/// A validated scenario.
#[derive(Clone, Debug, Serialize)]
pub struct Scenario {
    pub name: String,
    pub source: PathBuf,
    pub agent: AgentConfig,
    pub camera: CameraConfig,
    pub search: SearchConfig,
    pub assessment: Option<AssessmentConfig>,
    /// Surveillance area; the ground `z >= 0` always applies, the rest only when given.
    pub bounds: Aabb,
    pub objects: Vec<ObjectOfInterest>,
    pub obstacles: Vec<Aabb>,
}

/// Limits that keep every map inside the wire format of the `interfaces` crate.
pub const MAX_OBJECTS: usize = interfaces::MAX_OBJECTS;
pub const MAX_OBSTACLES: usize = interfaces::MAX_OBSTACLES;
pub const MAX_HORIZON: usize = interfaces::MAX_HORIZON;
/// Search cuboids a scenario may need in all. Far above the largest world benchmarked within the
/// deadline (150), so it refuses only what no flight could search: a distance typed in the wrong
/// unit gives millions, which would otherwise stall the planner while it makes them.
pub const MAX_SEARCH_CUBOIDS: usize = 2000;

/// Objects that would need more than [`MAX_SEARCH_CUBOIDS`] search cuboids: names the object that
/// needs the most (the first of them when several tie).
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[error(
    "{distance} m gives a {footprint:.3} m camera footprint (camera.fov_deg {fov_deg}), so this object needs {count} search cuboids and all objects {total}; at most {MAX_SEARCH_CUBOIDS} can be searched (a larger distance or field of view needs fewer)"
)]
pub struct TooManySearchCuboids {
    /// Index of the object that needs the most.
    pub object: usize,
    pub distance: f64,
    pub fov_deg: f64,
    pub footprint: f64,
    pub count: usize,
    pub total: usize,
}

/// The bound of [`MAX_SEARCH_CUBOIDS`], for a scenario file and for a map from the wire alike.
/// Counted in guaranteed mode, the larger of the two (`--cuboids` can choose either).
pub fn check_search_cuboids(objects: &[ObjectOfInterest], fov_deg: f64) -> Result<(), TooManySearchCuboids> {
    let counts: Vec<usize> = objects.iter().map(|o| cuboid_count(o, fov_deg, CuboidMode::Guaranteed)).collect();
    let total = counts.iter().copied().fold(0, usize::saturating_add);
    if total <= MAX_SEARCH_CUBOIDS {
        return Ok(());
    }
    // The first of the largest: `max_by_key` would name the last.
    let (object, count) = counts.iter().copied().enumerate().fold((0, 0), |best, (i, n)| if n > best.1 { (i, n) } else { best });
    let distance = objects[object].distance;
    Err(TooManySearchCuboids { object, distance, fov_deg, footprint: footprint_side(distance, fov_deg), count, total })
}

/// A scenario file that cannot be used: names the file, the key and the problem.
#[derive(Debug, thiserror::Error)]
#[error("{file}: {key}: {problem}")]
pub struct ScenarioError {
    pub file: String,
    pub key: String,
    pub problem: String,
}

impl Scenario {
    pub fn load(path: &Path) -> Result<Self, ScenarioError> {
        let text = std::fs::read_to_string(path).map_err(|e| ScenarioError {
            file: path.display().to_string(),
            key: "(file)".into(),
            problem: format!("cannot read: {e}"),
        })?;
        Self::parse(&text, path)
    }

    pub fn parse(text: &str, path: &Path) -> Result<Self, ScenarioError> {
        let file = path.display().to_string();
        let de = toml::Deserializer::parse(text).map_err(|e| ScenarioError {
            file: file.clone(),
            key: "(syntax)".into(),
            problem: one_line(&e.to_string()),
        })?;
        let raw: ScenarioFile = serde_path_to_error::deserialize(de).map_err(|e| {
            let key = e.path().to_string();
            let inner = one_line(&e.into_inner().to_string());
            ScenarioError { file: file.clone(), key: if key == "." { "(top level)".into() } else { key }, problem: inner }
        })?;
        validate(raw, path)
    }
}

fn one_line(s: &str) -> String {
    // toml's messages span several lines with a source excerpt; keep the message itself.
    let lines: Vec<&str> = s.lines().map(str::trim).filter(|l| !l.is_empty()).collect();
    let msg = lines.iter().rev().find(|l| !l.starts_with('|') && !l.contains(" | ") && !l.starts_with("TOML parse error"));
    let at = lines.first().filter(|l| l.starts_with("TOML parse error")).map(|l| l.trim_start_matches("TOML parse error ").to_string());
    match (msg, at) {
        (Some(m), Some(a)) => format!("{m} ({a})"),
        (Some(m), None) => m.to_string(),
        _ => s.replace('\n', " "),
    }
}

struct Checker {
    file: String,
}

impl Checker {
    fn fail(&self, key: impl Into<String>, problem: impl Into<String>) -> ScenarioError {
        ScenarioError { file: self.file.clone(), key: key.into(), problem: problem.into() }
    }

    fn finite(&self, key: &str, v: f64) -> Result<f64, ScenarioError> {
        if v.is_finite() {
            Ok(v)
        } else {
            Err(self.fail(key, format!("must be a finite number, got {v}")))
        }
    }

    fn positive(&self, key: &str, v: f64) -> Result<f64, ScenarioError> {
        self.finite(key, v)?;
        if v > 0.0 {
            Ok(v)
        } else {
            Err(self.fail(key, format!("must be > 0, got {v}")))
        }
    }

    fn vec3(&self, key: &str, v: &Vec3) -> Result<(), ScenarioError> {
        for (k, c) in v.iter().enumerate() {
            self.finite(&format!("{key}[{k}]"), *c)?;
        }
        Ok(())
    }

    fn aabb(&self, key: &str, min: &Vec3, max: &Vec3) -> Result<Aabb, ScenarioError> {
        self.vec3(&format!("{key}.min"), min)?;
        self.vec3(&format!("{key}.max"), max)?;
        for k in 0..3 {
            if min[k] >= max[k] {
                return Err(
                    self.fail(format!("{key}.min[{k}]"), format!("min must be < max on every axis, got min {} >= max {}", min[k], max[k]))
                );
            }
        }
        Ok(Aabb::new(*min, *max))
    }
}

fn validate(raw: ScenarioFile, path: &Path) -> Result<Scenario, ScenarioError> {
    let c = Checker { file: path.display().to_string() };
    if raw.name.trim().is_empty() {
        return Err(c.fail("name", "must not be empty"));
    }
    let a = &raw.agent;
    c.positive("agent.dt", a.dt)?;
    c.positive("agent.mass", a.mass)?;
    c.finite("agent.drag", a.drag)?;
    if !(0.0..1.0).contains(&a.drag) {
        return Err(c.fail("agent.drag", format!("must be in [0, 1), got {}", a.drag)));
    }
    c.positive("agent.u_max", a.u_max)?;
    c.positive("agent.v_max", a.v_max)?;
    c.vec3("agent.start", &a.start)?;
    c.vec3("agent.start_velocity", &a.start_velocity)?;
    c.finite("agent.safety_margin", a.safety_margin)?;
    if a.safety_margin < 0.0 {
        return Err(c.fail("agent.safety_margin", format!("must be >= 0, got {}", a.safety_margin)));
    }
    if let Some(k) = (0..3).find(|&k| a.start_velocity[k].abs() > a.v_max) {
        return Err(c.fail(format!("agent.start_velocity[{k}]"), format!("exceeds v_max {}: {}", a.v_max, a.start_velocity[k])));
    }
    for (key, v) in [
        ("agent.horizontal_speed_max", a.horizontal_speed_max),
        ("agent.climb_speed_max", a.climb_speed_max),
        ("agent.sink_speed_max", a.sink_speed_max),
        ("agent.horizontal_accel_max", a.horizontal_accel_max),
    ] {
        if let Some(v) = v {
            c.positive(key, v)?;
        }
    }
    if let Some(t) = a.tilt_max_deg {
        c.finite("agent.tilt_max_deg", t)?;
        if !(t > 0.0 && t < 90.0) {
            return Err(c.fail("agent.tilt_max_deg", format!("must be in (0, 90) degrees, got {t}")));
        }
    }
    let [vx, vy, vz] = a.start_velocity;
    if let Some(h) = a.horizontal_speed_max.filter(|h| vx.hypot(vy) > *h) {
        return Err(c.fail("agent.start_velocity", format!("horizontal speed {} exceeds horizontal_speed_max {h}", vx.hypot(vy))));
    }
    if let Some(up) = a.climb_speed_max.filter(|up| vz > *up) {
        return Err(c.fail("agent.start_velocity[2]", format!("climbs at {vz}, more than climb_speed_max {up}")));
    }
    if let Some(dn) = a.sink_speed_max.filter(|dn| -vz > *dn) {
        return Err(c.fail("agent.start_velocity[2]", format!("sinks at {}, more than sink_speed_max {dn}", -vz)));
    }
    let fov = c.positive("camera.fov_deg", raw.camera.fov_deg)?;
    if fov >= 180.0 {
        return Err(c.fail("camera.fov_deg", format!("must be < 180, got {fov}")));
    }
    let s = &raw.search;
    if s.horizon == 0 || s.horizon > MAX_HORIZON {
        return Err(c.fail("search.horizon", format!("must be in 1..={MAX_HORIZON}, got {}", s.horizon)));
    }
    for (k, w) in s.weights.iter().enumerate() {
        c.finite(&format!("search.weights[{k}]"), *w)?;
        if *w < 0.0 {
            return Err(c.fail(format!("search.weights[{k}]"), format!("must be >= 0, got {w}")));
        }
    }
    if s.max_steps == 0 {
        return Err(c.fail("search.max_steps", "must be >= 1, got 0"));
    }
    c.positive("search.cuboid_depth", s.cuboid_depth)?;
    c.positive("search.time_limit_s", s.time_limit_s)?;
    if let Some(asm) = &raw.assessment {
        if asm.horizon == 0 {
            return Err(c.fail("assessment.horizon", "must be >= 1, got 0"));
        }
        c.positive("assessment.time_limit_s", asm.time_limit_s)?;
        c.finite("assessment.mip_rel_gap", asm.mip_rel_gap)?;
        if let Some(wps) = &asm.waypoints {
            for (i, w) in wps.iter().enumerate() {
                c.vec3(&format!("assessment.waypoints[{i}]"), w)?;
            }
            if wps.is_empty() {
                return Err(c.fail("assessment.waypoints", "must list at least one waypoint (or be left out)"));
            }
        } else if raw.objects.is_empty() {
            return Err(c.fail("assessment.waypoints", "no waypoints given and no objects to derive them from"));
        }
    }
    let bounds = match &raw.bounds {
        Some(b) => {
            let bb = c.aabb("bounds", &b.min, &b.max)?;
            if bb.min[2] < 0.0 {
                return Err(c.fail("bounds.min[2]", format!("must be >= 0 (the ground), got {}", bb.min[2])));
            }
            bb
        }
        None => Aabb::new([f64::NEG_INFINITY, f64::NEG_INFINITY, 0.0], [f64::INFINITY; 3]),
    };
    if raw.objects.len() > MAX_OBJECTS {
        return Err(c.fail("object", format!("at most {MAX_OBJECTS} objects fit the map sample, got {}", raw.objects.len())));
    }
    if raw.obstacles.len() > MAX_OBSTACLES {
        return Err(c.fail("obstacle", format!("at most {MAX_OBSTACLES} obstacles fit the map sample, got {}", raw.obstacles.len())));
    }
    let mut objects = Vec::new();
    for (i, o) in raw.objects.iter().enumerate() {
        let key = format!("object[{i}]");
        let bb = c.aabb(&key, &o.min, &o.max)?;
        c.positive(&format!("{key}.distance"), o.distance)?;
        let mut faces = o.faces.clone();
        let before = faces.len();
        faces.sort_by_key(|f| f.name());
        faces.dedup();
        if faces.len() != before {
            return Err(c.fail(format!("{key}.faces"), "lists a face twice"));
        }
        objects.push(ObjectOfInterest { bounds: bb, distance: o.distance, faces: o.faces.clone() });
    }
    if let Err(e) = check_search_cuboids(&objects, fov) {
        return Err(c.fail(format!("object[{}].distance", e.object), e.to_string()));
    }
    let mut obstacles = Vec::new();
    for (i, o) in raw.obstacles.iter().enumerate() {
        obstacles.push(c.aabb(&format!("obstacle[{i}]"), &o.min, &o.max)?);
    }
    if !bounds.contains(&a.start, 0.0) {
        return Err(c.fail("agent.start", format!("{:?} is outside the surveillance bounds (or below the ground)", a.start)));
    }
    let margin = a.safety_margin;
    for (i, o) in obstacles.iter().enumerate() {
        if o.inflated(margin).contains(&a.start, 0.0) {
            return Err(c.fail("agent.start", format!("{:?} is inside obstacle[{i}] (grown by the safety margin {margin} m)", a.start)));
        }
    }
    for (i, o) in objects.iter().enumerate() {
        if o.bounds.inflated(margin).contains(&a.start, 0.0) {
            return Err(c.fail("agent.start", format!("{:?} is inside object[{i}] (grown by the safety margin {margin} m)", a.start)));
        }
    }
    Ok(Scenario {
        name: raw.name,
        source: path.to_path_buf(),
        agent: raw.agent,
        camera: raw.camera,
        search: raw.search,
        assessment: raw.assessment,
        bounds,
        objects,
        obstacles,
    })
}

impl Scenario {
    /// This scenario flying `limits` (written into its `[agent]`; see [`crate::limits`]).
    pub fn with_limits(&self, limits: &crate::limits::LimitsInForce) -> Self {
        let mut s = self.clone();
        limits.apply_to(&mut s.agent);
        s
    }

    pub fn agent_model(&self) -> crate::model::dynamics::AgentModel {
        let a = &self.agent;
        crate::model::dynamics::AgentModel::new(a.dt, a.mass, a.drag, a.v_max, a.u_max).with_limits(a.motion_limits())
    }

    /// Every box the agent must avoid: obstacles and the objects of interest themselves.
    pub fn keep_out_boxes(&self) -> Vec<Aabb> {
        self.obstacles.iter().copied().chain(self.objects.iter().map(|o| o.bounds)).collect()
    }

    /// P1 waypoints: as given, else one above each object's top centre at its search distance.
    pub fn assessment_waypoints(&self) -> Vec<Vec3> {
        match self.assessment.as_ref().and_then(|a| a.waypoints.clone()) {
            Some(w) => w,
            None => self
                .objects
                .iter()
                .map(|o| {
                    let c = o.bounds.centre();
                    [c[0], c[1], o.bounds.max[2] + o.distance]
                })
                .collect(),
        }
    }
}
