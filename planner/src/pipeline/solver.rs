//! The solver thread: owns the search MPC and runs P1, model builds and P2 solves; receives jobs
//! and returns outcomes as plain data over crossbeam channels (iceoryx2 ports stay on the IPC
//! thread), then wakes the IPC thread through [`WakeSender`].

use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use crossbeam::channel::{Receiver, Sender};
use interfaces::MapSample;

use super::scenario_on_map;
use super::wake::WakeSender;
use crate::assessment::{plan_assessment, AssessmentPlan};
use crate::model::cuboids::search_cuboids;
use crate::model::dynamics::AgentState;
use crate::model::geometry::Aabb;
use crate::scenario::Scenario;
use crate::search::{Mpc, Plan};
use crate::simulate::{grown_keep_out, guidance_area, mpc_settings, SimOptions};

pub enum Job {
    /// Solve P1 from this state over the scenario's waypoints.
    Assess {
        sequence: u64,
        state: AgentState,
    },
    /// Build the search MPC on this map (cuboids, guidance fields).
    SetMap(Box<MapSample>),
    /// One P2 tick: `visited` is the IPC thread's record (cuboids of the current map).
    Step {
        sequence: u64,
        state: AgentState,
        time_limit_s: f64,
        visited: Vec<bool>,
    },
    Stop,
}

pub enum Outcome {
    Assessed {
        sequence: u64,
        plan: Box<AssessmentPlan>,
    },
    MapReady {
        version: u32,
        cuboids: Vec<Aabb>,
        preset_visited: Vec<bool>,
        keep_out: Vec<Aabb>,
        build_ms: f64,
    },
    /// `unreachable`: the cuboids of this map the search gave up on, with the reason
    /// (`Mpc::unreachable`), when the list grew with this step.
    Stepped {
        sequence: u64,
        map_version: u32,
        plan: Box<Plan>,
        wall_ms: f64,
        unreachable: Option<Vec<(usize, String)>>,
    },
    /// The job could not run (no assessment section, no model yet); the solver is idle again.
    Skipped {
        sequence: u64,
    },
    /// The P2 solve failed without a plan (`SolverConfig::inject_failure`).
    Failed {
        sequence: u64,
    },
}

pub struct SolverConfig {
    pub scenario: Scenario,
    pub options: SimOptions,
    /// Test hook: sleep this long before every P2 solve (a slow solver) [ms].
    pub solve_delay_ms: u64,
    /// Test hook (`planner node --inject-solver-failure`): every P2 solve fails without a plan, as
    /// a solver that errors on every tick would.
    pub inject_failure: bool,
    /// Test hook (`planner node --inject-solver-panic`): the first P2 solve panics, as a bug in
    /// the model build or the solver binding would; the node must stop and say so.
    pub inject_panic: bool,
    /// CPUs of the solver thread (`--solver-cpus`; empty: those of the process).
    pub cpus: Vec<usize>,
}

pub fn spawn(
    config: SolverConfig,
    jobs: Receiver<Job>,
    outcomes: Sender<Outcome>,
    mut wake: WakeSender,
) -> std::io::Result<JoinHandle<()>> {
    std::thread::Builder::new().name("solver".into()).spawn(move || {
        block_termination_signals();
        super::realtime::normal_current_thread();
        if let Err(e) = super::realtime::pin_current_thread(&config.cpus) {
            eprintln!("[planner] note: solver thread not moved to CPUs {:?} ({e}); it shares the IPC thread's", config.cpus);
        }
        let mut worker = Worker { config, mpc: None, map_version: 0, unreachable_sent: 0 };
        while let Ok(job) = jobs.recv() {
            let Some(outcome) = worker.run(job) else { break };
            if outcomes.send(outcome).is_err() {
                break;
            }
            wake.wake();
        }
    })
}

/// SIGINT / SIGTERM go to the IPC thread, whose WaitSet turns them into a clean stop.
fn block_termination_signals() {
    // SAFETY: plain libc calls on a local, initialised signal set.
    unsafe {
        let mut set: libc::sigset_t = std::mem::zeroed();
        libc::sigemptyset(&mut set);
        libc::sigaddset(&mut set, libc::SIGINT);
        libc::sigaddset(&mut set, libc::SIGTERM);
        libc::pthread_sigmask(libc::SIG_BLOCK, &set, std::ptr::null_mut());
    }
}

struct Worker {
    config: SolverConfig,
    mpc: Option<Mpc>,
    map_version: u32,
    /// Length of the model's unreachable list when it was last handed over.
    unreachable_sent: usize,
}

