//! The architecture as a checked rule.
//!
//! - The tree shows the layers: `src/solver/` (the numerical method),
//!   `src/scene/` (scene format and set-up), `src/plot.rs` (the figure engine)
//!   `src/harness/` (runner, case store, provenance, analysis) and
//!   `src/studies/` (the studies, on the harness).
//! - Arrows only run down: nothing under `src/solver/` names the scene, plot or
//!   harness or studies code, nor the `sphmood_reference` crate; the scene code names only
//!   the solver; the figure engine names no other room.
//! - No import loop between files: the graph of `crate::…` and `super::`
//!   references between the library's files has no cycle.
//! - The exact solutions stay independent of the solver (STYLE.md "reference
//!   solutions in their own crate that the solver never imports"): the
//!   reference crate does not depend on `sphmood`.

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

fn read(rel: &str) -> String {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join(rel);
    std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

/// Every `.rs` file below `dir` (relative to the crate root), sorted.
fn rust_files(dir: &str) -> Vec<String> {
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
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let mut out = Vec::new();
    walk(root, &root.join(dir), &mut out);
    out.sort();
    out
}

/// The code lines of a source file (comment lines dropped), tests included.
fn code_lines(src: &str) -> Vec<(usize, String)> {
    src.lines()
        .enumerate()
        .filter(|(_, l)| !l.trim_start().starts_with("//"))
        .map(|(k, l)| (k + 1, l.to_string()))
        .collect()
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
    let p = p.trim_end_matches("/mod").trim_end_matches("mod");
    if p == "lib" {
        String::new()
    } else {
        p.trim_end_matches('/').replace('/', "::")
    }
}

/// The library's file graph: for each module, the other modules its code names
/// through `crate::…` paths (resolved to the longest module prefix) or `super::`,
/// outside unit tests.
fn module_graph() -> BTreeMap<String, BTreeSet<String>> {
    let files: Vec<String> = rust_files("src")
        .into_iter()
        .filter(|f| !f.starts_with("src/bin/"))
        .collect();
    let modules: BTreeSet<String> = files.iter().map(|f| module_of(f)).collect();
    let mut graph = BTreeMap::new();
    for f in &files {
        let m = module_of(f);
        let mut to = BTreeSet::new();
        // Unit-test modules (`#[cfg(test)]` on) are left out: their `super::`
        // is the file itself.
        let text = read(f);
        let body = text.split("#[cfg(test)]").next().unwrap_or("");
        for (_, line) in code_lines(body) {
            for (k, _) in line.match_indices("crate::") {
                let rest = &line[k + "crate::".len()..];
                let path: String = rest
                    .chars()
                    .take_while(|c| c.is_ascii_lowercase() || *c == '_' || *c == ':')
                    .collect();
                let parts: Vec<&str> = path.split("::").filter(|s| !s.is_empty()).collect();
                if let Some(target) = (1..=parts.len())
                    .rev()
                    .map(|n| parts[..n].join("::"))
                    .find(|c| modules.contains(c))
                {
                    if target != m {
                        to.insert(target);
                    }
                }
            }
            if line.contains("super::") && !m.is_empty() {
                let is_dir_module = f.ends_with("/mod.rs");
                let mut parent: Vec<&str> = m.split("::").collect();
                parent.pop();
                if is_dir_module {
                    parent.pop();
                }
                to.insert(parent.join("::"));
            }
        }
        graph.insert(m, to);
    }
    graph
}

fn room(module: &str) -> &str {
    module.split("::").next().unwrap_or("")
}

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
        "src/solver/sph_ale.rs",
        "src/solver/mood/mod.rs",
        "src/solver/mood/detectors.rs",
        "src/solver/time.rs",
        "src/solver/av_sph.rs",
    ] {
        assert!(solver.contains(&f.to_string()), "{f} missing: {solver:?}");
    }
    let top: Vec<String> = std::fs::read_dir(Path::new(env!("CARGO_MANIFEST_DIR")).join("src"))
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .filter(|n| n.ends_with(".rs"))
        .collect();
    let mut top = top;
    top.sort();
    assert_eq!(top, ["lib.rs", "plot.rs"], "loose files at the top of src/");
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
        for (k, line) in code_lines(&src) {
            for banned in ["crate::scene", "crate::harness", "crate::plot", "sphmood::"] {
                assert!(
                    !line.contains(banned),
                    "{f}:{k} names `{banned}` (the solver must not see the harness): {}",
                    line.trim()
                );
            }
        }
    }
}

#[test]
fn arrows_only_run_down_between_rooms() {
    // Which rooms each room may name.
    let allowed: BTreeMap<&str, &[&str]> = BTreeMap::from([
        ("solver", &["solver"][..]),
        ("scene", &["solver", "scene"][..]),
        ("plot", &["plot"][..]),
        ("harness", &["solver", "scene", "plot", "harness"][..]),
        (
            "studies",
            &["solver", "scene", "plot", "harness", "studies"][..],
        ),
        ("", &["solver", "scene", "plot", "harness", "studies"][..]),
    ]);
    for (m, to) in module_graph() {
        let ok = allowed
            .get(room(&m))
            .unwrap_or_else(|| panic!("unknown room of {m}"));
        for t in to {
            assert!(
                ok.contains(&room(&t)),
                "`{m}` names `{t}`: an arrow running back up"
            );
        }
    }
}

#[test]
fn no_file_imports_another_in_a_loop() {
    let graph = module_graph();
    assert!(graph.len() > 20, "{graph:?}");
    // Depth-first search with colours; a grey node reached again is a cycle.
    fn visit(
        m: &str,
        g: &BTreeMap<String, BTreeSet<String>>,
        colour: &mut BTreeMap<String, u8>,
        stack: &mut Vec<String>,
    ) {
        colour.insert(m.to_string(), 1);
        stack.push(m.to_string());
        for t in g.get(m).into_iter().flatten() {
            match colour.get(t.as_str()).copied().unwrap_or(0) {
                0 => visit(t, g, colour, stack),
                1 => {
                    let from = stack.iter().position(|s| s == t).unwrap();
                    panic!("import loop: {} -> {t}", stack[from..].join(" -> "));
                }
                _ => {}
            }
        }
        stack.pop();
        colour.insert(m.to_string(), 2);
    }
    let mut colour = BTreeMap::new();
    for m in graph.keys() {
        if colour.get(m.as_str()).copied().unwrap_or(0) == 0 {
            visit(m, &graph, &mut colour, &mut Vec::new());
        }
    }
}

/// The graph sees real arrows: the runner names the solver's time loop and the
/// scene; the MOOD pass names its detectors.
#[test]
fn the_graph_sees_the_arrows_it_checks() {
    let g = module_graph();
    assert!(
        g["harness::run"].contains("solver::time"),
        "{:?}",
        g["harness::run"]
    );
    assert!(g["harness::run"].contains("scene"));
    assert!(g["solver::mood"].contains("solver::mood::detectors"));
    assert!(
        g["harness::convergence"].contains("harness"),
        "super:: is seen"
    );
    assert_eq!(module_of("src/solver/mood/mod.rs"), "solver::mood");
    assert_eq!(module_of("src/lib.rs"), "");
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

/// The scan finds what it looks for: `src/harness/exact.rs`, the exact adapter, does import
/// the reference crate.
#[test]
fn the_scan_sees_the_adapter_import() {
    assert!(!mentions_reference(&read("src/harness/exact.rs")).is_empty());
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
