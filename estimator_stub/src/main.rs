//! `estimator_stub`: stands in for the state estimator and the vehicle. It owns the simulated
//! plant (the paper's discrete model, optional process and measurement noise with a seed); every
//! `tick_ms` of wall time it advances the plant one `dT` with the latest actuation answering the
//! previous state and publishes a `StateSample`. It also stands in for the 3D mapping
//! (`world::reveal`): through the whole mission it reveals objects of interest
//! and obstacles of the scenario (the ground truth) as the vehicle comes within `--sensing-range`
//! of them, publishing a new `MapSample` version each time; a scenario without an assessment
//! section is revealed whole at start (the map is known, as in the paper's Figs. 5-6).
//!
//! `--load F` burns the fraction F of one core on a second thread (duty cycle of 10 ms), standing in
//! for a real estimator's CPU use.

use std::path::Path;
use std::process::ExitCode;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

use iceoryx2::prelude::*;
use iceoryx2::waitset::{WaitSetGuard, WaitSetRunResult};
use interfaces::services::{Sender, Topic};
use interfaces::{monotonic_ns, services, ActuationSample, ActuationSource, MapSample, StateSample, LAYOUT_VERSION};
use runtime::cli::EstimatorArgs;
use runtime::inbox::{Inbox, InboxSettings};
use runtime::resume_point::{resume_point_path, ResumePoint, WORDS as RESUME_WORDS};
use runtime::run_report::{
    close_flight_log, flight_log_path, record, write_json, AppliedSource, EstimatorRecord, EstimatorReport, EstimatorTick, FlightLog,
    Histogram,
};
use runtime::wait::{DeadlineTimer, Waiter};
use world::model::dynamics::{AgentModel, AgentState};
use world::scenario::Scenario;

mod map_only;
mod mapping;

use mapping::MapOutput;

fn main() -> ExitCode {
    runtime::cli::run_main("estimator", |a: EstimatorArgs| if a.map_only { map_only::run(&a) } else { run(&a) })
}

/// SplitMix64 with Box-Muller: reproducible Gaussian noise without a dependency.
struct Noise {
    state: u64,
}

impl Noise {
    fn next_u64(&mut self) -> u64 {
        self.state = self.state.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.state;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }
    fn uniform(&mut self) -> f64 {
        ((self.next_u64() >> 11) as f64 + 0.5) / (1u64 << 53) as f64
    }
    fn gaussian(&mut self, sigma: f64) -> f64 {
        if sigma <= 0.0 {
            return 0.0;
        }
        let (u1, u2) = (self.uniform(), self.uniform());
        sigma * (-2.0 * u1.ln()).sqrt() * (2.0 * std::f64::consts::PI * u2).cos()
    }
}

/// The simulated vehicle: `x_t = Phi x_{t-1} + Gamma u_{t-1}` plus optional noise.
struct Plant {
    agent: AgentModel,
    x: AgentState,
    noise: Noise,
    process_sigma_v: f64,
    measurement_sigma_p: f64,
}

impl Plant {
    fn advance(&mut self, u: &[f64; 3]) {
        self.x = self.agent.step(&self.x, u);
        for k in 0..3 {
            self.x.velocity[k] += self.noise.gaussian(self.process_sigma_v);
        }
    }
    fn measured(&mut self) -> AgentState {
        let mut m = self.x;
        for k in 0..3 {
            m.position[k] += self.noise.gaussian(self.measurement_sigma_p);
        }
        m
    }
}

/// Burns `fraction` of one core until `stop`: spin for `fraction * 10 ms`, sleep the rest.
fn spawn_load(fraction: f64, stop: Arc<AtomicBool>) -> Option<std::thread::JoinHandle<()>> {
    if fraction <= 0.0 {
        return None;
    }
    let period = Duration::from_millis(10);
    let busy = period.mul_f64(fraction.min(1.0));
    std::thread::Builder::new()
        .name("load".into())
        .spawn(move || {
            runtime::realtime::normal_current_thread();
            let mut acc = 0u64;
            while !stop.load(Ordering::Relaxed) {
                let t0 = Instant::now();
                while t0.elapsed() < busy {
                    for i in 0..1000u64 {
                        acc = std::hint::black_box(acc.wrapping_mul(6364136223846793005).wrapping_add(i));
                    }
                }
                if let Some(rest) = period.checked_sub(t0.elapsed()) {
                    std::thread::sleep(rest);
                }
            }
        })
        .ok()
}

