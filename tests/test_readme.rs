//! The README's commands run: every ```` ```sh ```` line is parsed
//! (`tests/readme_commands/mod.rs`), and its `study` / `bench` arguments are
//! given to the built binaries. Cheap commands run to completion (with `--out`
//! pointed at a temporary directory); long ones (whole studies, the benchmark)
//! are only parsed by the binary, with `--help` appended, which makes clap
//! check every argument before it and exit 0 without computing. The quick
//! convergence gate runs in an ignored test. The `reference` commands are run
//! by `reference/tests/test_readme.rs` (their binary belongs to that crate).

mod readme_commands;

use readme_commands::{ReadmeCommand, commands, parse, readme, set_flag};
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

/// `study` subcommands whose README commands take minutes to hours: checked
/// with `--help` appended, not run (the quick gate, `ringleb --quick`, runs in
/// [`readme_quick_gate_runs`]).
const LONG_STUDIES: [&str; 7] = [
    "sod",
    "ringleb",
    "vortex",
    "blast",
    "extremes",
    "work-precision",
    "bench",
];

fn root() -> &'static Path {
    Path::new(env!("CARGO_MANIFEST_DIR"))
}

fn readme_commands() -> Vec<ReadmeCommand> {
    commands(&readme(root())).unwrap_or_else(|e| panic!("README: {e}"))
}

fn exe(bin: &str) -> &'static str {
    match bin {
        "study" => env!("CARGO_BIN_EXE_study"),
        "bench" => env!("CARGO_BIN_EXE_bench"),
        other => panic!("no binary {other} in this crate"),
    }
}

fn spawn(bin: &str, args: &[String]) -> Output {
    Command::new(exe(bin))
        .args(args)
        .current_dir(root())
        .output()
        .unwrap_or_else(|e| panic!("spawn {bin}: {e}"))
}

