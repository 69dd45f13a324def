//! The rolling-horizon search planner (Sec. VI-B): one (P2) solve per tick, first control applied.

use std::time::Instant;

use serde::Serialize;

use super::guidance::Guidance;
use super::polish::{exact_objective, polish};
use super::tour::{open_tour, VisitOrder};
use super::unreachable::{search_point, Unreachable};
use super::{P2Model, P2Options, P2Problem};
use crate::milp::{solve, SolveStatus, SolverSettings};
use crate::safety::is_safe;
use world::model::dynamics::{AgentModel, AgentState};
use world::model::geometry::{dist, Aabb, Vec3};

mod starts;
mod target;

/// Settings of the search MPC.
#[derive(Clone, Debug)]
pub struct MpcSettings {
    /// Horizon `T` [steps].
    pub horizon: usize,
    /// `(a, b, c)` of (mission_objective).
    pub weights: [f64; 3],
    pub p2: P2Options,
    /// Offer HiGHS the shifted previous solution as a start.
    pub warm_start: bool,
    /// Also try a straight pursuit of the target as a warm start (see `step`).
    pub pursuit_start: bool,
    pub solver: SolverSettings,
    /// Grid cell of the guidance distance fields [m].
    pub guidance_cell: f64,
    /// A target cuboid whose path length has not shrunk by a metre for this many ticks is
    /// declared unreachable (the search goes on with the others).
    pub stall_ticks: usize,
    /// Sweep guidance: `x*` runs this far ahead of the UAV along the visiting order of the
    /// unvisited cuboids (`sweep.rs`); 0: the centroid of the target cuboid, as the paper.
    pub sweep_lead_m: f64,
    /// Sweep guidance's lead-in: a head-on approach to the first cuboid of a row aims this far
    /// back along the row first, so the UAV reaches it moving along the row (`sweep.rs`); 0: none.
    pub sweep_lead_in_m: f64,
    /// How the distance target is chosen among the searchable cuboids (`tour.rs`).
    pub visit_order: VisitOrder,
    /// Wall time of a tick (guidance + build + solve) within which HiGHS is stopped [s]; the
    /// solve's time limit is what is left of it (at least [`MIN_SOLVE_S`]), and a stopped solve
    /// returns its incumbent, at worst the warm start. `None`: `solver.time_limit_s` alone.
    pub tick_budget_s: Option<f64>,
    /// After the MILP, fix its binaries and solve the exact squared objective as a QP (`polish.rs`).
    pub qp_polish: bool,
}

/// Within this of a search point [m], and below this speed [m/s], the UAV is at rest there.
const AT_REST_M: f64 = 1.0;
/// Ticks at rest at an off-centre search point after which its cuboid is given up
/// ([`Unreachable::NotImagedFromSearchPoint`]).
const AT_SEARCH_POINT_TICKS: usize = 10;

/// The least time limit a solve gets under [`MpcSettings::tick_budget_s`] [s].
pub(crate) const MIN_SOLVE_S: f64 = 0.005;

/// Where a tick's plan came from.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum PlanSource {
    Optimal,
    TimeLimited,
    /// No usable plan: the solve failed, the model was infeasible as built, or the solution was
    /// not safe (`Plan::no_solution` says which). The mission's one fallback flies instead.
    NoSolution,
    /// Nothing left to search.
    Done,
}

impl PlanSource {
    pub fn as_str(self) -> &'static str {
        match self {
            PlanSource::Optimal => "optimal",
            PlanSource::TimeLimited => "time_limited",
            PlanSource::NoSolution => "no_solution",
            PlanSource::Done => "done",
        }
    }
    pub fn has_plan(self) -> bool {
        matches!(self, PlanSource::Optimal | PlanSource::TimeLimited)
    }
}

impl From<PlanSource> for runtime::run_report::SolveSource {
    fn from(s: PlanSource) -> Self {
        use runtime::run_report::SolveSource;
        match s {
            PlanSource::Optimal => SolveSource::Optimal,
            PlanSource::TimeLimited => SolveSource::TimeLimited,
            PlanSource::NoSolution => SolveSource::NoSolution,
            PlanSource::Done => SolveSource::Done,
        }
    }
}

