//! The link thread: reads the autopilot's bytes, parses frames, learns the autopilot, and turns its
//! messages into the shared vehicle state (ENU) and mode-machine inputs.

use std::sync::atomic::Ordering;
use std::sync::Arc;

use mavlink::dialects::common::{self as mav, MavMessage};
use mavlink::MavHeader;

use crate::age::AgeEstimator;
use crate::frames::{rotate, vec_ned_to_enu, yaw_ned_to_enu, yaw_of, Origin};
use crate::framing::Parser;
use crate::link::{LinkRx, LinkTx};
use crate::mode::Heartbeat;
use crate::shared::{Shared, State, StateSource, VehicleState};
use runtime::run_report::bridge::EventKind;

/// ODOMETRY newer than this is preferred over LOCAL_POSITION_NED.
const ODOMETRY_PREFERRED_NS: u64 = 500_000_000;
/// Position sigma [m] published when the autopilot sends none (LOCAL_POSITION_NED, or ODOMETRY
/// with an unknown covariance, as PX4 and `mock_px4` do): 0, "exact", as before the wire carried
/// one. A larger default would make the planner filter a PX4-flown vehicle with the paper's
/// dynamics and shrink its targets for an error nobody measured; a real vehicle's driver should
/// send the EKF's covariance.
pub const DEFAULT_POSITION_SIGMA_M: f64 = 0.0;
/// An autopilot timestamp this much older than the latest is a reboot, not a reordering.
const RESET_JUMP_US: u64 = 10_000_000;

pub struct VehicleLink {
    pub origin: Origin,
    /// Only this system is the autopilot (`--autopilot-sysid`); otherwise the first PX4-like one.
    pub autopilot_sysid: Option<u32>,
    last_odometry_ns: Option<u64>,
    last_odometry_us: Option<u64>,
    last_local_ms: Option<u32>,
    last_reset_counter: Option<u8>,
    odometry_age: AgeEstimator,
    local_age: AgeEstimator,
}

impl VehicleLink {
    pub fn new(origin: Origin, autopilot_sysid: Option<u32>) -> Self {
        Self {
            origin,
            autopilot_sysid,
            last_odometry_ns: None,
            last_odometry_us: None,
            last_local_ms: None,
            last_reset_counter: None,
            odometry_age: AgeEstimator::default(),
            local_age: AgeEstimator::default(),
        }
    }

    /// Runs until `shared.stop`.
    pub fn run(mut self, mut rx: LinkRx, tx: LinkTx, shared: Arc<Shared>) {
        let mut parser = Parser::new();
        let mut buf = vec![0u8; 65536];
        let mut log: Vec<String> = Vec::with_capacity(16);
        while !shared.stop.load(Ordering::Relaxed) {
            let (n, source) = match rx.recv(&mut buf) {
                Ok(r) => r,
                Err(e) => {
                    eprintln!("[px4_bridge] link read error: {e}");
                    std::thread::sleep(std::time::Duration::from_millis(100));
                    continue;
                }
            };
            if n == 0 {
                continue;
            }
            let now = interfaces::monotonic_ns();
            parser.push(&buf[..n]);
            let mut latch = None;
            {
                let mut st = shared.lock();
                while let Some(frame) = parser.next_frame() {
                    if let Some(addr) = self.handle(&mut st, now, frame.header, frame.message, source, &mut log) {
                        latch = Some(addr);
                    }
                }
                if rx.is_datagram() {
                    parser.end_of_datagram();
                }
                st.drops.parse = parser.counters;
                log.extend(st.machine.take_log());
            }
            // Outside the lock: the peer's own mutex, and the log.
            if let Some(addr) = latch {
                tx.set_peer(addr);
            }
            for line in log.drain(..) {
                eprintln!("{line}");
            }
        }
    }

