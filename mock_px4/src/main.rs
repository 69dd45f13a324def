//! `mock_px4`: a MAVLink vehicle simulator for the bridge's tests and the demo, as strict as PX4.
//! It flies PX4's multicopter position controller ([`control`]) on an estimate ([`estimate`])
//! of an airframe in the wind ([`plant`]), speaks PX4's MAVLink ([`messages`], the parameter
//! protocol with PX4's defaults: [`params`]) and enforces the commander's rules ([`px4`]): the
//! offboard rules and failsafes, arming, auto-disarm, takeoff, RTL and landing ([`sim`]), over a
//! UDP link with injected faults ([`link`]). One thread, a 1 ms loop; see docs/px4.md.

// Per-axis vector arithmetic reads best indexed.
#![allow(clippy::needless_range_loop)]

mod args;
mod control;
mod estimate;
mod link;
mod messages;
mod params;
mod plant;
mod px4;
mod sim;

use std::net::{SocketAddr, ToSocketAddrs};
use std::process::ExitCode;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use clap::Parser as _;
use mavlink::dialects::common::{self as mav, MavMessage};
use mavlink::{MavHeader, MavlinkReader};
use runtime::run_report::mock_px4::{EkfReset, LandedState, MockPx4Record};
use runtime::run_report::{flight_log_path, FlightLog};

use args::Args;
use estimate::Estimator;
use link::{Faults, FaultyLink};
use params::Params;
use plant::{speed, Airframe, Vehicle};
use px4::{Commander, Mode};
use sim::{Hooks, Sim, Wind, COMPID};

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

/// The thrust lags of a mid-size multicopter: its attitude loop (tilt) and its motors (collective).
const THRUST_TAU_S: f64 = 0.15;
const THRUST_TAU_Z_S: f64 = 0.05;

/// `T:MODE` of `--pilot-mode-at-s`.
fn pilot_switch(s: &str) -> Result<(u64, Mode), String> {
    let (t, m) = s.split_once(':').ok_or_else(|| format!("--pilot-mode-at-s {s:?}: expected T:MODE"))?;
    let t: f64 = t.trim().parse().map_err(|e| format!("--pilot-mode-at-s {s:?}: {e}"))?;
    if !(t >= 0.0 && t.is_finite()) {
        return Err(format!("--pilot-mode-at-s {s:?}: T must be >= 0"));
    }
    Ok(((t * 1e9) as u64, Mode::parse(m.trim())?))
}

