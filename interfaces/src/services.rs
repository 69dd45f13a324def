//! The pipeline's services, named and built in one place with one set of QoS settings.
//!
//! Each topic is a publish-subscribe service (the data) plus an event service of the same name
//! (the wake-up): a [`Sender`] publishes, then notifies; a [`Receiver`]'s listener is attached to
//! a `WaitSet`, and on a wake-up the receiver drains the notifications and every sample. No
//! process polls.
//!
//! | topic | payload | publisher | subscribers |
//! |---|---|---|---|
//! | `sar/state` | [`StateSample`] | estimator | planner, controller, launcher (monitor) |
//! | `sar/map` | [`MapSample`] | estimator | planner |
//! | `sar/command` | [`CommandSample`] | planner | controller, launcher (monitor) |
//! | `sar/actuation` | [`ActuationSample`] | controller | estimator |
//! | `sar/vehicle_limits` | [`VehicleLimitsSample`] | PX4 bridge (once, before takeover) | planner |
//! | `sar/coverage` | [`CoverageSample`] | planner | the off-board link (`sar_link`) |
//!
//! Every file iceoryx2 creates for a run starts with that run's prefix ([`config`]): runs (and
//! tests) with different prefixes never see each other, and [`leftover_files`] finds what a run
//! left behind. Creating a node first removes the resources of dead nodes (iceoryx2's
//! `cleanup_dead_nodes_on_creation`, which [`create_node`] also invokes explicitly).

use core::fmt::Debug;
use std::path::PathBuf;

use iceoryx2::port::listener::Listener;
use iceoryx2::port::notifier::Notifier;
use iceoryx2::port::publisher::Publisher;
use iceoryx2::port::subscriber::Subscriber;
use iceoryx2::prelude::*;
use iceoryx2::service::port_factory::{event, publish_subscribe};

use crate::{ActuationSample, CommandSample, CoverageSample, MapSample, StateSample, VehicleLimitsSample};

pub const STATE: &str = "sar/state";
pub const MAP: &str = "sar/map";
pub const COMMAND: &str = "sar/command";
pub const ACTUATION: &str = "sar/actuation";
pub const VEHICLE_LIMITS: &str = "sar/vehicle_limits";
pub const COVERAGE: &str = "sar/coverage";

/// The one set of QoS settings every service is built with.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Qos {
    /// Samples a late subscriber receives on connecting (the latest map, the latest state).
    pub history_size: usize,
    /// Samples buffered per subscriber; with safe overflow the oldest is dropped, so a slow
    /// receiver sees the newest data and the publisher never blocks.
    pub subscriber_max_buffer_size: usize,
    pub max_publishers: usize,
    pub max_subscribers: usize,
    pub max_nodes: usize,
    pub max_notifiers: usize,
    pub max_listeners: usize,
}

pub const QOS: Qos = Qos {
    history_size: 1,
    subscriber_max_buffer_size: 16,
    max_publishers: 2,
    // sar/state has up to four readers (planner, controller or map stand-in, launcher, off-board
    // link); a restarted reader holds a second port until its dead node is cleaned up.
    max_subscribers: 6,
    max_nodes: 8,
    max_notifiers: 4,
    max_listeners: 4,
};

