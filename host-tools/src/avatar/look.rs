//! How the imported avatar looks on a public screen (docs/DESIGN.md §8): a body shape from
//! MakeHuman's macrodetail targets, and per-vertex colours that dress it — a shirt with long
//! sleeves, trousers, shoes, hair — and draw a face that reads at kiosk size: eyeballs with iris
//! and pupil, brows and lips. MakeHuman ships no garment meshes in the wheel, so clothes are
//! regions of the body painted per vertex; being vertex attributes, they deform with the skin.
//!
//! Regions come from the rig, not from a texture: each vertex's strongest bone (shirt on the
//! spine, clavicles and arms, trousers on the pelvis and legs, shoes on the feet), cut by planes
//! through the bone heads (the neckline at the neck bone, the cuffs near the wrist, the waist
//! between pelvis and first spine bone), and the face features by distance from the eye and
//! mouth helpers of the base mesh (eyeballs, teeth). All of it is measured on the shaped body, so a target
//! that moves the face or the arms moves the paint with it.

use anyhow::{Context, Result, bail};
use std::io::Read;

use stgt_core::math::{self, Vec3};

/// Where the macrodetail targets live inside the wheel.
pub const TARGETS_DIR: &str = "anny/data/mpfb2/targets/macrodetails";

/// Named bodies for `--body`: each a list of macrodetail targets and weights. MakeHuman's base
/// mesh is its neutral average; its gender/age/ethnicity targets move it towards one body.
pub const BODIES: [(&str, &[(&str, f32)]); 3] = [
    ("female", &[("caucasian-female-young", 1.0)]),
    ("male", &[("caucasian-male-young", 1.0)]),
    (
        "male-heavy",
        &[
            ("african-male-young", 1.0),
            ("universal-male-young-averagemuscle-maxweight", 0.6),
        ],
    ),
];

/// Smoothing passes of [`drape`] over the clothes.
pub const DRAPE_ITERATIONS: usize = 12;

/// Named skin tones for `--skin` (any `#rrggbb` works too).
pub const SKINS: [(&str, [u8; 3]); 5] = [
    ("light", [236, 196, 170]),
    ("medium", [214, 166, 128]),
    ("tan", [190, 138, 98]),
    ("brown", [140, 94, 64]),
    ("dark", [96, 62, 44]),
];

/// The appearance chosen at import.
#[derive(Debug, Clone, PartialEq)]
pub struct Look {
    /// Macrodetail targets (paths under [`TARGETS_DIR`] without `.target.gz`) and weights.
    pub body: Vec<(String, f32)>,
    /// Skin colour.
    pub skin: [u8; 3],
    /// Shirt (torso and sleeves).
    pub shirt: [u8; 3],
    /// Trousers.
    pub trousers: [u8; 3],
    /// Shoes.
    pub shoes: [u8; 3],
    /// Hair and brows.
    pub hair: [u8; 3],
    /// Iris.
    pub iris: [u8; 3],
    /// Brows, lips and hair cut ([`Face::of_body`] by default).
    pub face: Face,
}

/// How the face is painted: the brows' weight and arch, the lips, the hair's length.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Face {
    /// Finer, more arched brows, fuller and redder lips, hair lower at the nape.
    Feminine,
    /// Heavier, flatter brows, thinner lips, hair short at the nape.
    Masculine,
}

impl Face {
    /// Feminine when the body's targets are mostly female ones, else masculine.
    pub fn of_body(body: &[(String, f32)]) -> Face {
        let female: f32 = body
            .iter()
            .filter(|(t, _)| t.contains("female"))
            .map(|(_, w)| w)
            .sum();
        let male: f32 = body
            .iter()
            .filter(|(t, _)| t.contains("male") && !t.contains("female"))
            .map(|(_, w)| w)
            .sum();
        if female > male {
            Face::Feminine
        } else {
            Face::Masculine
        }
    }
}

impl Default for Look {
    fn default() -> Self {
        let body = parse_body("female").unwrap_or_default();
        Look {
            face: Face::of_body(&body),
            body,
            skin: [214, 166, 128],
            shirt: [38, 84, 160],
            trousers: [46, 48, 56],
            shoes: [30, 26, 24],
            hair: [58, 40, 30],
            iris: [84, 58, 40],
        }
    }
}

