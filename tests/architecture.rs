//! Imports point one way: no module of the server crate or of the simulator imports,
//! directly or through others, a module that imports it back, and the server crate's
//! top-level modules keep their layers (docs/architecture.md draws them).
//!
//! The graph is read from the source text: every `crate::…`, `super::…` and `self::…`
//! path (brace groups of `use` expanded) is resolved to the file that defines the
//! item it names, following a folder's re-exports to the file that defines the item.
//! Test modules (`#[cfg(test)] mod …`) are left out: a unit test may reach anywhere.

use std::collections::{BTreeMap, BTreeSet};
use std::fs;
use std::path::{Path, PathBuf};

/// A module of the crate: its path (`["planner", "dp"]`) and its source file.
struct Module {
    path: Vec<String>,
    text: String,
}

/// Every module file under `root` (a crate's `src`), keyed by its module path.
fn modules(root: &Path) -> BTreeMap<Vec<String>, Module> {
    let mut out = BTreeMap::new();
    let mut stack = vec![root.to_path_buf()];
    while let Some(dir) = stack.pop() {
        for entry in fs::read_dir(&dir).unwrap() {
            let file: PathBuf = entry.unwrap().path();
            if file.is_dir() {
                stack.push(file);
                continue;
            }
            if file.extension().is_none_or(|e| e != "rs") {
                continue;
            }
            let rel = file.strip_prefix(root).unwrap();
            let mut path: Vec<String> = rel
                .iter()
                .map(|part| part.to_string_lossy().trim_end_matches(".rs").to_string())
                .collect();
            let last = path.last().unwrap().clone();
            if last == "mod" || (path.len() == 1 && last == "lib") {
                path.pop();
            }
            if path.len() == 1 && last == "main" {
                continue; // the binary is its own crate; it only uses the library
            }
            let text = without_tests(&fs::read_to_string(&file).unwrap());
            out.insert(path.clone(), Module { path, text });
        }
    }
    out
}

/// The source without its test modules and comments.
fn without_tests(text: &str) -> String {
    let mut out = String::new();
    let mut lines = text.lines().peekable();
    while let Some(line) = lines.next() {
        let trimmed = line.trim();
        if trimmed == "#[cfg(test)]" {
            if let Some(next) = lines.peek() {
                let next = next.trim_start();
                if next.starts_with("mod ") || next.starts_with("pub mod ") {
                    // A `mod x;` declaration or an inline block: skip to its end.
                    let first = lines.next().unwrap();
                    if !first.trim_end().ends_with(';') {
                        let mut depth =
                            first.matches('{').count() as i64 - first.matches('}').count() as i64;
                        while depth > 0 {
                            let Some(l) = lines.next() else { break };
                            depth += l.matches('{').count() as i64;
                            depth -= l.matches('}').count() as i64;
                        }
                    }
                    continue;
                }
            }
        }
        if trimmed.starts_with("//") {
            continue;
        }
        out.push_str(line);
        out.push('\n');
    }
    out
}

/// Every path the text names, as segments: `use` statements with their brace groups
/// expanded, and `crate::`/`super::`/`self::` paths in the code.
fn paths(text: &str) -> Vec<Vec<String>> {
    let mut out = Vec::new();
    let mut rest = text;
    while let Some(at) = rest.find("use ") {
        let before = rest[..at].chars().last();
        let after = &rest[at + 4..];
        rest = after;
        if before.is_some_and(|c| c.is_alphanumeric() || c == '_') {
            continue;
        }
        let Some(end) = after.find(';') else { break };
        let tree: String = after[..end]
            .chars()
            .filter(|c| !c.is_whitespace())
            .collect();
        expand(&tree, &mut Vec::new(), &mut out);
    }
    let bytes = text.as_bytes();
    for start in ["crate::", "super::", "self::"] {
        let mut from = 0;
        while let Some(at) = text[from..].find(start) {
            let at = from + at;
            from = at + start.len();
            if at > 0 && (bytes[at - 1].is_ascii_alphanumeric() || bytes[at - 1] == b'_') {
                continue;
            }
            let mut end = at;
            while end < bytes.len()
                && (bytes[end].is_ascii_alphanumeric() || bytes[end] == b'_' || bytes[end] == b':')
            {
                end += 1;
            }
            if text[at..end].ends_with("::") {
                continue; // a `use` brace group, read above
            }
            let segments: Vec<String> = text[at..end]
                .split("::")
                .filter(|s| !s.is_empty())
                .map(str::to_string)
                .collect();
            out.push(segments);
        }
    }
    out
}

