//! The architecture as a checked rule.
//!
//! - The tree shows the layers: `src/solver/` (the numerical method),
//!   `src/scene/` (scene format and set-up), `src/plot.rs` (the figure engine),
//!   `src/harness/` (running a case, the case store, sweeps, provenance, error
//!   measures, the exact-solution adapter) and `src/studies/` (one room per
//!   study, each using the harness only).
//! - Arrows only run down: nothing under `src/solver/` names the scene, plot,
//!   harness or study code, nor the `sphmood_reference` crate; the scene code
//!   names only the solver; the figure engine names no other room; the harness
//!   names no study; no study names another study.
//! - No import circle, counted between files (the graph of `crate::…`,
//!   `super::…` and `self::…` paths, `use` groups expanded, each resolved to the
//!   longest module it names) and between folders (inside each folder, its
//!   files and sub-folders as single nodes).
//! - No function in `src/` over [`MAX_FN_LINES`] lines outside unit tests.
//! - No mutable process-wide static in `src/solver/` (atomics, locks, cells,
//!   `static mut`) beyond per-thread scratch inside `thread_local!`.
//! - The exact solutions stay independent of the solver (STYLE.md "reference
//!   solutions in their own crate that the solver never imports"): the
//!   reference crate does not depend on `sphmood`.
//!
//! Every check is a function of a source tree, so the tests below also run it
//! on small synthetic trees and show that it catches what it looks for.

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

/// The longest function allowed outside tests, in lines from the `fn` line to
/// its closing brace.
const MAX_FN_LINES: usize = 150;

