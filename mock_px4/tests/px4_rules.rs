//! The mock over a real UDP socket, driven by a test client written with the `mavlink` crate: what
//! it sends, and PX4's offboard rules it enforces.

use std::net::{SocketAddr, UdpSocket};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

use mavlink::dialects::common::{self as mav, MavMessage};
use mavlink::{MavHeader, MavlinkReader};

struct Client {
    socket: UdpSocket,
    mock: Option<SocketAddr>,
    seq: u8,
}

impl Client {
    fn recv_for(&mut self, d: Duration, mut f: impl FnMut(&MavHeader, &MavMessage)) {
        let t0 = Instant::now();
        let mut buf = [0u8; 2048];
        while t0.elapsed() < d {
            if let Ok((n, from)) = self.socket.recv_from(&mut buf) {
                self.mock = Some(from);
                let mut r = MavlinkReader::new(&buf[..n]);
                while let Ok((h, m)) = r.read_any_message::<MavMessage>() {
                    f(&h, &m);
                }
            }
        }
    }

    fn send(&mut self, m: &MavMessage) {
        self.seq = self.seq.wrapping_add(1);
        let mut raw = mavlink::MAVLinkV2MessageRaw::new();
        raw.serialize_message(MavHeader { system_id: 1, component_id: 191, sequence: self.seq }, m);
        self.socket.send_to(raw.raw_bytes(), self.mock.expect("the mock's address")).unwrap();
    }

    /// DO_SET_MODE; returns the ACK's result.
    fn set_mode(&mut self, main: u8, sub: u8) -> u32 {
        self.send(&MavMessage::COMMAND_LONG(mav::COMMAND_LONG_DATA {
            param1: 1.0,
            param2: main as f32,
            param3: sub as f32,
            command: mav::MavCmd::MAV_CMD_DO_SET_MODE,
            target_system: 1,
            target_component: 1,
            ..Default::default()
        }));
        let mut result = None;
        let t0 = Instant::now();
        while result.is_none() && t0.elapsed() < Duration::from_secs(3) {
            self.recv_for(Duration::from_millis(20), |_, m| {
                if let MavMessage::COMMAND_ACK(a) = m {
                    if a.command == mav::MavCmd::MAV_CMD_DO_SET_MODE {
                        result = Some(a.result as u32);
                    }
                }
            });
        }
        result.expect("a COMMAND_ACK")
    }

    /// Streams hold setpoints in `frame` at 20 Hz for `d`.
    /// Sends setpoints in `frame` every 50 ms for `d`; returns how many it sent (fewer when the
    /// machine is loaded).
    fn stream(&mut self, frame: mav::MavFrame, d: Duration) -> u64 {
        let t0 = Instant::now();
        let mut sent = 0;
        while t0.elapsed() < d {
            sent += 1;
            self.send(&MavMessage::SET_POSITION_TARGET_LOCAL_NED(mav::SET_POSITION_TARGET_LOCAL_NED_DATA {
                z: -10.0,
                type_mask: mav::PositionTargetTypemask::POSITION_TARGET_TYPEMASK_YAW_RATE_IGNORE,
                target_system: 1,
                target_component: 1,
                coordinate_frame: frame,
                ..Default::default()
            }));
            self.recv_for(Duration::from_millis(50), |_, _| {});
        }
        sent
    }
}

fn stop(child: &mut Child) {
    // SAFETY: kill(2) on our own child.
    unsafe { libc_kill(child.id() as i32) };
    let t0 = Instant::now();
    while child.try_wait().unwrap().is_none() {
        assert!(t0.elapsed() < Duration::from_secs(5), "mock did not stop");
        std::thread::sleep(Duration::from_millis(10));
    }
}

unsafe fn libc_kill(pid: i32) {
    extern "C" {
        fn kill(pid: i32, sig: i32) -> i32;
    }
    // SAFETY: forwarded to the caller.
    unsafe { kill(pid, 15) };
}

