#!/usr/bin/env python3
"""An independent MAVLink implementation (pymavlink) plays the autopilot against px4_bridge.

It sends pymavlink-encoded HEARTBEAT and ODOMETRY (NaN covariances, as PX4 sends them) plus a few
bad frames (a broken CRC, an unknown message id, a NaN position, another system), decodes every
frame the bridge sends with pymavlink (which checks the CRC with its own CRC_EXTRA table) and checks
the fields of HEARTBEAT, COMMAND_LONG (SET_MESSAGE_INTERVAL, DO_SET_MODE) and
SET_POSITION_TARGET_LOCAL_NED. It answers DO_SET_MODE OFFBOARD with an ACK and switches its
HEARTBEAT to OFFBOARD. Prints a JSON summary; exits 1 if a check failed.

usage: pymavlink_peer.py BRIDGE_PORT
"""
import json
import math
import socket
import sys
import time

from pymavlink.dialects.v20 import common as mavlink2

PORT = int(sys.argv[1])
POS_NED = (5.0, -3.0, -12.0)
YAW_NED = math.pi / 2  # facing east
VEL_BODY = (1.0, 0.0, 0.0)  # forward = east
LOITER = (3 << 24) | (4 << 16)
OFFBOARD = 6 << 16

sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
sock.bind(("127.0.0.1", 0))
sock.setblocking(False)
dest = ("127.0.0.1", PORT)

tx = mavlink2.MAVLink(None, srcSystem=1, srcComponent=1)
other = mavlink2.MAVLink(None, srcSystem=42, srcComponent=1)
rx = mavlink2.MAVLink(None)
rx.robust_parsing = True  # bad CRCs come back as BAD_DATA: counted, and the check fails on any

failures = []
seen = {"heartbeat": 0, "setpoint": 0, "set_message_interval": 0, "do_set_mode": 0, "param_request_read": 0, "bad_data": 0, "other": 0}
# PX4's defaults of the limits the bridge reads (all REAL32 in PX4).
PARAMS = {"MPC_XY_VEL_MAX": 12.0, "MPC_Z_VEL_MAX_UP": 3.0, "MPC_Z_VEL_MAX_DN": 1.5, "MPC_TILTMAX_AIR": 45.0, "MPC_ACC_HOR_MAX": 5.0}
interval_ids = set()
last_seq = None
first_setpoint = None
offboard_at = None
mode = LOITER
t0 = time.monotonic()


def check(cond, what):
    if not cond and what not in failures:
        failures.append(what)


def send(msg, mav=tx):
    sock.sendto(msg.pack(mav), dest)


def odometry(x=POS_NED[0]):
    q = [math.cos(YAW_NED / 2), 0.0, 0.0, math.sin(YAW_NED / 2)]
    nan21 = [float("nan")] * 21
    return tx.odometry_encode(
        int((time.monotonic() - t0) * 1e6), mavlink2.MAV_FRAME_LOCAL_NED, mavlink2.MAV_FRAME_BODY_FRD,
        x, POS_NED[1], POS_NED[2], q, VEL_BODY[0], VEL_BODY[1], VEL_BODY[2], 0.0, 0.0, 0.0,
        nan21, nan21, 0, mavlink2.MAV_ESTIMATOR_TYPE_GPS_INS, 100)


def heartbeat(mav=tx, custom=None):
    return mav.heartbeat_encode(mavlink2.MAV_TYPE_QUADROTOR, mavlink2.MAV_AUTOPILOT_PX4,
                                mavlink2.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED | mavlink2.MAV_MODE_FLAG_SAFETY_ARMED,
                                mode if custom is None else custom, mavlink2.MAV_STATE_ACTIVE)


