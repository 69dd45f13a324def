//! The inbox against real iceoryx2 services: each test has a prefix of its own (runs and tests
//! with different prefixes never see each other), removes its files when it ends, and is aborted
//! by a watchdog should it hang.

use std::sync::mpsc;
use std::time::Duration;

use iceoryx2::prelude::{ipc, CallbackProgression, Node};
use interfaces::services::{self, Sender};
use interfaces::validate::RejectReason;
use interfaces::{monotonic_ns, CommandSample, MapSample, StateSample, VehicleLimitsSample, LAYOUT_VERSION};

use super::*;

const MS: u64 = 1_000_000;

/// A node on a prefix of the test's own; the prefix's files are removed on drop, and the process
/// is aborted if the test has not ended within a minute.
struct Fixture {
    // Field order = drop order: the node before the prefix's last file is removed.
    node: Option<Node<ipc::Service>>,
    prefix: String,
    watchdog: Option<mpsc::Sender<()>>,
}

impl Fixture {
    fn new(test: &str) -> Self {
        let prefix = format!("inboxtest_{}_{test}_", std::process::id());
        let node = services::create_node("inbox_test", &prefix).expect("node");
        let (done, wait) = mpsc::channel::<()>();
        let name = test.to_string();
        std::thread::spawn(move || {
            if let Err(mpsc::RecvTimeoutError::Timeout) = wait.recv_timeout(Duration::from_secs(60)) {
                eprintln!("inbox test {name} hung: aborting");
                std::process::abort();
            }
        });
        Fixture { node: Some(node), prefix, watchdog: Some(done) }
    }

    fn node(&self) -> &Node<ipc::Service> {
        self.node.as_ref().expect("node")
    }

    fn sender<T: Sample>(&self) -> Sender<T> {
        T::open(self.node()).expect("topic").sender().expect("sender")
    }
}

impl Drop for Fixture {
    fn drop(&mut self) {
        self.node.take();
        // SAFETY: only this test uses its prefix, and its node is dropped.
        let _ = unsafe { services::remove_domain_segment(&self.prefix) };
        if let Some(done) = self.watchdog.take() {
            let _ = done.send(());
        }
    }
}

fn state(sequence: u64, monotonic_ns: u64) -> StateSample {
    StateSample {
        layout_version: LAYOUT_VERSION,
        valid: 1,
        sequence,
        monotonic_ns,
        sim_time_s: sequence as f64,
        position: [1.0, 2.0, 3.0],
        velocity: [0.0; 3],
        position_sigma_m: 0.0,
    }
}

/// What is pending now: the accepted samples, in order.
fn receive_all<T: Sample>(inbox: &Inbox<T>) -> Vec<Delivery<T>> {
    let mut got = Vec::new();
    inbox.receive(|d| got.push(d)).expect("receive");
    got
}

#[test]
fn duplicate_stale_and_malformed_samples_are_counted_and_dropped() {
    let f = Fixture::new("rejects");
    let inbox = Inbox::<StateSample>::open(f.node(), "test", InboxSettings::default()).unwrap();
    let tx = f.sender::<StateSample>();
    let t = monotonic_ns() - 100 * MS;
    tx.send(&state(5, t)).unwrap();
    tx.send(&state(5, t + MS)).unwrap(); // a duplicate
    tx.send(&state(3, t - MS)).unwrap(); // stale: an older sample replayed
    let mut nan = state(6, t + 2 * MS);
    nan.position[1] = f64::NAN;
    tx.send(&nan).unwrap(); // malformed
    tx.send(&StateSample { layout_version: 1, ..state(7, t + 3 * MS) }).unwrap(); // an older layout
    tx.send(&state(8, 0)).unwrap(); // no timestamp
    tx.send(&state(9, t + 4 * MS)).unwrap();
    let got = receive_all(&inbox);
    assert_eq!(got.iter().map(|d| d.sample.sequence).collect::<Vec<_>>(), [5, 9], "only the good ones reach the loop");
    assert!(got.iter().all(|d| !d.restarted));
    let r = inbox.rejects();
    assert_eq!(r.count(RejectReason::OutOfOrder), 2, "the duplicate and the stale one");
    assert_eq!(r.count(RejectReason::NonFinite), 1);
    assert_eq!(r.count(RejectReason::LayoutVersion), 1);
    assert_eq!(r.count(RejectReason::Timestamp), 1);
    assert_eq!(r.total(), 5);
    // The report's table, under the topic's name and the reasons' names.
    let mut table = Rejections::new();
    inbox.add_rejections_to(&mut table);
    assert_eq!(table["state"]["out_of_order"], 2);
    assert_eq!(table["state"]["non_finite"], 1);
    assert_eq!(table["state"]["layout_version"], 1);
    assert_eq!(table["state"]["timestamp"], 1);
    assert_eq!(inbox.latency().count, 2, "rejected samples are not in the latency histogram");
}

