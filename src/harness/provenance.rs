//! Provenance record written beside every result (STYLE.md, "Verification
//! habits": commit, settings, machine, date).
//!
//! [`Provenance::collect`] never fails and never panics: whatever cannot be
//! determined (no `git`, no `/proc`, no `rustc` on `PATH`) is recorded as
//! `"unknown"` / `None` rather than guessed.

use serde::{Deserialize, Serialize};
use std::path::Path;
use std::process::Command;
use std::time::{SystemTime, UNIX_EPOCH};

/// Where a result came from: code version, machine, toolchain, date and the
/// command that produced it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Provenance {
    /// `git rev-parse HEAD` in the crate directory, or `"unknown"` when git or
    /// the repository is unavailable.
    pub commit: String,
    /// `true` when `git status --porcelain` lists a change outside the crate's
    /// `reports/` directory (where results are written, so a run would
    /// otherwise mark its own tree dirty) or in a case store under it. `true` if
    /// the commit is known but the status cannot be read; always `false`
    /// when `commit` is `"unknown"`, where it carries no information.
    pub dirty: bool,
    /// Version of this crate (`CARGO_PKG_VERSION` at build time).
    pub crate_version: String,
    /// Wall-clock time of collection, ISO 8601 UTC (`2016-05-01T12:00:00Z`),
    /// or `"unknown"` if the system clock is before 1970.
    pub date_utc: String,
    /// Host name from `/proc/sys/kernel/hostname`, `/etc/hostname` or
    /// `$HOSTNAME`; `"unknown"` otherwise.
    pub hostname: String,
    /// First `model name` line of `/proc/cpuinfo`, or `"unknown"`.
    pub cpu_model: String,
    /// `std::thread::available_parallelism()`; `None` if it cannot be
    /// determined.
    pub cores: Option<usize>,
    /// Worker threads the run was configured with (given by the caller).
    pub threads: usize,
    /// `rustc --version` of the compiler on `PATH` at run time (which may
    /// differ from the one that built the binary), or `"unknown"`.
    pub rustc: String,
    /// The process's command line, lossily converted to UTF-8, the program by its
    /// file name alone (no build-directory path).
    pub command_line: Vec<String>,
    /// `<os>-<arch>` from `std::env::consts`, plus the kernel release from
    /// `/proc/sys/kernel/osrelease` when readable.
    pub os: String,
}

const UNKNOWN: &str = "unknown";

impl Provenance {
    /// Collect the record for the current process and machine; `threads` is
    /// the worker count the caller runs with. The git state is that of the
    /// directory this crate was built from (`CARGO_MANIFEST_DIR`).
    pub fn collect(threads: usize) -> Provenance {
        let (commit, dirty) = git_state(Path::new(env!("CARGO_MANIFEST_DIR")));
        Provenance {
            commit,
            dirty,
            crate_version: env!("CARGO_PKG_VERSION").to_string(),
            date_utc: now_iso8601_utc(),
            hostname: hostname(),
            cpu_model: std::fs::read_to_string("/proc/cpuinfo")
                .ok()
                .and_then(|text| parse_cpu_model(&text))
                .unwrap_or_else(|| UNKNOWN.to_string()),
            cores: std::thread::available_parallelism().ok().map(|n| n.get()),
            threads,
            rustc: command_stdout(Command::new("rustc").arg("--version"))
                .map(|s| s.trim().to_string())
                .filter(|s| !s.is_empty())
                .unwrap_or_else(|| UNKNOWN.to_string()),
            // The program by its file name: its directory is local to the machine
            // that ran it (a build directory), not part of what a reader reruns.
            command_line: std::env::args_os()
                .enumerate()
                .map(|(k, a)| {
                    let a = if k == 0 {
                        std::path::Path::new(&a)
                            .file_name()
                            .map_or(a.clone(), |f| f.to_os_string())
                    } else {
                        a
                    };
                    a.to_string_lossy().into_owned()
                })
                .collect(),
            os: os_description(),
        }
    }

    /// Code identity for cache fingerprints and report headers: the commit,
    /// with `-dirty` appended when the work tree has uncommitted changes.
    ///
    /// A dirty identity does not change when the uncommitted code changes, so
    /// results cached under it may be stale; callers that cache should treat
    /// a dirty identity with suspicion.
    pub fn code_id(&self) -> String {
        if self.dirty {
            format!("{}-dirty", self.commit)
        } else {
            self.commit.clone()
        }
    }

