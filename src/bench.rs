//! Helpers for benchmark programs: command-line flags and the process's peak memory.

/// The value after `--name` on the command line, if present.
pub fn flag_value(name: &str) -> Option<String> {
    let args: Vec<String> = std::env::args().collect();
    let flag = format!("--{name}");
    args.iter()
        .position(|a| *a == flag)
        .and_then(|k| args.get(k + 1).cloned())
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

/// Peak resident memory of this process so far (bytes), from the kernel's `VmHWM` (Linux;
/// `None` elsewhere).
pub fn peak_memory_bytes() -> Option<u64> {
    let status = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = status.lines().find(|l| l.starts_with("VmHWM:"))?;
    let kib: u64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kib * 1024)
}

#[cfg(test)]
mod tests {
    #[test]
    fn peak_memory_is_read_on_linux() {
        if cfg!(target_os = "linux") {
            let v = vec![1u8; 8 << 20];
            let peak = super::peak_memory_bytes().expect("VmHWM");
            assert!(peak >= 8 << 20, "{peak} for {} bytes held", v.len());
        }
    }
}
