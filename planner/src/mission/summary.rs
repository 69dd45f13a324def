//! The mission summary, computed once from the flown path on the ground truth, for `planner
//! simulate` and `planner launch` alike: coverage, clearance with the first contact, the status
//! and its reasons. The status cannot hide a contact: any clearance below 0 is `collision`.
//!
//! `coverage` is the camera's ([`world::coverage`]): the flown path sampled at 10 Hz, the gimbal on
//! the face whose zone holds the UAV, occlusion checked. `cuboid_coverage` keeps the older measure
//! (footprints of flown steps inside cuboids, no occlusion) so the two can be compared.

use runtime::run_report::P1Summary;
use serde::Serialize;

use super::box_label;
use super::credit::credited_on;
use crate::search::Formulation;
use world::coverage::{camera_coverage, sample_path, CameraCoverage, CoverageSettings, FaceCoverage, FaceGrid};
use world::limits::LimitsInForce;
use world::model::cuboids::{coverage, visible_cuboids, CuboidAdjustment, SearchCuboid};
use world::model::geometry::{Aabb, Vec3};
use world::scenario::Scenario;

#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum MissionStatus {
    /// Every cuboid credited on the ground truth (its cell imaged, or under `--credit cuboid` entered), and no contact.
    Complete,
    /// No contact, but cuboids left (the reason says which and why).
    Incomplete,
    /// The flown path touched or crossed an obstacle or object (`first_contact` says where).
    Collision,
    /// The run stopped before the mission ended (a process died, a timeout, Ctrl-C).
    Aborted,
}

impl MissionStatus {
    pub fn as_str(self) -> &'static str {
        match self {
            MissionStatus::Complete => "complete",
            MissionStatus::Incomplete => "incomplete",
            MissionStatus::Collision => "collision",
            MissionStatus::Aborted => "aborted",
        }
    }
}

#[derive(Clone, Copy, Debug, Serialize, Default)]
pub struct Percentiles {
    pub p50: f64,
    pub p99: f64,
    pub max: f64,
}

impl Percentiles {
    pub fn of(values: &[f64]) -> Self {
        if values.is_empty() {
            return Self::default();
        }
        let mut v = values.to_vec();
        v.sort_by(f64::total_cmp);
        Self { p50: percentile(&v, 0.5), p99: percentile(&v, 0.99), max: *v.last().unwrap_or(&0.0) }
    }
}

pub use runtime::percentile;

#[derive(Clone, Copy, Debug, Serialize, Default)]
pub struct BinaryStats {
    pub max: usize,
    pub mean: f64,
}

impl BinaryStats {
    pub fn of(values: &[usize]) -> Self {
        let max = values.iter().copied().max().unwrap_or(0);
        let mean = if values.is_empty() { 0.0 } else { values.iter().sum::<usize>() as f64 / values.len() as f64 };
        Self { max, mean }
    }
}

#[derive(Clone, Debug, Serialize)]
pub struct UnreachableCuboid {
    pub cuboid: usize,
    pub object: usize,
    pub face: &'static str,
    pub reason: String,
}

/// The P1 section of the summary from the mission's record (`None` before a first P1 plan).
pub fn p1_summary(core: &super::MissionCore) -> Option<P1Summary> {
    let a = core.record.p1_first.as_ref()?;
    Some(P1Summary {
        status: a.status.into(),
        visit_times: a.visit_times.clone(),
        visit_l1_m: a.visit_l1.clone(),
        objective: a.objective,
        mip_gap: a.mip_gap,
        solve_ms: a.solve_ms,
        nodes: a.nodes,
        binaries: a.binaries,
        solves: core.record.p1_solves,
        replans: core.record.p1_replans,
        rejected: core.record.p1_rejected.clone(),
    })
}

/// Where the flown path first touched a box.
#[derive(Clone, Debug, Serialize, PartialEq)]
pub struct Contact {
    /// Flight time of the contact from the first flown step [s].
    pub time_s: f64,
    /// The step whose segment made it (1-based: the segment into position `step`).
    pub step: usize,
    pub position: Vec3,
    /// The box, by kind and corners.
    pub keep_out: String,
    /// Deepest penetration of that box along the whole path [m].
    pub depth_m: f64,
}

