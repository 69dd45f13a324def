//! `controller_stub`: stands in for the flight controller. For every state it expects the command
//! answering that state before the state's deadline (`deadline_fraction * tick_ms` after the
//! state's timestamp) and forwards its force to the plant as an `ActuationSample`. If no fresh
//! command has arrived by the deadline it holds (brakes to hover from the measured state) and
//! counts a deadline miss. It measures the per-hop latencies it sees (estimator -> controller,
//! planner -> controller) and state publication -> command reception.

use std::process::ExitCode;
use std::time::Duration;

use iceoryx2::waitset::WaitSetRunResult;
use interfaces::validate::{validate_command, validate_state, RejectCounters, SequenceCheck};
use interfaces::{monotonic_ns, services, ActuationSample, ActuationSource, CommandSample, Phase, LAYOUT_VERSION};
use runtime::cli::ControllerArgs;
use runtime::run_report::{
    add_rejections, close_flight_log, flight_log_path, record, write_json, ControllerRecord, ControllerReport, ControllerTick, FlightLog,
    Histogram, MissKind, MissRecord,
};
use runtime::Timing;
use world::model::dynamics::AgentState;
use world::scenario::Scenario;

fn main() -> ExitCode {
    runtime::cli::run_main("controller", |a: ControllerArgs| run(&a))
}

/// The state being answered.
struct Current {
    sequence: u64,
    state: AgentState,
    deadline_ns: u64,
    answered: bool,
}

