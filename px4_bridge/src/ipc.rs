//! The IPC thread (the process's main thread): publishes one `StateSample` per tick from the
//! latest vehicle state and, once, the vehicle's limits (`sar/vehicle_limits`, before the first
//! OFFBOARD request); receives the planner's `CommandSample`s and the `MapSample`s; until
//! SIGINT / SIGTERM end the `WaitSet` (the caller then asks for the hand-back) or the bridge stops.

use std::sync::atomic::Ordering;
use std::sync::Arc;
use std::time::Duration;

use iceoryx2::prelude::*;
use iceoryx2::waitset::WaitSetRunResult;
use interfaces::validate::{validate_state, RejectCounters};
use interfaces::{monotonic_ns, services, CommandSample, MapSample, Phase, StateSample, LAYOUT_VERSION};
use runtime::inbox::{Inbox, InboxSettings};
use runtime::run_report::LatencySummary;

use crate::shared::{Shared, PUBLISHED_KEPT};

#[derive(Clone, Debug)]
pub struct IpcConfig {
    pub prefix: String,
    pub tick_ns: u64,
    /// The planner's dT [s] (`sim_time_s = sequence * dt`).
    pub dt_s: f64,
}

#[derive(Default, Debug)]
pub struct IpcResult {
    pub states_published: u64,
    pub states_refused_stale: u64,
    pub states_suppressed_heartbeat_lost: u64,
    pub commands_received: u64,
    pub commands_stale: u64,
    pub maps_received: u64,
    pub command_rejects: RejectCounters,
    /// Command publication -> its receipt here [us] (the iceoryx2 hop and the planner's send).
    pub command_receive_latency: LatencySummary,
    /// SIGINT / SIGTERM ended the loop (not the bridge's own stop).
    pub terminated: bool,
}

