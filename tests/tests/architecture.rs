//! The crate graph drawn in `docs/architecture.md` holds: every workspace member depends (normal
//! dependencies, as `cargo metadata` resolves them) only on the workspace crates its row of the
//! table allows, and no crate marked "no HiGHS" reaches `highs-sys` by any path.

use std::collections::{BTreeMap, BTreeSet};
use std::process::Command;

use serde_json::Value;
use tests::repo_root;

/// The resolved graph: package id -> (name, normal dependency ids).
type Graph = BTreeMap<String, (String, Vec<String>)>;
/// A crate's rule: the workspace crates it may depend on, and whether it may link HiGHS.
type Rules = BTreeMap<String, (BTreeSet<String>, bool)>;

/// The rows of the table under "What each crate may depend on": crate -> (allowed, may link HiGHS).
fn drawn_rules(doc: &str) -> Rules {
    let section = doc.split("## What each crate may depend on").nth(1).expect("the rules section");
    section
        .lines()
        .take_while(|l| !l.starts_with("## "))
        .filter(|l| l.starts_with("| ") && !l.starts_with("| crate") && !l.starts_with("|---"))
        .map(|l| {
            let cells: Vec<&str> = l.trim_matches('|').split('|').map(str::trim).collect();
            assert_eq!(cells.len(), 3, "a rule row has three cells: {l}");
            let allowed = cells[1].split(',').map(str::trim).filter(|s| !s.is_empty()).map(String::from).collect();
            let highs = match cells[2] {
                "HiGHS" => true,
                "no HiGHS" => false,
                other => panic!("the HiGHS cell must say `HiGHS` or `no HiGHS`, not {other:?}"),
            };
            (cells[0].to_string(), (allowed, highs))
        })
        .collect()
}

/// The resolved graph and the workspace members' ids.
/// `cargo metadata` of the workspace, resolved for this machine's platform only: the other
/// platforms' crates (Windows' console crates, Android's) were never fetched, and they are not part
/// of any binary built here.
fn resolved_metadata() -> Value {
    let cargo = std::env::var("CARGO").unwrap_or_else(|_| "cargo".into());
    let rustc = Command::new("rustc").arg("-vV").output().expect("rustc -vV");
    let host =
        String::from_utf8_lossy(&rustc.stdout).lines().find_map(|l| l.strip_prefix("host: ").map(str::to_string)).expect("host triple");
    let out = Command::new(cargo)
        .current_dir(repo_root())
        .args(["metadata", "--format-version", "1", "--offline", "--filter-platform", &host])
        .output()
        .expect("cargo metadata runs");
    assert!(out.status.success(), "cargo metadata: {}", String::from_utf8_lossy(&out.stderr));
    serde_json::from_slice(&out.stdout).expect("metadata JSON")
}

fn metadata() -> (Graph, Vec<String>) {
    let m = resolved_metadata();
    let names: BTreeMap<String, String> = m["packages"]
        .as_array()
        .expect("packages")
        .iter()
        .map(|p| (p["id"].as_str().unwrap().to_string(), p["name"].as_str().unwrap().to_string()))
        .collect();
    let graph = m["resolve"]["nodes"]
        .as_array()
        .expect("resolve nodes")
        .iter()
        .map(|n| {
            let id = n["id"].as_str().unwrap().to_string();
            let deps = n["deps"]
                .as_array()
                .unwrap()
                .iter()
                .filter(|d| d["dep_kinds"].as_array().unwrap().iter().any(|k| k["kind"].is_null()))
                .map(|d| d["pkg"].as_str().unwrap().to_string())
                .collect();
            (id.clone(), (names[&id].clone(), deps))
        })
        .collect();
    let members = m["workspace_members"].as_array().unwrap().iter().map(|v| v.as_str().unwrap().to_string()).collect();
    (graph, members)
}

/// Every violation of `rules` in `graph`, as sentences.
fn violations(rules: &Rules, graph: &Graph, members: &[String]) -> Vec<String> {
    let member_names: BTreeSet<&str> = members.iter().map(|id| graph[id].0.as_str()).collect();
    let mut found = Vec::new();
    for id in members {
        let (name, deps) = &graph[id];
        let Some((allowed, highs)) = rules.get(name) else {
            found.push(format!("{name} is a workspace member without a row in docs/architecture.md"));
            continue;
        };
        for d in deps {
            let dep = &graph[d].0;
            if member_names.contains(dep.as_str()) && !allowed.contains(dep) {
                found.push(format!("{name} depends on {dep}, which docs/architecture.md does not allow"));
            }
        }
        if !highs {
            // Any path: a driver that links the planner, or a crate that pulls HiGHS in itself.
            let mut stack = deps.clone();
            let mut seen = BTreeSet::new();
            while let Some(d) = stack.pop() {
                if !seen.insert(d.clone()) {
                    continue;
                }
                if graph[&d].0 == "highs-sys" {
                    found.push(format!("{name} reaches highs-sys (marked `no HiGHS`)"));
                    break;
                }
                stack.extend(graph[&d].1.iter().cloned());
            }
        }
    }
    found
}

