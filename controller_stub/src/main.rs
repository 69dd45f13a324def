//! `controller_stub`: stands in for the flight controller. For every state it expects the command
//! answering that state before the state's deadline (`deadline_fraction * tick_ms` after the
//! state's timestamp) and forwards its force to the plant as an `ActuationSample`. If no fresh
//! command has arrived by the deadline it holds (brakes to hover from the measured state) and
//! counts a deadline miss. It measures the per-hop latencies it sees (estimator -> controller,
//! planner -> controller) and state publication -> command reception.

use std::path::Path;
use std::process::ExitCode;
use std::time::Duration;

use iceoryx2::prelude::*;
use iceoryx2::waitset::{WaitSetGuard, WaitSetRunResult};
use interfaces::services::Sender;
use interfaces::{monotonic_ns, services, ActuationSample, ActuationSource, CommandSample, Phase, StateSample, LAYOUT_VERSION};
use runtime::cli::ControllerArgs;
use runtime::inbox::{Delivery, Inbox, InboxSettings};
use runtime::run_report::{
    close_flight_log, flight_log_path, record, write_json, ControllerRecord, ControllerReport, ControllerTick, FlightLog, Histogram,
    MissKind, MissRecord,
};
use runtime::wait::Waiter;
use runtime::Timing;
use world::model::dynamics::{AgentModel, AgentState};
use world::scenario::Scenario;

fn main() -> ExitCode {
    runtime::cli::run_main("controller", |a: ControllerArgs| run(&a))
}

type BoxError = Box<dyn std::error::Error>;

fn run(a: &ControllerArgs) -> Result<(), BoxError> {
    let scn = Scenario::load(&a.scenario).map_err(|e| e.to_string())?;
    let timing = a.process.timing()?;
    let node = services::create_node("controller", &a.process.prefix)?;
    let ports = Ports::open(&node, a, timing)?;
    let _guards = ports.attach()?;
    runtime::realtime::apply(runtime::realtime::Role::Controller, a.process.rt_priority);
    let mut controller = Controller::new(&ports, scn.agent_model(), timing, a)?;
    eprintln!(
        "[controller] ready (prefix {}, deadline {:.0} ms after each state)",
        a.process.prefix,
        timing.deadline_offset_ns() as f64 * 1e-6
    );
    controller.serve()?;
    controller.finish(a.process.report.as_deref())
}

/// The controller's inputs and its output.
struct Ports {
    command_in: Inbox<CommandSample>,
    actuation_tx: Sender<ActuationSample>,
    state_in: Inbox<StateSample>,
    waitset: WaitSet<ipc::Service>,
    waiter: Waiter,
}

impl Ports {
    fn open(node: &Node<ipc::Service>, a: &ControllerArgs, timing: Timing) -> Result<Self, BoxError> {
        // A dead estimator or planner is reported, not waited for silently.
        let watched = InboxSettings::watched(2 * timing.tick_ns());
        // The state subscriber last: the estimator starts its clock once it sees it, and by then the
        // command listener must exist (a notification sent before a listener exists wakes nobody).
        let command_in = Inbox::<CommandSample>::open(node, "controller", watched)?;
        let actuation_tx = services::actuation(node)?.sender()?;
        let state_in = Inbox::<StateSample>::open(node, "controller", watched)?;
        let waitset = services::waitset()?;
        let waiter = Waiter::new(a.wake.mode())?;
        Ok(Ports { command_in, actuation_tx, state_in, waitset, waiter })
    }

    /// Keep the guards while waiting.
    fn attach(&self) -> Result<Vec<WaitSetGuard<'_, '_, ipc::Service>>, BoxError> {
        let mut guards = vec![self.state_in.attach(&self.waitset)?, self.command_in.attach(&self.waitset)?];
        guards.extend(self.waiter.attach(&self.waitset)?);
        Ok(guards)
    }

    /// Caps a wait at the state inbox's liveness check, and at the command inbox's while states come.
    fn liveness_timeout(&self, timeout: Duration, now: u64) -> Duration {
        // The command watch is only checked while states come (`check_liveness`), so only then may
        // it set the wait; otherwise its overdue deadline would turn this wait into a spin.
        let mut timeout = timeout.min(self.state_in.time_to_check(now));
        if !self.state_in.is_silent() {
            timeout = timeout.min(self.command_in.time_to_check(now));
        }
        timeout
    }

    fn check_liveness(&self) {
        let now = monotonic_ns();
        // Commands are missed only while states come (without states nothing is due).
        if !self.state_in.check_liveness(now) {
            self.command_in.check_liveness(now);
        }
    }
}

