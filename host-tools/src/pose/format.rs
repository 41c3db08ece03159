//! The pose-format `.pose` container: read versions 0.0, 0.1 and 0.2, write 0.2.
//!
//! Layout (all little-endian), as pose-format's Python reader decodes it:
//!
//! ```text
//! header  f32 version | u16 width, height, depth | u16 components
//!         per component: str name | str format | u16 points, limbs, colors
//!                        points × str | limbs × (u16, u16) | colors × (u16, u16, u16)
//!         str = u16 byte length + UTF-8 bytes
//! v0.0    u16 fps | u16 frames | per frame: u16 people | per person: i16 id |
//!         per component: points × len(format) f32 (the last column is the confidence);
//!         only the first person is kept, a frame without people is all zeros
//! v0.1    u16 fps | u16 frames (ignored) | u16 people | data | confidence, where the frame count is
//!         derived from the bytes left, because the u16 field overflows on long videos
//! v0.2    f32 fps | u32 frames | u16 people | data | confidence
//! data    frames × people × points × dims f32, confidence frames × people × points f32
//! ```
//!
//! `dims` is the longest component format minus one (the trailing `C`). A confidence of 0 marks a
//! missing point. pose-format's Python writer stores the *character* count of a string as its length,
//! which breaks on non-ASCII names; we always write the byte count, which its reader expects.

use anyhow::{Context, Result, bail, ensure};
use std::path::Path;

/// The version we write.
pub const WRITE_VERSION: f32 = 0.2;

/// Most components a header may declare.
pub const MAX_COMPONENTS: usize = 64;
/// Most points per person over all components (MediaPipe Holistic has 586, OpenPose 137).
pub const MAX_POINTS: usize = 4096;
/// Most spatial dimensions per point (a format of at most this many letters plus `C`).
pub const MAX_DIMS: usize = 8;
/// Most people per frame.
pub const MAX_PEOPLE: usize = 64;
/// Most frames (about 9.7 hours at 30 fps).
pub const MAX_FRAMES: usize = 1 << 20;
/// Most values (coordinates plus confidences) a body may decode to: 256 MiB of `f32`, ten minutes
/// of MediaPipe Holistic at 30 fps. A v0.0 frame without people is 2 bytes on disk but a whole frame
/// of zeros in memory, so the byte count alone does not bound the body.
pub const MAX_VALUES: usize = 1 << 26;
/// Decoded values (coordinates and confidences) a v0.0 body may yield per byte it occupies. Only
/// v0.0 can expand (a frame without people is 2 bytes and a frame of zeros); a real recording
/// with one person stores 4 bytes per value. 256 lets nine in ten frames of a 576-point file be
/// empty and keeps an 11.9 KB file to 3 M values, not the 13.7 M (2.6 GB as JSON) it could claim.
pub const MAX_VALUES_PER_BYTE: usize = 256;

/// File versions we read.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Version {
    /// Per-frame people records with inline confidence (OpenPose-era files).
    V0_0,
    /// Flat tensors, `u16` fps and frame count.
    V0_1,
    /// Flat tensors, `f32` fps and `u32` frame count.
    V0_2,
}

impl Version {
    /// Classify the stored float the way pose-format does (exact 0, else rounded to 3 decimals).
    pub fn from_f32(v: f32) -> Result<Version> {
        if v == 0.0 {
            return Ok(Version::V0_0);
        }
        let milli = (f64::from(v) * 1000.0).round();
        if milli == 100.0 {
            Ok(Version::V0_1)
        } else if milli == 200.0 {
            Ok(Version::V0_2)
        } else {
            bail!("unsupported .pose version {v} (expected 0.0, 0.1 or 0.2)")
        }
    }

    /// `"0.0"`, `"0.1"` or `"0.2"`.
    pub fn as_str(self) -> &'static str {
        match self {
            Version::V0_0 => "0.0",
            Version::V0_1 => "0.1",
            Version::V0_2 => "0.2",
        }
    }
}

