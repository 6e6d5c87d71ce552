//! External solvers (docs/external.md): a program that honours the file
//! contract is run on a case's scene and initial particles, and its final
//! particles are read back, so the harness measures it exactly as its own
//! solver (errors against the same exact solutions, the same tables, orders,
//! gates and figures).
//!
//! Per case the harness writes `scene.json` (the scene as run), `initial.csv`
//! (`kind,x[,y],V,m,rho,u[,v],p`, `kind` = `fluid` or `boundary`) and an empty
//! `out/`, runs the command through `sh -c` with `{scene}`, `{initial}` and
//! `{out}` replaced by their paths, and reads `out/particles.csv` (columns by
//! name: `x[,y],V,rho,u[,v],p`, one row per fluid particle) and the optional
//! `out/summary.json` (`steps`, `t_final`, `wall_s`, `failure`). Whatever goes
//! wrong with the program or its output is a failure of that case
//! ([`RunSummary::failure`]) naming the file, row and column, never an error of
//! the study and never a non-finite number in a report.

use crate::harness::exact;
use crate::harness::store::{fingerprint, fnv1a64};
use crate::scene::{Boundary, Scene};
use crate::solver::particles::Particles;
use crate::solver::physics::{IdealGas, Prim, Vect};
use crate::solver::time::{Drift, RunSummary};
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

/// Default wall time allowed to one external case, in seconds.
pub const DEFAULT_TIMEOUT_S: f64 = 3600.0;

/// Names of built-in series, which an external series may not take.
const RESERVED: [&str; 6] = ["base", "paper", "robust", "sph-ale", "av-sph", "external"];

/// The marker file of a case directory the harness wrote (it clears only such
/// a directory).
const MARKER: &str = ".sphmood-external";

/// The placeholders of an external command line.
const PLACEHOLDERS: [&str; 3] = ["{scene}", "{initial}", "{out}"];

/// An external solver: its command line, the name of its series, its time-out
/// and the code fingerprint that keys its stored cases (the command and a hash
/// of every existing file it names).
#[derive(Clone, Debug, PartialEq)]
pub struct External {
    /// The command line as given (with placeholders).
    pub command: String,
    /// The series' name (`--external-name`, or from the command). One program
    /// per process: the name is kept for the process's life, so the studies'
    /// scheme tables, which label series by `&'static str`, take it as it is.
    pub name: &'static str,
    /// Wall time allowed to one case.
    pub timeout: Duration,
    /// Every file the command names, with its FNV-1a hash (hex), in order.
    pub files: Vec<(PathBuf, String)>,
    /// `ext-<16 hex>`: the fingerprint of the command and the file hashes; it
    /// stands where a built-in case has the solver's source hash.
    pub code: String,
}

impl External {
    /// Checks the options and hashes the files the command names. Errors name
    /// the option (`--external`, `--external-name`, `--external-timeout`).
    pub fn new(command: &str, name: Option<&str>, timeout_s: f64) -> Result<External, String> {
        if command.trim().is_empty() {
            return Err("--external: the command line is empty".into());
        }
        if !command.contains("{out}") {
            return Err(format!(
                "--external: the command line must contain {{out}} (the directory the program writes particles.csv to); got `{command}`"
            ));
        }
        let timeout = Duration::try_from_secs_f64(timeout_s)
            .ok()
            .filter(|_| timeout_s > 0.0)
            .ok_or_else(|| {
                format!(
                    "--external-timeout: must be a number of seconds > 0 (at most about 1.8e19), got {timeout_s}"
                )
            })?;
        let files = named_files(command)?;
        let name = match name {
            Some(n) => n.to_string(),
            None => default_name(command, &files),
        };
        if name.is_empty()
            || !name
                .chars()
                .all(|c| c.is_ascii_alphanumeric() || c == '-' || c == '_')
        {
            return Err(format!(
                "--external-name: letters, digits, '-' and '_' only (it names the series and its case ids), got `{name}`"
            ));
        }
        if RESERVED.contains(&name.as_str()) {
            return Err(format!(
                "--external-name: `{name}` names a built-in series (reserved: {}); give the program another name",
                RESERVED.join(", ")
            ));
        }
        let mut parts: Vec<String> = vec![command.to_string()];
        for (p, h) in &files {
            parts.push(format!("{}={h}", p.display()));
        }
        let refs: Vec<&str> = parts.iter().map(String::as_str).collect();
        let code = format!("ext-{}", fingerprint(&refs));
        Ok(External {
            command: command.to_string(),
            name: Box::leak(name.into_boxed_str()),
            timeout,
            files,
            code,
        })
    }

