//! The `sar_link` process: iceoryx2 subscribers of the allow-listed services in, Zenoh
//! publications out. It runs at normal priority (never `SCHED_FIFO`), off the IPC core when given
//! `--cpus`, and a publication never blocks it (Zenoh drops under congestion), so the vehicle's
//! real-time processes do not wait for it or the network.

use std::collections::BTreeMap;
use std::path::PathBuf;
use std::time::{Duration, Instant};

use iceoryx2::prelude::*;
use iceoryx2::waitset::WaitSetRunResult;
use interfaces::services::{self, Receiver, ServiceError};
use interfaces::validate::{validate_command, validate_coverage, validate_map, validate_state, RejectCounters};
use interfaces::{monotonic_ns, MapSample};
use runtime::cli::LinkArgs;
use runtime::run_report::{Histogram, LatencySummary};
use serde::Serialize;
use zenoh::qos::{CongestionControl, Priority};
use zenoh::Wait;

use crate::keys::{Topic, VehicleId, VehicleIdError};
use crate::wire::{as_bytes, realtime_ns, Envelope, WireSample, ENVELOPE_LEN};
use crate::zenoh_config::{self, ConfigError, Role};

/// The link's settings, checked once.
#[derive(Clone, Debug, PartialEq)]
pub struct LinkSettings {
    pub prefix: String,
    pub vehicle: VehicleId,
    pub zenoh_config: Option<PathBuf>,
    pub connect: Option<String>,
    /// Smallest interval between two publications per topic (0: every sample) [ms].
    pub min_period_ms: BTreeMap<Topic, u64>,
    /// The latest map is published again after this long without a new one [ms], > 0.
    pub map_period_ms: u64,
    pub cpus: Vec<usize>,
    pub report: Option<PathBuf>,
}