/// Expands one `use` tree (`crate::a::{b, c::{d, e}}`) into its paths.
fn expand(tree: &str, prefix: &mut Vec<String>, out: &mut Vec<Vec<String>>) {
    let tree = tree.trim_start_matches("::");
    match tree.find('{') {
        None => {
            let mut path = prefix.clone();
            let tree = tree.split(" as ").next().unwrap_or(tree);
            path.extend(
                tree.split("::")
                    .filter(|s| !s.is_empty())
                    .map(str::to_string),
            );
            out.push(path);
        }
        Some(open) => {
            let head = &tree[..open];
            let close = tree.rfind('}').unwrap_or(tree.len());
            let inner = &tree[open + 1..close];
            let base = prefix.len();
            prefix.extend(
                head.split("::")
                    .filter(|s| !s.is_empty())
                    .map(str::to_string),
            );
            let mut depth = 0;
            let mut part = String::new();
            for c in inner.chars().chain(std::iter::once(',')) {
                match c {
                    '{' => depth += 1,
                    '}' => depth -= 1,
                    _ => {}
                }
                if c == ',' && depth == 0 {
                    if !part.is_empty() {
                        if part == "self" {
                            out.push(prefix.clone());
                        } else {
                            expand(&part, prefix, out);
                        }
                    }
                    part.clear();
                } else {
                    part.push(c);
                }
            }
            prefix.truncate(base);
        }
    }
}

/// Whether `text` defines an item called `name` (or declares a module of that name).
fn defines(text: &str, name: &str) -> bool {
    let kinds = [
        "struct",
        "enum",
        "fn",
        "const",
        "static",
        "trait",
        "type",
        "mod",
        "union",
        "macro_rules!",
    ];
    text.lines().any(|line| {
        let words: Vec<&str> = line
            .split(|c: char| !(c.is_alphanumeric() || c == '_' || c == '!'))
            .filter(|w| !w.is_empty())
            .collect();
        words
            .windows(2)
            .any(|w| kinds.contains(&w[0]) && w[1] == name)
    })
}

/// The file a path from module `from` lands in: the deepest module it names, then,
/// if the next segment is an item that module does not define itself, the module
/// below it that does.
fn resolve(
    all: &BTreeMap<Vec<String>, Module>,
    from: &[String],
    path: &[String],
) -> Option<Vec<String>> {
    let mut at: Vec<String> = match path.first()?.as_str() {
        "crate" => Vec::new(),
        "super" | "self" => from.to_vec(),
        _ => return None,
    };
    let mut segments = path.iter().peekable();
    let mut first = true;
    while let Some(seg) = segments.peek() {
        match seg.as_str() {
            "crate" if first => {}
            "self" => {}
            "super" => {
                at.pop()?;
            }
            _ => break,
        }
        first = false;
        segments.next();
    }
    for seg in segments.by_ref() {
        let mut next = at.clone();
        next.push(seg.clone());
        if all.contains_key(&next) {
            at = next;
            continue;
        }
        // `seg` is an item of `at`: find the file below `at` that defines it.
        let module = all.get(&at)?;
        if !defines(&module.text, seg) {
            let owners: Vec<&Vec<String>> = all
                .keys()
                .filter(|k| k.len() > at.len() && k.starts_with(&at))
                .filter(|k| defines(&all[*k].text, seg))
                .collect();
            if let [only] = owners.as_slice() {
                at = (*only).clone();
            }
        }
        break;
    }
    Some(at)
}

/// The module graph: module → the modules it imports (never itself).
fn graph(root: &Path) -> BTreeMap<Vec<String>, BTreeSet<Vec<String>>> {
    let all = modules(root);
    let mut edges = BTreeMap::new();
    for module in all.values() {
        let mut to = BTreeSet::new();
        for path in paths(&module.text) {
            if let Some(target) = resolve(&all, &module.path, &path) {
                if target != module.path && all.contains_key(&target) {
                    to.insert(target);
                }
            }
        }
        edges.insert(module.path.clone(), to);
    }
    edges
}

