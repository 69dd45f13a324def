//! The topics that cross the link (the allow-list) and their Zenoh keys, `sar/<vehicle>/<topic>`.

use interfaces::services;

/// Every key starts with this namespace.
pub const NAMESPACE: &str = "sar";

/// A topic that crosses the link, from the vehicle to the ground. The list is the allow-list:
/// nothing else leaves, and nothing enters.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Topic {
    /// `sar/state` ([`interfaces::StateSample`]): every state.
    State,
    /// `sar/command` ([`interfaces::CommandSample`]): the plan and the planner's tick report
    /// (phase, status, solve time, cuboids visited).
    Plan,
    /// `sar/map` ([`interfaces::MapSample`]): on change, and again every `map_period_ms`.
    Map,
    /// `sar/coverage` ([`interfaces::CoverageSample`]): the search progress per face.
    Coverage,
}

impl Topic {
    pub const ALL: [Topic; 4] = [Topic::State, Topic::Plan, Topic::Map, Topic::Coverage];

    /// The last segment of the key.
    pub fn as_str(self) -> &'static str {
        match self {
            Topic::State => "state",
            Topic::Plan => "plan",
            Topic::Map => "map",
            Topic::Coverage => "coverage",
        }
    }

    /// The on-board iceoryx2 service it comes from.
    pub fn service(self) -> &'static str {
        match self {
            Topic::State => services::STATE,
            Topic::Plan => services::COMMAND,
            Topic::Map => services::MAP,
            Topic::Coverage => services::COVERAGE,
        }
    }

    /// The number carried in the envelope ([`crate::wire::Envelope::topic`]).
    pub fn id(self) -> u32 {
        self as u32 + 1
    }

    pub fn parse(segment: &str) -> Option<Topic> {
        Topic::ALL.into_iter().find(|t| t.as_str() == segment)
    }

    /// `sar/<vehicle>/<topic>`.
    pub fn key(self, vehicle: &VehicleId) -> String {
        format!("{NAMESPACE}/{}/{}", vehicle.as_str(), self.as_str())
    }

    /// `sar/*/<topic>`: the topic of every vehicle (what a station subscribes to).
    pub fn key_all_vehicles(self) -> String {
        format!("{NAMESPACE}/*/{}", self.as_str())
    }
}

/// A vehicle's id: 1 to 32 ASCII letters, digits, `_` or `-` (one Zenoh key segment, and never a
/// wildcard).
#[derive(Clone, Debug, PartialEq, Eq, PartialOrd, Ord, Hash, serde::Serialize)]
pub struct VehicleId(String);

/// A vehicle id that is not one.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
#[error("vehicle id {0:?}: expected 1 to 32 ASCII letters, digits, '_' or '-'")]
pub struct VehicleIdError(pub String);

impl VehicleId {
    pub fn new(id: &str) -> Result<Self, VehicleIdError> {
        if runtime::cli::valid_vehicle_id(id) {
            Ok(VehicleId(id.to_string()))
        } else {
            Err(VehicleIdError(id.to_string()))
        }
    }

    pub fn as_str(&self) -> &str {
        &self.0
    }
}

impl std::fmt::Display for VehicleId {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.0)
    }
}

/// The vehicle and topic of a key `sar/<vehicle>/<topic>`; `None` for any other key.
pub fn parse_key(key: &str) -> Option<(VehicleId, Topic)> {
    let mut parts = key.split('/');
    let (ns, vehicle, topic) = (parts.next()?, parts.next()?, parts.next()?);
    if ns != NAMESPACE || parts.next().is_some() {
        return None;
    }
    Some((VehicleId::new(vehicle).ok()?, Topic::parse(topic)?))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn keys_round_trip_and_foreign_keys_are_refused() {
        let v = VehicleId::new("uav1").unwrap();
        for t in Topic::ALL {
            assert_eq!(parse_key(&t.key(&v)), Some((v.clone(), t)));
        }
        assert_eq!(Topic::Plan.key(&v), "sar/uav1/plan");
        assert_eq!(Topic::State.key_all_vehicles(), "sar/*/state");
        for bad in ["sar/uav1/command", "sar/uav1/actuation", "sar/uav1/state/x", "iox2/uav1/state", "sar/*/state", "sar//state"] {
            assert_eq!(parse_key(bad), None, "{bad}");
        }
    }

    #[test]
    fn vehicle_ids_are_one_plain_segment() {
        assert!(VehicleId::new("uav-2_b").is_ok());
        for bad in ["", "*", "**", "a/b", "uav 1", "é", &"x".repeat(33), "$*"] {
            assert_eq!(VehicleId::new(bad), Err(VehicleIdError(bad.to_string())), "{bad:?}");
        }
    }
}
