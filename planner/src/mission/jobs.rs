//! The planning work of a mission as plain data: [`Job`]s the mission asks for and the
//! [`Outcome`]s that answer them. A [`Worker`] runs them: in-process for `planner simulate`, on the
//! planner node's solver thread in the pipeline (`pipeline::solver`), so both plan with the same code.

use std::time::{Duration, Instant};

use interfaces::MapSample;

use super::estimate::{shrunk, EstimateMargins};
use super::options::PlannerOptions;
use crate::assessment::{plan_assessment, plan_assessment_avoiding, AssessmentPlan};
use crate::search::{Formulation, Mpc, Plan, Unreachable};
use world::limits::LimitsInForce;
use world::model::cuboids::{scenario_cuboids, SearchCuboid};
use world::model::dynamics::AgentState;
use world::model::geometry::{Aabb, Vec3};
use world::scenario::Scenario;

/// (P1) from `state` past `waypoints`, keeping out of `keep_out` (the map in hand, grown).
#[derive(Clone, Debug)]
pub struct AssessJob {
    /// The plan's first control is for this state sequence.
    pub start_sequence: u64,
    pub state: AgentState,
    pub waypoints: Vec<Vec3>,
    pub keep_out: Vec<Aabb>,
    /// The rest of the plan being re-planned, from `state`.
    pub warm_start: Option<Vec<Vec3>>,
    pub time_limit_s: f64,
}

/// One (P2) tick from the measured `state`, with the mission's `V(n)` of the model's cuboids.
#[derive(Clone, Debug)]
pub struct StepJob {
    pub sequence: u64,
    pub state: AgentState,
    pub time_limit_s: f64,
    pub visited: Vec<bool>,
}

pub enum Job {
    Assess(AssessJob),
    /// Build the search MPC on this map (cuboids, guidance fields), with the margins against the
    /// estimate's error (targets shrunk, keep-out grown).
    SetMap(Box<MapSample>, EstimateMargins),
    Step(StepJob),
    /// Fly these limits from now on (the vehicle's arrived before the mission started): the
    /// worker's scenario takes them and its model goes (the next map job builds it with them).
    SetLimits(Box<LimitsInForce>),
    Stop,
}

pub enum Outcome {
    Assessed {
        start_sequence: u64,
        plan: Box<AssessmentPlan>,
    },
    /// `unreachable`: the cuboids the new model already knows it cannot search (`Mpc::unreachable`).
    MapReady {
        version: u32,
        cuboids: Vec<SearchCuboid>,
        preset_visited: Vec<bool>,
        unreachable: Vec<(usize, Unreachable)>,
        build_ms: f64,
    },
    /// `unreachable`: the cuboids of this map the search gave up on, with the reason
    /// (`Mpc::unreachable`), when the list grew with this step.
    Stepped {
        sequence: u64,
        map_version: u32,
        plan: Box<Plan>,
        wall_ms: f64,
        unreachable: Option<Vec<(usize, Unreachable)>>,
    },
    /// The job could not run (no assessment section, no model yet); the worker is idle again.
    Skipped {
        sequence: u64,
    },
    /// The P2 solve failed without a plan (`WorkerHooks::inject_failure`).
    Failed {
        sequence: u64,
    },
    /// [`Job::SetLimits`] done.
    LimitsSet,
}

/// Test hooks of the planner node (`--solve-delay-ms`, `--inject-solver-failure`, `--inject-solver-panic`).
#[derive(Clone, Copy, Debug, Default)]
pub struct WorkerHooks {
    /// Sleep this long before every P2 solve (a slow solver) [ms].
    pub solve_delay_ms: u64,
    /// Every P2 solve fails without a plan.
    pub inject_failure: bool,
    /// The first P2 solve panics, as a bug in the model build or the solver binding would.
    pub inject_panic: bool,
}

/// The planning side of a mission: owns the search MPC of the latest map.
pub struct Worker {
    scenario: Scenario,
    options: PlannerOptions,
    hooks: WorkerHooks,
    mpc: Option<Mpc>,
    map_version: u32,
    /// Length of the model's unreachable list when it was last handed over.
    unreachable_sent: usize,
}

impl Worker {
    pub fn new(scenario: Scenario, options: PlannerOptions, hooks: WorkerHooks) -> Self {
        Self { scenario, options, hooks, mpc: None, map_version: 0, unreachable_sent: 0 }
    }

    /// Runs `job`; `None` for [`Job::Stop`].
    pub fn run(&mut self, job: Job) -> Option<Outcome> {
        match job {
            Job::Stop => None,
            Job::Assess(job) => Some(self.assess(job)),
            Job::SetMap(map, margins) => Some(self.set_map(&map, &margins)),
            Job::Step(job) => Some(self.step(job)),
            Job::SetLimits(limits) => {
                self.scenario = self.scenario.with_limits(&limits);
                self.mpc = None;
                self.map_version = 0;
                Some(Outcome::LimitsSet)
            }
        }
    }

