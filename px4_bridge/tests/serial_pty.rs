//! The serial transport: the bridge on one end of a pseudo-terminal (`serial:/dev/pts/N:BAUD`),
//! an autopilot played by the test (frames encoded by the `mavlink` crate) on the other: the bridge
//! learns the autopilot, streams setpoints and takes OFFBOARD over a byte stream (the test's end
//! decodes with the bridge's stream parser).

mod common;

use std::fs::File;
use std::io::{Read, Write};
use std::os::fd::FromRawFd;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use mavlink::dialects::common::{self as mav, MavMessage};
use mavlink::MavHeader;

use common::*;

const S: Duration = Duration::from_secs(1);

/// A pseudo-terminal in raw mode: (master, the slave's path, the slave's fd kept open).
fn pty() -> (File, String, File) {
    let (mut master, mut slave) = (0, 0);
    // SAFETY: openpty writes two fds; the null name/termios/winsize pointers are allowed.
    let rc = unsafe { libc::openpty(&mut master, &mut slave, std::ptr::null_mut(), std::ptr::null(), std::ptr::null()) };
    assert_eq!(rc, 0, "openpty: {}", std::io::Error::last_os_error());
    // SAFETY: `slave` is an open fd; ttyname returns a NUL-terminated static buffer or null.
    let name = unsafe { std::ffi::CStr::from_ptr(libc::ttyname(slave)) }.to_string_lossy().to_string();
    // SAFETY: termios is plain data; tcgetattr/tcsetattr on our own open fd.
    unsafe {
        let mut t: libc::termios = std::mem::zeroed();
        libc::tcgetattr(slave, &mut t);
        libc::cfmakeraw(&mut t);
        libc::tcsetattr(slave, libc::TCSANOW, &t);
        libc::fcntl(master, libc::F_SETFL, libc::fcntl(master, libc::F_GETFL) | libc::O_NONBLOCK);
    }
    // SAFETY: both fds are open and owned from here on.
    unsafe { (File::from_raw_fd(master), name, File::from_raw_fd(slave)) }
}

fn frame(seq: &mut u8, m: &MavMessage) -> Vec<u8> {
    *seq = seq.wrapping_add(1);
    let mut raw = mavlink::MAVLinkV2MessageRaw::new();
    raw.serialize_message(MavHeader { system_id: 1, component_id: 1, sequence: *seq }, m);
    raw.raw_bytes().to_vec()
}

#[derive(Default)]
struct Seen {
    setpoints: u64,
    heartbeats: u64,
    offboard_requested: bool,
    /// The hand-back's AUTO.LOITER was asked for.
    loiter_requested: bool,
}

