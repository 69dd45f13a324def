//! The Zenoh configuration of a link or a station: a shipped file (`config/zenoh/*.json5`) or a
//! built-in loopback one, then the settings neither may run without.

use std::path::{Path, PathBuf};

/// The station's endpoint in the built-in configurations (loopback, Zenoh's usual port).
pub const DEFAULT_ENDPOINT: &str = "tcp/127.0.0.1:7447";

/// Which side of the link a configuration is for.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Role {
    /// A vehicle's link: a peer that connects to the station and listens on nothing.
    Vehicle,
    /// The ground station: a router that listens for the vehicles and connects to nothing.
    Station,
}

/// A configuration that cannot be used.
#[derive(Debug, thiserror::Error)]
pub enum ConfigError {
    #[error("{file}: cannot read the Zenoh configuration: {detail}")]
    File { file: PathBuf, detail: String },
    #[error("{file}: {key}: {detail}")]
    Key { file: String, key: String, detail: String },
    #[error("endpoint {0:?}: expected tcp/HOST:PORT (or tls/HOST:PORT with a TLS-enabled build)")]
    Endpoint(String),
}

/// The configuration for `role`: `file` if given (relative paths inside it, such as the
/// credentials' `dictionary_file`, are taken relative to the file), else the built-in one; then
/// `endpoint` (if given) as the only one, and always: no multicast scouting (it would send packets
/// off the machine) and no gossip (the station is the one rendezvous).
pub fn load(role: Role, file: Option<&Path>, endpoint: Option<&str>) -> Result<zenoh::Config, ConfigError> {
    let name = file.map_or_else(|| "built-in configuration".to_string(), |f| f.display().to_string());
    let mut config = match file {
        Some(f) => zenoh::Config::from_file(f).map_err(|e| ConfigError::File { file: f.to_path_buf(), detail: e.to_string() })?,
        None => zenoh::Config::default(),
    };
    let set = |config: &mut zenoh::Config, key: &str, value: &str| {
        config.insert_json5(key, value).map_err(|e| ConfigError::Key { file: name.clone(), key: key.into(), detail: e.to_string() })
    };
    let endpoint = match (endpoint, file) {
        (Some(e), _) => Some(e.to_string()),
        (None, None) => Some(DEFAULT_ENDPOINT.to_string()),
        (None, Some(_)) => None,
    };
    if let Some(e) = &endpoint {
        check_endpoint(e)?;
    }
    let list = |e: &Option<String>| e.as_ref().map(|e| format!("[{}]", serde_json::Value::String(e.clone())));
    match role {
        Role::Vehicle => {
            set(&mut config, "mode", "\"peer\"")?;
            set(&mut config, "listen/endpoints", "[]")?;
            if let Some(l) = list(&endpoint) {
                set(&mut config, "connect/endpoints", &l)?;
            }
            // The vehicle flies whether or not the station is there: open without it, and keep
            // trying to reach it.
            set(&mut config, "connect/timeout_ms", "0")?;
            set(&mut config, "connect/exit_on_failure", "false")?;
            set(&mut config, "connect/retry", "{ period_init_ms: 250, period_max_ms: 1000, period_increase_factor: 2 }")?;
        }
        Role::Station => {
            set(&mut config, "mode", "\"router\"")?;
            set(&mut config, "connect/endpoints", "[]")?;
            if let Some(l) = list(&endpoint) {
                set(&mut config, "listen/endpoints", &l)?;
            }
        }
    }
    set(&mut config, "scouting/multicast/enabled", "false")?;
    set(&mut config, "scouting/gossip/enabled", "false")?;
    if let Some(dir) = file.and_then(Path::parent) {
        let key = "transport/auth/usrpwd/dictionary_file";
        if let Ok(serde_json::Value::String(p)) = config.get_json(key).map(|j| serde_json::from_str(&j).unwrap_or_default()) {
            if Path::new(&p).is_relative() {
                let abs = dir.join(&p);
                set(&mut config, key, &serde_json::Value::String(abs.display().to_string()).to_string())?;
            }
        }
    }
    Ok(config)
}

/// `tcp/HOST:PORT` or `tls/HOST:PORT`.
pub fn check_endpoint(e: &str) -> Result<(), ConfigError> {
    let rest = e.strip_prefix("tcp/").or_else(|| e.strip_prefix("tls/")).ok_or_else(|| ConfigError::Endpoint(e.into()))?;
    let (host, port) = rest.rsplit_once(':').ok_or_else(|| ConfigError::Endpoint(e.into()))?;
    if host.is_empty() || port.parse::<u16>().is_err() {
        return Err(ConfigError::Endpoint(e.into()));
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_built_in_configurations_are_loopback_without_scouting() {
        let v = load(Role::Vehicle, None, None).unwrap();
        assert_eq!(v.get_json("connect/endpoints").unwrap(), "[\"tcp/127.0.0.1:7447\"]");
        assert_eq!(v.get_json("listen/endpoints").unwrap(), "[]");
        assert_eq!(v.get_json("scouting/multicast/enabled").unwrap(), "false");
        assert_eq!(v.get_json("scouting/gossip/enabled").unwrap(), "false");
        let s = load(Role::Station, None, Some("tcp/127.0.0.1:17001")).unwrap();
        assert_eq!(s.get_json("listen/endpoints").unwrap(), "[\"tcp/127.0.0.1:17001\"]");
        assert_eq!(s.get_json("mode").unwrap(), "\"router\"");
    }

    #[test]
    fn bad_endpoints_and_files_are_named() {
        for bad in ["udp/127.0.0.1:1", "tcp/127.0.0.1", "tcp/:80", "tcp/127.0.0.1:x", "127.0.0.1:7447"] {
            assert!(matches!(check_endpoint(bad), Err(ConfigError::Endpoint(_))), "{bad}");
        }
        let e = load(Role::Vehicle, Some(Path::new("/nonexistent/vehicle.json5")), None).unwrap_err();
        assert!(e.to_string().starts_with("/nonexistent/vehicle.json5: "), "{e}");
    }
}
