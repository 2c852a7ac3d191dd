//! [`HugePageAllocator`]: the system allocator, with large blocks backed by transparent
//! huge pages. A binary opts in with
//! `#[global_allocator] static A: fem_kernel::alloc::HugePageAllocator = HugePageAllocator;`
//! (the `ekfsi` CLI and the fluid Stokes bench do); libraries and tests keep the default.
//!
//! Why: a direct solve at 306k unknowns touches ~0.6 GB of fresh memory (the LDLᵀ factor
//! alone is 43.8M entries, 350 MB). Faulting it in by 4 KiB pages costs a trap and a
//! page-table update per page and, with two threads, contention on the process's page
//! tables; by 2 MiB pages it costs the zeroing. Measured on the 2-core Zen 5 machine
//! (README "Speed", 24 Dec): 350 MB zeroed in 0.12–0.13 s in small pages, 0.013–0.017 s in
//! huge pages.
//!
//! The cost: in a virtual machine that reports free memory to its host (free page
//! reporting, as on the Zen 5 machine), a freed 2 MiB block goes back to the host and the
//! next huge-page fault on it goes through the host: the same 350 MB then took 0.13–0.7 s
//! (about one analysis in five at 306k; the kernel counted no compaction stall). And a huge
//! page is committed whole (at most 2 MiB per block beyond what is written: the default
//! `ekfsi bench` peaks 10–45 MiB higher).
//! Only blocks of at least [`MIN_BYTES`] are advised; the kernel's policy must be `madvise`
//! or `always` (`/sys/kernel/mm/transparent_hugepage/enabled`), else nothing changes.

use std::alloc::{GlobalAlloc, Layout, System};

/// Smallest block advised (4 MiB: two huge pages; smaller ones rarely hold an aligned one).
pub const MIN_BYTES: usize = 4 << 20;

/// [`System`], advising blocks of at least [`MIN_BYTES`] to use transparent huge pages
/// (Linux `madvise(MADV_HUGEPAGE)` on the page-aligned interior; elsewhere, or when the
/// kernel refuses, the advice is a no-op).
#[derive(Clone, Copy, Debug, Default)]
pub struct HugePageAllocator;

fn advise(ptr: *mut u8, len: usize) {
    #[cfg(target_os = "linux")]
    {
        const PAGE: usize = 4096;
        if ptr.is_null() || len < MIN_BYTES {
            return;
        }
        let start = (ptr as usize).div_ceil(PAGE) * PAGE;
        let end = (ptr as usize + len) / PAGE * PAGE;
        // SAFETY: [start, end) lies inside the block just allocated; MADV_HUGEPAGE changes
        // how the kernel backs the range, never its contents or validity.
        unsafe {
            libc::madvise(start as *mut libc::c_void, end - start, libc::MADV_HUGEPAGE);
        }
    }
    #[cfg(not(target_os = "linux"))]
    let _ = (ptr, len);
}

// SAFETY: every block comes from `System` with the caller's layout and goes back to it;
// the advice does not touch the memory.
unsafe impl GlobalAlloc for HugePageAllocator {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        let p = unsafe { System.alloc(layout) };
        advise(p, layout.size());
        p
    }

    unsafe fn alloc_zeroed(&self, layout: Layout) -> *mut u8 {
        // fresh large blocks are mapped zero pages, not touched yet: advised before use
        let p = unsafe { System.alloc_zeroed(layout) };
        advise(p, layout.size());
        p
    }

    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) }
    }

    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        let p = unsafe { System.realloc(ptr, layout, new_size) };
        advise(p, new_size);
        p
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Blocks from the allocator hold what is written, zeroed blocks are zero, and a
    /// grown block keeps its prefix: the advice changes nothing a program can observe.
    #[test]
    fn huge_page_blocks_behave_like_system_blocks() {
        let a = HugePageAllocator;
        for &size in &[64usize, MIN_BYTES - 8, MIN_BYTES, 3 * MIN_BYTES + 12_345] {
            let layout = Layout::from_size_align(size, 64).unwrap();
            unsafe {
                let z = a.alloc_zeroed(layout);
                assert!(!z.is_null());
                let zs = std::slice::from_raw_parts(z, size);
                assert!(
                    zs.iter().all(|&b| b == 0),
                    "size {size}: zeroed block not zero"
                );
                a.dealloc(z, layout);
                let p = a.alloc(layout);
                assert!(!p.is_null());
                for i in (0..size).step_by(4093) {
                    *p.add(i) = (i % 251) as u8;
                }
                let q = a.realloc(p, layout, 2 * size);
                assert!(!q.is_null());
                for i in (0..size).step_by(4093) {
                    assert_eq!(
                        *q.add(i),
                        (i % 251) as u8,
                        "size {size}: realloc lost byte {i}"
                    );
                }
                a.dealloc(q, Layout::from_size_align(2 * size, 64).unwrap());
            }
        }
    }
}
