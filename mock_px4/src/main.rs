//! `mock_px4`: a MAVLink vehicle simulator for the bridge's tests and the demo. It flies the
//! paper's agent ([`plant`]) under a position controller, speaks PX4's MAVLink ([`messages`]) and
//! enforces PX4's offboard rules ([`px4`]) over a UDP link with injected faults ([`link`]).
//! One thread, a 1 ms loop; see docs/px4.md.

// Per-axis vector arithmetic reads best indexed.
#![allow(clippy::needless_range_loop)]

mod args;
mod link;
mod messages;
mod plant;
mod px4;
mod report;

use std::net::{SocketAddr, ToSocketAddrs};
use std::process::ExitCode;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use clap::Parser as _;
use mavlink::dialects::common::{self as mav, MavMessage};
use mavlink::{MavHeader, MavlinkReader};

use args::Args;
use link::{Faults, FaultyLink};
use plant::{speed, Agent, Body, Target};
use px4::{Mode, ModeLogic};
use report::{ModeRequest, Report};

static STOP: AtomicBool = AtomicBool::new(false);

extern "C" fn on_signal(_: libc::c_int) {
    STOP.store(true, Ordering::Relaxed);
}

fn main() -> ExitCode {
    let args = Args::parse();
    // SAFETY: the handler only stores to an atomic (async-signal-safe).
    unsafe {
        libc::signal(libc::SIGINT, on_signal as *const () as libc::sighandler_t);
        libc::signal(libc::SIGTERM, on_signal as *const () as libc::sighandler_t);
    }
    match run(&args) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("[mock_px4] error: {e}");
            ExitCode::FAILURE
        }
    }
}

/// A setpoint as received (NED), with the type mask applied.
#[derive(Clone, Copy, Debug, Default)]
struct Setpoint {
    target: Target,
    yaw: Option<f64>,
}

struct Sim {
    agent: Agent,
    body: Body,
    yaw: f64,
    logic: ModeLogic,
    setpoint: Option<Setpoint>,
    /// Where a hold mode holds (latched once braked).
    hold_at: Option<[f64; 3]>,
    mode_seen: Mode,
    report: Report,
    last_offboard_setpoint_ns: Option<u64>,
    offboard_setpoint_span: (Option<u64>, u64),
    state_period_ns: u64,
    ext_period_ns: u64,
    sysid: u8,
}

const COMPID: u8 = 1;
const YAW_RATE_MAX: f64 = std::f64::consts::FRAC_PI_2;

