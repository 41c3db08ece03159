//! Arabic letter forms for the caption: each letter drawn in the form its neighbours ask for
//! (isolated, final, initial, medial), and lam followed by alef as its one mandatory ligature, from
//! the Presentation Forms-B block (U+FE70–U+FEFF) that bitmap fonts carry. The joining classes and
//! form code points are the Unicode Standard's (ArabicShaping.txt, chapter 9.2); harakat and other
//! marks are not shaped (fingerspelled words carry none). No heap: [`Shaper`] looks one character
//! ahead.

/// How a letter joins its neighbours (Unicode joining types D, R, C; U is "not Arabic").
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Joining {
    /// Joins on both sides (beh, seen, lam …).
    Dual,
    /// Joins only the letter before it (alef, dal, reh, waw …).
    Right,
    /// Joins on both sides and has one form: the tatweel.
    Causing,
    /// Joins nothing (hamza).
    None,
}

/// First code point of the letters' presentation forms, from U+0621, and how many forms each
/// has: 1 (isolated), 2 (isolated, final) or 4 (isolated, final, initial, medial). 0: not a letter.
const FORMS: [(u16, u8); 42] = [
    (0xFE80, 1), // 0621 hamza
    (0xFE81, 2), // 0622 alef with madda above
    (0xFE83, 2), // 0623 alef with hamza above
    (0xFE85, 2), // 0624 waw with hamza above
    (0xFE87, 2), // 0625 alef with hamza below
    (0xFE89, 4), // 0626 yeh with hamza above
    (0xFE8D, 2), // 0627 alef
    (0xFE8F, 4), // 0628 beh
    (0xFE93, 2), // 0629 teh marbuta
    (0xFE95, 4), // 062A teh
    (0xFE99, 4), // 062B theh
    (0xFE9D, 4), // 062C jeem
    (0xFEA1, 4), // 062D hah
    (0xFEA5, 4), // 062E khah
    (0xFEA9, 2), // 062F dal
    (0xFEAB, 2), // 0630 thal
    (0xFEAD, 2), // 0631 reh
    (0xFEAF, 2), // 0632 zain
    (0xFEB1, 4), // 0633 seen
    (0xFEB5, 4), // 0634 sheen
    (0xFEB9, 4), // 0635 sad
    (0xFEBD, 4), // 0636 dad
    (0xFEC1, 4), // 0637 tah
    (0xFEC5, 4), // 0638 zah
    (0xFEC9, 4), // 0639 ain
    (0xFECD, 4), // 063A ghain
    (0, 0),      // 063B
    (0, 0),      // 063C
    (0, 0),      // 063D
    (0, 0),      // 063E
    (0, 0),      // 063F
    (0, 0),      // 0640 tatweel (its own glyph, see `joining`)
    (0xFED1, 4), // 0641 feh
    (0xFED5, 4), // 0642 qaf
    (0xFED9, 4), // 0643 kaf
    (0xFEDD, 4), // 0644 lam
    (0xFEE1, 4), // 0645 meem
    (0xFEE5, 4), // 0646 noon
    (0xFEE9, 4), // 0647 heh
    (0xFEED, 2), // 0648 waw
    (0xFEEF, 2), // 0649 alef maksura
    (0xFEF1, 4), // 064A yeh
];

const LAM: char = '\u{0644}';
const TATWEEL: char = '\u{0640}';

fn forms(c: char) -> Option<(u32, u8)> {
    let i = (c as u32).checked_sub(0x0621)?;
    let &(first, n) = FORMS.get(i as usize)?;
    (n > 0).then_some((u32::from(first), n))
}

fn joining(c: char) -> Option<Joining> {
    if c == TATWEEL {
        return Some(Joining::Causing);
    }
    Some(match forms(c)?.1 {
        4 => Joining::Dual,
        2 => Joining::Right,
        _ => Joining::None,
    })
}

/// Whether `c` joins the letter after it.
fn joins_next(c: char) -> bool {
    matches!(joining(c), Some(Joining::Dual | Joining::Causing))
}

/// Whether `c` joins the letter before it.
fn joins_previous(c: char) -> bool {
    matches!(
        joining(c),
        Some(Joining::Dual | Joining::Right | Joining::Causing)
    )
}

/// The isolated form of lam followed by `alef`, if it is one of the four alefs that ligate.
fn lam_alef(alef: char) -> Option<u32> {
    Some(match alef {
        '\u{0622}' => 0xFEF5,
        '\u{0623}' => 0xFEF7,
        '\u{0625}' => 0xFEF9,
        '\u{0627}' => 0xFEFB,
        _ => return None,
    })
}

/// Every presentation form of `c` (none for a character that is not a shaped Arabic letter), and
/// for lam the lam-alef ligatures: the glyphs a font needs to draw `c` in any word.
pub fn presentation_forms(c: char) -> impl Iterator<Item = char> {
    let (first, n) = forms(c).unwrap_or((0, 0));
    let ligatures = if c == LAM { 0xFEF5..0xFEFD } else { 0..0 };
    (first..first + u32::from(n))
        .chain(ligatures)
        .filter_map(char::from_u32)
}