    /// Handles one frame; returns the address to answer when the autopilot was just learnt.
    fn handle(
        &mut self,
        st: &mut State,
        now: u64,
        h: MavHeader,
        msg: MavMessage,
        source: crate::link::Source,
        log: &mut Vec<String>,
    ) -> Option<std::net::SocketAddr> {
        let Some((sys, comp)) = st.autopilot else {
            match &msg {
                MavMessage::HEARTBEAT(hb) if is_autopilot(hb) && self.autopilot_sysid.is_none_or(|s| s == h.system_id) => {
                    st.autopilot = Some((h.system_id, h.component_id));
                    st.autopilot_address = source;
                    st.autopilot_kind = Some(format!("{:?}", hb.autopilot));
                    log.push(format!(
                        "[px4_bridge] autopilot: system {} component {} ({:?}){}",
                        h.system_id,
                        h.component_id,
                        hb.autopilot,
                        source.map_or(String::new(), |a| format!(" at {a}"))
                    ));
                    self.on_heartbeat(st, now, h.system_id as u8, hb);
                    return source;
                }
                _ => st.drops.before_autopilot += 1,
            }
            return None;
        };
        if h.system_id != sys || h.component_id != comp {
            st.drops.other_systems += 1;
            return None;
        }
        // The autopilot's address is latched once: a HEARTBEAT with its ids from elsewhere is a
        // second vehicle or a replay, not a reason to send the setpoints somewhere else.
        if source.is_some() && st.autopilot_address.is_some() && source != st.autopilot_address {
            if matches!(msg, MavMessage::HEARTBEAT(_)) {
                st.heartbeats_other_address += 1;
                if st.heartbeats_other_address == 1 {
                    log.push(format!(
                        "[px4_bridge] a HEARTBEAT of system {sys} from {} (the autopilot is at {}): ignored, counted",
                        source.map_or("?".into(), |a| a.to_string()),
                        st.autopilot_address.map_or("?".into(), |a| a.to_string())
                    ));
                }
            }
            st.drops.other_addresses += 1;
            return None;
        }
        st.machine.on_message(now);
        match msg {
            MavMessage::HEARTBEAT(hb) => self.on_heartbeat(st, now, h.system_id as u8, &hb),
            MavMessage::ODOMETRY(o) => self.on_odometry(st, now, &o),
            MavMessage::LOCAL_POSITION_NED(l) => self.on_local_position(st, now, &l),
            MavMessage::EXTENDED_SYS_STATE(e) => st.machine.on_extended_sys_state(now, e.landed_state as u32 as u8),
            MavMessage::PARAM_VALUE(p) => match crate::params::decode(&p) {
                Some(v) => st.machine.on_param_value(now, &v.name, v.value),
                None => st.drops.unused_messages += 1,
            },
            MavMessage::COMMAND_ACK(a) => {
                let command = a.command as u32 as u16;
                if command == mav::MavCmd::MAV_CMD_SET_MESSAGE_INTERVAL as u32 as u16
                    && st.machine.ack_is_ours(a.target_system, a.target_component)
                {
                    st.message_interval_acks += 1;
                }
                st.machine.on_ack(now, command, a.result as u32 as u8, a.target_system, a.target_component);
            }
            _ => st.drops.unused_messages += 1,
        }
        None
    }

    fn on_heartbeat(&mut self, st: &mut State, now: u64, sysid: u8, hb: &mav::HEARTBEAT_DATA) {
        let armed = hb.base_mode.contains(mav::MavModeFlag::MAV_MODE_FLAG_SAFETY_ARMED);
        let autopilot = format!("{:?}", hb.autopilot);
        let px4 = hb.autopilot == mav::MavAutopilot::MAV_AUTOPILOT_PX4;
        st.machine.on_heartbeat(now, Heartbeat { sysid, px4, autopilot: &autopilot, custom_mode: hb.custom_mode, armed });
    }

