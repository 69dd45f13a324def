//! `px4_bridge`: see the crate docs and docs/px4.md.

use std::process::ExitCode;
use std::sync::atomic::Ordering;
use std::sync::Arc;
use std::thread::JoinHandle;
use std::time::Duration;

use clap::Parser as _;
use px4_bridge::args::Args;
use px4_bridge::frames::Origin;
use px4_bridge::geometry::Geometry;
use px4_bridge::limits::VehicleLimits;
use px4_bridge::link::{self, Address, LinkRx, LinkTx};
use px4_bridge::mode::{ModeConfig, ModeMachine};
use px4_bridge::px4_modes::Px4Mode;
use px4_bridge::report::BridgeReport;
use px4_bridge::setpoint::{StreamConfig, StreamResult, Streamer};
use px4_bridge::shared::Shared;
use px4_bridge::vehicle::VehicleLink;
use px4_bridge::{ipc, report};

/// A flag the bridge cannot fly without: said in a sentence, exit status 2 (as clap's usage errors).
struct Usage(String);

fn main() -> ExitCode {
    let args = Args::parse();
    let checked = match check(&args) {
        Ok(c) => c,
        Err(Usage(msg)) => {
            eprintln!("[px4_bridge] {msg}");
            return ExitCode::from(2);
        }
    };
    match run(&args, checked) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("[px4_bridge] error: {e}");
            ExitCode::FAILURE
        }
    }
}

fn secs_ns(s: f64) -> u64 {
    (s.max(0.0) * 1e9) as u64
}

/// What the flags give once checked.
struct Checked {
    origin: Origin,
    geometry: Geometry,
    takeover_from: Vec<Px4Mode>,
    assumed: Option<VehicleLimits>,
    takeoff_altitude_m: f64,
    timing: runtime::Timing,
}

fn check(a: &Args) -> Result<Checked, Usage> {
    let Some(origin) = a.origin else {
        return Err(Usage(
            "--origin X,Y,Z is required: the scenario's ENU coordinates of PX4's local origin (the EKF origin, where the \
             autopilot's local NED frame has its zero, usually the home position); a wrong origin flies the whole plan \
             displaced, so there is no default"
                .into(),
        ));
    };
    let Some(start) = a.start else {
        return Err(Usage(
            "--start X,Y,Z is required: the scenario's ENU start; the bridge takes over only within --start-tolerance-m of it".into(),
        ));
    };
    let Some(bounds) = a.bounds else {
        return Err(Usage(
            "--bounds XMIN,YMIN,ZMIN,XMAX,YMAX,ZMAX is required: the scenario's box [m, ENU]; setpoints are clamped into it".into(),
        ));
    };
    let timing = a.process.timing().map_err(|e| Usage(e.to_string()))?;
    if !(a.setpoint_hz > 2.0 && a.setpoint_hz <= 500.0) {
        return Err(Usage(format!("--setpoint-hz {} must be within (2, 500] (PX4 needs more than 2 Hz)", a.setpoint_hz)));
    }
    let positive = |x: f64| x.is_finite() && x > 0.0;
    for (flag, v) in [
        ("--start-tolerance-m", a.start_tolerance_m),
        ("--handback-timeout-s", a.handback_timeout_s),
        ("--max-tracking-error-m", a.max_tracking_error_m),
        ("--param-timeout-s", a.param_timeout_s),
    ] {
        if !positive(v) {
            return Err(Usage(format!("{flag} {v} must be > 0")));
        }
    }
    if !(a.safety_margin.is_finite() && a.safety_margin >= 0.0) {
        return Err(Usage(format!("--safety-margin {} must be >= 0", a.safety_margin)));
    }
    let geometry = Geometry::new(bounds, a.z_floor, start, a.start_tolerance_m, a.safety_margin);
    if geometry.z_floor >= geometry.bounds_max[2] {
        return Err(Usage(format!("--z-floor {} must be below the bounds' ZMAX {}", geometry.z_floor, geometry.bounds_max[2])));
    }
    let takeover_from = a
        .takeover_from
        .iter()
        .map(|n| Px4Mode::from_name(n).ok_or_else(|| Usage(format!("--takeover-from {n}: not a PX4 mode"))))
        .collect::<Result<Vec<_>, _>>()?;
    let assumed = a.assume_limits.map(VehicleLimits::assumed).transpose().map_err(|e| Usage(format!("--assume-limits: {e}")))?;
    // MIS_TAKEOFF_ALT is above home, i.e. above PX4's local origin.
    let takeoff_altitude_m = start[2] - origin[2];
    if a.arm && takeoff_altitude_m < 1.0 {
        return Err(Usage(format!(
            "--arm takes off to the start's height above the origin, {takeoff_altitude_m:.2} m here: at least 1 m is needed"
        )));
    }
    Ok(Checked { origin: Origin(origin), geometry, takeover_from, assumed, takeoff_altitude_m, timing })
}