fn run(a: &EstimatorArgs) -> Result<(), String> {
    a.validate()?;
    let scn = Scenario::load(&a.scenario).map_err(|e| e.to_string())?;
    let tick = Duration::from_secs_f64(a.process.tick_ms * 1e-3);
    let tick_ns = u64::try_from(tick.as_nanos()).unwrap_or(u64::MAX);

    let node = services::create_node("estimator", &a.process.prefix).map_err(|e| e.to_string())?;
    let state_topic = services::state(&node).map_err(|e| e.to_string())?;
    let map_topic = services::map(&node).map_err(|e| e.to_string())?;
    let state_tx = state_topic.sender().map_err(|e| e.to_string())?;
    let map_tx = map_topic.sender().map_err(|e| e.to_string())?;
    let inputs = Inputs::open(&node, a, tick_ns)?;
    let _guards = inputs.attach()?;
    if !inputs.await_listeners(&state_topic, &map_topic, a)? {
        return Ok(());
    }

    let stop = Arc::new(AtomicBool::new(false));
    let load_thread = spawn_load(a.load, stop.clone());
    // After spawning the load thread: it must not inherit the real-time policy.
    runtime::realtime::apply(runtime::realtime::Role::Estimator, a.process.rt_priority);
    let map = MapOutput::new("estimator", &scn, a.sensing_range, map_tx);
    let mut est = Estimator::start(a, &scn, state_tx, map)?;
    eprintln!(
        "[estimator] running (prefix {}, tick {} ms, dT {} s, load {})",
        a.process.prefix, a.process.tick_ms, est.plant.agent.dt, a.load
    );
    est.begin()?;
    let result = est.fly(&inputs, tick_ns, a.max_ticks.unwrap_or(u64::MAX));
    stop.store(true, Ordering::Relaxed);
    if let Some(t) = load_thread {
        let _ = t.join();
    }
    est.finish(&inputs.actuation, a.process.report.as_deref())?;
    result
}

/// What the loop waits on: the actuations, the wake-up mode's timer and the tick's.
struct Inputs {
    actuation: Inbox<ActuationSample>,
    waitset: WaitSet<ipc::Service>,
    waiter: Waiter,
    tick_timer: DeadlineTimer,
}

impl Inputs {
    fn open(node: &Node<ipc::Service>, a: &EstimatorArgs, tick_ns: u64) -> Result<Self, String> {
        // A dead controller is reported (the plant brakes meanwhile: missing_actuations).
        let settings = InboxSettings::watched(tick_ns.saturating_mul(2));
        let actuation = Inbox::<ActuationSample>::open(node, "estimator", settings).map_err(|e| e.to_string())?;
        let waitset = services::waitset().map_err(|e| e.to_string())?;
        let waiter = Waiter::new(a.wake.mode()).map_err(|e| e.to_string())?;
        // The tick is due at a nanosecond time; the WaitSet's own timeout is whole milliseconds.
        let tick_timer = DeadlineTimer::new().map_err(|e| e.to_string())?;
        Ok(Inputs { actuation, waitset, waiter, tick_timer })
    }

    /// Keep the guards while waiting.
    fn attach(&self) -> Result<Vec<WaitSetGuard<'_, '_, ipc::Service>>, String> {
        let mut guards = vec![self.actuation.attach(&self.waitset).map_err(|e| e.to_string())?];
        guards.extend(self.waiter.attach(&self.waitset).map_err(|e| e.to_string())?);
        guards.push(self.tick_timer.attach(&self.waitset).map_err(|e| e.to_string())?);
        Ok(guards)
    }

    /// Start the clock only once the planner and the controller listen (no state is lost).
    /// False when a termination request came first.
    fn await_listeners(&self, state: &Topic<StateSample>, map: &Topic<MapSample>, a: &EstimatorArgs) -> Result<bool, String> {
        let (wanted, timeout) = (a.wait_subscribers, Duration::from_secs_f64(a.startup_timeout_s));
        let t0 = Instant::now();
        while state.subscriber_count() < wanted || map.subscriber_count() < 1 {
            if t0.elapsed() > timeout {
                return Err(format!("{} of {wanted} state subscribers after {timeout:?}", state.subscriber_count()));
            }
            match self.waitset.wait_and_process_once_with_timeout(|_| CallbackProgression::Continue, Duration::from_millis(10)) {
                Ok(WaitSetRunResult::TerminationRequest) | Ok(WaitSetRunResult::Interrupt) => return Ok(false),
                _ => {}
            }
            let _ = self.actuation.discard();
        }
        Ok(true)
    }

    /// Waits for an actuation or the tick due at `due_ns`; false on a termination request.
    fn wait(&self, due_ns: u64, expected_ns: Option<u64>) -> Result<bool, String> {
        let timeout = Duration::from_nanos(due_ns.saturating_sub(monotonic_ns()));
        self.tick_timer.arm_at(due_ns);
        // The timer wakes the WaitSet at the tick; its own timeout (1 ms later) is the backstop.
        let waited = self.waiter.wait(&self.waitset, timeout + Duration::from_millis(1), expected_ns, || self.actuation.has_samples());
        self.tick_timer.disarm();
        match waited {
            Ok(WaitSetRunResult::TerminationRequest) | Ok(WaitSetRunResult::Interrupt) => Ok(false),
            Ok(_) => Ok(true),
            Err(e) => Err(format!("waitset: {e:?}")),
        }
    }
}

