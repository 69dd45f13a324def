//! A receiver's checks of what arrives over the link, and its counters. Every sample from the
//! network is untrusted input: the key, the envelope, the size, the age, the order and the
//! sample's own validation (`interfaces::validate`) are checked, in that order, and the first
//! failure is counted per vehicle, topic and reason, and the sample dropped.

use std::collections::BTreeMap;

use interfaces::validate::{validate_command, validate_coverage, validate_map, validate_state, RejectReason, SequenceCheck};
use interfaces::{CommandSample, CoverageSample, MapSample, StateSample};

use crate::keys::{parse_key, Topic, VehicleId};
use crate::wire::{from_bytes, Envelope};

/// The receiver's settings.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct InboxSettings {
    /// A sample published longer ago than this is stale [ns] (by the envelope's realtime stamp:
    /// the clocks of two machines must be synchronised to within a fraction of it).
    pub max_age_ns: u64,
    /// A sample stamped further than this in the receiver's future is refused [ns].
    pub max_future_ns: u64,
}

impl Default for InboxSettings {
    fn default() -> Self {
        InboxSettings { max_age_ns: 2_000_000_000, max_future_ns: 1_000_000_000 }
    }
}

impl InboxSettings {
    pub fn validate(&self) -> Result<(), String> {
        if self.max_age_ns == 0 || self.max_future_ns == 0 {
            return Err(format!("max_age_ns and max_future_ns must be > 0, got {} and {}", self.max_age_ns, self.max_future_ns));
        }
        Ok(())
    }
}

/// Why a received sample was dropped.
#[derive(Clone, Copy, Debug, PartialEq, Eq, thiserror::Error)]
pub enum DropReason {
    /// The key is not `sar/<vehicle>/<topic>` with a topic of the allow-list.
    #[error("unknown key")]
    Key,
    /// No envelope, or not one, or one of another topic than the key's.
    #[error("bad envelope")]
    Envelope,
    /// The payload is not exactly one sample (oversized or truncated).
    #[error("wrong size")]
    Size,
    /// Published longer ago than `max_age_ns`.
    #[error("stale")]
    Stale,
    /// Stamped in the receiver's future.
    #[error("stamped in the future")]
    Future,
    /// The envelope's sequence did not increase (a repeat or a reordering; a restarted link is
    /// recognised by its newer stamp).
    #[error("out of order")]
    OutOfOrder,
    /// The sample's own validation failed.
    #[error("invalid sample: {0}")]
    Invalid(RejectReason),
}

impl DropReason {
    pub fn as_str(self) -> String {
        match self {
            DropReason::Key => "key".into(),
            DropReason::Envelope => "envelope".into(),
            DropReason::Size => "size".into(),
            DropReason::Stale => "stale".into(),
            DropReason::Future => "future".into(),
            DropReason::OutOfOrder => "out_of_order".into(),
            DropReason::Invalid(r) => format!("invalid_{}", r.as_str()),
        }
    }
}

/// A sample that passed every check.
// Received one at a time and moved once into the view: boxing would allocate per sample for
// nothing.
#[allow(clippy::large_enum_variant)]
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Payload {
    State(StateSample),
    Plan(CommandSample),
    Map(MapSample),
    Coverage(CoverageSample),
}

/// A sample that passed, with where it came from and when.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Accepted {
    pub payload: Payload,
    pub envelope: Envelope,
    /// The vehicle's `CLOCK_MONOTONIC` at reception, as the receiver estimates it: the envelope's
    /// monotonic stamp plus the age by the realtime clocks (on one machine: exactly the clock).
    pub vehicle_now_ns: u64,
}

impl Accepted {
    /// Published on the vehicle (the sample's own stamp) to received here [ns].
    pub fn latency_ns(&self) -> u64 {
        let stamped = match &self.payload {
            Payload::State(s) => s.monotonic_ns,
            Payload::Plan(c) => c.monotonic_ns,
            Payload::Map(m) => m.monotonic_ns,
            Payload::Coverage(c) => c.monotonic_ns,
        };
        self.vehicle_now_ns.saturating_sub(stamped)
    }
}

/// A dropped sample: whose (when the key names a vehicle and a topic of the allow-list) and why.
#[derive(Clone, Debug, PartialEq)]
pub struct Refused {
    pub from: Option<(VehicleId, Topic)>,
    pub reason: DropReason,
}

/// Per vehicle and topic: the order check and the counts.
#[derive(Clone, Debug, Default)]
pub struct TopicCounters {
    pub accepted: u64,
    pub bytes: u64,
    pub drops: BTreeMap<String, u64>,
    pub link_restarts: u64,
    sequence: SequenceCheck,
}

