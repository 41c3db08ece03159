//! The five memory functions LLVM may call from any Rust code (`copy_from_slice`, struct moves, slice
//! comparisons), which a libc would normally provide.
//!
//! `#![no_builtins]` is what makes these definitions sound: without it LLVM recognises each loop below
//! as the very idiom it implements and compiles it into a call to itself (infinite recursion). It is a
//! crate-level attribute, hence a crate of its own rather than a module of the binary.
//!
//! Byte loops, not word loops: the proof parses a model in place (zero-copy), so the few bytes these move
//! are not worth unaligned-access reasoning.
#![no_std]
#![no_builtins]
#![allow(unsafe_code)]

/// Copies `n` bytes from `src` to `dest`; the ranges must not overlap.
///
/// # Safety
/// `src` must be valid for `n` byte reads and `dest` for `n` byte writes, non-overlapping (C's contract).
#[unsafe(no_mangle)]
pub unsafe extern "C" fn memcpy(dest: *mut u8, src: *const u8, n: usize) -> *mut u8 {
    let mut i = 0;
    while i < n {
        // SAFETY: i < n and the caller guarantees both ranges hold n bytes.
        unsafe { *dest.add(i) = *src.add(i) };
        i += 1;
    }
    dest
}

/// Copies `n` bytes from `src` to `dest`; the ranges may overlap.
///
/// # Safety
/// `src` must be valid for `n` byte reads and `dest` for `n` byte writes (C's contract).
#[unsafe(no_mangle)]
pub unsafe extern "C" fn memmove(dest: *mut u8, src: *const u8, n: usize) -> *mut u8 {
    if (dest as usize) <= (src as usize) {
        // Writing at or below the source never overwrites a byte before it is read when going forwards.
        let mut i = 0;
        while i < n {
            // SAFETY: i < n and the caller guarantees both ranges hold n bytes.
            unsafe { *dest.add(i) = *src.add(i) };
            i += 1;
        }
    } else {
        // Destination above the source: copy from the end so the overlap is read before it is written.
        let mut i = n;
        while i > 0 {
            i -= 1;
            // SAFETY: i < n and the caller guarantees both ranges hold n bytes.
            unsafe { *dest.add(i) = *src.add(i) };
        }
    }
    dest
}

/// Fills `n` bytes at `dest` with the low byte of `c`.
///
/// # Safety
/// `dest` must be valid for `n` byte writes (C's contract).
#[unsafe(no_mangle)]
pub unsafe extern "C" fn memset(dest: *mut u8, c: i32, n: usize) -> *mut u8 {
    // C converts the int argument to unsigned char: truncation is the contract.
    let byte = c as u8;
    let mut i = 0;
    while i < n {
        // SAFETY: i < n and the caller guarantees the range holds n bytes.
        unsafe { *dest.add(i) = byte };
        i += 1;
    }
    dest
}

/// Compares `n` bytes as unsigned chars: negative, zero or positive as `a` sorts before, equal to or
/// after `b`.
///
/// # Safety
/// `a` and `b` must each be valid for `n` byte reads (C's contract).
#[unsafe(no_mangle)]
pub unsafe extern "C" fn memcmp(a: *const u8, b: *const u8, n: usize) -> i32 {
    let mut i = 0;
    while i < n {
        // SAFETY: i < n and the caller guarantees both ranges hold n bytes.
        let (x, y) = unsafe { (*a.add(i), *b.add(i)) };
        if x != y {
            return i32::from(x) - i32::from(y);
        }
        i += 1;
    }
    0
}

/// Zero when the `n` bytes are equal, non-zero otherwise (LLVM emits it for `==` on slices).
///
/// # Safety
/// `a` and `b` must each be valid for `n` byte reads.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn bcmp(a: *const u8, b: *const u8, n: usize) -> i32 {
    // SAFETY: same contract as memcmp, which is a valid (ordered) answer to the equality question.
    unsafe { memcmp(a, b, n) }
}
