//! Process-wide allocator tuning for the tensor-heavy commands (train, compare, eval, bench).
//!
//! Why: burn allocates a fresh buffer for (almost) every tensor op, and a PPO minibatch runs
//! hundreds of ops on buffers of 100 KiB–2 MiB. glibc's malloc serves such blocks with `mmap`
//! (or trims them off the heap top with `brk`) and hands them back to the kernel on free, so
//! every op paid page faults on freshly zeroed pages: about a fifth of the learner's time in
//! `perf` on the 2-core machine. Keeping freed memory in the process (mmap threshold and trim
//! threshold raised to 1 GiB) removes that; the resident size stays bounded by the largest
//! working set of one update. Only glibc has `mallopt`; elsewhere this is a no-op.

/// Raise glibc's mmap and trim thresholds so freed tensor buffers are reused, not unmapped.
pub fn keep_freed_memory() {
    #[cfg(all(target_os = "linux", target_env = "gnu"))]
    {
        const ONE_GIB: libc::c_int = 1 << 30;
        // SAFETY: mallopt only changes allocator parameters; it is called once, at start-up,
        // before any other thread exists.
        unsafe {
            libc::mallopt(libc::M_MMAP_THRESHOLD, ONE_GIB);
            libc::mallopt(libc::M_TRIM_THRESHOLD, ONE_GIB);
        }
    }
}
