//! [`InboxSettings`]: what an inbox checks beyond the sample's own validation.

use super::{Sample, Topic};

/// How an inbox checks the publisher's sequence.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Sequencing {
    /// A sequence that does not increase (a duplicate, or an older sample replayed) is rejected
    /// as `out_of_order`; a lower sequence with a newer timestamp is a restarted publisher,
    /// accepted, logged and counted (`interfaces::validate::SequenceCheck::accept_stamped`).
    #[default]
    Increasing,
    /// Any sequence (the map: a restarted mapper sends its versions again, and the receivers
    /// decide per version).
    Unchecked,
}

/// Settings of one [`super::Inbox`]; every field has a default, checked once by [`Self::check`].
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct InboxSettings {
    /// How the sequence is checked (default [`Sequencing::Increasing`]).
    pub sequencing: Sequencing,
    /// Silence longer than this after an accepted sample is an outage, logged and counted
    /// (`runtime::liveness::InputWatch`) [ns]; `None` (the default): not watched.
    pub outage_after_ns: Option<u64>,
}

/// Settings an inbox of that topic cannot work with.
#[derive(Clone, Copy, Debug, PartialEq, Eq, thiserror::Error)]
pub enum InboxSettingsError {
    /// [`Sequencing::Increasing`] for a sample without a sequence (the vehicle's limits).
    #[error("{topic}: its samples carry no sequence to check (use Sequencing::Unchecked)")]
    NoSequence { topic: Topic },
    /// An outage after 0 ns: every wait would declare one.
    #[error("{topic}: the outage time must be > 0")]
    ZeroOutage { topic: Topic },
}

impl InboxSettings {
    /// Watched for outages after `outage_after_ns` of silence, sequence checked.
    pub fn watched(outage_after_ns: u64) -> Self {
        InboxSettings { outage_after_ns: Some(outage_after_ns), ..Default::default() }
    }

    /// Neither sequence checked nor watched: validation, rejections and latency only.
    pub fn unsequenced() -> Self {
        InboxSettings { sequencing: Sequencing::Unchecked, outage_after_ns: None }
    }

    /// The settings for an inbox of `T`'s topic.
    pub fn check<T: Sample>(&self) -> Result<(), InboxSettingsError> {
        let topic = T::TOPIC;
        if self.sequencing == Sequencing::Increasing && !T::SEQUENCED {
            return Err(InboxSettingsError::NoSequence { topic });
        }
        if self.outage_after_ns == Some(0) {
            return Err(InboxSettingsError::ZeroOutage { topic });
        }
        Ok(())
    }
}