/// The plant, its outputs and its books.
struct Estimator {
    plant: Plant,
    map: MapOutput,
    state_tx: Sender<StateSample>,
    /// Every published state is stored here (see [`resumed_state`]).
    resume_point: Option<ResumePoint>,
    /// Per-sample records go to the flight log; only the report's summaries stay in memory.
    log: Option<FlightLog>,
    report: EstimatorReport,
    tick_jitter: Histogram,
    /// Of the state published last.
    sequence: u64,
}

impl Estimator {
    /// The plant at the scenario's start, or where a predecessor left it (`--resume`).
    fn start(a: &EstimatorArgs, scn: &Scenario, state_tx: Sender<StateSample>, map: MapOutput) -> Result<Self, String> {
        let report_path = a.process.report.as_deref();
        let resume_point = match report_path {
            Some(p) => Some(ResumePoint::open(&resume_point_path(p)).map_err(|e| e.to_string())?),
            None => None,
        };
        let resumed = if a.resume { resumed_state(resume_point.as_ref(), report_path) } else { None };
        if let Some((t, _)) = &resumed {
            eprintln!("[estimator] resuming after state {} at {:?}", t.sequence, t.position);
        }
        let noise_state = resumed.as_ref().and_then(|r| r.1).unwrap_or(a.seed);
        let resumed = resumed.map(|r| r.0);
        let x = resumed.as_ref().map_or(AgentState { position: scn.agent.start, velocity: scn.agent.start_velocity }, |t| AgentState {
            position: t.position,
            velocity: t.velocity,
        });
        let plant = Plant {
            agent: scn.agent_model(),
            x,
            noise: Noise { state: noise_state },
            process_sigma_v: a.process_noise,
            measurement_sigma_p: a.measurement_noise,
        };
        let log = match report_path {
            Some(path) => Some(
                FlightLog::open(&flight_log_path(path), resumed.is_some())
                    .map_err(|e| format!("{}: {e}", flight_log_path(path).display()))?,
            ),
            None => None,
        };
        Ok(Estimator {
            plant,
            map,
            state_tx,
            resume_point,
            log,
            report: EstimatorReport { load_fraction: a.load, ..Default::default() },
            tick_jitter: Histogram::new(),
            sequence: resumed.as_ref().map_or(0, |t| t.sequence + 1),
        })
    }

    /// The first map and the first state, before the clock runs.
    fn begin(&mut self) -> Result<(), String> {
        let start = self.plant.x.position;
        self.map.reveal(&start, &mut self.report)?;
        self.publish_state(([0.0; 3], AppliedSource::None))
    }

    /// The IPC loop: one plant step per tick, until SIGTERM, `max_ticks` or an error.
    fn fly(&mut self, inputs: &Inputs, tick_ns: u64, max_ticks: u64) -> Result<(), String> {
        let mut latest: Option<ActuationSample> = None;
        // The actuation answering a state is expected right after it (spin-then-block waits for it).
        let mut published_ns = monotonic_ns();
        let mut next_tick_ns = monotonic_ns().saturating_add(tick_ns);
        while self.sequence < max_ticks {
            if !inputs.wait(next_tick_ns, latest.is_none().then_some(published_ns))? {
                break;
            }
            inputs
                .actuation
                .receive(|d| {
                    record(&mut self.log, &EstimatorRecord::ActuationLatency { us: d.latency_us });
                    if d.sample.state_sequence == self.sequence {
                        latest = Some(d.sample);
                    }
                })
                .map_err(|e| e.to_string())?;
            inputs.actuation.check_liveness(monotonic_ns());
            let now = monotonic_ns();
            if now < next_tick_ns {
                continue;
            }
            let us = (now - next_tick_ns) as f64 * 1e-3;
            self.tick_jitter.record(us);
            record(&mut self.log, &EstimatorRecord::TickJitter { us });
            // Keep the schedule; after a long stall (more than a tick behind) restart it from now.
            next_tick_ns = next_tick_ns.saturating_add(tick_ns);
            if next_tick_ns < now {
                next_tick_ns = now.saturating_add(tick_ns);
            }
            let applied = self.applied(latest.take());
            self.plant.advance(&applied.0);
            self.sequence += 1;
            self.publish_state(applied)?;
            published_ns = monotonic_ns();
            self.map.update_connections();
            let position = self.plant.x.position;
            self.map.reveal(&position, &mut self.report)?;
        }
        Ok(())
    }

