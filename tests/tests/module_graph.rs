//! The architecture's promises that `cargo` can check: no module cycles in any crate of the
//! workspace (ARCHITECTURE.md), and the report and campaign crates link neither iceoryx2
//! nor tokio (`cargo tree`).
//!
//! Module graph: for every module, its child modules (each with everything below it) are
//! nodes, and a child depends on a sibling when its code names it (`crate::a::...`,
//! `super::a::...`, `use crate::{a, b}`). Comments and `#[cfg(test)]` modules do not count.
//! A cycle among siblings is a failure naming the crate and the modules.

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

fn root() -> PathBuf {
    PathBuf::from(concat!(env!("CARGO_MANIFEST_DIR"), "/.."))
}

/// Source folders of the workspace's crates (`[workspace] members`).
fn crate_sources() -> Vec<(String, PathBuf)> {
    let text = std::fs::read_to_string(root().join("Cargo.toml")).unwrap();
    let t: toml::Table = text.parse().unwrap();
    t["workspace"]["members"]
        .as_array()
        .unwrap()
        .iter()
        .map(|m| {
            let m = m.as_str().unwrap();
            (m.to_string(), root().join(m).join("src"))
        })
        .filter(|(_, src)| src.is_dir())
        .collect()
}

/// Module path of a source file below `src` (`a/b.rs` and `a/b/mod.rs` are `a::b`); the
/// crate root and binaries are the empty path.
fn module_of(src: &Path, file: &Path) -> Option<Vec<String>> {
    let rel = file.strip_prefix(src).ok()?;
    let parts: Vec<String> = rel
        .iter()
        .map(|p| p.to_string_lossy().to_string())
        .collect();
    if parts.first().is_some_and(|p| p == "bin") {
        return None;
    }
    let mut m: Vec<String> = parts.clone();
    let last = m.pop()?;
    match last.as_str() {
        "lib.rs" | "main.rs" if m.is_empty() => {}
        "mod.rs" => {}
        f => m.push(f.trim_end_matches(".rs").to_string()),
    }
    Some(m)
}

fn rust_files(dir: &Path, out: &mut Vec<PathBuf>) {
    for e in std::fs::read_dir(dir).unwrap().flatten() {
        let p = e.path();
        if p.is_dir() {
            rust_files(&p, out);
        } else if p.extension().is_some_and(|x| x == "rs") {
            out.push(p);
        }
    }
}

/// The code of a file without comments, strings and its trailing `#[cfg(test)]` module.
fn code(text: &str) -> String {
    let text = match text.find("#[cfg(test)]\nmod ") {
        Some(i) => &text[..i],
        None => text,
    };
    let mut out = String::with_capacity(text.len());
    for line in text.lines() {
        let line = match line.find("//") {
            Some(i) => &line[..i],
            None => line,
        };
        // Drop string literals (a path in a message is not a dependency).
        let mut in_str = false;
        let mut prev = ' ';
        for c in line.chars() {
            if c == '"' && prev != '\\' {
                in_str = !in_str;
            } else if !in_str {
                out.push(c);
            }
            prev = c;
        }
        out.push('\n');
    }
    out
}

fn ident_char(c: char) -> bool {
    c.is_ascii_alphanumeric() || c == '_'
}

