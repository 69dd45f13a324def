//! The station's command line and its checked settings.

use link::ingest::InboxSettings;
pub use runtime::cli::StationArgs;

/// A flag with a value the station cannot use.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
#[error("--{flag} {value}: {reason}")]
pub struct SettingsError {
    pub flag: &'static str,
    pub value: String,
    pub reason: String,
}

/// The checked settings.
#[derive(Clone, Debug, PartialEq)]
pub struct StationSettings {
    pub args: StationArgs,
    pub inbox: InboxSettings,
    pub duration: Option<std::time::Duration>,
}

impl StationSettings {
    pub fn new(args: StationArgs) -> Result<Self, SettingsError> {
        let bad = |flag, value: String, reason: &str| SettingsError { flag, value, reason: reason.into() };
        if args.bind.parse::<std::net::IpAddr>().is_err() {
            return Err(bad("bind", args.bind.clone(), "expected an IP address"));
        }
        if args.web_port == 0 || args.grpc_port == 0 || args.web_port == args.grpc_port {
            return Err(bad("web-port", format!("{} (--grpc-port {})", args.web_port, args.grpc_port), "two different ports > 0"));
        }
        if args.max_age_ms == 0 {
            return Err(bad("max-age-ms", "0".into(), "must be > 0"));
        }
        if args.memory_limit_mib == 0 {
            return Err(bad("memory-limit-mib", "0".into(), "must be > 0"));
        }
        if let Some(e) = &args.listen {
            link::zenoh_config::check_endpoint(e).map_err(|e| bad("listen", String::new(), &e.to_string()))?;
        }
        if let Some(path) = &args.record {
            if path.extension().and_then(|e| e.to_str()) != Some("rrd") {
                return Err(bad("record", path.display().to_string(), "the file must end in .rrd"));
            }
        }
        let duration = match args.duration_s {
            Some(s) if !(s > 0.0 && s.is_finite()) => return Err(bad("duration-s", s.to_string(), "must be > 0")),
            Some(s) => Some(std::time::Duration::from_secs_f64(s)),
            None => None,
        };
        let inbox = InboxSettings { max_age_ns: args.max_age_ms * 1_000_000, ..InboxSettings::default() };
        Ok(StationSettings { args, inbox, duration })
    }

    /// The page an operator opens: the web viewer, told where the data stream is.
    pub fn viewer_url(&self) -> String {
        let a = &self.args;
        let stream = format!("rerun+http://{}:{}/proxy", a.bind, a.grpc_port);
        let encoded: String = stream
            .bytes()
            .map(|b| if b.is_ascii_alphanumeric() || b"-._~".contains(&b) { (b as char).to_string() } else { format!("%{b:02X}") })
            .collect();
        format!("http://{}:{}/?url={encoded}", a.bind, a.web_port)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_defaults_are_loopback_and_bad_values_name_their_flag() {
        let s = StationSettings::new(StationArgs::default()).unwrap();
        assert_eq!(s.viewer_url(), "http://127.0.0.1:9090/?url=rerun%2Bhttp%3A%2F%2F127.0.0.1%3A9876%2Fproxy");
        assert_eq!(s.inbox.max_age_ns, 2_000_000_000);
        let bad = |a: StationArgs| StationSettings::new(a).unwrap_err().flag;
        assert_eq!(bad(StationArgs { bind: "localhost".into(), ..Default::default() }), "bind");
        assert_eq!(bad(StationArgs { grpc_port: 9090, ..Default::default() }), "web-port");
        assert_eq!(bad(StationArgs { max_age_ms: 0, ..Default::default() }), "max-age-ms");
        assert_eq!(bad(StationArgs { record: Some("out/mission.txt".into()), ..Default::default() }), "record");
        assert_eq!(bad(StationArgs { listen: Some("udp/127.0.0.1:7447".into()), ..Default::default() }), "listen");
        assert_eq!(bad(StationArgs { duration_s: Some(f64::NAN), ..Default::default() }), "duration-s");
    }

    #[test]
    fn the_command_line_round_trips() {
        use clap::Parser as _;
        use runtime::cli::ProcessArgs as _;
        let a = StationArgs {
            zenoh_config: Some("config/zenoh/station.json5".into()),
            listen: Some("tcp/127.0.0.1:7000".into()),
            bind: "127.0.0.2".into(),
            web_port: 1,
            grpc_port: 2,
            record: Some("x.rrd".into()),
            report: Some("r.json".into()),
            max_age_ms: 5,
            memory_limit_mib: 7,
            duration_s: Some(3.5),
        };
        let mut argv = vec!["sar_station".to_string()];
        argv.extend(a.to_argv());
        assert_eq!(StationArgs::parse_from(argv), a);
    }
}
