//! Helpers for benchmark programs: the process's peak memory. (Command-line flags are read
//! by `dem_core::verify`'s helpers.)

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
            // black_box: an optimised build would otherwise drop the untouched buffer.
            let v = std::hint::black_box(vec![1u8; 8 << 20]);
            let peak = super::peak_memory_bytes().expect("VmHWM");
            assert!(peak >= 8 << 20, "{peak} for {} bytes held", v.len());
        }
    }
}