/// The summary JSON (the pipeline adds its timing beside it).
#[derive(Clone, Debug, Serialize)]
pub struct Summary {
    pub scenario: String,
    pub status: MissionStatus,
    pub reason: Option<String>,
    pub formulation: Formulation,
    pub cuboid_mode: world::scenario::CuboidMode,
    pub prune: bool,
    pub warm_start: bool,
    pub assessment_steps: usize,
    pub search_steps: usize,
    pub cuboids_total: usize,
    /// Cuboids of the ground truth credited on the flown path (by `credit`'s rule).
    pub cuboids_visited: usize,
    /// Per cuboid of the ground truth: credited on the flown path.
    #[serde(skip)]
    pub cuboid_visited: Vec<bool>,
    /// What earned a cuboid its visit (`footprint`: its cell imaged; `cuboid`: a position inside).
    pub credit: super::credit::Credit,
    /// Flown steps (every phase) until every imageable face point was imaged; `None`: never.
    pub steps_to_full_coverage: Option<usize>,
    /// Share of all searched face area the camera imaged along the flown path, at the resolution
    /// band around `d` and with a clear line of sight (`world::coverage`).
    pub coverage: f64,
    /// Share of the imageable face area imaged (all area less `occluded_fraction`).
    pub imageable_coverage: f64,
    /// Share of the searched face area that no admissible camera position can image.
    pub occluded_fraction: f64,
    /// The older measure: footprints of flown search steps lying inside a cuboid of the face, the
    /// camera square to it, no occlusion (`model::cuboids::coverage`).
    pub cuboid_coverage: f64,
    /// `coverage` per face, with the boxes that hide any occluded area.
    pub coverage_per_face: Vec<FaceCoverage>,
    /// Face area no position can image, with the box that hides it ("object[0] -x: 444.0 m^2
    /// hidden by obstacle[0] [...]").
    pub unimageable: Vec<String>,
    /// Cuboids of the ground truth moved or dropped because their cell was hidden from them.
    pub cuboid_adjustments: Vec<CuboidAdjustment>,
    /// Face grid and camera-sample sizes behind `coverage`.
    pub coverage_settings: CoverageSettings,
    /// The rasterised faces (imaged / not / occluded), for the face-coverage picture.
    #[serde(skip)]
    pub face_grids: Vec<FaceGrid>,
    /// Minimum distance of the flown polyline to any obstacle or object box [m] (< 0: contact).
    pub min_clearance_m: f64,
    /// The first contact, whenever `min_clearance_m < 0`.
    pub first_contact: Option<Contact>,
    /// Search ticks: guidance + model build + solve wall time [ms].
    pub tick_ms: Percentiles,
    pub binaries: BinaryStats,
    pub fallbacks: usize,
    pub warm_start_accepted: usize,
    /// Largest bound on the objective error of the linearised squares over all ticks.
    pub objective_error_bound: f64,
    pub assessment: Option<P1Summary>,
    /// Cuboids that could not be searched, each with the reason.
    pub unreachable: Vec<UnreachableCuboid>,
    /// The motion limits the planner flew, each with its source (`scenario`, `vehicle`,
    /// `assumed`, `paper_per_axis`; docs/formulation.md, "Multicopter limits").
    pub limits: LimitsInForce,
}

impl Summary {
    /// The one-line result that `simulate` and `launch` both print after `[done]`: status, steps,
    /// cuboids, coverage, clearance, and whatever qualifies them (face area no position can
    /// image, the first contact, the reason), so a `complete` never reads better than it is.
    pub fn headline(&self) -> String {
        let mut line = format!(
            "{}: {} after {} assessment + {} search steps, {}/{} cuboids, coverage {:.4}",
            self.scenario,
            self.status.as_str(),
            self.assessment_steps,
            self.search_steps,
            self.cuboids_visited,
            self.cuboids_total,
            self.coverage
        );
        if self.occluded_fraction > 0.0 {
            line += &format!(
                " ({:.1} % of the face area hidden from every position, {} face(s) in unimageable; imaged {:.4} of the rest)",
                100.0 * self.occluded_fraction,
                self.unimageable.len(),
                self.imageable_coverage
            );
        }
        line += &format!(", min clearance {:.2} m", self.min_clearance_m);
        if let Some(c) = &self.first_contact {
            line += &format!(" (first contact at step {}, {:.2} m deep in {})", c.step, c.depth_m, c.keep_out);
        }
        if let Some(r) = &self.reason {
            line += &format!("; {r}");
        }
        line
    }
}

/// The flown path: the start, then one position per step with its phase.
#[derive(Clone, Debug, Default)]
pub struct FlownPath {
    pub dt: f64,
    pub start: Vec3,
    pub positions: Vec<Vec3>,
    /// Per position: it was reached by a search step (else assessment or hold).
    pub search: Vec<bool>,
}