fn run(a: &Args) -> Result<(), String> {
    let agent = Agent { mass: a.mass, eta: a.drag, dt: a.dt, u_max: a.u_max, v_max: a.v_max };
    if !(agent.mass > 0.0 && agent.dt > 0.0 && (0.0..1.0).contains(&agent.eta) && a.step_ms > 0.0 && a.step_ms <= a.dt * 1e3) {
        return Err("need --mass > 0, --dt > 0, 0 <= --drag < 1, 0 < --step-ms <= dT".into());
    }
    let start_mode = Mode::parse(&a.start_mode)?;
    let remote: SocketAddr =
        a.remote.to_socket_addrs().map_err(|e| format!("--remote {}: {e}", a.remote))?.next().ok_or("--remote: no address")?;
    let faults = Faults {
        loss: a.loss.clamp(0.0, 1.0),
        delay_ns: (a.delay_ms.max(0.0) * 1e6) as u64,
        jitter_ns: (a.jitter_ms.max(0.0) * 1e6) as u64,
    };
    let mut link = FaultyLink::bind(&a.bind, faults, a.seed).map_err(|e| format!("--bind {}: {e}", a.bind))?;
    eprintln!(
        "[mock_px4] ready: {} -> {remote}, start {:?} NED in {}{}, loss {} delay {} ms jitter {} ms",
        link.local_addr().map_or("?".into(), |x| x.to_string()),
        a.start,
        start_mode.name(),
        if a.disarmed { " (disarmed)" } else { "" },
        a.loss,
        a.delay_ms,
        a.jitter_ms
    );
    let mut sim = Sim {
        agent,
        body: Body { p: a.start, v: [0.0; 3] },
        yaw: a.start_yaw_deg.to_radians(),
        logic: ModeLogic::new(start_mode, !a.disarmed, (a.of_loss_t * 1e9) as u64),
        setpoint: None,
        hold_at: Some(a.start),
        mode_seen: start_mode,
        report: Report::default(),
        last_offboard_setpoint_ns: None,
        offboard_setpoint_span: (None, 0),
        state_period_ns: (1e9 / a.state_hz.clamp(1.0, 1000.0)) as u64,
        ext_period_ns: 500_000_000,
        sysid: a.sysid,
    };
    let t0 = Instant::now();
    let now_ns = || t0.elapsed().as_nanos() as u64;
    let step_ns = (a.step_ms * 1e6) as u64;
    let (mut sim_ns, mut next_state, mut next_hb, mut next_ext, mut next_sample) = (0u64, 0u64, 0u64, 0u64, 0u64);
    let mut seq: u8 = 0;
    let mut header = || {
        seq = seq.wrapping_add(1);
        MavHeader { system_id: a.sysid as u32, component_id: COMPID, sequence: seq }
    };
    let pilot_ns = a.pilot_posctl_after_offboard_s.map(|s| (s * 1e9) as u64);
    let mut pilot_done = false;
    loop {
        let now = now_ns();
        if STOP.load(Ordering::Relaxed) || a.duration_s.is_some_and(|d| now as f64 * 1e-9 >= d) {
            break;
        }
        for (bytes, from) in link.poll(now) {
            let mut reader = MavlinkReader::new(&bytes[..]);
            while let Ok((h, msg)) = reader.read_any_message::<MavMessage>() {
                for reply in sim.handle(now, &h, msg) {
                    let frame = messages::encode(header(), &reply);
                    link.send(now, frame, from);
                }
            }
        }
        while sim_ns + step_ns <= now {
            sim_ns += step_ns;
            sim.step(step_ns as f64 * 1e-9);
        }
        sim.logic.tick(now);
        if let (Some(after), Some(first), false) = (pilot_ns, sim.logic.first_offboard_ns, pilot_done) {
            if now >= first + after {
                pilot_done = true;
                sim.logic.set_mode(now, Mode::POSCTL, "pilot (test hook --pilot-posctl-after-offboard-s)".into());
            }
        }
        if now >= next_state {
            next_state = now.max(next_state + sim.state_period_ns);
            let odo = messages::odometry(now / 1000, &sim.body, sim.yaw);
            let lp = messages::local_position((now / 1_000_000) as u32, &sim.body);
            link.send(now, messages::encode(header(), &odo), remote);
            link.send(now, messages::encode(header(), &lp), remote);
        }
        if now >= next_hb {
            next_hb += 1_000_000_000;
            let hb = messages::heartbeat(sim.logic.mode, sim.logic.armed);
            link.send(now, messages::encode(header(), &hb), remote);
        }
        if now >= next_ext {
            next_ext = now.max(next_ext + sim.ext_period_ns);
            link.send(now, messages::encode(header(), &messages::extended_sys_state(sim.logic.armed)), remote);
        }
        if now >= next_sample {
            next_sample += 100_000_000;
            let b = &sim.body;
            let off = (sim.logic.mode == Mode::OFFBOARD) as u8 as f64;
            sim.report.samples.push([now as f64 * 1e-9, b.p[0], b.p[1], b.p[2], speed(b.v), off]);
        }
        // 1 ms loop: the delays and the failsafe timer resolve to a millisecond.
        let next = (now / 1_000_000 + 1) * 1_000_000;
        std::thread::sleep(Duration::from_nanos(next.saturating_sub(now_ns())));
    }
    let now = now_ns();
    let mut rep = std::mem::take(&mut sim.report);
    rep.duration_s = now as f64 * 1e-9;
    rep.mode_timeline = sim.logic.timeline.clone();
    rep.failsafes = sim.logic.failsafes.clone();
    rep.final_mode = sim.logic.mode.name();
    rep.armed = sim.logic.armed;
    rep.final_speed = speed(sim.body.v);
    rep.final_position_ned = sim.body.p;
    rep.link = link.counters;
    if let (Some(first), last) = sim.offboard_setpoint_span {
        let span = last.saturating_sub(first) as f64 * 1e-9;
        if span > 0.0 {
            rep.setpoints.offboard_rate_hz = (rep.setpoints.in_offboard.saturating_sub(1)) as f64 / span;
        }
    }
    eprintln!(
        "[mock_px4] stopped after {:.1} s in {}: {} setpoints ({} in OFFBOARD at {:.1} Hz, largest gap {:.0} ms), {} failsafes, max speed {:.2} m/s",
        rep.duration_s,
        rep.final_mode,
        rep.setpoints.received,
        rep.setpoints.in_offboard,
        rep.setpoints.offboard_rate_hz,
        rep.setpoints.offboard_largest_gap_ms,
        rep.failsafes.len(),
        rep.max_speed
    );
    if let Some(path) = &a.report {
        report::write(path, &rep).map_err(|e| format!("{}: {e}", path.display()))?;
    }
    Ok(())
}