/// The outcome of one tick.
#[derive(Clone, Debug)]
pub struct Plan {
    /// `u_{t+tau|t}`, `tau < T`; the first is applied.
    pub controls: Vec<Vec3>,
    /// Predicted states `x_{t+tau+1|t}`.
    pub states: Vec<AgentState>,
    pub source: PlanSource,
    /// The raw solver outcome (also when a fallback was used).
    pub solve_status: Option<SolveStatus>,
    pub binaries: usize,
    pub nodes: i64,
    /// Model build time [ms].
    pub build_ms: f64,
    /// HiGHS time [ms].
    pub solve_ms: f64,
    /// Guidance (target choice) time [ms].
    pub guidance_ms: f64,
    pub warm_start_offered: bool,
    pub warm_start_accepted: bool,
    /// Cuboid whose centroid (or path towards it) was the distance target.
    pub target_cuboid: Option<usize>,
    pub target: Vec3,
    /// Bound on the objective error of the linearised squares.
    pub objective_error_bound: f64,
    /// Why there is no plan (`PlanSource::NoSolution`).
    pub no_solution: Option<String>,
    /// The exact (mission_objective) of the MILP's solution, and of the plan's (after the QP
    /// polish, when it ran and improved it); NaN without a solution.
    pub exact_objective_milp: f64,
    pub exact_objective: f64,
    /// QP polish time, included in `solve_ms` [ms].
    pub polish_ms: f64,
}

impl Plan {
    /// Model build plus solve wall time [ms].
    pub fn tick_ms(&self) -> f64 {
        self.build_ms + self.solve_ms + self.guidance_ms
    }
}

/// The search MPC: a plain struct, no IO; `step` is one tick.
pub struct Mpc {
    pub agent: AgentModel,
    pub settings: MpcSettings,
    cuboids: Vec<Aabb>,
    keep_out: Vec<Aabb>,
    bounds: Aabb,
    guidance: Guidance,
    previous: Option<Vec<Vec3>>,
    /// The cuboid the distance term currently pulls towards; kept until visited so that two
    /// nearly equidistant cuboids cannot make the target (and the UAV) flip every tick.
    committed: Option<usize>,
    /// Per cuboid: why it cannot be searched (None while it can).
    unreachable: Vec<Option<Unreachable>>,
    keep_out_labels: Vec<String>,
    /// Progress on the committed target: (best path length so far, ticks since it improved).
    progress: (f64, usize),
    /// Ticks the UAV has been at rest at the committed target's off-centre search point.
    at_search_point: usize,
    /// Per cuboid: the normal axis of its face (for `sweep_lead_m`; empty: not known).
    face_axes: Vec<usize>,
    /// Per cuboid: the point the guidance aims at (its search point).
    search_points: Vec<Vec3>,
}

impl Mpc {
    /// `keep_out` must already be grown by the safety margin; `area` bounds the guidance grid.
    /// Panics, naming the field, on `settings.p2` that [`P2Options::validate`] refuses.
    pub fn new(agent: AgentModel, settings: MpcSettings, cuboids: Vec<Aabb>, keep_out: Vec<Aabb>, bounds: Aabb, area: Aabb) -> Self {
        Self::with_vantages(agent, settings, cuboids, keep_out, bounds, area, &[])
    }