    /// A short Markdown bulleted block for the head of a report.
    pub fn to_markdown(&self) -> String {
        let commit = if self.commit == UNKNOWN {
            "unknown (git unavailable)".to_string()
        } else if self.dirty {
            format!("`{}` (work tree has uncommitted changes)", self.commit)
        } else {
            format!("`{}` (clean)", self.commit)
        };
        let cores = self
            .cores
            .map_or_else(|| UNKNOWN.to_string(), |c| c.to_string());
        let command = self
            .command_line
            .iter()
            .map(|a| shell_quote(a))
            .collect::<Vec<_>>()
            .join(" ");
        format!(
            "- commit: {commit}\n\
             - sphmood version: {}\n\
             - date (UTC): {}\n\
             - host: {} ({}, {} cores, {} threads used)\n\
             - OS: {}\n\
             - rustc: {}\n\
             - command: `{command}`\n",
            self.crate_version,
            self.date_utc,
            self.hostname,
            self.cpu_model,
            cores,
            self.threads,
            self.os,
            self.rustc,
        )
    }
}

/// Commit and dirty flag of the git work tree containing `dir`:
/// `git rev-parse HEAD` and `git status --porcelain`, ignoring changes under
/// `dir/reports/` (what the studies write) except in case stores. Returns `("unknown", false)` if git is missing or
/// `dir` is not inside a repository.
///
/// Uses `--no-optional-locks` so that collecting provenance never takes the
/// index lock from under a concurrent git command.
pub fn git_state(dir: &Path) -> (String, bool) {
    let git = |args: &[&str]| {
        command_stdout(
            Command::new("git")
                .arg("--no-optional-locks")
                .args(args)
                .current_dir(dir),
        )
    };
    let Some(commit) = git(&["rev-parse", "HEAD"])
        .map(|s| s.trim().to_string())
        .filter(|s| !s.is_empty())
    else {
        return (UNKNOWN.to_string(), false);
    };
    // Porcelain paths are relative to the repository root; the prefix locates
    // `dir` within it.
    let prefix = git(&["rev-parse", "--show-prefix"])
        .map(|s| s.trim().to_string())
        .unwrap_or_default();
    let dirty = match git(&["status", "--porcelain", "-z"]) {
        Some(status) => porcelain_is_dirty(&status, &format!("{prefix}reports/")),
        // The commit is known but the status is not: claim nothing clean.
        None => true,
    };
    (commit, dirty)
}

/// Whether NUL-separated `git status --porcelain -z` output lists a change
/// outside `reports_prefix`: the reports are what the studies write, so a study
/// rewriting a committed report does not make the code it ran "uncommitted".
/// Case stores (any path with a `cases/` component under the prefix) still
/// count: a study reuses them as results. A rename or copy (`R`/`C` in either
/// status letter, followed by its source path) is ignored only when both paths
/// are.
fn porcelain_is_dirty(status: &str, reports_prefix: &str) -> bool {
    let counts = |path: &str| match path.strip_prefix(reports_prefix) {
        Some(rest) => rest.starts_with("cases/") || rest.contains("/cases/"),
        None => true,
    };
    let mut recs = status.split('\0').filter(|rec| !rec.is_empty());
    while let Some(rec) = recs.next() {
        // "XY path": two ASCII status letters and a space.
        let xy = rec.get(..2).unwrap_or("");
        let mut dirty = counts(rec.get(3..).unwrap_or(""));
        if xy.contains(['R', 'C'])
            && let Some(src) = recs.next()
        {
            dirty |= counts(src);
        }
        if dirty {
            return true;
        }
    }
    false
}

/// Stdout of a command that ran and exited successfully, as UTF-8.
fn command_stdout(cmd: &mut Command) -> Option<String> {
    let out = cmd.stdin(std::process::Stdio::null()).output().ok()?;
    if !out.status.success() {
        return None;
    }
    String::from_utf8(out.stdout).ok()
}