/// The state being answered.
struct Current {
    sequence: u64,
    state: AgentState,
    deadline_ns: u64,
    answered: bool,
}

impl Current {
    /// Answers with the newest command if it is for this state and came by the deadline; drops a
    /// command that is stale.
    fn apply(&mut self, latest: &mut Option<(CommandSample, u64)>, phase: &mut Phase, out: &mut Output) -> Result<(), String> {
        let Some((c, received)) = *latest else { return Ok(()) };
        if c.state_sequence == self.sequence && !self.answered {
            *latest = None;
            if received <= self.deadline_ns {
                *phase = Phase::from_wire(c.phase).unwrap_or(*phase);
                self.answered = true;
                out.report.commands_applied += 1;
                out.send(self, c.force, ActuationSource::Command, c.sequence, *phase)?;
            } else {
                out.report.late_commands += 1;
                out.miss(self, MissKind::LateCommand, received - self.deadline_ns);
            }
        } else if c.state_sequence < self.sequence || (c.state_sequence == self.sequence && self.answered) {
            *latest = None;
            out.report.stale_commands += 1;
        }
        Ok(())
    }
}

/// The actuations sent and the books kept.
struct Output<'p> {
    actuation_tx: &'p Sender<ActuationSample>,
    actuation_sequence: u64,
    report: ControllerReport,
    /// Per-sample records go to the flight log; only these summaries stay in memory.
    log: Option<FlightLog>,
    /// State publication -> command received, beside the inboxes' per-hop latencies.
    state_to_command: Histogram,
}

impl Output<'_> {
    fn send(&mut self, cur: &Current, force: [f64; 3], source: ActuationSource, command_sequence: u64, phase: Phase) -> Result<(), String> {
        self.actuation_sequence += 1;
        let act = ActuationSample {
            layout_version: LAYOUT_VERSION,
            source: source as u32,
            sequence: self.actuation_sequence,
            state_sequence: cur.sequence,
            command_sequence,
            monotonic_ns: monotonic_ns(),
            force,
            phase: phase as u32,
            reserved: 0,
        };
        let sent = self.actuation_tx.send(&act).map_err(|e| e.to_string());
        // After the send: the record does not delay the actuation.
        let tick = ControllerTick { state_sequence: cur.sequence, source: source.into(), force };
        record(&mut self.log, &ControllerRecord::Tick(tick));
        sent
    }

    fn miss(&mut self, cur: &Current, kind: MissKind, after_deadline_ns: u64) {
        let miss = MissRecord { state_sequence: cur.sequence, kind, after_deadline_us: after_deadline_ns as f64 * 1e-3 };
        record(&mut self.log, &ControllerRecord::Miss(miss));
    }
}

/// What the controller knows between wake-ups.
struct Controller<'p> {
    ports: &'p Ports,
    agent: AgentModel,
    timing: Timing,
    current: Option<Current>,
    /// The newest command received and when.
    latest_command: Option<(CommandSample, u64)>,
    phase: Phase,
    out: Output<'p>,
}

impl<'p> Controller<'p> {
    fn new(ports: &'p Ports, agent: AgentModel, timing: Timing, a: &ControllerArgs) -> Result<Self, String> {
        let log = match &a.process.report {
            // A restarted controller (`--resume`) goes on after its predecessor's records.
            Some(path) => {
                Some(FlightLog::open(&flight_log_path(path), a.resume).map_err(|e| format!("{}: {e}", flight_log_path(path).display()))?)
            }
            None => None,
        };
        let out = Output {
            actuation_tx: &ports.actuation_tx,
            actuation_sequence: 0,
            report: ControllerReport::default(),
            log,
            state_to_command: Histogram::new(),
        };
        Ok(Controller { ports, agent, timing, current: None, latest_command: None, phase: Phase::Hold, out })
    }

    /// The IPC loop, until SIGTERM or an error.
    fn serve(&mut self) -> Result<(), BoxError> {
        let ports = self.ports;
        let mut new_states = Vec::with_capacity(interfaces::services::QOS.subscriber_max_buffer_size);
        loop {
            let now = monotonic_ns();
            let timeout = ports.liveness_timeout(self.timeout(now), now);
            match ports
                .waiter
                .wait(&ports.waitset, timeout, self.expected_ns(), || ports.command_in.has_samples() || ports.state_in.has_samples())
            {
                Ok(WaitSetRunResult::TerminationRequest) | Ok(WaitSetRunResult::Interrupt) => return Ok(()),
                Ok(_) => {}
                Err(e) => return Err(format!("waitset: {e:?}").into()),
            }
            ports.command_in.receive(|d| self.on_command(d))?;
            new_states.clear();
            ports.state_in.receive(|d| {
                self.out.report.states_received += 1;
                record(&mut self.out.log, &ControllerRecord::StateLatency { us: d.latency_us });
                new_states.push(d.sample);
            })?;
            for s in new_states.drain(..) {
                self.on_state(&s)?;
            }
            self.answer_or_hold()?;
            ports.check_liveness();
        }
    }

