//! MAVLink frame parsing that counts what it drops.
//!
//! The `mavlink` crate's readers skip frames with a bad CRC or an unknown message id silently;
//! the bridge must count them. This parser finds v1 (`0xFE`) and v2 (`0xFD`) frames in a byte
//! stream, checks the CRC with the crate's `calculate_crc` and the dialect's CRC_EXTRA, and decodes
//! the payload with the crate (`MavMessage::parse`). Every byte that is not part of a good frame
//! is accounted for in [`ParseCounters`].

use mavlink::dialects::common::MavMessage;
use mavlink::{MavHeader, MavlinkVersion, Message};

/// What the parser dropped (the report's type).
pub use runtime::run_report::bridge::ParseCounters;

/// A decoded frame.
#[derive(Clone, Debug)]
pub struct Frame {
    pub header: MavHeader,
    pub message: MavMessage,
}

const V1_HEADER: usize = 5; // len, seq, sys, comp, msgid (after the marker)
const V2_HEADER: usize = 9; // len, incompat, compat, seq, sys, comp, msgid[3]
const IFLAG_SIGNED: u8 = 0x01;

/// A stream parser: [`Parser::push`] bytes, then take the frames from [`Parser::next_frame`].
#[derive(Default)]
pub struct Parser {
    buf: Vec<u8>,
    /// The buffer starts where a frame should start (after a good frame, at a datagram's start):
    /// a bad candidate there is a bad frame; elsewhere (resynchronising) it is line noise.
    clean: bool,
    pub counters: ParseCounters,
}

enum Step {
    Frame(Box<Frame>, usize),
    /// Drop `n` bytes (already counted).
    Skip(usize),
    NeedMore,
}

impl Parser {
    pub fn new() -> Self {
        Self { buf: Vec::with_capacity(4096), clean: true, counters: ParseCounters::default() }
    }

    pub fn push(&mut self, bytes: &[u8]) {
        self.buf.extend_from_slice(bytes);
    }

    /// The next good frame, or `None` when the buffer holds no complete frame.
    pub fn next_frame(&mut self) -> Option<Frame> {
        loop {
            match self.step() {
                Step::Frame(f, n) => {
                    self.buf.drain(..n);
                    self.clean = true;
                    return Some(*f);
                }
                Step::Skip(n) => {
                    self.buf.drain(..n);
                    self.clean = false;
                }
                Step::NeedMore => return None,
            }
        }
    }

    /// End of a datagram: an incomplete frame left in the buffer is counted and dropped (UDP
    /// never splits a frame across datagrams).
    pub fn end_of_datagram(&mut self) {
        if !self.buf.is_empty() {
            if matches!(self.buf[0], 0xFD | 0xFE) {
                self.counters.truncated_frames += 1;
            } else {
                self.counters.garbage_bytes += self.buf.len() as u64;
            }
            self.buf.clear();
        }
        self.clean = true;
    }

    fn step(&mut self) -> Step {
        let b = &self.buf;
        let Some(start) = b.iter().position(|&c| c == 0xFD || c == 0xFE) else {
            self.counters.garbage_bytes += b.len() as u64;
            return if b.is_empty() { Step::NeedMore } else { Step::Skip(b.len()) };
        };
        if start > 0 {
            self.counters.garbage_bytes += start as u64;
            return Step::Skip(start);
        }
        let v2 = b[0] == 0xFD;
        let header = if v2 { V2_HEADER } else { V1_HEADER };
        if b.len() < 1 + header {
            return Step::NeedMore;
        }
        let payload_len = b[1] as usize;
        let (signature, flags) = if v2 { (if b[2] & IFLAG_SIGNED != 0 { 13 } else { 0 }, b[2]) } else { (0, 0) };
        if flags & !IFLAG_SIGNED != 0 {
            self.noise_or(1, |c| c.unsupported_flags += 1);
            return Step::Skip(1);
        }
        let frame_len = 1 + header + payload_len + 2 + signature;
        if b.len() < frame_len {
            return Step::NeedMore;
        }
        let (seq, sys, comp, msgid) =
            if v2 { (b[4], b[5], b[6], u32::from_le_bytes([b[7], b[8], b[9], 0])) } else { (b[2], b[3], b[4], b[5] as u32) };
        let crc_at = 1 + header + payload_len;
        let expected = u16::from_le_bytes([b[crc_at], b[crc_at + 1]]);
        if MavMessage::default_message_from_id(msgid).is_none() {
            // Without CRC_EXTRA the CRC cannot be checked: at a frame boundary, skip the frame as
            // its header says; while resynchronising, just the marker.
            if self.clean {
                self.counters.unknown_messages += 1;
                return Step::Skip(frame_len);
            }
            self.counters.garbage_bytes += 1;
            return Step::Skip(1);
        }
        let actual = mavlink::calculate_crc(&b[1..crc_at], MavMessage::extra_crc(msgid));
        if actual != expected {
            // A corrupted length could hide the next frame: resynchronise on the next marker.
            self.noise_or(1, |c| c.crc_failures += 1);
            return Step::Skip(1);
        }
        let version = if v2 { MavlinkVersion::V2 } else { MavlinkVersion::V1 };
        let payload = &b[1 + header..crc_at];
        match MavMessage::parse(version, msgid, payload) {
            Ok(message) => {
                let header = MavHeader { system_id: sys as u32, component_id: comp, sequence: seq };
                Step::Frame(Box::new(Frame { header, message }), frame_len)
            }
            Err(_) => {
                self.counters.decode_errors += 1;
                Step::Skip(frame_len)
            }
        }
    }