    fn assess(&mut self, job: AssessJob) -> Outcome {
        let scn = &self.scenario;
        let Some(asm) = scn.assessment.as_ref() else { return Outcome::Skipped { sequence: job.start_sequence } };
        let mut solver = crate::assessment::solver_settings(asm);
        solver.time_limit_s = job.time_limit_s.min(asm.time_limit_s).max(1e-3);
        let agent = scn.agent_model();
        let plan = match self.options.formulation {
            // The paper's P1 knows no obstacles; the mission checks its plan before flying it.
            Formulation::Paper => plan_assessment(&agent, &job.state, &job.waypoints, asm.horizon, &scn.bounds, &solver),
            Formulation::Compact => plan_assessment_avoiding(
                &agent,
                &job.state,
                &job.waypoints,
                asm.horizon,
                &scn.bounds,
                &job.keep_out,
                &solver,
                job.warm_start.as_deref(),
            ),
        };
        Outcome::Assessed { start_sequence: job.start_sequence, plan: Box::new(plan) }
    }

    fn set_map(&mut self, map: &MapSample, margins: &EstimateMargins) -> Outcome {
        let t0 = Instant::now();
        // The old model goes before the new one is built: built while it lived, the new model's
        // guidance fields (MBs) landed above the old ones in the malloc arena, which then could
        // not shrink below them (the soak's planner RSS jumped with the mission loops).
        self.mpc = None;
        let scn = world::map::scenario_on_map(&self.scenario, map);
        let cuboids = scenario_cuboids(&scn, self.options.cuboid_mode(&scn));
        // Faces the map marks as searched: their cuboids start visited.
        let preset_visited: Vec<bool> = cuboids
            .iter()
            .map(|c| {
                let bit = world::scenario::Face::ALL.iter().position(|f| *f == c.face).unwrap_or(0);
                map.objects[c.object].searched_mask & (1 << bit) != 0
            })
            .collect();
        let vantages: Vec<Option<_>> = cuboids.iter().map(|c| world::model::cuboids::vantage(&scn, c)).collect();
        let mut mpc = Mpc::with_vantages(
            scn.agent_model(),
            self.options.mpc_settings(&scn),
            // The MPC aims inside what a visit is credited on; `V(n)` keeps the cuboids whole.
            cuboids.iter().map(|c| shrunk(&c.bounds, margins.target_shrink_m)).collect(),
            super::grown_keep_out_with(&scn, margins.keep_out_extra_m),
            scn.bounds,
            super::guidance_area(&scn, &cuboids),
            &vantages,
        );
        mpc.set_keep_out_labels(super::keep_out_labels(&scn));
        mpc.set_face_axes(cuboids.iter().map(|c| c.face.axis()).collect());
        let unreachable = mpc.unreachable();
        self.unreachable_sent = mpc.unreachable_count();
        self.mpc = Some(mpc);
        self.map_version = map.version;
        Outcome::MapReady { version: map.version, cuboids, preset_visited, unreachable, build_ms: t0.elapsed().as_secs_f64() * 1e3 }
    }

    fn step(&mut self, job: StepJob) -> Outcome {
        let t0 = Instant::now();
        if self.hooks.solve_delay_ms > 0 {
            std::thread::sleep(Duration::from_millis(self.hooks.solve_delay_ms));
        }
        if self.hooks.inject_failure {
            return Outcome::Failed { sequence: job.sequence };
        }
        assert!(!self.hooks.inject_panic, "injected solver panic (--inject-solver-panic)");
        let Some(mpc) = self.mpc.as_mut() else { return Outcome::Skipped { sequence: job.sequence } };
        if job.visited.len() != mpc.cuboid_count() {
            // V(n) of another map: the model for the map in hand is on its way.
            return Outcome::Skipped { sequence: job.sequence };
        }
        mpc.settings.solver.time_limit_s = job.time_limit_s;
        let plan = mpc.step(&job.state, &job.visited);
        // Entries are only ever added to one model's list, so its length says when it changed.
        let unreachable = (mpc.unreachable_count() != self.unreachable_sent).then(|| mpc.unreachable());
        self.unreachable_sent = mpc.unreachable_count();
        Outcome::Stepped {
            sequence: job.sequence,
            map_version: self.map_version,
            plan: Box::new(plan),
            wall_ms: t0.elapsed().as_secs_f64() * 1e3,
            unreachable,
        }
    }
}