/// What one receiver has seen, and its checks.
#[derive(Debug, Default)]
pub struct Inbox {
    settings: InboxSettings,
    pub topics: BTreeMap<(VehicleId, Topic), TopicCounters>,
    /// Samples on keys outside the allow-list (no vehicle or topic to count them under).
    pub foreign_keys: u64,
}

impl Inbox {
    pub fn new(settings: InboxSettings) -> Self {
        Inbox { settings, topics: BTreeMap::new(), foreign_keys: 0 }
    }

    /// Checks one received sample (key, payload bytes, attachment bytes) at the receiver's
    /// realtime `now_realtime_ns`; the vehicle and topic come from the key.
    pub fn receive(
        &mut self,
        key: &str,
        payload: &[u8],
        attachment: Option<&[u8]>,
        now_realtime_ns: u64,
    ) -> Result<(VehicleId, Accepted), Refused> {
        let Some((vehicle, topic)) = parse_key(key) else {
            self.foreign_keys += 1;
            return Err(Refused { from: None, reason: DropReason::Key });
        };
        let counters = self.topics.entry((vehicle.clone(), topic)).or_default();
        match check(&self.settings, counters, topic, payload, attachment, now_realtime_ns) {
            Ok(a) => {
                counters.accepted += 1;
                counters.bytes += payload.len() as u64;
                Ok((vehicle, a))
            }
            Err(d) => {
                *counters.drops.entry(d.as_str()).or_default() += 1;
                Err(Refused { from: Some((vehicle, topic)), reason: d })
            }
        }
    }

    /// Dropped samples over every vehicle and topic.
    pub fn total_drops(&self) -> u64 {
        self.foreign_keys + self.topics.values().flat_map(|c| c.drops.values()).sum::<u64>()
    }
}