    /// [`Self::new`], with per cuboid a point to aim at instead of the nearest free one when its
    /// centre is in a keep-out box (`world::model::cuboids::vantage`: a point that sees the whole
    /// cell); taken only where it lies in the cuboid, in `bounds` and outside every box of `keep_out`.
    pub fn with_vantages(
        agent: AgentModel,
        settings: MpcSettings,
        cuboids: Vec<Aabb>,
        keep_out: Vec<Aabb>,
        bounds: Aabb,
        area: Aabb,
        vantages: &[Option<Vec3>],
    ) -> Self {
        if let Err(e) = settings.p2.validate() {
            panic!("Mpc::new: P2 options: {e}");
        }
        let n = cuboids.len();
        let labels: Vec<String> = (0..keep_out.len()).map(|i| format!("keep-out box {i}")).collect();
        let mut unreachable = vec![None; n];
        let mut search_points = Vec::with_capacity(n);
        for (i, c) in cuboids.iter().enumerate() {
            let free = |p: &Vec3| c.contains(p, 0.0) && bounds.contains(p, 0.0) && !keep_out.iter().any(|o| o.contains(p, 1e-6));
            if let Some(p) = vantages.get(i).copied().flatten().filter(|p| free(p)) {
                search_points.push(p);
                continue;
            }
            match search_point(c, &keep_out, &bounds, &labels) {
                Ok(p) => search_points.push(p),
                Err(why) => {
                    search_points.push(c.centre());
                    unreachable[i] = Some(why);
                }
            }
        }
        let guidance = Guidance::new(area, &keep_out, &search_points, settings.guidance_cell);
        let search_points = search_points.to_vec();
        Self {
            agent,
            settings,
            cuboids,
            keep_out,
            bounds,
            guidance,
            previous: None,
            committed: None,
            unreachable,
            keep_out_labels: labels,
            progress: (f64::INFINITY, 0),
            at_search_point: 0,
            face_axes: Vec::new(),
            search_points,
        }
    }

    /// The normal axis of each cuboid's face (needed by `MpcSettings::sweep_lead_m`).
    pub(crate) fn set_face_axes(&mut self, axes: Vec<usize>) {
        if axes.len() == self.cuboids.len() {
            self.face_axes = axes;
        }
    }

    /// Names of the keep-out boxes used in unreachability reasons (e.g. "obstacle[2]").
    pub(crate) fn set_keep_out_labels(&mut self, labels: Vec<String>) {
        if labels.len() == self.keep_out.len() {
            for (c, r) in self.cuboids.iter().zip(self.unreachable.iter_mut()) {
                if let Some(Unreachable::InsideKeepOut { .. }) = r {
                    *r = search_point(c, &self.keep_out, &self.bounds, &labels).err();
                }
            }
            self.keep_out_labels = labels;
        }
    }

    /// Cuboids that cannot be searched, with the reason.
    pub fn unreachable(&self) -> Vec<(usize, Unreachable)> {
        self.unreachable.iter().enumerate().filter_map(|(i, r)| r.clone().map(|r| (i, r))).collect()
    }

    pub fn cuboid_count(&self) -> usize {
        self.cuboids.len()
    }

    pub fn unreachable_count(&self) -> usize {
        self.unreachable.iter().filter(|r| r.is_some()).count()
    }

    fn searchable(&self, n: usize, visited: &[bool]) -> bool {
        !visited[n] && self.unreachable[n].is_none()
    }

    /// Every cuboid is visited or declared unreachable.
    pub fn is_done(&self, visited: &[bool]) -> bool {
        (0..self.cuboids.len()).all(|n| !self.searchable(n, visited))
    }

    /// One tick from the measured state `x`, with `visited` the mission's `V(n)` of this model's
    /// cuboids: solve (P2) and return the plan whose first control is to be applied. Three parts:
    /// the target ([`Self::choose_target`]), the model with its warm start ([`Self::prepare`]),
    /// the solve and its decoding ([`Self::solve_and_decode`]).
    pub fn step(&mut self, x: &AgentState, visited: &[bool]) -> Plan {
        assert_eq!(visited.len(), self.cuboids.len(), "V(n) for each cuboid of the model");
        let g0 = Instant::now();
        let target_cuboid = self.choose_target(x, visited);
        let target = match target_cuboid {
            Some(n) => self.sweep_target(n, x, visited),
            None => x.position,
        };
        let guidance_ms = g0.elapsed().as_secs_f64() * 1e3;
        let aim = Aim { target_cuboid, target, guidance_ms };
        if target_cuboid.is_none() {
            let u = self.agent.braking_control(x);
            let controls = vec![u; self.settings.horizon];
            let states = self.rollout_clipped(x, &controls).1;
            self.previous = None;
            return Plan { controls, states, ..aim.plan(PlanSource::Done) };
        }
        let b0 = Instant::now();
        let keep_out = self.tick_keep_out(x);
        let pb = P2Problem {
            model: &self.agent,
            x0: *x,
            horizon: self.settings.horizon,
            cuboids: &self.cuboids,
            visited,
            keep_out: &keep_out,
            bounds: self.bounds,
            target,
            weights: self.settings.weights,
            incumbent: None,
        };
        let shifted = self.shifted_controls(x);
        let prepared = self.prepare(&pb, x, &keep_out, &shifted);
        let plan = if prepared.model.trivially_infeasible {
            // Some step cannot be kept out of some box within the reachable boxes: no solve can
            // give a plan, so none is started (the mission's fallback brakes or shifts).
            Plan {
                solve_status: Some(SolveStatus::Infeasible),
                binaries: prepared.model.num_binaries(),
                build_ms: b0.elapsed().as_secs_f64() * 1e3,
                objective_error_bound: prepared.model.objective_error_bound,
                no_solution: Some("infeasible as built: a step cannot be kept out of a keep-out box within its reachable box".into()),
                ..aim.plan(PlanSource::NoSolution)
            }
        } else {
            self.solve_and_decode(&pb, x, &keep_out, prepared, &aim, b0.elapsed().as_secs_f64() * 1e3)
        };
        // The next tick's shifted start: this plan, or the one the fallback shifts.
        self.previous = if plan.source.has_plan() { Some(plan.controls.clone()) } else { shifted };
        plan
    }

