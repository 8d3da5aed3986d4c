//! The examples' command line, kept out of the library crates: flags, the `--out DIR`
//! directory every example writes to, and the exit code of a verification run.

use dem_core::verify::Verdict;

/// Ends a verification run with its verdict.
pub trait Finish {
    /// Prints the verdict's JSON line (the run's last) and ends the process, with a non-zero
    /// code when the check failed.
    fn finish(&self) -> !;
}

impl Finish for Verdict {
    fn finish(&self) -> ! {
        println!("{}", self.json());
        std::process::exit(if self.pass { 0 } else { 1 })
    }
}

/// The value after `--name` on the command line, if present.
pub fn flag_value(name: &str) -> Option<String> {
    let flag = format!("--{name}");
    let mut args = std::env::args().skip_while(|a| *a != flag);
    args.next()?;
    args.next()
}

/// True when `--name` is on the command line.
pub fn has_flag(name: &str) -> bool {
    let flag = format!("--{name}");
    std::env::args().any(|a| a == flag)
}

/// The value after `--name` parsed as `T`, `default` when absent; an unparsable value is an
/// error that names the flag.
pub fn parsed_flag<T: std::str::FromStr>(name: &str, default: T) -> Result<T, String> {
    match flag_value(name) {
        None => Ok(default),
        Some(v) => v.parse().map_err(|_| format!("--{name}: cannot read {v:?}")),
    }
}

/// The directory given as `--out DIR` on the command line (created if missing), or `None`.
pub fn out_dir_from_args() -> std::io::Result<Option<std::path::PathBuf>> {
    let Some(dir) = flag_value("out") else {
        return Ok(None);
    };
    let dir = std::path::PathBuf::from(dir);
    std::fs::create_dir_all(&dir)?;
    Ok(Some(dir))
}
