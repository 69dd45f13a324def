//! The planner process: the IPC loop around [`PlannerNode`] (states and maps in, commands out, on
//! the deadline of each state), the solver thread, the checkpoint writer and the report.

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
    let prefix = &a.process.prefix;
    let timing = a.process.timing()?;
    let report_path = a.process.report.clone();
    let mut settings = NodeSettings::new(timing, &scenario);
    settings.await_vehicle_limits = a.await_vehicle_limits;
    settings.vehicle_limit_fraction = a.vehicle_limit_fraction;
    let options = a.plan.options()?;
    let (solve_delay_ms, inject_failure, inject_panic) = (a.solve_delay_ms, a.inject_solver_failure, a.inject_solver_panic);
    let solver_cpus = runtime::realtime::parse_cpu_list("--solver-cpus", &a.solver_cpus)?;
    let checkpoint_path = a.checkpoint.clone();
    let resume_from = match &checkpoint_path {
        None => None,
        Some(path) => checkpoint::load(path, &scenario.name).unwrap_or_else(|e| {
            eprintln!("[planner] checkpoint not used, starting the mission afresh: {e}");
            None
        }),
    };

    let node = services::create_node("planner", prefix)?;
    let map_in = Inbox::<MapSample>::open(&node, "planner", InboxSettings::unsequenced())?;
    // History 1: the driver's one sample reaches this subscriber even when published before it.
    let limits_in = Inbox::<VehicleLimitsSample>::open(&node, "planner", InboxSettings::unsequenced())?;
    let command_tx = services::command(&node)?.sender()?;
    let coverage_tx = services::coverage(&node)?.sender()?;
    let mut coverage = CoveragePublisher::new(scenario.camera.fov_deg);
    // The state subscriber last: the estimator starts its clock once it sees it.
    let state_in = Inbox::<StateSample>::open(&node, "planner", InboxSettings::watched(2 * timing.tick_ns()))?;

    let (job_tx, job_rx) = unbounded();
    let (outcome_tx, outcome_rx) = unbounded();
    let (wake_tx, wake_rx) = wake_pair().map_err(io("wake pair"))?;
    let worker = Worker::new(scenario.clone(), options.clone(), WorkerHooks { solve_delay_ms, inject_failure, inject_panic });
    let solver_thread = crate::pipeline::solver::spawn(worker, solver_cpus, job_rx, outcome_tx, wake_tx).map_err(io("solver thread"))?;
    let checkpoint_writer = match &checkpoint_path {
        Some(path) => Some(CheckpointWriter::spawn(path.clone()).map_err(io("checkpoint thread"))?),
        None => None,
    };
    let mut planner = PlannerNode::new(settings, scenario, options, job_tx.clone());
    if let Some(path) = &report_path {
        let log = runtime::run_report::flight_log_path(path);
        // Resumed from a checkpoint: go on after the crashed run's records.
        planner.log = Some(FlightLog::open(&log, resume_from.is_some()).map_err(io(log.display().to_string()))?);
    }
    planner.report.solver_failure_injected = inject_failure;
    if inject_failure {
        eprintln!("[planner] test hook: every P2 solve fails (--inject-solver-failure)");
    }
    if let Some(cp) = &resume_from {
        planner.resume(cp);
        eprintln!(
            "[planner] resuming from the checkpoint: assessment {}, {} of {} cuboids visited, {} search steps",
            if cp.assessment_done { "done" } else { "not done" },
            cp.visited_count(),
            cp.cuboids.len(),
            cp.search_steps
        );
    }
    // After spawning the solver thread: it must not inherit the real-time policy.
    runtime::realtime::apply(runtime::realtime::Role::Planner, a.process.rt_priority);

    let waitset = services::waitset()?;
    let _g1 = state_in.attach(&waitset)?;
    let _g2 = map_in.attach(&waitset)?;
    let _g3 = waitset.attach_notification(&wake_rx).map_err(|e| NodeError::Ipc(format!("{e:?}")))?;
    let _g5 = limits_in.attach(&waitset)?;
    let waiter = runtime::wait::Waiter::new(a.wake.mode())?;
    let _g4 = waiter.attach(&waitset)?;
    let answer_immediately = a.answer_immediately;
    planner.set_loop_mission(a.loop_mission);
    // The next state is expected one tick after the last (spin-then-block waits for it).
    let mut last_state_ns: Option<u64> = None;
    let mut command_sequence = 0u64;
    eprintln!("[planner] ready (prefix {prefix}, tick {} ms, deadline {:.0} %)", timing.tick_ms, timing.deadline_fraction * 100.0);
    if a.await_vehicle_limits {
        eprintln!("[planner] holding until the vehicle's limits arrive on {}", services::VEHICLE_LIMITS);
    }
    let mut fatal: Option<NodeError> = None;
    'run: loop {
        let now = monotonic_ns();
        let timeout = planner.next_wake(now).min(state_in.time_to_check(now));
        let expected = last_state_ns.map(|t| t + timing.tick_ns());
        match waiter.wait(&waitset, timeout, expected, || state_in.has_samples()) {
            Ok(WaitSetRunResult::TerminationRequest) | Ok(WaitSetRunResult::Interrupt) => break,
            Ok(_) => {}
            Err(e) => return Err(NodeError::Ipc(format!("waitset: {e:?}"))),
        }
        wake_rx.drain();
        let now = monotonic_ns();
        loop {
            match outcome_rx.try_recv() {
                Ok(o) => planner.on_outcome(o, now),
                Err(TryRecvError::Empty) => break,
                // Only a panic ends the solver thread before the stop job: without it the node
                // would answer every state with a fallback for ever, so stop and say why (the
                // panic message is above in stderr); the launcher reports the exit.
                Err(TryRecvError::Disconnected) => {
                    fatal = Some(NodeError::Solver(
                        "the solver thread stopped unexpectedly (it panicked; its message is above): no plan can be made".to_string(),
                    ));
                    break 'run;
                }
            }
        }
        if let Some(e) = planner.solver_hang(now) {
            fatal = Some(NodeError::Solver(e));
            break 'run;
        }
        // Before the states: a sample that arrived with a state applies to it.
        limits_in.receive(|d| {
            if !answer_immediately {
                planner.on_vehicle_limits(&d.sample, d.received_ns);
            }
        })?;
        map_in.receive(|d| {
            record(&mut planner.log, &PlannerRecord::MapLatency { us: d.latency_us });
            if !answer_immediately {
                planner.on_map(&d.sample, d.received_ns);
            }
        })?;
        let mut publish_error = None;
        let mut publish = |planner: &mut PlannerNode| {
            while let Some((mut cmd, tick)) = planner.poll(monotonic_ns()) {
                command_sequence += 1;
                cmd.sequence = command_sequence;
                cmd.monotonic_ns = monotonic_ns();
                if let Err(e) = command_tx.send(&cmd) {
                    publish_error = Some(e.to_string());
                }
                planner.published(&cmd, tick);
            }
        };
        state_in.receive(|d| {
            if d.restarted {
                planner.state_publisher_restarted();
            }
            record(&mut planner.log, &PlannerRecord::StateLatency { us: d.latency_us });
            last_state_ns = Some(d.sample.monotonic_ns);
            if answer_immediately {
                planner.answer_immediately(&d.sample);
            } else {
                planner.on_state(&d.sample, d.received_ns);
            }
            publish(&mut planner);
        })?;
        publish(&mut planner);
        coverage.maybe_send(&coverage_tx, planner.mission(), monotonic_ns());
        if let Some(e) = publish_error {
            eprintln!("[planner] {e}");
        }
        state_in.check_liveness(monotonic_ns());
        if let (Some(w), Some(cp)) = (&checkpoint_writer, planner.checkpoint()) {
            w.write(cp);
        }
    }
    drop(checkpoint_writer);
    planner.report.state_outages = state_in.outages();
    planner.report.longest_state_outage_ms = state_in.longest_outage_ms();
    planner.report.publisher_restarts = state_in.publisher_restarts();
    if let Some(e) = &fatal {
        planner.report.end = format!("error: {e}");
    }
    planner.finish();
    planner.report.state_latency = state_in.latency();
    planner.report.map_latency = map_in.latency();
    planner.report.flight_log = close_flight_log(planner.log.take(), "planner");
    state_in.add_rejections_to(&mut planner.report.rejected);
    map_in.add_rejections_to(&mut planner.report.rejected);
    // The node checks a limits sample again (for callers without an inbox): its counts are set by
    // `finish` above, these add to them.
    limits_in.add_rejections_to(&mut planner.report.rejected);
    let _ = job_tx.send(Job::Stop);
    if let Some(path) = &report_path {
        write_json(path, &planner.report).map_err(io(path.display().to_string()))?;
    }
    eprintln!(
        "[planner] stopped: {} states, {} commands ({} late), {} solves ({} late)",
        planner.report.states_received,
        planner.report.commands_published,
        planner.report.late_publications,
        planner.report.solves_started,
        planner.report.solves_late
    );
    // A long P1 or P2 solve may still be running: it holds no iceoryx2 resources, so it is not
    // waited for beyond a moment (the ports and the node are dropped when this function returns).
    let deadline = std::time::Instant::now() + Duration::from_millis(500);
    while !solver_thread.is_finished() && std::time::Instant::now() < deadline {
        std::thread::sleep(Duration::from_millis(10));
    }
    fatal.map_or(Ok(()), Err)
}