/// Why the link did not start, or stopped.
#[derive(Debug, thiserror::Error)]
pub enum LinkError {
    #[error("--vehicle: {0}")]
    Vehicle(#[from] VehicleIdError),
    #[error("--{flag} {value}: {reason}")]
    Flag { flag: &'static str, value: String, reason: String },
    #[error(transparent)]
    Config(#[from] ConfigError),
    #[error("zenoh: {0}")]
    Zenoh(String),
    #[error(transparent)]
    Service(#[from] ServiceError),
    #[error("iceoryx2: {0}")]
    Ipc(String),
    #[error("{path}: cannot write the report: {source}")]
    Report {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
}

impl LinkSettings {
    pub fn from_args(a: &LinkArgs) -> Result<Self, LinkError> {
        let vehicle = VehicleId::new(&a.vehicle)?;
        if a.map_period_ms == 0 {
            return Err(LinkError::Flag { flag: "map-period-ms", value: "0".into(), reason: "must be > 0".into() });
        }
        if let Some(e) = &a.connect {
            zenoh_config::check_endpoint(e)?;
        }
        let cpus = match &a.cpus {
            Some(list) => runtime::realtime::parse_cpu_list("--cpus", list).map_err(|e| LinkError::Flag {
                flag: "cpus",
                value: list.clone(),
                reason: e.to_string(),
            })?,
            None => vec![],
        };
        let min_period_ms = BTreeMap::from([
            (Topic::State, a.state_period_ms),
            (Topic::Plan, a.plan_period_ms),
            (Topic::Map, 0),
            (Topic::Coverage, a.coverage_period_ms),
        ]);
        Ok(LinkSettings {
            prefix: a.prefix.clone(),
            vehicle,
            zenoh_config: a.zenoh_config.clone(),
            connect: a.connect.clone(),
            min_period_ms,
            map_period_ms: a.map_period_ms,
            cpus,
            report: a.report.clone(),
        })
    }
}

/// Per topic: what was published, skipped and refused.
#[derive(Clone, Debug, Default, Serialize)]
pub struct TopicReport {
    pub key: String,
    pub published: u64,
    /// Payload and envelope bytes handed to Zenoh (its own headers come on top: docs/station.md).
    pub bytes: u64,
    pub bytes_per_s: f64,
    /// Samples left out by the topic's `--*-period-ms`.
    pub skipped_by_rate: u64,
    pub send_errors: u64,
    /// On-board sample publication to its hand-over to Zenoh [us].
    pub to_link_us: LatencySummary,
}

/// The link's report (`--report`).
#[derive(Clone, Debug, Default, Serialize)]
pub struct LinkReport {
    pub vehicle: String,
    pub wall_s: f64,
    pub topics: BTreeMap<String, TopicReport>,
    /// On-board samples that failed validation (never published).
    pub rejected: BTreeMap<String, u64>,
    pub end: String,
}

struct Outbound {
    topic: Topic,
    publisher: zenoh::pubsub::Publisher<'static>,
    sequence: u64,
    last_sent: Option<Instant>,
    min_period: Duration,
    report: TopicReport,
    latency: Histogram,
}

impl Outbound {
    /// Publishes `sample` (stamped `sample_ns` on board) unless the rate limit says not yet;
    /// `force` ignores the limit (the map's periodic repeat).
    fn send<T: WireSample>(&mut self, sample: &T, sample_ns: u64, force: bool) {
        let now = Instant::now();
        if !force && self.last_sent.is_some_and(|t| now.duration_since(t) < self.min_period) {
            self.report.skipped_by_rate += 1;
            return;
        }
        self.sequence += 1;
        let envelope =
            Envelope { topic: self.topic.id(), link_sequence: self.sequence, monotonic_ns: monotonic_ns(), realtime_ns: realtime_ns() };
        let bytes = as_bytes(sample);
        match self.publisher.put(bytes).attachment(envelope.encode().to_vec()).wait() {
            Ok(()) => {
                self.report.published += 1;
                self.report.bytes += (bytes.len() + ENVELOPE_LEN) as u64;
                self.latency.record(envelope.monotonic_ns.saturating_sub(sample_ns) as f64 * 1e-3);
            }
            Err(_) => self.report.send_errors += 1,
        }
        self.last_sent = Some(now);
    }
}

fn subscribe<T: std::fmt::Debug + ZeroCopySend + Copy + 'static>(
    topic: Result<services::Topic<T>, ServiceError>,
) -> Result<Receiver<T>, ServiceError> {
    topic?.receiver()
}

/// The on-board subscribers (the state's once the first command is in).
struct Inputs {
    state: Option<Receiver<interfaces::StateSample>>,
    command: Receiver<interfaces::CommandSample>,
    map: Receiver<MapSample>,
    coverage: Receiver<interfaces::CoverageSample>,
}

#[derive(Default)]
struct Rejects {
    state: RejectCounters,
    command: RejectCounters,
    map: RejectCounters,
    coverage: RejectCounters,
}

/// What the loop keeps between wake-ups.
#[derive(Default)]
struct LoopState {
    latest_map: Option<(MapSample, Instant)>,
    rejects: Rejects,
    commands: u64,
}

/// Waits and forwards until a stop (`Some(why)`), or, when `with_state` is false, until the first
/// command has been forwarded (`None`).
fn run_loop(
    rx: &Inputs,
    outbound: &mut BTreeMap<Topic, Outbound>,
    st: &mut LoopState,
    map_period: Duration,
    with_state: bool,
) -> Result<Option<String>, LinkError> {
    let waitset = services::waitset()?;
    let ipc = |e: &dyn std::fmt::Debug| LinkError::Ipc(format!("{e:?}"));
    let _g1 = waitset.attach_notification(rx.command.listener()).map_err(|e| ipc(&e))?;
    let _g2 = waitset.attach_notification(rx.map.listener()).map_err(|e| ipc(&e))?;
    let _g3 = waitset.attach_notification(rx.coverage.listener()).map_err(|e| ipc(&e))?;
    let _g4 = waitset.attach_interval(Duration::from_millis(250)).map_err(|e| ipc(&e))?;
    let _g5 = match (&rx.state, with_state) {
        (Some(state), true) => Some(waitset.attach_notification(state.listener()).map_err(|e| ipc(&e))?),
        _ => None,
    };
    loop {
        match waitset.wait_and_process_once_with_timeout(|_| CallbackProgression::Continue, Duration::from_secs(1)) {
            Ok(WaitSetRunResult::TerminationRequest) | Ok(WaitSetRunResult::Interrupt) => {
                return Ok(Some("stopped (SIGINT/SIGTERM)".to_string()))
            }
            Ok(_) => {}
            Err(e) => return Ok(Some(format!("error: waitset: {e:?}"))),
        }
        let mut drained = Ok(0);
        if let (Some(state), true) = (&rx.state, with_state) {
            drained = drained.and(state.drain(|x| match validate_state(&x, monotonic_ns()) {
                Ok(()) => outbound.get_mut(&Topic::State).expect("every topic").send(&x, x.monotonic_ns, false),
                Err(r) => st.rejects.state.record("link", "state", r),
            }));
        }
        drained = drained.and(rx.command.drain(|x| match validate_command(&x, monotonic_ns()) {
            Ok(()) => {
                st.commands += 1;
                outbound.get_mut(&Topic::Plan).expect("every topic").send(&x, x.monotonic_ns, false)
            }
            Err(r) => st.rejects.command.record("link", "command", r),
        }));
        drained = drained.and(rx.coverage.drain(|x| match validate_coverage(&x, monotonic_ns()) {
            Ok(()) => outbound.get_mut(&Topic::Coverage).expect("every topic").send(&x, x.monotonic_ns, false),
            Err(r) => st.rejects.coverage.record("link", "coverage", r),
        }));
        drained = drained.and(rx.map.drain(|x| match validate_map(&x, monotonic_ns()) {
            Ok(()) if st.latest_map.is_none_or(|(m, _)| x.version > m.version) => {
                outbound.get_mut(&Topic::Map).expect("every topic").send(&x, x.monotonic_ns, true);
                st.latest_map = Some((x, Instant::now()));
            }
            Ok(()) => {}
            Err(r) => st.rejects.map.record("link", "map", r),
        }));
        if let Err(e) = drained {
            return Ok(Some(format!("error: {e}")));
        }
        if let Some((m, at)) = st.latest_map.as_mut() {
            if at.elapsed() >= map_period {
                outbound.get_mut(&Topic::Map).expect("every topic").send(&*m, m.monotonic_ns, true);
                *at = Instant::now();
            }
        }
        if !with_state && st.commands > 0 {
            return Ok(None);
        }
    }
}

/// `sar_link ...`: until SIGINT / SIGTERM.
pub fn run(a: &LinkArgs) -> Result<(), LinkError> {
    let s = LinkSettings::from_args(a)?;
    // Before Zenoh starts its threads: they inherit the affinity.
    if !s.cpus.is_empty() {
        runtime::realtime::pin_current_thread(&s.cpus).map_err(|e| LinkError::Flag {
            flag: "cpus",
            value: a.cpus.clone().unwrap_or_default(),
            reason: e.to_string(),
        })?;
    }
    let config = zenoh_config::load(Role::Vehicle, s.zenoh_config.as_deref(), s.connect.as_deref())?;
    let session = zenoh::open(config).wait().map_err(|e| LinkError::Zenoh(format!("cannot open the session: {e}")))?;
    let mut outbound = BTreeMap::new();
    for topic in Topic::ALL {
        let publisher = session
            .declare_publisher(topic.key(&s.vehicle))
            .congestion_control(CongestionControl::Drop)
            // The state is what an operator needs first; a map or a coverage sample can wait.
            .priority(if topic == Topic::State { Priority::InteractiveHigh } else { Priority::Data })
            .express(topic == Topic::State)
            .wait()
            .map_err(|e| LinkError::Zenoh(format!("{}: cannot declare the publisher: {e}", topic.key(&s.vehicle))))?;
        let report = TopicReport { key: topic.key(&s.vehicle), ..Default::default() };
        let min_period = Duration::from_millis(s.min_period_ms[&topic]);
        outbound.insert(topic, Outbound { topic, publisher, sequence: 0, last_sent: None, min_period, report, latency: Histogram::new() });
    }

    // Subscribers only: the link never publishes on board.
    let node = services::create_node("link", &s.prefix)?;
    let command_rx = subscribe(services::command(&node))?;
    let map_rx = subscribe(services::map(&node))?;
    let coverage_rx = subscribe(services::coverage(&node))?;
    eprintln!(
        "[link] {} publishing sar/{}/{{state,plan,map,coverage}} (prefix {}, {})",
        s.vehicle,
        s.vehicle,
        s.prefix,
        s.zenoh_config.as_ref().map_or_else(|| "built-in loopback configuration".to_string(), |p| p.display().to_string())
    );

    let t0 = Instant::now();
    let mut rx = Inputs { state: None, command: command_rx, map: map_rx, coverage: coverage_rx };
    let mut st = LoopState::default();
    let map_period = Duration::from_millis(s.map_period_ms);
    // The state's subscriber comes after the first command: the estimator starts once its vehicle's
    // own readers have subscribed, and the link must not be counted among them (a link that
    // cannot start would hold the vehicle). The first state it sees is the one after.
    let end = match run_loop(&rx, &mut outbound, &mut st, map_period, false)? {
        Some(end) => end,
        None => {
            rx.state = Some(subscribe(services::state(&node))?);
            run_loop(&rx, &mut outbound, &mut st, map_period, true)?.unwrap_or_default()
        }
    };
    let wall_s = t0.elapsed().as_secs_f64();
    let mut report = LinkReport { vehicle: s.vehicle.to_string(), wall_s, end: end.clone(), ..Default::default() };
    for (topic, mut o) in outbound {
        o.report.bytes_per_s = if wall_s > 0.0 { o.report.bytes as f64 / wall_s } else { 0.0 };
        o.report.to_link_us = o.latency.summary();
        report.topics.insert(topic.as_str().to_string(), o.report);
    }
    let r = &st.rejects;
    for (name, counters) in [("state", &r.state), ("command", &r.command), ("map", &r.map), ("coverage", &r.coverage)] {
        for (reason, n) in counters.nonzero() {
            report.rejected.insert(format!("{name}: {}", reason.as_str()), n);
        }
    }
    eprintln!("[link] {end}: {} samples published in {wall_s:.1} s", report.topics.values().map(|t| t.published).sum::<u64>());
    if let Some(path) = &s.report {
        let json = serde_json::to_vec_pretty(&report).expect("the report serialises");
        runtime::write_atomic(path, &json).map_err(|source| LinkError::Report { path: path.clone(), source })?;
    }
    drop(session);
    if end.starts_with("error") {
        return Err(LinkError::Ipc(end));
    }
    Ok(())
}
