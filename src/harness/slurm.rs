//! `study NAME --slurm`: a Slurm job array over a sweep's cases and a dependent
//! report job (docs/cluster.md).
//!
//! Written into `<store>/slurm/`:
//! - `cases.txt`: the case ids, one a line; array task `k` runs line `k`;
//! - `array.sbatch`: `#SBATCH --array=0-K`, each task `study … NAME … --case <id>`
//!   with the options of the `--slurm` command and the same store;
//! - `report.sbatch`: `study … NAME … --report`, writing the report from the store;
//! - `submit.sh`: `sbatch` of the array, then of the report job with
//!   `--dependency=afterok:<array job>` (and `--kill-on-invalid-dep=yes`, so a
//!   failed case ends the report job instead of leaving it pending).

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// Options of the sweep modes that the generated commands set themselves (with
/// whether they take a value).
const OWN: [(&str, bool); 11] = [
    ("--slurm", false),
    ("--account", true),
    ("--list-cases", false),
    ("--report", false),
    ("--partition", true),
    ("--time", true),
    ("--cpus", true),
    ("--store", true),
    ("--case", true),
    ("--shard", true),
    ("--jobs", true),
];

/// The command line of this process without the options the scripts set
/// themselves (`--threads` too: a task runs with its CPUs): (global options,
/// study subcommand and its options).
fn passthrough(args: &[String], study: &str) -> (Vec<String>, Vec<String>) {
    let mut global = Vec::new();
    let mut rest = Vec::new();
    let mut seen_study = false;
    let mut i = 1;
    while i < args.len() {
        let a = &args[i];
        let name = a.split('=').next().unwrap_or("");
        let own = OWN.iter().find(|(n, _)| *n == name).copied();
        if name == "--threads" {
            i += if a.contains('=') { 1 } else { 2 };
            continue;
        }
        if seen_study {
            if let Some((_, takes)) = own {
                i += if takes && !a.contains('=') { 2 } else { 1 };
                continue;
            }
            rest.push(a.clone());
        } else if a == study {
            seen_study = true;
            rest.push(a.clone());
        } else {
            global.push(a.clone());
        }
        i += 1;
    }
    (global, rest)
}

/// Quotes a word for bash (single quotes).
pub fn sh_quote(s: &str) -> String {
    if !s.is_empty()
        && s.chars()
            .all(|c| c.is_ascii_alphanumeric() || "-_./=:,+@%".contains(c))
    {
        s.to_string()
    } else {
        format!("'{}'", s.replace('\'', "'\\''"))
    }
}

/// Quotes a value of an `#SBATCH` line: sbatch reads those itself (not the
/// shell) and groups a word by double quotes with `\` escapes. A line break
/// cannot be quoted there (it would end the comment and start a shell line):
/// refused, naming the value.
pub fn sbatch_quote(s: &str) -> Result<String, String> {
    if s.contains(['\n', '\r']) {
        return Err(format!(
            "--slurm: {s:?} holds a line break, which an #SBATCH line cannot hold"
        ));
    }
    if !s.is_empty()
        && s.chars()
            .all(|c| c.is_ascii_alphanumeric() || "-_./=:,+@%".contains(c))
    {
        return Ok(s.to_string());
    }
    Ok(format!(
        "\"{}\"",
        s.replace('\\', "\\\\").replace('"', "\\\"")
    ))
}

fn absolute(p: &Path) -> Result<PathBuf, String> {
    if p.is_absolute() {
        Ok(p.to_path_buf())
    } else {
        std::env::current_dir()
            .map(|d| d.join(p))
            .map_err(|e| format!("current directory: {e}"))
    }
}

/// What `--slurm` asks of the scheduler.
#[derive(Clone, Debug, Default)]
pub struct Options {
    /// `sbatch --partition` (none: the cluster's default).
    pub partition: Option<String>,
    /// `sbatch --time` of each job (default `01:00:00`).
    pub time: Option<String>,
    /// `sbatch --cpus-per-task`, and the threads of each task (default 1).
    pub cpus: Option<usize>,
    /// `sbatch --account` (none: the user's default).
    pub account: Option<String>,
}

