//! The README's `reference` commands run: each is parsed from the README's
//! ```` ```sh ```` blocks (with the parser of the root crate's README test,
//! `tests/readme_commands/mod.rs`) and given to the built `reference` binary,
//! with its stdin when the line pipes `printf` into it. The radial solve of
//! 10 000 cells takes seconds in release and runs in an ignored test; the fast
//! test checks its arguments with `--help` appended.

#[path = "../../tests/readme_commands/mod.rs"]
mod readme_commands;

use readme_commands::{ReadmeCommand, commands, readme};
use std::io::Write;
use std::path::Path;
use std::process::{Command, Output, Stdio};

fn reference_commands() -> Vec<ReadmeCommand> {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
    let all = commands(&readme(&root)).unwrap_or_else(|e| panic!("README: {e}"));
    all.into_iter()
        .filter(|c| c.bin.as_deref() == Some("reference"))
        .collect()
}

fn spawn(args: &[String], stdin: Option<&str>) -> Output {
    let mut child = Command::new(env!("CARGO_BIN_EXE_reference"))
        .args(args)
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("spawn reference");
    {
        let mut pipe = child.stdin.take().unwrap();
        if let Some(text) = stdin {
            pipe.write_all(text.as_bytes()).unwrap();
        }
    }
    child.wait_with_output().unwrap()
}

fn check(c: &ReadmeCommand, args: &[String]) {
    let o = spawn(args, c.stdin.as_deref());
    assert!(
        o.status.success(),
        "README line {:?}: exit {:?}: {}",
        c.line,
        o.status.code(),
        String::from_utf8_lossy(&o.stderr)
    );
    assert!(!o.stdout.is_empty(), "{}: no output", c.line);
}

fn is_slow(c: &ReadmeCommand) -> bool {
    c.args.first().map(String::as_str) == Some("radial")
}

#[test]
fn readme_reference_commands_run() {
    let cmds = reference_commands();
    assert!(cmds.len() >= 5, "{cmds:?}");
    for c in &cmds {
        if is_slow(c) {
            let mut args = c.args.clone();
            args.push("--help".into());
            check(c, &args);
        } else {
            check(c, &c.args);
        }
    }
    // The ringleb line writes one row per input point.
    let ringleb = cmds
        .iter()
        .find(|c| c.args == ["ringleb"])
        .expect("a ringleb command");
    let points = ringleb.stdin.as_deref().unwrap().lines().count() - 1;
    let o = spawn(&ringleb.args, ringleb.stdin.as_deref());
    assert_eq!(
        String::from_utf8_lossy(&o.stdout).lines().count(),
        points + 1
    );
}

#[test]
fn a_wrong_argument_fails() {
    // What the test above relies on: a bad argument is a failure, also with --help.
    let c = reference_commands()
        .into_iter()
        .find(is_slow)
        .expect("a radial command");
    let mut args = c.args.clone();
    args.push("--cell".into());
    args.push("--help".into());
    assert!(!spawn(&args, None).status.success());
}

#[test]
#[ignore = "the README's radial solve: 10 000 cells, seconds in release"]
fn readme_radial_command_runs() {
    for c in reference_commands().iter().filter(|c| is_slow(c)) {
        check(c, &c.args);
    }
}