    fn on_odometry(&mut self, st: &mut State, now: u64, o: &mav::ODOMETRY_DATA) {
        use mav::MavFrame::*;
        // PX4 >= 1.14: LOCAL_NED; before: ESTIM_NED (18, now RESERVED_18 in the common dialect,
        // same meaning). PX4 sends LOCAL_FRD when the EKF has no heading reference (no mag, no
        // GNSS yaw: `MavlinkStreamOdometry`): its x axis is wherever the vehicle pointed at
        // the EKF's start, not north, so reading it as NED would rotate the whole scenario.
        if o.frame_id == MAV_FRAME_LOCAL_FRD {
            st.odometry_local_frd_refused += 1;
            if st.odometry_local_frd_refused == 1 {
                let why = "ODOMETRY in MAV_FRAME_LOCAL_FRD (no heading reference in the EKF): refused, not read as NED; \
                           counted in odometry_local_frd_refused";
                st.machine.event(now, EventKind::Frame, why.into());
            }
            return;
        }
        #[allow(deprecated)]
        let local = matches!(o.frame_id, MAV_FRAME_LOCAL_NED | MAV_FRAME_RESERVED_18);
        if !local {
            st.drops.unsupported_frames += 1;
            return;
        }
        let p = [o.x as f64, o.y as f64, o.z as f64];
        let v = [o.vx as f64, o.vy as f64, o.vz as f64];
        let q = [o.q[0] as f64, o.q[1] as f64, o.q[2] as f64, o.q[3] as f64];
        let q_ok = q.iter().all(|c| c.is_finite()) && (q.iter().map(|c| c * c).sum::<f64>() - 1.0).abs() < 0.1;
        // PX4 >= 1.14 sends the velocity in LOCAL_NED; older versions in BODY_FRD.
        #[allow(deprecated)]
        let v_ned = match o.child_frame_id {
            MAV_FRAME_BODY_FRD => {
                if !q_ok {
                    st.drops.non_finite_states += 1;
                    return;
                }
                rotate(q, v)
            }
            MAV_FRAME_LOCAL_NED | MAV_FRAME_BODY_NED => v,
            _ => {
                st.drops.unsupported_frames += 1;
                return;
            }
        };
        // NaN covariances are "unknown" in MAVLink: only the position and velocity must be finite.
        if !p.iter().chain(v_ned.iter()).all(|c| c.is_finite()) {
            st.drops.non_finite_states += 1;
            return;
        }
        if let Some(last) = self.last_odometry_us {
            if o.time_usec <= last && last - o.time_usec < RESET_JUMP_US {
                st.drops.out_of_order_states += 1;
                return;
            }
        }
        // An EKF reset: PX4 counts them in reset_counter (`vehicle_odometry.reset_counter`,
        // incremented on a position, velocity or heading reset). The first one seen is the base.
        if let Some(last) = self.last_reset_counter.filter(|c| *c != o.reset_counter) {
            st.machine.on_ekf_reset(now, last, o.reset_counter);
        }
        self.last_reset_counter = Some(o.reset_counter);
        self.last_odometry_us = Some(o.time_usec);
        self.last_odometry_ns = Some(now);
        let age_at_receipt_ns = self.odometry_age.age_at_receipt(now, o.time_usec.saturating_mul(1000));
        st.states_received += 1;
        st.vehicle = Some(VehicleState {
            position: self.origin.ned_to_enu(p),
            velocity: vec_ned_to_enu(v_ned),
            position_sigma_m: position_sigma(&o.pose_covariance),
            yaw: q_ok.then(|| yaw_ned_to_enu(yaw_of(q))),
            received_ns: now,
            age_at_receipt_ns,
            source: StateSource::Odometry,
        });
    }

    fn on_local_position(&mut self, st: &mut State, now: u64, l: &mav::LOCAL_POSITION_NED_DATA) {
        let p = [l.x as f64, l.y as f64, l.z as f64];
        let v = [l.vx as f64, l.vy as f64, l.vz as f64];
        if !p.iter().chain(v.iter()).all(|c| c.is_finite()) {
            st.drops.non_finite_states += 1;
            return;
        }
        if let Some(last) = self.last_local_ms {
            if l.time_boot_ms <= last && last - l.time_boot_ms < (RESET_JUMP_US / 1000) as u32 {
                st.drops.out_of_order_states += 1;
                return;
            }
        }
        self.last_local_ms = Some(l.time_boot_ms);
        let age_at_receipt_ns = self.local_age.age_at_receipt(now, l.time_boot_ms as u64 * 1_000_000);
        if self.last_odometry_ns.is_some_and(|t| now.saturating_sub(t) < ODOMETRY_PREFERRED_NS) {
            return;
        }
        st.states_received += 1;
        let yaw = st.vehicle.and_then(|v| v.yaw);
        st.vehicle = Some(VehicleState {
            position: self.origin.ned_to_enu(p),
            velocity: vec_ned_to_enu(v),
            position_sigma_m: DEFAULT_POSITION_SIGMA_M,
            yaw,
            received_ns: now,
            age_at_receipt_ns,
            source: StateSource::LocalPositionNed,
        });
    }
}

/// The position sigma of ODOMETRY's `pose_covariance` (the upper triangle of the 6x6 covariance of
/// x, y, z, roll, pitch, yaw, row-major: x-x, y-y and z-z are entries 0, 6 and 11 [m^2]): the
/// square root of the largest of the three. NaN in entry 0 means unknown (MAVLink), as does any
/// non-finite or negative diagonal: then [`DEFAULT_POSITION_SIGMA_M`].
pub fn position_sigma(pose_covariance: &[f32; 21]) -> f64 {
    let diag = [pose_covariance[0], pose_covariance[6], pose_covariance[11]].map(f64::from);
    if diag.iter().all(|v| v.is_finite() && *v >= 0.0) {
        diag.iter().fold(0.0f64, |m, v| m.max(*v)).sqrt()
    } else {
        DEFAULT_POSITION_SIGMA_M
    }
}