impl Sim {
    /// One message; returns the replies (to its sender).
    fn handle(&mut self, now: u64, h: &MavHeader, msg: MavMessage) -> Vec<MavMessage> {
        let from = format!("{}/{}", h.system_id, h.component_id);
        let for_us = |t: u8| t == 0 || t == self.sysid;
        match msg {
            MavMessage::SET_POSITION_TARGET_LOCAL_NED(sp) => {
                if !for_us(sp.target_system) {
                    self.report.setpoints.ignored_target += 1;
                } else if sp.coordinate_frame != mav::MavFrame::MAV_FRAME_LOCAL_NED {
                    self.report.setpoints.ignored_frame += 1;
                } else {
                    match setpoint_of(&sp) {
                        Some(s) => {
                            self.report.setpoints.received += 1;
                            self.logic.on_setpoint(now);
                            if self.logic.mode == Mode::OFFBOARD {
                                self.report.setpoints.in_offboard += 1;
                                if let Some(last) = self.last_offboard_setpoint_ns {
                                    let gap = now.saturating_sub(last) as f64 * 1e-6;
                                    self.report.setpoints.offboard_largest_gap_ms = self.report.setpoints.offboard_largest_gap_ms.max(gap);
                                }
                                self.last_offboard_setpoint_ns = Some(now);
                                self.offboard_setpoint_span.0.get_or_insert(now);
                                self.offboard_setpoint_span.1 = now;
                            }
                            self.setpoint = Some(s);
                        }
                        None => self.report.setpoints.ignored_non_finite += 1,
                    }
                }
                Vec::new()
            }
            MavMessage::COMMAND_LONG(c) if for_us(c.target_system) => {
                let result = match c.command {
                    mav::MavCmd::MAV_CMD_DO_SET_MODE => {
                        let mode = Mode { main: c.param2 as u8, sub: c.param3 as u8 };
                        let r = self.logic.request_mode(now, mode, from.clone());
                        self.report.mode_requests.push(ModeRequest { t_s: now as f64 * 1e-9, mode: mode.name(), from, result: r });
                        r
                    }
                    mav::MavCmd::MAV_CMD_COMPONENT_ARM_DISARM => {
                        self.report.arm_requests += 1;
                        let arm = c.param1 > 0.5;
                        if arm != self.logic.armed {
                            eprintln!("[mock_px4] {:.3} s: {} by {from}", now as f64 * 1e-9, if arm { "armed" } else { "disarmed" });
                        }
                        self.logic.armed = arm;
                        px4::ACCEPTED
                    }
                    mav::MavCmd::MAV_CMD_SET_MESSAGE_INTERVAL => {
                        self.report.message_interval_requests += 1;
                        let (id, us) = (c.param1 as u32, c.param2 as f64);
                        match id {
                            331 | 32 if us > 0.0 => self.state_period_ns = (us.clamp(1e6 / 50.0, 1e6 / 30.0) * 1e3) as u64,
                            245 if us > 0.0 => self.ext_period_ns = (us.clamp(1e5, 2e6) * 1e3) as u64,
                            _ => {}
                        }
                        px4::ACCEPTED
                    }
                    _ => px4::UNSUPPORTED,
                };
                vec![messages::command_ack(c.command, result, h.system_id as u8, h.component_id)]
            }
            _ => Vec::new(),
        }
    }

