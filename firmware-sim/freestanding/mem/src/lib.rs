//! The five memory functions LLVM may call from any Rust code (`copy_from_slice`, struct moves, slice
//! comparisons), which a libc would normally provide.
//!
//! `#![no_builtins]` is what makes these definitions sound: without it LLVM recognises each loop below
//! as the very idiom it implements and compiles it into a call to itself (infinite recursion). It is a
//! crate-level attribute, hence a crate of its own rather than a module of the binary.
//!
//! Byte loops, not word loops: the proof parses a model in place (zero-copy), so the few bytes these move
//! are not worth unaligned-access reasoning.
//!
//! Tested on the host (`cargo test --manifest-path firmware-sim/freestanding/Cargo.toml -p
//! stgt-freestanding-mem`) under their Rust paths; only the freestanding build exports the C names.
#![cfg_attr(not(test), no_std)]
#![no_builtins]
#![allow(unsafe_code)]

/// Copies `n` bytes from `src` to `dest`; the ranges must not overlap.
///
/// # Safety
/// `src` must be valid for `n` byte reads and `dest` for `n` byte writes, non-overlapping (C's contract).
#[cfg_attr(not(test), unsafe(no_mangle))]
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
#[cfg_attr(not(test), unsafe(no_mangle))]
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
#[cfg_attr(not(test), unsafe(no_mangle))]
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
#[cfg_attr(not(test), unsafe(no_mangle))]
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
#[cfg_attr(not(test), unsafe(no_mangle))]
pub unsafe extern "C" fn bcmp(a: *const u8, b: *const u8, n: usize) -> i32 {
    // SAFETY: same contract as memcmp, which is a valid (ordered) answer to the equality question.
    unsafe { memcmp(a, b, n) }
}

#[cfg(test)]
mod tests {
    #![allow(clippy::undocumented_unsafe_blocks)] // Every call below passes live arrays of the stated length.
    use super::*;

    #[test]
    fn copy_and_fill() {
        let src = [1u8, 2, 3, 4, 5];
        let mut dst = [0u8; 5];
        assert_eq!(
            unsafe { memcpy(dst.as_mut_ptr(), src.as_ptr(), 5) },
            dst.as_mut_ptr()
        );
        assert_eq!(dst, src);
        unsafe { memset(dst.as_mut_ptr().add(1), 0x1AB, 3) };
        assert_eq!(dst, [1, 0xAB, 0xAB, 0xAB, 5]);
        unsafe { memcpy(dst.as_mut_ptr(), src.as_ptr(), 0) };
        assert_eq!(dst, [1, 0xAB, 0xAB, 0xAB, 5]);
    }

    #[test]
    fn move_overlapping_both_ways() {
        let mut up = [1u8, 2, 3, 4, 5, 6];
        let p = up.as_mut_ptr();
        unsafe { memmove(p.add(2), p, 4) };
        assert_eq!(up, [1, 2, 1, 2, 3, 4]);
        let mut down = [1u8, 2, 3, 4, 5, 6];
        let p = down.as_mut_ptr();
        unsafe { memmove(p, p.add(2), 4) };
        assert_eq!(down, [3, 4, 5, 6, 5, 6]);
    }

    #[test]
    fn compare_as_unsigned() {
        let a = [1u8, 0x80, 3];
        let b = [1u8, 0x7F, 3];
        assert_eq!(unsafe { memcmp(a.as_ptr(), a.as_ptr(), 3) }, 0);
        // 0x80 sorts after 0x7F only if bytes compare unsigned, as C requires.
        assert_eq!(unsafe { memcmp(a.as_ptr(), b.as_ptr(), 3) }, 1);
        assert_eq!(unsafe { memcmp(b.as_ptr(), a.as_ptr(), 3) }, -1);
        assert_eq!(unsafe { memcmp(a.as_ptr(), b.as_ptr(), 1) }, 0);
        assert_ne!(unsafe { bcmp(a.as_ptr(), b.as_ptr(), 3) }, 0);
        assert_eq!(unsafe { bcmp(a.as_ptr(), b.as_ptr(), 0) }, 0);
    }
}
