//! The shape of `src/`, checked: the rooms depend on each other only in the order of the
//! module map (docs/architecture.md), each room's header names the rooms it uses, no import
//! cycle between files, and no file grown past the size one reads in a sitting (the
//! autopilot's table of contents smallest of all).
//!
//! A file's dependencies are the `crate::…` and `super::…` paths in its code (comments and
//! its `#[cfg(test)]` part left out), each resolved to the file of the module it names.

use std::collections::{BTreeMap, BTreeSet};
use std::fs;
use std::path::{Path, PathBuf};

/// Most lines of code a file of `src/` may hold (its tests apart).
const MAX_LINES: usize = 900;
/// Most lines the autopilot's `mod.rs` may hold: it keeps the mode, the dispatch and the
/// step order, and the rooms hold the rest.
const MAX_AUTOPILOT_LINES: usize = 600;

fn src() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("src")
}

fn rust_files(dir: &Path, out: &mut Vec<PathBuf>) {
    for entry in fs::read_dir(dir).expect("src/ is readable") {
        let path = entry.expect("a directory entry").path();
        if path.is_dir() {
            rust_files(&path, out);
        } else if path.extension().is_some_and(|e| e == "rs") {
            out.push(path);
        }
    }
}

/// Every file of `src/`, as its path relative to `src/` (with `/`) and its text.
fn sources() -> Vec<(String, String)> {
    let root = src();
    let mut files = Vec::new();
    rust_files(&root, &mut files);
    files
        .iter()
        .map(|f| {
            let rel = f
                .strip_prefix(&root)
                .unwrap()
                .to_string_lossy()
                .replace('\\', "/");
            (
                rel,
                fs::read_to_string(f).expect("a source file is readable"),
            )
        })
        .collect()
}

fn is_test_file(rel: &str) -> bool {
    rel.ends_with("tests.rs")
}

/// The code of a file without its comments and its `#[cfg(test)]` tail.
fn code(text: &str) -> Vec<&str> {
    text.lines()
        .take_while(|l| !l.starts_with("#[cfg(test)]"))
        .filter(|l| !l.trim_start().starts_with("//"))
        .collect()
}

/// The module path of a file relative to `src/` (`vehicle/mod.rs` → `["vehicle"]`).
fn module_of(rel: &str) -> Vec<String> {
    let mut parts: Vec<String> = rel
        .trim_end_matches(".rs")
        .split('/')
        .map(String::from)
        .collect();
    if matches!(
        parts.last().map(String::as_str),
        Some("mod" | "lib" | "main")
    ) {
        parts.pop();
    }
    parts
}

/// Every `crate::`/`super::` path in `line`, as the module path it starts from plus its
/// segments.
fn paths(line: &str, module: &[String]) -> Vec<Vec<String>> {
    let mut found = Vec::new();
    for (start, _) in line
        .match_indices("crate::")
        .chain(line.match_indices("super::"))
    {
        let before = line[..start].chars().last();
        if before.is_some_and(|c| c.is_alphanumeric() || c == '_') {
            continue;
        }
        // `super` names the parent of the file's module, whether it is a.rs or a/mod.rs.
        let mut base: Vec<String> = module.to_vec();
        let mut rest = &line[start..];
        if rest.starts_with("crate::") {
            base.clear();
            rest = &rest["crate::".len()..];
        } else {
            while let Some(r) = rest.strip_prefix("super::") {
                base.pop();
                rest = r;
            }
        }
        let segments = rest
            .split("::")
            .map(|s| {
                s.chars()
                    .take_while(|c| c.is_alphanumeric() || *c == '_')
                    .collect::<String>()
            })
            .take_while(|s| !s.is_empty())
            .collect::<Vec<_>>();
        base.extend(segments);
        found.push(base);
    }
    found
}

#[test]
fn no_file_of_src_imports_itself_through_another() {
    let texts: BTreeMap<String, String> = sources().into_iter().collect();
    let by_module: BTreeMap<Vec<String>, String> = texts
        .keys()
        .map(|rel| (module_of(rel), rel.clone()))
        .collect();
    let resolve = |path: &[String]| {
        (0..=path.len())
            .rev()
            .find_map(|k| by_module.get(&path[..k]).cloned())
    };
    let mut edges: BTreeMap<String, BTreeSet<String>> = BTreeMap::new();
    for (rel, text) in &texts {
        if is_test_file(rel) {
            continue;
        }
        let module = module_of(rel);
        let deps = edges.entry(rel.clone()).or_default();
        for line in code(text) {
            for p in paths(line, &module) {
                if let Some(target) = resolve(&p)
                    && target != *rel
                    && !is_test_file(&target)
                {
                    deps.insert(target);
                }
            }
        }
    }
    // A depth-first walk: a file met again while still on the path closes a cycle.
    fn walk(
        at: &str,
        edges: &BTreeMap<String, BTreeSet<String>>,
        path: &mut Vec<String>,
        done: &mut BTreeSet<String>,
        cycles: &mut Vec<Vec<String>>,
    ) {
        if let Some(i) = path.iter().position(|p| p == at) {
            cycles.push(path[i..].to_vec());
            return;
        }
        if !done.insert(at.to_string()) {
            return;
        }
        path.push(at.to_string());
        for next in edges.get(at).into_iter().flatten() {
            walk(next, edges, path, done, cycles);
        }
        path.pop();
    }
    let mut cycles = Vec::new();
    let mut done = BTreeSet::new();
    for start in edges.keys() {
        walk(start, &edges, &mut Vec::new(), &mut done, &mut cycles);
    }
    assert!(cycles.is_empty(), "import cycles between files: {cycles:?}");
    // The walk sees the graph: the autopilot depends on the flight loop, the node on it.
    assert!(edges["vehicle/mod.rs"].contains("flight/mod.rs"));
    assert!(edges["mavlink/mod.rs"].contains("vehicle/mod.rs"));
}