    /// The cuboid the distance term pulls towards this tick: the committed one while it can be
    /// searched, else the next of the visit order. A target given up on (at rest at an off-centre
    /// search point for too long, or stalled) is declared unreachable and the next one is tried.
    fn choose_target(&mut self, x: &AgentState, visited: &[bool]) -> Option<usize> {
        // Nearest unvisited cuboid along collision-free paths (see guidance.rs), kept until
        // visited; cuboids without any collision-free path are declared unreachable.
        for n in 0..self.cuboids.len() {
            if self.searchable(n, visited) && !self.guidance.path_length(n, &x.position).is_finite() {
                self.unreachable[n] = Some(Unreachable::NoPath);
            }
        }
        loop {
            let keep = self.committed.filter(|&n| self.searchable(n, visited));
            let target_cuboid = keep.or_else(|| self.next_target(x, visited));
            if target_cuboid != self.committed {
                self.progress = (f64::INFINITY, 0);
                self.at_search_point = 0;
            }
            self.committed = target_cuboid;
            let n = target_cuboid?;
            // A search point off the centre (the centre is in a keep-out box) may not see all of
            // the cell: at rest there the path length cannot shrink, and waiting out the stall
            // rule held the UAV still for `stall_ticks`.
            let speed = x.velocity.iter().map(|v| v * v).sum::<f64>().sqrt();
            let off_centre = self.search_points[n] != self.cuboids[n].centre();
            if off_centre && dist(&x.position, &self.search_points[n]) < AT_REST_M && speed < AT_REST_M {
                self.at_search_point += 1;
            } else {
                self.at_search_point = 0;
            }
            if self.at_search_point > AT_SEARCH_POINT_TICKS {
                self.unreachable[n] = Some(Unreachable::NotImagedFromSearchPoint { ticks: AT_SEARCH_POINT_TICKS });
                self.committed = None;
                self.progress = (f64::INFINITY, 0);
                self.at_search_point = 0;
                continue;
            }
            // Stall detection: no metre of progress along the path for `stall_ticks` ticks.
            let d = self.guidance.path_length(n, &x.position);
            if d < self.progress.0 - 1.0 {
                self.progress = (d, 0);
            } else {
                self.progress.1 += 1;
                if self.progress.1 > self.settings.stall_ticks {
                    self.unreachable[n] = Some(Unreachable::Stalled { ticks: self.settings.stall_ticks });
                    self.committed = None;
                    self.progress = (f64::INFINITY, 0);
                    continue;
                }
            }
            return Some(n);
        }
    }

