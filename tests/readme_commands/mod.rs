//! The commands of the README's ```` ```sh ```` blocks, parsed into the binary
//! they run and its arguments. Shared by `tests/test_readme.rs` (the `study`
//! and `bench` commands) and `reference/tests/test_readme.rs` (the `reference`
//! commands, whose binary belongs to the other crate).
//!
//! A line is `cargo run [--release] --bin NAME -- ARGS… [# comment]`, optionally
//! after `printf '…' |` (its text, with `\n` expanded, is the command's stdin),
//! or `cargo test …`. Anything else, and a `cargo run` line with arguments
//! between `--bin NAME` and `--` (cargo would hand them, and a literal `--`, to
//! the binary), is an error: the README must contain only commands that run.

#![allow(dead_code)]

use std::path::Path;

/// One README command.
#[derive(Debug, Clone, PartialEq)]
pub struct ReadmeCommand {
    /// The line as written.
    pub line: String,
    /// `cargo run`: the binary; `cargo test`: `None`.
    pub bin: Option<String>,
    /// The arguments passed to the binary (after `--`), or to `cargo test`.
    pub args: Vec<String>,
    /// Standard input (from a `printf '…' |` prefix).
    pub stdin: Option<String>,
}

/// The README of the workspace (`README.md` beside the root `Cargo.toml`).
pub fn readme(workspace_root: &Path) -> String {
    std::fs::read_to_string(workspace_root.join("README.md")).expect("read README.md")
}

/// The lines of the ```` ```sh ```` blocks.
pub fn sh_lines(readme: &str) -> Vec<String> {
    let mut out = Vec::new();
    let mut inside = false;
    for line in readme.lines() {
        let t = line.trim();
        if inside {
            if t.starts_with("```") {
                inside = false;
            } else {
                out.push(line.to_string());
            }
        } else if t == "```sh" {
            inside = true;
        }
    }
    assert!(!inside, "README: unterminated ```sh block");
    out
}

/// Shell-like words: whitespace-separated, with '…' and "…" quoting (no
/// escapes inside single quotes, as in sh); a `#` starting a word begins a
/// comment. `|` is returned as its own word.
pub fn words(line: &str) -> Result<Vec<String>, String> {
    let mut out = Vec::new();
    let mut cur = String::new();
    let mut in_word = false;
    let mut chars = line.chars().peekable();
    while let Some(c) = chars.next() {
        match c {
            '\'' | '"' => {
                in_word = true;
                loop {
                    match chars.next() {
                        Some(q) if q == c => break,
                        Some('\\') if c == '"' => {
                            if let Some(n) = chars.next() {
                                cur.push(n);
                            }
                        }
                        Some(x) => cur.push(x),
                        None => return Err(format!("unterminated quote in {line:?}")),
                    }
                }
            }
            '#' if !in_word => break,
            '|' if !in_word => out.push("|".to_string()),
            c if c.is_whitespace() => {
                if in_word {
                    out.push(std::mem::take(&mut cur));
                    in_word = false;
                }
            }
            c => {
                in_word = true;
                cur.push(c);
            }
        }
    }
    if in_word {
        out.push(cur);
    }
    Ok(out)
}

/// Parses one non-empty, non-comment line.
pub fn parse(line: &str) -> Result<ReadmeCommand, String> {
    let mut w = words(line)?;
    let mut stdin = None;
    if w.first().map(String::as_str) == Some("printf") {
        let bar = w
            .iter()
            .position(|x| x == "|")
            .ok_or_else(|| format!("printf without a pipe: {line:?}"))?;
        if bar != 2 {
            return Err(format!("expected printf 'TEXT' | …: {line:?}"));
        }
        stdin = Some(w[1].replace("\\n", "\n"));
        w.drain(..=bar);
    }
    match w.iter().map(String::as_str).collect::<Vec<_>>().as_slice() {
        ["cargo", "test", rest @ ..] => Ok(ReadmeCommand {
            line: line.to_string(),
            bin: None,
            args: rest.iter().map(|s| s.to_string()).collect(),
            stdin,
        }),
        ["cargo", "run", rest @ ..] => {
            let sep = rest.iter().position(|&x| x == "--");
            let (cargo_args, bin_args) = match sep {
                Some(i) => (&rest[..i], &rest[i + 1..]),
                None => (rest, &[][..]),
            };
            let mut bin = None;
            let mut i = 0;
            while i < cargo_args.len() {
                match cargo_args[i] {
                    "--release" => i += 1,
                    "--bin" if i + 1 < cargo_args.len() => {
                        bin = Some(cargo_args[i + 1].to_string());
                        i += 2;
                    }
                    other => {
                        return Err(format!(
                            "`{other}` before `--` (cargo passes it and a literal `--` to the binary; \
                             write `cargo run --release --bin NAME -- ARGS`): {line:?}"
                        ));
                    }
                }
            }
            let bin = bin.ok_or_else(|| format!("cargo run without --bin: {line:?}"))?;
            Ok(ReadmeCommand {
                line: line.to_string(),
                bin: Some(bin),
                args: bin_args.iter().map(|s| s.to_string()).collect(),
                stdin,
            })
        }
        _ => Err(format!(
            "not a command the README test knows (cargo run/test): {line:?}"
        )),
    }
}

/// Every command of the README's sh blocks (comment-only and blank lines skipped).
pub fn commands(readme: &str) -> Result<Vec<ReadmeCommand>, String> {
    sh_lines(readme)
        .iter()
        .filter(|l| {
            let t = l.trim();
            !t.is_empty() && !t.starts_with('#')
        })
        .map(|l| parse(l.trim()))
        .collect()
}

/// Replaces the value of `flag` (`--flag VALUE`) by `value`, or appends
/// `flag value` when absent.
pub fn set_flag(args: &mut Vec<String>, flag: &str, value: &str) {
    match args.iter().position(|a| a == flag) {
        Some(i) if i + 1 < args.len() => args[i + 1] = value.to_string(),
        _ => {
            args.push(flag.to_string());
            args.push(value.to_string());
        }
    }
}
