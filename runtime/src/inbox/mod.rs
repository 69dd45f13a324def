//! [`Inbox`]: one way to read a process's inputs. One inbox per subscription owns the iceoryx2
//! subscriber and listener of its [`Topic`] and, for every sample taken from it, does what each
//! process's loop used to do by hand:
//!
//! 1. validation (the sample type's own, `interfaces::validate`, through [`Sample`]);
//! 2. the sequence check ([`Sequencing`]: a duplicate or an older sample replayed is rejected,
//!    a restarted publisher is recognised, logged and counted);
//! 3. the reject counters (per reason, logged rate-limited as `[process] rejected state sample: ...`);
//! 4. the latency (receive - publication) in the fixed-size [`Histogram`];
//! 5. liveness ([`InputWatch`]: an accepted sample is a sign of life, a silence longer than
//!    [`InboxSettings::outage_after_ns`] is an outage, logged and counted).
//!
//! Only accepted samples reach the loop, as a [`Delivery`]. The inbox attaches its listener to
//! the loop's `WaitSet` ([`Inbox::attach`], or with a deadline: [`Inbox::attach_with_deadline`],
//! iceoryx2's health-monitoring pattern), and at exit hands the report its counters and summaries.
//!
//! The inbox's methods take `&self` (its books are in a `RefCell`, never borrowed while the
//! loop's handler runs), so that the `WaitSet` guard, which borrows the listener, can live as long
//! as the loop that receives.

mod settings;
mod topic;

#[cfg(test)]
mod tests;

pub use settings::{InboxSettings, InboxSettingsError, Sequencing};
pub use topic::{Sample, Topic};

use std::cell::RefCell;
use std::time::Duration;

use iceoryx2::prelude::{ipc, Node, WaitSet};
use iceoryx2::waitset::{WaitSetAttachmentError, WaitSetGuard};
use interfaces::monotonic_ns;
use interfaces::services::{ReceiveError, Receiver, ServiceError};
use interfaces::validate::{RejectCounters, SequenceCheck};

use crate::liveness::InputWatch;
use crate::run_report::{add_rejections, Histogram, LatencySummary, Rejections};

/// An accepted sample, as the inbox hands it to the loop.
#[derive(Clone, Copy, Debug)]
pub struct Delivery<T> {
    pub sample: T,
    /// `CLOCK_MONOTONIC` time it was taken from the subscriber [ns].
    pub received_ns: u64,
    /// `received_ns` - its publication time [us]; already in the inbox's latency histogram.
    pub latency_us: f64,
    /// Its publisher restarted (its sequence began again) with this sample; already logged and
    /// counted ([`Inbox::publisher_restarts`]).
    pub restarted: bool,
}

/// Why an inbox could not be opened.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
pub enum InboxOpenError {
    /// The settings do not fit the topic.
    #[error(transparent)]
    Settings(#[from] InboxSettingsError),
    /// The topic's services or the subscriber and listener could not be created.
    #[error(transparent)]
    Service(#[from] ServiceError),
}

/// Why an inbox could not be attached to a `WaitSet`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, thiserror::Error)]
#[error("{topic}: cannot attach to the WaitSet: {cause:?}")]
pub struct InboxAttachError {
    pub topic: Topic,
    pub cause: WaitSetAttachmentError,
}

/// The accounting of one inbox.
#[derive(Debug)]
struct Books {
    sequence: SequenceCheck,
    rejects: RejectCounters,
    latency: Histogram,
    liveness: Option<InputWatch>,
}

/// One subscription of a process (see the module documentation).
pub struct Inbox<T: Sample> {
    process: &'static str,
    settings: InboxSettings,
    receiver: Receiver<T>,
    books: RefCell<Books>,
}

impl<T: Sample> Inbox<T> {
    /// Opens `T`'s topic on `node` and creates its subscriber and listener (now: a publisher that
    /// waits for its subscribers sees this one from here on). `process` names the log lines.
    pub fn open(node: &Node<ipc::Service>, process: &'static str, settings: InboxSettings) -> Result<Self, InboxOpenError> {
        settings.check::<T>()?;
        let receiver = T::open(node)?.receiver()?;
        let liveness = settings.outage_after_ns.map(|ns| InputWatch::new(process, T::TOPIC.as_str(), ns));
        let books = Books { sequence: SequenceCheck::default(), rejects: RejectCounters::default(), latency: Histogram::new(), liveness };
        Ok(Inbox { process, settings, receiver, books: RefCell::new(books) })
    }

    pub fn topic(&self) -> Topic {
        T::TOPIC
    }

    /// Attaches the listener to `waitset`: a sample's notification wakes it. Keep the guard while
    /// waiting.
    pub fn attach<'w>(&'w self, waitset: &'w WaitSet<ipc::Service>) -> Result<WaitSetGuard<'w, 'w, ipc::Service>, InboxAttachError> {
        waitset.attach_notification(self.receiver.listener()).map_err(|cause| InboxAttachError { topic: T::TOPIC, cause })
    }

    /// Attaches the listener with a deadline: the `WaitSet` also wakes when no notification came
    /// for `deadline` (`WaitSetAttachmentId::has_missed_deadline` with the returned guard tells).
    pub fn attach_with_deadline<'w>(
        &'w self,
        waitset: &'w WaitSet<ipc::Service>,
        deadline: Duration,
    ) -> Result<WaitSetGuard<'w, 'w, ipc::Service>, InboxAttachError> {
        waitset.attach_deadline(self.receiver.listener(), deadline).map_err(|cause| InboxAttachError { topic: T::TOPIC, cause })
    }