    /// The keep-out boxes of this tick. A measured position inside a grown box (a gust, noise)
    /// would make every plan infeasible; for this tick that box is shrunk to just exclude the
    /// position, so the plan moves out.
    fn tick_keep_out(&self, x: &AgentState) -> Vec<Aabb> {
        self.keep_out
            .iter()
            .map(|o| {
                // p_{t+1} = p_t + dT v_t is fixed already (P2_1), so it counts as well.
                let next = [0, 1, 2].map(|k| x.position[k] + self.agent.dt * x.velocity[k]);
                let depth = (-o.signed_distance(&x.position)).max(-o.signed_distance(&next));
                if depth >= 0.0 {
                    o.inflated(-(depth + 0.01))
                } else {
                    *o
                }
            })
            .collect()
    }

    /// The model of this tick and the start offered to HiGHS (none when the model is infeasible as
    /// built). Warm start (Sec. VI-B rolling horizon): shift, append a terminal control, roll out
    /// from the measured state, clip to the limits, derive the binaries.
    fn prepare(&self, pb: &P2Problem, x: &AgentState, keep_out: &[Aabb], shifted: &Option<Vec<Vec3>>) -> Prepared {
        let mut model = P2Model::build(pb, &self.settings.p2);
        if model.trivially_infeasible {
            return Prepared { model, start: None, accepted: false };
        }
        let mut start = None;
        let mut accepted = false;
        if self.settings.warm_start {
            // Candidate starts: the shifted previous plan (the paper's rolling horizon); a
            // straight pursuit of the target, which is the better incumbent right after the
            // target changed (a cuboid was just visited); and, when that pursuit would cut past
            // an obstacle's edge, the same pursuit re-aimed every step past the corner
            // (`corner_aim`), so each segment keeps a face. The feasible one with the lower
            // objective is offered.
            let pursuit = self.settings.pursuit_start.then(|| self.pursuit_controls(x, &pb.target, &[]));
            let around = (self.settings.pursuit_start && !keep_out.is_empty())
                .then(|| self.pursuit_controls(x, &pb.target, keep_out))
                .filter(|c| Some(c) != pursuit.as_ref());
            let mut best: Option<(f64, Vec<f64>, &Vec<Vec3>)> = None;
            for controls in shifted.iter().chain(pursuit.iter()).chain(around.iter()) {
                let s = model.start_vector(pb, &self.settings.p2, controls);
                if model.milp.max_violation(&s) <= 1e-7 {
                    let obj = model.milp.objective(&s);
                    if best.as_ref().is_none_or(|(b, _, _)| obj < *b) {
                        best = Some((obj, s, controls));
                    }
                }
            }
            if let Some((obj, s, controls)) = best {
                accepted = true;
                start = Some(s);
                if self.settings.p2.incumbent_prune {
                    // Rebuild within the boxes where a plan can beat the start (see
                    // `incumbent_boxes`); kept only if the start is a point of the smaller model.
                    let cut_pb = P2Problem { incumbent: Some(obj), ..pb.clone() };
                    let cut = P2Model::build(&cut_pb, &self.settings.p2);
                    let s = cut.start_vector(&cut_pb, &self.settings.p2, controls);
                    if !cut.trivially_infeasible && cut.milp.max_violation(&s) <= 1e-7 {
                        model = cut;
                        start = Some(s);
                    }
                }
            }
        }
        Prepared { model, start, accepted }
    }

