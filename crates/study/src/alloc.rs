//! The C allocator's thresholds for a process that runs studies.
//!
//! A lane batch holds its jobs' rough roads at once (16 ISO roads of about 1 MB each
//! at 54 km/h for 10 s). glibc hands such blocks back to the kernel when they are freed
//! (a worker thread's arena is trimmed once its free top exceeds the trim threshold, and
//! blocks above the mmap threshold are unmapped), so every batch page-faults its roads
//! back in and zeroes them: measured 20 % of an ISO job's time in lanes (`perf`,
//! `exc_page_fault` under `memset`). Raising both thresholds keeps the freed memory for
//! the next batch. What is kept is memory a batch already used, up to 64 MiB free per
//! arena (the 10^6-job scale study peaks at 77 MB, `scripts/scale.sh 1000000`).

/// Raises glibc's mmap and trim thresholds (32 MiB and 64 MiB) for this process; a
/// no-op elsewhere. Call once at start-up (the CLI and the Python module do).
pub fn keep_freed_memory() {
    #[cfg(all(target_os = "linux", target_env = "gnu"))]
    // SAFETY: mallopt only sets two of the allocator's tuning parameters; it takes the
    // allocator's own lock, and any value is valid (an invalid one is refused with 0).
    #[allow(unsafe_code)]
    unsafe {
        libc::mallopt(libc::M_MMAP_THRESHOLD, 32 << 20);
        libc::mallopt(libc::M_TRIM_THRESHOLD, 64 << 20);
    }
}