/// A flight controller's HEARTBEAT (not a GCS, an onboard computer or a peripheral).
fn is_autopilot(hb: &mav::HEARTBEAT_DATA) -> bool {
    use mav::MavType::*;
    hb.autopilot != mav::MavAutopilot::MAV_AUTOPILOT_INVALID
        && !matches!(hb.mavtype, MAV_TYPE_GCS | MAV_TYPE_ONBOARD_CONTROLLER | MAV_TYPE_GIMBAL | MAV_TYPE_CAMERA | MAV_TYPE_ADSB)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mode::{ModeConfig, ModeMachine};

    fn odometry(frame_id: mav::MavFrame, reset_counter: u8, time_usec: u64) -> mav::ODOMETRY_DATA {
        mav::ODOMETRY_DATA {
            time_usec,
            x: 5.0,
            y: 2.0,
            z: -10.0,
            q: [1.0, 0.0, 0.0, 0.0],
            pose_covariance: [f32::NAN; 21],
            velocity_covariance: [f32::NAN; 21],
            frame_id,
            child_frame_id: mav::MavFrame::MAV_FRAME_LOCAL_NED,
            reset_counter,
            ..Default::default()
        }
    }

    #[test]
    fn local_frd_odometry_is_refused_and_an_ekf_reset_is_passed_on() {
        let shared = Shared::new(ModeMachine::new(ModeConfig::default(), 0));
        let mut st = shared.lock();
        let mut v = VehicleLink::new(Origin([60.0, 230.0, 0.0]), None);
        v.on_odometry(&mut st, 1, &odometry(mav::MavFrame::MAV_FRAME_LOCAL_FRD, 0, 1_000));
        v.on_odometry(&mut st, 2, &odometry(mav::MavFrame::MAV_FRAME_LOCAL_FRD, 0, 2_000));
        assert!(st.vehicle.is_none(), "not read as NED");
        assert_eq!(st.odometry_local_frd_refused, 2);
        let said = st.machine.take_log();
        assert_eq!(said.iter().filter(|l| l.contains("LOCAL_FRD")).count(), 1, "reported once: {said:?}");
        v.on_odometry(&mut st, 3, &odometry(mav::MavFrame::MAV_FRAME_LOCAL_NED, 7, 3_000));
        let p = st.vehicle.unwrap().position;
        assert!((p[0] - 62.0).abs() < 1e-6 && (p[1] - 235.0).abs() < 1e-6 && (p[2] - 10.0).abs() < 1e-6, "{p:?}");
        assert_eq!(st.machine.ekf_resets, 0, "the first counter is the base");
        v.on_odometry(&mut st, 4, &odometry(mav::MavFrame::MAV_FRAME_LOCAL_NED, 8, 4_000));
        assert_eq!(st.machine.ekf_resets, 1);
        // A known covariance is used: 0.25 m^2 on x is a 0.5 m sigma.
        let mut known = odometry(mav::MavFrame::MAV_FRAME_LOCAL_NED, 8, 5_000);
        known.pose_covariance = [0.0; 21];
        known.pose_covariance[0] = 0.25;
        v.on_odometry(&mut st, 5, &known);
        assert!((st.vehicle.unwrap().position_sigma_m - 0.5).abs() < 1e-6);
    }

    #[test]
    fn the_position_sigma_is_the_largest_diagonal_of_a_known_covariance() {
        let mut c = [0.0f32; 21];
        (c[0], c[6], c[11]) = (0.04, 0.25, 0.09);
        c[3] = 7.0; // an off-diagonal entry is not a variance
        assert!((position_sigma(&c) - 0.5).abs() < 1e-6);
        assert_eq!(position_sigma(&[0.0; 21]), 0.0);
        let mut unknown = [f32::NAN; 21];
        assert_eq!(position_sigma(&unknown), DEFAULT_POSITION_SIGMA_M);
        unknown = c;
        unknown[11] = -1.0;
        assert_eq!(position_sigma(&unknown), DEFAULT_POSITION_SIGMA_M, "a negative variance is not a covariance");
    }
}