fn tmp(name: &str) -> PathBuf {
    let d = PathBuf::from(env!("CARGO_TARGET_TMPDIR"))
        .join(format!("readme-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

/// Runs `bin args… --help`: exit 0 means clap accepted every argument.
fn validate(bin: &str, args: &[String]) -> Result<(), String> {
    let mut a = args.to_vec();
    a.push("--help".into());
    let o = spawn(bin, &a);
    if o.status.success() {
        Ok(())
    } else {
        Err(format!(
            "{bin} {}: exit {:?}: {}",
            a.join(" "),
            o.status.code(),
            String::from_utf8_lossy(&o.stderr)
        ))
    }
}

fn assert_success(what: &str, o: &Output) {
    assert!(
        o.status.success(),
        "{what}: exit {:?}\n{}",
        o.status.code(),
        String::from_utf8_lossy(&o.stderr)
    );
}

/// The `study`/`bench` commands of the README.
fn local_commands() -> Vec<ReadmeCommand> {
    readme_commands()
        .into_iter()
        .filter(|c| matches!(c.bin.as_deref(), Some("study" | "bench")))
        .collect()
}

#[test]
fn readme_commands_parse() {
    let all = readme_commands();
    for c in &all {
        match c.bin.as_deref() {
            Some("study" | "bench" | "reference") | None => {}
            Some(other) => panic!("README runs an unknown binary {other}: {}", c.line),
        }
    }
    // The README's test command is the one CI runs (.ci/run).
    let ci = std::fs::read_to_string(root().join(".ci/run")).unwrap();
    let tests: Vec<&ReadmeCommand> = all.iter().filter(|c| c.bin.is_none()).collect();
    assert!(!tests.is_empty(), "README has no cargo test command");
    for t in tests {
        assert!(ci.contains(t.line.trim()), "{} is not in .ci/run", t.line);
    }
    // The main commands are there.
    for needle in [
        "study -- ringleb",
        "study -- run sod-t1",
        "study -- ringleb --quick --gate",
        "study -- compare reports/ringleb-quick",
    ] {
        assert!(
            all.iter().any(|c| c.line.contains(needle)),
            "README lacks {needle}"
        );
    }
}

#[test]
fn the_parser_rejects_arguments_before_the_separator() {
    // The old README form: cargo hands `ringleb -- --quick --gate` to study.
    let e = parse("cargo run --release --bin study ringleb -- --quick --gate").unwrap_err();
    assert!(e.contains("`ringleb` before `--`"), "{e}");
    assert!(parse("cargo run --release --bin study sod").is_err());
    assert!(parse("make all").is_err());
    let c = parse("cargo run --release --bin study -- ringleb --quick --gate  # comment").unwrap();
    assert_eq!(c.bin.as_deref(), Some("study"));
    assert_eq!(c.args, ["ringleb", "--quick", "--gate"]);
    let c =
        parse(r"printf 'x,y\n-1,0.3\n' | cargo run --release --bin reference -- ringleb").unwrap();
    assert_eq!(c.stdin.as_deref(), Some("x,y\n-1,0.3\n"));
    assert_eq!(c.args, ["ringleb"]);
    let c = parse("cargo run --bin study -- run x --set 'a.b=\"c d\"'").unwrap();
    assert_eq!(c.args, ["run", "x", "--set", "a.b=\"c d\""]);
}

#[test]
fn validation_fails_on_a_wrong_argument() {
    // The check used for the long commands can fail.
    let c = local_commands()
        .into_iter()
        .find(|c| c.args.first().map(String::as_str) == Some("blast"))
        .expect("a blast command in the README");
    validate("study", &c.args).unwrap();
    let mut bad = c.args.clone();
    bad.push("--particle".into());
    bad.push("8000".into());
    assert!(validate("study", &bad).is_err());
    let mut bad = c.args.clone();
    set_flag(&mut bad, "--particles", "many");
    assert!(validate("study", &bad).is_err());
}

#[test]
fn readme_study_and_bench_commands_run_or_parse() {
    let cmds = local_commands();
    assert!(cmds.len() >= 8, "{cmds:?}");
    let mut ran = 0;
    for (i, c) in cmds.iter().enumerate() {
        let bin = c.bin.as_deref().unwrap();
        let first = c.args.first().map(String::as_str);
        if c.args.last().map(String::as_str) == Some("--help") {
            assert_success(&c.line, &spawn(bin, &c.args));
            ran += 1;
        } else if bin == "bench" {
            validate(bin, &c.args).unwrap();
        } else if first == Some("run") {
            // Run to completion when it is the plain scene (cheap in debug);
            // every `run` command runs in the ignored test.
            let out = tmp(&format!("run-{i}"));
            let mut args = c.args.clone();
            set_flag(&mut args, "--out", out.to_str().unwrap());
            if args.iter().any(|a| a == "--set") {
                validate(bin, &args).unwrap();
            } else {
                assert_success(&c.line, &spawn(bin, &args));
                assert!(out.join("summary.json").is_file(), "{}", c.line);
                ran += 1;
            }
            let _ = std::fs::remove_dir_all(&out);
        } else if first == Some("compare") {
            // Runs: report A (committed) against itself, written to a
            // temporary directory; B (a fresh gate run) may not exist here.
            let out = tmp(&format!("compare-{i}"));
            let mut args = c.args.clone();
            assert!(args.len() >= 3, "{}", c.line);
            assert!(
                root().join(&args[1]).join("results.json").is_file(),
                "{}",
                c.line
            );
            args[2] = args[1].clone();
            set_flag(&mut args, "--out", out.to_str().unwrap());
            let o = spawn(bin, &args);
            assert_success(&c.line, &o);
            assert!(String::from_utf8_lossy(&o.stderr).contains("compare: AGREE"));
            assert!(out.join("compare.md").is_file(), "{}", c.line);
            let _ = std::fs::remove_dir_all(&out);
            ran += 1;
        } else if first.is_some_and(|f| LONG_STUDIES.contains(&f)) {
            validate(bin, &c.args).unwrap_or_else(|e| panic!("README line {:?}: {e}", c.line));
        } else {
            panic!(
                "README command not classified (add it to LONG_STUDIES or run it): {}",
                c.line
            );
        }
    }
    assert!(ran >= 2, "ran {ran} commands");
}

#[test]
#[ignore = "runs every README `study run` command in full (seconds in release)"]
fn readme_run_commands_run() {
    for (i, c) in local_commands().iter().enumerate() {
        if c.args.first().map(String::as_str) != Some("run") {
            continue;
        }
        let out = tmp(&format!("full-run-{i}"));
        // An external program of the README is the example `cargo test` built
        // beside this test's profile.
        let examples = std::env::current_exe()
            .ok()
            .and_then(|e| Some(e.parent()?.parent()?.join("examples")))
            .expect("target/<profile>/deps");
        let mut args: Vec<String> = c
            .args
            .iter()
            .map(|a| {
                a.replace(
                    "target/release/examples/",
                    &format!("{}/", examples.display()),
                )
            })
            .collect();
        set_flag(&mut args, "--out", out.to_str().unwrap());
        assert_success(&c.line, &spawn("study", &args));
        assert!(out.join("summary.json").is_file());
        let _ = std::fs::remove_dir_all(&out);
    }
}

#[test]
#[ignore = "the quick Ringleb convergence gate: about a minute in release"]
fn readme_quick_gate_runs() {
    let c = local_commands()
        .into_iter()
        .find(|c| {
            c.args.first().map(String::as_str) == Some("ringleb")
                && c.args.iter().any(|a| a == "--quick")
                && c.args.iter().any(|a| a == "--gate")
        })
        .expect("the README shows the quick gate");
    let out = tmp("quick-gate");
    let mut args = c.args.clone();
    if !args.iter().any(|a| a == "--fresh") {
        args.push("--fresh".into());
    }
    set_flag(&mut args, "--out", out.to_str().unwrap());
    let o = spawn("study", &args);
    assert_success(&c.line, &o);
    assert!(String::from_utf8_lossy(&o.stderr).contains("gate: PASS"));
    assert!(out.join("report.md").is_file());
    let _ = std::fs::remove_dir_all(&out);
}

#[test]
fn run_help_lists_every_scene() {
    let o = spawn("study", &["run".into(), "--help".into()]);
    assert_success("study run --help", &o);
    let help = String::from_utf8_lossy(&o.stdout);
    let mut n = 0;
    for e in std::fs::read_dir(root().join("studies/scenes")).unwrap() {
        let p = e.unwrap().path();
        if p.extension().is_some_and(|x| x == "json") {
            let name = p.file_stem().unwrap().to_string_lossy().into_owned();
            assert!(help.contains(&name), "{name} not in:\n{help}");
            n += 1;
        }
    }
    assert!(n >= 12, "{n} scenes");
}
