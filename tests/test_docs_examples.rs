//! The examples of `docs/scenes.md` and `docs/studies.md` are true: every fenced
//! `json` block of `docs/scenes.md` loads and runs for two steps
//! (`study run FILE --out DIR --set time.max_steps=2`), as the page says of itself,
//! and the study file shown in `docs/studies.md` is `studies/ringleb.json`.
//!
//! A block with a `name` is a whole scene; a block without one is a fragment whose
//! missing top-level fields are those of the minimal scene of the same dimension
//! (the page's first two blocks). A `csv` layout gets the page's `csv` block
//! beside it.

use std::path::{Path, PathBuf};
use std::process::Command;

/// The contents of the fenced blocks of language `lang` in `text`, in order.
fn blocks(text: &str, lang: &str) -> Vec<String> {
    let open = format!("```{lang}");
    let mut out = Vec::new();
    let mut cur: Option<String> = None;
    for line in text.lines() {
        match cur.as_mut() {
            None if line.trim_end() == open => cur = Some(String::new()),
            None => {}
            Some(_) if line.trim_end() == "```" => out.push(cur.take().unwrap()),
            Some(b) => {
                b.push_str(line);
                b.push('\n');
            }
        }
    }
    assert!(cur.is_none(), "unclosed ```{lang} block");
    out
}

fn read(rel: &str) -> String {
    let p = Path::new(env!("CARGO_MANIFEST_DIR")).join(rel);
    std::fs::read_to_string(&p).unwrap_or_else(|e| panic!("{}: {e}", p.display()))
}

fn scratch(name: &str) -> PathBuf {
    let dir = PathBuf::from(env!("CARGO_TARGET_TMPDIR"))
        .join(format!("docs-examples-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

#[test]
fn every_scene_example_loads_and_runs_two_steps() {
    let text = read("docs/scenes.md");
    let json = blocks(&text, "json");
    let csv = blocks(&text, "csv");
    assert!(
        json.len() >= 20,
        "expected the page's examples, found {}",
        json.len()
    );
    let parse = |b: &str| -> serde_json::Value {
        serde_json::from_str(b)
            .unwrap_or_else(|e| panic!("docs/scenes.md block is not JSON ({e}):\n{b}"))
    };
    let minimal: Vec<serde_json::Value> = json[..2].iter().map(|b| parse(b)).collect();
    for (d, m) in minimal.iter().enumerate() {
        assert_eq!(
            m["dimension"],
            d + 1,
            "the first two blocks are the minimal 1D and 2D scenes"
        );
    }
    let dir = scratch("scenes");
    let mut failures = Vec::new();
    for (k, b) in json.iter().enumerate() {
        let v = parse(b);
        let scene = if v.get("name").is_some() {
            v.clone()
        } else {
            let d = v["dimension"]
                .as_u64()
                .expect("a fragment names its dimension") as usize;
            let mut s = minimal[d - 1].clone();
            for (key, val) in v.as_object().unwrap() {
                s[key] = val.clone();
            }
            s["name"] = format!("docs-example-{k}").into();
            s
        };
        let case = dir.join(format!("ex{k}"));
        std::fs::create_dir_all(&case).unwrap();
        if scene["particles"]["layout"] == "csv" {
            let name = scene["particles"]["path"].as_str().unwrap();
            assert!(
                !csv.is_empty(),
                "a csv layout example needs the page's csv block"
            );
            std::fs::write(case.join(name), &csv[0]).unwrap();
        }
        let file = case.join("scene.json");
        std::fs::write(&file, serde_json::to_string_pretty(&scene).unwrap()).unwrap();
        let o = Command::new(env!("CARGO_BIN_EXE_study"))
            .args(["run", file.to_str().unwrap(), "--out"])
            .arg(case.join("out"))
            .args(["--set", "time.max_steps=2"])
            .current_dir(env!("CARGO_MANIFEST_DIR"))
            .output()
            .expect("spawn study");
        // 0: finished within two steps; 3: stopped at the two-step cap.
        let code = o.status.code();
        if !matches!(code, Some(0) | Some(3)) {
            failures.push(format!(
                "block {k} (exit {code:?}):\n{b}\nstderr: {}",
                String::from_utf8_lossy(&o.stderr)
            ));
        }
    }
    let _ = std::fs::remove_dir_all(&dir);
    assert!(
        failures.is_empty(),
        "docs/scenes.md examples that do not run:\n{}",
        failures.join("\n")
    );
}

#[test]
fn the_study_file_shown_is_the_one_shipped() {
    let shown = blocks(&read("docs/studies.md"), "json");
    let shipped: serde_json::Value = serde_json::from_str(&read("studies/ringleb.json")).unwrap();
    let found = shown
        .iter()
        .filter_map(|b| serde_json::from_str::<serde_json::Value>(b).ok())
        .any(|v| v == shipped);
    assert!(
        found,
        "docs/studies.md does not show studies/ringleb.json as shipped"
    );
}
