//! The source hashes that key stored results cover the code that decides them
//! (issue 28 item 2): the hashing function of `build.rs`, run on a copy of the
//! package's sources, changes when the error measure changes, does not change
//! for presentation-only files, comments or unit tests, covers a new file
//! without a list being edited, and refuses a tree where a hashed root or a
//! listed exclusion is missing. Costs a copy of `src/` and `reference/src/`
//! (well under a second).

#[allow(dead_code)]
#[path = "../build_support/source_hash.rs"]
mod source_hash;

use source_hash::{PRESENTATION, ROOTS, source_hashes};
use std::path::{Path, PathBuf};

fn copy_dir(from: &Path, to: &Path) {
    std::fs::create_dir_all(to).unwrap();
    for e in std::fs::read_dir(from).unwrap() {
        let e = e.unwrap();
        let (src, dst) = (e.path(), to.join(e.file_name()));
        if src.is_dir() {
            copy_dir(&src, &dst);
        } else {
            std::fs::copy(&src, &dst).unwrap();
        }
    }
}

/// A copy of the package's hashed trees in a fresh temporary directory.
struct Tree(PathBuf);
impl Tree {
    fn new(tag: &str) -> Tree {
        let root = Path::new(env!("CARGO_MANIFEST_DIR"));
        let dir =
            std::env::temp_dir().join(format!("sphmood-srchash-{tag}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        for r in ROOTS {
            copy_dir(&root.join(r), &dir.join(r));
        }
        Tree(dir)
    }
    /// The file (relative path) whose code defines `fn name`.
    fn defining(&self, name: &str) -> PathBuf {
        let h = source_hashes(&self.0).unwrap();
        let pat = format!("fn {name}(");
        let found: Vec<_> = h
            .files
            .iter()
            .filter(|f| {
                std::fs::read_to_string(self.0.join(f))
                    .unwrap()
                    .contains(&pat)
            })
            .collect();
        assert_eq!(found.len(), 1, "{name} defined in {found:?}");
        self.0.join(found[0])
    }
    /// Inserts a code line right after the opening brace of `fn name`.
    fn edit_fn(&self, name: &str, line: &str) {
        let f = self.defining(name);
        let text = std::fs::read_to_string(&f).unwrap();
        let at = text.find(&format!("fn {name}(")).unwrap();
        let brace = at + text[at..].find(") ->").unwrap();
        let brace = brace + text[brace..].find('{').unwrap() + 1;
        let edited = format!("{}\n    {line}\n{}", &text[..brace], &text[brace..]);
        std::fs::write(&f, edited).unwrap();
    }
}
impl Drop for Tree {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}

/// The fingerprint rule of stored cases (scene JSON, code hash, profile tag).
fn case_id(code: u64) -> String {
    let scene = r#"{"name":"sod-t1"}"#;
    sphmood::harness::store::fingerprint(&[scene, &format!("{code:016x}"), ""])
}

#[test]
fn the_build_hashes_are_those_of_the_function() {
    let h = source_hashes(Path::new(env!("CARGO_MANIFEST_DIR"))).unwrap();
    assert_eq!(format!("{:016x}", h.solver), sphmood::harness::SOLVER_HASH);
    assert_eq!(format!("{:016x}", h.av), sphmood::harness::AV_HASH);
    // The error measures and the case runner are covered; presentation is not.
    for f in [
        "src/harness/analysis.rs",
        "src/harness/errors.rs",
        "src/harness/store.rs",
        "src/studies/blast/mod.rs",
        "src/studies/sod/mod.rs",
        "reference/src/riemann.rs",
    ] {
        assert!(h.files.iter().any(|x| x == f), "{f} not covered");
    }
    for p in PRESENTATION {
        assert!(
            !h.files
                .iter()
                .any(|x| x == p || x.starts_with(&format!("{p}/"))),
            "{p} covered"
        );
    }
}

#[test]
fn editing_the_error_measure_changes_the_case_ids() {
    let t = Tree::new("errors");
    let base = source_hashes(&t.0).unwrap();
    let real = source_hashes(Path::new(env!("CARGO_MANIFEST_DIR"))).unwrap();
    assert_eq!(base, real, "a copied tree hashes as the original");
    let mut last = base.clone();
    for f in ["errors_1d", "errors_2d", "weighted_norms"] {
        t.edit_fn(f, "let _edited = 1;");
        let now = source_hashes(&t.0).unwrap();
        assert_ne!(now.solver, last.solver, "editing {f}");
        assert_ne!(now.av, last.av, "editing {f}");
        assert_ne!(case_id(now.solver), case_id(last.solver), "editing {f}");
        last = now;
    }
}

#[test]
fn presentation_comments_and_tests_do_not_count_but_new_files_do() {
    let t = Tree::new("scope");
    let base = source_hashes(&t.0).unwrap();
    let append = |rel: &str, s: &str| {
        let p = t.0.join(rel);
        let mut text = std::fs::read_to_string(&p).unwrap();
        text.push_str(s);
        std::fs::write(&p, text).unwrap();
    };
    // Code goes first: after a file's `#[cfg(test)]` nothing counts.
    let prepend = |rel: &str, s: &str| {
        let p = t.0.join(rel);
        let text = std::fs::read_to_string(&p).unwrap();
        std::fs::write(&p, format!("{s}{text}")).unwrap();
    };
    prepend("src/plot.rs", "pub fn an_edited_plot() {}\n");
    prepend(
        "src/harness/convergence.rs",
        "pub fn an_edited_footer() {}\n",
    );
    prepend("src/harness/errors.rs", "// a comment\n\n");
    append(
        "src/harness/analysis.rs",
        "\n#[cfg(test)]\nmod more_tests { fn t() {} }\n",
    );
    assert_eq!(source_hashes(&t.0).unwrap(), base);
    // AV-SPH: its own hash only.
    prepend(source_hash::AV_SPH, "pub fn an_edited_av_term() {}\n");
    let av = source_hashes(&t.0).unwrap();
    assert_eq!(av.solver, base.solver);
    assert_ne!(av.av, base.av);
    // A new file is covered at once.
    std::fs::write(t.0.join("src/harness/new_measure.rs"), "pub fn m() {}\n").unwrap();
    let new = source_hashes(&t.0).unwrap();
    assert_ne!(new.solver, av.solver);
    assert!(new.files.iter().any(|f| f == "src/harness/new_measure.rs"));
}

#[test]
fn a_missing_root_or_exclusion_is_an_error_naming_it() {
    for gone in ["reference/src", "src/harness/slurm.rs", "src/bin"] {
        let t = Tree::new("missing");
        let p = t.0.join(gone);
        if p.is_dir() {
            std::fs::remove_dir_all(&p).unwrap();
        } else {
            std::fs::remove_file(&p).unwrap();
        }
        let e = source_hashes(&t.0).unwrap_err();
        assert!(e.contains(&format!("`{gone}`")), "{e}");
    }
}