    /// True when a sample is buffered; consumes nothing (a polling wait asks this).
    pub fn has_samples(&self) -> bool {
        self.receiver.has_samples()
    }

    /// Takes every pending sample, oldest first, and hands each accepted one to `on_sample`
    /// (rejected ones are counted and logged). Consumes the pending notifications. Returns the
    /// number of samples accepted.
    pub fn receive(&self, mut on_sample: impl FnMut(Delivery<T>)) -> Result<usize, ReceiveError> {
        let mut accepted = 0;
        self.receiver.drain(|sample| {
            if let Some(delivery) = self.accept(sample, monotonic_ns()) {
                accepted += 1;
                on_sample(delivery);
            }
        })?;
        Ok(accepted)
    }

    /// Takes and drops every pending sample without looking at it (before the process's clock
    /// starts). Returns how many there were.
    pub fn discard(&self) -> Result<usize, ReceiveError> {
        self.receiver.drain(|_| {})
    }

    /// Checks one sample received at `now_ns` and does the books; `Some` when it is accepted.
    fn accept(&self, sample: T, now_ns: u64) -> Option<Delivery<T>> {
        let mut books = self.books.borrow_mut();
        let books = &mut *books;
        let checked = sample.validate(now_ns).and_then(|()| match (self.settings.sequencing, sample.sequence()) {
            (Sequencing::Increasing, Some(sequence)) => books.sequence.accept_stamped(sequence, sample.published_ns()),
            _ => Ok(false),
        });
        let restarted = match checked {
            Ok(restarted) => restarted,
            Err(reason) => {
                books.rejects.record(self.process, T::TOPIC.as_str(), reason);
                return None;
            }
        };
        if restarted {
            eprintln!("[{}] the {} publisher restarted (sequence {})", self.process, T::TOPIC, sample.sequence().unwrap_or(0));
        }
        if let Some(watch) = books.liveness.as_mut() {
            watch.seen(now_ns);
        }
        let latency_us = now_ns.saturating_sub(sample.published_ns()) as f64 * 1e-3;
        books.latency.record(latency_us);
        Some(Delivery { sample, received_ns: now_ns, latency_us, restarted })
    }

    /// Declares an outage when the input has been silent too long; true while it lasts (false
    /// when the inbox is not watched, see [`InboxSettings::outage_after_ns`]).
    pub fn check_liveness(&self, now_ns: u64) -> bool {
        self.books.borrow_mut().liveness.as_mut().is_some_and(|w| w.check(now_ns))
    }

    /// True while an outage is declared.
    pub fn is_silent(&self) -> bool {
        self.books.borrow().liveness.as_ref().is_some_and(InputWatch::is_silent)
    }

    /// How long a wait may last before [`Self::check_liveness`] could declare an outage
    /// ([`InputWatch::time_to_check`]; one second when the inbox is not watched).
    pub fn time_to_check(&self, now_ns: u64) -> Duration {
        self.books.borrow().liveness.as_ref().map_or(Duration::from_secs(1), |w| w.time_to_check(now_ns))
    }

    /// Outages so far.
    pub fn outages(&self) -> u64 {
        self.books.borrow().liveness.as_ref().map_or(0, |w| w.outages)
    }

    /// The longest outage that ended [ms].
    pub fn longest_outage_ms(&self) -> f64 {
        self.books.borrow().liveness.as_ref().map_or(0.0, |w| w.longest_outage_ms)
    }

    /// Restarts of the publisher seen.
    pub fn publisher_restarts(&self) -> u64 {
        self.books.borrow().sequence.restarts()
    }

    /// Rejections so far, per reason.
    pub fn rejects(&self) -> RejectCounters {
        self.books.borrow().rejects
    }

    /// The accepted samples' latencies [us].
    pub fn latency(&self) -> LatencySummary {
        self.books.borrow().latency.summary()
    }

    /// Adds the rejections to a report's table, under the topic's name.
    pub fn add_rejections_to(&self, out: &mut Rejections) {
        add_rejections(out, T::TOPIC.as_str(), &self.books.borrow().rejects);
    }
}