/// One named group of points (e.g. `POSE_LANDMARKS`).
#[derive(Debug, Clone, PartialEq)]
pub struct Component {
    /// Component name.
    pub name: String,
    /// Point format, e.g. `XYZC`: one letter per dimension plus the trailing confidence `C`.
    pub format: String,
    /// Point names, in storage order.
    pub points: Vec<String>,
    /// Point index pairs drawn as lines.
    pub limbs: Vec<(u16, u16)>,
    /// RGB colours (pose-format's visualiser indexes them by point, cycling).
    pub colors: Vec<[u16; 3]>,
}

/// The file header.
#[derive(Debug, Clone, PartialEq)]
pub struct Header {
    /// The version float as stored.
    pub version: f32,
    /// Canvas width (pixels for image-space landmarks).
    pub width: u16,
    /// Canvas height.
    pub height: u16,
    /// Canvas depth.
    pub depth: u16,
    /// Components in storage order; their points are concatenated in the body.
    pub components: Vec<Component>,
}

impl Header {
    /// Total points over all components.
    pub fn total_points(&self) -> usize {
        self.components.iter().map(|c| c.points.len()).sum()
    }

    /// Spatial dimensions per point: the longest format minus its confidence letter.
    pub fn dims(&self) -> usize {
        self.components
            .iter()
            .map(|c| c.format.chars().count())
            .max()
            .unwrap_or(1)
            .saturating_sub(1)
    }

    /// Index of the first point of the named component in the concatenated point list.
    pub fn component_offset(&self, name: &str) -> Option<(usize, &Component)> {
        let mut offset = 0;
        for c in &self.components {
            if c.name == name {
                return Some((offset, c));
            }
            offset += c.points.len();
        }
        None
    }
}

/// A whole `.pose` file in memory.
#[derive(Debug, Clone, PartialEq)]
pub struct Pose {
    /// Header.
    pub header: Header,
    /// Frames per second.
    pub fps: f32,
    /// Frames.
    pub frames: usize,
    /// People per frame.
    pub people: usize,
    /// `frames × people × points × dims`, row-major.
    pub data: Vec<f32>,
    /// `frames × people × points`, row-major; 0 marks a missing point.
    pub confidence: Vec<f32>,
}

impl Pose {
    /// Points per person (all components).
    pub fn points(&self) -> usize {
        self.header.total_points()
    }

    /// Spatial dimensions per point.
    pub fn dims(&self) -> usize {
        self.header.dims()
    }

    /// The stored version.
    pub fn version(&self) -> Result<Version> {
        Version::from_f32(self.header.version)
    }

    /// Coordinates of one point.
    pub fn point(&self, frame: usize, person: usize, point: usize) -> &[f32] {
        let d = self.dims();
        let i = ((frame * self.people + person) * self.points() + point) * d;
        &self.data[i..i + d]
    }

    /// Confidence of one point.
    pub fn conf(&self, frame: usize, person: usize, point: usize) -> f32 {
        self.confidence[(frame * self.people + person) * self.points() + point]
    }

    /// Fraction of (frame, person, point) entries with confidence 0; 0 for an empty body.
    pub fn missing_ratio(&self) -> f64 {
        if self.confidence.is_empty() {
            return 0.0;
        }
        let missing = self.confidence.iter().filter(|&&c| c == 0.0).count();
        missing as f64 / self.confidence.len() as f64
    }

    /// Check that the tensors match the header before writing or using them.
    pub fn validate(&self) -> Result<()> {
        let p = self.points();
        let (values, confidences) = body_len(self.frames, self.people, p, self.dims())?;
        ensure!(
            self.data.len() == values,
            "data holds {} values, expected frames {} × people {} × points {p} × dims {}",
            self.data.len(),
            self.frames,
            self.people,
            self.dims()
        );
        ensure!(
            self.confidence.len() == confidences,
            "confidence holds {} values, expected frames {} × people {} × points {p}",
            self.confidence.len(),
            self.frames,
            self.people
        );
        Ok(())
    }

