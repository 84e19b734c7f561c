//! glibc malloc settings for tensor work: freed tensors stay in the heap for the next op instead of being unmapped and faulted back in.
//!
//! burn allocates every op's output afresh. glibc serves a large allocation (128 KB at first) with
//! its own `mmap` and unmaps it on free, so an op on a `[4, 32, 8192]` attention tensor (4 MB) first
//! pays ~1,000 page faults and the kernel zeroing those pages: 9 % of a Set Transformer encoding of
//! an 8192-transition context on the machine of docs/performance.md. Raising the mmap
//! threshold to its maximum and the trim threshold with it keeps those blocks in the heap: encoding
//! 155 → 125 ms, a skill update 2.5 % faster. Processes keep up to `TRIM` of freed memory resident.

/// Allocations below this come from the heap (glibc's largest allowed mmap threshold on 64-bit).
const MMAP_THRESHOLD: i32 = 32 << 20;
/// Freed memory at the top of the heap is returned to the system only beyond this.
const TRIM: i32 = 256 << 20;

/// Applies the settings; call once at the start of a process that runs networks, before it starts
/// threads. Returns whether glibc took them (false where the C library is not glibc).
pub fn keep_tensor_memory() -> bool {
    #[cfg(all(target_os = "linux", target_env = "gnu"))]
    {
        // SAFETY: mallopt only adjusts allocator parameters; it is called before other threads run.
        unsafe { libc::mallopt(libc::M_MMAP_THRESHOLD, MMAP_THRESHOLD) == 1 && libc::mallopt(libc::M_TRIM_THRESHOLD, TRIM) == 1 }
    }
    #[cfg(not(all(target_os = "linux", target_env = "gnu")))]
    {
        false
    }
}

#[cfg(test)]
mod tests {
    #[test]
    #[cfg(all(target_os = "linux", target_env = "gnu"))]
    fn glibc_takes_the_settings() {
        assert!(super::keep_tensor_memory());
    }
}