    /// What the fingerprint of a case run by this program records (so a stale
    /// entry can say what changed): the command and the hash of every file.
    pub fn about(&self) -> serde_json::Value {
        let files: serde_json::Map<String, serde_json::Value> = self
            .files
            .iter()
            .map(|(p, h)| (p.display().to_string(), serde_json::Value::from(h.clone())))
            .collect();
        serde_json::json!({ "command": self.command, "files": files })
    }

    /// Runs the program on `scene` with the initial particles `initial` in the
    /// case directory `dir` (created; earlier contents replaced) and returns the
    /// final particles (the boundary ones as given) and the summary. `Err` only
    /// when the harness cannot write its files; a failure of the program or of
    /// its output is [`RunSummary::failure`], with the initial particles.
    pub fn run<const D: usize>(
        &self,
        scene: &Scene,
        initial: &Particles<D>,
        dir: &Path,
    ) -> Result<(Particles<D>, RunSummary), String> {
        if let Some(why) = refusal(scene)? {
            return Err(why);
        }
        let gas = IdealGas::new(scene.gamma)?;
        let io = |p: &Path, e: std::io::Error| format!("{}: {e}", p.display());
        if dir.exists() {
            if !dir.join(MARKER).is_file() {
                return Err(format!(
                    "{}: exists and was not written by the harness (no {MARKER} in it); it is not cleared: move it, or choose another --out",
                    dir.display()
                ));
            }
            std::fs::remove_dir_all(dir).map_err(|e| io(dir, e))?;
        }
        let out = dir.join("out");
        std::fs::create_dir_all(&out).map_err(|e| io(&out, e))?;
        let dir = std::fs::canonicalize(dir).map_err(|e| io(dir, e))?;
        let marker = dir.join(MARKER);
        std::fs::write(
            &marker,
            "a case directory of sphmood's external-solver runs (docs/external.md)\n",
        )
        .map_err(|e| io(&marker, e))?;
        let out = dir.join("out");
        let scene_path = dir.join("scene.json");
        let text = serde_json::to_string_pretty(scene).map_err(|e| e.to_string())?;
        std::fs::write(&scene_path, text + "\n").map_err(|e| io(&scene_path, e))?;
        let initial_path = dir.join("initial.csv");
        std::fs::write(&initial_path, initial_csv(initial, &gas))
            .map_err(|e| io(&initial_path, e))?;
        let mut summary = RunSummary {
            particles: (0..initial.len()).filter(|&i| !initial.fixed[i]).count(),
            ghosts: initial.fixed.iter().filter(|f| **f).count(),
            t_final: scene.time.t_end,
            ..Default::default()
        };
        let t0 = Instant::now();
        let status = self.execute(&dir, &[&scene_path, &initial_path, &out])?;
        summary.wall_s = t0.elapsed().as_secs_f64();
        let transient = scene.time.steady.is_none();
        let result = status
            .and_then(|()| read_summary(&out.join("summary.json"), &mut summary, transient))
            .and_then(|()| read_particles(&out.join("particles.csv"), initial, &gas));
        match result {
            Ok(p) => {
                summary.drift = Drift::between(&initial.totals(), &p.totals());
                let (min_rho, min_p) = minima(&p, &gas);
                summary.min_rho = min_rho;
                summary.min_p = min_p;
                Ok((p, summary))
            }
            Err(why) => {
                summary.failure = Some(format!("{}: {why}", self.name));
                Ok((initial.clone(), summary))
            }
        }
    }