    /// Solves the prepared model within what is left of the tick's budget, polishes the solution
    /// when asked, and decodes it into a plan if its rollout is safe.
    fn solve_and_decode(&self, pb: &P2Problem, x: &AgentState, keep_out: &[Aabb], prepared: Prepared, aim: &Aim, build_ms: f64) -> Plan {
        let Prepared { model, start, accepted } = prepared;
        let guidance_ms = aim.guidance_ms;
        // What is left of the tick's budget after `spent_ms`; the clone is small next to the
        // backend's model copy.
        let limited = |spent_ms: f64| match self.settings.tick_budget_s {
            Some(budget) => SolverSettings {
                time_limit_s: self.settings.solver.time_limit_s.min((budget - 1e-3 * spent_ms).max(MIN_SOLVE_S)),
                ..self.settings.solver.clone()
            },
            None => self.settings.solver.clone(),
        };
        let mut sol = solve(&model.milp, start.as_deref(), &limited(guidance_ms + build_ms));
        let mut solve_ms = sol.solve_s * 1e3;
        let (mut exact_milp, mut exact, mut polish_ms) = (f64::NAN, f64::NAN, 0.0);
        if sol.status.has_solution() {
            exact_milp = exact_objective(&model, pb, &sol.x);
            exact = exact_milp;
            if self.settings.qp_polish {
                let q0 = Instant::now();
                if let Some(p) = polish(&model, pb, &sol.x, &limited(guidance_ms + build_ms + solve_ms)) {
                    exact = p.objective_after;
                    sol.x = p.x;
                }
                polish_ms = q0.elapsed().as_secs_f64() * 1e3;
                solve_ms += polish_ms;
            }
        }
        let mut plan = Plan {
            solve_status: Some(sol.status),
            binaries: model.num_binaries(),
            nodes: sol.nodes,
            build_ms,
            solve_ms,
            warm_start_offered: start.is_some(),
            warm_start_accepted: accepted,
            objective_error_bound: model.objective_error_bound,
            exact_objective_milp: exact_milp,
            exact_objective: exact,
            polish_ms,
            ..aim.plan(PlanSource::Optimal)
        };
        if sol.status.has_solution() {
            let (controls, states) = self.rollout_clipped(x, &model.controls(&sol.x));
            if is_safe(&x.position, &states, keep_out, &self.bounds, self.settings.p2.segment_avoidance) {
                plan.source = if sol.status == SolveStatus::Optimal { PlanSource::Optimal } else { PlanSource::TimeLimited };
                plan.controls = controls;
                plan.states = states;
            } else {
                plan.source = PlanSource::NoSolution;
                plan.no_solution = Some(format!("the {} solution is not safe when rolled out", sol.status.as_str()));
            }
        } else {
            plan.source = PlanSource::NoSolution;
            plan.no_solution = Some(format!("HiGHS: {}", sol.status));
        }
        plan
    }
}

/// The tick's model, ready to solve, and the start offered with it.
struct Prepared {
    model: P2Model,
    start: Option<Vec<f64>>,
    accepted: bool,
}

/// What the target choice decided, carried into every plan of the tick.
struct Aim {
    target_cuboid: Option<usize>,
    target: Vec3,
    guidance_ms: f64,
}

impl Aim {
    /// A plan of `source` with no trajectory, no solve and no model: the other parts fill in
    /// what they did.
    fn plan(&self, source: PlanSource) -> Plan {
        Plan {
            controls: Vec::new(),
            states: Vec::new(),
            source,
            solve_status: None,
            binaries: 0,
            nodes: 0,
            build_ms: 0.0,
            solve_ms: 0.0,
            guidance_ms: self.guidance_ms,
            warm_start_offered: false,
            warm_start_accepted: false,
            target_cuboid: self.target_cuboid,
            target: self.target,
            objective_error_bound: 0.0,
            no_solution: None,
            exact_objective_milp: f64::NAN,
            exact_objective: f64::NAN,
            polish_ms: 0.0,
        }
    }
}

/// Where to aim from `p` so that the way to `target` keeps one separating face of every keep-out
/// box (the segment rule, docs/formulation.md): the target itself, or, for the first box with no
/// face that both `p` and the target are beyond, a point past the corner between a face `p` is
/// beyond and a face the target is beyond (one metre out, for the overshoot of the dynamics).
fn corner_aim(p: &Vec3, target: &Vec3, keep_out: &[Aabb]) -> Vec3 {
    const CORNER_CLEARANCE: f64 = 1.0;
    for o in keep_out {
        let faces = o.halfspaces();
        // Called every rollout step of every tick: face flags, no allocation.
        let from = faces.map(|h| h.sign * p[h.axis] > h.offset);
        let to = faces.map(|h| h.sign * target[h.axis] > h.offset);
        let shared = (0..6).any(|l| from[l] && to[l]);
        if shared || !from.contains(&true) || !to.contains(&true) {
            continue;
        }
        for a in (0..6).filter(|&l| from[l]) {
            if (0..6).any(|l| to[l] && faces[l].axis != faces[a].axis) {
                let mut corner = *target;
                corner[faces[a].axis] = faces[a].sign * (faces[a].offset + CORNER_CLEARANCE);
                return corner;
            }
        }
    }
    *target
}