    /// Parse a file's bytes.
    pub fn parse(bytes: &[u8]) -> Result<Pose> {
        let mut r = Reader { bytes, pos: 0 };
        let header = read_header(&mut r)?;
        let version = Version::from_f32(header.version)?;
        let points = header.total_points();
        let dims = header.dims();
        let (fps, frames, people, data, confidence) = match version {
            Version::V0_0 => read_body_v0_0(&mut r, &header)?,
            Version::V0_1 => {
                let fps = f32::from(r.u16()?);
                let _stored_frames = r.u16()?;
                let people = usize::from(r.u16()?);
                let (per_frame, _) = body_len(1, people, points, dims + 1)?;
                let per_frame = per_frame * 4;
                ensure!(
                    per_frame > 0 || r.left() == 0,
                    "v0.1 body with {people} people × {points} points cannot hold {} bytes",
                    r.left()
                );
                let frames = r.left().checked_div(per_frame).unwrap_or(0);
                let (values, confidences) = body_len(frames, people, points, dims)?;
                let data = r.f32s(values)?;
                let confidence = r.f32s(confidences)?;
                (fps, frames, people, data, confidence)
            }
            Version::V0_2 => {
                let fps = r.f32()?;
                let frames = r.u32()? as usize;
                let people = usize::from(r.u16()?);
                let (values, confidences) = body_len(frames, people, points, dims)?;
                let data = r.f32s(values)?;
                let confidence = r.f32s(confidences)?;
                (fps, frames, people, data, confidence)
            }
        };
        Ok(Pose {
            header,
            fps,
            frames,
            people,
            data,
            confidence,
        })
    }

    /// Read a file.
    pub fn read(path: &Path) -> Result<Pose> {
        let bytes = std::fs::read(path).with_context(|| format!("reading {}", path.display()))?;
        Pose::parse(&bytes)
            .with_context(|| format!("{} is not a readable .pose file", path.display()))
    }

    /// Serialise as version 0.2 (whatever version was read).
    pub fn to_bytes(&self) -> Result<Vec<u8>> {
        self.validate()?;
        let mut out = Vec::with_capacity(256 + 4 * (self.data.len() + self.confidence.len()));
        out.extend_from_slice(&WRITE_VERSION.to_le_bytes());
        for v in [self.header.width, self.header.height, self.header.depth] {
            out.extend_from_slice(&v.to_le_bytes());
        }
        put_u16(&mut out, self.header.components.len(), "components")?;
        for c in &self.header.components {
            put_str(&mut out, &c.name)?;
            put_str(&mut out, &c.format)?;
            put_u16(&mut out, c.points.len(), "points")?;
            put_u16(&mut out, c.limbs.len(), "limbs")?;
            put_u16(&mut out, c.colors.len(), "colors")?;
            for p in &c.points {
                put_str(&mut out, p)?;
            }
            for &(a, b) in &c.limbs {
                out.extend_from_slice(&a.to_le_bytes());
                out.extend_from_slice(&b.to_le_bytes());
            }
            for rgb in &c.colors {
                for v in rgb {
                    out.extend_from_slice(&v.to_le_bytes());
                }
            }
        }
        out.extend_from_slice(&self.fps.to_le_bytes());
        let frames = u32::try_from(self.frames).context("more than 2^32 - 1 frames")?;
        out.extend_from_slice(&frames.to_le_bytes());
        put_u16(&mut out, self.people, "people")?;
        for v in self.data.iter().chain(&self.confidence) {
            out.extend_from_slice(&v.to_le_bytes());
        }
        Ok(out)
    }

    /// Write as version 0.2, atomically: a temporary file beside the target, then a rename, so a
    /// reader never sees a half-written file.
    pub fn write(&self, path: &Path) -> Result<()> {
        let bytes = self.to_bytes()?;
        crate::output::write_atomic(path, &bytes)
    }
}