def handle(m):
    global first_setpoint, offboard_at, mode, last_seq
    now = time.monotonic()
    t = m.get_type()
    if t == "BAD_DATA":
        seen["bad_data"] += 1
        check(False, "a frame of the bridge failed pymavlink's CRC/decoding: %r" % (m,))
        return
    hdr = m.get_header()
    # Localhost UDP loses nothing: the packet sequence must count up by one, modulo 256.
    check(last_seq is None or hdr.seq == (last_seq + 1) % 256, "sequence %s after %s" % (hdr.seq, last_seq))
    last_seq = hdr.seq
    check(hdr.srcComponent == 191, "bridge component id %d, expected 191" % hdr.srcComponent)
    check(hdr.srcSystem == 1, "bridge system id %d, expected the autopilot's (1)" % hdr.srcSystem)
    if t == "HEARTBEAT":
        seen["heartbeat"] += 1
        check(m.type == mavlink2.MAV_TYPE_ONBOARD_CONTROLLER, "HEARTBEAT type %d" % m.type)
        check(m.autopilot == mavlink2.MAV_AUTOPILOT_INVALID, "HEARTBEAT autopilot %d" % m.autopilot)
    elif t == "SET_POSITION_TARGET_LOCAL_NED":
        seen["setpoint"] += 1
        if first_setpoint is None:
            first_setpoint = now
        check(m.coordinate_frame == mavlink2.MAV_FRAME_LOCAL_NED, "setpoint frame %d" % m.coordinate_frame)
        check(m.type_mask == mavlink2.POSITION_TARGET_TYPEMASK_YAW_RATE_IGNORE, "type_mask %d" % m.type_mask)
        check((m.target_system, m.target_component) == (1, 1), "setpoint target %d/%d" % (m.target_system, m.target_component))
        # The hold brakes from the 1 m/s the ODOMETRY reports: at MPC_ACC_HOR_MAX (5 m/s^2) 0.1 m on,
        # at the bridge's 2 m/s^2 before the limits are in 0.25 m on.
        check(max(abs(m.x - POS_NED[0]), abs(m.y - POS_NED[1]), abs(m.z - POS_NED[2])) < 0.26,
              "hold setpoint at %s, expected within 0.26 m of %s" % ((m.x, m.y, m.z), POS_NED))
        check(math.hypot(m.vx, m.vy) <= 1.0 + 1e-3 and abs(m.vz) < 1e-6, "a hold brakes from 1 m/s: v %s" % ((m.vx, m.vy, m.vz),))
        check(math.hypot(m.afx, m.afy) <= 5.0 + 1e-3 and abs(m.afz) < 1e-6, "braking within 5 m/s^2: a %s" % ((m.afx, m.afy, m.afz),))
        check(abs(m.yaw - YAW_NED) < 1e-3, "hold yaw %f, expected %f" % (m.yaw, YAW_NED))
    elif t == "COMMAND_LONG":
        check((m.target_system, m.target_component) == (1, 1), "command target %d/%d" % (m.target_system, m.target_component))
        if m.command == mavlink2.MAV_CMD_SET_MESSAGE_INTERVAL:
            seen["set_message_interval"] += 1
            interval_ids.add(int(m.param1))
            check(m.param2 > 0, "interval %f" % m.param2)
            sock.sendto(tx.command_ack_encode(m.command, mavlink2.MAV_RESULT_ACCEPTED, 0, 0, 1, 191).pack(tx), dest)
        elif m.command == mavlink2.MAV_CMD_DO_SET_MODE:
            seen["do_set_mode"] += 1
            check(m.param1 == mavlink2.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, "DO_SET_MODE param1 %f" % m.param1)
            check((m.param2, m.param3) == (6.0, 0.0), "DO_SET_MODE main/sub %f/%f" % (m.param2, m.param3))
            check(first_setpoint is not None and now - first_setpoint >= 0.95,
                  "OFFBOARD asked for after %.3f s of setpoints (>= 1 s)" % (now - (first_setpoint or now)))
            sock.sendto(tx.command_ack_encode(m.command, mavlink2.MAV_RESULT_ACCEPTED, 0, 0, 1, 191).pack(tx), dest)
            mode = OFFBOARD
            if offboard_at is None:
                offboard_at = now
        else:
            check(False, "unexpected COMMAND_LONG %d" % m.command)
    elif t == "PARAM_REQUEST_READ":
        seen["param_request_read"] += 1
        check((m.target_system, m.target_component) == (1, 1), "param target %d/%d" % (m.target_system, m.target_component))
        check(m.param_index == -1, "PARAM_REQUEST_READ by index %d, expected by id (-1)" % m.param_index)
        name = m.param_id if isinstance(m.param_id, str) else m.param_id.decode()
        check(name in PARAMS, "unexpected parameter %r" % name)
        if name in PARAMS:
            idx = sorted(PARAMS).index(name)
            sock.sendto(tx.param_value_encode(name.encode(), PARAMS[name], mavlink2.MAV_PARAM_TYPE_REAL32, 900, idx).pack(tx), dest)
    else:
        seen["other"] += 1


next_hb = next_odo = 0.0
bad_sent = False
while True:
    now = time.monotonic()
    if now - t0 > 15 or (offboard_at is not None and now - offboard_at > 2.0):
        break
    if now >= next_hb:
        next_hb = now + 1.0
        send(heartbeat())
        # PX4 sends EXTENDED_SYS_STATE; the bridge takes over only in the air.
        send(tx.extended_sys_state_encode(mavlink2.MAV_VTOL_STATE_UNDEFINED, mavlink2.MAV_LANDED_STATE_IN_AIR))
    if now >= next_odo:
        next_odo = now + 1 / 30
        send(odometry())
    if not bad_sent and now - t0 > 0.5:
        bad_sent = True
        frame = bytearray(odometry().pack(tx))
        frame[-1] ^= 0xFF  # a broken CRC
        sock.sendto(bytes(frame), dest)
        unknown = bytearray(heartbeat().pack(tx))
        unknown[7:10] = (0xABCDEF).to_bytes(3, "little")  # no such message id
        sock.sendto(bytes(unknown), dest)
        send(odometry(x=float("nan")))  # a NaN position
        send(heartbeat(other), other)  # another system
    try:
        while True:
            data, _ = sock.recvfrom(4096)
            for m in rx.parse_buffer(data) or []:
                handle(m)
    except BlockingIOError:
        pass
    time.sleep(0.002)

check(seen["heartbeat"] >= 1, "no HEARTBEAT from the bridge")
check(seen["setpoint"] >= 40, "only %d setpoints" % seen["setpoint"])
check({331, 32, 245} <= interval_ids, "SET_MESSAGE_INTERVAL for %s" % sorted(interval_ids))
check(seen["param_request_read"] >= 5, "only %d PARAM_REQUEST_READ" % seen["param_request_read"])
check(seen["do_set_mode"] >= 1, "no DO_SET_MODE")
check(offboard_at is not None, "never asked for OFFBOARD")
rate = None
if first_setpoint is not None:
    rate = seen["setpoint"] / (time.monotonic() - first_setpoint)
print(json.dumps({"seen": seen, "interval_ids": sorted(interval_ids), "setpoint_rate_hz": rate,
                  "offboard_after_s": None if offboard_at is None else offboard_at - t0, "failures": failures}))
sys.exit(1 if failures else 0)
