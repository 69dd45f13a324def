//! The IPC thread (the process's main thread): publishes one `StateSample` per tick from the
//! latest vehicle state and, once, the vehicle's limits (`sar/vehicle_limits`, before the first
//! OFFBOARD request); receives the planner's `CommandSample`s and the `MapSample`s; until
//! SIGINT / SIGTERM end the `WaitSet` (the caller then asks for the hand-back) or the bridge stops.

use std::sync::atomic::Ordering;
use std::sync::Arc;
use std::time::Duration;

use iceoryx2::prelude::*;
use iceoryx2::waitset::WaitSetRunResult;
use interfaces::services::Sender;
use interfaces::validate::{validate_state, RejectCounters};
use interfaces::{monotonic_ns, services, CommandSample, MapSample, Phase, StateSample, VehicleLimitsSample, LAYOUT_VERSION};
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
    let ports = Ports::open(&node)?;
    let waitset = services::waitset().map_err(|e| e.to_string())?;
    let _g1 = ports.command_in.attach(&waitset).map_err(|e| e.to_string())?;
    let _g2 = ports.map_in.attach(&waitset).map_err(|e| e.to_string())?;
    ready();

    let mut ipc = Ipc {
        cfg,
        shared,
        ports: &ports,
        out: IpcResult::default(),
        map_version: 0,
        sequence: 0,
        last_published_rx_ns: 0,
        log: Vec::with_capacity(4),
    };
    ipc.serve(&waitset)?;
    let mut out = ipc.out;
    out.command_rejects = ports.command_in.rejects();
    out.command_receive_latency = ports.command_in.latency();
    Ok(out)
}

/// The planner's commands and maps in; the vehicle's states and limits out.
struct Ports {
    command_in: Inbox<CommandSample>,
    map_in: Inbox<MapSample>,
    state_tx: Sender<StateSample>,
    limits_tx: Sender<VehicleLimitsSample>,
}

impl Ports {
    fn open(node: &Node<ipc::Service>) -> Result<Self, String> {
        let command_in = Inbox::<CommandSample>::open(node, "px4_bridge", InboxSettings::default()).map_err(|e| e.to_string())?;
        // Each map version is taken once (below); a repeated one is not a fault.
        let map_in = Inbox::<MapSample>::open(node, "px4_bridge", InboxSettings::unsequenced()).map_err(|e| e.to_string())?;
        let state_tx = services::state(node).map_err(|e| e.to_string())?.sender().map_err(|e| e.to_string())?;
        let limits_tx = services::vehicle_limits(node).map_err(|e| e.to_string())?.sender().map_err(|e| e.to_string())?;
        Ok(Ports { command_in, map_in, state_tx, limits_tx })
    }
}

/// The IPC thread between wake-ups.
struct Ipc<'a> {
    cfg: &'a IpcConfig,
    shared: &'a Arc<Shared>,
    ports: &'a Ports,
    out: IpcResult,
    map_version: u32,
    /// Of the next state published.
    sequence: u64,
    /// The receipt time of the vehicle state published last (each is published once).
    last_published_rx_ns: u64,
    /// Lines to print once the shared state is unlocked.
    log: Vec<String>,
}

