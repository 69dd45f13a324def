//! `px4_bridge`: see the crate docs and docs/px4.md.

use std::process::ExitCode;
use std::sync::atomic::Ordering;
use std::sync::Arc;
use std::time::Duration;

use clap::Parser as _;
use px4_bridge::args::Args;
use px4_bridge::frames::Origin;
use px4_bridge::link::{self, Address};
use px4_bridge::mode::{ModeConfig, ModeMachine};
use px4_bridge::report::Report;
use px4_bridge::setpoint::{StreamConfig, Streamer};
use px4_bridge::shared::Shared;
use px4_bridge::vehicle::VehicleLink;
use px4_bridge::{ipc, report};

fn main() -> ExitCode {
    let args = Args::parse();
    match run(&args) {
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

fn run(a: &Args) -> Result<(), String> {
    if !(2.0..=500.0).contains(&a.setpoint_hz) || a.setpoint_hz == 2.0 {
        return Err(format!("--setpoint-hz {} must be within (2, 500] (PX4 needs more than 2 Hz)", a.setpoint_hz));
    }
    let positive = |x: f64| x.is_finite() && x > 0.0;
    if !positive(a.tick_ms) || !positive(a.deadline_fraction) || a.deadline_fraction > 1.0 {
        return Err("--tick-ms must be > 0 and --deadline-fraction within (0, 1]".into());
    }
    let address = Address::parse(&a.mavlink)?;
    let (rx, tx) = link::open(&address, Duration::from_millis(100)).map_err(|e| format!("{}: {e}", a.mavlink))?;
    let now = interfaces::monotonic_ns();
    let mode_cfg = ModeConfig {
        prime_ns: secs_ns(a.prime_s),
        max_attempts: a.max_attempts.max(1),
        arm: a.arm,
        planner_loss_ns: secs_ns(a.planner_loss_s),
        heartbeat_loss_ns: secs_ns(a.heartbeat_loss_s),
        ..Default::default()
    };
    // Before the threads are spawned, so that their stacks are locked too.
    let memory_locked = !a.no_lock_memory
        && runtime::realtime::lock_memory()
            .map_err(|e| eprintln!("[px4_bridge] note: memory not locked ({e}); a memory-hungry neighbour can stall the stream"))
            .is_ok();
    let shared = Arc::new(Shared::new(ModeMachine::new(mode_cfg, now)));
    let origin = Origin(a.origin);
    let tick_ns = secs_ns(a.tick_ms * 1e-3);
    let stream_cfg = StreamConfig {
        period_ns: secs_ns(1.0 / a.setpoint_hz),
        plan_dt_s: a.plan_dt_s.unwrap_or(a.tick_ms * 1e-3),
        deadline_offset_ns: (tick_ns as f64 * a.deadline_fraction) as u64,
        origin,
        sysid: a.sysid,
        compid: a.compid,
        state_hz: a.state_hz,
    };
    let link_thread = {
        let (shared, tx) = (shared.clone(), tx.clone());
        let v = VehicleLink::new(origin, a.autopilot_sysid);
        let rt = a.rt_priority;
        std::thread::Builder::new()
            .name("mavlink-rx".into())
            .spawn(move || {
                px4_bridge::realtime::raise("link thread", rt);
                v.run(rx, tx, shared)
            })
            .map_err(|e| e.to_string())?
    };
    let stream_thread = {
        let s = Streamer::new(stream_cfg, tx, shared.clone());
        let rt = a.rt_priority;
        std::thread::Builder::new()
            .name("setpoints".into())
            .spawn(move || {
                px4_bridge::realtime::raise("setpoint thread", rt);
                s.run()
            })
            .map_err(|e| e.to_string())?
    };
    px4_bridge::realtime::raise("IPC thread", a.rt_priority);
    let ipc_cfg = ipc::IpcConfig { prefix: a.prefix.clone(), tick_ns, dt_s: a.tick_ms * 1e-3 };
    let ipc_result = ipc::run(&ipc_cfg, &shared, || {
        eprintln!("[px4_bridge] ready (prefix {}, {}, tick {} ms, setpoints {} Hz)", a.prefix, a.mavlink, a.tick_ms, a.setpoint_hz);
    });
    shared.stop.store(true, Ordering::Relaxed);
    shared.wake.notify_all();
    let stream = stream_thread.join().map_err(|_| "the setpoint thread panicked".to_string())?;
    link_thread.join().map_err(|_| "the link thread panicked".to_string())?;
    let ipc = ipc_result?;

    let st = shared.lock();
    let m = &st.machine;
    let since_hb = |t: Option<u64>| match (m.first_heartbeat_ns, t) {
        (Some(a), Some(b)) => Some(b.saturating_sub(a) as f64 * 1e-9),
        _ => None,
    };
    let rep = Report {
        mavlink: a.mavlink.clone(),
        memory_locked,
        autopilot_sysid: st.autopilot.map(|x| x.0),
        autopilot_compid: st.autopilot.map(|x| x.1),
        setpoint_stream: stream.stats.summary(),
        first_heartbeat_to_offboard_ack_s: since_hb(m.offboard_ack_ns),
        first_heartbeat_to_offboard_heartbeat_s: since_hb(m.offboard_heartbeat_ns),
        offboard_requests: m.offboard_requests,
        final_phase: m.phase_name().into(),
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
        command_receive_latency: ipc.command_receive_latency.summary(),
        message_interval_acks: st.message_interval_acks,
    };
    let s = &rep.setpoint_stream;
    eprintln!(
        "[px4_bridge] stopped in phase {}: {} setpoints at {:.1} Hz, largest gap {:.1} ms{}; {} states published, {} refused stale; {} commands flown",
        rep.final_phase,
        s.sent,
        s.rate_hz,
        s.largest_gap_ms,
        s.longest_gaps.first().map(|g| format!(" ({:.1} s after the first)", g.ended_after_first_s)).unwrap_or_default(),
        rep.states_published, rep.states_refused_stale, rep.commands_flown
    );
    if let Some(path) = &a.report {
        report::write(path, &rep).map_err(|e| format!("{}: {e}", path.display()))?;
    }
    Ok(())
}