#[test]
fn speaks_px4_and_enforces_the_offboard_rules() {
    let socket = UdpSocket::bind("127.0.0.1:0").unwrap();
    socket.set_read_timeout(Some(Duration::from_millis(10))).unwrap();
    let port = socket.local_addr().unwrap().port();
    let dir = std::env::temp_dir().join(format!("mock_px4_rules_{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let report = dir.join("mock.json");
    let mut mock = Command::new(env!("CARGO_BIN_EXE_mock_px4"))
        .args(["--remote", &format!("127.0.0.1:{port}"), "--bind", "127.0.0.1:0", "--start", "0,0,-10", "--report"])
        .arg(&report)
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let mut c = Client { socket, mock: None, seq: 0 };

    // Telemetry: 2 s of it.
    let (mut hb, mut odo, mut lp, mut ext, mut mode) = (0, 0, 0, 0, 0u32);
    c.recv_for(Duration::from_secs(2), |h, m| {
        assert_eq!((h.system_id, h.component_id), (1, 1));
        match m {
            MavMessage::HEARTBEAT(x) => {
                hb += 1;
                mode = x.custom_mode;
                assert_eq!(x.autopilot, mav::MavAutopilot::MAV_AUTOPILOT_PX4);
                assert!(x.base_mode.contains(mav::MavModeFlag::MAV_MODE_FLAG_SAFETY_ARMED));
            }
            MavMessage::ODOMETRY(o) => {
                odo += 1;
                assert_eq!(o.frame_id, mav::MavFrame::MAV_FRAME_LOCAL_NED);
                assert_eq!(o.child_frame_id, mav::MavFrame::MAV_FRAME_BODY_FRD);
                assert!((o.z + 10.0).abs() < 1e-4);
                assert!(o.pose_covariance[0].is_nan(), "unknown covariance, as PX4");
            }
            MavMessage::LOCAL_POSITION_NED(_) => lp += 1,
            MavMessage::EXTENDED_SYS_STATE(e) => {
                ext += 1;
                assert_eq!(e.landed_state, mav::MavLandedState::MAV_LANDED_STATE_IN_AIR);
            }
            _ => {}
        }
    });
    assert!((2..=3).contains(&hb), "{hb} HEARTBEATs in 2 s");
    assert!((55..=65).contains(&odo) && (55..=65).contains(&lp), "30 Hz: {odo} ODOMETRY, {lp} LOCAL_POSITION_NED in 2 s");
    assert!(ext >= 3);
    assert_eq!(mode, 0x0304_0000, "AUTO.LOITER");

    // OFFBOARD without setpoints, and with setpoints in the wrong frame: refused.
    assert_eq!(c.set_mode(6, 0), mav::MavResult::MAV_RESULT_TEMPORARILY_REJECTED as u32);
    let wrong_frame = c.stream(mav::MavFrame::MAV_FRAME_LOCAL_ENU, Duration::from_millis(1200));
    assert_eq!(c.set_mode(6, 0), mav::MavResult::MAV_RESULT_TEMPORARILY_REJECTED as u32);
    // With LOCAL_NED setpoints at 20 Hz: accepted.
    c.stream(mav::MavFrame::MAV_FRAME_LOCAL_NED, Duration::from_millis(1100));
    assert_eq!(c.set_mode(6, 0), mav::MavResult::MAV_RESULT_ACCEPTED as u32);
    // Setpoints stop: the failsafe to AUTO.LOITER, seen in the HEARTBEAT within COM_OF_LOSS_T + 1 s.
    let stopped = Instant::now();
    let mut loiter_seen = None;
    c.recv_for(Duration::from_millis(3000), |_, m| {
        if let MavMessage::HEARTBEAT(x) = m {
            if x.custom_mode == 0x0304_0000 && loiter_seen.is_none() {
                loiter_seen = Some(stopped.elapsed());
            }
        }
    });
    let seen = loiter_seen.expect("AUTO.LOITER after the setpoints stopped");
    assert!(seen >= Duration::from_millis(900) && seen <= Duration::from_millis(2100), "{seen:?}");
    stop(&mut mock);
    let r: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&report).unwrap()).unwrap();
    // Every wrong-frame setpoint was counted, and only those (a count of what was sent: under load
    // the 1.2 s stream sends fewer than its 24).
    assert!(wrong_frame >= 5, "{wrong_frame}");
    assert_eq!(r["setpoints"]["ignored_frame"].as_u64().unwrap(), wrong_frame);
    assert_eq!(r["failsafes"][0]["kind"], "offboard_loss");
    let lost_after_ms: f64 =
        r["failsafes"][0]["detail"].as_str().unwrap()["no setpoint for ".len()..].split(' ').next().unwrap().parse().unwrap();
    assert!((1000.0..1010.0).contains(&lost_after_ms), "{lost_after_ms}");
    assert_eq!(r["final_mode"], "AUTO.LOITER");
}