/// What the planner side knows, for the summary.
#[derive(Clone, Debug, Default)]
pub struct PlannerFacts {
    pub assessment_steps: usize,
    pub search_steps: usize,
    pub tick_ms: Vec<f64>,
    pub binaries: Vec<usize>,
    pub fallbacks: usize,
    pub warm_start_accepted: usize,
    pub objective_error_bound: f64,
    pub assessment: Option<P1Summary>,
    /// On the scenario's cuboids.
    pub unreachable: Vec<UnreachableCuboid>,
    /// How the planner ended ("complete", "max_steps", "unreachable", "error: ...", ...).
    pub end: String,
    /// More to say when incomplete (solver trouble).
    pub notes: Vec<String>,
    /// Cuboids on the planner's last map (fewer than the ground truth's: objects never revealed).
    pub map_cuboids: Option<usize>,
    /// The limits the planner flew (`None`: the scenario's, [`LimitsInForce::of_scenario`]).
    pub limits: Option<LimitsInForce>,
}

/// The summary of a mission flown on `scn` (the ground truth) with `cuboids` (its search cuboids).
pub fn summarize(
    scn: &Scenario,
    options: &super::PlannerOptions,
    cuboids: &[SearchCuboid],
    path: &FlownPath,
    facts: &PlannerFacts,
    abort: Option<&str>,
) -> Summary {
    let mut imaged: Vec<Vec3> = Vec::new();
    let mut prev = path.start;
    for (p, search) in path.positions.iter().zip(&path.search) {
        if *search {
            if imaged.is_empty() {
                imaged.push(prev);
            }
            imaged.push(*p);
        }
        prev = *p;
    }
    let cuboid_coverage = if imaged.is_empty() { 0.0 } else { coverage(&scn.objects, cuboids, scn.camera.fov_deg, &imaged).fraction };
    let camera = flown_camera_coverage(scn, path);
    // `V(n)` on the ground truth by the planner's own rule: `complete` means every cell imaged
    // under footprint credit (the camera coverage's grids), every cuboid entered under the paper's.
    let visited = credited_on(options.credit, cuboids, &camera.grids, visited_on(cuboids, path));
    let per_step = ((path.dt * camera.settings.sample_hz) - 1e-9).ceil().max(1.0) as usize;
    let steps_to_full_coverage = camera.full_at_sample.map(|s| s.div_ceil(per_step));
    let unimageable = camera
        .per_face
        .iter()
        .flat_map(|f| f.hidden_by.iter().map(move |(by, area)| format!("object[{}] {}: {area:.1} m^2 hidden by {by}", f.object, f.face)))
        .collect();
    let (_, cuboid_adjustments) = visible_cuboids(scn, options.cuboid_mode(scn));
    let boxes = labelled_boxes(scn);
    let (clearance, first_contact) = clearance_and_contact(path, &boxes);
    let seen = visited.iter().filter(|v| **v).count();
    let all = seen == cuboids.len();
    let unreachable_note = || {
        if facts.unreachable.is_empty() {
            String::new()
        } else {
            let list: Vec<String> =
                facts.unreachable.iter().map(|u| format!("cuboid {} (object[{}] {}): {}", u.cuboid, u.object, u.face, u.reason)).collect();
            format!("; {} unreachable: {}", facts.unreachable.len(), list.join("; "))
        }
    };
    let unrevealed = facts
        .map_cuboids
        .filter(|n| *n < cuboids.len())
        .map(|n| format!("; {} cuboids belong to objects the map never revealed (the planner's map has {n})", cuboids.len() - n))
        .unwrap_or_default();
    let incomplete_reason = || {
        format!(
            "{seen} of {} cuboids visited (planner: {}){}{unrevealed}{}",
            cuboids.len(),
            facts.end,
            unreachable_note(),
            facts.notes.iter().map(|n| format!("; {n}")).collect::<String>()
        )
    };
    let (status, reason) = match (&first_contact, abort) {
        (Some(c), abort) => (
            MissionStatus::Collision,
            Some(format!(
                "contact with {} at t = {:.0} s (step {}), {:.2} m deep{}",
                c.keep_out,
                c.time_s,
                c.step,
                c.depth_m,
                abort.map(|a| format!("; the run was also aborted: {a}")).unwrap_or_default()
            )),
        ),
        (None, Some(a)) => (MissionStatus::Aborted, Some(format!("{a}; so far {}", incomplete_reason()))),
        (None, None) if all => (MissionStatus::Complete, None),
        (None, None) => (MissionStatus::Incomplete, Some(incomplete_reason())),
    };
    Summary {
        scenario: scn.name.clone(),
        status,
        reason,
        formulation: options.formulation,
        cuboid_mode: options.cuboid_mode(scn),
        prune: options.prune,
        warm_start: options.warm_start,
        assessment_steps: facts.assessment_steps,
        search_steps: facts.search_steps,
        cuboids_total: cuboids.len(),
        cuboids_visited: seen,
        cuboid_visited: visited,
        credit: options.credit,
        steps_to_full_coverage,
        coverage: camera.fraction,
        imageable_coverage: camera.imageable_fraction,
        occluded_fraction: camera.occluded_fraction,
        cuboid_coverage,
        coverage_per_face: camera.per_face,
        unimageable,
        cuboid_adjustments,
        coverage_settings: camera.settings,
        face_grids: camera.grids,
        min_clearance_m: clearance,
        first_contact,
        tick_ms: Percentiles::of(&facts.tick_ms),
        binaries: BinaryStats::of(&facts.binaries),
        fallbacks: facts.fallbacks,
        warm_start_accepted: facts.warm_start_accepted,
        objective_error_bound: facts.objective_error_bound,
        assessment: facts.assessment.clone(),
        unreachable: facts.unreachable.clone(),
        limits: facts.limits.clone().unwrap_or_else(|| LimitsInForce::of_scenario(&scn.agent)),
    }
}