#[test]
fn every_file_of_src_reads_in_a_sitting_and_the_autopilot_is_a_table_of_contents() {
    let files = sources();
    let mut too_long = Vec::new();
    for (rel, text) in &files {
        if is_test_file(rel) {
            continue;
        }
        let lines = text
            .lines()
            .take_while(|l| !l.starts_with("#[cfg(test)]"))
            .count();
        let limit = if rel == "vehicle/mod.rs" {
            MAX_AUTOPILOT_LINES
        } else {
            MAX_LINES
        };
        if lines > limit {
            too_long.push(format!("{rel}: {lines} lines (at most {limit})"));
        }
    }
    assert!(too_long.is_empty(), "{too_long:#?}");
    assert!(files.len() > 50, "src/ was read: {} files", files.len());
}

/// The rooms of the module map, lowest first, read from docs/architecture.md's table under
/// "The rooms, lowest first" (its first column).
fn rooms_in_rank_order() -> Vec<String> {
    let doc =
        fs::read_to_string(Path::new(env!("CARGO_MANIFEST_DIR")).join("docs/architecture.md"))
            .expect("docs/architecture.md is readable");
    let section = doc
        .split("## The rooms, lowest first")
        .nth(1)
        .expect("docs/architecture.md has the section \"The rooms, lowest first\"");
    let section = section.split("\n## ").next().unwrap_or(section);
    section
        .lines()
        .filter_map(|l| l.strip_prefix("| `"))
        .filter_map(|l| l.split('`').next())
        .map(String::from)
        .collect()
}

/// The room a file of `src/` belongs to (`vehicle/navigator/orbit.rs` → `vehicle`), or none for
/// the crate's roots.
fn room_of(rel: &str) -> Option<String> {
    let first = rel.split('/').next()?.trim_end_matches(".rs");
    (!matches!(first, "lib" | "main")).then(|| first.to_string())
}

/// The rooms named by a room's header line `//! Depends on: a, b.` (`none` for none).
fn declared_dependencies(header_file: &str, text: &str) -> BTreeSet<String> {
    let lines: Vec<&str> = text
        .lines()
        .take_while(|l| l.starts_with("//!"))
        .filter_map(|l| l.strip_prefix("//! Depends on: "))
        .collect();
    assert_eq!(
        lines.len(),
        1,
        "{header_file}: the module header must end with one line `//! Depends on: room, room.` \
         (or `none.`) naming the rooms it uses"
    );
    lines[0]
        .trim_end_matches('.')
        .split(", ")
        .filter(|r| *r != "none")
        .map(String::from)
        .collect()
}

#[test]
fn each_room_uses_only_rooms_below_it_and_its_header_says_which() {
    let ranks = rooms_in_rank_order();
    assert!(ranks.len() >= 10, "the module map was read: {ranks:?}");
    let rank = |room: &str| ranks.iter().position(|r| r == room);
    let files = sources();
    let mut used: BTreeMap<String, BTreeSet<String>> = BTreeMap::new();
    let mut headers: BTreeMap<String, (String, String)> = BTreeMap::new();
    for (rel, text) in &files {
        let Some(room) = room_of(rel) else { continue };
        if matches!(rel.strip_prefix(room.as_str()), Some(".rs" | "/mod.rs")) {
            headers.insert(room.clone(), (rel.clone(), text.clone()));
        }
        if is_test_file(rel) {
            continue;
        }
        let module = module_of(rel);
        let deps = used.entry(room.clone()).or_default();
        for line in code(text) {
            for p in paths(line, &module) {
                if let Some(target) = p.first()
                    && *target != room
                {
                    deps.insert(target.clone());
                }
            }
        }
    }
    let mut wrong = Vec::new();
    for (room, deps) in &used {
        let Some(own) = rank(room) else {
            wrong.push(format!(
                "{room}: not in docs/architecture.md's table \"The rooms, lowest first\""
            ));
            continue;
        };
        for d in deps {
            match rank(d) {
                Some(r) if r < own => {}
                Some(_) => wrong.push(format!(
                    "{room} uses {d}, which is not below it in the module map"
                )),
                None => wrong.push(format!("{room} uses {d}, which is not in the module map")),
            }
        }
        let (header_file, text) = &headers[room];
        let declared = declared_dependencies(header_file, text);
        for d in deps.difference(&declared) {
            wrong.push(format!(
                "{header_file}: uses {d} but its `Depends on:` line does not name it"
            ));
        }
        for d in declared.difference(deps) {
            wrong.push(format!(
                "{header_file}: its `Depends on:` line names {d}, which it does not use"
            ));
        }
    }
    for room in &ranks {
        if !used.contains_key(room) {
            wrong.push(format!(
                "the module map names {room}, which src/ does not have"
            ));
        }
    }
    assert!(wrong.is_empty(), "{wrong:#?}");
    // The check sees the graph: the autopilot uses the flight loop, the node the autopilot.
    assert!(used["vehicle"].contains("flight") && used["mavlink"].contains("vehicle"));
}