fn run(a: &Args, c: Checked) -> Result<(), String> {
    let address = Address::parse(&a.mavlink)?;
    let (rx, tx) = link::open(&address, Duration::from_millis(100)).map_err(|e| format!("{}: {e}", a.mavlink))?;
    let now = interfaces::monotonic_ns();
    let mode_cfg = mode_config(a, &c);
    // Before the threads are spawned, so that their stacks are locked too.
    let memory_locked = !a.no_lock_memory
        && runtime::realtime::lock_memory()
            .map_err(|e| eprintln!("[px4_bridge] note: memory not locked ({e}); a memory-hungry neighbour can stall the stream"))
            .is_ok();
    let shared = Arc::new(Shared::new(ModeMachine::new(mode_cfg, now)));
    let (link_thread, stream_thread) = spawn_threads(a, &c, rx, tx, &shared)?;
    px4_bridge::realtime::raise("IPC thread", a.process.rt_priority);
    let ipc_cfg = ipc::IpcConfig { prefix: a.process.prefix.clone(), tick_ns: c.timing.tick_ns(), dt_s: a.process.tick_ms * 1e-3 };
    let ipc_result = ipc::run(&ipc_cfg, &shared, || {
        eprintln!(
            "[px4_bridge] ready (prefix {}, {}, tick {} ms, setpoints {} Hz)",
            a.process.prefix, a.mavlink, a.process.tick_ms, a.setpoint_hz
        );
    });
    // SIGINT / SIGTERM (or an IPC error): the setpoint thread hands the vehicle back and ends the
    // run itself; the stream never stops while the vehicle may still be in OFFBOARD.
    shared.stop_requested.store(true, Ordering::Relaxed);
    shared.wake.notify_all();
    let stream = stream_thread.join().map_err(|_| "the setpoint thread panicked".to_string())?;
    shared.stop.store(true, Ordering::Relaxed);
    link_thread.join().map_err(|_| "the link thread panicked".to_string())?;
    let ipc = ipc_result?;

    let rep = final_report(a, memory_locked, &shared, &stream, &ipc);
    say_stopped(&rep);
    if let Some(path) = &a.process.report {
        report::write(path, &rep).map_err(|e| format!("{}: {e}", path.display()))?;
    }
    // No takeover: a failure of the run, said in a sentence (the launcher ends the mission on it).
    match &rep.takeover_refusal {
        Some(r) if rep.final_phase == runtime::run_report::bridge::FinalPhase::Refused => Err(format!("takeover refused: {}", r.reason)),
        _ => Ok(()),
    }
}

fn mode_config(a: &Args, c: &Checked) -> ModeConfig {
    ModeConfig {
        prime_ns: secs_ns(a.prime_s),
        max_attempts: a.max_attempts.max(1),
        arm: a.arm,
        planner_loss_ns: secs_ns(a.planner_loss_s),
        heartbeat_loss_ns: secs_ns(a.heartbeat_loss_s),
        takeover_from: c.takeover_from.clone(),
        handback_timeout_ns: secs_ns(a.handback_timeout_s),
        param_timeout_ns: secs_ns(a.param_timeout_s),
        assumed_limits: c.assumed,
        takeoff_altitude_m: c.takeoff_altitude_m,
        geometry: c.geometry,
        max_tracking_error_m: a.max_tracking_error_m,
        tracking_error_ns: c.timing.tick_ns() * a.tracking_error_ticks.max(1) as u64,
        own_sysid: a.sysid.map(|s| s as u8),
        own_compid: a.compid,
        ..Default::default()
    }
}

/// The link thread (reads the autopilot) and the setpoint thread (streams the setpoints, runs
/// the mode machine).
fn spawn_threads(
    a: &Args,
    c: &Checked,
    rx: LinkRx,
    tx: LinkTx,
    shared: &Arc<Shared>,
) -> Result<(JoinHandle<()>, JoinHandle<StreamResult>), String> {
    let stream_cfg = StreamConfig {
        period_ns: secs_ns(1.0 / a.setpoint_hz),
        plan_dt_s: a.plan_dt_s.unwrap_or(a.process.tick_ms * 1e-3),
        deadline_offset_ns: c.timing.deadline_offset_ns(),
        origin: c.origin,
        geometry: c.geometry,
        sysid: a.sysid,
        compid: a.compid,
        state_hz: a.state_hz,
    };
    let rt = a.process.rt_priority;
    let link_thread = {
        let (shared, tx) = (shared.clone(), tx.clone());
        let v = VehicleLink::new(c.origin, a.autopilot_sysid);
        std::thread::Builder::new()
            .name("mavlink-rx".into())
            .spawn(move || {
                px4_bridge::realtime::raise("link thread", rt);
                v.run(rx, tx, shared)
            })
            .map_err(|e| e.to_string())?
    };
    let s = Streamer::new(stream_cfg, tx, shared.clone());
    let stream_thread = std::thread::Builder::new()
        .name("setpoints".into())
        .spawn(move || {
            px4_bridge::realtime::raise("setpoint thread", rt);
            s.run()
        })
        .map_err(|e| e.to_string())?;
    Ok((link_thread, stream_thread))
}

