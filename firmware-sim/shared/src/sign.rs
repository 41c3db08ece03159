//! Signing a word the way a device does, the same in every firmware build (`firmware-sim`,
//! `freestanding/` and `m7/`): `core` only, no heap.
//!
//! The word is spelled into letter glosses, looked up in the embedded model's vocabulary, and the
//! int8 decoder of `stgt-core` runs in [`Storage`] (static RAM on a device) from the rest frame,
//! one frame per call, until its counter ends the sequence or [`MAX_FRAMES`] is reached. The model's
//! own [`MemoryPlan`] is checked against the static capacity first, so a model too large for this
//! firmware is a typed error before anything runs.

use stgt_core::Error;
use stgt_core::decode::{Decoder, DecoderStorage, MemoryPlan};
use stgt_core::graph::JOINTS;
use stgt_core::hash::Fnv1a32;
use stgt_core::math;
use stgt_core::spell::Spelling;
use stgt_weights::ModelView;

/// The word every firmware build signs (a German place name, spelled letter by letter).
pub const WORD: &str = "BERLIN";
/// Most glosses (letters) of a word this firmware signs.
pub const MAX_GLOSSES: usize = 24;
/// Frames decoded at most, whatever the counter says: 5.1 s at the lexicon's 25 fps (the
/// 19-language model's rate; 64 frames cut its ROMA short), 10.2 s at 12.5 fps.
pub const MAX_FRAMES: usize = 128;
/// Static f32 working memory, words: the bundled default model's plan for [`MAX_GLOSSES`] is 17,638.
pub const F32_WORDS: usize = 1 << 15;
/// Static int8 working memory, bytes: mostly the KV caches (the frame-token decoder keeps one
/// key and one value of d bytes per frame of its 400-frame window and layer): the bundled model
/// needs 118,224. A joint-token STGT model keeps 50 tokens per frame and needs far more
/// (1,036,992 for `models/stgt.stgt` and its 160-frame window); its plan says so before
/// anything runs.
pub const I8_BYTES: usize = 1 << 17;

/// The decoder's working memory, caller-owned (a firmware gives it a `static`).
#[derive(Debug)]
pub struct Storage {
    f32s: [f32; F32_WORDS],
    i8s: [i8; I8_BYTES],
}

impl Storage {
    /// Zeroed storage (`.bss` in a `static`).
    pub const fn new() -> Self {
        Storage {
            f32s: [0.0; F32_WORDS],
            i8s: [0; I8_BYTES],
        }
    }

    /// The f32 and the int8 buffer, for [`sign_in`].
    pub fn parts(&mut self) -> (&mut [f32], &mut [i8]) {
        (&mut self.f32s, &mut self.i8s)
    }
}

impl Default for Storage {
    fn default() -> Self {
        Self::new()
    }
}

/// What [`sign`] produced.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Signed {
    /// Letters of the word.
    pub glosses: usize,
    /// The model's buffer sizes for [`MAX_GLOSSES`].
    pub plan: MemoryPlan,
    /// Bytes of the buffers it ran in.
    pub capacity: usize,
    /// Frames decoded.
    pub frames: usize,
    /// Whether the counter ended the sequence (else [`MAX_FRAMES`] did).
    pub ended: bool,
    /// The last frame's counter.
    pub counter: f32,
    /// Mean distance of the right wrist from its rest position over the frames, in the model's
    /// units (shoulder widths): the motion the decoder produced.
    pub wrist_travel: f32,
    /// 32-bit FNV-1a over every frame's f32 bits and its counter, in decoding order.
    pub checksum: u32,
}

impl core::fmt::Display for Signed {
    /// One line for a firmware log: what was decoded and the memory it took.
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        write!(
            f,
            "{} letters -> {} frames decoded, {}, last counter {:.3}, mean right-wrist travel {:.3} \
             shoulder widths, frames FNV-1a {:08x}; plan {} f32 words + {} i8 bytes of {} bytes",
            self.glosses,
            self.frames,
            if self.ended {
                "ended by the counter"
            } else {
                "stopped at the frame limit"
            },
            self.counter,
            self.wrist_travel,
            self.checksum,
            self.plan.f32_words,
            self.plan.i8_bytes,
            self.capacity,
        )
    }
}

/// Longest gloss name [`glosses`] builds (`<` + language + `>`, or language + `:` + letter).
const MAX_NAME: usize = 64;

