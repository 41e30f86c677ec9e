//! A global allocator that asks Linux for transparent huge pages on large allocations.
//!
//! The engine's arrays are read at random, one cache line per particle touched; with 4 kB pages
//! nearly every such read at N = 10⁶ also misses the TLB, and in a virtual machine a page walk
//! is itself several memory reads. Where the kernel gives huge pages only on request
//! (`/sys/kernel/mm/transparent_hugepage/enabled` = `madvise`, the common default) nothing else
//! asks for them. Measured with `clump bench --only 1M`, best of three interleaved runs:
//! 2.65×10⁵ collisions/s against 2.48×10⁵ without.

use std::alloc::{GlobalAlloc, Layout, System};

/// The system allocator, with huge pages requested for every allocation that spans one.
pub struct HugePageAllocator;

// SAFETY: every call is forwarded to the system allocator unchanged; the advice only changes
// how the kernel backs pages of memory this allocation owns.
unsafe impl GlobalAlloc for HugePageAllocator {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        // SAFETY: the caller's contract is the system allocator's.
        let block = unsafe { System.alloc(layout) };
        advise_huge_pages(block, layout.size());
        block
    }

    unsafe fn alloc_zeroed(&self, layout: Layout) -> *mut u8 {
        // SAFETY: as for `alloc`.
        let block = unsafe { System.alloc_zeroed(layout) };
        advise_huge_pages(block, layout.size());
        block
    }

    unsafe fn dealloc(&self, block: *mut u8, layout: Layout) {
        // SAFETY: as for `alloc`.
        unsafe { System.dealloc(block, layout) }
    }

    unsafe fn realloc(&self, block: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        // SAFETY: as for `alloc`.
        let moved = unsafe { System.realloc(block, layout, new_size) };
        advise_huge_pages(moved, new_size);
        moved
    }
}

/// Asks for huge pages on the whole huge pages inside the block; a hint, so a refusal is ignored.
#[cfg(target_os = "linux")]
fn advise_huge_pages(block: *mut u8, size: usize) {
    const HUGE_PAGE: usize = 2 << 20;
    // Smaller allocations are left alone: a huge page for them would mostly hold other data.
    const MIN_SIZE: usize = 2 * HUGE_PAGE;
    if block.is_null() || size < MIN_SIZE {
        return;
    }
    let start = (block as usize).next_multiple_of(HUGE_PAGE);
    let end = (block as usize + size) & !(HUGE_PAGE - 1);
    if end > start {
        // SAFETY: the range lies inside memory this allocation owns; MADV_HUGEPAGE changes
        // neither its contents nor its validity.
        unsafe {
            libc::madvise(start as *mut libc::c_void, end - start, libc::MADV_HUGEPAGE);
        }
    }
}

/// Elsewhere there is no such advice to give.
#[cfg(not(target_os = "linux"))]
fn advise_huge_pages(_block: *mut u8, _size: usize) {}