/// Values and confidences of a body of `frames × people × points × dims`, each count checked
/// against its limit and the products against [`MAX_VALUES`] without overflow.
fn body_len(frames: usize, people: usize, points: usize, dims: usize) -> Result<(usize, usize)> {
    for (n, max, what) in [
        (frames, MAX_FRAMES, "frames"),
        (people, MAX_PEOPLE, "people"),
        (points, MAX_POINTS, "points"),
        (dims, MAX_DIMS, "dimensions"),
    ] {
        ensure!(n <= max, "{n} {what} exceed the limit of {max}");
    }
    let confidences = frames
        .checked_mul(people)
        .and_then(|n| n.checked_mul(points));
    let values = confidences.and_then(|n| n.checked_mul(dims));
    match (values, confidences) {
        (Some(v), Some(c)) if v.saturating_add(c) <= MAX_VALUES => Ok((v, c)),
        _ => bail!(
            "frames {frames} × people {people} × points {points} × (dims {dims} + confidence) \
             exceed the limit of {MAX_VALUES} values"
        ),
    }
}

fn put_u16(out: &mut Vec<u8>, n: usize, what: &str) -> Result<()> {
    let v = u16::try_from(n)
        .with_context(|| format!("{n} {what} do not fit the format's u16 count"))?;
    out.extend_from_slice(&v.to_le_bytes());
    Ok(())
}

fn put_str(out: &mut Vec<u8>, s: &str) -> Result<()> {
    put_u16(out, s.len(), "bytes in a name")?;
    out.extend_from_slice(s.as_bytes());
    Ok(())
}

struct Reader<'a> {
    bytes: &'a [u8],
    pos: usize,
}

impl<'a> Reader<'a> {
    fn left(&self) -> usize {
        self.bytes.len() - self.pos
    }

    fn take(&mut self, n: usize) -> Result<&'a [u8]> {
        ensure!(
            n <= self.left(),
            "truncated at byte {}: needed {n} more bytes, {} left",
            self.pos,
            self.left()
        );
        let s = &self.bytes[self.pos..self.pos + n];
        self.pos += n;
        Ok(s)
    }

    fn array<const N: usize>(&mut self) -> Result<[u8; N]> {
        let mut a = [0; N];
        a.copy_from_slice(self.take(N)?);
        Ok(a)
    }

    fn u16(&mut self) -> Result<u16> {
        Ok(u16::from_le_bytes(self.array()?))
    }

    fn i16(&mut self) -> Result<i16> {
        Ok(i16::from_le_bytes(self.array()?))
    }

    fn u32(&mut self) -> Result<u32> {
        Ok(u32::from_le_bytes(self.array()?))
    }

    fn f32(&mut self) -> Result<f32> {
        Ok(f32::from_le_bytes(self.array()?))
    }

    fn f32s(&mut self, n: usize) -> Result<Vec<f32>> {
        let bytes = n
            .checked_mul(4)
            .with_context(|| format!("{n} floats overflow the address space"))?;
        let raw = self.take(bytes)?;
        Ok(raw
            .chunks_exact(4)
            .map(|c| f32::from_le_bytes([c[0], c[1], c[2], c[3]]))
            .collect())
    }

    fn str(&mut self) -> Result<String> {
        let at = self.pos;
        let n = usize::from(self.u16()?);
        let raw = self.take(n)?;
        String::from_utf8(raw.to_vec()).with_context(|| format!("string at byte {at} is not UTF-8"))
    }
}

