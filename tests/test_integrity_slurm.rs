//! `--slurm` options are checked and every value in a generated script is
//! quoted (issue 28 item 5), through the `study` binary: `--time` outside
//! Slurm's formats, `--partition`/`--account` that are not Slurm names and
//! `extremes --levels 0` exit 2 naming the option, before anything is
//! written; a store path and an override holding spaces, quotes and `;` reach
//! the task's command line intact when the generated array script runs (with a
//! stand-in binary that records its arguments), and the `#SBATCH` values read
//! back as written. Costs a few `--slurm` invocations (no case runs).

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn root() -> &'static Path {
    Path::new(env!("CARGO_MANIFEST_DIR"))
}

fn study(args: &[&str]) -> Command {
    let mut c = Command::new(env!("CARGO_BIN_EXE_study"));
    c.args(args).current_dir(root()).env_remove("SPHMOOD_STORE");
    c
}

fn done(what: &str, o: Output, code: i32) -> String {
    let err = String::from_utf8_lossy(&o.stderr).into_owned();
    assert_eq!(o.status.code(), Some(code), "{what}: stderr:\n{err}");
    err
}

fn tmp(name: &str) -> PathBuf {
    let d = PathBuf::from(env!("CARGO_TARGET_TMPDIR"))
        .join(format!("integrity-slurm-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

#[test]
fn bad_scheduler_options_exit_2_naming_the_option() {
    let t = tmp("bad");
    let store = t.join("s");
    let store = store.to_str().unwrap();
    for (opt, val) in [
        ("--time", "forever"),
        ("--time", "1:00:00; rm -rf /"),
        ("--time", "25:61"),
        ("--partition", "x; rm -rf /"),
        ("--partition", "a b"),
        ("--account", "it's"),
        ("--account", "$(id)"),
    ] {
        let err = done(
            &format!("{opt} {val}"),
            study(&[
                "ringleb",
                "--resolutions",
                "8,12",
                "--slurm",
                "--store",
                store,
                opt,
                val,
            ])
            .output()
            .unwrap(),
            2,
        );
        assert!(
            err.contains(&format!("{opt}:")) && err.contains(val),
            "{opt} {val}: {err}"
        );
        assert!(
            !Path::new(store).join("slurm").exists(),
            "{opt} {val}: scripts written"
        );
    }
    for l in ["0", "x", "1.5"] {
        let err = done(
            &format!("--levels {l}"),
            study(&["extremes", "--quick", "--levels", l, "--list-cases"])
                .output()
                .unwrap(),
            2,
        );
        assert!(err.contains("--levels"), "{err}");
    }
    done(
        "--levels 1",
        study(&["extremes", "--quick", "--levels", "1", "--list-cases"])
            .output()
            .unwrap(),
        0,
    );
    let _ = std::fs::remove_dir_all(&t);
}

/// Undoes the double quoting of an `#SBATCH` value (sbatch's own reading).
fn sbatch_unquote(v: &str) -> String {
    let Some(inner) = v.strip_prefix('"').and_then(|v| v.strip_suffix('"')) else {
        return v.to_string();
    };
    let mut out = String::new();
    let mut esc = false;
    for c in inner.chars() {
        if esc || c != '\\' {
            out.push(c);
            esc = false;
        } else {
            esc = true;
        }
    }
    out
}

#[test]
fn every_value_in_the_scripts_is_quoted() {
    let t = tmp("quote");
    let store = t.join("a b'c;d \"e\" $(x)");
    let set = "name=ringleb a'b; echo \"hi\" $(x)";
    let err = done(
        "--slurm",
        study(&["ringleb", "--resolutions", "8,12", "--set", set, "--slurm"])
            .arg("--store")
            .arg(&store)
            .args([
                "--time",
                "2-12:30",
                "--partition",
                "cpu,gpu",
                "--account",
                "proj_1.x",
            ])
            .output()
            .unwrap(),
        0,
    );
    let dir = store.join("slurm");
    let array = std::fs::read_to_string(dir.join("array.sbatch")).unwrap();
    let report = std::fs::read_to_string(dir.join("report.sbatch")).unwrap();
    for (l, want) in [
        ("#SBATCH --time=", "2-12:30".to_string()),
        ("#SBATCH --partition=", "cpu,gpu".to_string()),
        ("#SBATCH --account=", "proj_1.x".to_string()),
        (
            "#SBATCH --output=",
            dir.join("logs/case-%a.out").display().to_string(),
        ),
    ] {
        let line = array
            .lines()
            .find(|x| x.starts_with(l))
            .unwrap_or_else(|| panic!("{l}: {array}"));
        assert_eq!(sbatch_unquote(&line[l.len()..]), want, "{line}");
    }
    // Every script parses.
    for f in ["array.sbatch", "report.sbatch", "submit.sh"] {
        let o = Command::new("bash")
            .arg("-n")
            .arg(dir.join(f))
            .output()
            .unwrap();
        assert!(
            o.status.success(),
            "{f}: {}",
            String::from_utf8_lossy(&o.stderr)
        );
    }
    // Run the array task 0 and the report job with a stand-in binary that
    // records its arguments, one per line.
    let fake = t.join("fake-study");
    let record = t.join("args");
    std::fs::write(
        &fake,
        format!(
            "#!/bin/bash\nprintf '%s\\n' \"$@\" > {}\n",
            record.display()
        ),
    )
    .unwrap();
    use std::os::unix::fs::PermissionsExt as _;
    std::fs::set_permissions(&fake, std::fs::Permissions::from_mode(0o755)).unwrap();
    for (script, tail) in [("array.sbatch", "--case"), ("report.sbatch", "--report")] {
        let o = Command::new("bash")
            .arg(dir.join(script))
            .env("SPHMOOD_STUDY_BIN", &fake)
            .env("SLURM_ARRAY_TASK_ID", "0")
            .env("SLURM_CPUS_PER_TASK", "1")
            .output()
            .unwrap();
        assert!(
            o.status.success(),
            "{script}: {}",
            String::from_utf8_lossy(&o.stderr)
        );
        let args = std::fs::read_to_string(&record).unwrap();
        let args: Vec<&str> = args.lines().collect();
        let after = |flag: &str| args.iter().position(|a| *a == flag).map(|i| args[i + 1]);
        assert_eq!(
            after("--store"),
            Some(store.to_str().unwrap()),
            "{script}: {args:?}"
        );
        assert_eq!(after("--set"), Some(set), "{script}: {args:?}");
        assert!(args.contains(&tail), "{script}: {args:?}");
        assert!(
            !args.contains(&"--account") && !args.contains(&"--slurm"),
            "{args:?}"
        );
    }
    // Without the override, the default binary is the one that wrote them.
    let o = Command::new("bash")
        .arg("-c")
        .arg(format!(
            "eval \"$(grep '^default_bin=' {})\"; printf '%s' \"$default_bin\"",
            slurm_quote(&dir.join("array.sbatch").display().to_string())
        ))
        .output()
        .unwrap();
    let exe = std::fs::canonicalize(env!("CARGO_BIN_EXE_study")).unwrap();
    assert_eq!(
        std::fs::canonicalize(String::from_utf8_lossy(&o.stdout).as_ref()).unwrap(),
        exe
    );
    assert!(report.contains("default_bin="), "{report}");
    assert!(err.contains("submit with"), "{err}");
    let _ = std::fs::remove_dir_all(&t);
}

fn slurm_quote(s: &str) -> String {
    sphmood::harness::slurm::sh_quote(s)
}