    /// One plant step of `h` seconds.
    fn step(&mut self, h: f64) {
        // A hold mode entered (by a request, the pilot or a failsafe) holds where the vehicle stops.
        if self.logic.mode != self.mode_seen {
            self.mode_seen = self.logic.mode;
            if self.mode_seen != Mode::OFFBOARD {
                self.hold_at = None;
            }
        }
        let u = if !self.logic.armed {
            self.body.v = [0.0; 3];
            [0.0; 3]
        } else if self.logic.mode == Mode::OFFBOARD {
            match self.setpoint {
                Some(s) => {
                    if let Some(y) = s.yaw {
                        let d = wrap_pi(y - self.yaw);
                        self.yaw = wrap_pi(self.yaw + d.clamp(-YAW_RATE_MAX * h, YAW_RATE_MAX * h));
                    }
                    self.hold_at = None;
                    self.body.control(&self.agent, &s.target)
                }
                None => self.hold(),
            }
        } else {
            self.hold()
        };
        self.body.step(&self.agent, u, h);
        self.report.max_speed = self.report.max_speed.max(speed(self.body.v));
    }

    /// Hold modes: brake, then hold where the vehicle stopped.
    fn hold(&mut self) -> [f64; 3] {
        match self.hold_at {
            Some(p) => self.body.control(&self.agent, &Target { p: Some(p), v: Some([0.0; 3]), a: None }),
            None => {
                if speed(self.body.v) < 0.3 {
                    self.hold_at = Some(self.body.p);
                }
                self.body.control(&self.agent, &Target { p: None, v: Some([0.0; 3]), a: None })
            }
        }
    }
}

fn wrap_pi(a: f64) -> f64 {
    use std::f64::consts::PI;
    let mut a = a % (2.0 * PI);
    if a > PI {
        a -= 2.0 * PI
    } else if a <= -PI {
        a += 2.0 * PI
    }
    a
}

/// The setpoint with its type mask applied; `None` if a used field is not finite.
fn setpoint_of(sp: &mav::SET_POSITION_TARGET_LOCAL_NED_DATA) -> Option<Setpoint> {
    use mav::PositionTargetTypemask as M;
    let m = sp.type_mask;
    let vec = |ignore: M, x: f32, y: f32, z: f32| -> Result<Option<[f64; 3]>, ()> {
        if m.contains(ignore) {
            return Ok(None);
        }
        let v = [x as f64, y as f64, z as f64];
        if v.iter().all(|c| c.is_finite()) {
            Ok(Some(v))
        } else {
            Err(())
        }
    };
    let p = vec(
        M::POSITION_TARGET_TYPEMASK_X_IGNORE | M::POSITION_TARGET_TYPEMASK_Y_IGNORE | M::POSITION_TARGET_TYPEMASK_Z_IGNORE,
        sp.x,
        sp.y,
        sp.z,
    )
    .ok()?;
    let v = vec(
        M::POSITION_TARGET_TYPEMASK_VX_IGNORE | M::POSITION_TARGET_TYPEMASK_VY_IGNORE | M::POSITION_TARGET_TYPEMASK_VZ_IGNORE,
        sp.vx,
        sp.vy,
        sp.vz,
    )
    .ok()?;
    let a = if m.contains(M::POSITION_TARGET_TYPEMASK_FORCE_SET) {
        None
    } else {
        vec(
            M::POSITION_TARGET_TYPEMASK_AX_IGNORE | M::POSITION_TARGET_TYPEMASK_AY_IGNORE | M::POSITION_TARGET_TYPEMASK_AZ_IGNORE,
            sp.afx,
            sp.afy,
            sp.afz,
        )
        .ok()?
    };
    let yaw = if m.contains(M::POSITION_TARGET_TYPEMASK_YAW_IGNORE) || !sp.yaw.is_finite() { None } else { Some(sp.yaw as f64) };
    Some(Setpoint { target: Target { p, v, a }, yaw })
}