/// Paths a file's code names, each as a module path relative to the crate root.
fn references(code: &str, module: &[String]) -> Vec<Vec<String>> {
    let mut out = Vec::new();
    let bytes: Vec<char> = code.chars().collect();
    let mut i = 0;
    while i < bytes.len() {
        let starts_word = i == 0 || !ident_char(bytes[i - 1]);
        let rest: String = bytes[i..bytes.len().min(i + 8)].iter().collect();
        let base: Option<(Vec<String>, usize)> = if starts_word && rest.starts_with("crate::") {
            Some((Vec::new(), 7))
        } else if starts_word && rest.starts_with("super::") {
            // One or more `super::`.
            let mut m = module.to_vec();
            let mut j = i;
            loop {
                let r: String = bytes[j..bytes.len().min(j + 7)].iter().collect();
                if r != "super::" {
                    break;
                }
                m.pop();
                j += 7;
            }
            Some((m, j - i))
        } else {
            None
        };
        let Some((prefix, skip)) = base else {
            i += 1;
            continue;
        };
        let mut j = i + skip;
        if j < bytes.len() && bytes[j] == '{' {
            // A group: `crate::{a::X, b}`, nested groups flattened to their heads.
            let mut depth = 0;
            let mut item = String::new();
            while j < bytes.len() {
                let c = bytes[j];
                match c {
                    '{' => {
                        depth += 1;
                        if depth > 1 {
                            item.push(c);
                        }
                    }
                    '}' => {
                        depth -= 1;
                        if depth == 0 {
                            push_path(&mut out, &prefix, &item);
                            break;
                        }
                        item.push(c);
                    }
                    ',' if depth == 1 => {
                        push_path(&mut out, &prefix, &item);
                        item.clear();
                    }
                    _ => item.push(c),
                }
                j += 1;
            }
        } else {
            let mut item = String::new();
            while j < bytes.len() && (ident_char(bytes[j]) || bytes[j] == ':') {
                item.push(bytes[j]);
                j += 1;
            }
            push_path(&mut out, &prefix, &item);
        }
        i = j.max(i + 1);
    }
    out
}

fn push_path(out: &mut Vec<Vec<String>>, prefix: &[String], item: &str) {
    let mut p = prefix.to_vec();
    for seg in item.trim().split("::") {
        let seg: String = seg.chars().take_while(|c| ident_char(*c)).collect();
        if seg.is_empty() {
            break;
        }
        p.push(seg);
    }
    out.push(p);
}

/// Every cycle among sibling modules of one crate, as `a -> b -> a` (parent-qualified).
fn sibling_cycles(src: &Path) -> Vec<String> {
    let mut files = Vec::new();
    rust_files(src, &mut files);
    let mut modules: BTreeSet<Vec<String>> = BTreeSet::new();
    let mut refs: Vec<(Vec<String>, Vec<Vec<String>>)> = Vec::new();
    for f in &files {
        let Some(m) = module_of(src, f) else { continue };
        let text = std::fs::read_to_string(f).unwrap();
        refs.push((m.clone(), references(&code(&text), &m)));
        modules.insert(m);
    }
    // The longest known module a path starts with.
    let resolve = |p: &[String]| -> Vec<String> {
        (0..=p.len())
            .rev()
            .map(|n| p[..n].to_vec())
            .find(|c| modules.contains(c))
            .unwrap_or_default()
    };
    // Sibling edges: parent -> (child -> children it names).
    let mut edges: BTreeMap<Vec<String>, BTreeMap<String, BTreeSet<String>>> = BTreeMap::new();
    for (from, targets) in &refs {
        for t in targets {
            let to = resolve(t);
            // The common parent, and the two children of it the edge runs between.
            let common = from.iter().zip(&to).take_while(|(a, b)| a == b).count();
            if common >= from.len() || common >= to.len() {
                continue; // into an ancestor or a descendant: not between siblings
            }
            edges
                .entry(from[..common].to_vec())
                .or_default()
                .entry(from[common].clone())
                .or_default()
                .insert(to[common].clone());
        }
    }
    let mut cycles = Vec::new();
    for (parent, g) in &edges {
        // Depth-first search for a back edge.
        fn dfs(
            n: &str,
            g: &BTreeMap<String, BTreeSet<String>>,
            stack: &mut Vec<String>,
            done: &mut BTreeSet<String>,
            out: &mut Vec<Vec<String>>,
        ) {
            if let Some(i) = stack.iter().position(|s| s == n) {
                let mut c = stack[i..].to_vec();
                c.push(n.to_string());
                out.push(c);
                return;
            }
            if done.contains(n) {
                return;
            }
            stack.push(n.to_string());
            for m in g.get(n).into_iter().flatten() {
                dfs(m, g, stack, done, out);
            }
            stack.pop();
            done.insert(n.to_string());
        }
        let mut found = Vec::new();
        let mut done = BTreeSet::new();
        for n in g.keys() {
            dfs(n, g, &mut Vec::new(), &mut done, &mut found);
        }
        let at = if parent.is_empty() {
            String::new()
        } else {
            format!("{}::", parent.join("::"))
        };
        for c in found {
            cycles.push(
                c.iter()
                    .map(|m| format!("{at}{m}"))
                    .collect::<Vec<_>>()
                    .join(" -> "),
            );
        }
    }
    cycles
}

