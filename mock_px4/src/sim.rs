//! The simulated vehicle: what arrives over MAVLink, the commander's rules ([`crate::px4`]), the
//! navigator of the auto modes, PX4's position controller ([`crate::control`]) on the estimate
//! ([`crate::estimate`]) and the airframe ([`crate::plant`]) in the wind.
//!
//! The auto modes, as PX4's navigator and flight tasks fly them (simplified to what a bridge sees):
//! - AUTO.LOITER (and POSCTL with the sticks centred): brake to a stop, hold where it stopped.
//! - AUTO.TAKEOFF: climb over the takeoff point to `MIS_TAKEOFF_ALT` above home (or the
//!   command's altitude), then AUTO.LOITER.
//! - AUTO.RTL: climb to the return altitude (`RTL_RETURN_ALT`, less near home as PX4's 45 degree
//!   cone allows, at least `RTL_DESCEND_ALT`; never down), fly home at `MPC_XY_CRUISE`, descend to
//!   `RTL_DESCEND_ALT`, wait `RTL_LAND_DELAY` (negative: for ever), land.
//! - AUTO.LAND: descend over the point where it began at `MPC_Z_V_AUTO_DN`, slowing between
//!   `MPC_LAND_ALT1` and `MPC_LAND_ALT2` to `MPC_LAND_SPEED`; on the ground the land detector
//!   says ON_GROUND after 0.5 s and the commander disarms after `COM_DISARM_LAND`.
//! - ALTCTL: altitude held, attitude level (the wind carries it); MANUAL / STABILIZED: hover
//!   thrust, level.
//!
//! On the ground an armed vehicle idles until a mode asks to climb (AUTO.TAKEOFF, or an OFFBOARD
//! setpoint more than 0.2 m above it or climbing faster than 0.3 m/s).

use mavlink::dialects::common::{self as mav, MavMessage};
use mavlink::MavHeader;
use runtime::run_report::mock_px4::{
    ArmingReason, CommandResult, FailsafeKind, LandedState, MockPx4Report, ModeRequest, ParamSet, PathSample,
};

use crate::control::{norm, ControlSetpoint, Gains, PositionControl, V3};
use crate::estimate::Estimator;
use crate::link::Rng;
use crate::params::{self, Params};
use crate::plant::{speed, Vehicle};
use crate::px4::{datalink_loss_action, Commander, Mode, FORCE_DISARM};

/// The mock's component id (MAV_COMP_ID_AUTOPILOT1).
pub const COMPID: u8 = 1;
/// The land detector's time on the ground before it says landed [s].
const LAND_DETECT_S: f64 = 0.5;
/// The attitude controller's yaw P gain (PX4's MC_YAW_P default).
const YAW_P: f64 = 2.8;

/// The wind: constant plus a seeded first-order (3 s) random gust per axis.
pub struct Wind {
    pub mean: V3,
    pub sigma: f64,
    gust: V3,
    rng: Rng,
}

impl Wind {
    pub fn new(mean: V3, sigma: f64, seed: u64) -> Self {
        Wind { mean, sigma, gust: [0.0; 3], rng: Rng::new(seed ^ 0x0057_1a0d) }
    }

    pub fn step(&mut self, h: f64) -> V3 {
        if self.sigma > 0.0 {
            let decay = (-h / 3.0).exp();
            for i in 0..3 {
                let u1 = self.rng.uniform().max(1e-12);
                let u2 = self.rng.uniform();
                let n = (-2.0 * u1.ln()).sqrt() * (2.0 * std::f64::consts::PI * u2).cos();
                // Vertical gusts are weaker near the ground than horizontal ones.
                let s = if i == 2 { 0.3 * self.sigma } else { self.sigma };
                self.gust[i] = self.gust[i] * decay + s * (1.0 - decay * decay).sqrt() * n;
            }
        }
        [self.mean[0] + self.gust[0], self.mean[1] + self.gust[1], self.mean[2] + self.gust[2]]
    }
}

#[derive(Clone, Copy, Debug, PartialEq)]
enum RtlPhase {
    Climb,
    Return,
    Descend,
    Wait { since_s: f64 },
    Land,
}

/// What the navigator keeps per mode (reset on a mode change).
#[derive(Clone, Copy, Debug, Default)]
struct Nav {
    hold_at: Option<V3>,
    takeoff: Option<V3>,
    land_xy: Option<[f64; 2]>,
    alt_hold: Option<f64>,
    rtl: Option<(RtlPhase, f64)>,
}

