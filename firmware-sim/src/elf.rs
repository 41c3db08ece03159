//! Flash size of a firmware image: the bytes its ELF file loads (sections that are allocated and
//! not `NOBITS`), read from the section headers. ELF32 and ELF64, little-endian only (every
//! target this project builds for).

const SHF_ALLOC: u64 = 0x2;
const SHT_NOBITS: u32 = 8;

fn le(bytes: &[u8], at: usize, len: usize) -> Option<u64> {
    let b = bytes.get(at..at + len)?;
    Some(b.iter().rev().fold(0u64, |v, &x| (v << 8) | u64::from(x)))
}

/// Loaded bytes of the ELF image `bytes`, or `None` if it is not a little-endian ELF file.
pub fn loaded_bytes(bytes: &[u8]) -> Option<u64> {
    if bytes.get(..4)? != b"\x7fELF" || *bytes.get(5)? != 1 {
        return None;
    }
    // (e_shoff, e_shentsize, e_shnum) offsets and the word size of the class.
    let (shoff, entsize, num, w) = match bytes.get(4)? {
        1 => (
            le(bytes, 0x20, 4)?,
            le(bytes, 0x2e, 2)?,
            le(bytes, 0x30, 2)?,
            4,
        ),
        2 => (
            le(bytes, 0x28, 8)?,
            le(bytes, 0x3a, 2)?,
            le(bytes, 0x3c, 2)?,
            8,
        ),
        _ => return None,
    };
    let mut total = 0;
    for i in 0..num {
        let sh = usize::try_from(shoff + i * entsize).ok()?;
        // sh_type at 4; sh_flags at 8; sh_size after sh_flags, sh_addr and sh_offset.
        let kind = le(bytes, sh + 4, 4)?;
        let flags = le(bytes, sh + 8, w)?;
        let size = le(bytes, sh + 8 + 3 * w, w)?;
        if flags & SHF_ALLOC != 0 && kind != u64::from(SHT_NOBITS) {
            total += size;
        }
    }
    Some(total)
}

#[cfg(test)]
mod tests {
    #[test]
    fn this_test_binary_loads_some_bytes_and_garbage_is_refused() {
        let me = std::fs::read(std::env::current_exe().unwrap()).unwrap();
        let n = super::loaded_bytes(&me).unwrap();
        assert!(n > 10_000 && n < me.len() as u64, "{n}");
        assert_eq!(super::loaded_bytes(b"not an elf file"), None);
    }
}
