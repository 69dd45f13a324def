//! The live page in a real browser: Debian's Chromium, headless, driven by playwright-core
//! (`tests/browser/`, installed by `./sar test` into `target/browser`, its path in
//! `SAR_BROWSER_DIR`).

use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::Duration;

use serde_json::Value;

use super::support::*;
use tests::{repo_root, under_watchdog};

/// Where `./sar test` installed playwright-core; a missing browser fails the test, loudly.
fn browser_dir() -> PathBuf {
    let chromium = Path::new("/usr/bin/chromium");
    assert!(
        chromium.exists(),
        "BROWSER TEST CANNOT RUN: /usr/bin/chromium is missing (Debian's chromium package); ./sar test installs it with apt-get"
    );
    let dir = std::env::var_os("SAR_BROWSER_DIR").map(PathBuf::from).unwrap_or_else(|| repo_root().join("target/browser"));
    assert!(
        dir.join("node_modules/playwright-core").exists(),
        "BROWSER TEST CANNOT RUN: playwright-core is not installed in {} (./sar test installs it, pinned, from tests/browser/package.json)",
        dir.display()
    );
    dir
}

/// The viewer's screenshot and the colour counts of `view_check.mjs`.
fn look(dir: &Path, url: &str, png: &Path, wait_ms: u64) -> Value {
    let browser = browser_dir();
    let script = browser.join("view_check.mjs");
    std::fs::copy(repo_root().join("tests/browser/view_check.mjs"), &script).expect("copy the page script");
    let out = Command::new("node")
        .current_dir(&browser)
        .arg(&script)
        .arg(url)
        .arg(png)
        .arg(wait_ms.to_string())
        .env("TMPDIR", dir)
        .output()
        .expect("node runs (./sar test installs Node.js when it is missing)");
    assert!(
        out.status.success(),
        "the browser script failed: {}\n{}",
        String::from_utf8_lossy(&out.stderr),
        String::from_utf8_lossy(&out.stdout)
    );
    let line = String::from_utf8_lossy(&out.stdout).lines().last().unwrap_or_default().to_string();
    serde_json::from_str(&line).unwrap_or_else(|e| panic!("{e}: {line}"))
}

fn n(v: &Value, k: &str) -> u64 {
    v[k].as_u64().unwrap_or(0)
}

/// During a mission, the live page draws the vehicle, the map's boxes and the coverage: the
/// screenshot holds many more pixels of their colours than the empty viewer's, and no request of
/// the page left for a host off the loopback. `SAR_UPDATE_SCREENSHOT=1` keeps the screenshot as
/// docs/station-live.png.
#[test]
fn chromium_shows_the_vehicle_the_boxes_and_the_coverage_live() {
    let dir = Dir::new("browser");
    let station = Station::start(&dir.0, "a", None, &[]);
    let empty = look(&dir.0, &station.url, &dir.0.join("empty.png"), 8000);
    let prefix = format!("sartest_browser_{}_", std::process::id());
    let mut launch = start_launch(
        &dir.0,
        "a",
        &prefix,
        "scenarios/paper-fig5.toml",
        &["--tick-ms", "200", "--max-steps", "200", "--link", "zenoh", "--link-connect", &station.endpoint],
    );
    let pgid = launch.id() as i32;
    let (live, report) = under_watchdog(pgid, Duration::from_secs(240), "the mission under the browser", || {
        let r = station.wait_report(Duration::from_secs(120), |r| u(r, &["vehicles", "uav1", "cuboids_visited"]) >= 3);
        let png = dir.0.join("live.png");
        let live = look(&dir.0, &station.url, &png, 12000);
        if std::env::var_os("SAR_UPDATE_SCREENSHOT").is_some() {
            std::fs::copy(&png, repo_root().join("docs/station-live.png")).expect("keep the screenshot");
        }
        // SAFETY: kill(2) on this test's launch (its process group): the mission is not the point.
        unsafe { libc::kill(-pgid, libc::SIGINT) };
        let _ = launch.wait();
        (live, r)
    });
    assert!(u(&report, &["vehicles", "uav1", "cuboids_visited"]) >= 3, "the mission searched before the look: {report}");
    for (what, key, margin) in [
        ("the vehicle and its trail", "vehicle_blue", 20),
        ("the object's box", "object_orange", 50),
        ("the faces' coverage", "coverage", 500),
    ] {
        assert!(n(&live, key) > n(&empty, key) + margin, "{what} is not drawn: {key} live {live} vs empty {empty}");
    }
    // The stock viewer asks rerun's servers and a font service; the station's page makes the
    // browser refuse every such request before it leaves (its content policy).
    for v in [&empty, &live] {
        let requests = v["off_loopback_requests"].as_array().expect("a list");
        let left: Vec<&Value> = requests.iter().filter(|r| r["outcome"] != "refused by the content policy").collect();
        assert!(left.is_empty(), "the page reached a host off the loopback: {left:?}");
    }
}