/// The reason-line note for refused maps, worded once for `simulate` and the pipeline.
pub fn refused_maps_note(count: u64, latest: &str) -> String {
    format!("{count} map sample(s) refused (latest: {latest})")
}

/// The camera coverage of the whole flown path (every phase: the camera images whatever it flies
/// past), on the ground truth, the path sampled at [`CoverageSettings::sample_hz`].
pub fn flown_camera_coverage(scn: &Scenario, path: &FlownPath) -> CameraCoverage {
    let settings = CoverageSettings::default();
    let samples = sample_path(&path.start, &path.positions, path.dt, settings.sample_hz);
    camera_coverage(scn, &samples, &settings)
}

/// Per cuboid: a position of the flown search phase lies inside it (`V(n)` on the ground truth).
pub(crate) fn visited_on(cuboids: &[SearchCuboid], path: &FlownPath) -> Vec<bool> {
    let mut visited = vec![false; cuboids.len()];
    for (p, _) in path.positions.iter().zip(&path.search).filter(|(_, s)| **s) {
        for (c, v) in cuboids.iter().zip(visited.iter_mut()) {
            *v |= c.bounds.contains(p, 1e-9);
        }
    }
    visited
}

/// The running count of credited cuboids after each position of `path`, by the same rule as the
/// summary's `cuboids_visited` (so the trajectory CSV's last row and the summary agree): with
/// [`Credit::Footprint`] the cells the camera has imaged so far along the whole path, sampled as
/// the camera coverage samples it; with [`Credit::Cuboid`] the cuboids a search position entered.
pub fn visited_per_step(credit: super::credit::Credit, scn: &Scenario, cuboids: &[SearchCuboid], path: &FlownPath) -> Vec<usize> {
    let mut seen = vec![false; cuboids.len()];
    let mut counts = Vec::with_capacity(path.positions.len());
    match credit {
        super::credit::Credit::Cuboid => {
            for (p, search) in path.positions.iter().zip(&path.search) {
                if *search {
                    for (c, v) in cuboids.iter().zip(seen.iter_mut()) {
                        *v |= c.bounds.contains(p, 1e-9);
                    }
                }
                counts.push(seen.iter().filter(|v| **v).count());
            }
        }
        super::credit::Credit::Footprint => {
            let mut imaging = world::imaging::Imaging::new(scn, &CoverageSettings::default());
            imaging.image(&path.start, 0.0);
            let mut prev = path.start;
            for p in &path.positions {
                imaging.image_segment(&prev, p, path.dt, 0.0);
                prev = *p;
                for (c, v) in cuboids.iter().zip(seen.iter_mut()) {
                    *v = *v || imaging.cell_imaged(c.face, &c.cell);
                }
                counts.push(seen.iter().filter(|v| **v).count());
            }
        }
    }
    counts
}