#[test]
fn the_workspace_keeps_the_crate_graph_of_the_architecture_doc() {
    let doc = std::fs::read_to_string(repo_root().join("docs/architecture.md")).expect("docs/architecture.md");
    let rules = drawn_rules(&doc);
    assert!(rules.len() >= 9, "{rules:?}");
    let (graph, members) = metadata();
    let found = violations(&rules, &graph, &members);
    assert!(found.is_empty(), "the crate graph left the picture:\n{}", found.join("\n"));
}

/// The check fails on an edge the picture does not allow: the resolved graph with one edge added
/// by hand (world -> runtime, and px4_bridge -> planner, which brings HiGHS) is refused, each with
/// its sentence.
#[test]
fn an_added_edge_that_the_picture_does_not_allow_is_refused() {
    let doc = std::fs::read_to_string(repo_root().join("docs/architecture.md")).expect("docs/architecture.md");
    let rules = drawn_rules(&doc);
    let (mut graph, members) = metadata();
    let id_of = |g: &Graph, name: &str| g.iter().find(|(_, (n, _))| n == name).unwrap().0.clone();
    let (world, runtime, bridge, planner) =
        (id_of(&graph, "world"), id_of(&graph, "runtime"), id_of(&graph, "px4_bridge"), id_of(&graph, "planner"));
    graph.get_mut(&world).unwrap().1.push(runtime);
    graph.get_mut(&bridge).unwrap().1.push(planner);
    let found = violations(&rules, &graph, &members);
    assert!(found.iter().any(|f| f == "world depends on runtime, which docs/architecture.md does not allow"), "{found:?}");
    assert!(found.iter().any(|f| f == "px4_bridge depends on planner, which docs/architecture.md does not allow"), "{found:?}");
    assert!(found.iter().any(|f| f == "px4_bridge reaches highs-sys (marked `no HiGHS`)"), "{found:?}");
}

/// The crates a member reaches through its normal dependencies, by name.
fn reached(graph: &Graph, name: &str) -> BTreeSet<String> {
    let start = graph.iter().find(|(_, (n, _))| n == name).map(|(id, _)| id.clone()).unwrap_or_else(|| panic!("{name} not in the graph"));
    let (mut stack, mut seen) = (vec![start], BTreeSet::new());
    while let Some(id) = stack.pop() {
        if seen.insert(id.clone()) {
            stack.extend(graph[&id].1.iter().cloned());
        }
    }
    seen.iter().map(|id| graph[id].0.clone()).collect()
}

/// The vehicle's own processes link neither the network engine nor the viewer: only the link
/// (Zenoh) and the station (Zenoh and rerun) do, so a vehicle built without `--link` carries
/// neither, and a viewer's dependency can never phone home from the vehicle.
#[test]
fn only_the_link_and_the_station_link_zenoh_and_only_the_station_links_rerun() {
    let (graph, _) = metadata();
    for on_board in ["interfaces", "world", "runtime", "planner", "estimator_stub", "controller_stub", "px4_bridge", "mock_px4"] {
        let r = reached(&graph, on_board);
        assert!(!r.contains("zenoh") && !r.contains("rerun"), "{on_board} reaches zenoh or rerun");
    }
    let link = reached(&graph, "link");
    assert!(link.contains("zenoh") && !link.contains("rerun"), "the link: zenoh, and no viewer");
    assert!(reached(&graph, "station").contains("rerun"));
    // rerun's `analytics` feature (its usage reports) is off for every crate that links rerun. Its
    // `re_analytics` crate is still linked (through the viewer's login code, which the station
    // never runs; docs/station.md), and only a call to that code starts it.
    let m = resolved_metadata();
    let rerun_features: Vec<&str> = m["resolve"]["nodes"]
        .as_array()
        .expect("nodes")
        .iter()
        .filter(|n| n["id"].as_str().is_some_and(|id| id.contains("/rerun#") || id.contains("#rerun@")))
        .flat_map(|n| n["features"].as_array().expect("features").iter().filter_map(Value::as_str))
        .collect();
    assert!(!rerun_features.is_empty(), "rerun is resolved with its features listed");
    assert!(!rerun_features.contains(&"analytics"), "rerun is built with analytics: {rerun_features:?}");
}