/// `female`, `male`, `male-heavy`, or a comma-separated list of `TARGET[:WEIGHT]` (names under
/// [`TARGETS_DIR`], e.g. `asian-female-young,universal-female-young-maxmuscle-averageweight:0.5`).
pub fn parse_body(s: &str) -> Result<Vec<(String, f32)>> {
    if let Some((_, t)) = BODIES.iter().find(|(n, _)| *n == s) {
        return Ok(t.iter().map(|(n, w)| (n.to_string(), *w)).collect());
    }
    s.split(',')
        .map(|part| {
            let (name, w) = match part.split_once(':') {
                Some((n, w)) => (
                    n,
                    w.parse::<f32>()
                        .ok()
                        .filter(|w| w.is_finite())
                        .with_context(|| {
                            format!("--body `{part}`: weight `{w}` is not a number")
                        })?,
                ),
                None => (part, 1.0),
            };
            if name.is_empty() || name.contains("..") {
                bail!(
                    "--body `{s}`: expected one of {} or TARGET[:WEIGHT],…",
                    BODIES.map(|b| b.0).join(", ")
                );
            }
            Ok((name.to_string(), w))
        })
        .collect()
}

/// `#rrggbb`, `rrggbb`, or (for skin) a name of [`SKINS`].
pub fn parse_color(s: &str) -> Result<[u8; 3]> {
    if let Some((_, c)) = SKINS.iter().find(|(n, _)| *n == s) {
        return Ok(*c);
    }
    let hex = s.strip_prefix('#').unwrap_or(s);
    let byte = |i: usize| {
        hex.get(i..i + 2)
            .and_then(|h| u8::from_str_radix(h, 16).ok())
    };
    match (hex.len(), byte(0), byte(2), byte(4)) {
        (6, Some(r), Some(g), Some(b)) => Ok([r, g, b]),
        _ => bail!(
            "colour `{s}`: expected #rrggbb or one of {}",
            SKINS.map(|c| c.0).join(", ")
        ),
    }
}

/// Adds `weight ×` the target's offsets (MakeHuman `.target`: `vertex dx dy dz` per line, in the
/// base mesh's units) to `positions`.
pub fn apply_target(positions: &mut [[f32; 3]], text: &str, weight: f32, name: &str) -> Result<()> {
    for (n, line) in text.lines().enumerate() {
        let line = line.trim();
        if line.is_empty() || line.starts_with('#') {
            continue;
        }
        let mut it = line.split_whitespace();
        let bad = || format!("{name}:{}: expected `vertex dx dy dz`", n + 1);
        let v: usize = it.next().and_then(|t| t.parse().ok()).with_context(bad)?;
        let mut d = [0.0f32; 3];
        for c in &mut d {
            *c = it.next().and_then(|t| t.parse().ok()).with_context(bad)?;
        }
        let p = positions
            .get_mut(v)
            .with_context(|| format!("{name}:{}: vertex {v} is not in the base mesh", n + 1))?;
        *p = math::add(*p, math::scale(d, weight));
    }
    Ok(())
}

/// Reads and applies every target of `body` from the wheel's zip archive.
pub fn shape<R: Read + std::io::Seek>(
    zip: &mut zip::ZipArchive<R>,
    positions: &mut [[f32; 3]],
    body: &[(String, f32)],
) -> Result<()> {
    for (name, w) in body {
        let path = format!("{TARGETS_DIR}/{name}.target.gz");
        let entry = zip.by_name(&path).with_context(|| {
            format!("body target `{name}`: no `{path}` in the wheel (see --help for names)")
        })?;
        let mut text = String::new();
        flate2::read::GzDecoder::new(entry)
            .read_to_string(&mut text)
            .with_context(|| format!("reading `{path}` (gzip text)"))?;
        apply_target(positions, &text, *w, &path)?;
    }
    Ok(())
}