fn read_header(r: &mut Reader) -> Result<Header> {
    let version = r.f32()?;
    Version::from_f32(version)?;
    let (width, height, depth) = (r.u16()?, r.u16()?, r.u16()?);
    let n = usize::from(r.u16()?);
    ensure!(
        n <= MAX_COMPONENTS,
        "{n} components exceed the limit of {MAX_COMPONENTS}"
    );
    let mut components = Vec::with_capacity(n);
    let mut total_points = 0usize;
    for _ in 0..n {
        let name = r.str()?;
        let format = r.str()?;
        ensure!(
            format.chars().count() <= MAX_DIMS + 1,
            "component {name} has format {format:?}: more than the limit of {MAX_DIMS} dimensions"
        );
        let (np, nl, nc) = (r.u16()?, r.u16()?, r.u16()?);
        total_points += usize::from(np);
        ensure!(
            total_points <= MAX_POINTS,
            "component {name} brings the points to {total_points}, over the limit of {MAX_POINTS}"
        );
        // Each point name, limb and colour takes at least 2, 4 and 6 bytes: refuse counts the
        // remaining bytes cannot hold before reading them.
        let least = 2 * usize::from(np) + 4 * usize::from(nl) + 6 * usize::from(nc);
        ensure!(
            least <= r.left(),
            "component {name} declares {np} points, {nl} limbs and {nc} colors: at least {least} \
             bytes, but {} are left",
            r.left()
        );
        let points = (0..np).map(|_| r.str()).collect::<Result<Vec<_>>>()?;
        let limbs = (0..nl)
            .map(|_| Ok((r.u16()?, r.u16()?)))
            .collect::<Result<Vec<_>>>()?;
        let colors = (0..nc)
            .map(|_| Ok([r.u16()?, r.u16()?, r.u16()?]))
            .collect::<Result<Vec<_>>>()?;
        ensure!(
            !format.is_empty(),
            "component {name} has an empty point format"
        );
        components.push(Component {
            name,
            format,
            points,
            limbs,
            colors,
        });
    }
    Ok(Header {
        version,
        width,
        height,
        depth,
        components,
    })
}

type Body = (f32, usize, usize, Vec<f32>, Vec<f32>);

