//! [`QMatrix`]: a borrowed, validated int8 weight matrix `[out × in]` with its per-row scales.
//!
//! Validated once by [`QMatrix::new`] (data length `out · in`, scale count `out`, `in ≤ MAX_IN`);
//! after that the kernels index rows without further checks on the matrix itself.

use stgt_weights::F32Le;

use super::{MAX_IN, check_len};
use crate::Error;

mod sealed {
    pub trait Sealed {}
    impl Sealed for i8 {}
    impl Sealed for u8 {}
}

/// One byte holding a two's-complement int8: `i8` itself, or `u8` for bytes borrowed straight from
/// a model file (stgt-weights stores `I8` tensors as raw bytes, read with `b as i8`). Sealed: the
/// SIMD kernels rely on both being one byte with every bit pattern valid.
pub trait Int8: sealed::Sealed + Copy {
    /// The int8 value of these bits.
    fn to_i8(self) -> i8;
}

impl Int8 for i8 {
    #[inline(always)]
    fn to_i8(self) -> i8 {
        self
    }
}

impl Int8 for u8 {
    #[inline(always)]
    fn to_i8(self) -> i8 {
        self.cast_signed()
    }
}

const _: () = assert!(size_of::<i8>() == 1 && size_of::<u8>() == 1);

/// Per-row dequantisation scales of a [`QMatrix`]: real weight = `q · scale`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Scales<'a> {
    /// One scale per output channel (row), as the weight quantiser produces.
    PerChannel(&'a [f32]),
    /// One scale per output channel, little-endian bytes borrowed from a model file (zero-copy).
    PerChannelLe(F32Le<'a>),
    /// One scale for the whole matrix (e.g. an int8 key cache used as the matrix operand).
    PerTensor(f32),
}

impl Scales<'_> {
    fn len(&self) -> Option<usize> {
        match self {
            Scales::PerChannel(s) => Some(s.len()),
            Scales::PerChannelLe(s) => Some(s.len()),
            Scales::PerTensor(_) => None,
        }
    }

    /// Scale of row `o`; validated to exist by [`QMatrix::new`], so the 0.0 fallback is unreachable.
    #[inline]
    pub(super) fn get(&self, o: usize) -> f32 {
        match self {
            Scales::PerChannel(s) => s.get(o).copied().unwrap_or(0.0),
            Scales::PerChannelLe(s) => s.get(o).unwrap_or(0.0),
            Scales::PerTensor(s) => *s,
        }
    }
}

/// An int8 weight matrix `[rows × cols]` (`[out × in]`), row-major, with its scales; rows lie
/// `stride ≥ cols` elements apart (`cols` unless made by [`QMatrix::with_stride`]).
#[derive(Debug, Clone, Copy)]
pub struct QMatrix<'a, W: Int8 = i8> {
    data: &'a [W],
    scales: Scales<'a>,
    rows: usize,
    cols: usize,
    stride: usize,
}

impl<'a, W: Int8> QMatrix<'a, W> {
    /// Views `data` as `rows × cols` int8 weights with `scales`.
    ///
    /// Errors: [`Error::CapacityExceeded`] if `cols > MAX_IN`; [`Error::SizeOverflow`] if
    /// `rows · cols` overflows; [`Error::LengthMismatch`] if `data.len() != rows · cols` or a
    /// per-channel scale list does not hold exactly `rows` values. Scale values are not inspected (the model file validates them as
    /// finite and positive); a NaN scale gives NaN outputs for its row, never a panic.
    pub fn new(data: &'a [W], scales: Scales<'a>, rows: usize, cols: usize) -> Result<Self, Error> {
        Self::with_stride(data, scales, rows, cols, cols)
    }

    /// Views the first `cols` columns of each `stride`-long row of `data` (`rows · stride`
    /// elements): the leading columns of a wider matrix, such as the values of the first `n` keys
    /// of a transposed value bank, which the kernels then never read past.
    ///
    /// Errors as [`QMatrix::new`], with `data.len()` checked against `rows · stride`, and
    /// [`Error::LengthMismatch`] if `stride < cols`.
    pub fn with_stride(
        data: &'a [W],
        scales: Scales<'a>,
        rows: usize,
        cols: usize,
        stride: usize,
    ) -> Result<Self, Error> {
        if stride < cols {
            return Err(Error::LengthMismatch {
                expected: cols,
                actual: stride,
            });
        }
        if cols > MAX_IN {
            return Err(Error::CapacityExceeded {
                needed: cols,
                max: MAX_IN,
            });
        }
        let elements = rows.checked_mul(stride).ok_or(Error::SizeOverflow)?;
        check_len(elements, data.len())?;
        if let Some(n) = scales.len() {
            check_len(rows, n)?;
        }
        Ok(Self {
            data,
            scales,
            rows,
            cols,
            stride,
        })
    }