/// Failures setting up iceoryx2 (each names the service or the step).
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
pub enum ServiceError {
    #[error("invalid iceoryx2 prefix {0:?} (a file name: letters, digits, '_', '-', '.')")]
    Prefix(String),
    #[error("cannot create node {name}: {detail}")]
    Node { name: String, detail: String },
    #[error("{service}: cannot open or create: {detail}")]
    Open { service: &'static str, detail: String },
    #[error("{service}: cannot create {port}: {detail}")]
    Port { service: &'static str, port: &'static str, detail: String },
}

/// A failed publication.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
pub enum SendError {
    #[error("{service}: cannot loan a sample: {detail}")]
    Loan { service: &'static str, detail: String },
    #[error("{service}: cannot send: {detail}")]
    Send { service: &'static str, detail: String },
    #[error("{service}: cannot notify: {detail}")]
    Notify { service: &'static str, detail: String },
}

/// A failed read.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
pub enum ReceiveError {
    #[error("{service}: cannot receive: {detail}")]
    Receive { service: &'static str, detail: String },
    #[error("{service}: cannot read notifications: {detail}")]
    Listen { service: &'static str, detail: String },
}

/// The iceoryx2 configuration of a run: defaults with the global file prefix `prefix`.
pub fn config(prefix: &str) -> Result<Config, ServiceError> {
    let ok = !prefix.is_empty() && prefix.len() <= 64 && prefix.bytes().all(|b| b.is_ascii_alphanumeric() || b"_-.".contains(&b));
    let name = FileName::new(prefix.as_bytes()).ok().filter(|_| ok).ok_or_else(|| ServiceError::Prefix(prefix.into()))?;
    let mut config = Config::default();
    config.global.prefix = name;
    Ok(config)
}

/// A node of this run; removes the stale resources of dead nodes of the same prefix first.
pub fn create_node(name: &str, prefix: &str) -> Result<Node<ipc::Service>, ServiceError> {
    let config = config(prefix)?;
    let node_name = NodeName::new(name).map_err(|e| ServiceError::Node { name: name.into(), detail: format!("{e:?}") })?;
    let node = NodeBuilder::new()
        .name(&node_name)
        .config(&config)
        // SIGINT / SIGTERM end the processes' WaitSet loops (WaitSetRunResult).
        .signal_handling_mode(SignalHandlingMode::HandleTerminationRequests)
        .create::<ipc::Service>()
        .map_err(|e| ServiceError::Node { name: name.into(), detail: format!("{e:?}") })?;
    let _ = node.try_cleanup_dead_nodes();
    Ok(node)
}

/// A topic: the publish-subscribe service and its event service.
pub struct Topic<T: Debug + ZeroCopySend + Copy + 'static> {
    pub name: &'static str,
    data: publish_subscribe::PortFactory<ipc::Service, T, ()>,
    event: event::PortFactory<ipc::Service>,
}

fn open<T: Debug + ZeroCopySend + Copy + 'static>(node: &Node<ipc::Service>, name: &'static str) -> Result<Topic<T>, ServiceError> {
    let service_name = ServiceName::new(name).map_err(|e| ServiceError::Open { service: name, detail: format!("{e:?}") })?;
    let data = node
        .service_builder(&service_name)
        .publish_subscribe::<T>()
        .history_size(QOS.history_size)
        .subscriber_max_buffer_size(QOS.subscriber_max_buffer_size)
        .enable_safe_overflow(true)
        .max_publishers(QOS.max_publishers)
        .max_subscribers(QOS.max_subscribers)
        .max_nodes(QOS.max_nodes)
        .open_or_create()
        .map_err(|e| ServiceError::Open { service: name, detail: format!("{e:?}") })?;
    let event = node
        .service_builder(&service_name)
        .event()
        .max_notifiers(QOS.max_notifiers)
        .max_listeners(QOS.max_listeners)
        .max_nodes(QOS.max_nodes)
        .open_or_create()
        .map_err(|e| ServiceError::Open { service: name, detail: format!("{e:?}") })?;
    Ok(Topic { name, data, event })
}

pub fn state(node: &Node<ipc::Service>) -> Result<Topic<StateSample>, ServiceError> {
    open(node, STATE)
}
pub fn map(node: &Node<ipc::Service>) -> Result<Topic<MapSample>, ServiceError> {
    open(node, MAP)
}
pub fn command(node: &Node<ipc::Service>) -> Result<Topic<CommandSample>, ServiceError> {
    open(node, COMMAND)
}
pub fn actuation(node: &Node<ipc::Service>) -> Result<Topic<ActuationSample>, ServiceError> {
    open(node, ACTUATION)
}
pub fn vehicle_limits(node: &Node<ipc::Service>) -> Result<Topic<VehicleLimitsSample>, ServiceError> {
    open(node, VEHICLE_LIMITS)
}
pub fn coverage(node: &Node<ipc::Service>) -> Result<Topic<CoverageSample>, ServiceError> {
    open(node, COVERAGE)
}

impl<T: Debug + ZeroCopySend + Copy + 'static> Topic<T> {
    pub fn sender(&self) -> Result<Sender<T>, ServiceError> {
        let publisher = self.data.publisher_builder().create().map_err(|e| ServiceError::Port {
            service: self.name,
            port: "publisher",
            detail: format!("{e:?}"),
        })?;
        let notifier = self.event.notifier_builder().create().map_err(|e| ServiceError::Port {
            service: self.name,
            port: "notifier",
            detail: format!("{e:?}"),
        })?;
        Ok(Sender { name: self.name, publisher, notifier })
    }

    pub fn receiver(&self) -> Result<Receiver<T>, ServiceError> {
        let subscriber = self.data.subscriber_builder().create().map_err(|e| ServiceError::Port {
            service: self.name,
            port: "subscriber",
            detail: format!("{e:?}"),
        })?;
        let listener = self.event.listener_builder().create().map_err(|e| ServiceError::Port {
            service: self.name,
            port: "listener",
            detail: format!("{e:?}"),
        })?;
        Ok(Receiver { name: self.name, subscriber, listener })
    }

    /// Subscribers currently connected (a publisher waits for its readers with this).
    pub fn subscriber_count(&self) -> usize {
        use iceoryx2::service::port_factory::PortFactory as _;
        self.data.dynamic_config().number_of_subscribers()
    }

    /// Publishers currently connected (a launcher checks that no live run uses its prefix).
    pub fn publisher_count(&self) -> usize {
        use iceoryx2::service::port_factory::PortFactory as _;
        self.data.dynamic_config().number_of_publishers()
    }
}

/// Publishes samples of one topic and wakes its listeners.
pub struct Sender<T: Debug + ZeroCopySend + Copy + 'static> {
    name: &'static str,
    publisher: Publisher<ipc::Service, T, ()>,
    notifier: Notifier<ipc::Service>,
}

impl<T: Debug + ZeroCopySend + Copy + 'static> Sender<T> {
    /// Connects subscribers that appeared since the last send and hands them the history (the
    /// latest sample). A topic published only on change (the map) calls this periodically, so that
    /// a restarted subscriber gets the latest sample without waiting for the next change.
    pub fn update_connections(&self) {
        use iceoryx2::port::update_connections::UpdateConnections as _;
        let _ = self.publisher.update_connections();
    }

