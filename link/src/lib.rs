//! The off-board link: what leaves a vehicle, and the checks applied to what arrives.
//!
//! A vehicle's `sar_link` process subscribes to an allow-list of its iceoryx2 services and
//! publishes each sample over Zenoh under the vehicle's own prefix, `sar/<vehicle>/<topic>`
//! ([`keys`]). It opens no iceoryx2 publisher and no Zenoh subscriber: nothing from the network
//! can reach a vehicle's command or actuation, by construction. A receiver (the ground station)
//! checks every sample with [`ingest::Inbox`]: the envelope, the size, the age, the order and the
//! sample's own validation (`interfaces::validate`); a failing one is counted and dropped.
//!
//! - [`keys`]: the topics that cross and their key expressions; vehicle ids.
//! - [`wire`]: the bytes on the wire (the `#[repr(C)]` sample as it is, and a 32-byte envelope
//!   carried as the Zenoh attachment).
//! - [`zenoh_config`]: the Zenoh configuration (a shipped file or a built-in loopback one) with
//!   the settings the link insists on (no multicast scouting, no gossip).
//! - [`ingest`]: the receiver's checks and its counters.
//! - [`process`]: the `sar_link` process itself.

pub mod ingest;
pub mod keys;
pub mod process;
pub mod wire;
pub mod zenoh_config;
