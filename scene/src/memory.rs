//! The machine's memory as both programs' `check` see it: what is available, and bytes in
//! words. Each program estimates its own side of a run (`lbm::memory` the lattice,
//! `dem::setup` the particles) and refuses, with both figures, a scene that cannot fit,
//! rather than abort on an allocation half-way into the run.

/// The machine's available memory in bytes (`MemAvailable` of `/proc/meminfo`), where the
/// system reports it.
pub fn available_bytes() -> Option<f64> {
    let text = std::fs::read_to_string("/proc/meminfo").ok()?;
    let line = text.lines().find(|l| l.starts_with("MemAvailable:"))?;
    let kib: f64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kib * 1024.0)
}

/// Bytes as MB, GB or TB, three significant digits.
pub fn human(bytes: f64) -> String {
    let (v, unit) = if bytes >= 1e12 {
        (bytes / 1e12, "TB")
    } else if bytes >= 1e9 {
        (bytes / 1e9, "GB")
    } else {
        (bytes / 1e6, "MB")
    };
    let decimals = if v < 10.0 {
        2
    } else if v < 100.0 {
        1
    } else {
        0
    };
    format!("{v:.decimals$} {unit}")
}