    /// Publish (copy into a loaned shared-memory sample), then notify.
    pub fn send(&self, value: &T) -> Result<(), SendError> {
        let sample = self.publisher.loan_uninit().map_err(|e| SendError::Loan { service: self.name, detail: format!("{e:?}") })?;
        let sample = sample.write_payload(*value);
        sample.send().map_err(|e| SendError::Send { service: self.name, detail: format!("{e:?}") })?;
        self.notifier.notify().map_err(|e| SendError::Notify { service: self.name, detail: format!("{e:?}") })?;
        Ok(())
    }
}

/// Receives samples of one topic; attach [`Receiver::listener`] to a `WaitSet`.
pub struct Receiver<T: Debug + ZeroCopySend + Copy + 'static> {
    name: &'static str,
    subscriber: Subscriber<ipc::Service, T, ()>,
    listener: Listener<ipc::Service>,
}

impl<T: Debug + ZeroCopySend + Copy + 'static> Receiver<T> {
    pub fn listener(&self) -> &Listener<ipc::Service> {
        &self.listener
    }

    /// True when a sample is buffered; consumes nothing (a polling wait asks this).
    pub fn has_samples(&self) -> bool {
        self.subscriber.has_samples().unwrap_or(false)
    }

    /// Consumes pending notifications and hands every buffered sample, oldest first, to `f`.
    /// Returns the number of samples.
    pub fn drain(&self, mut f: impl FnMut(T)) -> Result<usize, ReceiveError> {
        self.listener.try_wait(|_| {}).map_err(|e| ReceiveError::Listen { service: self.name, detail: format!("{e:?}") })?;
        let mut n = 0;
        while let Some(sample) =
            self.subscriber.receive().map_err(|e| ReceiveError::Receive { service: self.name, detail: format!("{e:?}") })?
        {
            n += 1;
            f(*sample);
        }
        Ok(n)
    }
}

/// A `WaitSet` that reports SIGINT / SIGTERM as a run result.
pub fn waitset() -> Result<WaitSet<ipc::Service>, ServiceError> {
    WaitSetBuilder::new()
        .signal_handling_mode(SignalHandlingMode::HandleTerminationRequests)
        .create::<ipc::Service>()
        .map_err(|e| ServiceError::Port { service: "waitset", port: "waitset", detail: format!("{e:?}") })
}

/// Removes the run's last shared file, iceoryx2's global management segment (a node counter that
/// outlives every node by design).
///
/// # Safety
/// No process of this prefix may be running (the launcher calls it after all its children exited).
pub unsafe fn remove_domain_segment(prefix: &str) -> Result<(), ServiceError> {
    let config = config(prefix)?;
    // SAFETY: the caller guarantees that no process uses this prefix.
    unsafe { iceoryx2::testing::remove_global_mgmt_segment::<ipc::Service>(&config) }
        .map(|_| ())
        .map_err(|e| ServiceError::Open { service: "global management segment", detail: format!("{e:?}") })
}

/// Files of iceoryx2 runs with `prefix` left under `/dev/shm` and the iceoryx2 root path
/// (after a clean shutdown: none).
pub fn leftover_files(prefix: &str) -> Vec<PathBuf> {
    let mut roots = vec![PathBuf::from("/dev/shm")];
    if let Ok(c) = config(prefix) {
        roots.push(PathBuf::from(c.global.root_path().to_string()));
    }
    let mut found = Vec::new();
    let mut stack = roots;
    while let Some(dir) = stack.pop() {
        let Ok(entries) = std::fs::read_dir(&dir) else { continue };
        for e in entries.flatten() {
            let path = e.path();
            if path.is_dir() {
                stack.push(path);
            } else if e.file_name().to_string_lossy().starts_with(prefix) {
                found.push(path);
            }
        }
    }
    found
}
