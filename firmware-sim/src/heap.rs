//! The counting global allocator: the binary's every allocation goes through it, and a thread
//! that arms it learns how many it made. After start-up the device path must make none, so
//! [`count`] around it is the proof (a firmware has no heap to call; this makes the std build
//! show it would not have needed one).
//!
//! Counting is per thread, so a test harness allocating on other threads cannot disturb it.
//! The counter is a `const`-initialised thread-local `Cell` without a destructor: reading it never
//! allocates, so the allocator cannot re-enter itself.
#![allow(unsafe_code)]

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;

/// Forwards to the system allocator and counts calls on armed threads.
#[derive(Debug)]
pub struct Counting;

thread_local! {
    static ARMED: Cell<bool> = const { Cell::new(false) };
    static CALLS: Cell<usize> = const { Cell::new(0) };
}

fn note() {
    // `try_with`: during thread teardown the slots may be gone; nothing is armed then.
    let armed = ARMED.try_with(Cell::get).unwrap_or(false);
    if armed {
        let _ = CALLS.try_with(|c| c.set(c.get().saturating_add(1)));
    }
}

// SAFETY: every method forwards its arguments unchanged to `System`, which implements the
// `GlobalAlloc` contract; `note` only touches thread-local `Cell`s and never allocates.
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        note();
        // SAFETY: the caller's contract for `alloc` is passed on as is.
        unsafe { System.alloc(layout) }
    }

    unsafe fn alloc_zeroed(&self, layout: Layout) -> *mut u8 {
        note();
        // SAFETY: as `alloc`.
        unsafe { System.alloc_zeroed(layout) }
    }

    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        note();
        // SAFETY: `ptr` and `layout` came from this allocator, i.e. from `System`.
        unsafe { System.realloc(ptr, layout, new_size) }
    }

    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        // SAFETY: `ptr` and `layout` came from this allocator, i.e. from `System`.
        unsafe { System.dealloc(ptr, layout) }
    }
}

/// Runs `f` with this thread's counter armed and returns its result with the number of
/// allocations (`alloc`, `alloc_zeroed`, `realloc`) it made.
pub fn count<R>(f: impl FnOnce() -> R) -> (R, usize) {
    CALLS.set(0);
    ARMED.set(true);
    let r = f();
    ARMED.set(false);
    (r, CALLS.get())
}

#[cfg(test)]
mod tests {
    use super::count;

    #[test]
    fn a_deliberate_allocation_is_counted_and_plain_work_is_not() {
        let (v, n) = count(|| std::hint::black_box(vec![1u8; 16]));
        assert_eq!((v.len(), n), (16, 1));
        let (sum, n) = count(|| (0..100u32).sum::<u32>());
        assert_eq!((sum, n), (4950, 0));
    }
}
