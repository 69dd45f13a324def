//! Probe of iceoryx2's own Zenoh link against the station's requirements: two iceoryx2 domains
//! (prefixes "veh_" and "gnd_") joined by two tunnels over zenoh on loopback, the link filter
//! admitting only "sar/state". The ground side publishes on "sar/state" too: does it reach the
//! vehicle's subscriber? And which zenoh keys carry the data?
use std::time::{Duration, Instant};
use iceoryx2::prelude::*;
use iceoryx2_integrations_zenoh_link_carrier::ZenohCarrier;
use iceoryx2_link::Link;
use iceoryx2_link_tunnel::Tunnel;
use zenoh::Wait;

#[derive(Debug, Clone, Copy, ZeroCopySend)]
#[repr(C)]
struct Sample { origin: u64, seq: u64, pad: [f64; 9] }

fn cfg(prefix: &str) -> iceoryx2::config::Config {
    let mut c = iceoryx2::config::Config::default();
    c.global.prefix = FileName::new(prefix.as_bytes()).unwrap();
    c
}

fn zcfg(listen: Option<u16>, connect: Option<u16>) -> zenoh::Config {
    let mut z = zenoh::Config::default();
    z.insert_json5("scouting/multicast/enabled", "false").unwrap();
    z.insert_json5("scouting/gossip/enabled", "false").unwrap();
    if let Some(p) = listen { z.insert_json5("listen/endpoints", &format!("[\"tcp/127.0.0.1:{p}\"]")).unwrap(); }
    else { z.insert_json5("listen/endpoints", "[]").unwrap(); }
    if let Some(p) = connect { z.insert_json5("connect/endpoints", &format!("[\"tcp/127.0.0.1:{p}\"]")).unwrap(); }
    z
}

fn main() {
    let port = 17447;
    let (vc, gc) = (cfg("veh_"), cfg("gnd_"));
    let vnode = NodeBuilder::new().config(&vc).create::<ipc::Service>().unwrap();
    let gnode = NodeBuilder::new().config(&gc).create::<ipc::Service>().unwrap();
    let name = ServiceName::new("sar/state").unwrap();
    let vsvc = vnode.service_builder(&name).publish_subscribe::<Sample>().max_publishers(4).open_or_create().unwrap();
    let gsvc = gnode.service_builder(&name).publish_subscribe::<Sample>().max_publishers(4).open_or_create().unwrap();
    let vpub = vsvc.publisher_builder().create().unwrap();
    let vsub = vsvc.subscriber_builder().create().unwrap();
    let gpub = gsvc.publisher_builder().create().unwrap();
    let gsub = gsvc.subscriber_builder().create().unwrap();

    let vlnode = NodeBuilder::new().config(&vc).create::<ipc::Service>().unwrap();
    let glnode = NodeBuilder::new().config(&gc).create::<ipc::Service>().unwrap();
    let allow = |n: &ServiceName| n.as_str() == "sar/state";
    let mut vlink = Link::new(vlnode, Tunnel::new(ZenohCarrier::create(zcfg(Some(port), None)).unwrap(), &vc)).with_filter(allow);
    let mut glink = Link::new(glnode, Tunnel::new(ZenohCarrier::create(zcfg(None, Some(port))).unwrap(), &gc)).with_filter(allow);

    // A plain zenoh session on the same mesh lists the keys the data crosses on.
    let spy = zenoh::open(zcfg(None, Some(port))).wait().unwrap();
    let keys = std::sync::Arc::new(std::sync::Mutex::new(std::collections::BTreeSet::new()));
    let k2 = keys.clone();
    let _s = spy.declare_subscriber("**").callback(move |s| { k2.lock().unwrap().insert(s.key_expr().as_str().to_string()); }).wait().unwrap();

    let t0 = Instant::now();
    let (mut v_from_g, mut g_from_v, mut v_own, mut seq) = (0u64, 0u64, 0u64, 0u64);
    let mut lat = Vec::new();
    while t0.elapsed() < Duration::from_secs(8) {
        vlink.discover().unwrap(); glink.discover().unwrap();
        seq += 1;
        vpub.send_copy(Sample { origin: 1, seq, pad: [t0.elapsed().as_secs_f64(); 9] }).unwrap();
        gpub.send_copy(Sample { origin: 2, seq, pad: [0.0; 9] }).unwrap();
        for _ in 0..3 { vlink.propagate().unwrap(); glink.propagate().unwrap(); std::thread::sleep(Duration::from_millis(3)); }
        while let Some(s) = vsub.receive().unwrap() { if s.origin == 2 { v_from_g += 1 } else { v_own += 1 } }
        while let Some(s) = gsub.receive().unwrap() { if s.origin == 1 { g_from_v += 1; lat.push(t0.elapsed().as_secs_f64() - s.pad[0]); } }
        std::thread::sleep(Duration::from_millis(10));
    }
    lat.sort_by(|a, b| a.partial_cmp(b).unwrap());
    let p = |q: f64| if lat.is_empty() { f64::NAN } else { lat[((lat.len() - 1) as f64 * q) as usize] * 1e3 };
    println!("published per side: {seq}");
    println!("vehicle subscriber: own {v_own}, from the ground peer {v_from_g}");
    println!("ground subscriber: from the vehicle {g_from_v} (latency p50 {:.2} ms p99 {:.2} ms)", p(0.5), p(0.99));
    println!("zenoh keys seen: {:?}", keys.lock().unwrap());
}
