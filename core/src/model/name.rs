//! Tensor names built on the stack (`decoder.layers.3.ffn.fc1.weight`): no heap, no formatting
//! machinery. A name longer than the model file's 96-byte limit is cut, so its lookup fails with
//! [`crate::Error::MissingTensor`] instead of anything worse.

const CAP: usize = 96;

/// A short ASCII/UTF-8 string in a fixed buffer.
#[derive(Clone, Copy)]
pub(crate) struct Name {
    buf: [u8; CAP],
    len: usize,
}

impl core::fmt::Debug for Name {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        core::fmt::Debug::fmt(self.as_str(), f)
    }
}

impl Name {
    /// `s`.
    pub fn new(s: &str) -> Self {
        let mut n = Name {
            buf: [0; CAP],
            len: 0,
        };
        n.push(s);
        n
    }

    /// `prefix` followed by the decimal `index` (`encoder.layers.` + 2).
    pub fn layer(prefix: &str, index: usize) -> Self {
        let mut n = Self::new(prefix);
        n.push_num(index);
        n
    }

    /// A copy with `suffix` appended.
    pub fn with(&self, suffix: &str) -> Self {
        let mut n = *self;
        n.push(suffix);
        n
    }

    fn push(&mut self, s: &str) {
        for &b in s.as_bytes() {
            if let Some(slot) = self.buf.get_mut(self.len) {
                *slot = b;
                self.len += 1;
            }
        }
        // Keep the content valid UTF-8 if a multi-byte character was cut.
        while core::str::from_utf8(self.buf.get(..self.len).unwrap_or(&[])).is_err() {
            self.len -= 1;
        }
    }

    fn push_num(&mut self, mut v: usize) {
        let mut digits = [0u8; 20];
        let mut k = 0;
        loop {
            if let Some(slot) = digits.get_mut(k) {
                #[allow(clippy::cast_possible_truncation)] // a decimal digit
                {
                    *slot = b'0' + (v % 10) as u8;
                }
            }
            k += 1;
            v /= 10;
            if v == 0 || k == digits.len() {
                break;
            }
        }
        for i in (0..k).rev() {
            let c = digits.get(i).copied().unwrap_or(b'0');
            if let Some(slot) = self.buf.get_mut(self.len) {
                *slot = c;
                self.len += 1;
            }
        }
    }

    /// The name.
    pub fn as_str(&self) -> &str {
        core::str::from_utf8(self.buf.get(..self.len).unwrap_or(&[])).unwrap_or("")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn builds_layer_names() {
        let l = Name::layer("decoder.layers.", 10);
        assert_eq!(
            l.with(".ffn.fc1").with(".weight").as_str(),
            "decoder.layers.10.ffn.fc1.weight"
        );
        assert_eq!(Name::layer("x", 0).as_str(), "x0");
        let long = Name::new(&"a".repeat(200));
        assert_eq!(long.as_str().len(), CAP);
    }
}