/// The ground truth's boxes with their names.
pub fn labelled_boxes(scn: &Scenario) -> Vec<(Aabb, String)> {
    scn.obstacles
        .iter()
        .enumerate()
        .map(|(i, b)| (*b, box_label(&format!("obstacle[{i}]"), b)))
        .chain(scn.objects.iter().enumerate().map(|(i, o)| (o.bounds, box_label(&format!("object[{i}]"), &o.bounds))))
        .collect()
}

/// Minimum signed distance of the flown polyline to the boxes [m], and its first contact.
pub fn clearance_and_contact(path: &FlownPath, boxes: &[(Aabb, String)]) -> (f64, Option<Contact>) {
    let mut best = f64::INFINITY;
    let mut contact: Option<Contact> = None;
    for (b, _) in boxes {
        best = best.min(b.signed_distance(&path.start));
    }
    let mut prev = path.start;
    for (i, p) in path.positions.iter().enumerate() {
        for (b, label) in boxes {
            let d = b.segment_signed_distance(&prev, p);
            best = best.min(d);
            if d < 0.0 {
                match &mut contact {
                    None => {
                        let at = first_point_inside(b, &prev, p);
                        contact = Some(Contact {
                            time_s: i as f64 * path.dt + entry_fraction(&prev, p, &at) * path.dt,
                            step: i + 1,
                            position: at,
                            keep_out: label.clone(),
                            depth_m: -d,
                        });
                    }
                    Some(c) if c.keep_out == *label => c.depth_m = c.depth_m.max(-d),
                    Some(_) => {}
                }
            }
        }
        prev = *p;
    }
    (best, contact)
}

/// A contact on the path the vehicle really flew (`what` says whose record: a mock's truth, ten
/// samples a second) is a collision whatever the recorded states (its estimate, once a tick) say:
/// the status says so and the reason names the box, with the earlier verdict kept behind it.
pub fn contact_on_vehicle_path(s: &mut Summary, c: &Contact, what: &str) {
    if s.status == MissionStatus::Collision {
        return;
    }
    let was = match &s.reason {
        Some(r) => format!("{}: {r}", s.status.as_str()),
        None => s.status.as_str().to_string(),
    };
    s.status = MissionStatus::Collision;
    s.reason = Some(format!(
        "the vehicle's flown path ({what}) touched {} at t = {:.1} s of its clock, {:.2} m deep, at [{:.1}, {:.1}, {:.1}]; on the recorded states the run was {was}",
        c.keep_out, c.time_s, c.depth_m, c.position[0], c.position[1], c.position[2]
    ));
}

/// The first point of the segment `a -> b` inside `bx` (to 1 cm).
fn first_point_inside(bx: &Aabb, a: &Vec3, b: &Vec3) -> Vec3 {
    let at = |f: f64| [0, 1, 2].map(|k| a[k] + f * (b[k] - a[k]));
    let len = world::model::geometry::dist(a, b);
    let n = ((len / 0.01).ceil() as usize).clamp(1, 100_000);
    (0..=n).map(|i| at(i as f64 / n as f64)).find(|p| bx.signed_distance(p) < 0.0).unwrap_or(*b)
}

