//! The memory this machine has for a job, and the check that a job's plan fits in it (made
//! before anything is allocated).

use crate::error::{bail, Result};

/// The share of the available memory a job may plan to use.
pub const MEMORY_SHARE: f64 = 0.8;

const GIB: f64 = 1024.0 * 1024.0 * 1024.0;

/// The memory this machine has available for a job (bytes): `MemAvailable` of /proc/meminfo,
/// or 4 GiB where that cannot be read.
pub fn available_memory() -> f64 {
    std::fs::read_to_string("/proc/meminfo")
        .ok()
        .and_then(|t| {
            t.lines()
                .find(|l| l.starts_with("MemAvailable:"))
                .and_then(|l| l.split_whitespace().nth(1))
                .and_then(|kb| kb.parse::<f64>().ok())
        })
        .map(|kb| kb * 1024.0)
        .unwrap_or(4.0 * GIB)
}

/// Fails, naming the options in `what`, unless `need` bytes fit in the memory this machine has
/// available; checked before anything is allocated.
///
/// # Errors
/// When they do not.
pub fn check_fits(what: &str, need: f64) -> Result<()> {
    let avail = available_memory();
    if need.is_nan() || need > MEMORY_SHARE * avail {
        bail!(
            "invalid {what}: needs {} GiB of memory, more than {:.0}% of the {:.1} GiB this machine has available",
            if need / GIB < 1e4 { format!("{:.3}", need / GIB) } else { format!("{:.2e}", need / GIB) },
            100.0 * MEMORY_SHARE,
            avail / GIB
        );
    }
    Ok(())
}