/// Runs until a termination request; `ready` is called once the ports exist.
pub fn run(cfg: &IpcConfig, shared: &Arc<Shared>, ready: impl FnOnce()) -> Result<IpcResult, String> {
    let node = services::create_node("px4_bridge", &cfg.prefix).map_err(|e| e.to_string())?;
    let command_in = Inbox::<CommandSample>::open(&node, "px4_bridge", InboxSettings::default()).map_err(|e| e.to_string())?;
    // Each map version is taken once (below); a repeated one is not a fault.
    let map_in = Inbox::<MapSample>::open(&node, "px4_bridge", InboxSettings::unsequenced()).map_err(|e| e.to_string())?;
    let state_tx = services::state(&node).map_err(|e| e.to_string())?.sender().map_err(|e| e.to_string())?;
    let limits_tx = services::vehicle_limits(&node).map_err(|e| e.to_string())?.sender().map_err(|e| e.to_string())?;
    let waitset = services::waitset().map_err(|e| e.to_string())?;
    let _g1 = command_in.attach(&waitset).map_err(|e| e.to_string())?;
    let _g2 = map_in.attach(&waitset).map_err(|e| e.to_string())?;
    ready();

    let mut out = IpcResult::default();
    let mut map_version = 0u32;
    let mut sequence = 0u64;
    let mut last_published_rx_ns = 0u64;
    let mut next_tick = monotonic_ns() + cfg.tick_ns;
    let mut log: Vec<String> = Vec::with_capacity(4);
    loop {
        if shared.stop.load(Ordering::Relaxed) {
            break;
        }
        let now = monotonic_ns();
        let timeout = Duration::from_nanos(next_tick.saturating_sub(now));
        match waitset.wait_and_process_once_with_timeout(|_| CallbackProgression::Continue, timeout) {
            Ok(WaitSetRunResult::TerminationRequest) | Ok(WaitSetRunResult::Interrupt) => {
                out.terminated = true;
                break;
            }
            Ok(_) => {}
            Err(e) => return Err(format!("waitset: {e:?}")),
        }
        command_in
            .receive(|d| {
                let (c, now) = (d.sample, d.received_ns);
                out.commands_received += 1;
                let mut st = shared.lock();
                if c.phase == Phase::Done as u32 {
                    st.plan_done = true;
                }
                let newer = st.command.as_ref().is_none_or(|(old, _)| c.state_sequence >= old.state_sequence);
                if st.published_state(c.state_sequence).is_some() && newer {
                    st.command = Some((c, now));
                    st.command_new = true;
                    st.last_command_ns = Some(now);
                    drop(st);
                    shared.wake.notify_all();
                } else {
                    // Still a sign of life of the planner.
                    st.last_command_ns = Some(now);
                    out.commands_stale += 1;
                }
            })
            .map_err(|e| e.to_string())?;
        map_in
            .receive(|d| {
                let m = d.sample;
                if m.version <= map_version {
                    return;
                }
                map_version = m.version;
                out.maps_received += 1;
                let objects: Vec<_> = m.objects[..m.object_count as usize].iter().map(|o| o.bounds).collect();
                let keep_out: Vec<_> = objects.iter().copied().chain(m.obstacles[..m.obstacle_count as usize].iter().copied()).collect();
                let mut st = shared.lock();
                st.objects = objects;
                st.keep_out = keep_out;
            })
            .map_err(|e| e.to_string())?;

        let now = monotonic_ns();
        if now < next_tick {
            continue;
        }
        next_tick += cfg.tick_ns;
        if next_tick <= now {
            next_tick = now + cfg.tick_ns;
        }
        // The limits, once they are known (history 1: a planner that connects later gets them).
        let limits = {
            let st = shared.lock();
            st.machine.limits.filter(|_| !st.limits_published)
        };
        if let Some(l) = limits {
            limits_tx.send(&l.sample(monotonic_ns())).map_err(|e| e.to_string())?;
            shared.lock().limits_published = true;
            eprintln!("[px4_bridge] vehicle limits published on {} ({})", services::VEHICLE_LIMITS, l.source.as_str());
        }
        limits_tx.update_connections();
        // One state per tick: the latest vehicle state if it is fresh.
        let sample = 'tick: {
            let mut st = shared.lock();
            if st.machine.last_heartbeat_ns.is_none() {
                break 'tick None;
            }
            if !st.machine.autopilot_alive(now) {
                out.states_suppressed_heartbeat_lost += 1;
                break 'tick None;
            }
            let Some(v) = st.vehicle else { break 'tick None };
            // Its age: since its receipt, plus the link delay it already had (beyond the least).
            let age = now.saturating_sub(v.received_ns) + v.age_at_receipt_ns;
            if age > cfg.tick_ns || v.received_ns <= last_published_rx_ns {
                out.states_refused_stale += 1;
                if out.states_refused_stale <= 10 || out.states_refused_stale % 100 == 0 {
                    log.push(format!(
                        "[px4_bridge] state refused: {:.0} ms old at the tick ({} so far)",
                        age as f64 * 1e-6,
                        out.states_refused_stale
                    ));
                }
                break 'tick None;
            }
            let s = StateSample {
                layout_version: LAYOUT_VERSION,
                valid: 1,
                sequence,
                monotonic_ns: v.received_ns,
                sim_time_s: sequence as f64 * cfg.dt_s,
                position: v.position,
                velocity: v.velocity,
                position_sigma_m: v.position_sigma_m,
            };
            if validate_state(&s, now).is_err() {
                st.drops.non_finite_states += 1;
                break 'tick None;
            }
            if st.published.len() == PUBLISHED_KEPT {
                st.published.pop_front();
            }
            st.published.push_back(s);
            Some(s)
        };
        // Printed outside the lock.
        for line in log.drain(..) {
            eprintln!("{line}");
        }
        let Some(sample) = sample else { continue };
        sequence += 1;
        last_published_rx_ns = sample.monotonic_ns;
        state_tx.send(&sample).map_err(|e| e.to_string())?;
        out.states_published += 1;
    }
    out.command_rejects = command_in.rejects();
    out.command_receive_latency = command_in.latency();
    Ok(out)
}