/// The test hooks and options that change what the mock does.
pub struct Hooks {
    pub no_param_answers: bool,
    pub drop_offboard_ack: bool,
}

pub struct Sim {
    pub params: Params,
    pub vehicle: Vehicle,
    pub control: PositionControl,
    acc_filt: V3,
    pub est: Estimator,
    pub wind: Wind,
    wind_now: V3,
    pub yaw: f64,
    pub cmd: Commander,
    nav: Nav,
    mode_seen: Mode,
    /// The latest OFFBOARD setpoint (local frame) and its yaw.
    pub setpoint: Option<(ControlSetpoint, Option<f64>)>,
    /// Home, true NED (on the ground below the start).
    pub home: V3,
    pub report: MockPx4Report,
    last_offboard_setpoint_ns: Option<u64>,
    pub offboard_setpoint_span: (Option<u64>, u64),
    pub state_period_ns: u64,
    pub ext_period_ns: u64,
    pub sysid: u8,
    pub hooks: Hooks,
    /// The last HEARTBEAT from a ground station (NAV_DLL_ACT's link).
    last_gcs_ns: Option<u64>,
    datalink_lost: bool,
    /// When the land detector said landed.
    landed_at_ns: Option<u64>,
    pub t_s: f64,
}

/// The setpoint with its type mask applied (NaN where ignored); `None` if a used field is not
/// finite (counted and ignored, as the bridge must never send one).
pub fn setpoint_of(sp: &mav::SET_POSITION_TARGET_LOCAL_NED_DATA) -> Option<(ControlSetpoint, Option<f64>)> {
    use mav::PositionTargetTypemask as M;
    let m = sp.type_mask;
    let pick = |bit: M, x: f32| -> Result<f64, ()> {
        if m.contains(bit) {
            Ok(f64::NAN)
        } else if x.is_finite() {
            Ok(x as f64)
        } else {
            Err(())
        }
    };
    let pos = [
        pick(M::POSITION_TARGET_TYPEMASK_X_IGNORE, sp.x).ok()?,
        pick(M::POSITION_TARGET_TYPEMASK_Y_IGNORE, sp.y).ok()?,
        pick(M::POSITION_TARGET_TYPEMASK_Z_IGNORE, sp.z).ok()?,
    ];
    let vel = [
        pick(M::POSITION_TARGET_TYPEMASK_VX_IGNORE, sp.vx).ok()?,
        pick(M::POSITION_TARGET_TYPEMASK_VY_IGNORE, sp.vy).ok()?,
        pick(M::POSITION_TARGET_TYPEMASK_VZ_IGNORE, sp.vz).ok()?,
    ];
    let acc = if m.contains(M::POSITION_TARGET_TYPEMASK_FORCE_SET) {
        [f64::NAN; 3]
    } else {
        [
            pick(M::POSITION_TARGET_TYPEMASK_AX_IGNORE, sp.afx).ok()?,
            pick(M::POSITION_TARGET_TYPEMASK_AY_IGNORE, sp.afy).ok()?,
            pick(M::POSITION_TARGET_TYPEMASK_AZ_IGNORE, sp.afz).ok()?,
        ]
    };
    let yaw = if m.contains(M::POSITION_TARGET_TYPEMASK_YAW_IGNORE) || !sp.yaw.is_finite() { None } else { Some(sp.yaw as f64) };
    Some((ControlSetpoint { pos, vel, acc }, yaw))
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

impl Sim {
    #[allow(clippy::too_many_arguments)]
    pub fn new(
        params: Params,
        vehicle: Vehicle,
        est: Estimator,
        wind: Wind,
        yaw: f64,
        cmd: Commander,
        state_hz: f64,
        sysid: u8,
        hooks: Hooks,
    ) -> Self {
        // Home: where a vehicle on the ground stands; for one that starts in the air (as after a
        // takeoff), the local origin (where PX4's EKF started and home was set).
        let home = if vehicle.on_the_ground() { [vehicle.p[0], vehicle.p[1], 0.0] } else { [0.0; 3] };
        let hold = vehicle.p;
        Sim {
            params,
            vehicle,
            control: PositionControl::default(),
            acc_filt: [0.0; 3],
            est,
            wind,
            wind_now: [0.0; 3],
            yaw,
            mode_seen: cmd.mode,
            cmd,
            nav: Nav { hold_at: None, ..Default::default() },
            setpoint: None,
            home,
            report: MockPx4Report::default(),
            last_offboard_setpoint_ns: None,
            offboard_setpoint_span: (None, 0),
            state_period_ns: (1e9 / state_hz.clamp(1.0, 1000.0)) as u64,
            ext_period_ns: 500_000_000,
            sysid,
            hooks,
            last_gcs_ns: None,
            datalink_lost: false,
            landed_at_ns: None,
            t_s: 0.0,
        }
        .with_hold(hold)
    }

    fn with_hold(mut self, at_ned: V3) -> Self {
        if self.vehicle.p[2] < -0.05 {
            self.nav.hold_at = Some(self.est.position(at_ned));
        }
        self
    }

    fn p(&self, name: &str) -> f64 {
        self.params.get(name)
    }

    /// The estimated position, local frame.
    pub fn est_p(&self) -> V3 {
        self.est.position(self.vehicle.p)
    }

    pub fn est_v(&self) -> V3 {
        self.est.to_local(self.vehicle.v)
    }

    fn home_local(&self) -> V3 {
        let h = self.est.to_local(self.home);
        [h[0] + self.est.shift[0], h[1] + self.est.shift[1], h[2] + self.est.shift[2]]
    }

    /// One message; returns the replies (to its sender).
    pub fn handle(&mut self, now: u64, h: &MavHeader, msg: MavMessage) -> Vec<MavMessage> {
        let from = format!("{}/{}", h.system_id, h.component_id);
        let sysid = self.sysid;
        // PX4's mavlink_receiver: a setpoint for system 0 or ours, component 0 or ours.
        let setpoint_for_us = |s: u8, c: u8| (s == 0 || s == sysid) && (c == 0 || c == COMPID);
        // PX4's evaluate_target_ok: a command (and a parameter message) for exactly our system,
        // component ours or MAV_COMP_ID_ALL; broadcast only for REQUEST_AUTOPILOT_CAPABILITIES and
        // REQUEST_PROTOCOL_VERSION.
        let addressed = |this: &mut Self, s: u8, c: u8, broadcast_ok: bool| -> bool {
            if s != sysid && !(broadcast_ok && s == 0) {
                this.report.commands_ignored_other_system += 1;
                false
            } else if c != 0 && c != COMPID && s != 0 {
                this.report.commands_ignored_other_component += 1;
                false
            } else {
                true
            }
        };
        match msg {
            MavMessage::HEARTBEAT(hb) => {
                if hb.mavtype == mav::MavType::MAV_TYPE_GCS {
                    self.last_gcs_ns = Some(now);
                    self.datalink_lost = false;
                }
                Vec::new()
            }
            MavMessage::SET_POSITION_TARGET_LOCAL_NED(sp) => {
                if !setpoint_for_us(sp.target_system, sp.target_component) {
                    self.report.setpoints.ignored_target += 1;
                } else if sp.coordinate_frame != mav::MavFrame::MAV_FRAME_LOCAL_NED {
                    self.report.setpoints.ignored_frame += 1;
                } else {
                    match setpoint_of(&sp) {
                        Some(s) => {
                            self.report.setpoints.received += 1;
                            self.cmd.on_setpoint(now);
                            if self.cmd.mode == Mode::OFFBOARD {
                                let st = &mut self.report.setpoints;
                                st.in_offboard += 1;
                                if let Some(last) = self.last_offboard_setpoint_ns {
                                    let gap = now.saturating_sub(last) as f64 * 1e-6;
                                    st.offboard_largest_gap_ms = st.offboard_largest_gap_ms.max(gap);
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
            MavMessage::COMMAND_LONG(c) => {
                // Deprecated in MAVLink, still the two PX4 takes as broadcast.
                #[allow(deprecated)]
                let broadcast_ok = matches!(
                    c.command,
                    mav::MavCmd::MAV_CMD_REQUEST_AUTOPILOT_CAPABILITIES | mav::MavCmd::MAV_CMD_REQUEST_PROTOCOL_VERSION
                );
                if !addressed(self, c.target_system, c.target_component, broadcast_ok) {
                    return Vec::new();
                }
                let result = self.command(now, &c, from);
                match result {
                    // --drop-offboard-ack: accepted, the ACK never sent.
                    Some(CommandResult::Accepted)
                        if self.hooks.drop_offboard_ack
                            && c.command == mav::MavCmd::MAV_CMD_DO_SET_MODE
                            && self.cmd.mode == Mode::OFFBOARD =>
                    {
                        eprintln!("[mock_px4] OFFBOARD accepted, its COMMAND_ACK dropped (test hook --drop-offboard-ack)");
                        Vec::new()
                    }
                    Some(r) => vec![crate::messages::command_ack(c.command, r, h.system_id as u8, h.component_id)],
                    None => Vec::new(),
                }
            }
            MavMessage::PARAM_REQUEST_READ(r) => {
                if !addressed(self, r.target_system, r.target_component, false) {
                    return Vec::new();
                }
                if self.hooks.no_param_answers {
                    self.report.params.unanswered += 1;
                    return Vec::new();
                }
                let index = if r.param_index >= 0 {
                    Some(r.param_index as usize).filter(|i| *i < self.params.len())
                } else {
                    r.param_id.to_str().ok().and_then(|n| self.params.index_of(n.trim_end_matches('\0')))
                };
                match index {
                    Some(i) => {
                        self.report.params.reads += 1;
                        self.param_values(&[i])
                    }
                    None => {
                        // PX4 answers an unknown name with nothing (a client times out).
                        self.report.params.unknown_reads += 1;
                        Vec::new()
                    }
                }
            }
            MavMessage::PARAM_REQUEST_LIST(r) => {
                if !addressed(self, r.target_system, r.target_component, false) {
                    return Vec::new();
                }
                if self.hooks.no_param_answers {
                    self.report.params.unanswered += 1;
                    return Vec::new();
                }
                self.report.params.list_requests += 1;
                let all: Vec<usize> = (0..self.params.len()).collect();
                self.param_values(&all)
            }
            MavMessage::PARAM_SET(s) => {
                if !addressed(self, s.target_system, s.target_component, false) {
                    return Vec::new();
                }
                if self.hooks.no_param_answers {
                    self.report.params.unanswered += 1;
                    return Vec::new();
                }
                let name = s.param_id.to_str().unwrap_or("").trim_end_matches('\0').to_string();
                let Some(i) = self.params.index_of(&name) else {
                    self.report.params.unknown_sets += 1;
                    return Vec::new();
                };
                let kind = self.params.at(i).expect("indexed").kind;
                let value = params::decode(kind, s.param_value);
                self.params.set(&name, value);
                let now_value = self.params.get(&name);
                eprintln!("[mock_px4] {:.3} s: PARAM_SET {name} = {now_value} by {from}", now as f64 * 1e-9);
                self.report.params.sets.push(ParamSet { t_s: now as f64 * 1e-9, name, value: now_value, from });
                self.param_values(&[i])
            }
            _ => Vec::new(),
        }
    }

    fn param_values(&mut self, indices: &[usize]) -> Vec<MavMessage> {
        let n = self.params.len();
        self.report.params.values_sent += indices.len() as u64;
        indices.iter().map(|&i| crate::messages::param_value(&self.params.at(i).expect("in range"), i, n)).collect()
    }

    /// A COMMAND_LONG for us; `None`: no ACK.
    fn command(&mut self, now: u64, c: &mav::COMMAND_LONG_DATA, from: String) -> Option<CommandResult> {
        let t = now as f64 * 1e-9;
        Some(match c.command {
            mav::MavCmd::MAV_CMD_DO_SET_MODE => {
                let mode = Mode { main: c.param2 as u8, sub: c.param3 as u8 };
                // PX4 reads param2/param3 as its custom mode only with MAV_MODE_FLAG_CUSTOM_MODE_ENABLED
                // in param1 (Commander.cpp); without it they mean nothing to the mock.
                let r = if (c.param1 as u32) & 1 == 0 {
                    CommandResult::Unsupported
                } else if mode == Mode::TAKEOFF {
                    self.start_takeoff(now, f32::NAN, from.clone(), true)
                } else {
                    self.cmd.request_mode(now, mode, from.clone())
                };
                self.report.mode_requests.push(ModeRequest { t_s: t, mode: mode.name(), from, result: r });
                r
            }
            mav::MavCmd::MAV_CMD_COMPONENT_ARM_DISARM => {
                self.report.arm_requests += 1;
                self.cmd.request_arming(now, c.param1 > 0.5, c.param2 == FORCE_DISARM)
            }
            mav::MavCmd::MAV_CMD_NAV_TAKEOFF => self.start_takeoff(now, c.param7, from, false),
            mav::MavCmd::MAV_CMD_NAV_LAND => {
                self.cmd.set_mode(now, Mode::LAND, format!("NAV_LAND from {from}"));
                CommandResult::Accepted
            }
            mav::MavCmd::MAV_CMD_NAV_RETURN_TO_LAUNCH => {
                self.cmd.set_mode(now, Mode::RTL, format!("NAV_RETURN_TO_LAUNCH from {from}"));
                CommandResult::Accepted
            }
            mav::MavCmd::MAV_CMD_SET_MESSAGE_INTERVAL => {
                self.report.message_interval_requests += 1;
                let (id, us) = (c.param1 as u32, c.param2 as f64);
                match id {
                    331 | 32 if us > 0.0 => self.state_period_ns = (us.clamp(1e6 / 50.0, 1e6 / 30.0) * 1e3) as u64,
                    245 if us > 0.0 => self.ext_period_ns = (us.clamp(1e5, 1e6) * 1e3) as u64,
                    _ => {}
                }
                CommandResult::Accepted
            }
            _ => CommandResult::Unsupported,
        })
    }

    /// MAV_CMD_NAV_TAKEOFF (`alt_amsl`: param7, NaN for `MIS_TAKEOFF_ALT` above home; the mock's
    /// home is at 0 m AMSL), or DO_SET_MODE AUTO.TAKEOFF.
    fn start_takeoff(&mut self, now: u64, alt_amsl: f32, from: String, by_mode: bool) -> CommandResult {
        if !self.cmd.armed && !by_mode {
            eprintln!("[mock_px4] {:.3} s: takeoff refused: disarmed", now as f64 * 1e-9);
            return CommandResult::TemporarilyRejected;
        }
        let home = self.home_local();
        let above = if alt_amsl.is_finite() { alt_amsl as f64 } else { self.p("MIS_TAKEOFF_ALT") };
        let e = self.est_p();
        let z = (home[2] - above).min(e[2]);
        let how = if by_mode { "DO_SET_MODE" } else { "NAV_TAKEOFF" };
        self.cmd.set_mode(now, Mode::TAKEOFF, format!("{how} from {from} to {above:.1} m above home"));
        self.mode_seen = Mode::TAKEOFF;
        self.nav = Nav { takeoff: Some([e[0], e[1], z]), ..Default::default() };
        CommandResult::Accepted
    }

    /// The commander's periodic checks (failsafes, the pilot's switches are the caller's).
    pub fn tick(&mut self, now: u64) {
        let (of_loss_t, obl, rcl) = (self.p("COM_OF_LOSS_T"), self.p("COM_OBL_RC_ACT") as i32, self.p("NAV_RCL_ACT") as i32);
        self.cmd.check_offboard_loss(now, of_loss_t, obl, rcl);
        // GCS link loss: only after a ground station was heard, armed, not excepted, not landing.
        let dll = self.p("NAV_DLL_ACT") as i32;
        if let (Some(last), false, true) = (self.last_gcs_ns, self.datalink_lost, self.cmd.armed) {
            let timeout = self.p("COM_DL_LOSS_T");
            let except = self.p("COM_DLL_EXCEPT") as i32;
            let mode = self.cmd.mode;
            let excepted = (mode == Mode::OFFBOARD && except & 4 != 0)
                || (mode.main == crate::px4::MAIN_AUTO && except & 2 != 0)
                || mode == Mode::LAND;
            if dll != 0 && !excepted && now.saturating_sub(last) as f64 * 1e-9 > timeout {
                self.datalink_lost = true;
                let what = format!("no ground station HEARTBEAT for {timeout:.0} s (COM_DL_LOSS_T), NAV_DLL_ACT {dll}");
                self.cmd.act(now, FailsafeKind::DatalinkLoss, what, datalink_loss_action(dll));
            }
        }
    }

    /// One step of `h` seconds.
    pub fn step(&mut self, now: u64, h: f64) {
        self.t_s = now as f64 * 1e-9;
        self.est.step(h);
        self.wind_now = self.wind.step(h);
        if self.cmd.mode != self.mode_seen {
            self.mode_seen = self.cmd.mode;
            self.nav = Nav::default();
        }
        let est_p = self.est_p();
        let est_v = self.est_v();
        let k = Gains::from_params(&self.params);
        let on_ground = self.cmd.on_ground();

        let mut tracking_sp: Option<V3> = None;
        let thrust_local: V3 = if !self.cmd.armed {
            self.control.reset();
            [0.0; 3]
        } else {
            match self.mode_setpoint(h, est_p, est_v) {
                Guidance::Idle => {
                    self.control.reset();
                    [0.0; 3]
                }
                Guidance::Thrust(t) => t,
                Guidance::Control(sp, wants_takeoff) => {
                    if self.cmd.mode == Mode::OFFBOARD && sp.pos.iter().all(|c| c.is_finite()) {
                        tracking_sp = Some(sp.pos);
                    }
                    if on_ground && !wants_takeoff {
                        self.control.reset();
                        [0.0; 3]
                    } else {
                        let vel_dot = self.est.to_local(self.acc_filt);
                        self.control.update(&k, &sp, est_p, est_v, vel_dot, h).thrust
                    }
                }
            }
        };
        self.vehicle.step(self.est.to_ned(thrust_local), self.wind_now, h);
        // PX4 differentiates the velocity and low-passes it (MPC_VELD_LP) for the D term.
        let a = (h * 2.0 * std::f64::consts::PI * self.p("MPC_VELD_LP")).min(1.0);
        for i in 0..3 {
            self.acc_filt[i] += (self.vehicle.a[i] - self.acc_filt[i]) * a;
        }
        self.land_detector(now);
        self.auto_disarm(now);

        let v = self.vehicle.v;
        let r = &mut self.report;
        r.max_speed = r.max_speed.max(speed(v));
        if self.cmd.armed {
            r.max_horizontal_speed_m_s = r.max_horizontal_speed_m_s.max(v[0].hypot(v[1]));
            r.max_climb_rate_m_s = r.max_climb_rate_m_s.max(-v[2]);
            r.max_sink_rate_m_s = r.max_sink_rate_m_s.max(v[2]);
        }
        r.wind.max_speed_m_s = r.wind.max_speed_m_s.max(norm(self.wind_now));
        r.estimate.max_error_m = r.estimate.max_error_m.max(self.est.error());
        if let Some(sp) = tracking_sp {
            let e = norm([est_p[0] - sp[0], est_p[1] - sp[1], est_p[2] - sp[2]]);
            if e > r.tracking.max_m || r.tracking.at_t_s.is_none() {
                r.tracking.max_m = e;
                r.tracking.at_t_s = Some(self.t_s);
                r.tracking.setpoint_ned = Some(sp);
            }
        }
    }

    fn yaw_towards(&mut self, target: Option<f64>, h: f64) {
        if let Some(y) = target {
            let rate_max = self.p("MC_YAWRATE_MAX").to_radians();
            let local = self.est.yaw(self.yaw);
            let rate = (YAW_P * wrap_pi(y - local)).clamp(-rate_max, rate_max);
            self.yaw = wrap_pi(self.yaw + rate * h);
        }
    }

    /// What the mode flies now.
    fn mode_setpoint(&mut self, h: f64, p: V3, v: V3) -> Guidance {
        let mode = self.cmd.mode;
        match mode {
            Mode::OFFBOARD => match self.setpoint {
                Some((sp, yaw)) => {
                    self.yaw_towards(yaw, h);
                    let climbs = (sp.pos[2].is_finite() && sp.pos[2] < p[2] - 0.2) || (sp.vel[2].is_finite() && sp.vel[2] < -0.3);
                    Guidance::Control(sp, climbs)
                }
                None => self.hold(p, v),
            },
            Mode::LOITER | Mode::POSCTL => self.hold(p, v),
            Mode::TAKEOFF => {
                let default = [p[0], p[1], (self.home_local()[2] - self.p("MIS_TAKEOFF_ALT")).min(p[2])];
                let target = *self.nav.takeoff.get_or_insert(default);
                if (p[2] - target[2]).abs() < 0.2 && !self.cmd.on_ground() {
                    self.cmd.set_mode((self.t_s * 1e9) as u64, Mode::LOITER, "takeoff complete".into());
                    self.mode_seen = Mode::LOITER;
                    self.nav = Nav { hold_at: Some(target), ..Default::default() };
                    return Guidance::Control(ControlSetpoint::hold(target), false);
                }
                Guidance::Control(ControlSetpoint::hold(target), true)
            }
            Mode::LAND => {
                let xy = *self.nav.land_xy.get_or_insert([p[0], p[1]]);
                Guidance::Control(self.descend(xy, p), false)
            }
            Mode::RTL => self.rtl(p),
            Mode::ALTCTL => {
                let z = *self.nav.alt_hold.get_or_insert(p[2]);
                Guidance::Control(ControlSetpoint { pos: [f64::NAN, f64::NAN, z], vel: [f64::NAN; 3], acc: [0.0, 0.0, f64::NAN] }, false)
            }
            // MANUAL, STABILIZED, ACRO with the sticks centred: level at hover thrust.
            _ if mode.manual() => {
                if self.cmd.on_ground() {
                    Guidance::Idle
                } else {
                    Guidance::Thrust([0.0, 0.0, -self.p("MPC_THR_HOVER")])
                }
            }
            _ => self.hold(p, v),
        }
    }

    /// Brake, then hold where it stopped.
    fn hold(&mut self, p: V3, v: V3) -> Guidance {
        match self.nav.hold_at {
            Some(at) => Guidance::Control(ControlSetpoint::hold(at), false),
            None => {
                if speed(v) < 0.3 {
                    self.nav.hold_at = Some(p);
                }
                Guidance::Control(ControlSetpoint::velocity([0.0; 3]), false)
            }
        }
    }

    /// Landing descent over `xy`.
    fn descend(&self, xy: [f64; 2], p: V3) -> ControlSetpoint {
        let alt = self.home_local()[2] - p[2];
        let (fast, slow) = (self.p("MPC_Z_V_AUTO_DN"), self.p("MPC_LAND_SPEED"));
        let (alt1, alt2) = (self.p("MPC_LAND_ALT1"), self.p("MPC_LAND_ALT2"));
        let vz = if alt > alt1 {
            fast
        } else if alt > alt2 && alt1 > alt2 {
            slow + (fast - slow) * (alt - alt2) / (alt1 - alt2)
        } else {
            slow
        };
        ControlSetpoint { pos: [xy[0], xy[1], f64::NAN], vel: [0.0, 0.0, vz], acc: [f64::NAN; 3] }
    }

    fn rtl(&mut self, p: V3) -> Guidance {
        let home = self.home_local();
        let d = (home[0] - p[0]).hypot(home[1] - p[1]);
        let alt = home[2] - p[2];
        let (ret_alt, desc_alt) = (self.p("RTL_RETURN_ALT"), self.p("RTL_DESCEND_ALT"));
        let (phase, z) = *self.nav.rtl.get_or_insert_with(|| {
            // The 45 degree cone: no higher than the distance home requires, at least RTL_DESCEND_ALT.
            let need = ret_alt.min(desc_alt.max(d));
            (RtlPhase::Climb, home[2] - need.max(alt))
        });
        let hold_xy = *self.nav.land_xy.get_or_insert([p[0], p[1]]);
        let next = |s: &mut Self, ph: RtlPhase| s.nav.rtl = Some((ph, z));
        match phase {
            RtlPhase::Climb => {
                if (p[2] - z).abs() < 0.5 {
                    next(self, RtlPhase::Return);
                }
                Guidance::Control(ControlSetpoint::hold([hold_xy[0], hold_xy[1], z]), false)
            }
            RtlPhase::Return => {
                if d < 0.5 {
                    next(self, RtlPhase::Descend);
                    return Guidance::Control(ControlSetpoint::hold([home[0], home[1], z]), false);
                }
                // Towards home at the cruise speed, slowing to stop over it at MPC_ACC_HOR (with a
                // margin for the loop's lag, so that it does not overshoot home).
                let s = self.p("MPC_XY_CRUISE").min((2.0 * self.p("MPC_ACC_HOR") * d).sqrt() * 0.7);
                let u = [(home[0] - p[0]) / d, (home[1] - p[1]) / d];
                Guidance::Control(
                    ControlSetpoint { pos: [f64::NAN, f64::NAN, z], vel: [u[0] * s, u[1] * s, f64::NAN], acc: [f64::NAN; 3] },
                    false,
                )
            }
            RtlPhase::Descend => {
                // Down to RTL_DESCEND_ALT, never above the return altitude.
                let target = (home[2] - desc_alt).max(z);
                if p[2] >= target - 0.5 {
                    next(self, RtlPhase::Wait { since_s: self.t_s });
                }
                Guidance::Control(ControlSetpoint::hold([home[0], home[1], target]), false)
            }
            RtlPhase::Wait { since_s } => {
                let delay = self.p("RTL_LAND_DELAY");
                if delay >= 0.0 && self.t_s - since_s >= delay {
                    next(self, RtlPhase::Land);
                }
                Guidance::Control(ControlSetpoint::hold([home[0], home[1], p[2]]), false)
            }
            RtlPhase::Land => Guidance::Control(self.descend([home[0], home[1]], p), false),
        }
    }

    pub fn rtl_landing(&self) -> bool {
        matches!(self.nav.rtl, Some((RtlPhase::Land, _)))
    }

    /// MAV_LANDED_STATE from the ground contact and the mode.
    fn land_detector(&mut self, now: u64) {
        let contact = self.vehicle.on_the_ground();
        if contact {
            let since = *self.cmd.on_ground_since_ns.get_or_insert(now);
            if !self.cmd.on_ground() && (now.saturating_sub(since) as f64 * 1e-9 >= LAND_DETECT_S || !self.cmd.armed) {
                eprintln!("[mock_px4] {:.3} s: landed", now as f64 * 1e-9);
                self.cmd.landed = LandedState::OnGround;
                self.landed_at_ns = Some(now);
            }
        } else {
            self.cmd.on_ground_since_ns = None;
            if self.vehicle.p[2] < -0.1 {
                if self.cmd.on_ground() {
                    eprintln!("[mock_px4] {:.3} s: took off", now as f64 * 1e-9);
                }
                if self.cmd.armed {
                    self.cmd.taken_off = true;
                }
                let landing = self.cmd.mode == Mode::LAND || (self.cmd.mode == Mode::RTL && self.rtl_landing());
                self.cmd.landed = if self.cmd.mode == Mode::TAKEOFF {
                    LandedState::Takeoff
                } else if landing {
                    LandedState::Landing
                } else {
                    LandedState::InAir
                };
                self.landed_at_ns = None;
            }
        }
    }

    /// PX4's auto-disarm: not taken off within COM_DISARM_PRFLT of arming, or landed for
    /// COM_DISARM_LAND after a flight.
    fn auto_disarm(&mut self, now: u64) {
        if !self.cmd.armed || !self.cmd.on_ground() {
            return;
        }
        let landed_s = self.landed_at_ns.map_or(f64::INFINITY, |t| now.saturating_sub(t) as f64 * 1e-9);
        if self.cmd.taken_off {
            let t = self.p("COM_DISARM_LAND");
            if t > 0.0 && landed_s >= t {
                self.cmd.set_armed(now, false, ArmingReason::Landed);
            }
        } else {
            let t = self.p("COM_DISARM_PRFLT");
            let armed_s = now.saturating_sub(self.cmd.armed_at_ns) as f64 * 1e-9;
            if t > 0.0 && armed_s >= t {
                self.cmd.set_armed(now, false, ArmingReason::PreflightTimeout);
            }
        }
    }

    /// An EKF reset: the estimate jumps; the auto modes' points move with it (PX4's flight tasks
    /// shift their setpoints by the reset's delta), an OFFBOARD setpoint does not.
    pub fn ekf_reset(&mut self) -> V3 {
        let j = self.est.reset();
        let shift = |p: &mut V3| {
            for i in 0..3 {
                p[i] += j[i];
            }
        };
        if let Some(p) = self.nav.hold_at.as_mut() {
            shift(p);
        }
        if let Some(p) = self.nav.takeoff.as_mut() {
            shift(p);
        }
        if let Some(xy) = self.nav.land_xy.as_mut() {
            xy[0] += j[0];
            xy[1] += j[1];
        }
        if let Some(z) = self.nav.alt_hold.as_mut() {
            *z += j[2];
        }
        if let Some((_, z)) = self.nav.rtl.as_mut() {
            *z += j[2];
        }
        j
    }

    /// A line of the flown path.
    pub fn path_sample(&self) -> PathSample {
        PathSample {
            t_s: self.t_s,
            position_ned: self.vehicle.p,
            velocity_ned: self.vehicle.v,
            estimate_ned: self.est_p(),
            mode: self.cmd.mode.name(),
            armed: self.cmd.armed,
            landed_state: self.cmd.landed,
        }
    }
}

enum Guidance {
    /// On the ground: motors at idle.
    Idle,
    /// A thrust vector straight to the airframe (the manual modes), local frame.
    Thrust(V3),
    /// PX4's position controller on this setpoint; true if it asks to leave the ground.
    Control(ControlSetpoint, bool),
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn gusts_are_seeded_and_as_strong_as_asked() {
        let mean = [3.0, 0.0, 0.0];
        let (mut a, mut b) = (Wind::new(mean, 1.0, 5), Wind::new(mean, 1.0, 5));
        let (mut sum, mut sq, n) = (0.0, 0.0, 200_000);
        for _ in 0..n {
            let w = a.step(0.01);
            assert_eq!(w, b.step(0.01), "the same seed, the same gusts");
            sum += w[0];
            sq += (w[0] - 3.0).powi(2);
        }
        let (m, sd) = (sum / n as f64, (sq / n as f64).sqrt());
        assert!((m - 3.0).abs() < 0.3 && (sd - 1.0).abs() < 0.3, "mean {m}, sd {sd}");
        let mut still = Wind::new(mean, 0.0, 5);
        assert_eq!(still.step(0.01), mean);
    }
}