fn crate_root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn read_in(root: &Path, rel: &str) -> String {
    let path = root.join(rel);
    std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

fn read(rel: &str) -> String {
    read_in(&crate_root(), rel)
}

/// Every `.rs` file below `root/dir`, relative to `root`, sorted.
fn rust_files_in(root: &Path, dir: &str) -> Vec<String> {
    fn walk(root: &Path, d: &Path, out: &mut Vec<String>) {
        for e in std::fs::read_dir(d).unwrap_or_else(|e| panic!("{}: {e}", d.display())) {
            let p: PathBuf = e.unwrap().path();
            if p.is_dir() {
                walk(root, &p, out);
            } else if p.extension().is_some_and(|x| x == "rs") {
                out.push(
                    p.strip_prefix(root)
                        .unwrap()
                        .to_string_lossy()
                        .replace('\\', "/"),
                );
            }
        }
    }
    let mut out = Vec::new();
    walk(root, &root.join(dir), &mut out);
    out.sort();
    out
}

fn rust_files(dir: &str) -> Vec<String> {
    rust_files_in(&crate_root(), dir)
}

/// The source with comments, string and character literals replaced by spaces
/// (newlines kept, so byte offsets and line numbers stay those of the file).
fn blank(src: &str) -> String {
    let b: Vec<char> = src.chars().collect();
    let mut out: Vec<char> = Vec::with_capacity(b.len());
    let mut i = 0;
    let keep = |c: char| if c == '\n' { '\n' } else { ' ' };
    while i < b.len() {
        let c = b[i];
        let next = b.get(i + 1).copied();
        if c == '/' && next == Some('/') {
            while i < b.len() && b[i] != '\n' {
                out.push(' ');
                i += 1;
            }
        } else if c == '/' && next == Some('*') {
            let mut depth = 0;
            while i < b.len() {
                if b[i] == '/' && b.get(i + 1) == Some(&'*') {
                    depth += 1;
                    out.push(' ');
                    out.push(' ');
                    i += 2;
                } else if b[i] == '*' && b.get(i + 1) == Some(&'/') {
                    depth -= 1;
                    out.push(' ');
                    out.push(' ');
                    i += 2;
                    if depth == 0 {
                        break;
                    }
                } else {
                    out.push(keep(b[i]));
                    i += 1;
                }
            }
        } else if c == 'r'
            && (next == Some('"') || next == Some('#'))
            && (i == 0 || !(b[i - 1].is_alphanumeric() || b[i - 1] == '_'))
        {
            // A raw string r"…" or r#"…"#.
            let mut j = i + 1;
            let mut hashes = 0;
            while b.get(j) == Some(&'#') {
                hashes += 1;
                j += 1;
            }
            if b.get(j) != Some(&'"') {
                out.push(c);
                i += 1;
                continue;
            }
            out.extend(std::iter::repeat_n(' ', j + 1 - i));
            i = j + 1;
            while i < b.len() {
                if b[i] == '"' && (1..=hashes).all(|k| b.get(i + k) == Some(&'#')) {
                    out.extend(std::iter::repeat_n(' ', hashes + 1));
                    i += hashes + 1;
                    break;
                }
                out.push(keep(b[i]));
                i += 1;
            }
        } else if c == '"' {
            out.push(' ');
            i += 1;
            while i < b.len() {
                if b[i] == '\\' {
                    out.push(' ');
                    if let Some(&e) = b.get(i + 1) {
                        out.push(keep(e));
                    }
                    i += 2;
                } else if b[i] == '"' {
                    out.push(' ');
                    i += 1;
                    break;
                } else {
                    out.push(keep(b[i]));
                    i += 1;
                }
            }
        } else if c == '\'' {
            // A character literal ('x', '\n', '\u{..}') or a lifetime ('a).
            if next == Some('\\') {
                // Skip the escaped character itself: '\'' and '\\' end later.
                let mut j = i + 3;
                while j < b.len() && b[j] != '\'' {
                    j += 1;
                }
                out.extend(std::iter::repeat_n(' ', j.min(b.len() - 1) + 1 - i));
                i = j + 1;
            } else if b.get(i + 2) == Some(&'\'') {
                out.extend([' ', ' ', ' ']);
                i += 3;
            } else {
                out.push(c);
                i += 1;
            }
        } else {
            out.push(c);
            i += 1;
        }
    }
    out.into_iter().collect()
}

/// The part of a file that is not unit tests (up to its first `#[cfg(test)]`).
fn non_test(src: &str) -> &str {
    src.split("#[cfg(test)]").next().unwrap_or("")
}

/// Lines of Rust source that name the reference crate (in code or comments).
fn mentions_reference(src: &str) -> Vec<(usize, String)> {
    src.lines()
        .enumerate()
        .filter(|(_, l)| l.contains("sphmood_reference"))
        .map(|(k, l)| (k + 1, l.trim().to_string()))
        .collect()
}

/// The module path of a library file: `src/solver/mood/mod.rs` → `solver::mood`.
fn module_of(file: &str) -> String {
    let p = file.trim_start_matches("src/").trim_end_matches(".rs");
    let p = p.strip_suffix("/mod").unwrap_or(p);
    if p == "lib" || p == "mod" {
        String::new()
    } else {
        p.replace('/', "::")
    }
}

fn is_ident(c: char) -> bool {
    c.is_ascii_alphanumeric() || c == '_'
}

/// Parses a path tree at the start of `s` (after a `crate::`, `super::` or
/// `self::`): identifiers joined by `::`, `{…}` groups of subtrees, `*`.
/// Returns every full path it spells, each as its segments.
fn path_tree(s: &[char]) -> Vec<Vec<String>> {
    fn tree(s: &[char], i: &mut usize) -> Vec<Vec<String>> {
        let skip_ws = |i: &mut usize| {
            while *i < s.len() && s[*i].is_whitespace() {
                *i += 1;
            }
        };
        skip_ws(i);
        if *i < s.len() && s[*i] == '{' {
            *i += 1;
            let mut all = Vec::new();
            loop {
                skip_ws(i);
                if *i >= s.len() {
                    return all;
                }
                if s[*i] == '}' {
                    *i += 1;
                    return all;
                }
                if s[*i] == ',' {
                    *i += 1;
                    continue;
                }
                let before = *i;
                let sub = tree(s, i);
                all.extend(sub);
                // Skip `as name` and anything else up to the next separator.
                while *i < s.len() && s[*i] != ',' && s[*i] != '}' {
                    *i += 1;
                }
                if *i == before {
                    *i += 1;
                }
            }
        }
        let start = *i;
        while *i < s.len() && is_ident(s[*i]) {
            *i += 1;
        }
        if *i == start {
            // `*` or something that ends the path.
            if *i < s.len() && s[*i] == '*' {
                *i += 1;
            }
            return vec![Vec::new()];
        }
        let head: String = s[start..*i].iter().collect();
        let save = *i;
        let mut j = *i;
        while j < s.len() && s[j].is_whitespace() {
            j += 1;
        }
        if j + 1 < s.len() && s[j] == ':' && s[j + 1] == ':' {
            *i = j + 2;
            let rest = tree(s, i);
            return rest
                .into_iter()
                .map(|mut r| {
                    r.insert(0, head.clone());
                    r
                })
                .collect();
        }
        *i = save;
        vec![vec![head]]
    }
    let mut i = 0;
    tree(s, &mut i)
}

/// The modules a file's code names, each as a module path relative to the
/// crate root; `module` is the file's own module, `modules` every module of
/// the crate.
fn references(code: &str, module: &str, modules: &BTreeSet<String>) -> BTreeSet<String> {
    let chars: Vec<char> = code.chars().collect();
    let own: Vec<String> = if module.is_empty() {
        Vec::new()
    } else {
        module.split("::").map(str::to_string).collect()
    };
    let mut found = BTreeSet::new();
    let mut i = 0;
    while i < chars.len() {
        let at_start = i == 0 || !(is_ident(chars[i - 1]) || chars[i - 1] == ':');
        let word = |w: &str| {
            let w: Vec<char> = w.chars().collect();
            chars[i..].starts_with(&w)
        };
        let (base, len) = if at_start && word("crate::") {
            (Vec::new(), "crate::".len())
        } else if at_start && word("self::") {
            (own.clone(), "self::".len())
        } else if at_start && word("super::") {
            // Each `super::` climbs one module.
            let mut base = own.clone();
            let mut k = i;
            while chars[k..].starts_with(&"super::".chars().collect::<Vec<_>>()) {
                base.pop();
                k += "super::".len();
            }
            (base, k - i)
        } else {
            i += 1;
            continue;
        };
        for tail in path_tree(&chars[i + len..]) {
            let mut full = base.clone();
            full.extend(tail.into_iter().filter(|s| s != "self"));
            if let Some(target) = (0..=full.len())
                .rev()
                .map(|n| full[..n].join("::"))
                .find(|c| modules.contains(c))
            {
                if target != module {
                    found.insert(target);
                }
            }
        }
        i += len;
    }
    found
}

/// The library's file graph under `root/src` (binaries aside): for each module,
/// the other modules its code names outside unit tests.
fn module_graph_in(root: &Path) -> BTreeMap<String, BTreeSet<String>> {
    let files: Vec<String> = rust_files_in(root, "src")
        .into_iter()
        .filter(|f| !f.starts_with("src/bin/"))
        .collect();
    let modules: BTreeSet<String> = files.iter().map(|f| module_of(f)).collect();
    files
        .iter()
        .map(|f| {
            let m = module_of(f);
            let text = read_in(root, f);
            let code = blank(non_test(&text));
            let to = references(&code, &m, &modules);
            (m, to)
        })
        .collect()
}

fn module_graph() -> BTreeMap<String, BTreeSet<String>> {
    module_graph_in(&crate_root())
}

/// A cycle of `g`, if it has one, as the nodes along it.
fn find_cycle(g: &BTreeMap<String, BTreeSet<String>>) -> Option<Vec<String>> {
    fn visit(
        m: &str,
        g: &BTreeMap<String, BTreeSet<String>>,
        colour: &mut BTreeMap<String, u8>,
        stack: &mut Vec<String>,
    ) -> Option<Vec<String>> {
        colour.insert(m.to_string(), 1);
        stack.push(m.to_string());
        for t in g.get(m).into_iter().flatten() {
            match colour.get(t.as_str()).copied().unwrap_or(0) {
                0 => {
                    if let Some(c) = visit(t, g, colour, stack) {
                        return Some(c);
                    }
                }
                1 => {
                    let from = stack.iter().position(|s| s == t).unwrap();
                    let mut c = stack[from..].to_vec();
                    c.push(t.clone());
                    return Some(c);
                }
                _ => {}
            }
        }
        stack.pop();
        colour.insert(m.to_string(), 2);
        None
    }
    let mut colour = BTreeMap::new();
    for m in g.keys() {
        if colour.get(m.as_str()).copied().unwrap_or(0) == 0 {
            if let Some(c) = visit(m, g, &mut colour, &mut Vec::new()) {
                return Some(c);
            }
        }
    }
    None
}

/// For every folder module of the file graph, the graph between its children
/// (its files and its sub-folders, each sub-folder one node with everything
/// below it; the folder's own `mod.rs` a node of its own).
fn folder_graphs(
    g: &BTreeMap<String, BTreeSet<String>>,
) -> BTreeMap<String, BTreeMap<String, BTreeSet<String>>> {
    let folders: BTreeSet<String> = g
        .keys()
        .filter(|m| {
            g.keys()
                .any(|n| n.starts_with(&format!("{m}::")) || m.is_empty())
        })
        .cloned()
        .collect();
    // The child of `folder` that holds `m` (or `m` itself for the folder's own file).
    let child = |folder: &str, m: &str| -> Option<String> {
        if m == folder {
            return Some(m.to_string());
        }
        let rest = if folder.is_empty() {
            m
        } else {
            m.strip_prefix(&format!("{folder}::"))?
        };
        let first = rest.split("::").next().unwrap();
        Some(if folder.is_empty() {
            first.to_string()
        } else {
            format!("{folder}::{first}")
        })
    };
    folders
        .iter()
        .map(|f| {
            let mut fg: BTreeMap<String, BTreeSet<String>> = BTreeMap::new();
            for (m, to) in g {
                let Some(a) = child(f, m) else { continue };
                let e = fg.entry(a.clone()).or_default();
                for t in to {
                    if let Some(b) = child(f, t) {
                        if b != a {
                            e.insert(b);
                        }
                    }
                }
            }
            (f.clone(), fg)
        })
        .collect()
}

/// Every circle of the tree at `root`: between files, then inside each folder
/// between its children.
fn circles_in(root: &Path) -> Vec<String> {
    let g = module_graph_in(root);
    let mut out = Vec::new();
    if let Some(c) = find_cycle(&g) {
        out.push(format!("files: {}", c.join(" -> ")));
    }
    for (folder, fg) in folder_graphs(&g) {
        if let Some(c) = find_cycle(&fg) {
            let name = if folder.is_empty() { "crate" } else { &folder };
            out.push(format!("inside {name}: {}", c.join(" -> ")));
        }
    }
    out
}

/// Functions longer than `max` lines in a source text outside unit tests:
/// `(name, first line, lines)`.
fn long_functions(src: &str, max: usize) -> Vec<(String, usize, usize)> {
    let code: Vec<char> = blank(non_test(src)).chars().collect();
    let line_at = |k: usize| code[..k].iter().filter(|&&c| c == '\n').count() + 1;
    let mut out = Vec::new();
    let mut i = 0;
    while i + 3 < code.len() {
        let boundary = i == 0 || !is_ident(code[i - 1]);
        if boundary && code[i..].starts_with(&['f', 'n', ' ']) {
            let mut j = i + 3;
            let name_start = j;
            while j < code.len() && is_ident(code[j]) {
                j += 1;
            }
            let name: String = code[name_start..j].iter().collect();
            // The body opens at the first `{` before a `;` (a declaration without a body).
            while j < code.len() && code[j] != '{' && code[j] != ';' {
                j += 1;
            }
            if j < code.len() && code[j] == '{' && !name.is_empty() {
                let mut depth = 0usize;
                while j < code.len() {
                    match code[j] {
                        '{' => depth += 1,
                        '}' => {
                            depth -= 1;
                            if depth == 0 {
                                break;
                            }
                        }
                        _ => {}
                    }
                    j += 1;
                }
                let (first, last) = (line_at(i), line_at(j.min(code.len() - 1)));
                if last + 1 - first > max {
                    out.push((name, first, last + 1 - first));
                }
            }
            i += 3;
        } else {
            i += 1;
        }
    }
    out
}

/// Statics outside `thread_local!` that can change while the process runs:
/// `static mut`, atomics, locks, cells, lazies. `(line, declaration)`.
fn mutable_statics(src: &str) -> Vec<(usize, String)> {
    let code = blank(non_test(src));
    let chars: Vec<char> = code.chars().collect();
    // Spans of `thread_local! { … }`.
    let mut scratch = Vec::new();
    for (k, _) in code.match_indices("thread_local!") {
        let ck = code[..k].chars().count();
        let mut j = ck;
        while j < chars.len() && chars[j] != '{' {
            j += 1;
        }
        let mut depth = 0;
        let start = j;
        while j < chars.len() {
            if chars[j] == '{' {
                depth += 1;
            } else if chars[j] == '}' {
                depth -= 1;
                if depth == 0 {
                    break;
                }
            }
            j += 1;
        }
        scratch.push((start, j));
    }
    let interior = [
        "Atomic", "Mutex", "RwLock", "OnceLock", "OnceCell", "Cell<", "LazyLock", "Lazy<",
    ];
    let mut out = Vec::new();
    let mut i = 0;
    let word: Vec<char> = "static ".chars().collect();
    while i + word.len() < chars.len() {
        // Not the `static` of a lifetime (`&'static str`).
        let boundary = i == 0 || !(is_ident(chars[i - 1]) || chars[i - 1] == '\'');
        if boundary && chars[i..].starts_with(&word) {
            let mut j = i;
            while j < chars.len() && chars[j] != '=' && chars[j] != ';' {
                j += 1;
            }
            let decl: String = chars[i..j].iter().collect();
            let in_scratch = scratch.iter().any(|&(a, b)| a < i && i < b);
            let is_mut = decl
                .trim_start_matches("static ")
                .trim_start()
                .starts_with("mut ");
            if !in_scratch && (is_mut || interior.iter().any(|w| decl.contains(w))) {
                let line = chars[..i].iter().filter(|&&c| c == '\n').count() + 1;
                out.push((line, decl.split_whitespace().collect::<Vec<_>>().join(" ")));
            }
            i = j;
        } else {
            i += 1;
        }
    }
    out
}

fn room(module: &str) -> &str {
    module.split("::").next().unwrap_or("")
}

// ---- the rules, on this tree ----

#[test]
fn the_tree_shows_the_layers() {
    let solver = rust_files("src/solver");
    for f in [
        "src/solver/physics.rs",
        "src/solver/kernel.rs",
        "src/solver/neighbors.rs",
        "src/solver/particles.rs",
        "src/solver/mls.rs",
        "src/solver/flux.rs",
        "src/solver/settings.rs",
        "src/solver/sph_ale/mod.rs",
        "src/solver/mood/mod.rs",
        "src/solver/mood/detectors.rs",
        "src/solver/time.rs",
        "src/solver/av_sph.rs",
    ] {
        assert!(solver.contains(&f.to_string()), "{f} missing: {solver:?}");
    }
    let top: Vec<String> = std::fs::read_dir(crate_root().join("src"))
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    let mut top = top;
    top.sort();
    assert_eq!(
        top,
        [
            "bin", "harness", "lib.rs", "plot.rs", "scene", "solver", "studies"
        ],
        "the rooms at the top of src/"
    );
}

#[test]
fn solver_files_never_name_the_harness_or_the_reference_crate() {
    let files = rust_files("src/solver");
    assert!(files.len() >= 12, "{files:?}");
    for f in files {
        let src = read(&f);
        assert!(src.len() > 200, "{f} is (nearly) empty");
        let hits = mentions_reference(&src);
        assert!(hits.is_empty(), "{f} names sphmood_reference: {hits:?}");
        let code = blank(&src);
        for (k, line) in code.lines().enumerate() {
            for banned in [
                "crate::scene",
                "crate::harness",
                "crate::studies",
                "crate::plot",
                "sphmood::",
            ] {
                assert!(
                    !line.contains(banned),
                    "{f}:{} names `{banned}` (the solver must not see the harness): {}",
                    k + 1,
                    line.trim()
                );
            }
        }
    }
}

/// Which rooms each room may name.
fn allowed_rooms() -> BTreeMap<&'static str, &'static [&'static str]> {
    BTreeMap::from([
        ("solver", &["solver"][..]),
        ("scene", &["solver", "scene"][..]),
        ("plot", &["plot"][..]),
        ("harness", &["solver", "scene", "plot", "harness"][..]),
        (
            "studies",
            &["solver", "scene", "plot", "harness", "studies"][..],
        ),
        ("", &["solver", "scene", "plot", "harness", "studies"][..]),
    ])
}

/// The arrows of `g` that break the room rules: a room naming one above it,
/// or a study naming another study.
fn upward_arrows(g: &BTreeMap<String, BTreeSet<String>>) -> Vec<String> {
    let allowed = allowed_rooms();
    let mut bad = Vec::new();
    for (m, to) in g {
        let Some(ok) = allowed.get(room(m)) else {
            bad.push(format!("`{m}` is in no known room"));
            continue;
        };
        for t in to {
            if !ok.contains(&room(t)) {
                bad.push(format!("`{m}` names `{t}`: an arrow running back up"));
            }
            // studies::a (and below) may name studies (the folder's own
            // module, shared by none) only within its own study.
            let study = |x: &str| x.split("::").nth(1).map(str::to_string);
            if room(m) == "studies" && room(t) == "studies" && study(t).is_some() {
                if study(m) != study(t) {
                    bad.push(format!("`{m}` names `{t}`: a study using another study"));
                }
            }
        }
    }
    bad
}

#[test]
fn arrows_only_run_down_between_rooms() {
    let bad = upward_arrows(&module_graph());
    assert!(bad.is_empty(), "{}", bad.join("\n"));
}

#[test]
fn no_import_circle_between_files_or_folders() {
    let g = module_graph();
    assert!(g.len() > 20, "{g:?}");
    let circles = circles_in(&crate_root());
    assert!(
        circles.is_empty(),
        "import circles:\n{}",
        circles.join("\n")
    );
}

/// No function in `src/` is over [`MAX_FN_LINES`] lines (from its `fn` line
/// to its closing brace; unit tests aside), issue 25 item 3.
#[test]
fn no_function_over_the_limit_outside_tests() {
    let mut long = Vec::new();
    for f in rust_files("src") {
        for (name, line, n) in long_functions(&read(&f), MAX_FN_LINES) {
            long.push(format!("{f}:{line} fn {name}: {n} lines"));
        }
    }
    assert!(
        long.is_empty(),
        "functions over {MAX_FN_LINES} lines:\n{}",
        long.join("\n")
    );
}

#[test]
fn no_mutable_static_in_the_solver() {
    let mut found = Vec::new();
    for f in rust_files("src/solver") {
        for (line, decl) in mutable_statics(&read(&f)) {
            found.push(format!("{f}:{line}: {decl}"));
        }
    }
    assert!(
        found.is_empty(),
        "process-wide mutable state in the solver (pass it in instead):\n{}",
        found.join("\n")
    );
}

/// The graph sees real arrows: the runner names the solver's time loop and the
/// scene; the MOOD pass names its detectors; `super::` resolves to the module
/// it names.
#[test]
fn the_graph_sees_the_arrows_it_checks() {
    let g = module_graph();
    let run = g
        .iter()
        .find(|(m, _)| m.starts_with("harness::run"))
        .map(|(_, t)| t.clone())
        .expect("a harness::run module");
    assert!(run.iter().any(|t| t.starts_with("solver::time")), "{run:?}");
    assert!(run.iter().any(|t| t.starts_with("scene")), "{run:?}");
    assert!(g["solver::mood"].contains("solver::mood::detectors"));
    assert_eq!(module_of("src/solver/mood/mod.rs"), "solver::mood");
    assert_eq!(module_of("src/lib.rs"), "");
}

// ---- the checks themselves, on synthetic trees ----

/// A throw-away tree of files under a fresh temporary directory.
struct Tree(PathBuf);

impl Tree {
    fn new(tag: &str, files: &[(&str, &str)]) -> Tree {
        let root = std::env::temp_dir().join(format!("sphmood-arch-{tag}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&root);
        for (rel, text) in files {
            let p = root.join(rel);
            std::fs::create_dir_all(p.parent().unwrap()).unwrap();
            std::fs::write(p, text).unwrap();
        }
        Tree(root)
    }
}

impl Drop for Tree {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}

#[test]
fn a_planted_file_circle_through_super_is_caught() {
    // study::a names study::b through `super::b`, and b names a through a use group.
    let t = Tree::new(
        "files",
        &[
            ("src/lib.rs", "pub mod study;\n"),
            (
                "src/study/mod.rs",
                "pub mod a;\npub mod b;\npub fn helper() {}\n",
            ),
            ("src/study/a.rs", "use super::b::Args;\npub fn run() {}\n"),
            (
                "src/study/b.rs",
                "use crate::study::{a::run, helper};\npub struct Args;\n",
            ),
        ],
    );
    let g = module_graph_in(&t.0);
    assert!(g["study::a"].contains("study::b"), "{g:?}");
    assert!(g["study::b"].contains("study::a"), "{g:?}");
    assert!(g["study::b"].contains("study"), "{g:?}");
    let c = circles_in(&t.0);
    assert!(c.iter().any(|c| c.starts_with("files:")), "{c:?}");
    // Without the back arrow there is none.
    let t = Tree::new(
        "files-ok",
        &[
            ("src/lib.rs", "pub mod study;\n"),
            (
                "src/study/mod.rs",
                "pub mod a;\npub mod b;\npub fn helper() {}\n",
            ),
            ("src/study/a.rs", "use super::b::Args;\npub fn run() {}\n"),
            ("src/study/b.rs", "use super::helper;\npub struct Args;\n"),
        ],
    );
    assert!(circles_in(&t.0).is_empty(), "{:?}", circles_in(&t.0));
}

#[test]
fn a_planted_folder_circle_is_caught() {
    // No circle between files: settings -> mood::detectors, mood (mod.rs) -> settings.
    // Between the folder `mood/` and the file `settings.rs` there is one.
    let t = Tree::new(
        "folders",
        &[
            ("src/lib.rs", "pub mod solver;\n"),
            ("src/solver/mod.rs", "pub mod mood;\npub mod settings;\n"),
            (
                "src/solver/mood/mod.rs",
                "pub mod detectors;\nuse crate::solver::settings::Params;\nuse self::detectors::Chain;\n",
            ),
            ("src/solver/mood/detectors.rs", "pub struct Chain;\n"),
            (
                "src/solver/settings.rs",
                "use crate::solver::mood::detectors::Chain;\npub struct Params(Chain);\n",
            ),
        ],
    );
    let g = module_graph_in(&t.0);
    assert!(find_cycle(&g).is_none(), "{g:?}");
    let c = circles_in(&t.0);
    assert_eq!(c.len(), 1, "{c:?}");
    assert!(c[0].starts_with("inside solver:"), "{c:?}");
    assert!(c[0].contains("solver::mood") && c[0].contains("solver::settings"));
}

#[test]
fn paths_in_comments_and_strings_are_not_arrows() {
    let t = Tree::new(
        "comments",
        &[
            ("src/lib.rs", "pub mod a;\npub mod b;\n"),
            (
                "src/a.rs",
                "//! See [`crate::b`].\nfn f() { let s = \"crate::b\"; /* crate::b */ let c = '{'; let q = '\\''; let d = \"a\\\"b{crate::b\"; }\n",
            ),
            ("src/b.rs", "use crate::a;\n"),
        ],
    );
    let g = module_graph_in(&t.0);
    assert!(g["a"].is_empty(), "{g:?}");
    assert!(g["b"].contains("a"));
}

#[test]
fn the_length_check_counts_a_function_to_its_closing_brace() {
    // `short` spans 150 lines (the limit), `long` 151.
    let body = "    let x = 1;\n".repeat(148);
    let src = format!(
        "fn short() {{\n{body}}}\nfn long() {{\n{body}    let s = \"}}\";\n}}\ntrait T {{ fn decl(&self); }}\n#[cfg(test)]\nmod tests {{ fn t() {{\n{body}{body}}} }}\n"
    );
    let long = long_functions(&src, MAX_FN_LINES);
    assert_eq!(long, vec![("long".to_string(), 151, 151)]);
}

#[test]
fn the_static_check_tells_state_from_constants_and_scratch() {
    let src = "\
static THRESHOLD: AtomicUsize = AtomicUsize::new(4);
static mut COUNT: u32 = 0;
static LABEL: std::sync::Mutex<String> = std::sync::Mutex::new(String::new());
static TABLE: [u8; 3] = [1, 2, 3];
const NAME: &'static str = \"x\";
fn f(s: &'static str) {}
thread_local! {
    static WORK: std::cell::RefCell<Vec<f64>> = const { std::cell::RefCell::new(Vec::new()) };
}
";
    let found: Vec<usize> = mutable_statics(src).into_iter().map(|(l, _)| l).collect();
    assert_eq!(found, vec![1, 2, 3]);
}

/// Dependencies on the crate `sphmood` declared in a Cargo manifest: a key
/// `sphmood` in any `[*dependencies]` table (`sphmood = …`, `sphmood.path = …`),
/// a `[*dependencies.sphmood]` table, or a renamed `package = "sphmood"`.
fn depends_on_sphmood(manifest: &str) -> Vec<String> {
    let mut found = Vec::new();
    let mut in_deps = false;
    for line in manifest.lines() {
        let l = line.split('#').next().unwrap_or("").trim();
        if l.starts_with('[') {
            let table = l.trim_matches(|c| c == '[' || c == ']').trim();
            in_deps = table.contains("dependencies");
            if in_deps && table.split('.').any(|part| part.trim() == "sphmood") {
                found.push(line.to_string());
            }
            continue;
        }
        if !in_deps {
            continue;
        }
        let key = l
            .split(['=', '.'])
            .next()
            .unwrap_or("")
            .trim()
            .trim_matches('"');
        let renamed = l.replace(' ', "").contains("package=\"sphmood\"");
        if key == "sphmood" || renamed {
            found.push(line.to_string());
        }
    }
    found
}

/// The scan finds what it looks for: the exact adapter does import the
/// reference crate.
#[test]
fn the_scan_sees_the_adapter_import() {
    let adapter: Vec<String> = rust_files("src/harness")
        .into_iter()
        .filter(|f| !mentions_reference(&read(f)).is_empty())
        .collect();
    assert!(
        !adapter.is_empty(),
        "no harness file names the reference crate"
    );
    assert!(!mentions_reference("use sphmood_reference::riemann::X;").is_empty());
}

#[test]
fn reference_crate_does_not_depend_on_sphmood() {
    let manifest = read("reference/Cargo.toml");
    assert!(
        manifest.contains("name = \"sphmood-reference\""),
        "{manifest}"
    );
    assert!(manifest.contains("[dependencies]"), "{manifest}");
    let hits = depends_on_sphmood(&manifest);
    assert!(
        hits.is_empty(),
        "reference/Cargo.toml depends on sphmood: {hits:?}"
    );
}

/// The manifest check recognises every way of declaring the dependency, and not
/// the reference crate's own name or the root manifest's `sphmood-reference`.
#[test]
fn the_manifest_check_recognises_a_dependency_on_sphmood() {
    for m in [
        "[dependencies]\nsphmood = { path = \"..\" }\n",
        "[dependencies]\nrayon = \"1\"\nsphmood.path = \"..\"\n",
        "[dev-dependencies]\nsphmood = \"0.1\"\n",
        "[dependencies.sphmood]\npath = \"..\"\n",
        "[target.'cfg(unix)'.dependencies]\nsphmood = { path = \"..\" }\n",
        "[dependencies]\nsolver = { package = \"sphmood\", path = \"..\" }\n",
    ] {
        assert!(!depends_on_sphmood(m).is_empty(), "missed: {m}");
    }
    for m in [
        "[package]\nname = \"sphmood\"\n",
        "[dependencies]\nsphmood-reference = { path = \"reference\" }\n",
        "[dependencies]\n# sphmood = { path = \"..\" }\n",
    ] {
        assert!(depends_on_sphmood(m).is_empty(), "false alarm: {m}");
    }
    // The root manifest does depend on the reference crate, not the reverse.
    assert!(depends_on_sphmood(&read("Cargo.toml")).is_empty());
}