    /// Runs the command in `dir` with the placeholders replaced by `paths`;
    /// `Ok(Err(why))` when the program failed (status, signal, time-out).
    fn execute(&self, dir: &Path, paths: &[&Path; 3]) -> Result<Result<(), String>, String> {
        let mut line = self.command.clone();
        for (ph, p) in PLACEHOLDERS.iter().zip(paths) {
            line = line.replace(ph, &shell_quote(&p.display().to_string()));
        }
        let file = |name: &str| {
            let p = dir.join(name);
            std::fs::File::create(&p).map_err(|e| format!("{}: {e}", p.display()))
        };
        use std::os::unix::process::CommandExt as _;
        let mut child = std::process::Command::new("sh")
            .process_group(0)
            .arg("-c")
            .arg(&line)
            .stdin(std::process::Stdio::null())
            .stdout(file("stdout.txt")?)
            .stderr(file("stderr.txt")?)
            .spawn()
            .map_err(|e| format!("--external: cannot start `sh -c {line}`: {e}"))?;
        let t0 = Instant::now();
        let status = loop {
            match child.try_wait() {
                Ok(Some(s)) => break s,
                Ok(None) if t0.elapsed() > self.timeout => {
                    // The whole process group: the shell and what it started.
                    let _ = std::process::Command::new("kill")
                        .args(["-KILL", "--", &format!("-{}", child.id())])
                        .status();
                    let _ = child.kill();
                    let _ = child.wait();
                    return Ok(Err(format!(
                        "killed after the time-out of {} s (--external-timeout){}",
                        self.timeout.as_secs_f64(),
                        stderr_tail(dir)
                    )));
                }
                Ok(None) => std::thread::sleep(Duration::from_millis(10)),
                Err(e) => return Err(format!("--external: waiting for the program: {e}")),
            }
        };
        if status.success() {
            return Ok(Ok(()));
        }
        let how = match status.code() {
            Some(c) => format!("exit status {c}"),
            None => "ended by a signal".to_string(),
        };
        Ok(Err(format!("{how}{}", stderr_tail(dir))))
    }
}

/// Why an external solver cannot be given `scene` (`None` when it can): a
/// boundary layer that follows the exact solution in time cannot be written as
/// fixed boundary particles of `initial.csv`.
pub fn refusal(scene: &Scene) -> Result<Option<String>, String> {
    let moving = matches!(exact::for_scene(scene)?, Some((_, true)));
    if moving && matches!(scene.boundary, Boundary::Ghost { .. }) {
        return Ok(Some(format!(
            "scene `{}`: its boundary layer follows the exact solution in time (refilled at every stage), which initial.csv cannot hold; an external solver cannot be given this scene (docs/external.md)",
            scene.name
        )));
    }
    Ok(None)
}

/// `'…'` quoting for `sh`.
fn shell_quote(s: &str) -> String {
    format!("'{}'", s.replace('\'', "'\\''"))
}

/// The words of the command that name existing files (placeholders and
/// options aside), as paths, or bare names found on `PATH`; with their hashes.
fn named_files(command: &str) -> Result<Vec<(PathBuf, String)>, String> {
    let mut files = Vec::new();
    for word in command.split_whitespace() {
        let w = word.trim_matches(|c| c == '\'' || c == '"');
        if w.is_empty() || w.contains('{') || w.starts_with('-') {
            continue;
        }
        let path = if w.contains('/') {
            Some(PathBuf::from(w))
        } else {
            std::env::var_os("PATH")
                .and_then(|paths| {
                    std::env::split_paths(&paths)
                        .map(|d| d.join(w))
                        .find(|p| p.is_file())
                })
                .or_else(|| Some(PathBuf::from(w)))
        };
        let Some(p) = path.filter(|p| p.is_file()) else {
            continue;
        };
        let bytes = std::fs::read(&p).map_err(|e| format!("--external: {}: {e}", p.display()))?;
        files.push((p, format!("{:016x}", fnv1a64(&bytes))));
    }
    Ok(files)
}