/// Landmarks of the shaped mesh, metres, that place the paint.
#[derive(Debug, Clone, Copy)]
pub struct Landmarks {
    /// Centres of the eyeballs (left, right): means of their helper meshes.
    pub eyes: [Vec3; 2],
    /// Where the lips meet (between the teeth helpers).
    pub mouth: Vec3,
    /// Head of `neck_01`.
    pub neck: Vec3,
    /// Head of `spine_01` and of `pelvis` (the waist lies between).
    pub spine: Vec3,
    /// See `spine`.
    pub pelvis: Vec3,
    /// Head and tail of `lowerarm_l`, `lowerarm_r`.
    pub forearms: [(Vec3, Vec3); 2],
}

/// What one vertex is, for painting.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Part {
    /// Skin of the body.
    Body,
    /// An eyeball vertex.
    Eye,
}

/// The colour of every vertex. `dominant[v]` is the name of vertex `v`'s strongest bone.
pub fn paint(
    look: &Look,
    marks: &Landmarks,
    positions: &[Vec3],
    parts: &[Part],
    dominant: &[&str],
) -> Vec<[u8; 3]> {
    let eye_mid = math::scale(math::add(marks.eyes[0], marks.eyes[1]), 0.5);
    let eye_gap = math::norm(math::sub(marks.eyes[0], marks.eyes[1]));
    let waist = marks.pelvis[1] + 0.55 * (marks.spine[1] - marks.pelvis[1]);
    positions
        .iter()
        .zip(parts.iter().zip(dominant))
        .map(|(&p, (&part, &bone))| {
            if part == Part::Eye {
                return eyeball(look, marks, p);
            }
            let stem = bone.trim_end_matches("_l").trim_end_matches("_r");
            match stem {
                "head" => face(look, marks, eye_mid, eye_gap, p),
                "neck_01" => look.skin,
                "spine_01" | "spine_02" | "spine_03" | "clavicle" | "upperarm" => {
                    // The neckline: skin above a plane just below the neck bone's head, dipping
                    // a little at the front.
                    let front = (p[2] - marks.neck[2]).max(0.0);
                    if p[1] > marks.neck[1] - 0.01 - 0.4 * front {
                        look.skin
                    } else if stem == "spine_01" && p[1] < waist {
                        look.trousers
                    } else {
                        look.shirt
                    }
                }
                "lowerarm" | "hand" => {
                    let (h, t) = marks.forearms[usize::from(bone.ends_with("_r"))];
                    let axis = math::sub(t, h);
                    let along = math::dot(math::sub(p, h), axis) / math::dot(axis, axis);
                    if stem == "lowerarm" && along < 0.86 {
                        look.shirt
                    } else {
                        look.skin
                    }
                }
                "pelvis" | "thigh" | "calf" => {
                    if p[1] >= waist {
                        look.shirt
                    } else {
                        look.trousers
                    }
                }
                "foot" | "ball" => look.shoes,
                _ => look.skin,
            }
        })
        .collect()
}

/// Sclera, iris and pupil by the angle from the eyeball's forward axis (+z).
fn eyeball(look: &Look, marks: &Landmarks, p: Vec3) -> [u8; 3] {
    let c = if p[0] > 0.5 * (marks.eyes[0][0] + marks.eyes[1][0]) {
        marks.eyes[0]
    } else {
        marks.eyes[1]
    };
    let d = math::normalize_or(math::sub(p, c), [0.0, 0.0, 1.0]);
    if d[2] > 0.93 {
        [16, 12, 12]
    } else if d[2] > 0.78 {
        look.iris
    } else {
        [238, 236, 230]
    }
}

