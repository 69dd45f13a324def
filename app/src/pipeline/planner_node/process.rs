//! The planner process: the IPC loop around [`PlannerNode`] (states and maps in, commands out, on
//! the deadline of each state), the solver thread, the checkpoint writer and the report.

use std::thread::JoinHandle;

use crossbeam::channel::Receiver;
use iceoryx2::prelude::{ipc, Node, WaitSet};
use iceoryx2::waitset::WaitSetGuard;
use runtime::wake::WakeReceiver;

use super::*;

/// Why the planner process could not start, or stopped before its input ended.
#[derive(Debug, thiserror::Error)]
pub enum NodeError {
    #[error(transparent)]
    Scenario(#[from] world::scenario::ScenarioError),
    #[error(transparent)]
    Options(#[from] planner::mission::OptionsError),
    #[error(transparent)]
    Timing(#[from] runtime::TimingError),
    #[error(transparent)]
    Realtime(#[from] runtime::realtime::RealtimeError),
    #[error(transparent)]
    Wait(#[from] runtime::wait::WaitError),
    #[error(transparent)]
    Service(#[from] interfaces::services::ServiceError),
    #[error(transparent)]
    Receive(#[from] interfaces::services::ReceiveError),
    #[error(transparent)]
    Inbox(#[from] runtime::inbox::InboxOpenError),
    #[error(transparent)]
    Attach(#[from] runtime::inbox::InboxAttachError),
    /// iceoryx2's own errors (the WaitSet's), as their Debug text.
    #[error("{0}")]
    Ipc(String),
    #[error("{what}: {source}")]
    Io {
        what: String,
        #[source]
        source: std::io::Error,
    },
    /// The solver thread died or hung: no plan can be made.
    #[error("{0}")]
    Solver(String),
}

/// Publishes the search progress when it changes, and once a second so that a reader that joins
/// late (the off-board link, restarted) has it without waiting for the next visit.
struct CoveragePublisher {
    fov_deg: f64,
    sequence: u64,
    last: Option<(u32, usize, u64)>,
}

impl CoveragePublisher {
    const PERIOD_NS: u64 = 1_000_000_000;

    fn new(fov_deg: f64) -> Self {
        CoveragePublisher { fov_deg, sequence: 0, last: None }
    }

    fn maybe_send(&mut self, tx: &services::Sender<interfaces::CoverageSample>, mission: &planner::mission::MissionCore, now: u64) {
        let key = (mission.map_version(), mission.visits().count());
        if let Some((version, count, at)) = self.last {
            if (version, count) == key && now < at + Self::PERIOD_NS {
                return;
            }
        }
        self.sequence += 1;
        let mut c = planner::mission::progress::coverage_sample(mission.visits(), key.0, self.fov_deg);
        (c.sequence, c.monotonic_ns) = (self.sequence, now);
        tx.update_connections();
        // Nothing on board reads it: a failed send is not worth stopping the planner for.
        let _ = tx.send(&c);
        self.last = Some((key.0, key.1, now));
    }
}

fn io(what: impl Into<String>) -> impl FnOnce(std::io::Error) -> NodeError {
    let what = what.into();
    |source| NodeError::Io { what, source }
}

/// `planner node ...`: the planner process, until SIGTERM or the end of its input.
pub fn run(a: &NodeArgs) -> Result<(), NodeError> {
    let scenario = Scenario::load(&a.scenario)?;
    let timing = a.process.timing()?;
    let options = a.plan.options()?;
    let solver_cpus = runtime::realtime::parse_cpu_list("--solver-cpus", &a.solver_cpus)?;
    let resume_from = a.checkpoint.as_deref().and_then(|path| {
        checkpoint::load(path, &scenario.name).unwrap_or_else(|e| {
            eprintln!("[planner] checkpoint not used, starting the mission afresh: {e}");
            None
        })
    });

    let node = services::create_node("planner", &a.process.prefix)?;
    let ports = Ports::open(&node, timing)?;
    let coverage = CoveragePublisher::new(scenario.camera.fov_deg);
    let Helpers { job_tx, outcome_rx, wake_rx, solver_thread, checkpoint_writer } = Helpers::spawn(a, &scenario, &options, solver_cpus)?;
    let planner = start_node(a, timing, scenario, options, job_tx.clone(), resume_from.as_ref())?;
    // After spawning the solver thread: it must not inherit the real-time policy.
    runtime::realtime::apply(runtime::realtime::Role::Planner, a.process.rt_priority);

    let waitset = services::waitset()?;
    let _guards = ports.attach(&waitset, &wake_rx)?;
    let waiter = runtime::wait::Waiter::new(a.wake.mode())?;
    let _g4 = waiter.attach(&waitset)?;
    let mut ipc = Ipc {
        ports: &ports,
        wake_rx: &wake_rx,
        outcome_rx,
        checkpoint_writer,
        planner,
        commands: CommandOut { tx: &ports.command_tx, sequence: 0, error: None },
        coverage,
        timing,
        answer_immediately: a.answer_immediately,
        last_state_ns: None,
    };
    eprintln!(
        "[planner] ready (prefix {}, tick {} ms, deadline {:.0} %)",
        a.process.prefix,
        timing.tick_ms,
        timing.deadline_fraction * 100.0
    );
    if a.await_vehicle_limits {
        eprintln!("[planner] holding until the vehicle's limits arrive on {}", services::VEHICLE_LIMITS);
    }
    let fatal = ipc.serve(&waitset, &waiter)?;
    ipc.finish(fatal.as_ref(), &job_tx, a.process.report.as_deref())?;
    // A long P1 or P2 solve may still be running: it holds no iceoryx2 resources, so it is not
    // waited for beyond a moment (the ports and the node are dropped when this function returns).
    let deadline = std::time::Instant::now() + Duration::from_millis(500);
    while !solver_thread.is_finished() && std::time::Instant::now() < deadline {
        std::thread::sleep(Duration::from_millis(10));
    }
    fatal.map_or(Ok(()), Err)
}

/// The planner's ports: states, maps and the vehicle's limits in; commands and coverage out.
struct Ports {
    map_in: Inbox<MapSample>,
    limits_in: Inbox<VehicleLimitsSample>,
    command_tx: services::Sender<CommandSample>,
    coverage_tx: services::Sender<interfaces::CoverageSample>,
    state_in: Inbox<StateSample>,
}

impl Ports {
    fn open(node: &Node<ipc::Service>, timing: Timing) -> Result<Self, NodeError> {
        let map_in = Inbox::<MapSample>::open(node, "planner", InboxSettings::unsequenced())?;
        // History 1: the driver's one sample reaches this subscriber even when published before it.
        let limits_in = Inbox::<VehicleLimitsSample>::open(node, "planner", InboxSettings::unsequenced())?;
        let command_tx = services::command(node)?.sender()?;
        let coverage_tx = services::coverage(node)?.sender()?;
        // The state subscriber last: the estimator starts its clock once it sees it.
        let state_in = Inbox::<StateSample>::open(node, "planner", InboxSettings::watched(2 * timing.tick_ns()))?;
        Ok(Ports { map_in, limits_in, command_tx, coverage_tx, state_in })
    }

    /// The inputs and the solver thread's wake-up; keep the guards while waiting.
    fn attach<'w>(&'w self, waitset: &'w WaitSet<ipc::Service>, wake_rx: &'w WakeReceiver) -> Result<Vec<Guard<'w>>, NodeError> {
        let mut guards = vec![self.state_in.attach(waitset)?, self.map_in.attach(waitset)?];
        guards.push(waitset.attach_notification(wake_rx).map_err(|e| NodeError::Ipc(format!("{e:?}")))?);
        guards.push(self.limits_in.attach(waitset)?);
        Ok(guards)
    }
}

type Guard<'w> = WaitSetGuard<'w, 'w, ipc::Service>;

/// The threads beside the IPC thread, and their channels.
struct Helpers {
    job_tx: Sender<Job>,
    outcome_rx: Receiver<Outcome>,
    /// The solver thread wakes the IPC thread's `WaitSet` with each outcome.
    wake_rx: WakeReceiver,
    solver_thread: JoinHandle<()>,
    checkpoint_writer: Option<CheckpointWriter>,
}

impl Helpers {
    fn spawn(a: &NodeArgs, scenario: &Scenario, options: &PlannerOptions, solver_cpus: Vec<usize>) -> Result<Self, NodeError> {
        let (job_tx, job_rx) = unbounded();
        let (outcome_tx, outcome_rx) = unbounded();
        let (wake_tx, wake_rx) = wake_pair().map_err(io("wake pair"))?;
        let hooks =
            WorkerHooks { solve_delay_ms: a.solve_delay_ms, inject_failure: a.inject_solver_failure, inject_panic: a.inject_solver_panic };
        let worker = Worker::new(scenario.clone(), options.clone(), hooks);
        let solver_thread =
            crate::pipeline::solver::spawn(worker, solver_cpus, job_rx, outcome_tx, wake_tx).map_err(io("solver thread"))?;
        let checkpoint_writer = match &a.checkpoint {
            Some(path) => Some(CheckpointWriter::spawn(path.clone()).map_err(io("checkpoint thread"))?),
            None => None,
        };
        Ok(Helpers { job_tx, outcome_rx, wake_rx, solver_thread, checkpoint_writer })
    }
}

/// The node with its flight log, resumed from the checkpoint if there is one.
fn start_node(
    a: &NodeArgs,
    timing: Timing,
    scenario: Scenario,
    options: PlannerOptions,
    job_tx: Sender<Job>,
    resume_from: Option<&Checkpoint>,
) -> Result<PlannerNode, NodeError> {
    let mut settings = NodeSettings::new(timing, &scenario);
    settings.await_vehicle_limits = a.await_vehicle_limits;
    settings.vehicle_limit_fraction = a.vehicle_limit_fraction;
    let mut planner = PlannerNode::new(settings, scenario, options, job_tx);
    if let Some(path) = &a.process.report {
        let log = runtime::run_report::flight_log_path(path);
        // Resumed from a checkpoint: go on after the crashed run's records.
        planner.log = Some(FlightLog::open(&log, resume_from.is_some()).map_err(io(log.display().to_string()))?);
    }
    planner.report.solver_failure_injected = a.inject_solver_failure;
    if a.inject_solver_failure {
        eprintln!("[planner] test hook: every P2 solve fails (--inject-solver-failure)");
    }
    if let Some(cp) = resume_from {
        planner.resume(cp);
        eprintln!(
            "[planner] resuming from the checkpoint: assessment {}, {} of {} cuboids visited, {} search steps",
            if cp.assessment_done { "done" } else { "not done" },
            cp.visited_count(),
            cp.cuboids.len(),
            cp.search_steps
        );
    }
    planner.set_loop_mission(a.loop_mission);
    Ok(planner)
}

/// Numbers, stamps and sends the commands as the node releases them.
struct CommandOut<'p> {
    tx: &'p services::Sender<CommandSample>,
    sequence: u64,
    /// The last failed send, said once per wake-up.
    error: Option<String>,
}

impl CommandOut<'_> {
    fn publish(&mut self, planner: &mut PlannerNode) {
        while let Some((mut cmd, tick)) = planner.poll(monotonic_ns()) {
            self.sequence += 1;
            cmd.sequence = self.sequence;
            cmd.monotonic_ns = monotonic_ns();
            if let Err(e) = self.tx.send(&cmd) {
                self.error = Some(e.to_string());
            }
            planner.published(&cmd, tick);
        }
    }
}

/// The IPC thread's side of the process: the node, what feeds it and where its commands go.
struct Ipc<'p> {
    ports: &'p Ports,
    wake_rx: &'p WakeReceiver,
    outcome_rx: Receiver<Outcome>,
    checkpoint_writer: Option<CheckpointWriter>,
    planner: PlannerNode,
    commands: CommandOut<'p>,
    coverage: CoveragePublisher,
    timing: Timing,
    answer_immediately: bool,
    /// The next state is expected one tick after the last (spin-then-block waits for it).
    last_state_ns: Option<u64>,
}

impl Ipc<'_> {
    /// The IPC loop, until SIGTERM. `Ok(Some(e))`: the solver thread failed, and the run ends
    /// with a report and that error; `Err`: an IPC failure ends it at once.
    fn serve(&mut self, waitset: &WaitSet<ipc::Service>, waiter: &runtime::wait::Waiter) -> Result<Option<NodeError>, NodeError> {
        let ports = self.ports;
        loop {
            let now = monotonic_ns();
            let timeout = self.planner.next_wake(now).min(ports.state_in.time_to_check(now));
            let expected = self.last_state_ns.map(|t| t + self.timing.tick_ns());
            match waiter.wait(waitset, timeout, expected, || ports.state_in.has_samples()) {
                Ok(WaitSetRunResult::TerminationRequest) | Ok(WaitSetRunResult::Interrupt) => return Ok(None),
                Ok(_) => {}
                Err(e) => return Err(NodeError::Ipc(format!("waitset: {e:?}"))),
            }
            self.wake_rx.drain();
            if let Some(fatal) = self.take_outcomes(monotonic_ns()) {
                return Ok(Some(fatal));
            }
            self.receive()?;
            self.coverage.maybe_send(&ports.coverage_tx, self.planner.mission(), monotonic_ns());
            if let Some(e) = self.commands.error.take() {
                eprintln!("[planner] {e}");
            }
            ports.state_in.check_liveness(monotonic_ns());
            if let (Some(w), Some(cp)) = (&self.checkpoint_writer, self.planner.checkpoint()) {
                w.write(cp);
            }
        }
    }

    /// Hands the solver's outcomes to the node; the error that ends the run if the solver died or hung.
    fn take_outcomes(&mut self, now: u64) -> Option<NodeError> {
        loop {
            match self.outcome_rx.try_recv() {
                Ok(o) => self.planner.on_outcome(o, now),
                Err(TryRecvError::Empty) => break,
                // Only a panic ends the solver thread before the stop job: without it the node
                // would answer every state with a fallback for ever, so stop and say why (the
                // panic message is above in stderr); the launcher reports the exit.
                Err(TryRecvError::Disconnected) => {
                    return Some(NodeError::Solver(
                        "the solver thread stopped unexpectedly (it panicked; its message is above): no plan can be made".to_string(),
                    ));
                }
            }
        }
        self.planner.solver_hang(now).map(NodeError::Solver)
    }

    /// Takes the limits, maps and states that came, and publishes the commands they release.
    fn receive(&mut self) -> Result<(), NodeError> {
        let (ports, planner, answer_immediately) = (self.ports, &mut self.planner, self.answer_immediately);
        // Before the states: a sample that arrived with a state applies to it.
        ports.limits_in.receive(|d| {
            if !answer_immediately {
                planner.on_vehicle_limits(&d.sample, d.received_ns);
            }
        })?;
        ports.map_in.receive(|d| {
            record(&mut planner.log, &PlannerRecord::MapLatency { us: d.latency_us });
            if !answer_immediately {
                planner.on_map(&d.sample, d.received_ns);
            }
        })?;
        let (commands, last_state_ns) = (&mut self.commands, &mut self.last_state_ns);
        ports.state_in.receive(|d| {
            if d.restarted {
                planner.state_publisher_restarted();
            }
            record(&mut planner.log, &PlannerRecord::StateLatency { us: d.latency_us });
            *last_state_ns = Some(d.sample.monotonic_ns);
            if answer_immediately {
                planner.answer_immediately(&d.sample);
            } else {
                planner.on_state(&d.sample, d.received_ns);
            }
            commands.publish(planner);
        })?;
        commands.publish(planner);
        Ok(())
    }

    /// Completes the report with the inboxes' books, stops the solver and writes the report.
    fn finish(&mut self, fatal: Option<&NodeError>, job_tx: &Sender<Job>, report_path: Option<&std::path::Path>) -> Result<(), NodeError> {
        drop(self.checkpoint_writer.take());
        let (ports, planner) = (self.ports, &mut self.planner);
        planner.report.state_outages = ports.state_in.outages();
        planner.report.longest_state_outage_ms = ports.state_in.longest_outage_ms();
        planner.report.publisher_restarts = ports.state_in.publisher_restarts();
        if let Some(e) = fatal {
            planner.report.end = format!("error: {e}");
        }
        planner.finish();
        planner.report.state_latency = ports.state_in.latency();
        planner.report.map_latency = ports.map_in.latency();
        planner.report.flight_log = close_flight_log(planner.log.take(), "planner");
        ports.state_in.add_rejections_to(&mut planner.report.rejected);
        ports.map_in.add_rejections_to(&mut planner.report.rejected);
        // The node checks a limits sample again (for callers without an inbox): its counts are set by
        // `finish` above, these add to them.
        ports.limits_in.add_rejections_to(&mut planner.report.rejected);
        let _ = job_tx.send(Job::Stop);
        if let Some(path) = report_path {
            write_json(path, &planner.report).map_err(io(path.display().to_string()))?;
        }
        let r = &planner.report;
        eprintln!(
            "[planner] stopped: {} states, {} commands ({} late), {} solves ({} late)",
            r.states_received, r.commands_published, r.late_publications, r.solves_started, r.solves_late
        );
        Ok(())
    }
}