/// The value of the first `model name` line of `/proc/cpuinfo` text.
fn parse_cpu_model(cpuinfo: &str) -> Option<String> {
    cpuinfo.lines().find_map(|line| {
        let (key, value) = line.split_once(':')?;
        (key.trim() == "model name")
            .then(|| value.trim().to_string())
            .filter(|v| !v.is_empty())
    })
}

fn hostname() -> String {
    ["/proc/sys/kernel/hostname", "/etc/hostname"]
        .iter()
        .filter_map(|p| std::fs::read_to_string(p).ok())
        .chain(std::env::var("HOSTNAME").ok())
        .map(|s| s.trim().to_string())
        .find(|s| !s.is_empty())
        .unwrap_or_else(|| UNKNOWN.to_string())
}

fn os_description() -> String {
    let base = format!("{}-{}", std::env::consts::OS, std::env::consts::ARCH);
    match std::fs::read_to_string("/proc/sys/kernel/osrelease") {
        Ok(rel) if !rel.trim().is_empty() => format!("{base} (kernel {})", rel.trim()),
        _ => base,
    }
}

/// Quote an argument for display so that the command line can be pasted
/// back into a POSIX shell (the "Generated by" lines of the reports).
pub fn shell_quote(arg: &str) -> String {
    let plain = !arg.is_empty()
        && arg
            .chars()
            .all(|c| c.is_ascii_alphanumeric() || "-_./=:,+@%".contains(c));
    if plain {
        arg.to_string()
    } else {
        format!("'{}'", arg.replace('\'', r"'\''"))
    }
}

fn now_iso8601_utc() -> String {
    SystemTime::now()
        .duration_since(UNIX_EPOCH)
        .map(|d| iso8601_utc(d.as_secs()))
        .unwrap_or_else(|_| UNKNOWN.to_string())
}

/// ISO 8601 UTC timestamp `YYYY-MM-DDTHH:MM:SSZ` for `secs` seconds after the
/// Unix epoch (proleptic Gregorian calendar, no leap seconds, as Unix time).
pub fn iso8601_utc(secs: u64) -> String {
    let days = (secs / 86_400) as i64;
    let rem = secs % 86_400;
    let (y, m, d) = civil_from_days(days);
    format!(
        "{y:04}-{m:02}-{d:02}T{:02}:{:02}:{:02}Z",
        rem / 3600,
        (rem % 3600) / 60,
        rem % 60
    )
}

/// Year, month (1–12) and day (1–31) of the day `z` days after 1970-01-01,
/// proleptic Gregorian: H. Hinnant's `civil_from_days` ("chrono-Compatible
/// Low-Level Date Algorithms"), which counts in 400-year eras starting on
/// 1 March so that the leap day falls at the end of the year.
fn civil_from_days(z: i64) -> (i64, u32, u32) {
    let z = z + 719_468; // days from 0000-03-01 to 1970-01-01
    let era = z.div_euclid(146_097);
    let doe = z.rem_euclid(146_097); // day of era, [0, 146096]
    let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365; // [0, 399]
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100); // day of March-based year, [0, 365]
    let mp = (5 * doy + 2) / 153; // March-based month, [0, 11]
    let d = (doy - (153 * mp + 2) / 5 + 1) as u32;
    let m = if mp < 10 { mp + 3 } else { mp - 9 } as u32;
    let y = yoe + era * 400 + i64::from(m <= 2);
    (y, m, d)
}