/// Brows, lips and hair on the head; skin elsewhere.
fn face(look: &Look, marks: &Landmarks, eye_mid: Vec3, eye_gap: f32, p: Vec3) -> [u8; 3] {
    let feminine = look.face == Face::Feminine;
    let front = p[2] > eye_mid[2] - 0.03;
    // Brows at rest. Drawn as an arch over each eye, low at the inner ends, they read as a frown,
    // and lowered brows are a grammatical marker (a wh-question) in many sign languages, so the
    // face at rest must not make them.
    let (half, arch) = if feminine {
        (0.0032, 0.004)
    } else {
        (0.0046, 0.002)
    };
    for e in marks.eyes {
        // t: −1 at the tail (0.4 of the eye gap out from the eye's centre), +1 at the inner end
        // (a third of the gap in, so the brows stay apart). The brow rises a little from the
        // tail to its peak just inside the eye's centre and is almost level to the inner end.
        let inward = if e[0] > eye_mid[0] {
            e[0] - p[0]
        } else {
            p[0] - e[0]
        };
        let t = inward / (if inward > 0.0 { 0.32 } else { 0.4 } * eye_gap);
        let peak = 0.3;
        let shape = if t < peak {
            0.7 + 0.3 * (t + 1.0) / (peak + 1.0)
        } else {
            1.0 - 0.4 * ((t - peak) / (1.0 - peak)).powi(2)
        };
        let centre = e[1] + 0.018 + arch * shape;
        if front && t.abs() < 1.0 && (p[1] - centre).abs() < half && p[2] > e[2] {
            return look.hair;
        }
    }
    // Lips: an ellipse around the mouth on the front of the face.
    let (width, height) = if feminine {
        (0.024, 0.0105)
    } else {
        (0.023, 0.008)
    };
    let (lx, ly) = (
        (p[0] - marks.mouth[0]) / width,
        (p[1] - marks.mouth[1]) / height,
    );
    if p[2] > marks.mouth[2] && lx * lx + ly * ly < 1.0 {
        // Darker and redder than the skin, whatever its tone, so the mouth reads at kiosk size.
        let lip: [u16; 3] = if feminine {
            [168, 52, 66]
        } else {
            [150, 60, 64]
        };
        return core::array::from_fn(|k| ((lip[k] * 2 + u16::from(look.skin[k])) / 3) as u8);
    }
    // Hair: the crown above the forehead and the back of the head above the nape (lower for
    // the feminine cut). Painted hair on the sides would only darken the ears: without hair
    // geometry the cut cannot fall past them.
    let hairline = eye_mid[1] + 0.05 - 0.25 * (eye_mid[2] - p[2]).max(0.0);
    let nape = if feminine { 0.035 } else { 0.01 };
    let back = p[2] < eye_mid[2] - 0.11 && p[1] > marks.mouth[1] - nape;
    if p[1] > hairline || back {
        return look.hair;
    }
    look.skin
}