    /// Output channels.
    pub fn rows(&self) -> usize {
        self.rows
    }

    /// Input channels (the reduction length).
    pub fn cols(&self) -> usize {
        self.cols
    }

    /// The scales.
    pub fn scales(&self) -> Scales<'a> {
        self.scales
    }

    /// Row `o` (empty past the end, which the kernels never ask for).
    #[inline]
    pub fn row(&self, o: usize) -> &'a [W] {
        let start = o.saturating_mul(self.stride);
        self.data
            .get(start..start.saturating_add(self.cols))
            .unwrap_or(&[])
    }

    /// The elements and the row stride: row `o` is `data[o · stride ..][.. cols]`, and
    /// `data.len() == rows · stride` ([`QMatrix::with_stride`] checked it).
    #[inline]
    pub(super) fn raw(&self) -> (&'a [W], usize) {
        (self.data, self.stride)
    }

    /// Scale of row `o`.
    #[inline]
    pub(crate) fn scale(&self, o: usize) -> f32 {
        self.scales.get(o)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shape_checks() {
        let d = [1i8, 2, 3, 4, 5, 6];
        let s = [1.0f32, 2.0];
        let m = QMatrix::new(&d, Scales::PerChannel(&s), 2, 3).unwrap();
        assert_eq!(m.row(1), &[4, 5, 6]);
        assert_eq!(m.scale(1), 2.0);
        assert_eq!(
            QMatrix::new(&d, Scales::PerChannel(&s), 3, 2).unwrap_err(),
            Error::LengthMismatch {
                expected: 3,
                actual: 2
            }
        );
        assert_eq!(
            QMatrix::new(&d, Scales::PerTensor(1.0), 2, 2).unwrap_err(),
            Error::LengthMismatch {
                expected: 4,
                actual: 6
            }
        );
        assert!(matches!(
            QMatrix::new(&d, Scales::PerTensor(1.0), usize::MAX, 2),
            Err(Error::SizeOverflow)
        ));
        let empty: [i8; 0] = [];
        assert_eq!(
            QMatrix::new(&empty, Scales::PerTensor(1.0), 0, MAX_IN + 1).unwrap_err(),
            Error::CapacityExceeded {
                needed: MAX_IN + 1,
                max: MAX_IN
            }
        );
    }

    #[test]
    fn strided_rows_are_the_leading_columns() {
        let d = [1i8, 2, 3, 4, 5, 6];
        let m = QMatrix::with_stride(&d, Scales::PerTensor(1.0), 2, 2, 3).unwrap();
        assert_eq!((m.row(0), m.row(1)), (&[1i8, 2][..], &[4i8, 5][..]));
        assert!(matches!(
            QMatrix::with_stride(&d, Scales::PerTensor(1.0), 2, 3, 2),
            Err(Error::LengthMismatch { .. })
        ));
        assert!(matches!(
            QMatrix::with_stride(&d[..5], Scales::PerTensor(1.0), 2, 2, 3),
            Err(Error::LengthMismatch { .. })
        ));
    }

    #[test]
    fn file_bytes_and_le_scales() {
        // 0xFF is −1 and 0x80 is −128 in two's complement.
        let d = [0xFFu8, 0x80, 0x01, 0x7F];
        let le: Vec<u8> = [0.5f32, 0.25]
            .iter()
            .flat_map(|s| s.to_le_bytes())
            .collect();
        let m = QMatrix::new(&d, Scales::PerChannelLe(F32Le::new(&le).unwrap()), 2, 2).unwrap();
        assert_eq!(m.row(0)[1].to_i8(), -128);
        assert_eq!(m.row(0)[0].to_i8(), -1);
        assert_eq!(m.scale(1), 0.25);
    }
}