fn run(a: &Args) -> Result<(), String> {
    if !(a.mass > 0.0 && a.dt > 0.0 && (0.0..1.0).contains(&a.drag) && a.step_ms > 0.0 && a.step_ms <= 20.0) {
        return Err("need --mass > 0, --dt > 0, 0 <= --drag < 1, 0 < --step-ms <= 20".into());
    }
    if !(a.gusts >= 0.0 && a.gusts.is_finite()) {
        return Err("need --gusts >= 0".into());
    }
    let start_mode = Mode::parse(&a.start_mode)?;
    if start_mode == Mode::OFFBOARD || start_mode == Mode::TAKEOFF {
        return Err(format!("--start-mode {}: a vehicle cannot start in it", a.start_mode));
    }
    let mut params = Params::default();
    params.set("MAV_SYS_ID", a.sysid as f64);
    if let Some(t) = a.of_loss_t {
        params.set("COM_OF_LOSS_T", t);
    }
    for p in &a.param {
        params.set_from_arg(p)?;
    }
    let mut pilot: Vec<(u64, Mode)> = a.pilot_mode_at_s.iter().map(|s| pilot_switch(s)).collect::<Result<_, _>>()?;
    pilot.sort_by_key(|p| p.0);
    let remote: SocketAddr =
        a.remote.to_socket_addrs().map_err(|e| format!("--remote {}: {e}", a.remote))?.next().ok_or("--remote: no address")?;
    let faults = Faults {
        loss: a.loss.clamp(0.0, 1.0),
        delay_ns: (a.delay_ms.max(0.0) * 1e6) as u64,
        jitter_ns: (a.jitter_ms.max(0.0) * 1e6) as u64,
    };
    let mut link = FaultyLink::bind(&a.bind, faults, a.seed).map_err(|e| format!("--bind {}: {e}", a.bind))?;

    let frame = Airframe { mass: a.mass, drag: a.drag * a.mass / a.dt, tau: THRUST_TAU_S, tau_z: THRUST_TAU_Z_S };
    // On the ground when disarmed, or when the start is at ground level.
    let grounded = a.disarmed || a.start[2] > -0.05;
    let vehicle = if grounded { Vehicle::on_ground(frame, a.start) } else { Vehicle::hovering(frame, a.start) };
    let landed = match (grounded, start_mode) {
        (true, _) => LandedState::OnGround,
        (false, Mode::LAND) => LandedState::Landing,
        (false, _) => LandedState::InAir,
    };
    // A pilot (and so an RC) is there when the start mode is flown by hand or a pilot hook is set.
    let manual_control = start_mode.manual() || a.pilot_posctl_after_offboard_s.is_some() || !pilot.is_empty();
    let cmd = Commander::new(start_mode, !a.disarmed, landed, manual_control);
    let est = Estimator::new(a.seed, a.odometry_frame, a.start_yaw_deg.to_radians());
    let wind = Wind::new(a.wind, a.gusts, a.seed);
    let hooks = Hooks { no_param_answers: a.no_param_answers, drop_offboard_ack: a.drop_offboard_ack };
    let mut sim = Sim::new(params, vehicle, est, wind, a.start_yaw_deg.to_radians(), cmd, a.state_hz, a.sysid, hooks);
    sim.report.autopilot = a.autopilot;
    sim.report.sysid = a.sysid;
    sim.report.wind.mean_ned = a.wind;
    sim.report.wind.gust_sigma_m_s = a.gusts;
    sim.report.estimate.odometry_frame = a.odometry_frame;
    sim.report.estimate.sigma_xy_m = estimate::SIGMA_XY_M;
    sim.report.estimate.sigma_z_m = estimate::SIGMA_Z_M;

    let mut flight_log = match &a.report {
        Some(r) => Some(FlightLog::create(&flight_log_path(r)).map_err(|e| format!("{}: {e}", flight_log_path(r).display()))?),
        None => None,
    };
    eprintln!(
        "[mock_px4] ready: {} -> {remote}, start {:?} NED in {}{}{}, wind {:?} m/s, loss {} delay {} ms jitter {} ms",
        link.local_addr().map_or("?".into(), |x| x.to_string()),
        a.start,
        start_mode.name(),
        if a.disarmed { " (disarmed)" } else { "" },
        if grounded { " on the ground" } else { "" },
        a.wind,
        a.loss,
        a.delay_ms,
        a.jitter_ms
    );

    let t0 = Instant::now();
    let now_ns = || t0.elapsed().as_nanos() as u64;
    let step_ns = (a.step_ms * 1e6) as u64;
    let (mut sim_ns, mut next_state, mut next_hb, mut next_ext, mut next_sample) = (0u64, 0u64, 0u64, 0u64, 0u64);
    let stray_ns = a.stray_ack_every_s.filter(|s| *s > 0.0).map(|s| (s * 1e9) as u64);
    let mut next_stray = stray_ns.unwrap_or(u64::MAX);
    let mut ekf_reset_ns = a.ekf_reset_at_s.map(|s| (s.max(0.0) * 1e9) as u64);
    let mut seq: u8 = 0;
    let mut header = || {
        seq = seq.wrapping_add(1);
        MavHeader { system_id: a.sysid as u32, component_id: COMPID, sequence: seq }
    };
    let pilot_ns = a.pilot_posctl_after_offboard_s.map(|s| (s * 1e9) as u64);
    let mut pilot_done = false;
    let mut pilot_next = 0usize;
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
            sim.step(sim_ns, step_ns as f64 * 1e-9);
        }
        sim.tick(now);
        if let (Some(after), Some(first), false) = (pilot_ns, sim.cmd.first_offboard_ns, pilot_done) {
            if now >= first + after {
                pilot_done = true;
                sim.cmd.set_mode(now, Mode::POSCTL, "pilot (test hook --pilot-posctl-after-offboard-s)".into());
            }
        }
        while pilot_next < pilot.len() && now >= pilot[pilot_next].0 {
            let mode = pilot[pilot_next].1;
            pilot_next += 1;
            // The pilot's switch goes through the same checks as a command (OFFBOARD needs its stream).
            if mode == Mode::OFFBOARD && sim.cmd.recent_setpoints(now) <= 2 {
                eprintln!("[mock_px4] {:.3} s: the pilot's OFFBOARD refused: no setpoint stream", now as f64 * 1e-9);
            } else {
                sim.cmd.set_mode(now, mode, "pilot (test hook --pilot-mode-at-s)".into());
            }
        }
        if ekf_reset_ns.is_some_and(|t| now >= t) {
            ekf_reset_ns = None;
            let jump = sim.ekf_reset();
            eprintln!(
                "[mock_px4] {:.3} s: EKF reset, the estimate jumped {jump:.2?} m (reset_counter {})",
                now as f64 * 1e-9,
                sim.est.resets
            );
            sim.report.estimate.resets.push(EkfReset { t_s: now as f64 * 1e-9, jump_m: jump });
        }
        if now >= next_stray {
            next_stray += stray_ns.expect("set with it");
            sim.report.stray_acks_sent += 1;
            let ack =
                messages::command_ack(mav::MavCmd::MAV_CMD_DO_SET_MODE, runtime::run_report::mock_px4::CommandResult::Accepted, 42, 1);
            link.send(now, messages::encode(header(), &ack), remote);
        }
        if now >= next_state {
            next_state = now.max(next_state + sim.state_period_ns);
            let (p, v) = (sim.est_p(), sim.est_v());
            let (var_p, var_v) = sim.est.variances();
            let yaw = sim.est.yaw(sim.yaw);
            let odo = messages::odometry(now / 1000, p, v, yaw, sim.est.frame, sim.est.resets, var_p, var_v);
            let lp = messages::local_position((now / 1_000_000) as u32, p, v);
            link.send(now, messages::encode(header(), &odo), remote);
            link.send(now, messages::encode(header(), &lp), remote);
        }
        if now >= next_hb {
            next_hb += 1_000_000_000;
            let hb = messages::heartbeat(sim.cmd.mode, sim.cmd.armed, a.autopilot, !sim.cmd.on_ground());
            link.send(now, messages::encode(header(), &hb), remote);
        }
        if now >= next_ext {
            next_ext = now.max(next_ext + sim.ext_period_ns);
            link.send(now, messages::encode(header(), &messages::extended_sys_state(sim.cmd.landed)), remote);
        }
        if now >= next_sample {
            next_sample += 100_000_000;
            runtime::run_report::record(&mut flight_log, &MockPx4Record::Path(sim.path_sample()));
        }
        // 1 ms loop: the delays and the failsafe timer resolve to a millisecond.
        let next = (now / 1_000_000 + 1) * 1_000_000;
        std::thread::sleep(Duration::from_nanos(next.saturating_sub(now_ns())));
    }
    let now = now_ns();
    let mut rep = std::mem::take(&mut sim.report);
    rep.duration_s = now as f64 * 1e-9;
    rep.mode_timeline = sim.cmd.timeline.clone();
    rep.failsafes = sim.cmd.failsafes.clone();
    rep.arming = sim.cmd.arming.clone();
    rep.final_mode = sim.cmd.mode.name();
    rep.armed = sim.cmd.armed;
    rep.landed_state = sim.cmd.landed;
    rep.final_speed = speed(sim.vehicle.v);
    rep.final_position_ned = sim.vehicle.p;
    rep.link = link.counters;
    rep.params_in_force = sim.params.snapshot();
    rep.estimate.reset_counter = sim.est.resets;
    if let (Some(first), last) = sim.offboard_setpoint_span {
        let span = last.saturating_sub(first) as f64 * 1e-9;
        if span > 0.0 {
            rep.setpoints.offboard_rate_hz = (rep.setpoints.in_offboard.saturating_sub(1)) as f64 / span;
        }
    }
    rep.flight_log = runtime::run_report::close_flight_log(flight_log, "mock_px4");
    eprintln!(
        "[mock_px4] stopped after {:.1} s in {} ({}, {:?}): {} setpoints ({} in OFFBOARD at {:.1} Hz, largest gap {:.0} ms), {} failsafes, max speed {:.2} m/s, worst tracking {:.2} m",
        rep.duration_s,
        rep.final_mode,
        if rep.armed { "armed" } else { "disarmed" },
        rep.landed_state,
        rep.setpoints.received,
        rep.setpoints.in_offboard,
        rep.setpoints.offboard_rate_hz,
        rep.setpoints.offboard_largest_gap_ms,
        rep.failsafes.len(),
        rep.max_speed,
        rep.tracking.max_m
    );
    if let Some(path) = &a.report {
        runtime::run_report::write_json(path, &rep).map_err(|e| format!("{}: {e}", path.display()))?;
    }
    Ok(())
}