#[test]
fn the_bridge_flies_over_a_serial_link() {
    let (master, slave_path, _slave) = pty();
    let dir = scratch("serial");
    let _clean = PrefixCleanup(prefix("serial"));
    let br = dir.join("bridge.json");
    let address = format!("serial:{slave_path}:921600");
    let mut bridge = spawn(
        &bridge_bin(),
        &bridge_args(0, &prefix("serial"), &br, &["--planner-loss-s", "60"])
            .into_iter()
            .skip(2)
            .chain(["--mavlink".into(), address])
            .collect::<Vec<_>>(),
        &dir,
        "bridge",
    );
    let seen = Arc::new(Mutex::new(Seen::default()));
    let done = Arc::new(AtomicBool::new(false));
    let autopilot = {
        let (seen, done) = (seen.clone(), done.clone());
        let mut tx = master.try_clone().unwrap();
        let mut rx = master;
        std::thread::spawn(move || {
            let (mut seq, mut next_hb, mut next_odo) = (0u8, Instant::now(), Instant::now());
            let mut parser = px4_bridge::framing::Parser::new();
            let t0 = Instant::now();
            while !done.load(Ordering::Relaxed) {
                let now = Instant::now();
                let (offboard, loiter) = {
                    let s = seen.lock().unwrap();
                    (s.offboard_requested, s.loiter_requested)
                };
                if now >= next_hb {
                    next_hb += S;
                    let custom_mode = if offboard && !loiter { 6 << 16 } else { 0x0304_0000 };
                    let hb = MavMessage::HEARTBEAT(mav::HEARTBEAT_DATA {
                        custom_mode,
                        mavtype: mav::MavType::MAV_TYPE_QUADROTOR,
                        autopilot: mav::MavAutopilot::MAV_AUTOPILOT_PX4,
                        base_mode: mav::MavModeFlag::MAV_MODE_FLAG_CUSTOM_MODE_ENABLED | mav::MavModeFlag::MAV_MODE_FLAG_SAFETY_ARMED,
                        system_status: mav::MavState::MAV_STATE_ACTIVE,
                        mavlink_version: 3,
                    });
                    let _ = tx.write_all(&frame(&mut seq, &hb));
                    // Hovering: the bridge takes over only in the air.
                    let ess = MavMessage::EXTENDED_SYS_STATE(mav::EXTENDED_SYS_STATE_DATA {
                        vtol_state: mav::MavVtolState::MAV_VTOL_STATE_UNDEFINED,
                        landed_state: mav::MavLandedState::MAV_LANDED_STATE_IN_AIR,
                    });
                    let _ = tx.write_all(&frame(&mut seq, &ess));
                }
                if now >= next_odo {
                    next_odo += Duration::from_millis(33);
                    let lp = MavMessage::LOCAL_POSITION_NED(mav::LOCAL_POSITION_NED_DATA {
                        time_boot_ms: t0.elapsed().as_millis() as u32,
                        x: 1.0,
                        y: 2.0,
                        z: -10.0,
                        ..Default::default()
                    });
                    let _ = tx.write_all(&frame(&mut seq, &lp));
                }
                let mut buf = [0u8; 4096];
                if let Ok(n) = rx.read(&mut buf) {
                    // A byte stream: the parser keeps a cut frame for the next read.
                    parser.push(&buf[..n]);
                    let mut acks = Vec::new();
                    while let Some(f) = parser.next_frame() {
                        let mut s = seen.lock().unwrap();
                        match f.message {
                            MavMessage::SET_POSITION_TARGET_LOCAL_NED(sp) => {
                                assert!((sp.x - 1.0).abs() < 1e-4 && (sp.y - 2.0).abs() < 1e-4 && (sp.z + 10.0).abs() < 1e-4);
                                s.setpoints += 1;
                            }
                            MavMessage::HEARTBEAT(_) => s.heartbeats += 1,
                            MavMessage::COMMAND_LONG(c) if c.command == mav::MavCmd::MAV_CMD_DO_SET_MODE => {
                                if c.param2 == 6.0 {
                                    s.offboard_requested = true;
                                } else if (c.param2, c.param3) == (4.0, 3.0) {
                                    s.loiter_requested = true;
                                }
                                acks.push(c.command);
                            }
                            _ => {}
                        }
                    }
                    for command in acks {
                        let ack = MavMessage::COMMAND_ACK(mav::COMMAND_ACK_DATA {
                            command,
                            result: mav::MavResult::MAV_RESULT_ACCEPTED,
                            target_system: 1,
                            target_component: 191,
                            ..Default::default()
                        });
                        let _ = tx.write_all(&frame(&mut seq, &ack));
                    }
                }
                std::thread::sleep(Duration::from_millis(2));
            }
        })
    };
    wait_log(&dir, "bridge", "offboard: OFFBOARD", 15 * S);
    wait_for("40 setpoints over the serial link", 10 * S, || seen.lock().unwrap().setpoints >= 40);
    // The hand-back: AUTO.LOITER asked for, the autopilot's next HEARTBEAT (1 Hz) shows it.
    stop(&mut bridge, 8 * S);
    done.store(true, Ordering::Relaxed);
    autopilot.join().unwrap();
    let b = read_json(&br);
    eprintln!("serial: stream {} drops {}", b["setpoint_stream"], b["drops"]);
    assert_eq!(b["autopilot_sysid"], 1);
    assert_eq!(b["drops"]["crc_failures"], 0);
    assert!(seen.lock().unwrap().loiter_requested, "handed back");
    assert_eq!(b["handback"]["outcome"], "out_of_offboard", "{}", b["handback"]);
    assert!(seen.lock().unwrap().heartbeats >= 1);
    assert!(b["setpoint_stream"]["rate_hz"].as_f64().unwrap() >= STREAM_MIN_RATE_HZ);
    assert!(b["states_published"].as_u64().unwrap() >= 10, "LOCAL_POSITION_NED states over serial");
}
