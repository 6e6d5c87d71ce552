//! Checks of the values `--slurm` writes into `#SBATCH` lines (docs/cluster.md):
//! a wall-time limit in one of Slurm's formats and partition and account names
//! of Slurm's plain form, refused otherwise (exit 2, naming the option) before
//! anything is written, so that no value can break or extend a generated
//! script.

/// The formats `sbatch --time` accepts (sbatch(1)): `minutes`,
/// `minutes:seconds`, `hours:minutes:seconds`, `days-hours`,
/// `days-hours:minutes`, `days-hours:minutes:seconds`; `0`, `UNLIMITED` and
/// `INFINITE` (any case) ask for no limit.
pub const TIME_FORMATS: &str = "minutes, MM:SS, HH:MM:SS, D-HH, D-HH:MM, D-HH:MM:SS, or UNLIMITED";

/// Checks `--time`; the error names the option and the accepted formats.
pub fn check_time(t: &str) -> Result<(), String> {
    let bad = || format!("--time: `{t}` is not a Slurm time limit ({TIME_FORMATS})");
    if t.eq_ignore_ascii_case("unlimited") || t.eq_ignore_ascii_case("infinite") {
        return Ok(());
    }
    let num = |s: &str, max: Option<u64>| {
        !s.is_empty()
            && s.len() <= 9
            && s.bytes().all(|b| b.is_ascii_digit())
            && max.is_none_or(|m| s.parse::<u64>().is_ok_and(|v| v <= m))
    };
    let ok = match t.split_once('-') {
        Some((days, rest)) => {
            let f: Vec<&str> = rest.split(':').collect();
            num(days, None)
                && f.len() <= 3
                && num(f[0], Some(23))
                && f[1..].iter().all(|x| num(x, Some(59)))
        }
        None => {
            let f: Vec<&str> = t.split(':').collect();
            f.len() <= 3 && num(f[0], None) && f[1..].iter().all(|x| num(x, Some(59)))
        }
    };
    if ok { Ok(()) } else { Err(bad()) }
}

/// Checks a Slurm name given to `option` (`--partition`, `--account`): 1 to
/// 64 characters from `A-Z a-z 0-9 _ - .`; with `list`, a comma-separated
/// list of such names (`sbatch --partition` takes several).
pub fn check_name(option: &str, v: &str, list: bool) -> Result<(), String> {
    let one = |n: &str| {
        !n.is_empty()
            && n.len() <= 64
            && n.bytes()
                .all(|b| b.is_ascii_alphanumeric() || matches!(b, b'_' | b'-' | b'.'))
    };
    let ok = if list { v.split(',').all(one) } else { one(v) };
    if ok {
        Ok(())
    } else {
        Err(format!(
            "{option}: `{v}` is not a Slurm name (1-64 of A-Z a-z 0-9 _ - .{})",
            if list { ", comma-separated" } else { "" }
        ))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn slurm_time_formats_and_nothing_else() {
        for ok in [
            "0",
            "30",
            "90",
            "30:30",
            "4:30:30",
            "01:00:00",
            "100:00:00",
            "4-12",
            "4-12:15",
            "4-12:15:30",
            "0-00:00:01",
            "UNLIMITED",
            "infinite",
        ] {
            assert!(check_time(ok).is_ok(), "{ok}");
        }
        for bad in [
            "",
            "forever",
            "1h",
            "-1",
            "1:2:3:4",
            "1-2:3:4:5",
            "4-24",
            "1:60",
            "1:00:60",
            "1-",
            "-12",
            "1--2",
            ":30",
            "30:",
            "1::1",
            "1 0",
            "01:00:00; rm -rf /",
            "1.5",
            "１２",
            "9999999999",
        ] {
            let e = check_time(bad).unwrap_err();
            assert!(e.starts_with("--time:"), "{bad}: {e}");
        }
    }

    #[test]
    fn slurm_names() {
        for ok in ["batch", "gpu_a100", "p-1.x"] {
            assert!(check_name("--account", ok, false).is_ok(), "{ok}");
        }
        assert!(check_name("--partition", "cpu,gpu", true).is_ok());
        for bad in [
            "",
            "x; rm -rf /",
            "a b",
            "it's",
            "a\"b",
            "$(id)",
            "a,b",
            "é",
        ] {
            let e = check_name("--account", bad, false).unwrap_err();
            assert!(e.starts_with("--account:"), "{bad}: {e}");
        }
        assert!(check_name("--partition", "a,,b", true).is_err());
        assert!(check_name("--partition", &"x".repeat(65), true).is_err());
    }
}