/// Spells `word` into letter glosses of `model`, ids into `ids`; returns how many.
///
/// The letters are split by `stgt_core::spell` (the host's speller too): case-insensitively and
/// longest first, so multi-character letters (Spanish `LL`, Swiss German `SCH`) are one gloss and
/// `ß` stays one letter. With `language` (a model of several languages, e.g. the bundled
/// 19-language model) the language token `<ase>` comes first and the letters are those named
/// `ase:R`; without, a model of one language names its letters plainly (`R`).
///
/// Errors: [`Error::CapacityExceeded`] for a word of more than [`MAX_GLOSSES`] letters (or a
/// language code too long to name); [`Error::UnknownLetter`] for the first letter the model lacks
/// (the letter and its position); [`Error::UnknownLanguage`] for a language it lacks.
// `#[inline]`: each firmware image compiles this as its own code (crate docs).
#[inline]
pub fn glosses(
    model: &ModelView<'_>,
    language: Option<&str>,
    word: &str,
    ids: &mut [u16; MAX_GLOSSES],
) -> Result<usize, Error> {
    let too_long = Error::CapacityExceeded {
        needed: word.chars().count() + usize::from(language.is_some()),
        max: MAX_GLOSSES,
    };
    let mut n = 0;
    let mut push = |id: u16| -> Result<(), Error> {
        *ids.get_mut(n).ok_or(too_long)? = id;
        n += 1;
        Ok(())
    };
    if let Some(language) = language {
        let mut name = [0u8; MAX_NAME];
        let token = concat(&mut name, &["<", language, ">"]).ok_or(too_long)?;
        push(model.gloss_id(token).ok_or(Error::UnknownLanguage)?)?;
    }
    // The model's letters of this language, by gloss id: its vocabulary filtered, restartable.
    let letters = model.vocab().iter().map(move |gloss| match language {
        Some(language) => gloss
            .strip_prefix(language)
            .and_then(|g| g.strip_prefix(':'))
            .unwrap_or(""),
        // A model of one language names its letters plainly; `<…>` are tokens.
        None if gloss.starts_with('<') => "",
        None => gloss,
    });
    for letter in Spelling::new(word, letters, language.unwrap_or("")) {
        let letter = letter.map_err(|u| Error::UnknownLetter {
            letter: u.letter,
            at: u.at,
        })?;
        // The alphabet is the vocabulary in order, so the letter's index is its gloss id.
        push(u16::try_from(letter.index).map_err(|_| too_long)?)?;
    }
    Ok(n)
}

/// `parts` joined into `buf`, or `None` if they do not fit.
#[inline]
fn concat<'b>(buf: &'b mut [u8; MAX_NAME], parts: &[&str]) -> Option<&'b str> {
    let mut len = 0;
    for p in parts {
        buf.get_mut(len..len + p.len())?
            .copy_from_slice(p.as_bytes());
        len += p.len();
    }
    core::str::from_utf8(buf.get(..len)?).ok()
}

/// Spells `word` into letter glosses of `model` (a model of one language) and decodes it in
/// `storage`, with the decoder's blocks on the stack (a firmware with a small stack calls
/// [`sign_in`] with a `static` [`DecoderStorage`]).
///
/// Errors: those of [`glosses`] and [`sign_in`].
#[inline]
pub fn sign(model: &ModelView<'_>, word: &str, storage: &mut Storage) -> Result<Signed, Error> {
    sign_in(
        model,
        &mut DecoderStorage::new(),
        None,
        word,
        &mut storage.f32s,
        &mut storage.i8s,
        &mut |_| {},
    )
}

/// [`sign`] in any caller buffers, in `language` for a model of several ([`glosses`]), calling
/// `mark(k)` after the decoder started (`k = 0`) and after frame `k` (from 1): where a firmware
/// reads its clock to time the start and each frame.
///
/// The decoder's blocks are bound into `blocks` in place (`Decoder::start_in`).
///
/// Errors: those of [`glosses`]; [`Error::CapacityExceeded`] for a model whose plan does not fit
/// the buffers; the decoder's own errors.
#[inline]
pub fn sign_in<'m>(
    model: &'m ModelView<'m>,
    blocks: &mut DecoderStorage<'m>,
    language: Option<&str>,
    word: &str,
    f32s: &mut [f32],
    i8s: &mut [i8],
    mark: &mut dyn FnMut(usize),
) -> Result<Signed, Error> {
    let mut ids = [0u16; MAX_GLOSSES];
    let n = glosses(model, language, word, &mut ids)?;
    // From the config: the decoder binds (and checks) the tensors once, as it starts.
    let plan = MemoryPlan::for_config(model, MAX_GLOSSES)?;
    for (needed, max) in [(plan.f32_words, f32s.len()), (plan.i8_bytes, i8s.len())] {
        if needed > max {
            return Err(Error::CapacityExceeded { needed, max });
        }
    }
    let glosses = ids.get(..n).unwrap_or(&[]);
    let capacity = size_of_val(f32s) + size_of_val(i8s);
    let mut dec = Decoder::start_in(blocks, model, glosses, f32s, i8s)?;
    mark(0);
    let rest = *dec.rest_frame();
    let mut frame = [[0f32; 3]; JOINTS];
    let mut out = Signed {
        glosses: n,
        plan,
        capacity,
        frames: 0,
        ended: false,
        counter: 0.0,
        wrist_travel: 0.0,
        checksum: 0,
    };
    let mut checksum = Fnv1a32::new();
    while out.frames < MAX_FRAMES {
        let Some(counter) = dec.next_frame(&mut frame)? else {
            break;
        };
        checksum.f32s(frame.iter().flatten().chain([&counter]).copied());
        let w = stgt_core::graph::R_WRIST;
        if let (Some(&p), Some(&r)) = (frame.get(w), rest.get(w)) {
            out.wrist_travel += math::norm(math::sub(p, r));
        }
        out.counter = counter;
        out.frames += 1;
        mark(out.frames);
    }
    out.checksum = checksum.finish();
    out.ended = dec.finished();
    if out.frames > 0 {
        out.wrist_travel /= out.frames as f32;
    }
    Ok(out)
}
