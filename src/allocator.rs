//! The binary's global allocator: the system allocator, with two changes for large arrays
//! (and glibc told to give them back when freed, [`give_back_large_blocks`]).
//!
//! - They start on a cache line. glibc puts large blocks 16 bytes into one, so that every
//!   64-byte body of the 3D engine would straddle two lines and each neighbour read fetch both
//!   (aligned, the last-level read misses at 3D N = 10⁵ fall by about a quarter, and
//!   `clump bench --only 1M` runs about a quarter faster).
//! - Linux backs them with transparent huge pages. The engine's arrays are read at random, one
//!   cache line per particle touched; with 4 kB pages nearly every such read at N = 10⁶ also
//!   misses the TLB, and in a virtual machine a page walk is itself several memory reads. Where
//!   the kernel gives huge pages only on request (`/sys/kernel/mm/transparent_hugepage/enabled`
//!   = `madvise`, the common default) nothing else asks for them. `clump bench --only 1M`
//!   runs about 7% faster with them.

use std::alloc::{GlobalAlloc, Layout, System};

/// Makes glibc give every freed large block back to the kernel. By default it keeps blocks up
/// to the largest it has freed so far (up to 32 MB) in its heap, so that arrays freed by a
/// re-sort or a set-up would stay resident beside the next ones: at N = 10⁶ (`clump bench
/// --only 1M`) this lowers the peak resident memory from about 209 to 191 bytes per particle.
/// Call it first thing in `main`, before anything large is allocated.
pub fn give_back_large_blocks() {
    // Blocks from this size up are mapped from the kernel for themselves, and unmapped when
    // freed; setting it also ends the threshold's growth.
    #[cfg(all(target_os = "linux", target_env = "gnu"))]
    const OWN_MAPPING_FROM_SIZE: libc::c_int = 1 << 20;
    #[cfg(all(target_os = "linux", target_env = "gnu"))]
    // SAFETY: mallopt only sets a tuning parameter of the allocator; any value is valid.
    unsafe {
        libc::mallopt(libc::M_MMAP_THRESHOLD, OWN_MAPPING_FROM_SIZE);
    }
}

/// The system allocator, with large blocks line-aligned and on huge pages (see the module).
pub struct EngineAllocator;

/// Blocks from this size up start on a cache line: arrays of many elements, where the few
/// bytes of padding this may cost do not matter.
const ALIGN_FROM_SIZE: usize = 4096;
const CACHE_LINE: usize = 64;

/// The layout actually asked of the system for `layout`; `dealloc` and `realloc` recompute it
/// from the caller's layout, so that the system always gets back what it gave.
fn system_layout(layout: Layout) -> Layout {
    if layout.size() >= ALIGN_FROM_SIZE && layout.align() < CACHE_LINE {
        // A power of two above the caller's alignment, so always valid.
        layout
            .align_to(CACHE_LINE)
            .expect("cache-line alignment is a valid alignment")
    } else {
        layout
    }
}

// SAFETY: every call goes to the system allocator with the caller's layout or the same size at
// a stricter alignment (which satisfies the caller's), recomputed identically on the way back;
// the huge-page advice only changes how the kernel backs memory this allocation owns.
unsafe impl GlobalAlloc for EngineAllocator {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        // SAFETY: the caller's contract is the system allocator's, for a layout of equal size.
        let block = unsafe { System.alloc(system_layout(layout)) };
        advise_huge_pages(block, layout.size());
        block
    }

    unsafe fn alloc_zeroed(&self, layout: Layout) -> *mut u8 {
        // SAFETY: as for `alloc`.
        let block = unsafe { System.alloc_zeroed(system_layout(layout)) };
        advise_huge_pages(block, layout.size());
        block
    }

    unsafe fn dealloc(&self, block: *mut u8, layout: Layout) {
        // SAFETY: `block` came from `alloc` with this same system layout.
        unsafe { System.dealloc(block, system_layout(layout)) }
    }

    unsafe fn realloc(&self, block: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        // SAFETY: the caller guarantees a valid new layout of the same alignment.
        let new_layout = unsafe { Layout::from_size_align_unchecked(new_size, layout.align()) };
        let (old_system, new_system) = (system_layout(layout), system_layout(new_layout));
        let moved = if old_system.align() == new_system.align() {
            // SAFETY: `block` came from the system with `old_system`; the alignment is unchanged.
            unsafe { System.realloc(block, old_system, new_size) }
        } else {
            // Crossing the size where alignment starts: a fresh block, as the system's own
            // realloc does for over-aligned blocks.
            // SAFETY: as for `alloc`; the copy stays within both blocks.
            unsafe {
                let fresh = System.alloc(new_system);
                if !fresh.is_null() {
                    std::ptr::copy_nonoverlapping(block, fresh, layout.size().min(new_size));
                    System.dealloc(block, old_system);
                }
                fresh
            }
        };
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

#[cfg(test)]
mod tests {
    use super::*;

    /// A block grown and shrunk across the size where alignment starts keeps its bytes, and
    /// every large block starts on a line.
    #[test]
    fn realloc_across_the_alignment_size_keeps_contents() {
        let layout = Layout::from_size_align(100, 8).unwrap();
        // SAFETY: each block is used within its current size and freed with its layout.
        unsafe {
            let mut block = EngineAllocator.alloc(layout);
            for k in 0..100 {
                *block.add(k) = k as u8;
            }
            let mut size = 100;
            for new_size in [ALIGN_FROM_SIZE, 5 << 20, 3 * ALIGN_FROM_SIZE, 64] {
                block = EngineAllocator.realloc(
                    block,
                    Layout::from_size_align(size, 8).unwrap(),
                    new_size,
                );
                assert!(!block.is_null());
                if new_size >= ALIGN_FROM_SIZE {
                    assert_eq!(block as usize % CACHE_LINE, 0, "{new_size} bytes");
                }
                for k in 0..64 {
                    assert_eq!(*block.add(k), k as u8);
                }
                size = new_size;
            }
            EngineAllocator.dealloc(block, Layout::from_size_align(size, 8).unwrap());
        }
    }
}