fn entry_fraction(a: &Vec3, b: &Vec3, p: &Vec3) -> f64 {
    let len = world::model::geometry::dist(a, b);
    if len <= 0.0 {
        0.0
    } else {
        world::model::geometry::dist(a, p) / len
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn scenario() -> Scenario {
        let text = "name = \"t\"\n[agent]\ndt = 1.0\nmass = 3.35\ndrag = 0.2\nu_max = 20.0\nv_max = 15.0\nstart = [0.0, 0.0, 10.0]\n[camera]\nfov_deg = 60.0\n[search]\nhorizon = 5\nweights = [0.3, 0.001, 0.001]\nmax_steps = 10\n[[obstacle]]\nmin = [20.0, -5.0, 0.0]\nmax = [30.0, 5.0, 20.0]\n";
        Scenario::parse(text, std::path::Path::new("t.toml")).expect("scenario")
    }

    #[test]
    fn a_path_through_an_obstacle_is_a_collision_with_its_first_contact_even_when_every_cuboid_was_visited() {
        let scn = scenario();
        let path =
            FlownPath { dt: 1.0, start: [0.0, 0.0, 10.0], positions: vec![[10.0, 0.0, 10.0], [40.0, 0.0, 10.0]], search: vec![true, true] };
        // No cuboids: "every cuboid visited" holds trivially, and the contact must still win.
        let s = summarize(&scn, &super::super::PlannerOptions::default(), &[], &path, &PlannerFacts::default(), None);
        assert_eq!(s.status, MissionStatus::Collision);
        assert!(s.min_clearance_m <= -5.0 + 1e-9, "{}", s.min_clearance_m);
        let c = s.first_contact.expect("a contact");
        assert_eq!(c.step, 2);
        assert!((c.position[0] - 20.0).abs() < 0.02 && c.position[1].abs() < 1e-9, "{:?}", c.position);
        assert!((c.time_s - (1.0 + 10.0 / 30.0)).abs() < 1e-3, "{}", c.time_s);
        assert!(c.keep_out.starts_with("obstacle[0] [20.0, -5.0, 0.0]"), "{}", c.keep_out);
        assert!((c.depth_m - 5.0).abs() < 1e-9);
        // An abort does not hide it either.
        let s =
            summarize(&scn, &super::super::PlannerOptions::default(), &[], &path, &PlannerFacts::default(), Some("planner exited early"));
        assert_eq!(s.status, MissionStatus::Collision);
        assert!(s.reason.unwrap().contains("also aborted"));
    }

    #[test]
    fn a_contact_on_the_vehicles_own_path_turns_a_complete_run_into_a_collision() {
        let scn = scenario();
        let path = FlownPath { dt: 1.0, start: [0.0, 0.0, 10.0], positions: vec![[0.0, 10.0, 10.0]], search: vec![true] };
        let mut s = summarize(&scn, &super::super::PlannerOptions::default(), &[], &path, &PlannerFacts::default(), None);
        assert_eq!(s.status, MissionStatus::Complete);
        let c = Contact { time_s: 12.5, step: 125, position: [20.5, 0.0, 10.0], keep_out: "obstacle[0]".into(), depth_m: 0.5 };
        contact_on_vehicle_path(&mut s, &c, "truth");
        assert_eq!(s.status, MissionStatus::Collision);
        let why = s.reason.clone().unwrap();
        assert!(why.contains("obstacle[0]") && why.contains("(truth)") && why.ends_with("the run was complete"), "{why}");
        // A collision already found keeps its own reason.
        contact_on_vehicle_path(&mut s, &Contact { keep_out: "other".into(), ..c }, "truth");
        assert_eq!(s.reason.unwrap(), why);
    }

    /// The trajectory CSV's running count ends where the summary's count is, under both credits.
    #[test]
    fn the_running_count_ends_at_the_summarys_count() {
        use super::super::credit::Credit;
        let scn = Scenario::load(std::path::Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/../scenarios/paper-fig5.toml"))).unwrap();
        let cuboids = world::model::cuboids::scenario_cuboids(&scn, world::scenario::CuboidMode::Guaranteed);
        // A sweep along the -x face's lower row at depth 28: both lower cells imaged, no cuboid entered.
        let positions: Vec<Vec3> = (1..6).map(|i| [197.0, 245.0 - 15.0 * i as f64, 15.0]).collect();
        let path = FlownPath { dt: 1.0, start: [197.0, 245.0, 15.0], search: vec![true; positions.len()], positions };
        for (credit, expected) in [(Credit::Footprint, 2), (Credit::Cuboid, 0)] {
            let options = super::super::PlannerOptions { credit, ..Default::default() };
            let s = summarize(&scn, &options, &cuboids, &path, &PlannerFacts::default(), None);
            let counts = visited_per_step(credit, &scn, &cuboids, &path);
            assert_eq!(counts.len(), path.positions.len());
            assert!(counts.windows(2).all(|w| w[0] <= w[1]), "{counts:?}");
            assert_eq!((*counts.last().unwrap(), s.cuboids_visited), (expected, expected), "{credit:?}: {counts:?}");
        }
    }

    #[test]
    fn a_clear_path_is_complete_only_with_every_cuboid_and_aborted_when_cut_short() {
        let scn = scenario();
        let path = FlownPath { dt: 1.0, start: [0.0, 0.0, 10.0], positions: vec![[0.0, 10.0, 10.0]], search: vec![true] };
        let s = summarize(&scn, &super::super::PlannerOptions::default(), &[], &path, &PlannerFacts::default(), None);
        assert_eq!((s.status, s.first_contact.is_none()), (MissionStatus::Complete, true));
        assert!(s.min_clearance_m > 14.0);
        let s = summarize(&scn, &super::super::PlannerOptions::default(), &[], &path, &PlannerFacts::default(), Some("timeout"));
        assert_eq!(s.status, MissionStatus::Aborted);
        assert!(s.reason.unwrap().starts_with("timeout"));
    }
}
