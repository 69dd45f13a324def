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

use std::process::ExitCode;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

use iceoryx2::prelude::*;
use iceoryx2::waitset::WaitSetRunResult;
use interfaces::validate::{validate_actuation, RejectCounters, SequenceCheck};
use interfaces::{monotonic_ns, services, ActuationSample, ActuationSource, StateSample, LAYOUT_VERSION};
use runtime::cli::EstimatorArgs;
use runtime::resume_point::{resume_point_path, ResumePoint, WORDS as RESUME_WORDS};
use runtime::run_report::{
    add_rejections, close_flight_log, flight_log_path, record, write_json, AppliedSource, EstimatorRecord, EstimatorReport, EstimatorTick,
    FlightLog, Histogram,
};
use world::model::dynamics::{AgentModel, AgentState};
use world::scenario::Scenario;

mod map_only;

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
    let (prefix, tick_ms, load, sensing_range) = (&a.prefix, a.tick_ms, a.load, a.sensing_range);
    let report_path = a.report.clone();
    let startup_timeout = Duration::from_secs_f64(a.startup_timeout_s);
    let (wait_subscribers, max_ticks) = (a.wait_subscribers, a.max_ticks.unwrap_or(u64::MAX));
    let tick = Duration::from_secs_f64(tick_ms * 1e-3);

    let node = services::create_node("estimator", prefix).map_err(|e| e.to_string())?;
    let state_topic = services::state(&node).map_err(|e| e.to_string())?;
    let map_topic = services::map(&node).map_err(|e| e.to_string())?;
    let actuation_topic = services::actuation(&node).map_err(|e| e.to_string())?;
    let state_tx = state_topic.sender().map_err(|e| e.to_string())?;
    let map_tx = map_topic.sender().map_err(|e| e.to_string())?;
    let actuation_rx = actuation_topic.receiver().map_err(|e| e.to_string())?;
    let waitset = services::waitset().map_err(|e| e.to_string())?;
    let _guard = waitset.attach_notification(actuation_rx.listener()).map_err(|e| format!("{e:?}"))?;
    let waiter = runtime::wait::Waiter::new(a.wake.mode()).map_err(|e| e.to_string())?;
    let _timer_guard = waiter.attach(&waitset).map_err(|e| e.to_string())?;
    // The tick is due at a nanosecond time; the WaitSet's own timeout is whole milliseconds.
    let tick_timer = runtime::wait::DeadlineTimer::new().map_err(|e| e.to_string())?;
    let _tick_guard = tick_timer.attach(&waitset).map_err(|e| e.to_string())?;

    // Start the clock only once the planner and the controller listen (no state is lost).
    let t0 = Instant::now();
    while state_topic.subscriber_count() < wait_subscribers || map_topic.subscriber_count() < 1 {
        if t0.elapsed() > startup_timeout {
            return Err(format!("{} of {wait_subscribers} state subscribers after {startup_timeout:?}", state_topic.subscriber_count()));
        }
        match waitset.wait_and_process_once_with_timeout(|_| CallbackProgression::Continue, Duration::from_millis(10)) {
            Ok(WaitSetRunResult::TerminationRequest) | Ok(WaitSetRunResult::Interrupt) => return Ok(()),
            _ => {}
        }
        let _ = actuation_rx.drain(|_| {});
    }

    let stop = Arc::new(AtomicBool::new(false));
    let load_thread = spawn_load(load, stop.clone());
    // After spawning the load thread: it must not inherit the real-time policy.
    runtime::realtime::apply(runtime::realtime::Role::Estimator, a.rt_priority);
    // A restarted stub (`--resume`, as the launcher's supervisor starts it) flies on from the last
    // state its predecessor published, with the sequence after it: the vehicle neither teleports
    // nor rewinds. That state is in the resume point (every publication is stored there); the
    // flight log, which loses up to its last second on a kill, is only the fallback.
    let mut resume_point = match &report_path {
        Some(p) => Some(ResumePoint::open(&resume_point_path(p)).map_err(|e| e.to_string())?),
        None => None,
    };
    let resumed: Option<(EstimatorTick, Option<u64>)> = if a.resume {
        let from_point = resume_point.as_ref().and_then(|r| r.load()).map(decode_resume);
        let from_log = report_path.as_ref().and_then(|p| runtime::run_report::last_estimator_tick(&flight_log_path(p)));
        match (from_point, from_log) {
            (Some(p), Some(l)) if l.sequence > p.0.sequence => Some((l, None)),
            (Some(p), _) => Some(p),
            (None, l) => l.map(|l| (l, None)),
        }
    } else {
        None
    };
    if let Some((t, _)) = &resumed {
        eprintln!("[estimator] resuming after state {} at {:?}", t.sequence, t.position);
    }
    let noise_state = resumed.as_ref().and_then(|r| r.1).unwrap_or(a.seed);
    let resumed = resumed.map(|r| r.0);
    let mut plant = Plant {
        agent: scn.agent_model(),
        x: resumed.as_ref().map_or(AgentState { position: scn.agent.start, velocity: scn.agent.start_velocity }, |t| AgentState {
            position: t.position,
            velocity: t.velocity,
        }),
        noise: Noise { state: noise_state },
        process_sigma_v: a.process_noise,
        measurement_sigma_p: a.measurement_noise,
    };
    // A mission with an assessment maps as it flies; one without knows its map (Figs. 5-6).
    let mut mapping = world::reveal::MapReveal::new(&scn, scn.assessment.is_some().then_some(sensing_range));
    let mut report = EstimatorReport { load_fraction: load, ..Default::default() };
    // Per-sample records go to the flight log; only these summaries stay in memory.
    let mut log = match &report_path {
        Some(path) => Some(
            FlightLog::open(&flight_log_path(path), resumed.is_some()).map_err(|e| format!("{}: {e}", flight_log_path(path).display()))?,
        ),
        None => None,
    };
    let (mut tick_jitter, mut actuation_latency) = (Histogram::new(), Histogram::new());
    let mut rejects = RejectCounters::default();
    let mut seq_check = SequenceCheck::default();
    let mut latest: Option<ActuationSample> = None;
    let mut sequence = resumed.as_ref().map_or(0, |t| t.sequence + 1);
    // A dead controller is reported (the plant brakes meanwhile: missing_actuations).
    let mut actuation_watch = runtime::liveness::InputWatch::new("estimator", "actuation", 2 * tick.as_nanos() as u64);

    let mut publish_state = |plant: &mut Plant,
                             sequence: u64,
                             report: &mut EstimatorReport,
                             log: &mut Option<FlightLog>,
                             applied: ([f64; 3], AppliedSource)|
     -> Result<(), String> {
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
        state_tx.send(&s).map_err(|e| e.to_string())?;
        report.states_published += 1;
        let tick = EstimatorTick {
            sequence,
            sim_time_s: s.sim_time_s,
            position: plant.x.position,
            velocity: plant.x.velocity,
            applied_force: applied.0,
            applied_source: applied.1,
        };
        if let Some(r) = resume_point.as_mut() {
            r.store(&encode_resume(&tick, plant.noise.state));
        }
        record(log, &EstimatorRecord::Tick(tick));
        Ok(())
    };
    let mut reveal = |position: &[f64; 3], report: &mut EstimatorReport| -> Result<(), String> {
        let Some(mut m) = mapping.update(position) else { return Ok(()) };
        m.monotonic_ns = monotonic_ns();
        map_tx.send(&m).map_err(|e| e.to_string())?;
        let (objects, obstacles) = mapping.revealed();
        report.maps_published += 1;
        report.map_version = m.version;
        report.objects_revealed = objects;
        report.obstacles_revealed = obstacles;
        eprintln!(
            "[estimator] map v{}: {} of {} objects, {} of {} obstacles",
            m.version,
            objects,
            scn.objects.len(),
            obstacles,
            scn.obstacles.len()
        );
        Ok(())
    };

    eprintln!("[estimator] running (prefix {prefix}, tick {tick_ms} ms, dT {} s, load {load})", plant.agent.dt);
    let start = plant.x.position;
    reveal(&start, &mut report)?;
    publish_state(&mut plant, sequence, &mut report, &mut log, ([0.0; 3], AppliedSource::None))?;
    // The actuation answering a state is expected right after it (spin-then-block waits for it).
    let mut published_ns = monotonic_ns();
    let tick_ns = u64::try_from(tick.as_nanos()).unwrap_or(u64::MAX);
    let mut next_tick_ns = monotonic_ns().saturating_add(tick_ns);
    let mut result = Ok(());
    while sequence < max_ticks {
        let timeout = Duration::from_nanos(next_tick_ns.saturating_sub(monotonic_ns()));
        let expected = latest.is_none().then_some(published_ns);
        tick_timer.arm_at(next_tick_ns);
        // The timer wakes the WaitSet at the tick; its own timeout (1 ms later) is the backstop.
        let waited = waiter.wait(&waitset, timeout + Duration::from_millis(1), expected, || actuation_rx.has_samples());
        tick_timer.disarm();
        match waited {
            Ok(WaitSetRunResult::TerminationRequest) | Ok(WaitSetRunResult::Interrupt) => break,
            Ok(_) => {}
            Err(e) => {
                result = Err(format!("waitset: {e:?}"));
                break;
            }
        }
        let drained = actuation_rx.drain(|act| {
            let now = monotonic_ns();
            match validate_actuation(&act, now).and_then(|_| seq_check.accept_stamped(act.sequence, act.monotonic_ns)) {
                Ok(restarted) => {
                    if restarted {
                        eprintln!("[estimator] the actuation publisher restarted (sequence {})", act.sequence);
                    }
                    actuation_watch.seen(now);
                    let us = now.saturating_sub(act.monotonic_ns) as f64 * 1e-3;
                    actuation_latency.record(us);
                    record(&mut log, &EstimatorRecord::ActuationLatency { us });
                    if act.state_sequence == sequence {
                        latest = Some(act);
                    }
                }
                Err(r) => rejects.record("estimator", "actuation", r),
            }
        });
        if let Err(e) = drained {
            result = Err(e.to_string());
            break;
        }
        actuation_watch.check(monotonic_ns());
        let now = monotonic_ns();
        if now < next_tick_ns {
            continue;
        }
        let us = (now - next_tick_ns) as f64 * 1e-3;
        tick_jitter.record(us);
        record(&mut log, &EstimatorRecord::TickJitter { us });
        // Keep the schedule; after a long stall (more than a tick behind) restart it from now.
        next_tick_ns = next_tick_ns.saturating_add(tick_ns);
        if next_tick_ns < now {
            next_tick_ns = now.saturating_add(tick_ns);
        }
        let applied = match latest.take() {
            Some(act) if act.state_sequence == sequence => {
                let source = if act.source == ActuationSource::Hold as u32 { AppliedSource::Hold } else { AppliedSource::Command };
                (act.force, source)
            }
            _ => {
                // No actuation for this step: the vehicle's own failsafe brakes to hover.
                report.missing_actuations += 1;
                (plant.agent.braking_control(&plant.x), AppliedSource::Missing)
            }
        };
        plant.advance(&applied.0);
        sequence += 1;
        if let Err(e) = publish_state(&mut plant, sequence, &mut report, &mut log, applied) {
            result = Err(e);
            break;
        }
        published_ns = monotonic_ns();
        // A restarted planner gets the current map (published only on change) at once.
        map_tx.update_connections();
        let position = plant.x.position;
        if let Err(e) = reveal(&position, &mut report) {
            result = Err(e);
            break;
        }
    }
    stop.store(true, Ordering::Relaxed);
    if let Some(t) = load_thread {
        let _ = t.join();
    }
    add_rejections(&mut report.rejected, "actuation", &rejects);
    report.actuation_outages = actuation_watch.outages;
    report.publisher_restarts = seq_check.restarts();
    report.tick_jitter = tick_jitter.summary();
    report.actuation_latency = actuation_latency.summary();
    report.flight_log = close_flight_log(log.take(), "estimator");
    if let Some(path) = &report_path {
        write_json(path, &report).map_err(|e| format!("{}: {e}", path.display()))?;
    }
    eprintln!("[estimator] stopped after {} states, {} missing actuations", report.states_published, report.missing_actuations);
    result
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
