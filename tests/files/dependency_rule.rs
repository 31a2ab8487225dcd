//! The dependency rule of ARCHITECTURE.md, checked on the resolved dependency graph:
//! tracker, registry and control never depend (even indirectly) on serialport, egui,
//! eframe, mcap, the link, the vehicle crate or the simulator; registry may depend on the
//! tracker, control and the vehicle crate on the world pose's leaf crate (geometry); the vehicle crate depends on none of the algorithm crates and not on the
//! simulator, the simulator on the vehicle crate alone (its traits and types), the link
//! (which runs on the microcontroller too) on none of ours; only the app sees the
//! simulator. And within each
//! crate, modules that share a parent depend on one another one way only (read from the
//! sources' `crate::` and `super::` paths), and in the app no command uses another.

#![allow(clippy::unwrap_used)] // tests may unwrap

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};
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
        "groundtrack-sim",
        "groundtrack-link",
        "groundtrack",
    ];
    for krate in [
        "groundtrack-tracker",
        "groundtrack-registry",
        "groundtrack-control",
        "groundtrack-localize",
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
    // The world pose is a leaf crate of its own, so that control and the vehicle share it.
    assert!(ours(&reachable(&g, "groundtrack-geometry")).is_empty());
    assert_eq!(
        ours(&reachable(&g, "groundtrack-control")),
        ["groundtrack-geometry"]
    );
    assert_eq!(
        ours(&reachable(&g, "groundtrack-registry")),
        ["groundtrack-tracker"]
    );
    // One frame's step: the algorithms together, still free of the hardware.
    assert_eq!(
        ours(&reachable(&g, "groundtrack-localize")),
        [
            "groundtrack-control",
            "groundtrack-geometry",
            "groundtrack-registry",
            "groundtrack-tracker"
        ]
    );
    // The hardware's side: none of the algorithm crates, the link's protocol for the serial
    // port.
    assert_eq!(
        ours(&reachable(&g, "groundtrack-vehicle")),
        ["groundtrack-geometry", "groundtrack-link"]
    );
    // The simulator: the vehicle crate's traits and types, nothing of the algorithms.
    assert_eq!(
        ours(&reachable(&g, "groundtrack-sim")),
        [
            "groundtrack-geometry",
            "groundtrack-link",
            "groundtrack-vehicle"
        ]
    );
    // Who sees the simulator: the app alone.
    let sees_sim: Vec<&String> = (g.iter())
        .filter(|(_, deps)| deps.contains("groundtrack-sim"))
        .map(|(k, _)| k)
        .collect();
    assert_eq!(sees_sim, ["groundtrack"]);
    // The link runs on the microcontroller too: none of ours, only its framing and checksum.
    let link = reachable(&g, "groundtrack-link");
    assert!(ours(&link).is_empty());
    assert!(!link.contains("serialport"));
    // Only the app depends on everything.
    let app = reachable(&g, "groundtrack");
    for k in [
        "tracker", "registry", "control", "localize", "vehicle", "sim",
    ] {
        assert!(app.contains(&format!("groundtrack-{k}")));
    }
}

/// A module's path in its crate (`["pipeline", "realtime"]`) from its file under `src`.
fn module_of(src: &Path, file: &Path) -> Vec<String> {
    let rel = file.strip_prefix(src).unwrap().with_extension("");
    let mut path: Vec<String> = rel
        .iter()
        .map(|c| c.to_string_lossy().into_owned())
        .collect();
    if matches!(
        path.last().map(String::as_str),
        Some("mod" | "lib" | "main")
    ) {
        path.pop();
    }
    path
}

/// Every `.rs` file under `dir`.
fn rust_files(dir: &Path, out: &mut Vec<PathBuf>) {
    for entry in std::fs::read_dir(dir).unwrap() {
        let path = entry.unwrap().path();
        if path.is_dir() {
            rust_files(&path, out);
        } else if path.extension().is_some_and(|e| e == "rs") {
            out.push(path);
        }
    }
}