#[test]
fn an_out_of_order_sample_is_dropped_but_a_restarted_publisher_is_followed() {
    let f = Fixture::new("restart");
    let inbox = Inbox::<CommandSample>::open(f.node(), "test", InboxSettings::default()).unwrap();
    let tx = f.sender::<CommandSample>();
    let t = monotonic_ns() - 100 * MS;
    let command = |sequence: u64, at: u64| CommandSample { sequence, monotonic_ns: at, state_monotonic_ns: at, ..Default::default() };
    tx.send(&command(40, t)).unwrap();
    tx.send(&command(41, t + MS)).unwrap();
    tx.send(&command(39, t + MS / 2)).unwrap(); // out of order: older than the last one accepted
    tx.send(&command(1, t + 10 * MS)).unwrap(); // a restart: a lower sequence, newer
    tx.send(&command(2, t + 11 * MS)).unwrap();
    let got = receive_all(&inbox);
    let seen: Vec<(u64, bool)> = got.iter().map(|d| (d.sample.sequence, d.restarted)).collect();
    assert_eq!(seen, [(40, false), (41, false), (1, true), (2, false)]);
    assert_eq!(inbox.rejects().count(RejectReason::OutOfOrder), 1);
    assert_eq!(inbox.publisher_restarts(), 1);
}

#[test]
fn unchecked_sequencing_lets_a_repeated_version_through_but_still_validates() {
    let f = Fixture::new("unchecked");
    let inbox = Inbox::<MapSample>::open(f.node(), "test", InboxSettings::unsequenced()).unwrap();
    let tx = f.sender::<MapSample>();
    let map = MapSample { version: 2, monotonic_ns: monotonic_ns(), ..Default::default() };
    tx.send(&map).unwrap();
    tx.send(&map).unwrap();
    tx.send(&MapSample { object_count: 1_000, ..map }).unwrap();
    assert_eq!(receive_all(&inbox).len(), 2);
    assert_eq!(inbox.rejects().count(RejectReason::Capacity), 1);
    let mut table = Rejections::new();
    inbox.add_rejections_to(&mut table);
    assert_eq!(table["map"]["capacity"], 1);
}

#[test]
fn latency_percentiles_come_from_the_fixed_size_histogram() {
    let f = Fixture::new("latency");
    let inbox = Inbox::<StateSample>::open(f.node(), "test", InboxSettings::default()).unwrap();
    let tx = f.sender::<StateSample>();
    // Published "k ms ago" for k = 1..=100, in batches the subscriber's buffer holds: each
    // latency is at least k ms (plus the hop), so the nearest-rank quantiles are at least
    // 50, 99 and 100 ms, less the histogram's stated relative error.
    let mut sequence = 0;
    for batch in (1..=100u64).collect::<Vec<_>>().chunks(10) {
        let now = monotonic_ns();
        for k in batch {
            sequence += 1;
            tx.send(&state(sequence, now - k * MS)).unwrap();
        }
        inbox.receive(|d| assert!(d.latency_us >= 1e3, "{}", d.latency_us)).unwrap();
    }
    let s = inbox.latency();
    assert_eq!(s.count, 100);
    let floor = |ms: f64| ms * 1e3 * (1.0 - s.relative_error);
    assert!(s.min >= 1e3, "{s:?}");
    assert!(s.p50 >= floor(50.0) && s.p99 >= floor(99.0) && s.p999 >= floor(100.0) && s.max >= 100e3, "{s:?}");
    assert!(s.p50 <= s.p99 && s.p99 <= s.p999 && s.p999 <= s.max, "{s:?}");
}