/// A cycle of the graph, if it has one (depth-first search).
fn cycle(edges: &BTreeMap<Vec<String>, BTreeSet<Vec<String>>>) -> Option<Vec<String>> {
    #[derive(Clone, Copy, PartialEq)]
    enum Mark {
        New,
        Open,
        Done,
    }
    fn visit<'a>(
        node: &'a Vec<String>,
        edges: &'a BTreeMap<Vec<String>, BTreeSet<Vec<String>>>,
        marks: &mut BTreeMap<&'a Vec<String>, Mark>,
        stack: &mut Vec<&'a Vec<String>>,
    ) -> Option<Vec<String>> {
        marks.insert(node, Mark::Open);
        stack.push(node);
        for next in &edges[node] {
            match marks[next] {
                Mark::Open => {
                    let from = stack.iter().position(|n| *n == next).unwrap();
                    let mut names: Vec<String> = stack[from..].iter().map(|n| name(n)).collect();
                    names.push(name(next));
                    return Some(names);
                }
                Mark::New => {
                    if let Some(found) = visit(next, edges, marks, stack) {
                        return Some(found);
                    }
                }
                Mark::Done => {}
            }
        }
        stack.pop();
        marks.insert(node, Mark::Done);
        None
    }
    let mut marks: BTreeMap<&Vec<String>, Mark> = edges.keys().map(|k| (k, Mark::New)).collect();
    for node in edges.keys() {
        if marks[node] == Mark::New {
            if let Some(found) = visit(node, edges, &mut marks, &mut Vec::new()) {
                return Some(found);
            }
        }
    }
    None
}

fn name(path: &[String]) -> String {
    if path.is_empty() {
        "crate".into()
    } else {
        path.join("::")
    }
}

fn crate_root(relative: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join(relative)
}

/// A crate root's own file (`lib.rs`) declares and re-exports everything: leave it out,
/// as the picture in docs/architecture.md does.
fn without_root(
    mut edges: BTreeMap<Vec<String>, BTreeSet<Vec<String>>>,
) -> BTreeMap<Vec<String>, BTreeSet<Vec<String>>> {
    edges.remove(&Vec::new());
    for to in edges.values_mut() {
        to.remove(&Vec::<String>::new());
    }
    edges
}

#[test]
fn the_server_crate_has_no_import_cycle() {
    let edges = without_root(graph(&crate_root("src")));
    assert!(edges.len() > 40, "read only {} modules", edges.len());
    if let Some(found) = cycle(&edges) {
        panic!("import cycle: {}", found.join(" -> "));
    }
}

#[test]
fn the_simulator_has_no_import_cycle() {
    let edges = without_root(graph(&crate_root("clients/rust/coax-sim/src")));
    assert!(edges.len() > 10, "read only {} modules", edges.len());
    if let Some(found) = cycle(&edges) {
        panic!("import cycle: {}", found.join(" -> "));
    }
}

/// limits ← model ← planner ← wire ← server: a layer imports only the layers below it.
#[test]
fn the_top_level_modules_keep_their_layers() {
    const LAYERS: [&str; 5] = ["limits", "model", "planner", "wire", "server"];
    let edges = graph(&crate_root("src"));
    for (from, to) in &edges {
        let Some(a) = from
            .first()
            .and_then(|m| LAYERS.iter().position(|l| l == m))
        else {
            continue;
        };
        for target in to {
            let Some(b) = target
                .first()
                .and_then(|m| LAYERS.iter().position(|l| l == m))
            else {
                continue;
            };
            assert!(
                b <= a,
                "{} imports {}, a layer above it",
                name(from),
                name(target)
            );
        }
    }
}

/// `numerics` (the vector math) and `limits` are leaves: they import nothing of the
/// crate, so every layer may build on them.
#[test]
fn numerics_and_limits_import_nothing_of_the_crate() {
    let edges = graph(&crate_root("src"));
    let mut read = 0;
    for (from, to) in &edges {
        if !matches!(
            from.first().map(String::as_str),
            Some("numerics" | "limits")
        ) {
            continue;
        }
        read += 1;
        for target in to {
            assert!(
                target.first() == from.first(),
                "{} imports {}",
                name(from),
                name(target)
            );
        }
    }
    assert!(read > 3, "read only {read} leaf modules");
}

/// The reader itself: a known cycle is found, a brace group is expanded.
#[test]
fn the_reader_finds_a_cycle_and_expands_groups() {
    let mut out = Vec::new();
    expand("crate::a::{b::{C,d},e}", &mut Vec::new(), &mut out);
    let got: Vec<String> = out.iter().map(|p| p.join("::")).collect();
    assert_eq!(got, ["crate::a::b::C", "crate::a::b::d", "crate::a::e"]);
    let a = vec!["a".to_string()];
    let b = vec!["b".to_string()];
    let mut edges = BTreeMap::new();
    edges.insert(a.clone(), BTreeSet::from([b.clone()]));
    edges.insert(b.clone(), BTreeSet::from([a.clone()]));
    assert!(cycle(&edges).is_some());
    edges.insert(b, BTreeSet::new());
    assert!(cycle(&edges).is_none());
}