    /// Until the deadline of the state being answered.
    fn timeout(&self, now: u64) -> Duration {
        match &self.current {
            Some(c) if !c.answered => Duration::from_nanos(c.deadline_ns.saturating_sub(now)),
            _ => Duration::from_secs(1),
        }
    }

    /// Expected next: the command right after the state it answers, else the next state.
    fn expected_ns(&self) -> Option<u64> {
        self.current.as_ref().map(|c| {
            let state_ns = c.deadline_ns.saturating_sub(self.timing.deadline_offset_ns());
            if c.answered {
                state_ns + self.timing.tick_ns()
            } else {
                state_ns
            }
        })
    }

    fn on_command(&mut self, d: Delivery<CommandSample>) {
        let out = &mut self.out;
        out.report.commands_received += 1;
        let state_to_command_us = d.received_ns.saturating_sub(d.sample.state_monotonic_ns) as f64 * 1e-3;
        out.state_to_command.record(state_to_command_us);
        record(&mut out.log, &ControllerRecord::Command { latency_us: d.latency_us, state_to_command_us });
        self.latest_command = Some((d.sample, d.received_ns));
    }

    /// A new state: the one being answered is answered now or missed.
    fn on_state(&mut self, s: &StateSample) -> Result<(), String> {
        if let Some(cur) = self.current.as_mut() {
            // A command for the state being answered is applied first (it may have arrived with
            // the next state in one wake-up).
            cur.apply(&mut self.latest_command, &mut self.phase, &mut self.out)?;
            if !cur.answered {
                // The next state came before any command: this one was missed.
                self.out.report.deadline_misses += 1;
                self.out.miss(cur, MissKind::NextState, monotonic_ns().saturating_sub(cur.deadline_ns));
            }
        }
        self.current = Some(Current {
            sequence: s.sequence,
            state: AgentState { position: s.position, velocity: s.velocity },
            deadline_ns: s.monotonic_ns + self.timing.deadline_offset_ns(),
            answered: false,
        });
        Ok(())
    }

    /// Answers the current state with its command, or holds once its deadline has passed.
    fn answer_or_hold(&mut self) -> Result<(), String> {
        let Some(cur) = self.current.as_mut() else { return Ok(()) };
        cur.apply(&mut self.latest_command, &mut self.phase, &mut self.out)?;
        let now = monotonic_ns();
        if !cur.answered && now >= cur.deadline_ns {
            // No fresh command by the deadline: brake to hover.
            cur.answered = true;
            self.out.report.deadline_misses += 1;
            let u = self.agent.braking_control(&cur.state);
            self.out.send(cur, u, ActuationSource::Hold, 0, self.phase)?;
            self.out.miss(cur, MissKind::Deadline, now - cur.deadline_ns);
        }
        Ok(())
    }

    /// Completes the report with the inboxes' books and writes it.
    fn finish(self, report_path: Option<&Path>) -> Result<(), BoxError> {
        let (ports, mut out) = (self.ports, self.out);
        let (state_in, command_in, report) = (&ports.state_in, &ports.command_in, &mut out.report);
        report.state_outages = state_in.outages();
        report.command_outages = command_in.outages();
        report.longest_command_outage_ms = command_in.longest_outage_ms();
        report.publisher_restarts = state_in.publisher_restarts() + command_in.publisher_restarts();
        state_in.add_rejections_to(&mut report.rejected);
        command_in.add_rejections_to(&mut report.rejected);
        report.state_latency = state_in.latency();
        report.command_latency = command_in.latency();
        report.state_to_command = out.state_to_command.summary();
        report.flight_log = close_flight_log(out.log.take(), "controller");
        if let Some(path) = report_path {
            write_json(path, &*report).map_err(|e| format!("{}: {e}", path.display()))?;
        }
        eprintln!(
            "[controller] stopped: {} states, {} commands applied, {} deadline misses, {} late commands",
            report.states_received, report.commands_applied, report.deadline_misses, report.late_commands
        );
        Ok(())
    }
}