impl Worker {
    fn run(&mut self, job: Job) -> Option<Outcome> {
        match job {
            Job::Stop => None,
            Job::Assess { sequence, state } => {
                let scn = &self.config.scenario;
                let Some(asm) = scn.assessment.as_ref() else { return Some(Outcome::Skipped { sequence }) };
                let solver = crate::assessment::solver_settings(asm);
                // P1 does not avoid obstacles (as in the paper), and between visits its path is any
                // feasible one (it may dive to the ground). The pipeline flies it no lower than the
                // start and every waypoint: a scenario that starts above the tallest obstacle
                // (integrated-fig6) is then clear of everything during the assessment.
                let waypoints = scn.assessment_waypoints();
                let mut bounds = scn.bounds;
                let floor = waypoints.iter().map(|w| w[2]).fold(state.position[2], f64::min);
                bounds.min[2] = bounds.min[2].max(floor);
                let plan = plan_assessment(&scn.agent_model(), &state, &waypoints, asm.horizon, &bounds, &solver);
                Some(Outcome::Assessed { sequence, plan: Box::new(plan) })
            }
            Job::SetMap(map) => {
                let t0 = Instant::now();
                // The old model goes before the new one is built: no step runs on it any more, and
                // built while it lived, the new model's guidance fields (MBs) landed above the old
                // ones in the solver thread's malloc arena, which then could not shrink below them
                // (the soak's planner RSS jumped 14 MiB and back with the mission loops).
                self.mpc = None;
                let scn = scenario_on_map(&self.config.scenario, &map);
                let cuboids = search_cuboids(&scn.objects, scn.camera.fov_deg, scn.search.cuboid_mode, scn.search.cuboid_depth);
                // Faces the map marks as searched: their cuboids start visited.
                let preset_visited: Vec<bool> = cuboids
                    .iter()
                    .map(|c| {
                        let bit = crate::scenario::Face::ALL.iter().position(|f| *f == c.face).unwrap_or(0);
                        map.objects[c.object].searched_mask & (1 << bit) != 0
                    })
                    .collect();
                let keep_out = grown_keep_out(&scn);
                let mut mpc = Mpc::new(
                    scn.agent_model(),
                    mpc_settings(&scn, &self.config.options),
                    cuboids.iter().map(|c| c.bounds).collect(),
                    keep_out.clone(),
                    scn.bounds,
                    guidance_area(&scn, &cuboids),
                );
                for (n, v) in preset_visited.iter().enumerate() {
                    if *v {
                        mpc.set_visited(n);
                    }
                }
                // The map numbers only what the estimator has revealed so far, so an index would not
                // name the scenario's box; its corners do.
                let corners = |b: &Aabb| {
                    format!("[{:.1}, {:.1}, {:.1}]-[{:.1}, {:.1}, {:.1}]", b.min[0], b.min[1], b.min[2], b.max[0], b.max[1], b.max[2])
                };
                let labels = scn.obstacles.iter().map(|b| format!("the obstacle {}", corners(b)));
                mpc.set_keep_out_labels(labels.chain(scn.objects.iter().map(|o| format!("the object {}", corners(&o.bounds)))).collect());
                self.mpc = Some(mpc);
                self.map_version = map.version;
                self.unreachable_sent = 0;
                Some(Outcome::MapReady {
                    version: map.version,
                    cuboids: cuboids.iter().map(|c| c.bounds).collect(),
                    preset_visited,
                    keep_out,
                    build_ms: t0.elapsed().as_secs_f64() * 1e3,
                })
            }
            Job::Step { sequence, state, time_limit_s, visited } => {
                let t0 = Instant::now();
                if self.config.solve_delay_ms > 0 {
                    std::thread::sleep(Duration::from_millis(self.config.solve_delay_ms));
                }
                if self.config.inject_failure {
                    return Some(Outcome::Failed { sequence });
                }
                assert!(!self.config.inject_panic, "injected solver panic (--inject-solver-panic)");
                let Some(mpc) = self.mpc.as_mut() else { return Some(Outcome::Skipped { sequence }) };
                for (n, v) in visited.iter().enumerate() {
                    if *v && n < mpc.visited().len() {
                        mpc.set_visited(n);
                    }
                }
                mpc.settings.solver.time_limit_s = time_limit_s;
                let plan = mpc.step(&state);
                // Entries are only ever added to one model's list, so its length says when it changed.
                let unreachable = (mpc.unreachable_count() != self.unreachable_sent).then(|| mpc.unreachable());
                self.unreachable_sent = mpc.unreachable_count();
                Some(Outcome::Stepped {
                    sequence,
                    map_version: self.map_version,
                    plan: Box::new(plan),
                    wall_ms: t0.elapsed().as_secs_f64() * 1e3,
                    unreachable,
                })
            }
        }
    }
}