fn read_body_v0_0(r: &mut Reader, header: &Header) -> Result<Body> {
    let fps = f32::from(r.u16()?);
    let frames = usize::from(r.u16()?);
    let dims = header.dims();
    let points = header.total_points();
    for c in &header.components {
        // pose-format concatenates components along the point axis, which needs equal widths.
        ensure!(
            c.format.chars().count() == dims + 1,
            "v0.0 component {} has format {} but others have {} dimensions",
            c.name,
            c.format,
            dims
        );
    }
    let (values, confidences) = body_len(frames, 1, points, dims)?;
    // Every frame takes at least its 2-byte people count.
    ensure!(
        2 * frames <= r.left(),
        "v0.0 header declares {frames} frames: at least {} bytes, but {} are left",
        2 * frames,
        r.left()
    );
    ensure!(
        values + confidences <= MAX_VALUES_PER_BYTE.saturating_mul(r.left()),
        "v0.0 body of {} bytes declares {frames} frames of {points} points: {} values, more than \
         {MAX_VALUES_PER_BYTE} per byte (frames without people padded out)",
        r.left(),
        values + confidences
    );
    // Reserve only what the bytes left can justify; a frame without people grows the vectors.
    let mut data = Vec::with_capacity(values.min(r.left() / 4));
    let mut confidence = Vec::with_capacity(confidences.min(r.left() / 4));
    for _ in 0..frames {
        let people = r.u16()?;
        ensure!(
            usize::from(people) <= MAX_PEOPLE,
            "a v0.0 frame declares {people} people, over the limit of {MAX_PEOPLE}"
        );
        if people == 0 {
            data.extend(std::iter::repeat_n(0.0, points * dims));
            confidence.extend(std::iter::repeat_n(0.0, points));
        }
        for person in 0..people {
            let _id = r.i16()?;
            let values = r.f32s(points * (dims + 1))?;
            if person == 0 {
                for p in values.chunks_exact(dims + 1) {
                    data.extend_from_slice(&p[..dims]);
                    confidence.push(p[dims]);
                }
            }
        }
    }
    Ok((fps, frames, 1, data, confidence))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn tiny() -> Pose {
        Pose {
            header: Header {
                version: WRITE_VERSION,
                width: 640,
                height: 480,
                depth: 1,
                components: vec![Component {
                    name: "HÄNDE".into(),
                    format: "XYZC".into(),
                    points: vec!["ß".into(), "B".into()],
                    limbs: vec![(0, 1)],
                    colors: vec![[255, 0, 0], [0, 255, 0]],
                }],
            },
            fps: 29.97,
            frames: 2,
            people: 1,
            data: vec![
                1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0, 8.0, 9.0, 10.0, 11.0, 12.5,
            ],
            confidence: vec![1.0, 0.0, 0.5, 1.0],
        }
    }

    #[test]
    fn v0_2_round_trip_is_exact_with_utf8_names() {
        let p = tiny();
        let bytes = p.to_bytes().unwrap();
        // "HÄNDE" is 5 characters but 6 bytes: the stored length must be the byte count.
        assert_eq!(&bytes[12..14], &6u16.to_le_bytes());
        let q = Pose::parse(&bytes).unwrap();
        assert_eq!(q, p);
        assert_eq!(q.to_bytes().unwrap(), bytes);
        assert_eq!(q.missing_ratio(), 0.25);
    }

    #[test]
    fn every_truncation_is_an_error() {
        let bytes = tiny().to_bytes().unwrap();
        for n in 0..bytes.len() {
            assert!(Pose::parse(&bytes[..n]).is_err(), "length {n}");
        }
    }

    /// A header of `components` components of `points` one-letter points each, format `format`.
    fn crafted_header(version: f32, components: usize, points: u16, format: &str) -> Vec<u8> {
        let mut b = version.to_le_bytes().to_vec();
        for v in [640u16, 480, 1, components as u16] {
            b.extend_from_slice(&v.to_le_bytes());
        }
        for c in 0..components {
            put_str(&mut b, &format!("C{c}")).unwrap();
            put_str(&mut b, format).unwrap();
            for v in [points, 0, 0] {
                b.extend_from_slice(&v.to_le_bytes());
            }
            for _ in 0..points {
                put_str(&mut b, "p").unwrap();
            }
        }
        b
    }

    #[test]
    fn a_v0_0_file_of_empty_frames_cannot_reserve_a_gigabyte() {
        // 65,535 frames without people are 131 KB on disk and 65,535 × 1,334 × 3 floats (1.05 GB)
        // in memory: the limit on decoded values refuses it before anything is reserved.
        let mut b = crafted_header(0.0, 1, 1334, "XYZC");
        b.extend_from_slice(&25u16.to_le_bytes());
        b.extend_from_slice(&u16::MAX.to_le_bytes());
        b.extend(std::iter::repeat_n(0u8, 2 * usize::from(u16::MAX)));
        assert!(b.len() < 140_000);
        let e = format!("{:#}", Pose::parse(&b).unwrap_err());
        assert!(e.contains(&format!("limit of {MAX_VALUES} values")), "{e}");
        // A frame count the bytes cannot hold is refused as well.
        let mut b = crafted_header(0.0, 1, 2, "XYZC");
        b.extend_from_slice(&25u16.to_le_bytes());
        b.extend_from_slice(&1000u16.to_le_bytes());
        let e = format!("{:#}", Pose::parse(&b).unwrap_err());
        assert!(e.contains("declares 1000 frames"), "{e}");
    }

    #[test]
    fn a_small_v0_0_file_cannot_expand_past_its_bound() {
        // 5,950 frames without people in 11.9 KB, 576 points: 13.7 M values (1,152 a byte),
        // inside MAX_VALUES but past the expansion bound.
        let frames = 5950u16;
        let mut b = crafted_header(0.0, 1, 576, "XYZC");
        b.extend_from_slice(&25u16.to_le_bytes());
        b.extend_from_slice(&frames.to_le_bytes());
        b.extend(std::iter::repeat_n(0u8, 2 * usize::from(frames)));
        assert!(576 * 4 * usize::from(frames) < MAX_VALUES);
        let e = format!("{:#}", Pose::parse(&b).unwrap_err());
        assert!(e.contains("per byte"), "{e}");
        // A few empty frames among real ones stay readable.
        let mut b = crafted_header(0.0, 1, 576, "XYZC");
        b.extend_from_slice(&25u16.to_le_bytes());
        b.extend_from_slice(&3u16.to_le_bytes());
        b.extend_from_slice(&0u16.to_le_bytes());
        for _ in 0..2 {
            b.extend_from_slice(&1u16.to_le_bytes());
            b.extend_from_slice(&0i16.to_le_bytes());
            b.extend(std::iter::repeat_n(0u8, 576 * 4 * 4));
        }
        let p = Pose::parse(&b).unwrap();
        assert_eq!(p.frames, 3);
    }

    #[test]
    fn a_v0_2_body_whose_size_wraps_to_zero_is_refused() {
        // 2^31 frames × 2^15 people × 2^18 points × 4 dims is 2^64 + 2^66: it wrapped to 0 and the
        // file parsed as 2,147,483,648 frames of nothing.
        let mut b = crafted_header(0.2, 8, 1 << 15, "XYZWC");
        b.extend_from_slice(&25f32.to_le_bytes());
        b.extend_from_slice(&(1u32 << 31).to_le_bytes());
        b.extend_from_slice(&(1u16 << 15).to_le_bytes());
        let e = format!("{:#}", Pose::parse(&b).unwrap_err());
        assert!(e.contains(&format!("limit of {MAX_POINTS}")), "{e}");
        // Within the point limit, the frame count is checked against its own limit.
        let mut b = crafted_header(0.2, 1, 50, "XYZC");
        b.extend_from_slice(&25f32.to_le_bytes());
        b.extend_from_slice(&(1u32 << 31).to_le_bytes());
        b.extend_from_slice(&1u16.to_le_bytes());
        let e = format!("{:#}", Pose::parse(&b).unwrap_err());
        assert!(
            e.contains(&format!(
                "2147483648 frames exceed the limit of {MAX_FRAMES}"
            )),
            "{e}"
        );
        // Counts within every limit but beyond the bytes left are a truncation.
        let mut b = crafted_header(0.2, 1, 50, "XYZC");
        b.extend_from_slice(&25f32.to_le_bytes());
        b.extend_from_slice(&1000u32.to_le_bytes());
        b.extend_from_slice(&2u16.to_le_bytes());
        let e = format!("{:#}", Pose::parse(&b).unwrap_err());
        assert!(e.contains("truncated"), "{e}");
    }

    #[test]
    fn header_counts_are_checked_against_limits_and_bytes() {
        let b = crafted_header(0.2, 1, 10, "XYZXYZXYZXYZC");
        let e = format!("{:#}", Pose::parse(&b).unwrap_err());
        assert!(
            e.contains(&format!("limit of {MAX_DIMS} dimensions")),
            "{e}"
        );
        let mut b = crafted_header(0.2, 0, 0, "XYZC");
        b[10..12].copy_from_slice(&u16::MAX.to_le_bytes());
        let e = format!("{:#}", Pose::parse(&b).unwrap_err());
        assert!(e.contains(&format!("limit of {MAX_COMPONENTS}")), "{e}");
        let mut b = crafted_header(0.2, 1, 3, "XYZC");
        let at = b.len() - 3 * 3 - 6;
        b[at..at + 2].copy_from_slice(&4000u16.to_le_bytes());
        let e = format!("{:#}", Pose::parse(&b).unwrap_err());
        assert!(e.contains("declares 4000 points"), "{e}");
    }

    #[test]
    fn unknown_version_is_rejected() {
        let mut bytes = tiny().to_bytes().unwrap();
        bytes[..4].copy_from_slice(&0.3f32.to_le_bytes());
        let e = Pose::parse(&bytes).unwrap_err().to_string();
        assert!(e.contains("unsupported .pose version"), "{e}");
    }
}
