//! What the station tests share: a station process on free loopback ports, its report, the
//! sockets a process holds, and a launch with the link.

use std::io::{BufRead, BufReader};
use std::os::unix::process::CommandExt;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

use serde_json::Value;
use tests::{bin_dir, repo_root};

pub fn free_port() -> u16 {
    std::net::TcpListener::bind("127.0.0.1:0").expect("a free port").local_addr().expect("its address").port()
}

/// A unique directory per test (removed at the end).
pub struct Dir(pub PathBuf);

impl Dir {
    pub fn new(name: &str) -> Self {
        let d = std::env::temp_dir().join(format!("sar-station-test-{name}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&d);
        std::fs::create_dir_all(&d).expect("test directory");
        Dir(d)
    }
}

impl Drop for Dir {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}

/// A running `sar_station` on loopback.
pub struct Station {
    pub child: Child,
    pub endpoint: String,
    pub report: PathBuf,
    pub url: String,
}

impl Station {
    /// Starts the station listening on `endpoint` (a free port if `None`), with `extra` flags, and
    /// waits for it to print the viewer's URL.
    pub fn start(dir: &Path, tag: &str, endpoint: Option<String>, extra: &[&str]) -> Station {
        let endpoint = endpoint.unwrap_or_else(|| format!("tcp/127.0.0.1:{}", free_port()));
        let (web_port, grpc_port) = (free_port(), free_port());
        let report = dir.join(format!("station-{tag}.json"));
        let log = std::fs::File::create(dir.join(format!("station-{tag}.log"))).expect("station log");
        let mut child = Command::new(bin_dir().join("sar_station"))
            .current_dir(repo_root())
            .args(["--listen", &endpoint, "--web-port", &web_port.to_string(), "--grpc-port", &grpc_port.to_string()])
            .arg("--report")
            .arg(&report)
            .args(extra)
            .stdout(Stdio::piped())
            .stderr(log)
            .process_group(0)
            .spawn()
            .expect("start sar_station");
        let stdout = child.stdout.take().expect("stdout");
        let (tx, rx) = std::sync::mpsc::channel();
        std::thread::spawn(move || {
            for line in BufReader::new(stdout).lines().map_while(Result::ok) {
                if let Some(url) = line.strip_prefix("viewer: ") {
                    let _ = tx.send(url.to_string());
                }
            }
        });
        let url = rx.recv_timeout(Duration::from_secs(60)).unwrap_or_else(|_| {
            let log = std::fs::read_to_string(dir.join(format!("station-{tag}.log"))).unwrap_or_default();
            panic!("the station printed no viewer URL within 60 s:\n{log}")
        });
        Station { child, endpoint, report, url }
    }

    pub fn pid(&self) -> i32 {
        self.child.id() as i32
    }

    /// SIGTERM, then the exit (its report is final after it).
    pub fn stop(&mut self) {
        // SAFETY: kill(2) on the child this fixture started and has not reaped.
        unsafe { libc::kill(self.pid(), libc::SIGTERM) };
        let t0 = Instant::now();
        while t0.elapsed() < Duration::from_secs(10) {
            if let Ok(Some(_)) = self.child.try_wait() {
                return;
            }
            std::thread::sleep(Duration::from_millis(20));
        }
        let _ = self.child.kill();
        let _ = self.child.wait();
        panic!("the station did not stop on SIGTERM within 10 s");
    }

    pub fn kill(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }

    pub fn report(&self) -> Value {
        let text = std::fs::read_to_string(&self.report).unwrap_or_else(|e| panic!("{}: {e}", self.report.display()));
        serde_json::from_str(&text).expect("station report JSON")
    }

    /// Waits up to `limit` for the report to satisfy `ok`; the last report read.
    pub fn wait_report(&self, limit: Duration, ok: impl Fn(&Value) -> bool) -> Value {
        let t0 = Instant::now();
        loop {
            let r = std::fs::read_to_string(&self.report).ok().and_then(|t| serde_json::from_str::<Value>(&t).ok());
            match r {
                Some(r) if ok(&r) => return r,
                Some(r) if t0.elapsed() > limit => return r,
                None if t0.elapsed() > limit => return Value::Null,
                _ => std::thread::sleep(Duration::from_millis(200)),
            }
        }
    }
}

impl Drop for Station {
    fn drop(&mut self) {
        if let Ok(None) = self.child.try_wait() {
            self.kill();
        }
    }
}

pub fn u(v: &Value, path: &[&str]) -> u64 {
    path.iter().fold(v, |x, p| &x[*p]).as_u64().unwrap_or(0)
}

/// One socket of a process: protocol, local and remote address as the kernel lists them.
#[derive(Clone, Debug, PartialEq, Eq, PartialOrd, Ord)]
pub struct Socket {
    pub proto: &'static str,
    pub local: String,
    pub remote: String,
}

fn hex_addr(text: &str) -> Option<(std::net::IpAddr, u16)> {
    let (ip, port) = text.split_once(':')?;
    let port = u16::from_str_radix(port, 16).ok()?;
    let bytes: Vec<u8> = (0..ip.len() / 2).map(|i| u8::from_str_radix(&ip[2 * i..2 * i + 2], 16).ok()).collect::<Option<_>>()?;
    // /proc/net prints each 32-bit word in the host's (little-endian) order.
    let words: Vec<u8> = bytes.chunks(4).flat_map(|w| w.iter().rev().copied().collect::<Vec<_>>()).collect();
    let ip = match words.len() {
        4 => std::net::IpAddr::from(<[u8; 4]>::try_from(words).ok()?),
        16 => std::net::IpAddr::from(<[u8; 16]>::try_from(words).ok()?),
        _ => return None,
    };
    Some((ip, port))
}

/// The TCP and UDP sockets `pid` holds (by the socket inodes of its file descriptors).
pub fn sockets_of(pid: i32) -> Vec<Socket> {
    let mut inodes = std::collections::BTreeSet::new();
    if let Ok(fds) = std::fs::read_dir(format!("/proc/{pid}/fd")) {
        for fd in fds.flatten() {
            if let Ok(target) = std::fs::read_link(fd.path()) {
                let t = target.to_string_lossy();
                if let Some(inode) = t.strip_prefix("socket:[").and_then(|r| r.strip_suffix(']')) {
                    inodes.insert(inode.to_string());
                }
            }
        }
    }
    let mut found = Vec::new();
    for proto in ["tcp", "tcp6", "udp", "udp6"] {
        let Ok(table) = std::fs::read_to_string(format!("/proc/{pid}/net/{proto}")) else { continue };
        for line in table.lines().skip(1) {
            let cols: Vec<&str> = line.split_whitespace().collect();
            if cols.len() > 9 && inodes.contains(cols[9]) {
                let show = |c: &str| hex_addr(c).map_or(c.to_string(), |(ip, port)| format!("{ip}:{port}"));
                found.push(Socket { proto, local: show(cols[1]), remote: show(cols[2]) });
            }
        }
    }
    found
}

/// A socket address that stays on the machine: loopback, or unspecified (unconnected) with port 0
/// for the remote end.
pub fn on_loopback(s: &Socket) -> bool {
    let addr = |a: &str| a.rsplit_once(':').and_then(|(ip, port)| Some((ip.parse::<std::net::IpAddr>().ok()?, port.parse::<u16>().ok()?)));
    let local_ok = addr(&s.local).is_some_and(|(ip, _)| ip.is_loopback() || ip.to_string() == "::ffff:127.0.0.1");
    let remote_ok = addr(&s.remote)
        .is_some_and(|(ip, port)| ip.is_loopback() || ip.to_string() == "::ffff:127.0.0.1" || (ip.is_unspecified() && port == 0));
    local_ok && remote_ok
}

/// The pid of the `sar_link` of a run (by its iceoryx2 prefix on its command line).
pub fn link_pid(prefix: &str) -> Option<i32> {
    for entry in std::fs::read_dir("/proc").ok()?.flatten() {
        let Ok(pid) = entry.file_name().to_string_lossy().parse::<i32>() else { continue };
        let Ok(cmdline) = std::fs::read(format!("/proc/{pid}/cmdline")) else { continue };
        let args: Vec<String> = cmdline.split(|b| *b == 0).map(|a| String::from_utf8_lossy(a).into_owned()).collect();
        if args.first().is_some_and(|a| a.ends_with("/sar_link")) && args.iter().any(|a| a == prefix) {
            return Some(pid);
        }
    }
    None
}

/// `planner launch` started in its own process group (logs to `dir/launch-<tag>.log`).
pub fn start_launch(dir: &Path, tag: &str, prefix: &str, scenario: &str, extra: &[&str]) -> Child {
    let out = dir.join(format!("run-{tag}"));
    let log = std::fs::File::create(dir.join(format!("launch-{tag}.log"))).expect("launch log");
    Command::new(bin_dir().join("planner"))
        .current_dir(repo_root())
        .args(["launch", scenario, "--prefix", prefix, "--quiet", "--timeout-s", "150"])
        .arg("--out")
        .arg(&out)
        .arg("--summary-json")
        .arg(out.join("summary.json"))
        .args(extra)
        .stdout(Stdio::null())
        .stderr(log)
        .process_group(0)
        .spawn()
        .expect("start planner launch")
}

/// The summary of a finished launch (`tag` as given to [`start_launch`]).
pub fn summary(dir: &Path, tag: &str) -> Value {
    let path = dir.join(format!("run-{tag}/summary.json"));
    let text = std::fs::read_to_string(&path).unwrap_or_else(|e| {
        let log = std::fs::read_to_string(dir.join(format!("launch-{tag}.log"))).unwrap_or_default();
        panic!("{}: {e}\n{log}", path.display())
    });
    serde_json::from_str(&text).expect("summary JSON")
}