/// The file stem of the last word naming an existing file, else of the first word.
fn default_name(command: &str, files: &[(PathBuf, String)]) -> String {
    let stem = |p: &Path| {
        p.file_stem()
            .map(|s| s.to_string_lossy().to_string())
            .unwrap_or_default()
    };
    let raw = match files.last() {
        Some((p, _)) => stem(p),
        None => stem(Path::new(command.split_whitespace().next().unwrap_or(""))),
    };
    raw.chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || c == '-' || c == '_' {
                c
            } else {
                '_'
            }
        })
        .collect()
}

/// The last lines of the program's stderr, as `; stderr: …` (empty if none).
fn stderr_tail(dir: &Path) -> String {
    let text = std::fs::read_to_string(dir.join("stderr.txt")).unwrap_or_default();
    let lines: Vec<&str> = text.lines().filter(|l| !l.trim().is_empty()).collect();
    if lines.is_empty() {
        return String::new();
    }
    let tail = lines[lines.len().saturating_sub(3)..].join(" | ");
    format!("; stderr: {tail}")
}

/// Column names of the positions and velocities.
const AXES: [&str; 2] = ["x", "y"];
const VEL: [&str; 2] = ["u", "v"];

/// `initial.csv`: `kind,x[,y],V,m,rho,u[,v],p`, one row per particle, 17
/// significant digits.
fn initial_csv<const D: usize>(p: &Particles<D>, gas: &IdealGas) -> String {
    let mut head = vec!["kind".to_string()];
    head.extend(AXES[..D].iter().map(|s| s.to_string()));
    head.extend(["V", "m", "rho"].map(String::from));
    head.extend(VEL[..D].iter().map(|s| s.to_string()));
    head.push("p".into());
    let mut s = head.join(",") + "\n";
    for i in 0..p.len() {
        let w = gas.to_prim(&p.u(i));
        let mut row = vec![if p.fixed[i] { "boundary" } else { "fluid" }.to_string()];
        let mut vals: Vec<f64> = p.pos[i].iter().copied().collect();
        vals.extend([p.vol[i], p.q[i].rho, w.rho]);
        vals.extend(w.vel.iter().copied());
        vals.push(w.p);
        row.extend(vals.iter().map(|v| format!("{v:.16e}")));
        s.push_str(&row.join(","));
        s.push('\n');
    }
    s
}

/// Reads the optional `summary.json` into `summary`; a transient scene's run
/// must reach its `t_end` (a program that stops early fails its case).
fn read_summary(path: &Path, summary: &mut RunSummary, transient: bool) -> Result<(), String> {
    // Before reading, `t_final` holds the scene's t_end (the default).
    let t_end = summary.t_final;
    read_summary_fields(path, summary)?;
    if transient && summary.t_final < t_end {
        return Err(format!(
            "out/summary.json: field `t_final`: the program stopped at t = {} before the scene's t_end = {t_end}",
            summary.t_final
        ));
    }
    Ok(())
}

/// The fields of `summary.json`, read into `summary`.
fn read_summary_fields(path: &Path, summary: &mut RunSummary) -> Result<(), String> {
    if !path.exists() {
        return Ok(());
    }
    let name = "out/summary.json";
    let text = std::fs::read_to_string(path).map_err(|e| format!("{name}: {e}"))?;
    let v: serde_json::Value =
        serde_json::from_str(&text).map_err(|e| format!("{name}: not JSON: {e}"))?;
    let Some(obj) = v.as_object() else {
        return Err(format!("{name}: must be a JSON object"));
    };
    if let Some(f) = obj.get("failure").filter(|f| !f.is_null()) {
        let why = f.as_str().map_or_else(|| f.to_string(), str::to_string);
        return Err(format!("the program reports a failure: {why}"));
    }
    let num = |key: &str| -> Result<Option<f64>, String> {
        match obj.get(key) {
            None | Some(serde_json::Value::Null) => Ok(None),
            Some(x) => match x.as_f64() {
                Some(v) if v.is_finite() && v >= 0.0 => Ok(Some(v)),
                _ => Err(format!(
                    "{name}: field `{key}`: must be a finite number >= 0, got {x}"
                )),
            },
        }
    };
    if let Some(x) = obj.get("steps").filter(|x| !x.is_null()) {
        summary.steps = x
            .as_u64()
            .ok_or_else(|| format!("{name}: field `steps`: must be an integer >= 0, got {x}"))?;
    }
    if let Some(t) = num("t_final")? {
        if t <= 0.0 {
            return Err(format!("{name}: field `t_final`: must be > 0, got {t}"));
        }
        summary.t_final = t;
    }
    if let Some(w) = num("wall_s")? {
        summary.wall_s = w;
    }
    Ok(())
}