/// The bridge's report from what the threads measured; the mode machine's last log lines are
/// printed once the shared state is unlocked.
fn final_report(a: &Args, memory_locked: bool, shared: &Shared, stream: &StreamResult, ipc: &ipc::IpcResult) -> BridgeReport {
    let mut st = shared.lock();
    let last_lines = st.machine.take_log();
    let m = &st.machine;
    let since_hb = |t: Option<u64>| match (m.first_heartbeat_ns, t) {
        (Some(a), Some(b)) => Some(b.saturating_sub(a) as f64 * 1e-9),
        _ => None,
    };
    let rep = BridgeReport {
        mavlink: a.mavlink.clone(),
        memory_locked,
        autopilot_sysid: st.autopilot.map(|x| x.0),
        autopilot_compid: st.autopilot.map(|x| x.1),
        autopilot_kind: st.autopilot_kind.clone(),
        autopilot_address: st.autopilot_address.map(|a| a.to_string()),
        setpoint_stream: stream.stats.summary(),
        first_heartbeat_to_offboard_ack_s: since_hb(m.offboard_ack_ns),
        first_heartbeat_to_offboard_heartbeat_s: since_hb(m.offboard_heartbeat_ns),
        offboard_requests: m.offboard_requests,
        final_phase: m.final_phase(),
        final_vehicle_mode: m.mode.map(|m| m.name()),
        final_armed: m.armed,
        limits: m.limits.map(|l| l.report(st.limits_published)),
        takeover_refusal: m.refusal.clone(),
        release_reason: m.release_reason.clone(),
        handback: m.handback.clone(),
        ekf_resets: m.ekf_resets,
        odometry_local_frd_refused: st.odometry_local_frd_refused,
        acks_for_others: m.acks_for_others,
        heartbeats_other_address: st.heartbeats_other_address,
        tracking_error_holds: m.tracking_error_holds,
        largest_tracking_error_m: stream.largest_tracking_error_m,
        setpoints_clamped: stream.setpoints_clamped,
        feed_forward_clamped: stream.feed_forward_clamped,
        plan_starts_replaced: stream.plan_starts_replaced,
        mode_changes: m.mode_changes.clone(),
        failsafes: m.failsafes.clone(),
        events: m.events.clone(),
        drops: st.drops,
        states_received: st.states_received,
        states_published: ipc.states_published,
        states_refused_stale: ipc.states_refused_stale,
        states_suppressed_heartbeat_lost: ipc.states_suppressed_heartbeat_lost,
        commands_received: ipc.commands_received,
        commands_rejected: ipc.command_rejects.nonzero().map(|(r, n)| (r.as_str().to_string(), n)).collect(),
        commands_stale: ipc.commands_stale,
        commands_flown: stream.commands_flown,
        deadline_holds: stream.deadline_holds,
        maps_received: ipc.maps_received,
        command_to_setpoint_latency: stream.latency.summary(),
        command_receive_latency: ipc.command_receive_latency,
        message_interval_acks: st.message_interval_acks,
    };
    drop(st);
    for line in last_lines {
        eprintln!("{line}");
    }
    rep
}

fn say_stopped(rep: &BridgeReport) {
    let s = &rep.setpoint_stream;
    let handback = rep.handback.as_ref().map_or("no hand-back".to_string(), |h| {
        format!(
            "hand-back {:?} after {:.2} s, vehicle in {}",
            h.outcome,
            h.ended_at_s - h.requested_at_s,
            h.final_vehicle_mode.as_deref().unwrap_or("?")
        )
    });
    eprintln!(
        "[px4_bridge] stopped in phase {:?} ({handback}): {} setpoints at {:.1} Hz, largest gap {:.1} ms{}; {} states published, {} refused stale; {} commands flown",
        rep.final_phase,
        s.sent,
        s.rate_hz,
        s.largest_gap_ms,
        s.longest_gaps.first().map(|g| format!(" ({:.1} s after the first)", g.ended_after_first_s)).unwrap_or_default(),
        rep.states_published,
        rep.states_refused_stale,
        rep.commands_flown
    );
}
