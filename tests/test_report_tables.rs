//! Every markdown table in the committed reports is well formed: each row has
//! as many cells as its header, so a renderer shows every value under its
//! column (a failure message appended after the last cell used to fall outside
//! the table).

use std::path::{Path, PathBuf};

fn markdown_files(dir: &Path, out: &mut Vec<PathBuf>) {
    let Ok(entries) = std::fs::read_dir(dir) else {
        return;
    };
    for e in entries.flatten() {
        let p = e.path();
        if p.is_dir() {
            markdown_files(&p, out);
        } else if p.extension().is_some_and(|x| x == "md") {
            out.push(p);
        }
    }
}

/// Cells of a table row `| a | b |`, with `\|` inside a cell not splitting it.
fn cells(line: &str) -> usize {
    let body = line.trim().trim_start_matches('|').trim_end_matches('|');
    let mut n = 1;
    let mut prev = ' ';
    for c in body.chars() {
        if c == '|' && prev != '\\' {
            n += 1;
        }
        prev = c;
    }
    n
}

/// (line number, message) for every row whose cell count differs from its header's.
fn check(text: &str) -> Vec<(usize, String)> {
    let lines: Vec<&str> = text.lines().collect();
    let mut bad = Vec::new();
    let mut i = 0;
    while i + 1 < lines.len() {
        let sep = lines[i + 1].trim();
        let is_sep = sep.starts_with("|-") || sep.starts_with("|:");
        if lines[i].trim().starts_with('|') && is_sep {
            let want = cells(lines[i]);
            let mut j = i + 1;
            while j < lines.len() && lines[j].trim().starts_with('|') {
                let got = cells(lines[j]);
                if got != want {
                    bad.push((j + 1, format!("{got} cells, header has {want}")));
                }
                j += 1;
            }
            i = j;
        } else {
            i += 1;
        }
    }
    bad
}

#[test]
fn the_checker_catches_a_cell_outside_the_table() {
    let good = "| a | b |\n|---|---|\n| 1 | 2 |\n";
    assert!(check(good).is_empty());
    let bad = "| a | b |\n|---|---|\n| 1 | 2 | FAILED: x\n";
    assert_eq!(check(bad).len(), 1);
    assert!(check("| a | b |\n|---|---|\n| 1 \\| 2 | 3 |\n").is_empty());
}

#[test]
fn committed_reports_have_well_formed_tables() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let mut files = Vec::new();
    markdown_files(&root.join("reports"), &mut files);
    files.sort();
    assert!(!files.is_empty(), "no reports found under reports/");
    let mut bad = Vec::new();
    for f in &files {
        let text = std::fs::read_to_string(f).unwrap();
        for (line, msg) in check(&text) {
            bad.push(format!("{}:{line}: {msg}", f.display()));
        }
    }
    assert!(bad.is_empty(), "malformed table rows:\n{}", bad.join("\n"));
}