/// Reads `particles.csv`: the fluid particles of `initial` replaced by its rows
/// (positions, volumes, states), the boundary ones kept.
fn read_particles<const D: usize>(
    path: &Path,
    initial: &Particles<D>,
    gas: &IdealGas,
) -> Result<Particles<D>, String> {
    let name = "out/particles.csv";
    let text = std::fs::read_to_string(path).map_err(|e| match e.kind() {
        std::io::ErrorKind::NotFound => format!("{name}: missing (the program wrote no particles)"),
        _ => format!("{name}: {e}"),
    })?;
    let mut lines = text
        .lines()
        .enumerate()
        .filter(|(_, l)| !l.trim().is_empty());
    let Some((_, head)) = lines.next() else {
        return Err(format!("{name}: empty (no header line)"));
    };
    let head: Vec<&str> = head.split(',').map(str::trim).collect();
    let mut want: Vec<&str> = AXES[..D].to_vec();
    want.extend(["V", "rho"]);
    want.extend(&VEL[..D]);
    want.push("p");
    let mut col = Vec::with_capacity(want.len());
    for w in &want {
        let k = head.iter().position(|h| h == w).ok_or_else(|| {
            format!(
                "{name}: no column `{w}` in the header (needs {}; has {})",
                want.join(","),
                head.join(",")
            )
        })?;
        col.push(k);
    }
    let fluid: Vec<usize> = (0..initial.len()).filter(|&i| !initial.fixed[i]).collect();
    let mut p = initial.clone();
    let mut rows = 0usize;
    for (line_no, line) in lines {
        let row = line_no + 1;
        let cells: Vec<&str> = line.split(',').map(str::trim).collect();
        if cells.len() != head.len() {
            return Err(format!(
                "{name}: row {row}: {} values, the header has {}",
                cells.len(),
                head.len()
            ));
        }
        let mut v = [0.0f64; 7];
        for (j, (&k, w)) in col.iter().zip(&want).enumerate() {
            let x: f64 = cells[k].parse().map_err(|_| {
                format!(
                    "{name}: row {row}, column {w}: `{}` is not a number",
                    cells[k]
                )
            })?;
            if !x.is_finite() {
                return Err(format!("{name}: row {row}, column {w}: {x} is not finite"));
            }
            if matches!(*w, "V" | "rho" | "p") && x <= 0.0 {
                return Err(format!(
                    "{name}: row {row}, column {w}: {x} is not positive"
                ));
            }
            v[j] = x;
        }
        let Some(&i) = fluid.get(rows) else {
            rows += 1;
            continue;
        };
        rows += 1;
        let mut pos = Vect::<D>::zeros();
        let mut vel = Vect::<D>::zeros();
        for d in 0..D {
            pos[d] = v[d];
            vel[d] = v[D + 2 + d];
        }
        let (vol, rho, pr) = (v[D], v[D + 1], v[2 * D + 2]);
        p.pos[i] = pos;
        p.vol[i] = vol;
        let q = gas.to_cons(&Prim { rho, vel, p: pr }) * vol;
        if !(q.rho.is_finite() && q.energy.is_finite() && q.mom.iter().all(|m| m.is_finite())) {
            return Err(format!(
                "{name}: row {row}: the state overflows (mass, momentum or energy is not finite)"
            ));
        }
        p.q[i] = q;
    }
    if rows != fluid.len() {
        return Err(format!(
            "{name}: {rows} rows, but initial.csv has {} fluid particles (one row per fluid particle is required)",
            fluid.len()
        ));
    }
    Ok(p)
}