#[test]
fn no_crate_of_the_workspace_has_a_module_cycle() {
    let mut all = Vec::new();
    let crates = crate_sources();
    assert!(crates.len() >= 15, "{crates:?}");
    for (name, src) in crates {
        for c in sibling_cycles(&src) {
            all.push(format!("{name}: {c}"));
        }
    }
    assert!(all.is_empty(), "module cycles:\n{}", all.join("\n"));
}

#[test]
fn the_checker_sees_a_cycle_through_a_group_and_super() {
    let d = std::env::temp_dir().join(format!("ghv-modgraph-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(d.join("a")).unwrap();
    std::fs::write(d.join("lib.rs"), "mod a;\nmod b;\n").unwrap();
    std::fs::write(d.join("a/mod.rs"), "mod inner;\n").unwrap();
    std::fs::write(
        d.join("a/inner.rs"),
        "use crate::{b::Thing, other};\n// crate::c is only a comment\n",
    )
    .unwrap();
    std::fs::write(d.join("b.rs"), "fn f() { super::a::g() }\n").unwrap();
    let c = sibling_cycles(&d);
    assert_eq!(c, ["a -> b -> a"], "{c:?}");
    std::fs::write(d.join("b.rs"), "fn f() { let s = \"crate::a\"; }\n").unwrap();
    assert!(sibling_cycles(&d).is_empty());
    let _ = std::fs::remove_dir_all(&d);
}

/// `cargo tree` of `pkg`'s normal dependencies, one crate name per line.
fn dependencies(pkg: &str) -> BTreeSet<String> {
    let cargo = std::env::var("CARGO").unwrap_or_else(|_| "cargo".into());
    let out = std::process::Command::new(cargo)
        .current_dir(root())
        .args([
            "tree",
            "--offline",
            "-p",
            pkg,
            "-e",
            "normal",
            "--prefix",
            "none",
            "--format",
            "{p}",
        ])
        .output()
        .expect("cargo tree");
    assert!(
        out.status.success(),
        "cargo tree -p {pkg}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8_lossy(&out.stdout)
        .lines()
        .filter_map(|l| l.split_whitespace().next().map(str::to_string))
        .collect()
}

#[test]
fn report_and_campaign_link_neither_iceoryx2_nor_tokio() {
    for pkg in ["ghv-report", "ghv-campaign", "ghv-flight"] {
        let deps = dependencies(pkg);
        assert!(deps.contains("plant"), "{pkg}: {deps:?}");
        let ipc: Vec<&String> = deps
            .iter()
            .filter(|d| d.starts_with("iceoryx2") || *d == "tokio")
            .collect();
        assert!(ipc.is_empty(), "{pkg} links {ipc:?}");
    }
    // The node runtime links iceoryx2 but not tokio; the launcher tokio.
    let nodes = dependencies("ghv-nodes");
    assert!(
        nodes.contains("iceoryx2") && !nodes.contains("tokio"),
        "{nodes:?}"
    );
    assert!(dependencies("ghv-launcher").contains("tokio"));
}
