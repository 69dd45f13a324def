//! A raw MAVLink peer of the mock over a real UDP socket (real frames, written with the `mavlink`
//! crate), and the mock's process.
#![allow(dead_code)]

use std::net::{SocketAddr, UdpSocket};
use std::path::PathBuf;
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

use mavlink::dialects::common::{self as mav, MavMessage};
use mavlink::{MavHeader, MavlinkReader};
use runtime::run_report::mock_px4::{read_mock_report, MockPx4Report};

pub const S: Duration = Duration::from_secs(1);

pub struct Peer {
    pub socket: UdpSocket,
    pub mock: Option<SocketAddr>,
    seq: u8,
    /// Our header ids (default 1/191, a companion computer on system 1).
    pub sysid: u32,
    pub compid: u8,
}

/// The mock, with its report and log under a scratch directory; killed if the test fails.
pub struct Mock {
    pub child: Child,
    pub dir: PathBuf,
    pub report: PathBuf,
    pub peer: Peer,
}

impl Drop for Mock {
    fn drop(&mut self) {
        if self.child.try_wait().ok().flatten().is_none() {
            let _ = self.child.kill();
            let _ = self.child.wait();
        }
    }
}

impl Mock {
    /// Starts the mock sending to a fresh socket; waits for its first HEARTBEAT.
    pub fn start(name: &str, extra: &[&str]) -> Mock {
        let socket = UdpSocket::bind("127.0.0.1:0").unwrap();
        socket.set_read_timeout(Some(Duration::from_millis(10))).unwrap();
        let port = socket.local_addr().unwrap().port();
        let dir = std::env::temp_dir().join(format!("mock_px4_test_{name}_{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).unwrap();
        let report = dir.join("mock_px4_report.json");
        let log = std::fs::File::create(dir.join("mock.log")).unwrap();
        let mut args: Vec<String> =
            ["--remote", &format!("127.0.0.1:{port}"), "--bind", "127.0.0.1:0"].iter().map(|s| s.to_string()).collect();
        if !extra.contains(&"--start") {
            args.extend(["--start".into(), "0,0,-10".into()]);
        }
        args.extend(extra.iter().map(|s| s.to_string()));
        args.push("--report".into());
        args.push(report.display().to_string());
        let child = Command::new(env!("CARGO_BIN_EXE_mock_px4")).args(&args).stdout(Stdio::null()).stderr(log).spawn().unwrap();
        let mut m = Mock { child, dir, report, peer: Peer { socket, mock: None, seq: 0, sysid: 1, compid: 191 } };
        let mut hb = false;
        m.peer.recv_until(10 * S, |_, msg| {
            hb |= matches!(msg, MavMessage::HEARTBEAT(_));
            hb
        });
        assert!(hb, "no HEARTBEAT from the mock: {}", m.log());
        m
    }

    pub fn log(&self) -> String {
        std::fs::read_to_string(self.dir.join("mock.log")).unwrap_or_default()
    }

    /// SIGTERM, wait, and the report (with its flown path).
    pub fn stop(mut self) -> MockPx4Report {
        // SAFETY: kill(2) on our own child.
        unsafe { kill(self.child.id() as i32, 15) };
        let t0 = Instant::now();
        while self.child.try_wait().unwrap().is_none() {
            assert!(t0.elapsed() < 5 * S, "mock did not stop");
            std::thread::sleep(Duration::from_millis(10));
        }
        read_mock_report(&self.report).unwrap_or_else(|e| panic!("{e}; log:\n{}", self.log()))
    }
}

extern "C" {
    fn kill(pid: i32, sig: i32) -> i32;
}

impl Peer {
    /// Reads for `d`, every message to `f`.
    pub fn recv_for(&mut self, d: Duration, mut f: impl FnMut(&MavHeader, &MavMessage)) {
        self.recv_until(d, |h, m| {
            f(h, m);
            false
        });
    }

    /// Reads until `f` says done or `d` passes; true if done.
    pub fn recv_until(&mut self, d: Duration, mut f: impl FnMut(&MavHeader, &MavMessage) -> bool) -> bool {
        let t0 = Instant::now();
        let mut buf = [0u8; 4096];
        while t0.elapsed() < d {
            if let Ok((n, from)) = self.socket.recv_from(&mut buf) {
                self.mock = Some(from);
                let mut r = MavlinkReader::new(&buf[..n]);
                while let Ok((h, m)) = r.read_any_message::<MavMessage>() {
                    if f(&h, &m) {
                        return true;
                    }
                }
            }
        }
        false
    }

    pub fn send(&mut self, m: &MavMessage) {
        self.seq = self.seq.wrapping_add(1);
        let mut raw = mavlink::MAVLinkV2MessageRaw::new();
        raw.serialize_message(MavHeader { system_id: self.sysid, component_id: self.compid, sequence: self.seq }, m);
        self.socket.send_to(raw.raw_bytes(), self.mock.expect("the mock's address")).unwrap();
    }

    pub fn command(&mut self, command: mav::MavCmd, target: (u8, u8), p: [f32; 7]) {
        self.send(&MavMessage::COMMAND_LONG(mav::COMMAND_LONG_DATA {
            param1: p[0],
            param2: p[1],
            param3: p[2],
            param4: p[3],
            param5: p[4],
            param6: p[5],
            param7: p[6],
            command,
            target_system: target.0,
            target_component: target.1,
            confirmation: 0,
        }));
    }

    /// Waits for the COMMAND_ACK of `command`; its result and its header and target.
    pub fn ack(&mut self, command: mav::MavCmd, d: Duration) -> Option<(mav::MavResult, (u8, u8))> {
        let mut out = None;
        self.recv_until(d, |_, m| {
            if let MavMessage::COMMAND_ACK(a) = m {
                if a.command == command && a.target_system != 42 {
                    out = Some((a.result, (a.target_system, a.target_component)));
                    return true;
                }
            }
            false
        });
        out
    }

    /// A command to the mock (1/1) and its ACK's result.
    pub fn ask(&mut self, command: mav::MavCmd, p: [f32; 7]) -> mav::MavResult {
        self.command(command, (1, 1), p);
        self.ack(command, 3 * S).unwrap_or_else(|| panic!("no COMMAND_ACK for {command:?}")).0
    }

    pub fn set_mode(&mut self, main: u8, sub: u8) -> mav::MavResult {
        self.ask(mav::MavCmd::MAV_CMD_DO_SET_MODE, [1.0, main as f32, sub as f32, 0.0, 0.0, 0.0, 0.0])
    }

    pub fn arm(&mut self, arm: bool) -> mav::MavResult {
        self.ask(mav::MavCmd::MAV_CMD_COMPONENT_ARM_DISARM, [arm as u8 as f32, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0])
    }

    /// One setpoint (LOCAL_NED, for 1/1): position and velocity, or either alone (`None`: ignored).
    pub fn setpoint(&mut self, p: Option<[f32; 3]>, v: Option<[f32; 3]>) {
        use mav::PositionTargetTypemask as M;
        let mut mask = M::POSITION_TARGET_TYPEMASK_AX_IGNORE
            | M::POSITION_TARGET_TYPEMASK_AY_IGNORE
            | M::POSITION_TARGET_TYPEMASK_AZ_IGNORE
            | M::POSITION_TARGET_TYPEMASK_YAW_RATE_IGNORE
            | M::POSITION_TARGET_TYPEMASK_YAW_IGNORE;
        if p.is_none() {
            mask |= M::POSITION_TARGET_TYPEMASK_X_IGNORE | M::POSITION_TARGET_TYPEMASK_Y_IGNORE | M::POSITION_TARGET_TYPEMASK_Z_IGNORE;
        }
        if v.is_none() {
            mask |= M::POSITION_TARGET_TYPEMASK_VX_IGNORE | M::POSITION_TARGET_TYPEMASK_VY_IGNORE | M::POSITION_TARGET_TYPEMASK_VZ_IGNORE;
        }
        let p = p.unwrap_or([0.0; 3]);
        let v = v.unwrap_or([0.0; 3]);
        self.send(&MavMessage::SET_POSITION_TARGET_LOCAL_NED(mav::SET_POSITION_TARGET_LOCAL_NED_DATA {
            x: p[0],
            y: p[1],
            z: p[2],
            vx: v[0],
            vy: v[1],
            vz: v[2],
            type_mask: mask,
            target_system: 1,
            target_component: 1,
            coordinate_frame: mav::MavFrame::MAV_FRAME_LOCAL_NED,
            ..Default::default()
        }));
    }

    /// Streams the position setpoint `p` at 20 Hz for `d`, reading meanwhile (to `f`).
    pub fn stream(&mut self, p: [f32; 3], d: Duration, mut f: impl FnMut(&MavHeader, &MavMessage)) {
        let t0 = Instant::now();
        while t0.elapsed() < d {
            self.setpoint(Some(p), None);
            self.recv_for(Duration::from_millis(50), &mut f);
        }
    }

    /// Waits for a HEARTBEAT with `custom_mode`; how long it took.
    pub fn wait_mode(&mut self, custom_mode: u32, d: Duration) -> Option<Duration> {
        let t0 = Instant::now();
        self.recv_until(d, |_, m| matches!(m, MavMessage::HEARTBEAT(h) if h.custom_mode == custom_mode)).then(|| t0.elapsed())
    }

    /// The latest ODOMETRY within `d`.
    pub fn odometry(&mut self, d: Duration) -> mav::ODOMETRY_DATA {
        let mut o = None;
        self.recv_until(d, |_, m| {
            if let MavMessage::ODOMETRY(x) = m {
                o = Some(x.clone());
                return true;
            }
            false
        });
        o.expect("an ODOMETRY")
    }
}

pub fn custom_mode(main: u8, sub: u8) -> u32 {
    ((main as u32) << 16) | ((sub as u32) << 24)
}

pub const LOITER: u32 = 0x0304_0000;
pub const OFFBOARD: u32 = 0x0006_0000;
pub const POSCTL: u32 = 0x0003_0000;
pub const RTL: u32 = 0x0504_0000;
pub const LAND: u32 = 0x0604_0000;
pub const TAKEOFF: u32 = 0x0204_0000;