/// The smallest density and pressure over the fluid particles.
fn minima<const D: usize>(p: &Particles<D>, gas: &IdealGas) -> (f64, f64) {
    let mut m = (f64::INFINITY, f64::INFINITY);
    for i in (0..p.len()).filter(|&i| !p.fixed[i]) {
        let w = gas.to_prim(&p.u(i));
        m = (m.0.min(w.rho), m.1.min(w.p));
    }
    m
}

/// The command-line options of an external solver (`study run` and the
/// studies that take one; docs/external.md).
#[derive(clap::Args, Debug, Clone, Default)]
pub struct ExternalArgs {
    /// Run the cases with an external program instead of the built-in scheme:
    /// a command line for `sh -c` in which `{scene}`, `{initial}` and `{out}`
    /// stand for the case's files (docs/external.md, the file contract). A
    /// study runs its resolutions with it as one series, shown beside the
    /// built-in series the case store holds (those are not run).
    #[arg(long, value_name = "COMMAND")]
    pub external: Option<String>,
    /// The external series' name in tables, figures and case ids (default:
    /// from the command, the file name of its last word naming a file).
    #[arg(long, value_name = "NAME", requires = "external")]
    pub external_name: Option<String>,
    /// Wall time allowed to one external case, in seconds (default 3600): the
    /// program is killed after it and the case fails.
    #[arg(long, value_name = "SECONDS", requires = "external")]
    pub external_timeout: Option<f64>,
}

impl ExternalArgs {
    /// The external solver asked for, checked (`None` without `--external`).
    pub fn solver(&self) -> Result<Option<std::sync::Arc<External>>, String> {
        let Some(cmd) = &self.external else {
            return Ok(None);
        };
        let t = self.external_timeout.unwrap_or(DEFAULT_TIMEOUT_S);
        External::new(cmd, self.external_name.as_deref(), t).map(|x| Some(std::sync::Arc::new(x)))
    }

    /// The flags as a study's "Generated by" line shows them (empty without).
    pub fn flags(&self) -> String {
        let Some(cmd) = &self.external else {
            return String::new();
        };
        let mut s = format!(" --external {}", shell_quote(cmd));
        if let Some(n) = &self.external_name {
            s.push_str(&format!(" --external-name {n}"));
        }
        if let Some(t) = self.external_timeout {
            s.push_str(&format!(" --external-timeout {t}"));
        }
        s
    }
}

/// The markdown section a study's report gives an external series: the
/// program, what keys its cases, and the cases left out (`skipped`: id and why).
pub fn report_section(x: &External, skipped: &[(String, String)]) -> String {
    let mut s = format!(
        "\n## External solver `{}`\n\nThe series `{}` was computed by an external program through the file contract of docs/external.md (the harness wrote each case's scene and initial particles, ran the program and measured its `particles.csv` exactly as its own runs); the built-in series are shown where the case store held them (they were not run).\n\n- command: `{}`\n- code fingerprint: `{}`\n",
        x.name, x.name, x.command, x.code
    );
    for (p, h) in &x.files {
        s.push_str(&format!("- file `{}`: FNV-1a `{h}`\n", p.display()));
    }
    if !skipped.is_empty() {
        s.push_str(&format!(
            "\n{} case(s) were not given to the program:\n\n",
            skipped.len()
        ));
        for (id, why) in skipped {
            s.push_str(&format!("- `{id}`: {why}\n"));
        }
    }
    s
}

/// Where a study writes its report with an external solver and no `--out`:
/// `target/external/<study>-<name>/` (never the committed `reports/`).
pub fn default_out(study: &str, x: &External) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("target")
        .join("external")
        .join(format!("{study}-{}", x.name))
}
