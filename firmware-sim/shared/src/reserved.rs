//! Working memory reserved at link time, for the builds without std (`freestanding/`, `m7/`), whose
//! statics cannot sit behind a `std::sync::Mutex`: `core` only.
#![allow(unsafe_code)]

use core::cell::UnsafeCell;
use core::fmt;
use core::sync::atomic::{AtomicBool, Ordering};

/// Working memory reserved at link time, handed out once as `&'static mut T`: what firmware uses
/// `static mut` for, without its aliasing hazard (a second [`Reserved::take`] gets `None`). A
/// zero-initialised `T` lands in `.bss`, so it costs RAM but no file size.
pub struct Reserved<T> {
    taken: AtomicBool,
    value: UnsafeCell<T>,
}

// SAFETY: `value` is only reached through `take`, whose atomic swap lets exactly one caller ever
// obtain the reference, so no two references to it exist on any thread; `T: Send` because that
// caller may be on another thread than the one that created the static.
unsafe impl<T: Send> Sync for Reserved<T> {}

impl<T> Reserved<T> {
    /// Wraps the initial value (evaluated at compile time for a `static`).
    pub const fn new(value: T) -> Self {
        Reserved {
            taken: AtomicBool::new(false),
            value: UnsafeCell::new(value),
        }
    }

    /// The memory, the first time; `None` ever after.
    // A `&mut` from `&self` is what the lint guards against; the atomic swap is what makes it
    // unique here (as in cortex-m's `singleton!`).
    #[allow(clippy::mut_from_ref)]
    pub fn take(&'static self) -> Option<&'static mut T> {
        if self.taken.swap(true, Ordering::AcqRel) {
            return None;
        }
        // SAFETY: the swap above returned `false` for this call only, so this is the one and only
        // reference ever created to `value`, and `'static` matches the static it lives in.
        Some(unsafe { &mut *self.value.get() })
    }
}

impl<T> fmt::Debug for Reserved<T> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("Reserved")
            .field("taken", &self.taken.load(Ordering::Relaxed))
            .field("bytes", &size_of::<T>())
            .finish()
    }
}

#[cfg(test)]
mod tests {
    use super::Reserved;

    #[test]
    fn the_memory_is_handed_out_once() {
        static WORDS: Reserved<[u32; 4]> = Reserved::new([1, 2, 3, 4]);
        let words = WORDS.take().expect("the first take gets the memory");
        assert_eq!(*words, [1, 2, 3, 4]);
        words[0] = 9;
        assert!(WORDS.take().is_none());
        assert_eq!(words[0], 9);
    }
}