/// Smooths the clothed regions so that the shirt drapes over the chest instead of showing the
/// body beneath (nipples, navel): Taubin's λ|μ smoothing (λ = 0.5, μ = −0.53), which does not
/// shrink the surface the way plain averaging does, over `iterations` passes. Only vertices whose
/// neighbours are all clothed move, so seams to the skin stay where they are.
pub fn drape(positions: &mut [Vec3], triangles: &[[u16; 3]], clothed: &[bool], iterations: usize) {
    let n = positions.len();
    let mut nbrs: Vec<Vec<u16>> = vec![Vec::new(); n];
    for t in triangles {
        for k in 0..3 {
            let (a, b) = (t[k], t[(k + 1) % 3]);
            nbrs[usize::from(a)].push(b);
            nbrs[usize::from(b)].push(a);
        }
    }
    for l in &mut nbrs {
        l.sort_unstable();
        l.dedup();
    }
    let movable: Vec<bool> = (0..n)
        .map(|v| {
            clothed[v] && !nbrs[v].is_empty() && nbrs[v].iter().all(|&u| clothed[usize::from(u)])
        })
        .collect();
    for _ in 0..iterations {
        for factor in [0.5f32, -0.53] {
            let before = positions.to_vec();
            for v in (0..n).filter(|&v| movable[v]) {
                let sum = nbrs[v]
                    .iter()
                    .fold([0.0; 3], |s, &u| math::add(s, before[usize::from(u)]));
                let mean = math::scale(sum, 1.0 / nbrs[v].len() as f32);
                positions[v] =
                    math::add(before[v], math::scale(math::sub(mean, before[v]), factor));
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Brow rows painted on a flat face in front of two eyes 64 mm apart: per column (1 mm
    /// steps from one tail to the other), the mean height of the brow's points above the eyes
    /// and its thickness (mm), if any.
    fn brow_profile(face_kind: Face) -> Vec<Option<(f32, f32)>> {
        let look = Look {
            face: face_kind,
            ..Look::default()
        };
        let marks = Landmarks {
            eyes: [[0.032, 1.6, 0.10], [-0.032, 1.6, 0.10]],
            mouth: [0.0, 1.53, 0.11],
            neck: [0.0, 1.45, 0.0],
            spine: [0.0, 1.2, 0.0],
            pelvis: [0.0, 1.0, 0.0],
            forearms: [([0.0; 3], [0.0; 3]); 2],
        };
        let (mid, gap) = ([0.0, 1.6, 0.10], 0.064);
        (-60..=60)
            .map(|x| {
                let ys: Vec<f32> = (0..400)
                    .map(|y| 1.6 + y as f32 * 0.0001)
                    .filter(|&y| {
                        let p = [x as f32 * 0.001, y, 0.12];
                        face(&look, &marks, mid, gap, p) == look.hair
                    })
                    .collect();
                (!ys.is_empty()).then(|| {
                    let mean = ys.iter().sum::<f32>() / ys.len() as f32;
                    (1000.0 * (mean - 1.6), 0.1 * ys.len() as f32)
                })
            })
            .collect()
    }

    /// At rest the brows must not frown (inner ends below the arch read as lowered brows, a
    /// question marker in many sign languages) nor plead (inner ends well above it); they stay
    /// apart over the nose, and the feminine brows are finer.
    #[test]
    fn brows_at_rest_are_neutral_and_apart() {
        for kind in [Face::Feminine, Face::Masculine] {
            let p = brow_profile(kind);
            // Columns 60 ± 10 mm are over the nose; 60 ± 32 over the eyes.
            assert!(
                p[50..=70].iter().all(Option::is_none),
                "{kind:?}: brows meet"
            );
            for side in [-1i32, 1] {
                let at = |mm: i32| p[(60 + side * mm) as usize].unwrap().0;
                let (inner, centre, tail) = (at(14), at(32), at(55));
                assert!(
                    inner > centre - 1.5,
                    "{kind:?}: inner end {inner} mm under {centre}: a frown"
                );
                assert!(
                    inner < centre + 1.5,
                    "{kind:?}: inner end {inner} mm over {centre}"
                );
                assert!(
                    tail < centre && tail > centre - 3.0,
                    "{kind:?}: tail {tail} against {centre}"
                );
            }
        }
        let thickness = |k: Face| brow_profile(k)[60 + 32].unwrap().1;
        assert!(
            thickness(Face::Feminine) < 0.8 * thickness(Face::Masculine),
            "{} mm against {} mm",
            thickness(Face::Feminine),
            thickness(Face::Masculine)
        );
    }

    #[test]
    fn bodies_and_colours_parse() {
        assert_eq!(
            parse_body("male").unwrap(),
            vec![("caucasian-male-young".to_string(), 1.0)]
        );
        assert_eq!(
            parse_body("asian-female-young,universal-female-young-maxmuscle-averageweight:0.5")
                .unwrap()[1]
                .1,
            0.5
        );
        assert!(parse_body("a:x").is_err());
        let face = |b: &str| Face::of_body(&parse_body(b).unwrap());
        assert_eq!(face("female"), Face::Feminine);
        assert_eq!(face("male"), Face::Masculine);
        assert_eq!(face("male-heavy"), Face::Masculine);
        assert_eq!(
            face("african-male-young:0.3,asian-female-young:0.7"),
            Face::Feminine
        );
        assert!(parse_body("../etc").is_err());
        assert_eq!(parse_color("#102030").unwrap(), [16, 32, 48]);
        assert_eq!(parse_color("dark").unwrap(), SKINS[4].1);
        assert!(parse_color("#12345").is_err());
        let mut p = vec![[0.0; 3]; 3];
        apply_target(&mut p, "# c\n2 .5 -1 2\n", 2.0, "t").unwrap();
        assert_eq!(p[2], [1.0, -2.0, 4.0]);
        assert!(apply_target(&mut p, "3 0 0 0\n", 1.0, "t").is_err());
    }
}