fn check(
    settings: &InboxSettings,
    counters: &mut TopicCounters,
    topic: Topic,
    payload: &[u8],
    attachment: Option<&[u8]>,
    now_realtime_ns: u64,
) -> Result<Accepted, DropReason> {
    let envelope = Envelope::decode(attachment).map_err(|_| DropReason::Envelope)?;
    if envelope.topic != topic.id() {
        return Err(DropReason::Envelope);
    }
    let decoded = match topic {
        Topic::State => from_bytes(payload).map(Payload::State),
        Topic::Plan => from_bytes(payload).map(Payload::Plan),
        Topic::Map => from_bytes(payload).map(Payload::Map),
        Topic::Coverage => from_bytes(payload).map(Payload::Coverage),
    }
    .map_err(|_| DropReason::Size)?;
    if envelope.realtime_ns > now_realtime_ns.saturating_add(settings.max_future_ns) {
        return Err(DropReason::Future);
    }
    let age = now_realtime_ns.saturating_sub(envelope.realtime_ns);
    if age > settings.max_age_ns {
        return Err(DropReason::Stale);
    }
    let vehicle_now_ns = envelope.monotonic_ns.saturating_add(age);
    let valid = match &decoded {
        Payload::State(s) => validate_state(s, vehicle_now_ns),
        Payload::Plan(c) => validate_command(c, vehicle_now_ns),
        Payload::Map(m) => validate_map(m, vehicle_now_ns),
        Payload::Coverage(c) => validate_coverage(c, vehicle_now_ns),
    };
    valid.map_err(DropReason::Invalid)?;
    // Last: a sample refused above does not advance the order (a forged high sequence that fails
    // validation cannot shut out the real ones).
    let restarted = counters.sequence.accept_stamped(envelope.link_sequence, envelope.realtime_ns).map_err(|_| DropReason::OutOfOrder)?;
    counters.link_restarts += u64::from(restarted);
    Ok(Accepted { payload: decoded, envelope, vehicle_now_ns })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::wire::as_bytes;
    use interfaces::LAYOUT_VERSION;

    const NOW: u64 = 1_700_000_000_000_000_000;
    const MONO: u64 = 50_000_000_000;

    fn state(seq: u64) -> StateSample {
        StateSample { layout_version: LAYOUT_VERSION, valid: 1, sequence: seq, monotonic_ns: MONO - 1_000_000, ..Default::default() }
    }

    fn envelope(seq: u64, realtime_ns: u64) -> [u8; 32] {
        Envelope { topic: Topic::State.id(), link_sequence: seq, monotonic_ns: MONO, realtime_ns }.encode()
    }

    fn drop_of(inbox: &mut Inbox, key: &str, payload: &[u8], att: Option<&[u8]>) -> Option<DropReason> {
        inbox.receive(key, payload, att, NOW).err().map(|r| r.reason)
    }

    #[test]
    fn a_good_sample_passes_and_its_latency_is_measured_on_the_vehicles_clock() {
        let mut inbox = Inbox::new(InboxSettings::default());
        let (v, a) = inbox.receive("sar/uav1/state", as_bytes(&state(1)), Some(&envelope(1, NOW - 3_000_000)), NOW).unwrap();
        assert_eq!(v.as_str(), "uav1");
        // 1 ms from the state to the link, 3 ms on the wire.
        assert_eq!(a.latency_ns(), 4_000_000);
        assert_eq!(inbox.topics[&(v, Topic::State)].accepted, 1);
    }

    #[test]
    fn each_kind_of_bad_sample_is_counted_under_its_reason_and_dropped() {
        let mut inbox = Inbox::new(InboxSettings::default());
        let good = state(1);
        let bytes = as_bytes(&good);
        assert_eq!(drop_of(&mut inbox, "sar/uav1/command", bytes, Some(&envelope(1, NOW))), Some(DropReason::Key));
        assert_eq!(drop_of(&mut inbox, "sar/uav1/state", bytes, None), Some(DropReason::Envelope));
        let plan_envelope = Envelope { topic: Topic::Plan.id(), link_sequence: 1, monotonic_ns: MONO, realtime_ns: NOW }.encode();
        assert_eq!(drop_of(&mut inbox, "sar/uav1/state", bytes, Some(&plan_envelope)), Some(DropReason::Envelope));
        let oversized = vec![0u8; 1 << 16];
        assert_eq!(drop_of(&mut inbox, "sar/uav1/state", &oversized, Some(&envelope(1, NOW))), Some(DropReason::Size));
        assert_eq!(drop_of(&mut inbox, "sar/uav1/state", bytes, Some(&envelope(1, NOW - 3_000_000_000))), Some(DropReason::Stale));
        assert_eq!(drop_of(&mut inbox, "sar/uav1/state", bytes, Some(&envelope(1, NOW + 5_000_000_000))), Some(DropReason::Future));
        let nan = StateSample { position: [f64::NAN, 0.0, 0.0], ..good };
        assert_eq!(
            drop_of(&mut inbox, "sar/uav1/state", as_bytes(&nan), Some(&envelope(1, NOW))),
            Some(DropReason::Invalid(RejectReason::NonFinite))
        );
        let old_layout = StateSample { layout_version: 1, ..good };
        assert_eq!(
            drop_of(&mut inbox, "sar/uav1/state", as_bytes(&old_layout), Some(&envelope(1, NOW))),
            Some(DropReason::Invalid(RejectReason::LayoutVersion))
        );
        assert_eq!(drop_of(&mut inbox, "sar/uav1/state", bytes, Some(&envelope(5, NOW))), None);
        assert_eq!(drop_of(&mut inbox, "sar/uav1/state", bytes, Some(&envelope(5, NOW))), Some(DropReason::OutOfOrder), "a repeat");
        assert_eq!(drop_of(&mut inbox, "sar/uav1/state", bytes, Some(&envelope(4, NOW - 1))), Some(DropReason::OutOfOrder), "older");
        let c = &inbox.topics[&(VehicleId::new("uav1").unwrap(), Topic::State)];
        assert_eq!(c.accepted, 1);
        assert_eq!(c.drops.values().sum::<u64>(), 9);
        assert_eq!(c.drops["size"], 1);
        assert_eq!(c.drops["invalid_non_finite"], 1);
        assert_eq!(inbox.foreign_keys, 1);
        assert_eq!(inbox.total_drops(), 10);
    }

    #[test]
    fn a_restarted_link_is_accepted_by_its_newer_stamp_and_a_refused_sample_does_not_advance_the_order() {
        let mut inbox = Inbox::new(InboxSettings::default());
        let bytes = as_bytes(&state(1)).to_vec();
        assert!(inbox.receive("sar/uav1/state", &bytes, Some(&envelope(100, NOW - 10)), NOW).is_ok());
        let nan = as_bytes(&StateSample { velocity: [f64::INFINITY; 3], ..state(1) }).to_vec();
        assert!(inbox.receive("sar/uav1/state", &nan, Some(&envelope(u64::MAX, NOW - 5)), NOW).is_err());
        assert!(inbox.receive("sar/uav1/state", &bytes, Some(&envelope(1, NOW)), NOW).is_ok(), "a restart");
        let c = &inbox.topics[&(VehicleId::new("uav1").unwrap(), Topic::State)];
        assert_eq!((c.accepted, c.link_restarts), (2, 1));
    }
}