impl Ipc<'_> {
    /// Until a termination request or the bridge's stop.
    fn serve(&mut self, waitset: &WaitSet<ipc::Service>) -> Result<(), String> {
        let ports = self.ports;
        let mut next_tick = monotonic_ns() + self.cfg.tick_ns;
        loop {
            if self.shared.stop.load(Ordering::Relaxed) {
                return Ok(());
            }
            let now = monotonic_ns();
            let timeout = Duration::from_nanos(next_tick.saturating_sub(now));
            match waitset.wait_and_process_once_with_timeout(|_| CallbackProgression::Continue, timeout) {
                Ok(WaitSetRunResult::TerminationRequest) | Ok(WaitSetRunResult::Interrupt) => {
                    self.out.terminated = true;
                    return Ok(());
                }
                Ok(_) => {}
                Err(e) => return Err(format!("waitset: {e:?}")),
            }
            ports.command_in.receive(|d| self.on_command(d.sample, d.received_ns)).map_err(|e| e.to_string())?;
            ports.map_in.receive(|d| self.on_map(&d.sample)).map_err(|e| e.to_string())?;
            let now = monotonic_ns();
            if now < next_tick {
                continue;
            }
            next_tick += self.cfg.tick_ns;
            if next_tick <= now {
                next_tick = now + self.cfg.tick_ns;
            }
            self.tick(now)?;
        }
    }

    /// A command answering a state this bridge published goes to the setpoint thread.
    fn on_command(&mut self, c: CommandSample, now: u64) {
        self.out.commands_received += 1;
        let mut st = self.shared.lock();
        if c.phase == Phase::Done as u32 {
            st.plan_done = true;
        }
        let newer = st.command.as_ref().is_none_or(|(old, _)| c.state_sequence >= old.state_sequence);
        if st.published_state(c.state_sequence).is_some() && newer {
            st.command = Some((c, now));
            st.command_new = true;
            st.last_command_ns = Some(now);
            drop(st);
            self.shared.wake.notify_all();
        } else {
            // Still a sign of life of the planner.
            st.last_command_ns = Some(now);
            self.out.commands_stale += 1;
        }
    }

    /// A new map version: its boxes bound the setpoints.
    fn on_map(&mut self, m: &MapSample) {
        if m.version <= self.map_version {
            return;
        }
        self.map_version = m.version;
        self.out.maps_received += 1;
        let objects: Vec<_> = m.objects[..m.object_count as usize].iter().map(|o| o.bounds).collect();
        let keep_out: Vec<_> = objects.iter().copied().chain(m.obstacles[..m.obstacle_count as usize].iter().copied()).collect();
        let mut st = self.shared.lock();
        st.objects = objects;
        st.keep_out = keep_out;
    }

    /// The limits once, and the state of this tick if there is a fresh one.
    fn tick(&mut self, now: u64) -> Result<(), String> {
        let ports = self.ports;
        // The limits, once they are known (history 1: a planner that connects later gets them).
        let limits = {
            let st = self.shared.lock();
            st.machine.limits.filter(|_| !st.limits_published)
        };
        if let Some(l) = limits {
            ports.limits_tx.send(&l.sample(monotonic_ns())).map_err(|e| e.to_string())?;
            self.shared.lock().limits_published = true;
            eprintln!("[px4_bridge] vehicle limits published on {} ({})", services::VEHICLE_LIMITS, l.source.as_str());
        }
        ports.limits_tx.update_connections();
        let sample = self.state_sample(now);
        // Printed outside the lock.
        for line in self.log.drain(..) {
            eprintln!("{line}");
        }
        let Some(sample) = sample else { return Ok(()) };
        self.sequence += 1;
        self.last_published_rx_ns = sample.monotonic_ns;
        ports.state_tx.send(&sample).map_err(|e| e.to_string())?;
        self.out.states_published += 1;
        Ok(())
    }

    /// One state per tick: the latest vehicle state if it is fresh, kept among the published ones.
    fn state_sample(&mut self, now: u64) -> Option<StateSample> {
        let mut st = self.shared.lock();
        // Before the autopilot's first HEARTBEAT no state is published, and none is counted as suppressed.
        st.machine.last_heartbeat_ns?;
        if !st.machine.autopilot_alive(now) {
            self.out.states_suppressed_heartbeat_lost += 1;
            return None;
        }
        let v = st.vehicle?;
        // Its age: since its receipt, plus the link delay it already had (beyond the least).
        let age = now.saturating_sub(v.received_ns) + v.age_at_receipt_ns;
        if age > self.cfg.tick_ns || v.received_ns <= self.last_published_rx_ns {
            self.out.states_refused_stale += 1;
            let refused = self.out.states_refused_stale;
            if refused <= 10 || refused.is_multiple_of(100) {
                self.log.push(format!("[px4_bridge] state refused: {:.0} ms old at the tick ({refused} so far)", age as f64 * 1e-6));
            }
            return None;
        }
        let s = StateSample {
            layout_version: LAYOUT_VERSION,
            valid: 1,
            sequence: self.sequence,
            monotonic_ns: v.received_ns,
            sim_time_s: self.sequence as f64 * self.cfg.dt_s,
            position: v.position,
            velocity: v.velocity,
            position_sigma_m: v.position_sigma_m,
        };
        if validate_state(&s, now).is_err() {
            st.drops.non_finite_states += 1;
            return None;
        }
        if st.published.len() == PUBLISHED_KEPT {
            st.published.pop_front();
        }
        st.published.push_back(s);
        Some(s)
    }
}