    /// The force for this step: the actuation answering the last state, if it came.
    fn applied(&mut self, latest: Option<ActuationSample>) -> ([f64; 3], AppliedSource) {
        match latest {
            Some(act) if act.state_sequence == self.sequence => {
                let source = if act.source == ActuationSource::Hold as u32 { AppliedSource::Hold } else { AppliedSource::Command };
                (act.force, source)
            }
            _ => {
                // No actuation for this step: the vehicle's own failsafe brakes to hover.
                self.report.missing_actuations += 1;
                (self.plant.agent.braking_control(&self.plant.x), AppliedSource::Missing)
            }
        }
    }

    fn publish_state(&mut self, applied: ([f64; 3], AppliedSource)) -> Result<(), String> {
        let (plant, sequence) = (&mut self.plant, self.sequence);
        let m = plant.measured();
        let s = StateSample {
            layout_version: LAYOUT_VERSION,
            valid: 1,
            sequence,
            monotonic_ns: monotonic_ns(),
            sim_time_s: sequence as f64 * plant.agent.dt,
            position: m.position,
            velocity: m.velocity,
            // The stub knows its error: the measurement noise it adds (the velocity is the plant's).
            position_sigma_m: plant.measurement_sigma_p,
        };
        self.state_tx.send(&s).map_err(|e| e.to_string())?;
        self.report.states_published += 1;
        let tick = EstimatorTick {
            sequence,
            sim_time_s: s.sim_time_s,
            position: plant.x.position,
            velocity: plant.x.velocity,
            applied_force: applied.0,
            applied_source: applied.1,
        };
        if let Some(r) = self.resume_point.as_mut() {
            r.store(&encode_resume(&tick, plant.noise.state));
        }
        record(&mut self.log, &EstimatorRecord::Tick(tick));
        Ok(())
    }

    /// Completes the report with the inbox's books and writes it.
    fn finish(mut self, actuation: &Inbox<ActuationSample>, report_path: Option<&Path>) -> Result<(), String> {
        let report = &mut self.report;
        actuation.add_rejections_to(&mut report.rejected);
        report.actuation_outages = actuation.outages();
        report.publisher_restarts = actuation.publisher_restarts();
        report.tick_jitter = self.tick_jitter.summary();
        report.actuation_latency = actuation.latency();
        report.flight_log = close_flight_log(self.log.take(), "estimator");
        if let Some(path) = report_path {
            write_json(path, &*report).map_err(|e| format!("{}: {e}", path.display()))?;
        }
        eprintln!("[estimator] stopped after {} states, {} missing actuations", report.states_published, report.missing_actuations);
        Ok(())
    }
}

/// A restarted stub (`--resume`, as the launcher's supervisor starts it) flies on from the last
/// state its predecessor published, with the sequence after it: the vehicle neither teleports nor
/// rewinds. That state is in the resume point (every publication is stored there); the flight
/// log, which loses up to its last second on a kill, is only the fallback.
fn resumed_state(resume_point: Option<&ResumePoint>, report_path: Option<&Path>) -> Option<(EstimatorTick, Option<u64>)> {
    let from_point = resume_point.and_then(|r| r.load()).map(decode_resume);
    let from_log = report_path.and_then(|p| runtime::run_report::last_estimator_tick(&flight_log_path(p)));
    match (from_point, from_log) {
        (Some(p), Some(l)) if l.sequence > p.0.sequence => Some((l, None)),
        (Some(p), _) => Some(p),
        (None, l) => l.map(|l| (l, None)),
    }
}

/// The resume point's record of one published state: its tick and the noise generator's state.
fn encode_resume(t: &EstimatorTick, noise_state: u64) -> [u64; RESUME_WORDS] {
    let mut w = [0u64; RESUME_WORDS];
    w[0] = t.sequence;
    w[1] = t.sim_time_s.to_bits();
    for k in 0..3 {
        w[2 + k] = t.position[k].to_bits();
        w[5 + k] = t.velocity[k].to_bits();
        w[8 + k] = t.applied_force[k].to_bits();
    }
    w[11] = match t.applied_source {
        AppliedSource::None => 0,
        AppliedSource::Command => 1,
        AppliedSource::Hold => 2,
        AppliedSource::Missing => 3,
    };
    w[12] = noise_state;
    w
}

fn decode_resume(w: [u64; RESUME_WORDS]) -> (EstimatorTick, Option<u64>) {
    let v = |i: usize| [f64::from_bits(w[i]), f64::from_bits(w[i + 1]), f64::from_bits(w[i + 2])];
    let source = match w[11] {
        1 => AppliedSource::Command,
        2 => AppliedSource::Hold,
        3 => AppliedSource::Missing,
        _ => AppliedSource::None,
    };
    let tick = EstimatorTick {
        sequence: w[0],
        sim_time_s: f64::from_bits(w[1]),
        position: v(2),
        velocity: v(5),
        applied_force: v(8),
        applied_source: source,
    };
    (tick, Some(w[12]))
}
