//! The launcher's recorder of the state service: the flown trajectory as the vehicle's estimator
//! published it, whichever process that is (the estimator stub, the PX4 bridge, a real driver).

use std::collections::BTreeMap;

use interfaces::services::Receiver;
use interfaces::validate::{validate_state, RejectCounters};
use interfaces::{monotonic_ns, StateSample};

use world::model::geometry::Vec3;

/// One published state.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct RecordedState {
    pub sequence: u64,
    pub position: Vec3,
    pub velocity: Vec3,
}

/// A restarted publisher that went back in its own history: it published `to` after `from`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
pub struct Rewind {
    pub from: u64,
    pub to: u64,
}

#[derive(Default)]
pub(crate) struct StateRecorder {
    /// By sequence: a restarted publisher that sends a sequence again replaces it (and the rewind
    /// is listed in `rewinds`).
    states: BTreeMap<u64, RecordedState>,
    /// The newest sequence received, to tell a rewind.
    last: Option<u64>,
    pub rewinds: Vec<Rewind>,
    /// Valid-flag 0 samples (e.g. the bridge with the autopilot lost): not part of the path.
    pub invalid: u64,
    pub rejects: RejectCounters,
}

impl StateRecorder {
    /// Takes every state waiting on `rx` (call on each wake-up of the launcher's WaitSet).
    pub fn drain(&mut self, rx: &Receiver<StateSample>) {
        let _ = rx.drain(|s| match validate_state(&s, monotonic_ns()) {
            Ok(()) if s.valid == 1 => {
                if let Some(last) = self.last.filter(|l| s.sequence <= *l) {
                    self.rewinds.push(Rewind { from: last, to: s.sequence });
                }
                self.last = Some(s.sequence);
                self.states.insert(s.sequence, RecordedState { sequence: s.sequence, position: s.position, velocity: s.velocity });
            }
            Ok(()) => self.invalid += 1,
            Err(r) => self.rejects.record("launcher", "state", r),
        });
    }

    /// The states in sequence order.
    pub fn states(&self) -> Vec<RecordedState> {
        self.states.values().copied().collect()
    }

    #[allow(clippy::len_without_is_empty)]
    pub fn len(&self) -> usize {
        self.states.len()
    }
}