/// The modules a file's code (its tests and comments aside) names through `crate::` and
/// `super::`, as paths from the crate root.
fn references(module: &[String], is_mod_file: bool, text: &str) -> Vec<Vec<String>> {
    let code = text.split("#[cfg(test)]").next().unwrap_or("");
    let mut found = Vec::new();
    for line in code.lines() {
        let line = line.split("//").next().unwrap_or("");
        for (prefix, base) in [
            ("crate::", Vec::new()),
            // `super` of a file module is its parent; of a `mod.rs`, the parent's parent.
            ("super::", {
                let up = if is_mod_file { 1 } else { 0 };
                module[..module.len().saturating_sub(1 + up)].to_vec()
            }),
        ] {
            for (at, _) in line.match_indices(prefix) {
                let before = line[..at].chars().last();
                if before.is_some_and(|c| c.is_alphanumeric() || c == '_') {
                    continue;
                }
                let rest = &line[at + prefix.len()..];
                let mut path = base.clone();
                for part in rest.split("::") {
                    let name: String = part
                        .chars()
                        .take_while(|c| c.is_alphanumeric() || *c == '_')
                        .collect();
                    if name.is_empty() || name != part {
                        if !name.is_empty() {
                            path.push(name);
                        }
                        break;
                    }
                    path.push(name);
                }
                found.push(path);
            }
        }
    }
    found
}

/// Within each crate, modules that share a parent depend on one another one way only: a
/// cycle (`pipeline` ↔ `mcap_log`, `group` ↔ `occupancy`) is a module that cannot be
/// understood, tested or moved without the other. `cargo metadata` sees crates, not this.
#[test]
fn modules_depend_one_way() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    // Each crate with the fewest references between its modules the scan must see (that it
    // sees none would say the scan is broken): the link's two modules and the localize
    // crate's frame step and localizer, one way each.
    let mut srcs = vec![(root.join("crates/app/src"), 3)];
    for krate in ["tracker", "registry", "control", "vehicle", "sim"] {
        srcs.push((root.join("crates").join(krate).join("src"), 3));
    }
    for krate in ["localize", "link"] {
        srcs.push((root.join("crates").join(krate).join("src"), 1));
    }
    for (src, least) in srcs {
        let edges = edges_of(&src);
        assert!(
            edges.len() >= least,
            "{}: too few references seen",
            src.display()
        );
        for (parent, a, b) in &edges {
            let back = reachable_children(&edges, parent, b);
            assert!(
                !back.contains(a),
                "{}: {a} → {b} → … → {a} (modules of `crate::{}`)",
                src.display(),
                parent.join("::")
            );
        }
    }
}

/// The references between modules that share a parent, as (parent, from, to), of the crate
/// whose sources are under `src`.
fn edges_of(src: &Path) -> BTreeSet<(Vec<String>, String, String)> {
    let mut files = Vec::new();
    rust_files(src, &mut files);
    let modules: BTreeSet<Vec<String>> = files.iter().map(|f| module_of(src, f)).collect();
    // (parent, from, to): `from` and `to` are children of `parent`.
    let mut edges: BTreeSet<(Vec<String>, String, String)> = BTreeSet::new();
    for file in &files {
        let from = module_of(src, file);
        let is_mod_file = file.file_name().is_some_and(|n| n == "mod.rs");
        let text = std::fs::read_to_string(file).unwrap();
        for to in references(&from, is_mod_file, &text) {
            let shared = from.iter().zip(&to).take_while(|(a, b)| a == b).count();
            if shared >= from.len() || shared >= to.len() {
                continue; // itself, a parent or one of its own children
            }
            if modules.contains(&to[..=shared]) {
                let parent = from[..shared].to_vec();
                edges.insert((parent, from[shared].clone(), to[shared].clone()));
            }
        }
    }
    edges
}

/// The app by roles: no command uses another (what two commands share lives in a layer
/// below them: the rig, the harness, files), and the commands are the top: no other
/// module of the app uses one, but the fuzz targets' bodies (which check what `replay`
/// reads) and the binary's `main`.
#[test]
fn no_command_uses_another() {
    let src = Path::new(env!("CARGO_MANIFEST_DIR")).join("crates/app/src");
    let edges = edges_of(&src);
    let commands = ["commands".to_owned()];
    let between: Vec<_> = edges.iter().filter(|(p, _, _)| p[..] == commands).collect();
    assert!(
        between.is_empty(),
        "commands using one another: {between:?}"
    );
    let users: BTreeSet<&str> = (edges.iter())
        .filter(|(p, _, to)| p.is_empty() && to == "commands")
        .map(|(_, from, _)| from.as_str())
        .collect();
    assert_eq!(
        users,
        BTreeSet::from(["fuzzing"]),
        "modules that use a command"
    );
}

/// The children of `parent` that `from` reaches.
fn reachable_children(
    edges: &BTreeSet<(Vec<String>, String, String)>,
    parent: &[String],
    from: &str,
) -> BTreeSet<String> {
    let mut seen = BTreeSet::new();
    let mut stack = vec![from.to_owned()];
    while let Some(n) = stack.pop() {
        for (p, a, b) in edges {
            if p == parent && *a == n && seen.insert(b.clone()) {
                stack.push(b.clone());
            }
        }
    }
    seen
}