/// Writes the scripts of the module doc for the cases `ids` of `study`, whose
/// store is `store`, and says how to submit them. Every value written into a
/// script is quoted for the shell ([`sh_quote`]; the binary's path through a
/// variable), and the scheduler options are checked first
/// ([`crate::harness::slurm_options`]).
pub fn write(study: &str, ids: &[&str], store: &Path, a: &Options) -> Result<(), String> {
    if ids.is_empty() {
        return Err(format!("--slurm: study {study} has no cases to run"));
    }
    if let Some(t) = &a.time {
        crate::harness::slurm_options::check_time(t)?;
    }
    if let Some(p) = &a.partition {
        crate::harness::slurm_options::check_name("--partition", p, true)?;
    }
    if let Some(acc) = &a.account {
        crate::harness::slurm_options::check_name("--account", acc, false)?;
    }
    let store = absolute(store)?;
    let dir = store.join("slurm");
    std::fs::create_dir_all(dir.join("logs")).map_err(|e| format!("{}: {e}", dir.display()))?;
    let exe = std::env::current_exe().map_err(|e| format!("the study binary's path: {e}"))?;
    let cwd = std::env::current_dir().map_err(|e| format!("current directory: {e}"))?;
    let args: Vec<String> = std::env::args().collect();
    let (global, rest) = passthrough(&args, study);
    let cpus = a.cpus.unwrap_or(1);
    let time = sh_quote(&a.time.clone().unwrap_or_else(|| "01:00:00".into()));
    let q = |v: &[String]| v.iter().map(|s| sh_quote(s)).collect::<Vec<_>>().join(" ");
    let command = |rest: &[String]| {
        format!(
            "\"${{SPHMOOD_STUDY_BIN:-$default_bin}}\" {}{}--threads \"${{SLURM_CPUS_PER_TASK:-{cpus}}}\" {} --store {}",
            q(&global),
            if global.is_empty() { "" } else { " " },
            q(rest),
            sh_quote(&store.display().to_string())
        )
    };
    let base = command(&rest);
    // The report job writes the report; --fresh has no meaning there.
    let report_rest: Vec<String> = rest.iter().filter(|a| *a != "--fresh").cloned().collect();
    let report_base = command(&report_rest);
    let header = |name: &str, extra: &str| {
        let mut h = format!(
            "#!/bin/bash\n# Generated by `study {study} --slurm` (docs/cluster.md). Do not edit: rerun it.\n#SBATCH --job-name={name}\n#SBATCH --cpus-per-task={cpus}\n#SBATCH --time={time}\n"
        );
        if let Some(p) = &a.partition {
            let _ = writeln!(h, "#SBATCH --partition={}", sh_quote(p));
        }
        if let Some(acc) = &a.account {
            let _ = writeln!(h, "#SBATCH --account={}", sh_quote(acc));
        }
        h.push_str(extra);
        h
    };
    let k = ids.len() - 1;
    let logs = dir.join("logs");
    let mut array = header(
        &format!("sphmood-{study}"),
        &format!(
            "#SBATCH --array=0-{k}\n#SBATCH --output={}\n",
            sbatch_quote(&logs.join("case-%a.out").display().to_string())?
        ),
    );
    let _ = writeln!(
        array,
        "set -euo pipefail\ncd {}\ndefault_bin={}\nIDS=(\n{})\nID=\"${{IDS[$SLURM_ARRAY_TASK_ID]}}\"\necho \"task $SLURM_ARRAY_TASK_ID: case $ID on $(hostname)\"\nexec {base} --case \"$ID\"",
        sh_quote(&cwd.display().to_string()),
        sh_quote(&exe.display().to_string()),
        ids.iter()
            .map(|i| format!("  {}\n", sh_quote(i)))
            .collect::<String>()
    );
    let mut report = header(
        &format!("sphmood-{study}-report"),
        &format!(
            "#SBATCH --output={}\n",
            sbatch_quote(&logs.join("report.out").display().to_string())?
        ),
    );
    let _ = writeln!(
        report,
        "set -euo pipefail\ncd {}\ndefault_bin={}\nexec {report_base} --report",
        sh_quote(&cwd.display().to_string()),
        sh_quote(&exe.display().to_string())
    );
    let submit = format!(
        "#!/bin/bash\n# Generated by `study {study} --slurm`: submits the case array, then the report job after it.\nset -euo pipefail\nhere=\"$(cd \"$(dirname \"$0\")\" && pwd)\"\narray=\"$(sbatch --parsable \"$here/array.sbatch\")\"\narray=\"${{array%%;*}}\"\nreport=\"$(sbatch --parsable --dependency=afterok:\"$array\" --kill-on-invalid-dep=yes \"$here/report.sbatch\")\"\nreport=\"${{report%%;*}}\"\necho \"array job $array ({} cases), report job $report\"\n",
        ids.len()
    );
    let files = [
        (
            "cases.txt",
            ids.iter().map(|i| format!("{i}\n")).collect::<String>(),
        ),
        ("array.sbatch", array),
        ("report.sbatch", report),
        ("submit.sh", submit),
    ];
    for (name, text) in &files {
        let p = dir.join(name);
        std::fs::write(&p, text).map_err(|e| format!("{}: {e}", p.display()))?;
        if name.ends_with(".sh") || name.ends_with(".sbatch") {
            set_executable(&p)?;
        }
    }
    eprintln!(
        "wrote {} ({} cases as array tasks 0-{k}, then the report)\nsubmit with: {}",
        dir.display(),
        ids.len(),
        dir.join("submit.sh").display()
    );
    Ok(())
}

#[cfg(unix)]
fn set_executable(p: &Path) -> Result<(), String> {
    use std::os::unix::fs::PermissionsExt;
    std::fs::set_permissions(p, std::fs::Permissions::from_mode(0o755))
        .map_err(|e| format!("{}: {e}", p.display()))
}

#[cfg(not(unix))]
fn set_executable(_: &Path) -> Result<(), String> {
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn own_options_are_dropped_and_the_rest_kept() {
        let a: Vec<String> = [
            "study",
            "--threads",
            "2",
            "ringleb",
            "--quick",
            "--slurm",
            "--partition",
            "p",
            "--time=02:00:00",
            "--set",
            "scheme.cfl=0.5",
            "--store",
            "/s",
            "--jobs",
            "2",
            "--out",
            "x y",
        ]
        .iter()
        .map(|s| s.to_string())
        .collect();
        let (g, r) = passthrough(&a, "ringleb");
        assert!(g.is_empty(), "{g:?}");
        assert_eq!(
            r,
            [
                "ringleb",
                "--quick",
                "--set",
                "scheme.cfl=0.5",
                "--out",
                "x y"
            ]
        );
        assert_eq!(sh_quote("x y"), "'x y'");
        assert_eq!(sh_quote("it's"), "'it'\\''s'");
        assert_eq!(sh_quote("scheme.cfl=0.5"), "scheme.cfl=0.5");
    }
}