    /// Counts a bad candidate with `count` at a frame boundary, else as `bytes` of line noise.
    fn noise_or(&mut self, bytes: u64, count: impl FnOnce(&mut ParseCounters)) {
        if self.clean {
            count(&mut self.counters)
        } else {
            self.counters.garbage_bytes += bytes;
        }
    }
}

/// Serialises `message` as one MAVLink 2 frame.
pub fn encode(header: MavHeader, message: &MavMessage) -> Vec<u8> {
    let mut raw = mavlink::MAVLinkV2MessageRaw::new();
    raw.serialize_message(header, message);
    raw.raw_bytes().to_vec()
}

#[cfg(test)]
mod tests {
    use super::*;
    use mavlink::dialects::common::{MavAutopilot, MavModeFlag, MavState, MavType, HEARTBEAT_DATA};

    fn heartbeat() -> MavMessage {
        MavMessage::HEARTBEAT(HEARTBEAT_DATA {
            custom_mode: 0x0304_0000,
            mavtype: MavType::MAV_TYPE_QUADROTOR,
            autopilot: MavAutopilot::MAV_AUTOPILOT_PX4,
            base_mode: MavModeFlag::MAV_MODE_FLAG_CUSTOM_MODE_ENABLED,
            system_status: MavState::MAV_STATE_ACTIVE,
            mavlink_version: 3,
        })
    }

    fn header() -> MavHeader {
        MavHeader { system_id: 1, component_id: 1, sequence: 7 }
    }

    #[test]
    fn good_frames_decode_and_bad_ones_are_counted() {
        let good = encode(header(), &heartbeat());
        let mut bad_crc = good.clone();
        let n = bad_crc.len();
        bad_crc[n - 1] ^= 0x55;
        // An unknown message id (0xABCDEF) with a plausible frame.
        let mut unknown = good.clone();
        unknown[7] = 0xEF;
        unknown[8] = 0xCD;
        unknown[9] = 0xAB;
        let mut p = Parser::new();
        let mut frames = Vec::new();
        // One datagram each (as over UDP): noise, then frames.
        for d in [&[0x00u8, 0x11][..], &good, &bad_crc, &unknown, &good] {
            p.push(d);
            while let Some(f) = p.next_frame() {
                frames.push(f);
            }
            p.end_of_datagram();
        }
        assert_eq!(frames.len(), 2);
        assert_eq!(frames[0].header.system_id, 1);
        assert_eq!(frames[0].header.sequence, 7);
        assert!(matches!(frames[0].message, MavMessage::HEARTBEAT(ref h) if h.custom_mode == 0x0304_0000));
        assert_eq!(p.counters.crc_failures, 1);
        assert_eq!(p.counters.unknown_messages, 1);
        // The noise and the rest of the bad frame (a marker byte inside it may end as a cut frame).
        assert!(p.counters.garbage_bytes >= 2 && (p.counters.garbage_bytes as usize) < 2 + bad_crc.len());

        // In a stream (serial), a corrupted frame costs the bytes up to the next good frame.
        let mut p = Parser::new();
        let mut stream = bad_crc.clone();
        stream.extend_from_slice(&good);
        stream.extend_from_slice(&unknown);
        stream.extend_from_slice(&good);
        // More traffic behind (a spurious marker in the bad frame may claim up to 280 bytes).
        stream.extend_from_slice(&[0u8; 300]);
        p.push(&stream);
        let mut n = 0;
        while p.next_frame().is_some() {
            n += 1;
        }
        assert_eq!(n, 2);
        assert_eq!((p.counters.crc_failures, p.counters.unknown_messages), (1, 1));
    }

    #[test]
    fn a_frame_split_across_pushes_waits_and_a_cut_datagram_counts() {
        let good = encode(header(), &heartbeat());
        let mut p = Parser::new();
        p.push(&good[..5]);
        assert!(p.next_frame().is_none());
        p.push(&good[5..]);
        assert!(p.next_frame().is_some());
        p.push(&good[..8]);
        assert!(p.next_frame().is_none());
        p.end_of_datagram();
        assert_eq!(p.counters.truncated_frames, 1);
    }
}
