//! The memory budget of one job when none is given: the one rule of both front ends (the CLI's
//! `--max-memory`, Python's `max_memory=`), so that an input refused by one is refused by the
//! other.

/// The default budget: this fraction of physical memory.
pub const DEFAULT_MEMORY_FRACTION: f64 = 0.75;

/// Physical memory as the operating system reports it (`sysinfo`), or 8 GiB where it cannot
/// be read.
pub fn physical_memory() -> u64 {
    let mut system = sysinfo::System::new();
    system.refresh_memory();
    match system.total_memory() {
        0 => 8 << 30,
        n => n,
    }
}

/// The budget of one job: `max_memory` when given, else [`DEFAULT_MEMORY_FRACTION`] of
/// [`physical_memory`].
pub fn budget(max_memory: Option<u64>) -> u64 {
    max_memory.unwrap_or_else(|| (physical_memory() as f64 * DEFAULT_MEMORY_FRACTION) as u64)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_budget_is_the_given_one_or_a_fraction_of_memory() {
        assert_eq!(budget(Some(12345)), 12345);
        let m = physical_memory();
        assert!(m > 0);
        assert_eq!(budget(None), (m as f64 * DEFAULT_MEMORY_FRACTION) as u64);
    }
}
