//! The dependency rule of ARCHITECTURE.md, checked on the resolved dependency graph:
//! tracker, registry and control never depend (even indirectly) on serialport, egui,
//! eframe, mcap or the vehicle crate (which holds the simulator); registry may depend on
//! the tracker; the vehicle crate depends on none of the algorithm crates.

#![allow(clippy::unwrap_used)] // tests may unwrap

use std::collections::{BTreeMap, BTreeSet};
use std::process::Command;

/// Normal (non-dev) dependencies of every package in the graph, by package name.
fn graph() -> BTreeMap<String, BTreeSet<String>> {
    let out = Command::new(env!("CARGO"))
        .args(["metadata", "--format-version", "1", "--manifest-path"])
        .arg(concat!(env!("CARGO_MANIFEST_DIR"), "/Cargo.toml"))
        .output()
        .expect("cargo metadata");
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let meta: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let name_of: BTreeMap<&str, &str> = meta["packages"]
        .as_array()
        .unwrap()
        .iter()
        .map(|p| (p["id"].as_str().unwrap(), p["name"].as_str().unwrap()))
        .collect();
    let mut graph = BTreeMap::new();
    for node in meta["resolve"]["nodes"].as_array().unwrap() {
        let name = name_of[node["id"].as_str().unwrap()].to_owned();
        let deps = node["deps"]
            .as_array()
            .unwrap()
            .iter()
            .filter(|d| {
                d["dep_kinds"]
                    .as_array()
                    .unwrap()
                    .iter()
                    .any(|k| k["kind"].is_null())
            })
            .map(|d| name_of[d["pkg"].as_str().unwrap()].to_owned())
            .collect::<BTreeSet<_>>();
        graph.entry(name).or_insert_with(BTreeSet::new).extend(deps);
    }
    graph
}

fn reachable(graph: &BTreeMap<String, BTreeSet<String>>, from: &str) -> BTreeSet<String> {
    let mut seen = BTreeSet::new();
    let mut stack = vec![from.to_owned()];
    while let Some(n) = stack.pop() {
        for d in graph.get(&n).into_iter().flatten() {
            if seen.insert(d.clone()) {
                stack.push(d.clone());
            }
        }
    }
    seen
}

#[test]
fn algorithm_crates_stay_free_of_hardware_ui_logging_and_simulator() {
    let g = graph();
    let forbidden = [
        "serialport",
        "egui",
        "eframe",
        "mcap",
        "groundtrack-vehicle",
        "groundtrack",
    ];
    for krate in [
        "groundtrack-tracker",
        "groundtrack-registry",
        "groundtrack-control",
    ] {
        let deps = reachable(&g, krate);
        for f in forbidden {
            assert!(!deps.contains(f), "{krate} depends on {f}");
        }
    }
    let ours = |deps: &BTreeSet<String>| -> Vec<String> {
        deps.iter()
            .filter(|d| d.starts_with("groundtrack"))
            .cloned()
            .collect()
    };
    assert!(ours(&reachable(&g, "groundtrack-tracker")).is_empty());
    assert!(ours(&reachable(&g, "groundtrack-control")).is_empty());
    assert_eq!(
        ours(&reachable(&g, "groundtrack-registry")),
        ["groundtrack-tracker"]
    );
    assert!(ours(&reachable(&g, "groundtrack-vehicle")).is_empty());
    // Only the app depends on everything.
    let app = reachable(&g, "groundtrack");
    for k in ["tracker", "registry", "control", "vehicle"] {
        assert!(app.contains(&format!("groundtrack-{k}")));
    }
}
