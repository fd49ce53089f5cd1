//! A global allocator that counts the allocations of the measuring thread.
//!
//! [`CountingAllocator`] forwards every request to [`System`] unchanged and,
//! while [`allocations_during`] runs a closure on the current thread, adds
//! one to a per-thread counter for each `alloc`, `alloc_zeroed` and
//! `realloc` (deallocations are not counted). Install it in a test binary
//! with [`count_allocations!`](crate::count_allocations).

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;

thread_local! {
    /// Whether the current thread is measuring.
    static ACTIVE: Cell<bool> = const { Cell::new(false) };
    /// Allocations of the current thread while it was measuring.
    static COUNT: Cell<usize> = const { Cell::new(0) };
}

fn record() {
    // `try_with`: the thread-locals may already be gone while a thread exits
    if ACTIVE.try_with(Cell::get).unwrap_or(false) {
        let _ = COUNT.try_with(|c| c.set(c.get() + 1));
    }
}

/// The system allocator, counting the allocations made inside
/// [`allocations_during`] on the calling thread.
///
/// Declare it as the test binary's global allocator, by hand or with
/// [`count_allocations!`](crate::count_allocations):
///
/// ```ignore
/// #[global_allocator]
/// static GLOBAL: flexjoint_testkit::CountingAllocator = flexjoint_testkit::CountingAllocator;
/// ```
#[derive(Debug, Clone, Copy, Default)]
pub struct CountingAllocator;

// SAFETY: defers every operation to `System` unchanged; only counts, and the
// counting touches const-initialised thread-locals without destructors, which
// never allocate.
unsafe impl GlobalAlloc for CountingAllocator {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        record();
        // SAFETY: same contract as the caller's.
        unsafe { System.alloc(layout) }
    }

    unsafe fn alloc_zeroed(&self, layout: Layout) -> *mut u8 {
        record();
        // SAFETY: same contract as the caller's.
        unsafe { System.alloc_zeroed(layout) }
    }

    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        record();
        // SAFETY: same contract as the caller's.
        unsafe { System.realloc(ptr, layout, new_size) }
    }

    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        // SAFETY: same contract as the caller's.
        unsafe { System.dealloc(ptr, layout) }
    }
}

/// Number of heap allocations (`alloc`, `alloc_zeroed`, `realloc`) that `f`
/// performs on the calling thread.
///
/// Allocations of other threads are not counted. Calls may nest; the inner
/// call's allocations count for the outer one too. Without
/// [`CountingAllocator`] as the binary's global allocator the result is
/// always 0, so a test should first check that the counter counts, e.g.
/// `assert!(allocations_during(|| drop(std::hint::black_box(vec![1u8; 8]))) >= 1)`.
pub fn allocations_during(f: impl FnOnce()) -> usize {
    let before = COUNT.with(Cell::get);
    let was_active = ACTIVE.with(|a| a.replace(true));
    f();
    ACTIVE.with(|a| a.set(was_active));
    COUNT.with(Cell::get) - before
}

/// Declares [`CountingAllocator`] as the global allocator of the test binary
/// that invokes it (once, at module level).
///
/// ```ignore
/// flexjoint_testkit::count_allocations!();
/// ```
#[macro_export]
macro_rules! count_allocations {
    () => {
        #[global_allocator]
        static FLEXJOINT_TESTKIT_COUNTING_ALLOCATOR: $crate::CountingAllocator =
            $crate::CountingAllocator;
    };
}