/// The 1-, 5- and 15-minute load averages (`/proc/loadavg`), if readable:
/// recorded beside wall-clock figures, which depend on it.
pub fn load_average() -> Option<[f64; 3]> {
    let t = std::fs::read_to_string("/proc/loadavg").ok()?;
    let v: Vec<f64> = t
        .split_whitespace()
        .take(3)
        .filter_map(|x| x.parse().ok())
        .collect();
    (v.len() == 3).then(|| [v[0], v[1], v[2]])
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A quoted argument reaches a POSIX shell's command unchanged (the
    /// "Generated by" lines run as written).
    #[test]
    fn shell_quote_round_trips_through_sh() {
        for arg in [
            "plain-arg_1.5",
            r#"scheme.dmp_vars=["rho","p"]"#,
            "it's",
            "a b",
            "particles={\"n\":3}",
            "",
        ] {
            let o = std::process::Command::new("sh")
                .arg("-c")
                .arg(format!("printf %s {}", shell_quote(arg)))
                .output()
                .expect("sh");
            assert_eq!(String::from_utf8(o.stdout).unwrap(), arg);
        }
    }

    #[test]
    fn iso8601_known_instants() {
        // Cross-checked with `date -u -d @<secs> +%FT%TZ`.
        assert_eq!(iso8601_utc(0), "1970-01-01T00:00:00Z");
        assert_eq!(iso8601_utc(951_782_400), "2000-02-29T00:00:00Z");
        assert_eq!(iso8601_utc(1_709_210_096), "2024-02-29T12:34:56Z");
        assert_eq!(iso8601_utc(4_107_542_399), "2100-02-28T23:59:59Z");
        assert_eq!(iso8601_utc(4_107_542_400), "2100-03-01T00:00:00Z");
    }

    #[test]
    fn civil_from_days_matches_day_by_day_calendar() {
        // Independent check: walk the calendar one day at a time from 1970 to
        // 2500 using the Gregorian leap rule directly.
        let leap = |y: i64| (y % 4 == 0 && y % 100 != 0) || y % 400 == 0;
        let month_len = |y: i64, m: u32| match m {
            1 | 3 | 5 | 7 | 8 | 10 | 12 => 31,
            4 | 6 | 9 | 11 => 30,
            _ if leap(y) => 29,
            _ => 28,
        };
        let (mut y, mut m, mut d) = (1970i64, 1u32, 1u32);
        for z in 0..(530 * 366) {
            assert_eq!(civil_from_days(z), (y, m, d), "day {z}");
            d += 1;
            if d > month_len(y, m) {
                d = 1;
                m += 1;
                if m > 12 {
                    m = 1;
                    y += 1;
                }
            }
        }
    }

    #[test]
    fn cpu_model_is_parsed_from_cpuinfo() {
        let text = "processor\t: 0\nvendor_id\t: GenuineIntel\nmodel\t\t: 85\n\
                    model name\t: Intel(R) Xeon(R) CPU @ 2.00GHz\nstepping\t: 3\n\n\
                    processor\t: 1\nmodel name\t: other\n";
        assert_eq!(
            parse_cpu_model(text).as_deref(),
            Some("Intel(R) Xeon(R) CPU @ 2.00GHz")
        );
        assert_eq!(parse_cpu_model("processor : 0\nBogoMIPS : 50\n"), None);
    }

    #[test]
    fn changes_under_reports_do_not_make_the_tree_dirty() {
        let ignore = "reports/";
        assert!(!porcelain_is_dirty("", ignore));
        assert!(!porcelain_is_dirty("?? reports/\0", ignore));
        assert!(!porcelain_is_dirty("?? reports/run 1/table.md\0", ignore));
        assert!(porcelain_is_dirty("?? src/new.rs\0", ignore));
        // A study rewriting a committed report.
        assert!(!porcelain_is_dirty(" M reports/summary.md\0", ignore));
        assert!(!porcelain_is_dirty(" D reports/old/fig.png\0", ignore));
        assert!(porcelain_is_dirty(" M src/lib.rs\0", ignore));
        assert!(porcelain_is_dirty(
            "M  README.md\0 M reports/a.md\0",
            ignore
        ));
        // Renames: both paths must be under reports/.
        assert!(!porcelain_is_dirty(
            "R  reports/b.md\0reports/a.md\0",
            ignore
        ));
        assert!(porcelain_is_dirty("R  reports/b.md\0src/a.rs\0", ignore));
        assert!(porcelain_is_dirty("R  src/b.rs\0reports/a.md\0", ignore));
        // A work-tree rename (second status letter), and a non-ASCII source path.
        assert!(!porcelain_is_dirty(
            " R reports/b.md\0reports/a.md\0",
            ignore
        ));
        assert!(porcelain_is_dirty(" R reports/b.md\0abé.rs\0", ignore));
        assert!(porcelain_is_dirty(" M é\0", ignore));
        // Case stores are results a study reuses: they count.
        assert!(porcelain_is_dirty(
            " M reports/ringleb-quick/cases/c.json\0",
            ignore
        ));
        assert!(porcelain_is_dirty("?? reports/cases/c.json\0", ignore));
        assert!(!porcelain_is_dirty(
            " M reports/ringleb-quick/casesx.md\0",
            ignore
        ));
        assert!(porcelain_is_dirty(
            "?? reports/a.md\0 M src/lib.rs\0",
            ignore
        ));
        assert!(porcelain_is_dirty("?? reportsx\0", ignore));
        // Crate in a sub-directory of the repository.
        assert!(!porcelain_is_dirty(
            "?? crate/reports/x\0",
            "crate/reports/"
        ));
        assert!(porcelain_is_dirty("?? reports/x\0", "crate/reports/"));
    }

    #[test]
    fn git_state_outside_a_repository_is_unknown() {
        let dir = std::env::temp_dir().join(format!("sphmood-prov-norepo-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        // GIT_CEILING_DIRECTORIES is not set here, so only assert if the temp
        // dir is genuinely outside any repository.
        let inside = command_stdout(
            Command::new("git")
                .args(["rev-parse", "--is-inside-work-tree"])
                .current_dir(&dir),
        );
        if inside.is_none() {
            assert_eq!(git_state(&dir), ("unknown".to_string(), false));
        }
        let _ = std::fs::remove_dir_all(&dir);
    }

    #[test]
    fn git_state_of_a_scratch_repository() {
        // Needs git; skipped (not failed) on a machine without it.
        if command_stdout(Command::new("git").arg("--version")).is_none() {
            eprintln!("git not available: skipping");
            return;
        }
        let dir = std::env::temp_dir().join(format!("sphmood-prov-repo-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(dir.join("reports")).unwrap();
        let run = |args: &[&str]| {
            let ok = Command::new("git")
                .args([
                    "-c",
                    "user.name=t",
                    "-c",
                    "user.email=t@t",
                    "-c",
                    "commit.gpgsign=false",
                ])
                .args(args)
                .current_dir(&dir)
                .output()
                .unwrap()
                .status
                .success();
            assert!(ok, "git {args:?}");
        };
        run(&["init", "-q"]);
        std::fs::write(dir.join("a.txt"), "a").unwrap();
        run(&["add", "a.txt"]);
        run(&["commit", "-q", "-m", "init"]);
        let (commit, dirty) = git_state(&dir);
        assert_eq!(commit.len(), 40, "{commit}");
        assert!(commit.chars().all(|c| c.is_ascii_hexdigit()));
        assert!(!dirty);
        std::fs::write(dir.join("reports/out.md"), "r").unwrap();
        assert_eq!(git_state(&dir), (commit.clone(), false), "untracked report");
        std::fs::write(dir.join("a.txt"), "b").unwrap();
        assert_eq!(git_state(&dir), (commit, true), "modified tracked file");
        let _ = std::fs::remove_dir_all(&dir);
    }

    #[test]
    fn collect_fills_every_field_and_round_trips() {
        let p = Provenance::collect(3);
        assert_eq!(p.threads, 3);
        assert!(!p.hostname.is_empty() && !p.cpu_model.is_empty() && !p.os.is_empty());
        assert!(
            p.date_utc == "unknown" || p.date_utc.len() == 20,
            "{}",
            p.date_utc
        );
        assert!(!p.command_line.is_empty());
        assert!(
            !p.command_line[0].contains('/'),
            "the program is named without its directory: {}",
            p.command_line[0]
        );
        let json = serde_json::to_string(&p).unwrap();
        let back: Provenance = serde_json::from_str(&json).unwrap();
        assert_eq!(back, p);
        let md = p.to_markdown();
        assert!(md.contains(&p.commit) && md.contains(&p.date_utc), "{md}");
        assert!(md.lines().all(|l| l.starts_with("- ")), "{md}");
    }

    #[test]
    fn code_id_marks_dirty_trees() {
        let mut p = Provenance::collect(1);
        p.commit = "abc".into();
        p.dirty = false;
        assert_eq!(p.code_id(), "abc");
        p.dirty = true;
        assert_eq!(p.code_id(), "abc-dirty");
    }

    #[test]
    fn shell_quoting() {
        assert_eq!(shell_quote("--cases=sod,ringleb"), "--cases=sod,ringleb");
        assert_eq!(shell_quote("a b"), "'a b'");
        assert_eq!(shell_quote("it's"), r"'it'\''s'");
        assert_eq!(shell_quote(""), "''");
    }
}