/// Whether `c` is written right to left (Arabic and Hebrew blocks).
pub fn is_rtl(c: char) -> bool {
    matches!(c as u32, 0x0590..=0x08FF | 0xFB1D..=0xFDFF | 0xFE70..=0xFEFF)
}

/// One glyph of shaped text: the character to draw and the characters of the text it stands for.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Shaped {
    /// The glyph's character (a presentation form, or the character itself).
    pub glyph: char,
    /// Its first character in the text, counted from 0.
    pub at: usize,
    /// Characters of the text it stands for (2 for a lam-alef ligature, else 1).
    pub chars: usize,
}

/// The glyphs of a word in logical (reading) order: Arabic letters in their joined forms, every
/// other character as itself.
#[derive(Debug, Clone)]
pub struct Shaper<I: Iterator<Item = char>> {
    chars: core::iter::Peekable<I>,
    at: usize,
    /// The character before the next one, as it joins: `None` at the start.
    previous: Option<char>,
}

impl<I: Iterator<Item = char>> Shaper<I> {
    /// Shapes `chars`, whose first character is number `at` of the text.
    pub fn new(chars: I, at: usize) -> Self {
        Shaper {
            chars: chars.peekable(),
            at,
            previous: None,
        }
    }
}

impl<I: Iterator<Item = char>> Iterator for Shaper<I> {
    type Item = Shaped;

    fn next(&mut self) -> Option<Shaped> {
        let c = self.chars.next()?;
        let at = self.at;
        self.at += 1;
        let joined_before = self.previous.is_some_and(joins_next) && joins_previous(c);
        let next = self.chars.peek().copied();
        if c == LAM
            && let Some(lig) = next.and_then(lam_alef)
        {
            // The ligature ends like an alef: it joins the letter before it, never the one after.
            self.previous = self.chars.next();
            self.at += 1;
            let glyph = char::from_u32(lig + u32::from(joined_before)).unwrap_or(c);
            return Some(Shaped {
                glyph,
                at,
                chars: 2,
            });
        }
        self.previous = Some(c);
        let joined_after = joins_next(c) && next.is_some_and(joins_previous);
        let glyph = match forms(c) {
            Some((first, n)) => {
                let form = match (joined_before, joined_after, n) {
                    (true, true, 4) => 3,
                    (false, true, 4) => 2,
                    (true, _, 2 | 4) => 1,
                    _ => 0,
                };
                char::from_u32(first + form).unwrap_or(c)
            }
            None => c,
        };
        Some(Shaped {
            glyph,
            at,
            chars: 1,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn glyphs(word: &str) -> Vec<u32> {
        Shaper::new(word.chars(), 0)
            .map(|s| s.glyph as u32)
            .collect()
    }

    #[test]
    fn letters_take_the_form_their_neighbours_ask_for() {
        // عمان (Amman): ain initial, meem medial, alef final (it joins the meem), noon isolated
        // (alef never joins the letter after it).
        assert_eq!(glyphs("عمان"), [0xFECB, 0xFEE4, 0xFE8E, 0xFEE5]);
        // A lone letter is isolated; two dual-joining letters are initial then final.
        assert_eq!(glyphs("ب"), [0xFE8F]);
        assert_eq!(glyphs("بب"), [0xFE91, 0xFE90]);
        // Hamza joins nothing, so the beh after it starts afresh.
        assert_eq!(glyphs("بءب"), [0xFE8F, 0xFE80, 0xFE8F]);
        // The tatweel joins both sides and keeps its own code point.
        assert_eq!(glyphs("ئـ"), [0xFE8B, 0x0640]);
        // Latin passes through, and breaks the joining.
        assert_eq!(glyphs("بAب"), [0xFE8F, 'A' as u32, 0xFE8F]);
    }

    #[test]
    fn lam_alef_is_one_glyph_for_two_letters() {
        let s: Vec<Shaped> = Shaper::new("سلام".chars(), 5).collect();
        assert_eq!(
            s,
            [
                Shaped {
                    glyph: '\u{FEB3}',
                    at: 5,
                    chars: 1
                },
                // Joined to the seen before it: the final form of the ligature.
                Shaped {
                    glyph: '\u{FEFC}',
                    at: 6,
                    chars: 2
                },
                Shaped {
                    glyph: '\u{FEE1}',
                    at: 8,
                    chars: 1
                },
            ]
        );
        assert_eq!(glyphs("لا"), [0xFEFB]);
        assert_eq!(glyphs("لأ"), [0xFEF7]);
    }

    #[test]
    fn a_letter_lists_every_form_it_can_take() {
        let f = |c: char| presentation_forms(c).map(|c| c as u32).collect::<Vec<_>>();
        assert_eq!(f('ب'), [0xFE8F, 0xFE90, 0xFE91, 0xFE92]);
        assert_eq!(f('ا'), [0xFE8D, 0xFE8E]);
        assert_eq!(
            f('ل').len(),
            4 + 8,
            "lam: its forms and the lam-alef ligatures"
        );
        assert!(f('A').is_empty() && f('\u{0640}').is_empty());
    }

    #[test]
    fn arabic_and_hebrew_read_right_to_left() {
        assert!(is_rtl('ع') && is_rtl('\u{FEFB}') && is_rtl('א'));
        assert!(!is_rtl('A') && !is_rtl('Ж') && !is_rtl(' '));
    }
}
