//! The pipeline's topics as an enum, and what the inbox needs to know of each sample type.

use core::fmt::Debug;

use iceoryx2::prelude::{ipc, Node, ZeroCopySend};
use interfaces::services::{self, ServiceError};
use interfaces::validate::{self, RejectReason};
use interfaces::{ActuationSample, CommandSample, MapSample, StateSample, VehicleLimitsSample};

/// A subscription's topic (`sar/state`, ...): the name in logs and in the reports' `rejected`
/// tables, and the iceoryx2 service.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Topic {
    /// [`StateSample`] on [`services::STATE`].
    State,
    /// [`MapSample`] on [`services::MAP`].
    Map,
    /// [`CommandSample`] on [`services::COMMAND`].
    Command,
    /// [`ActuationSample`] on [`services::ACTUATION`].
    Actuation,
    /// [`VehicleLimitsSample`] on [`services::VEHICLE_LIMITS`].
    VehicleLimits,
}

impl Topic {
    pub const ALL: [Topic; 5] = [Topic::State, Topic::Map, Topic::Command, Topic::Actuation, Topic::VehicleLimits];

    /// The name in log lines and reports (`rejected["state"]["non_finite"]`); readers of the
    /// reports look these up, so they do not change.
    pub fn as_str(self) -> &'static str {
        match self {
            Topic::State => "state",
            Topic::Map => "map",
            Topic::Command => "command",
            Topic::Actuation => "actuation",
            Topic::VehicleLimits => "vehicle_limits",
        }
    }

    /// The iceoryx2 service name (`sar/state`, ...).
    pub fn service_name(self) -> &'static str {
        match self {
            Topic::State => services::STATE,
            Topic::Map => services::MAP,
            Topic::Command => services::COMMAND,
            Topic::Actuation => services::ACTUATION,
            Topic::VehicleLimits => services::VEHICLE_LIMITS,
        }
    }
}

impl std::fmt::Display for Topic {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.as_str())
    }
}

/// A wire sample an [`super::Inbox`] reads: its topic, its validation (`interfaces::validate`),
/// its sequence and its publication time.
pub trait Sample: Debug + ZeroCopySend + Copy + 'static {
    const TOPIC: Topic;
    /// Whether the samples carry a sequence ([`Sample::sequence`] is `Some`).
    const SEQUENCED: bool = true;
    /// The sample's own checks, `validate_state` and the like.
    fn validate(&self, now_ns: u64) -> Result<(), RejectReason>;
    /// The publisher's count, which increases by one per sample (a map's `version`); `None` for
    /// a sample that carries none (the vehicle's limits).
    fn sequence(&self) -> Option<u64>;
    /// `CLOCK_MONOTONIC` time of publication [ns].
    fn published_ns(&self) -> u64;
    /// The topic's services on `node`.
    fn open(node: &Node<ipc::Service>) -> Result<services::Topic<Self>, ServiceError>;
}

impl Sample for StateSample {
    const TOPIC: Topic = Topic::State;
    fn validate(&self, now_ns: u64) -> Result<(), RejectReason> {
        validate::validate_state(self, now_ns)
    }
    fn sequence(&self) -> Option<u64> {
        Some(self.sequence)
    }
    fn published_ns(&self) -> u64 {
        self.monotonic_ns
    }
    fn open(node: &Node<ipc::Service>) -> Result<services::Topic<Self>, ServiceError> {
        services::state(node)
    }
}

impl Sample for MapSample {
    const TOPIC: Topic = Topic::Map;
    fn validate(&self, now_ns: u64) -> Result<(), RejectReason> {
        validate::validate_map(self, now_ns)
    }
    fn sequence(&self) -> Option<u64> {
        Some(self.version as u64)
    }
    fn published_ns(&self) -> u64 {
        self.monotonic_ns
    }
    fn open(node: &Node<ipc::Service>) -> Result<services::Topic<Self>, ServiceError> {
        services::map(node)
    }
}

impl Sample for CommandSample {
    const TOPIC: Topic = Topic::Command;
    fn validate(&self, now_ns: u64) -> Result<(), RejectReason> {
        validate::validate_command(self, now_ns)
    }
    fn sequence(&self) -> Option<u64> {
        Some(self.sequence)
    }
    fn published_ns(&self) -> u64 {
        self.monotonic_ns
    }
    fn open(node: &Node<ipc::Service>) -> Result<services::Topic<Self>, ServiceError> {
        services::command(node)
    }
}

impl Sample for ActuationSample {
    const TOPIC: Topic = Topic::Actuation;
    fn validate(&self, now_ns: u64) -> Result<(), RejectReason> {
        validate::validate_actuation(self, now_ns)
    }
    fn sequence(&self) -> Option<u64> {
        Some(self.sequence)
    }
    fn published_ns(&self) -> u64 {
        self.monotonic_ns
    }
    fn open(node: &Node<ipc::Service>) -> Result<services::Topic<Self>, ServiceError> {
        services::actuation(node)
    }
}

impl Sample for VehicleLimitsSample {
    const TOPIC: Topic = Topic::VehicleLimits;
    const SEQUENCED: bool = false;
    fn validate(&self, now_ns: u64) -> Result<(), RejectReason> {
        validate::validate_limits(self, now_ns)
    }
    fn sequence(&self) -> Option<u64> {
        None
    }
    fn published_ns(&self) -> u64 {
        self.monotonic_ns
    }
    fn open(node: &Node<ipc::Service>) -> Result<services::Topic<Self>, ServiceError> {
        services::vehicle_limits(node)
    }
}
