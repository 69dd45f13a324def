//! The `sar_station` process: a Zenoh router with subscribers only, the inbox's checks, the view.

use std::collections::BTreeMap;
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use crossbeam::channel::{bounded, RecvTimeoutError, TrySendError};
use link::ingest::Inbox;
use link::keys::Topic;
use link::wire::realtime_ns;
use link::zenoh_config::{self, ConfigError, Role};
use runtime::run_report::LatencySummary;
use serde::Serialize;
use zenoh::Wait;

use crate::settings::{SettingsError, StationArgs, StationSettings};
use crate::view::Fleet;

/// Why the station did not start, or stopped.
#[derive(Debug, thiserror::Error)]
pub enum StationError {
    #[error(transparent)]
    Settings(#[from] SettingsError),
    #[error(transparent)]
    Config(#[from] ConfigError),
    #[error("zenoh: {0}")]
    Zenoh(String),
    #[error("viewer: {0}")]
    Viewer(String),
    #[error("{path}: cannot write the report: {source}")]
    Report {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
}

/// One received Zenoh sample, as the subscriber's callback hands it over.
struct Received {
    key: String,
    payload: Vec<u8>,
    attachment: Option<Vec<u8>>,
}

/// Per vehicle and topic, in the report.
#[derive(Clone, Debug, Default, Serialize)]
pub struct TopicStats {
    pub accepted: u64,
    pub bytes: u64,
    pub bytes_per_s: f64,
    pub drops: BTreeMap<String, u64>,
    pub link_restarts: u64,
}

/// Per vehicle, in the report.
#[derive(Clone, Debug, Default, Serialize)]
pub struct VehicleStats {
    pub topics: BTreeMap<String, TopicStats>,
    /// State published on the vehicle to accepted at the station [us].
    pub state_latency_us: LatencySummary,
    pub phase: Option<String>,
    pub cuboids_visited: u32,
    pub cuboids_total: u32,
    pub map_version: u32,
    pub map_objects: u32,
    pub map_obstacles: u32,
    /// Faces with search cuboids, and how many of them are fully searched.
    pub faces: u32,
    pub faces_searched: u32,
    pub last_position: Option<[f64; 3]>,
}

/// The station's report (`--report`): rewritten every 2 s and at exit.
#[derive(Clone, Debug, Default, Serialize)]
pub struct StationReport {
    pub viewer_url: String,
    pub wall_s: f64,
    pub vehicles: BTreeMap<String, VehicleStats>,
    /// Samples on keys outside `sar/<vehicle>/<topic>` of the allow-list.
    pub foreign_keys: u64,
    /// Samples lost because the station's queue was full (it fell behind).
    pub queue_overflows: u64,
    pub end: String,
}

static STOP: AtomicBool = AtomicBool::new(false);

extern "C" fn on_signal(_: libc::c_int) {
    STOP.store(true, Ordering::SeqCst);
}

fn report(s: &StationSettings, inbox: &Inbox, fleet: &Fleet, wall_s: f64, overflows: u64, end: &str) -> StationReport {
    let mut r = StationReport {
        viewer_url: s.viewer_url(),
        wall_s,
        foreign_keys: inbox.foreign_keys,
        queue_overflows: overflows,
        end: end.into(),
        ..Default::default()
    };
    for ((vehicle, topic), c) in &inbox.topics {
        let v = r.vehicles.entry(vehicle.to_string()).or_default();
        v.topics.insert(
            topic.as_str().into(),
            TopicStats {
                accepted: c.accepted,
                bytes: c.bytes,
                bytes_per_s: if wall_s > 0.0 { c.bytes as f64 / wall_s } else { 0.0 },
                drops: c.drops.clone(),
                link_restarts: c.link_restarts,
            },
        );
    }
    for (id, view) in &fleet.vehicles {
        let v = r.vehicles.entry(id.to_string()).or_default();
        v.state_latency_us = view.state_latency.summary();
        if let Some(c) = &view.plan {
            v.phase = interfaces::Phase::from_wire(c.phase).map(|p| p.as_str().to_string());
            (v.cuboids_visited, v.cuboids_total) = (c.cuboids_visited, c.cuboids_total);
        }
        if let Some(m) = &view.map {
            (v.map_version, v.map_objects, v.map_obstacles) = (m.version, m.object_count, m.obstacle_count);
        }
        if let Some(c) = &view.coverage {
            let faces = c.faces[..c.object_count as usize].iter().flatten().filter(|f| f.total > 0);
            for f in faces {
                v.faces += 1;
                v.faces_searched += u32::from(f.visited == f.total);
            }
        }
        v.last_position = view.state.map(|s| s.position);
    }
    r
}

fn write_report(path: &std::path::Path, r: &StationReport) -> Result<(), StationError> {
    let json = serde_json::to_vec_pretty(r).expect("the report serialises");
    runtime::write_atomic(path, &json).map_err(|source| StationError::Report { path: path.to_path_buf(), source })
}

/// The viewer's layout: the 3D view of the mission takes most of the page, the status panels and
/// the plots beside it; the viewer's own side panels are hidden and its timeline collapsed.
fn layout() -> rerun::blueprint::Blueprint {
    use rerun::blueprint::components::PanelState;
    use rerun::blueprint::{
        Blueprint, BlueprintPanel, Horizontal, SelectionPanel, Spatial3DView, TextDocumentView, TimePanel, TimeSeriesView, Vertical,
    };
    let side = Vertical::new([
        TextDocumentView::new("status").with_origin("status").into(),
        TimeSeriesView::new("metrics").with_origin("metrics").into(),
    ]);
    let root = Horizontal::new([Spatial3DView::new("mission").with_origin("world").into(), side.into()]).with_column_shares([3.0, 1.0]);
    Blueprint::new(root)
        .with_blueprint_panel(BlueprintPanel::new().with_state(PanelState::Hidden))
        .with_selection_panel(SelectionPanel::new().with_state(PanelState::Hidden))
        .with_time_panel(TimePanel::new().with_state(PanelState::Collapsed))
}

/// `sar_station ...`: until SIGINT / SIGTERM or `--duration-s`.
pub fn run(args: StationArgs) -> Result<(), StationError> {
    let s = StationSettings::new(args)?;
    let a = &s.args;
    // SAFETY: the handler only stores to an atomic (async-signal-safe).
    unsafe {
        libc::signal(libc::SIGINT, on_signal as *const () as libc::sighandler_t);
        libc::signal(libc::SIGTERM, on_signal as *const () as libc::sighandler_t);
    }

    let memory_limit = rerun::MemoryLimit::from_bytes(a.memory_limit_mib * 1024 * 1024);
    // The page's own origin may read the stream (the default allows only localhost and rerun's
    // site; a station bound to a ground-network address serves a page of that origin).
    let server = rerun::ServerOptions {
        memory_limit,
        cors_allowed_origins: vec![format!("http://{}:{}", a.bind, a.web_port)],
        ..Default::default()
    };
    let grpc = rerun::grpc_server::GrpcServerSink::new(&a.bind, a.grpc_port, server).map_err(|e| StationError::Viewer(e.to_string()))?;
    let mut sinks: Vec<Box<dyn rerun::sink::LogSink>> = vec![Box::new(grpc)];
    if let Some(path) = &a.record {
        if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
            let _ = std::fs::create_dir_all(dir);
        }
        let file = rerun::sink::FileSink::new(path).map_err(|e| StationError::Viewer(format!("{}: {e}", path.display())))?;
        sinks.push(Box::new(file));
    }
    let rec = rerun::RecordingStreamBuilder::new("sar_station").set_sinks(sinks).map_err(|e| StationError::Viewer(e.to_string()))?;
    let archive = std::env::temp_dir().join(format!("sar-station-viewer-{}.zip", std::process::id()));
    crate::viewer_assets::write_archive(&archive, &format!("http://{}:{}", a.bind, a.grpc_port))
        .map_err(|e| StationError::Viewer(e.to_string()))?;
    let web = rerun::serve_web_viewer(rerun::web_viewer::WebViewerConfig {
        bind_ip: a.bind.clone(),
        web_port: a.web_port.into(),
        connect_to: vec![format!("rerun+http://{}:{}/proxy", a.bind, a.grpc_port)],
        open_browser: false,
        assets_archive_path: Some(archive.clone()),
        ..Default::default()
    })
    .map_err(|e| StationError::Viewer(e.to_string()));
    // The server has read the archive.
    let _ = std::fs::remove_file(&archive);
    let _web = web?;
    rec.log_static("world", &rerun::ViewCoordinates::RIGHT_HAND_Z_UP()).map_err(|e| StationError::Viewer(e.to_string()))?;
    layout().send(&rec, rerun::blueprint::BlueprintActivation::default()).map_err(|e| StationError::Viewer(e.to_string()))?;

    let config = zenoh_config::load(Role::Station, a.zenoh_config.as_deref(), a.listen.as_deref())?;
    let session = zenoh::open(config).wait().map_err(|e| StationError::Zenoh(format!("cannot open the session: {e}")))?;
    let (tx, rx) = bounded::<Received>(4096);
    let overflows = std::sync::Arc::new(std::sync::atomic::AtomicU64::new(0));
    let mut subscribers = Vec::new();
    for topic in Topic::ALL {
        let (tx, overflows) = (tx.clone(), overflows.clone());
        let sub = session
            .declare_subscriber(topic.key_all_vehicles())
            .callback(move |sample| {
                let r = Received {
                    key: sample.key_expr().as_str().to_string(),
                    payload: sample.payload().to_bytes().into_owned(),
                    attachment: sample.attachment().map(|a| a.to_bytes().into_owned()),
                };
                // Never block Zenoh's thread: a station that falls behind drops and says so.
                if let Err(TrySendError::Full(_)) = tx.try_send(r) {
                    overflows.fetch_add(1, Ordering::Relaxed);
                }
            })
            .wait()
            .map_err(|e| StationError::Zenoh(format!("{}: cannot subscribe: {e}", topic.key_all_vehicles())))?;
        subscribers.push(sub);
    }
    drop(tx);
    let url = s.viewer_url();
    println!("viewer: {url}");
    eprintln!("[station] viewer at {url}; listening for sar/*/{{state,plan,map,coverage}}");

    let t0 = Instant::now();
    let mut inbox = Inbox::new(s.inbox);
    let mut fleet = Fleet::default();
    let mut last_report = Instant::now();
    let mut logged_drops = 0u64;
    let end = loop {
        if STOP.load(Ordering::SeqCst) {
            break "stopped (SIGINT/SIGTERM)".to_string();
        }
        if s.duration.is_some_and(|d| t0.elapsed() >= d) {
            break "duration reached".to_string();
        }
        match rx.recv_timeout(Duration::from_millis(100)) {
            Ok(r) => match inbox.receive(&r.key, &r.payload, r.attachment.as_deref(), realtime_ns()) {
                Ok((vehicle, accepted)) => {
                    if let Err(e) = fleet.vehicle(&vehicle).apply(&rec, &accepted) {
                        eprintln!("[station] viewer: {e}");
                    }
                }
                Err(link::ingest::Refused { from, reason }) => {
                    if let Some((vehicle, _)) = &from {
                        fleet.vehicle(vehicle).drops += 1;
                    }
                    logged_drops += 1;
                    if logged_drops <= 20 || logged_drops.is_multiple_of(1000) {
                        eprintln!("[station] dropped a sample on {}: {reason} ({logged_drops} so far)", r.key);
                    }
                }
            },
            Err(RecvTimeoutError::Timeout) => {}
            Err(RecvTimeoutError::Disconnected) => break "zenoh subscribers closed".to_string(),
        }
        if last_report.elapsed() >= Duration::from_secs(2) {
            last_report = Instant::now();
            if let Some(path) = &a.report {
                let r = report(&s, &inbox, &fleet, t0.elapsed().as_secs_f64(), overflows.load(Ordering::Relaxed), "running");
                write_report(path, &r)?;
            }
        }
    };
    drop(subscribers);
    drop(session);
    let _ = rec.flush_blocking();
    let r = report(&s, &inbox, &fleet, t0.elapsed().as_secs_f64(), overflows.load(Ordering::Relaxed), &end);
    eprintln!(
        "[station] {end}: {} vehicle(s), {} samples accepted, {} dropped",
        r.vehicles.len(),
        inbox.topics.values().map(|c| c.accepted).sum::<u64>(),
        inbox.total_drops()
    );
    if let Some(path) = &a.report {
        write_report(path, &r)?;
    }
    Ok(())
}