fn run(a: &ControllerArgs) -> Result<(), Box<dyn std::error::Error>> {
    let scn = Scenario::load(&a.scenario).map_err(|e| e.to_string())?;
    let prefix = &a.prefix;
    let timing = Timing::checked(a.tick_ms, a.deadline_fraction)?;
    let report_path = a.report.clone();
    let agent = scn.agent_model();

    let node = services::create_node("controller", prefix).map_err(|e| e.to_string())?;
    let state_topic = services::state(&node).map_err(|e| e.to_string())?;
    let command_topic = services::command(&node).map_err(|e| e.to_string())?;
    let actuation_topic = services::actuation(&node).map_err(|e| e.to_string())?;
    // The state subscriber last: the estimator starts its clock once it sees it, and by then the
    // command listener must exist (a notification sent before a listener exists wakes nobody).
    let command_rx = command_topic.receiver().map_err(|e| e.to_string())?;
    let actuation_tx = actuation_topic.sender().map_err(|e| e.to_string())?;
    let state_rx = state_topic.receiver().map_err(|e| e.to_string())?;
    let waitset = services::waitset().map_err(|e| e.to_string())?;
    let _g1 = waitset.attach_notification(state_rx.listener()).map_err(|e| format!("{e:?}"))?;
    let _g2 = waitset.attach_notification(command_rx.listener()).map_err(|e| format!("{e:?}"))?;
    let waiter = runtime::wait::Waiter::new(a.wake.mode())?;
    let _g3 = waiter.attach(&waitset)?;

    runtime::realtime::apply(runtime::realtime::Role::Controller, a.rt_priority);
    let mut report = ControllerReport::default();
    // Per-sample records go to the flight log; only these summaries stay in memory.
    let mut log = match &report_path {
        // A restarted controller (`--resume`) goes on after its predecessor's records.
        Some(path) => {
            Some(FlightLog::open(&flight_log_path(path), a.resume).map_err(|e| format!("{}: {e}", flight_log_path(path).display()))?)
        }
        None => None,
    };
    let (mut state_latency, mut command_latency, mut state_to_command) = (Histogram::new(), Histogram::new(), Histogram::new());
    let (mut state_rejects, mut command_rejects) = (RejectCounters::default(), RejectCounters::default());
    let (mut state_seq, mut command_seq) = (SequenceCheck::default(), SequenceCheck::default());
    let mut current: Option<Current> = None;
    // The newest command received and when.
    let mut latest_command: Option<(CommandSample, u64)> = None;
    let mut phase = Phase::Hold;
    let mut actuation_sequence = 0u64;
    // A dead estimator or planner is reported, not waited for silently.
    let mut state_watch = runtime::liveness::InputWatch::new("controller", "state", 2 * timing.tick_ns());
    let mut command_watch = runtime::liveness::InputWatch::new("controller", "command", 2 * timing.tick_ns());

    let mut send = |cur: &Current,
                    force: [f64; 3],
                    source: ActuationSource,
                    command_sequence: u64,
                    phase: Phase,
                    log: &mut Option<FlightLog>|
     -> Result<(), String> {
        actuation_sequence += 1;
        let act = ActuationSample {
            layout_version: LAYOUT_VERSION,
            source: source as u32,
            sequence: actuation_sequence,
            state_sequence: cur.sequence,
            command_sequence,
            monotonic_ns: monotonic_ns(),
            force,
            phase: phase as u32,
            reserved: 0,
        };
        let sent = actuation_tx.send(&act).map_err(|e| e.to_string());
        // After the send: the record does not delay the actuation.
        let tick = ControllerTick { state_sequence: cur.sequence, source: source.into(), force };
        record(log, &ControllerRecord::Tick(tick));
        sent
    };

    let mut new_states = Vec::with_capacity(interfaces::services::QOS.subscriber_max_buffer_size);
    eprintln!("[controller] ready (prefix {prefix}, deadline {:.0} ms after each state)", timing.deadline_offset_ns() as f64 * 1e-6);
    loop {
        let now = monotonic_ns();
        let timeout = match &current {
            Some(c) if !c.answered => Duration::from_nanos(c.deadline_ns.saturating_sub(now)),
            _ => Duration::from_secs(1),
        };
        // The command watch is only checked while states come (below), so only then may it set
        // the wait; otherwise its overdue deadline would turn this wait into a spin.
        let mut timeout = timeout.min(state_watch.time_to_check(now));
        if !state_watch.is_silent() {
            timeout = timeout.min(command_watch.time_to_check(now));
        }
        // Expected next: the command right after the state it answers, else the next state.
        let expected = current.as_ref().map(|c| {
            let state_ns = c.deadline_ns.saturating_sub(timing.deadline_offset_ns());
            if c.answered {
                state_ns + timing.tick_ns()
            } else {
                state_ns
            }
        });
        match waiter.wait(&waitset, timeout, expected, || command_rx.has_samples() || state_rx.has_samples()) {
            Ok(WaitSetRunResult::TerminationRequest) | Ok(WaitSetRunResult::Interrupt) => break,
            Ok(_) => {}
            Err(e) => return Err(format!("waitset: {e:?}").into()),
        }
        command_rx
            .drain(|c| {
                let now = monotonic_ns();
                match validate_command(&c, now).and_then(|_| command_seq.accept_stamped(c.sequence, c.monotonic_ns)) {
                    Ok(restarted) => {
                        if restarted {
                            eprintln!("[controller] the command publisher restarted (sequence {})", c.sequence);
                        }
                        command_watch.seen(now);
                        report.commands_received += 1;
                        let latency_us = now.saturating_sub(c.monotonic_ns) as f64 * 1e-3;
                        let state_to_command_us = now.saturating_sub(c.state_monotonic_ns) as f64 * 1e-3;
                        command_latency.record(latency_us);
                        state_to_command.record(state_to_command_us);
                        record(&mut log, &ControllerRecord::Command { latency_us, state_to_command_us });
                        latest_command = Some((c, now));
                    }
                    Err(r) => command_rejects.record("controller", "command", r),
                }
            })
            .map_err(|e| e.to_string())?;
        new_states.clear();
        state_rx
            .drain(|s| {
                let now = monotonic_ns();
                match validate_state(&s, now).and_then(|_| state_seq.accept_stamped(s.sequence, s.monotonic_ns)) {
                    Ok(restarted) => {
                        if restarted {
                            eprintln!("[controller] the state publisher restarted (sequence {})", s.sequence);
                        }
                        state_watch.seen(now);
                        report.states_received += 1;
                        let us = now.saturating_sub(s.monotonic_ns) as f64 * 1e-3;
                        state_latency.record(us);
                        record(&mut log, &ControllerRecord::StateLatency { us });
                        new_states.push(s);
                    }
                    Err(r) => state_rejects.record("controller", "state", r),
                }
            })
            .map_err(|e| e.to_string())?;
        // A command for the state being answered is applied first (it may have arrived with the
        // next state in one wake-up).
        let mut apply = |cur: &mut Current,
                         latest: &mut Option<(CommandSample, u64)>,
                         phase: &mut Phase,
                         report: &mut ControllerReport,
                         log: &mut Option<FlightLog>|
         -> Result<(), String> {
            if let Some((c, received)) = *latest {
                if c.state_sequence == cur.sequence && !cur.answered {
                    *latest = None;
                    if received <= cur.deadline_ns {
                        *phase = Phase::from_wire(c.phase).unwrap_or(*phase);
                        cur.answered = true;
                        report.commands_applied += 1;
                        send(cur, c.force, ActuationSource::Command, c.sequence, *phase, log)?;
                    } else {
                        report.late_commands += 1;
                        let miss = MissRecord {
                            state_sequence: cur.sequence,
                            kind: MissKind::LateCommand,
                            after_deadline_us: (received - cur.deadline_ns) as f64 * 1e-3,
                        };
                        record(log, &ControllerRecord::Miss(miss));
                    }
                } else if c.state_sequence < cur.sequence || (c.state_sequence == cur.sequence && cur.answered) {
                    *latest = None;
                    report.stale_commands += 1;
                }
            }
            Ok(())
        };
        for s in new_states.drain(..) {
            if let Some(cur) = current.as_mut() {
                apply(cur, &mut latest_command, &mut phase, &mut report, &mut log)?;
                if !cur.answered {
                    // The next state came before any command: this one was missed.
                    report.deadline_misses += 1;
                    let miss = MissRecord {
                        state_sequence: cur.sequence,
                        kind: MissKind::NextState,
                        after_deadline_us: monotonic_ns().saturating_sub(cur.deadline_ns) as f64 * 1e-3,
                    };
                    record(&mut log, &ControllerRecord::Miss(miss));
                }
            }
            current = Some(Current {
                sequence: s.sequence,
                state: AgentState { position: s.position, velocity: s.velocity },
                deadline_ns: s.monotonic_ns + timing.deadline_offset_ns(),
                answered: false,
            });
        }
        if let Some(cur) = current.as_mut() {
            apply(cur, &mut latest_command, &mut phase, &mut report, &mut log)?;
            let now = monotonic_ns();
            if !cur.answered && now >= cur.deadline_ns {
                // No fresh command by the deadline: brake to hover.
                cur.answered = true;
                report.deadline_misses += 1;
                let u = agent.braking_control(&cur.state);
                send(cur, u, ActuationSource::Hold, 0, phase, &mut log)?;
                let miss = MissRecord {
                    state_sequence: cur.sequence,
                    kind: MissKind::Deadline,
                    after_deadline_us: (now - cur.deadline_ns) as f64 * 1e-3,
                };
                record(&mut log, &ControllerRecord::Miss(miss));
            }
        }
        let now = monotonic_ns();
        // Commands are missed only while states come (without states nothing is due).
        if !state_watch.check(now) {
            command_watch.check(now);
        }
    }
    report.state_outages = state_watch.outages;
    report.command_outages = command_watch.outages;
    report.longest_command_outage_ms = command_watch.longest_outage_ms;
    report.publisher_restarts = state_seq.restarts() + command_seq.restarts();
    add_rejections(&mut report.rejected, "state", &state_rejects);
    add_rejections(&mut report.rejected, "command", &command_rejects);
    report.state_latency = state_latency.summary();
    report.command_latency = command_latency.summary();
    report.state_to_command = state_to_command.summary();
    report.flight_log = close_flight_log(log.take(), "controller");
    if let Some(path) = &report_path {
        write_json(path, &report).map_err(|e| format!("{}: {e}", path.display()))?;
    }
    eprintln!(
        "[controller] stopped: {} states, {} commands applied, {} deadline misses, {} late commands",
        report.states_received, report.commands_applied, report.deadline_misses, report.late_commands
    );
    Ok(())
}