#[test]
fn a_silent_input_is_an_outage_once_and_the_next_sample_ends_it() {
    let f = Fixture::new("outage");
    let inbox = Inbox::<StateSample>::open(f.node(), "test", InboxSettings::watched(20 * MS)).unwrap();
    let tx = f.sender::<StateSample>();
    assert!(!inbox.check_liveness(monotonic_ns() + 1_000 * MS), "nothing received yet: no outage");
    tx.send(&state(1, monotonic_ns())).unwrap();
    assert_eq!(receive_all(&inbox).len(), 1);
    let last = monotonic_ns();
    assert!(inbox.time_to_check(last) >= Duration::from_millis(1));
    assert!(inbox.check_liveness(last + 30 * MS));
    assert!(inbox.check_liveness(last + 60 * MS) && inbox.is_silent());
    assert_eq!(inbox.outages(), 1, "declared once");
    // A rejected sample is no sign of life.
    tx.send(&state(1, monotonic_ns())).unwrap();
    assert_eq!(receive_all(&inbox).len(), 0);
    assert!(inbox.is_silent());
    tx.send(&state(2, monotonic_ns())).unwrap();
    assert_eq!(receive_all(&inbox).len(), 1);
    assert!(!inbox.is_silent());
    assert_eq!(inbox.outages(), 1);
    assert!(inbox.longest_outage_ms() > 0.0);
}

#[test]
fn the_waitset_wakes_on_a_sample_and_on_a_missed_deadline() {
    let f = Fixture::new("waitset");
    let inbox = Inbox::<StateSample>::open(f.node(), "test", InboxSettings::default()).unwrap();
    let tx = f.sender::<StateSample>();
    let waitset = services::waitset().unwrap();
    let guard = inbox.attach_with_deadline(&waitset, Duration::from_millis(20)).unwrap();
    // Nothing published: the deadline wakes the WaitSet.
    let (mut missed, mut event) = (false, false);
    let wait = |missed: &mut bool, event: &mut bool| {
        waitset
            .wait_and_process_once_with_timeout(
                |id| {
                    *missed |= id.has_missed_deadline(&guard);
                    *event |= id.has_event_from(&guard);
                    CallbackProgression::Continue
                },
                Duration::from_secs(5),
            )
            .unwrap();
    };
    while !missed {
        wait(&mut missed, &mut event);
    }
    assert!(!event);
    // A sample's notification wakes it as an event of the inbox.
    tx.send(&state(1, monotonic_ns())).unwrap();
    while !event {
        wait(&mut missed, &mut event);
    }
    assert!(inbox.has_samples());
    assert_eq!(receive_all(&inbox).len(), 1);
    assert!(!inbox.has_samples());
    drop(guard);
    // The plain attachment; the same listener cannot be attached twice at once.
    let plain = inbox.attach(&waitset).unwrap();
    assert!(inbox.attach(&waitset).is_err());
    drop(plain);
}

#[test]
fn settings_that_do_not_fit_the_topic_are_refused() {
    let f = Fixture::new("settings");
    let refused = Inbox::<VehicleLimitsSample>::open(f.node(), "test", InboxSettings::default()).err();
    assert_eq!(refused, Some(InboxOpenError::Settings(InboxSettingsError::NoSequence { topic: Topic::VehicleLimits })));
    assert!(Inbox::<VehicleLimitsSample>::open(f.node(), "test", InboxSettings::unsequenced()).is_ok());
    let zero = InboxSettings { outage_after_ns: Some(0), ..Default::default() };
    assert_eq!(zero.check::<StateSample>(), Err(InboxSettingsError::ZeroOutage { topic: Topic::State }));
    assert_eq!(Topic::ALL.map(Topic::as_str), ["state", "map", "command", "actuation", "vehicle_limits"]);
    assert_eq!(
        Topic::ALL.map(Topic::service_name),
        [services::STATE, services::MAP, services::COMMAND, services::ACTUATION, services::VEHICLE_LIMITS]
    );
}
