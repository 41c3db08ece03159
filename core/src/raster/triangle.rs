//! Triangle meshes: projection, culling, edge-function scan with the top-left rule, z-buffer and
//! Lambert shading (flat from the face normal, or smooth from per-vertex normals).

use super::target::{P565, P888, Pixels};
use super::{Camera, Color, Error, GUARD_PX, SUBPIXEL_BITS, Target};
use stgt_weights::avatar::TRIANGLE_BYTES;

/// A vertex after projection: 28.4 fixed-point pixel position, depth in `0..=65534`, Lambert shade
/// in `0..=255` (used only with vertex normals). `valid` is false for non-finite or out-of-band input.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct ScreenVertex {
    /// x in 1/16 pixel.
    pub x: i32,
    /// y in 1/16 pixel, down.
    pub y: i32,
    /// Depth, 0 nearest.
    pub depth: f32,
    /// Shade level.
    pub shade: f32,
    /// Whether the vertex may be used.
    pub valid: bool,
}

/// Which triangles to drop before scanning.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Cull {
    /// Drop triangles facing away from the camera (clockwise as seen; meshes wind front faces
    /// counter-clockwise, as OBJ and the MakeHuman mesh do).
    Back,
    /// Draw both sides; back faces are shaded with their normal flipped towards the viewer.
    None,
}

/// Surface colour and lighting: `colour · clamp(ambient + diffuse · max(0, n·l), 0, 1)`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Shading {
    /// Base colour (RGB888).
    pub color: [u8; 3],
    /// Direction towards the light, world space (normalised here; zero means +z, the viewer).
    pub light: [f32; 3],
    /// Ambient term.
    pub ambient: f32,
    /// Diffuse (Lambert) term.
    pub diffuse: f32,
    /// Face culling.
    pub cull: Cull,
}

/// What one [`draw_mesh`] call did, for tests and budgets.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct DrawStats {
    /// Triangles scanned (possibly covering no pixel centre).
    pub drawn: usize,
    /// Triangles dropped as back faces.
    pub culled: usize,
    /// Triangles dropped as degenerate, non-finite or outside the guard band.
    pub skipped: usize,
    /// Pixels that passed the depth test and were written.
    pub pixels: usize,
}

impl DrawStats {
    /// Both counts together (two bands of one image, two meshes).
    pub fn plus(&self, other: &DrawStats) -> DrawStats {
        DrawStats {
            drawn: self.drawn + other.drawn,
            culled: self.culled + other.culled,
            skipped: self.skipped + other.skipped,
            pixels: self.pixels + other.pixels,
        }
    }
}

const ONE: i64 = 1 << SUBPIXEL_BITS;
const HALF: i64 = ONE / 2;
const FIXED: f32 = ONE as f32;

/// Draws `triangles` (indices into `positions`) into `target`.
///
/// `normals`, if given, must have one entry per position and switches to smooth shading (the shade
/// is computed per vertex and interpolated); without them each triangle is shaded flat from its
/// world-space face normal. `scratch` holds the projected vertices and needs `positions.len()`
/// entries. Errors ([`Error::LengthMismatch`], [`Error::CapacityExceeded`],
/// [`Error::VertexOutOfRange`]) are returned before anything is drawn.
pub fn draw_mesh(
    target: &mut Target<'_>,
    camera: &Camera,
    positions: &[[f32; 3]],
    normals: Option<&[[f32; 3]]>,
    triangles: &[[u16; 3]],
    shading: &Shading,
    scratch: &mut [ScreenVertex],
) -> Result<DrawStats, Error> {
    draw_mesh_painted(
        target, camera, positions, normals, None, triangles, shading, scratch,
    )
}

/// [`draw_mesh`] with an optional surface colour per vertex (`colors`, one `[r, g, b]` per
/// position), interpolated across each triangle and lit like [`Shading::color`], which it
/// replaces; `None` paints `shading.color` everywhere. A `colors` slice of the wrong length is
/// [`Error::LengthMismatch`] before anything is drawn.
#[allow(clippy::too_many_arguments)]
pub fn draw_mesh_painted(
    target: &mut Target<'_>,
    camera: &Camera,
    positions: &[[f32; 3]],
    normals: Option<&[[f32; 3]]>,
    colors: Option<&[[u8; 3]]>,
    triangles: &[[u16; 3]],
    shading: &Shading,
    scratch: &mut [ScreenVertex],
) -> Result<DrawStats, Error> {
    check_vertices(positions.len(), colors, triangles)?;
    project_vertices(camera, positions, normals, shading, scratch)?;
    Ok(raster_triangles(
        target,
        positions,
        normals.is_some(),
        colors,
        triangles,
        shading,
        scratch,
        None,
    ))
}

/// A triangle index list as the rasterizer reads it: in memory (`[[u16; 3]]`) or in place in an
/// avatar file (`[[u8; 6]]`, three little-endian `u16` each, any alignment).
pub trait Triangles {
    /// Number of triangles.
    fn count(&self) -> usize;
    /// Triangle `i`, or `None` past the end.
    fn at(&self, i: usize) -> Option<[u16; 3]>;
    /// The triangles, in drawing order.
    fn each(&self) -> impl Iterator<Item = [u16; 3]> + '_ {
        (0..self.count()).filter_map(|i| self.at(i))
    }
}

impl Triangles for [[u16; 3]] {
    #[inline(always)]
    fn count(&self) -> usize {
        self.len()
    }
    #[inline(always)]
    fn at(&self, i: usize) -> Option<[u16; 3]> {
        self.get(i).copied()
    }
}

impl Triangles for [[u8; TRIANGLE_BYTES]] {
    #[inline(always)]
    fn count(&self) -> usize {
        self.len()
    }
    #[inline(always)]
    fn at(&self, i: usize) -> Option<[u16; 3]> {
        self.get(i).map(|&[a0, a1, b0, b1, c0, c1]| {
            [
                u16::from_le_bytes([a0, a1]),
                u16::from_le_bytes([b0, b1]),
                u16::from_le_bytes([c0, c1]),
            ]
        })
    }
}

/// Triangles per chunk of a banded draw's row index ([`chunk_rows`]): a band walks only the
/// chunks whose rows meet it, so the four of five bands a triangle misses cost a compare per
/// chunk instead of one per triangle.
pub const CHUNK_TRIANGLES: usize = 16;

/// Entries of a row index for `triangles` triangles: one per [`CHUNK_TRIANGLES`].
pub const fn chunk_count(triangles: usize) -> usize {
    triangles.div_ceil(CHUNK_TRIANGLES)
}

/// The row index of a banded draw, once per frame after [`project_vertices`]: for each chunk of
/// [`CHUNK_TRIANGLES`] triangles, the image rows `[first, last]` its triangles can touch or be
/// counted in (the first pixel-centre row of each, and the last; a triangle with an invalid or
/// missing vertex counts as row −1, which the top band holds). Rows outside the image belong to
/// the top and bottom bands.
///
/// Errors: [`Error::CapacityExceeded`] for an `out` shorter than [`chunk_count`].
pub fn chunk_rows<T: Triangles + ?Sized>(
    triangles: &T,
    scratch: &[ScreenVertex],
    out: &mut [[i16; 2]],
) -> Result<(), Error> {
    let n = triangles.count();
    let chunks = chunk_count(n);
    let max = out.len();
    let out = out.get_mut(..chunks).ok_or(Error::CapacityExceeded {
        needed: chunks,
        max,
    })?;
    for (k, o) in out.iter_mut().enumerate() {
        let (mut first, mut last) = (i64::MAX, i64::MIN);
        let end = (k * CHUNK_TRIANGLES + CHUNK_TRIANGLES).min(n);
        for i in k * CHUNK_TRIANGLES..end {
            let vertices = triangles.at(i).and_then(|t| {
                let get = |v: u16| scratch.get(usize::from(v)).filter(|s| s.valid);
                Some([get(t[0])?, get(t[1])?, get(t[2])?])
            });
            let (top, bottom) = match vertices {
                Some([a, b, c]) => {
                    let top = first_centre(a.y.min(b.y).min(c.y));
                    (top, top.max(last_centre(a.y.max(b.y).max(c.y))))
                }
                None => (-1, -1),
            };
            first = first.min(top);
            last = last.max(bottom);
        }
        // Rows of valid vertices are within the guard band (±2¹³ px), so they fit i16.
        let row = |r: i64| r.clamp(i64::from(i16::MIN), i64::from(i16::MAX)) as i16;
        *o = [row(first), row(last)];
    }
    Ok(())
}

/// Checks `colors` (one per vertex) and every triangle index against `n` vertices.
pub fn check_vertices<T: Triangles + ?Sized>(
    n: usize,
    colors: Option<&[[u8; 3]]>,
    triangles: &T,
) -> Result<(), Error> {
    if let Some(len) = colors.map(<[_]>::len)
        && len != n
    {
        return Err(Error::LengthMismatch {
            expected: n,
            actual: len,
        });
    }
    if let Some(vertex) = triangles.each().flatten().find(|&i| usize::from(i) >= n) {
        return Err(Error::VertexOutOfRange {
            vertex: usize::from(vertex),
            vertices: n,
        });
    }
    Ok(())
}

/// The lighting of [`Shading`]: the light direction normalised once.
struct Lambert {
    light: [f32; 3],
    ambient: f32,
    diffuse: f32,
}

impl Lambert {
    fn new(shading: &Shading) -> Self {
        let l = unit(shading.light);
        Lambert {
            light: if l == [0.0; 3] { [0.0, 0.0, 1.0] } else { l },
            ambient: shading.ambient,
            diffuse: shading.diffuse,
        }
    }

    /// Shade level `0..=255` of a unit normal.
    #[inline(always)]
    fn shade(&self, nrm: [f32; 3]) -> f32 {
        let l = self.light;
        let d = crate::math::max(nrm[0] * l[0] + nrm[1] * l[1] + nrm[2] * l[2], 0.0);
        // `max` already maps a NaN dot product to 0; a NaN ambient or diffuse term would still
        // reach `clamp`, which passes NaN through, so it is mapped to black here.
        let i = self.ambient + self.diffuse * d;
        if i.is_nan() {
            0.0
        } else {
            255.0 * i.clamp(0.0, 1.0)
        }
    }
}

/// The first half of [`draw_mesh_painted`]: projects every vertex into `scratch` (with its smooth
/// shade when `normals` are given). Once per frame, however many bands the frame is drawn in.
///
/// Errors: [`Error::LengthMismatch`] for `normals` of another length than `positions`,
/// [`Error::CapacityExceeded`] for a `scratch` shorter than it; nothing is written then.
pub fn project_vertices(
    camera: &Camera,
    positions: &[[f32; 3]],
    normals: Option<&[[f32; 3]]>,
    shading: &Shading,
    scratch: &mut [ScreenVertex],
) -> Result<(), Error> {
    let n = positions.len();
    if let Some(len) = normals.map(<[_]>::len)
        && len != n
    {
        return Err(Error::LengthMismatch {
            expected: n,
            actual: len,
        });
    }
    if scratch.len() < n {
        return Err(Error::CapacityExceeded {
            needed: n,
            max: scratch.len(),
        });
    }
    let lambert = Lambert::new(shading);
    match normals {
        Some(nr) => {
            for ((p, nrm), s) in positions.iter().zip(nr).zip(scratch.iter_mut()) {
                *s = project(camera, p, lambert.shade(*nrm));
            }
        }
        None => {
            for (p, s) in positions.iter().zip(scratch.iter_mut()) {
                *s = project(camera, p, 0.0);
            }
        }
    }
    Ok(())
}

/// The second half of [`draw_mesh_painted`]: scans `triangles` of the projected `scratch` into
/// the rows `target` holds (a whole image, or one band of it: the same pixels either way), smooth
/// shaded when the projection had normals (`smooth`), flat from `positions` otherwise. Indices
/// past `scratch` or `colors` are skipped (check them once with [`check_vertices`]). Counts each
/// triangle in the band holding its top row, so the bands' [`DrawStats`] add up to the whole
/// image's. `chunk_rows` ([`chunk_rows`] of this frame) lets a band skip the chunks that miss it;
/// without it a band tests every triangle, with the same result.
#[allow(clippy::too_many_arguments)]
pub fn raster_triangles<T: Triangles + ?Sized>(
    target: &mut Target<'_>,
    positions: &[[f32; 3]],
    smooth: bool,
    colors: Option<&[[u8; 3]]>,
    triangles: &T,
    shading: &Shading,
    scratch: &[ScreenVertex],
    chunk_rows: Option<&[[i16; 2]]>,
) -> DrawStats {
    let lambert = Lambert::new(shading);
    let ctx = Ctx {
        width: target.width,
        height: target.height,
        top: target.top,
        bottom: (target.top + target.rows).saturating_sub(1),
        positions,
        scratch,
        triangles,
        shading,
        colors,
        smooth,
        lambert: &lambert,
        chunk_rows,
    };
    if target.rows == 0 {
        return DrawStats::default();
    }
    let depth = &mut *target.depth;
    match &mut target.color {
        Color::Rgb565(c) => ctx.run(&mut P565(c), depth),
        Color::Rgb888(c) => ctx.run(&mut P888(c), depth),
    }
}

/// One vertex on screen: 28.4 position, depth, its shade; invalid (and zero) outside the guard
/// band or for a non-finite input.
#[inline(always)]
fn project(camera: &Camera, p: &[f32; 3], shade: f32) -> ScreenVertex {
    let ([sx, sy], depth) = camera.project(*p);
    // `<=` is false for NaN, so one test rejects NaN, ±∞ and out-of-band.
    let inside = |v: f32| v.abs() <= GUARD_PX;
    let valid = inside(sx) && inside(sy) && depth.is_finite();
    ScreenVertex {
        x: if valid { to_fixed(sx) } else { 0 },
        y: if valid { to_fixed(sy) } else { 0 },
        depth,
        shade,
        valid,
    }
}

struct Ctx<'c, T: Triangles + ?Sized> {
    width: usize,
    /// Rows of the image.
    height: usize,
    /// Image rows held by the buffers: `top..=bottom`.
    top: usize,
    bottom: usize,
    positions: &'c [[f32; 3]],
    scratch: &'c [ScreenVertex],
    triangles: &'c T,
    shading: &'c Shading,
    colors: Option<&'c [[u8; 3]]>,
    smooth: bool,
    lambert: &'c Lambert,
    chunk_rows: Option<&'c [[i16; 2]]>,
}

impl<T: Triangles + ?Sized> Ctx<'_, T> {
    fn run<P: Pixels>(&self, px: &mut P, depth: &mut [u16]) -> DrawStats {
        // Shade level → packed colour, so the inner loop does one table load per pixel.
        let mut lut = [0u32; 256];
        for (i, e) in lut.iter_mut().enumerate() {
            let scale = |c: u8| ((u32::from(c) * i as u32 + 127) / 255) as u8;
            let [r, g, b] = self.shading.color;
            *e = P::pack([scale(r), scale(g), scale(b)]);
        }
        let rows = BandRows::new(self.top, self.bottom, self.height);
        let mut stats = DrawStats::default();
        let n = self.triangles.count();
        // A whole image, or a band without a row index, is one chunk of every triangle.
        let (chunk, index) = match (&rows, self.chunk_rows) {
            (BandRows::Band(_), Some(index)) => (CHUNK_TRIANGLES, index),
            _ => (n.max(1), &[][..]),
        };
        for (k, start) in (0..n).step_by(chunk).enumerate() {
            if let (BandRows::Band(band), Some(&[first, last])) = (&rows, index.get(k))
                && !band.visits(first, last)
            {
                continue;
            }
            self.chunk(
                start..(start + chunk).min(n),
                &rows,
                &lut,
                px,
                depth,
                &mut stats,
            );
        }
        stats
    }

    /// The triangles `range` of a pass over `rows`, counted into `stats`.
    #[inline(always)]
    fn chunk<P: Pixels>(
        &self,
        range: core::ops::Range<usize>,
        rows: &BandRows,
        lut: &[u32; 256],
        px: &mut P,
        depth: &mut [u16],
        stats: &mut DrawStats,
    ) {
        for i in range {
            let Some(t) = self.triangles.at(i) else {
                continue;
            };
            let get = |i: u16| self.scratch.get(usize::from(i));
            let (Some(a), Some(b), Some(c)) = (get(t[0]), get(t[1]), get(t[2])) else {
                stats.skipped += usize::from(self.top == 0);
                continue;
            };
            if !(a.valid && b.valid && c.valid) {
                // Counted by the top band.
                stats.skipped += usize::from(self.top == 0);
                continue;
            }
            let home = match rows {
                BandRows::Whole => true,
                BandRows::Band(band) => {
                    let min_y = a.y.min(b.y).min(c.y);
                    let home = band.holds_top(min_y);
                    if !home && !band.meets(min_y, a.y.max(b.y).max(c.y)) {
                        continue;
                    }
                    home
                }
            };
            let (a, b, c) = (*a, *b, *c);
            let count = usize::from(home);
            let area = edge([a.x, a.y], [b.x, b.y], [c.x, c.y]);
            // Front faces are counter-clockwise in the world (y up), hence negative area in screen
            // coordinates (y down); the scan wants positive area, so front faces swap b and c.
            let (v, area, back) = if area < 0 {
                ([a, c, b], -area, false)
            } else if area > 0 {
                if self.shading.cull == Cull::Back {
                    stats.culled += count;
                    continue;
                }
                ([a, b, c], area, true)
            } else {
                stats.skipped += count;
                continue;
            };
            stats.drawn += count;
            // Most triangles of an avatar at signage size cover no pixel centre: they were drawn,
            // without setting up their colours and gradients.
            let Some(bbox) = pixel_box(
                [[a.x, a.y], [b.x, b.y], [c.x, c.y]],
                self.width,
                self.top,
                self.bottom,
            ) else {
                continue;
            };
            // The vertex colours in the scan's vertex order (front faces swapped b and c).
            let paint = self.colors.map(|cs| {
                let rgb = |i: u16| {
                    cs.get(usize::from(i))
                        .copied()
                        .unwrap_or([0; 3])
                        .map(f32::from)
                };
                let [ca, cb, cc] = [rgb(t[0]), rgb(t[1]), rgb(t[2])];
                if back { [ca, cb, cc] } else { [ca, cc, cb] }
            });
            let flat = if self.smooth {
                0.0
            } else {
                let p = |i: u16| {
                    self.positions
                        .get(usize::from(i))
                        .copied()
                        .unwrap_or([0.0; 3])
                };
                let nrm = unit(cross(sub(p(t[1]), p(t[0])), sub(p(t[2]), p(t[0]))));
                let nrm = if back { nrm.map(|x| -x) } else { nrm };
                self.lambert.shade(nrm)
            };
            // `1 / area` as f32: through i32 where it fits, the same rounded value without the
            // 64-bit conversion a 32-bit core calls a routine for.
            let area_f = i32::try_from(area).map_or(area as f32, |a| a as f32);
            let tri = Tri {
                v,
                inv: 1.0 / area_f,
                bbox,
                flat,
                top: self.top,
            };
            stats.pixels += match (self.smooth, paint) {
                (true, None) => scan::<P, true>(&tri, lut, self.width, px, depth),
                (false, None) => scan::<P, false>(&tri, lut, self.width, px, depth),
                (smooth, Some(c)) => scan_painted::<P>(&tri, smooth, c, self.width, px, depth),
            };
        }
    }
}

/// The rows a raster pass covers: the whole image, or a band of it.
enum BandRows {
    Whole,
    Band(Band),
}

/// A band's rows as 28.4 thresholds on vertex y, so that the per-triangle band tests are i32
/// compares: pixel row `r` has its centre at `16·r + 8`.
struct Band {
    /// A triangle whose top row is in the band has its least y above this (`None`: the band is
    /// the image's top, which also holds the rows above the image).
    above: Option<i32>,
    /// … and at or below this (`None`: the band is the image's bottom, which also holds the rows
    /// below it).
    below: Option<i32>,
    /// The band's first and last pixel centres.
    first: i32,
    last: i32,
    /// The band's first and last image rows.
    top: i16,
    bottom: i16,
}

impl BandRows {
    fn new(top: usize, bottom: usize, height: usize) -> BandRows {
        if top == 0 && bottom + 1 >= height {
            return BandRows::Whole;
        }
        // Rows are below MAX_DIM = 2048, so every threshold fits i32 easily.
        let centre = |r: usize| (r as i32) * ONE as i32 + HALF as i32;
        BandRows::Band(Band {
            above: (top > 0).then(|| centre(top) - ONE as i32),
            below: (bottom + 1 < height).then(|| centre(bottom)),
            first: centre(top),
            last: centre(bottom),
            top: top as i16,
            bottom: bottom as i16,
        })
    }
}

impl Band {
    /// Whether a triangle with least y `min_y` has its top row (the first pixel centre at or
    /// below `min_y`, clamped to the image) in this band: `⌈(min_y − 8) / 16⌉` in `top..=bottom`.
    #[inline(always)]
    fn holds_top(&self, min_y: i32) -> bool {
        self.above.is_none_or(|t| min_y > t) && self.below.is_none_or(|b| min_y <= b)
    }

    /// Whether a chunk of [`chunk_rows`] `[first, last]` has a triangle to scan or count here:
    /// rows meeting the band's, or rows above (below) the image when the band is its top
    /// (bottom).
    #[inline(always)]
    fn visits(&self, first: i16, last: i16) -> bool {
        (self.below.is_none() || first <= self.bottom) && (self.above.is_none() || last >= self.top)
    }

    /// Whether pixel centres of the band lie between `min_y` and `max_y`.
    #[inline(always)]
    fn meets(&self, min_y: i32, max_y: i32) -> bool {
        min_y <= self.last && max_y >= self.first
    }
}

/// Edge function of `a → b` at `p`, in 1/256 pixel²: positive when `p` is on the right of `a → b`
/// as seen on a y-down screen. Bounded by 2³⁷ in the guard band (module docs).
#[inline(always)]
fn edge(a: [i32; 2], b: [i32; 2], p: [i32; 2]) -> i64 {
    let (ax, ay) = (i64::from(a[0]), i64::from(a[1]));
    (i64::from(b[0]) - ax) * (i64::from(p[1]) - ay)
        - (i64::from(b[1]) - ay) * (i64::from(p[0]) - ax)
}

/// The integer type of the edge values: i64 in general (up to 2³⁷ in the guard band), i32 for a
/// triangle small enough that every value fits (most of an avatar's), which a 32-bit core adds and
/// multiplies in one instruction instead of a pair. Both give the same integers, so the same pixels.
trait EdgeInt:
    Copy
    + PartialOrd
    + core::ops::Add<Output = Self>
    + core::ops::Sub<Output = Self>
    + core::ops::Mul<Output = Self>
    + core::ops::Neg<Output = Self>
    + core::ops::BitOr<Output = Self>
{
    const ZERO: Self;
    /// Exact: the callers pass values that fit.
    fn of(v: i64) -> Self;
    /// Rounded to nearest like every integer-to-float conversion here.
    fn to_f32(self) -> f32;
}

impl EdgeInt for i64 {
    const ZERO: Self = 0;
    #[inline(always)]
    fn of(v: i64) -> Self {
        v
    }
    #[inline(always)]
    #[allow(clippy::cast_precision_loss)]
    fn to_f32(self) -> f32 {
        self as f32
    }
}

impl EdgeInt for i32 {
    const ZERO: Self = 0;
    #[inline(always)]
    #[allow(clippy::cast_possible_truncation)]
    fn of(v: i64) -> Self {
        v as i32
    }
    #[inline(always)]
    #[allow(clippy::cast_precision_loss)]
    fn to_f32(self) -> f32 {
        self as f32
    }
}

/// Triangles whose vertices span less than this in x and in y (fixed-point units: 256 pixels) scan
/// with i32 edge values: every value at a pixel centre of their box is at most
/// `2 · 2¹² · (2¹² + ONE) < 2²⁶` in magnitude.
const SMALL_SPAN: i64 = 1 << 12;

/// The pixel-centre box of a triangle clipped to the framebuffer, `None` when no centre lies in
/// it, and whether the triangle is small enough for i32 edge values ([`SMALL_SPAN`]).
#[derive(Clone, Copy)]
struct PixelBox {
    x0: usize,
    x1: usize,
    y0: usize,
    y1: usize,
    small: bool,
}

/// The first pixel row or column whose centre is at or after the 28.4 coordinate `m`: pixel `i`
/// has its centre at `16·i + 8`, so this is `ceil((m − 8) / 16)` (`>>` floors negative values too).
#[inline(always)]
fn first_centre(m: i32) -> i64 {
    (i64::from(m) - HALF + ONE - 1) >> SUBPIXEL_BITS
}

/// The last pixel row or column whose centre is at or before `m`: `floor((m − 8) / 16)`.
#[inline(always)]
fn last_centre(m: i32) -> i64 {
    (i64::from(m) - HALF) >> SUBPIXEL_BITS
}

/// [`PixelBox`] of `v` in the image rows `top..=bottom` of a `width`-pixel-wide target.
fn pixel_box(v: [[i32; 2]; 3], width: usize, top: usize, bottom: usize) -> Option<PixelBox> {
    let xs = v.map(|p| p[0]);
    let ys = v.map(|p| p[1]);
    let lo = |c: [i32; 3]| c[0].min(c[1]).min(c[2]);
    let hi = |c: [i32; 3]| c[0].max(c[1]).max(c[2]);
    let x0 = first_centre(lo(xs)).max(0);
    let y0 = first_centre(lo(ys)).max(top as i64);
    let x1 = last_centre(hi(xs)).min(width as i64 - 1);
    let y1 = last_centre(hi(ys)).min(bottom as i64);
    if x0 > x1 || y0 > y1 {
        return None;
    }
    let span = |c: [i32; 3]| i64::from(hi(c)) - i64::from(lo(c));
    Some(PixelBox {
        x0: x0 as usize,
        x1: x1 as usize,
        y0: y0 as usize,
        y1: y1 as usize,
        small: span(xs) < SMALL_SPAN && span(ys) < SMALL_SPAN,
    })
}

/// Edge values at the first pixel centre of the box, per-pixel steps and fill-rule biases of a
/// positive-area triangle.
struct Setup<E> {
    row: [E; 3],
    step_x: [E; 3],
    step_y: [E; 3],
    bias: [E; 3],
}

impl<E: EdgeInt> Setup<E> {
    /// The unbiased edge values of vertices 1 and 2 at a pixel with biased values `e`, as f32.
    #[inline(always)]
    fn weights(&self, e: &[E; 3]) -> (f32, f32) {
        (
            (e[1] - self.bias[1]).to_f32(),
            (e[2] - self.bias[2]).to_f32(),
        )
    }
}

fn setup<E: EdgeInt>(v: [[i32; 2]; 3], b: &PixelBox) -> Setup<E> {
    let p = [b.x0 as i64 * ONE + HALF, b.y0 as i64 * ONE + HALF];
    let p = p.map(E::of);
    let [v0, v1, v2] = v.map(|q| [E::of(i64::from(q[0])), E::of(i64::from(q[1]))]);
    // Edge k is opposite vertex k, so its value is vertex k's barycentric weight × area.
    let e = [
        edge_setup(v1, v2, p),
        edge_setup(v2, v0, p),
        edge_setup(v0, v1, p),
    ];
    Setup {
        row: e.map(|e| e.0),
        step_x: e.map(|e| e.1),
        step_y: e.map(|e| e.2),
        bias: e.map(|e| e.3),
    }
}

/// Biased value at the first sample `p`, x step, y step and bias of the edge `a → b`.
#[inline(always)]
fn edge_setup<E: EdgeInt>(a: [E; 2], b: [E; 2], p: [E; 2]) -> (E, E, E, E) {
    let (dx, dy) = (b[0] - a[0], b[1] - a[1]);
    // Top edge: horizontal with the interior below (dx > 0); left edge: interior to its right
    // (dy < 0). Only those own the samples lying exactly on them.
    let top_left = dy < E::ZERO || (dy == E::ZERO && dx > E::ZERO);
    let bias = if top_left { E::ZERO } else { E::of(-1) };
    let one = E::of(ONE);
    (
        dx * (p[1] - a[1]) - dy * (p[0] - a[0]) + bias,
        -dy * one,
        dx * one,
        bias,
    )
}

/// Calls `f(x, y, w1, w2)` for every pixel whose centre the top-left rule puts inside the
/// positive-area triangle `v`, with the unbiased edge values of vertices 1 and 2 (as f32).
#[cfg(test)]
fn for_each_pixel(
    v: [[i32; 2]; 3],
    width: usize,
    height: usize,
    f: impl FnMut(usize, usize, f32, f32),
) {
    if let Some(b) = pixel_box(v, width, 0, height - 1) {
        scan_in(v, &b, f);
    }
}

/// [`for_each_pixel`] over a known box of `v`.
#[inline(always)]
fn scan_in(v: [[i32; 2]; 3], b: &PixelBox, f: impl FnMut(usize, usize, f32, f32)) {
    if b.small {
        scan_spans(&setup::<i32>(v, b), b, f);
    } else {
        scan_box::<i64>(&setup(v, b), b, f);
    }
}

/// [`scan_box`] for i32 edge values (small triangles) by row spans: per row, the pixels where all three edge values
/// are non-negative form one run `lo..=hi` of the box, found by one division per edge, so the
/// pixels outside the triangle cost nothing. The same pixels as the per-pixel test: edge `k` at
/// box column `j` is `v + j·s`, non-negative from `j = ⌈−v/s⌉` on when `s > 0`, up to
/// `j = ⌊v/−s⌋` when `s < 0`, and everywhere or nowhere when `s = 0`.
#[inline(always)]
fn scan_spans(s: &Setup<i32>, b: &PixelBox, mut f: impl FnMut(usize, usize, f32, f32)) {
    #[allow(clippy::cast_possible_truncation, clippy::cast_possible_wrap)] // a box is < 2^12 wide
    let last = (b.x1 - b.x0) as i32;
    let mut row = s.row;
    for y in b.y0..=b.y1 {
        let (mut lo, mut hi) = (0i32, last);
        for (&v, &st) in row.iter().zip(&s.step_x) {
            if st > 0 {
                if v < 0 {
                    lo = lo.max((st - 1 - v) / st);
                }
            } else if v < 0 {
                hi = -1;
            } else if st < 0 {
                hi = hi.min(v / -st);
            }
        }
        if lo <= hi {
            let mut e = add3(row, s.step_x.map(|st| lo * st));
            #[allow(clippy::cast_sign_loss)] // 0 ≤ lo ≤ hi ≤ last
            for x in b.x0 + lo as usize..=b.x0 + hi as usize {
                let (w1, w2) = s.weights(&e);
                f(x, y, w1, w2);
                e = add3(e, s.step_x);
            }
        }
        row = add3(row, s.step_y);
    }
}

/// `a + b`, per edge.
#[inline(always)]
fn add3<E: EdgeInt>(a: [E; 3], b: [E; 3]) -> [E; 3] {
    [a[0] + b[0], a[1] + b[1], a[2] + b[2]]
}

#[inline(always)]
fn scan_box<E: EdgeInt>(s: &Setup<E>, b: &PixelBox, mut f: impl FnMut(usize, usize, f32, f32)) {
    let mut row = s.row;
    for y in b.y0..=b.y1 {
        let mut e = row;
        for x in b.x0..=b.x1 {
            // All three non-negative ⇔ the OR has a clear sign bit.
            if (e[0] | e[1] | e[2]) >= E::ZERO {
                let (w1, w2) = s.weights(&e);
                f(x, y, w1, w2);
            }
            e = add3(e, s.step_x);
        }
        row = add3(row, s.step_y);
    }
}

/// `v as u8` (truncating, saturating, NaN → 0) through the 32-bit conversion, which Arm's
/// `VCVT.U32.F32` saturates by itself, and one integer limit: fewer instructions than the
/// narrow saturating cast's float compares, the same value for every input.
#[inline(always)]
#[allow(clippy::cast_possible_truncation, clippy::cast_sign_loss)]
fn sat_u8(v: f32) -> u8 {
    (v as u32).min(255) as u8
}

/// `v as u16` the same way as [`sat_u8`].
#[inline(always)]
#[allow(clippy::cast_possible_truncation, clippy::cast_sign_loss)]
fn sat_u16(v: f32) -> u16 {
    (v as u32).min(65_535) as u16
}

/// One positive-area triangle ready to scan: its vertices in scan order, the reciprocal of twice
/// its area in fixed-point units, its pixel box and its flat shade (used without vertex normals).
struct Tri {
    v: [ScreenVertex; 3],
    /// `1 / (twice the area)`.
    inv: f32,
    /// Its pixel-centre box, known non-empty.
    bbox: PixelBox,
    flat: f32,
    /// The image row at row 0 of the buffers.
    top: usize,
}

/// The depth-tested fill shared by every shading mode: for each pixel centre inside `tri`,
/// interpolate depth from the edge values, and where it is strictly nearer write `color(w1, w2)`
/// (the colour at the pixel's unbiased edge values of vertices 1 and 2, as f32). Returns the
/// pixels written.
#[inline(always)]
fn fill<P: Pixels>(
    tri: &Tri,
    width: usize,
    px: &mut P,
    depth: &mut [u16],
    color: impl Fn(f32, f32) -> u32,
) -> usize {
    let [a, b, c] = tri.v;
    let inv = tri.inv;
    let (dz1, dz2) = ((b.depth - a.depth) * inv, (c.depth - a.depth) * inv);
    let mut written = 0usize;
    scan_in(
        [[a.x, a.y], [b.x, b.y], [c.x, c.y]],
        &tri.bbox,
        |x, y, w1, w2| {
            let z = a.depth + w1 * dz1 + w2 * dz2;
            // `y ≥ top`: the box was clipped to the held rows.
            let i = (y - tri.top) * width + x;
            if let Some(d) = depth.get_mut(i) {
                // Saturating cast: rounding overshoot past 0 or 65534 cannot wrap.
                let zq = sat_u16(z);
                if zq < *d {
                    *d = zq;
                    px.put(i, color(w1, w2));
                    written += 1;
                }
            }
        },
    );
    written
}

/// One surface colour: the shade (flat, or interpolated with `SMOOTH`) picks a packed colour
/// from `lut`.
#[inline(always)]
fn scan<P: Pixels, const SMOOTH: bool>(
    tri: &Tri,
    lut: &[u32; 256],
    width: usize,
    px: &mut P,
    depth: &mut [u16],
) -> usize {
    let [a, b, c] = tri.v;
    let inv = tri.inv;
    let (ds1, ds2) = ((b.shade - a.shade) * inv, (c.shade - a.shade) * inv);
    let flat_color = lut.get(tri.flat as usize).copied().unwrap_or(0);
    fill(tri, width, px, depth, |w1, w2| {
        if SMOOTH {
            let s = a.shade + w1 * ds1 + w2 * ds2;
            lut.get(s as usize).copied().unwrap_or(0)
        } else {
            flat_color
        }
    })
}

/// A painted triangle: the colour is interpolated from the three vertex colours `paint` (scan
/// order) and scaled by the shade, per pixel, in a fixed order of f32 operations (so
/// bit-identical across runs and targets).
#[inline(always)]
fn scan_painted<P: Pixels>(
    tri: &Tri,
    smooth: bool,
    paint: [[f32; 3]; 3],
    width: usize,
    px: &mut P,
    depth: &mut [u16],
) -> usize {
    let [a, b, c] = tri.v;
    let inv = tri.inv;
    let (ds1, ds2) = if smooth {
        ((b.shade - a.shade) * inv, (c.shade - a.shade) * inv)
    } else {
        (0.0, 0.0)
    };
    let s0 = if smooth { a.shade } else { tri.flat };
    let [pa, pb, pc] = paint;
    let delta = |p: [f32; 3]| {
        let ([x, y, z], [ax, ay, az]) = (p, pa);
        [(x - ax) * inv, (y - ay) * inv, (z - az) * inv]
    };
    // Per channel: the colour at vertex a, and its steps along the edge values w1 and w2.
    let ([ar, ag, ab], [r1, g1, b1], [r2, g2, b2]) = (pa, delta(pb), delta(pc));
    let channels = [(ar, r1, r2), (ag, g1, g2), (ab, b1, b2)];
    fill(tri, width, px, depth, |w1, w2| {
        // Shade 0..=255 → 0..=1; `as u8` saturates, so overshoot cannot wrap.
        let s = (s0 + w1 * ds1 + w2 * ds2) * (1.0 / 255.0);
        P::pack(channels.map(|(c0, c1, c2)| sat_u8((c0 + w1 * c1 + w2 * c2) * s + 0.5)))
    })
}

/// Area-weighted vertex normals of a triangle mesh (rest normals for skinning), unit length or zero
/// for vertices on no finite, non-degenerate triangle. `out` needs `positions.len()` entries.
pub fn vertex_normals<T: Triangles + ?Sized>(
    positions: &[[f32; 3]],
    triangles: &T,
    out: &mut [[f32; 3]],
) -> Result<(), Error> {
    let n = positions.len();
    if out.len() < n {
        return Err(Error::CapacityExceeded {
            needed: n,
            max: out.len(),
        });
    }
    if let Some(vertex) = triangles.each().flatten().find(|&i| usize::from(i) >= n) {
        return Err(Error::VertexOutOfRange {
            vertex: usize::from(vertex),
            vertices: n,
        });
    }
    out.iter_mut().take(n).for_each(|o| *o = [0.0; 3]);
    for t in triangles.each() {
        let p = |i: u16| positions.get(usize::from(i)).copied().unwrap_or([0.0; 3]);
        // The unnormalised cross product is twice the area times the unit normal: area weighting.
        let fnrm = cross(sub(p(t[1]), p(t[0])), sub(p(t[2]), p(t[0])));
        if !fnrm.iter().all(|v| v.is_finite()) {
            continue;
        }
        for i in t {
            if let Some(o) = out.get_mut(usize::from(i)) {
                *o = [o[0] + fnrm[0], o[1] + fnrm[1], o[2] + fnrm[2]];
            }
        }
    }
    out.iter_mut().take(n).for_each(|o| *o = unit(*o));
    Ok(())
}

/// Pixels → 28.4, rounding half away from zero. In the guard band |v·16| ≤ 2¹⁷, so the
/// truncating cast of `v·16 ± 0.5` is exact and is the rounding (one instruction, no libm call).
#[inline(always)]
fn to_fixed(v: f32) -> i32 {
    let f = v * FIXED;
    (if f >= 0.0 { f + 0.5 } else { f - 0.5 }) as i32
}

fn sub(a: [f32; 3], b: [f32; 3]) -> [f32; 3] {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}

fn cross(a: [f32; 3], b: [f32; 3]) -> [f32; 3] {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}

fn unit(v: [f32; 3]) -> [f32; 3] {
    let l2 = v[0] * v[0] + v[1] * v[1] + v[2] * v[2];
    if l2 > 0.0 && l2.is_finite() {
        let inv = 1.0 / crate::math::sqrt(l2);
        [v[0] * inv, v[1] * inv, v[2] * inv]
    } else {
        [0.0; 3]
    }
}

#[cfg(test)]
mod tests {
    use super::super::{Bounds, DEPTH_FAR};
    use super::*;

    /// Pixel → fixed point.
    fn fx(x: f32, y: f32) -> [i32; 2] {
        [(x * 16.0) as i32, (y * 16.0) as i32]
    }

    fn coverage(tris: &[[[i32; 2]; 3]], w: usize, h: usize) -> Vec<u32> {
        let mut cov = vec![0u32; w * h];
        for t in tris {
            let mut v = *t;
            if edge(v[0], v[1], v[2]) < 0 {
                v.swap(1, 2);
            }
            for_each_pixel(v, w, h, |x, y, _, _| cov[y * w + x] += 1);
        }
        cov
    }

    #[test]
    fn saturating_casts_match_as() {
        let mut x = 0x5167_0009u32;
        let specials = [
            f32::NAN,
            f32::INFINITY,
            f32::NEG_INFINITY,
            -0.0,
            0.0,
            255.5,
            256.0,
            -1.0,
            65_535.9,
            65_536.0,
            4.3e9,
        ];
        for i in 0..200_000 {
            x = x.wrapping_mul(1_664_525).wrapping_add(1_013_904_223);
            let v = if i < specials.len() {
                specials[i]
            } else if i % 2 == 0 {
                f32::from_bits(x)
            } else {
                (x >> 8) as f32 / 64.0 - 1000.0
            };
            assert_eq!(sat_u8(v), v as u8, "{v}");
            assert_eq!(sat_u16(v), v as u16, "{v}");
        }
    }

    #[test]
    fn single_triangle_covers_what_the_top_left_rule_says() {
        // Right triangle with its legs on pixel centres: the top edge (y = 0.5) and the left edge
        // (x = 0.5) own their samples, the hypotenuse x + y = 4 does not, so the centres
        // (i + .5, j + .5) with i + j ≤ 2 are in and i + j = 3 is out.
        let t = [fx(0.5, 0.5), fx(3.5, 0.5), fx(0.5, 3.5)];
        let cov = coverage(&[t], 5, 5);
        let expect: Vec<u32> = (0..25).map(|k| u32::from((k % 5) + (k / 5) <= 2)).collect();
        assert_eq!(cov, expect);

        // Its complement in the square: the shared hypotenuse is now a top-left edge and owns the
        // diagonal; the right edge x = 3.5 and bottom edge y = 3.5 do not own their samples.
        let u = [fx(3.5, 0.5), fx(3.5, 3.5), fx(0.5, 3.5)];
        let cov = coverage(&[u], 5, 5);
        let expect: Vec<u32> = (0..25)
            .map(|k| {
                let (i, j) = (k % 5, k / 5);
                u32::from(i + j >= 3 && i <= 2 && j <= 2)
            })
            .collect();
        assert_eq!(cov, expect);
        // Together: exactly the 3 × 3 centres of the half-open square [0.5, 3.5)², once each.
        let cov = coverage(&[t, u], 5, 5);
        let expect: Vec<u32> = (0..25)
            .map(|k| u32::from(k % 5 <= 2 && k / 5 <= 2))
            .collect();
        assert_eq!(cov, expect);
    }

    #[test]
    fn shared_edges_never_double_write_or_leave_gaps() {
        // A jittered 9 × 7 vertex grid extending beyond a 40 × 30 framebuffer, two triangles per
        // cell with alternating diagonals: every pixel must be covered exactly once.
        let (w, h) = (40usize, 30usize);
        let (nx, ny) = (9usize, 7usize);
        let mut seed = 0x2545_f491u32;
        let mut rnd = || {
            seed ^= seed << 13;
            seed ^= seed >> 17;
            seed ^= seed << 5;
            i32::try_from(seed % 33).unwrap() - 16 // ±1 pixel in 1/16 units, no fold-overs
        };
        let mut grid = Vec::new();
        for j in 0..ny {
            for i in 0..nx {
                let bx = -64 + i32::try_from(i).unwrap() * 96;
                let by = -64 + i32::try_from(j).unwrap() * 96;
                let edge_x = i == 0 || i == nx - 1;
                let edge_y = j == 0 || j == ny - 1;
                grid.push([
                    bx + if edge_x { 0 } else { rnd() },
                    by + if edge_y { 0 } else { rnd() },
                ]);
            }
        }
        let mut tris = Vec::new();
        for j in 0..ny - 1 {
            for i in 0..nx - 1 {
                let g = |a: usize, b: usize| grid[b * nx + a];
                let (p00, p10, p01, p11) = (g(i, j), g(i + 1, j), g(i, j + 1), g(i + 1, j + 1));
                if (i + j) % 2 == 0 {
                    tris.push([p00, p10, p11]);
                    tris.push([p00, p11, p01]);
                } else {
                    tris.push([p00, p10, p01]);
                    tris.push([p10, p11, p01]);
                }
            }
        }
        let cov = coverage(&tris, w, h);
        assert!(cov.iter().all(|&c| c == 1), "{cov:?}");

        // A fan around a centre on a pixel centre, with spokes through other pixel centres: the
        // samples on the spokes are the hard case. Interior centres are covered exactly once.
        let c = fx(10.5, 10.5);
        let rim = [
            fx(18.5, 10.5),
            fx(15.5, 16.5),
            fx(10.5, 18.5),
            fx(4.5, 14.5),
            fx(2.5, 10.5),
            fx(6.5, 4.5),
            fx(10.5, 2.5),
            fx(16.5, 4.5),
        ];
        let fan: Vec<_> = (0..rim.len())
            .map(|k| [c, rim[k], rim[(k + 1) % rim.len()]])
            .collect();
        let cov = coverage(&fan, 21, 21);
        assert!(cov.iter().all(|&n| n <= 1));
        assert_eq!(
            cov[10 * 21 + 10],
            1,
            "the shared centre vertex is drawn once"
        );
        for (k, &n) in cov.iter().enumerate() {
            let p = fx((k % 21) as f32 + 0.5, (k / 21) as f32 + 0.5);
            // Strictly inside the (convex) rim polygon ⇒ covered.
            let strictly_inside =
                (0..rim.len()).all(|e| edge(rim[e], rim[(e + 1) % rim.len()], p) > 0);
            if strictly_inside {
                assert_eq!(n, 1, "gap at pixel {k}");
            }
        }
    }

    #[allow(clippy::too_many_arguments)]
    fn draw(
        positions: &[[f32; 3]],
        tris: &[[u16; 3]],
        color: [u8; 3],
        cull: Cull,
        cam: &Camera,
        fb: &mut [u16],
        zb: &mut [u16],
        w: usize,
        h: usize,
    ) -> DrawStats {
        let mut scratch = vec![ScreenVertex::default(); positions.len()];
        let mut t = Target::new(w, h, Color::Rgb565(fb), zb).unwrap();
        let shading = Shading {
            color,
            light: [0.0, 0.0, 1.0],
            ambient: 0.0,
            diffuse: 1.0,
            cull,
        };
        draw_mesh(&mut t, cam, positions, None, tris, &shading, &mut scratch).unwrap()
    }

    /// Camera mapping world (x, y) to pixels 1:1 with the origin at the top-left corner, z ∈ [−1, 1].
    fn unit_camera(w: usize, h: usize) -> Camera {
        let mut c = Camera::frame(
            &Bounds::of(&[[0.0, 0.0, -1.0], [w as f32, -(h as f32), 1.0]]),
            &Bounds::of(&[[0.0, 0.0, -1.0], [0.0, 0.0, 1.0]]),
            w,
            h,
            0.0,
        );
        c.scale = 1.0;
        c
    }

    #[test]
    fn z_buffer_keeps_the_nearer_triangle_in_either_order() {
        let (w, h) = (8usize, 8usize);
        let cam = unit_camera(w, h);
        // Two front-facing (counter-clockwise in y-up world) triangles over the same pixels; world
        // y = −screen y with this camera.
        let near = [[0.0, 0.0, 0.5], [0.0, -8.0, 0.5], [8.0, 0.0, 0.5]];
        let far = [[0.0, 0.0, -0.5], [0.0, -8.0, -0.5], [8.0, 0.0, -0.5]];
        let tri = [[0u16, 1, 2]];
        for order in [[near, far], [far, near]] {
            let mut fb = vec![0u16; w * h];
            let mut zb = vec![DEPTH_FAR; w * h];
            let colors = if order[0] == near {
                [[255, 0, 0], [0, 0, 255]]
            } else {
                [[0, 0, 255], [255, 0, 0]]
            };
            for (p, col) in order.iter().zip(colors) {
                let s = draw(p, &tri, col, Cull::Back, &cam, &mut fb, &mut zb, w, h);
                assert_eq!((s.drawn, s.culled, s.skipped), (1, 0, 0));
            }
            // Lit head-on with diffuse 1: the near triangle's pure red, everywhere it covers.
            let covered = fb.iter().filter(|&&p| p != 0).count();
            // Centres (i + .5, j + .5) with i + j ≤ 6: the hypotenuse i + j = 7 is not top-left.
            assert_eq!(covered, 28);
            assert!(fb.iter().all(|&p| p == 0 || p == 0xF800));
        }
    }

    #[test]
    fn back_faces_are_culled_and_drawn_flipped_without_culling() {
        let (w, h) = (8usize, 8usize);
        let cam = unit_camera(w, h);
        // Clockwise in the y-up world: a back face.
        let back = [[0.0, 0.0, 0.0], [8.0, 0.0, 0.0], [0.0, -8.0, 0.0]];
        let tri = [[0u16, 1, 2]];
        let mut fb = vec![0u16; w * h];
        let mut zb = vec![DEPTH_FAR; w * h];
        let s = draw(
            &back,
            &tri,
            [0, 255, 0],
            Cull::Back,
            &cam,
            &mut fb,
            &mut zb,
            w,
            h,
        );
        assert_eq!((s.drawn, s.culled, s.pixels), (0, 1, 0));
        let s = draw(
            &back,
            &tri,
            [0, 255, 0],
            Cull::None,
            &cam,
            &mut fb,
            &mut zb,
            w,
            h,
        );
        assert_eq!((s.drawn, s.culled, s.pixels), (1, 0, 28));
        // The flipped face normal points at the light, so it is fully lit green.
        assert!(fb.iter().all(|&p| p == 0 || p == 0x07E0));
    }

    #[test]
    fn nan_huge_and_degenerate_triangles_do_not_panic() {
        let (w, h) = (16usize, 16usize);
        let cam = unit_camera(w, h);
        let positions = [
            [0.0, 0.0, 0.0],
            [0.0, -8.0, 0.0],
            [8.0, 0.0, 0.0],
            [f32::NAN, 0.0, 0.0],
            [1e30, -1e30, 0.0],
            [f32::INFINITY, 0.0, f32::NEG_INFINITY],
            [4.0, -4.0, f32::NAN],
            // In the guard band but far outside the framebuffer: a huge triangle that is drawn.
            [-8000.0, 8000.0, 0.0],
            [-8000.0, -8000.0, 0.0],
            [8000.0, 0.0, 0.0],
            [8000.0, -8000.0, 0.0],
            [9000.0, -9000.0, 0.0],
        ];
        let tris = [
            [0u16, 1, 3],
            [0, 4, 2],
            [5, 1, 2],
            [0, 1, 1],  // repeated vertex
            [0, 2, 10], // collinear? no: (0,0),(8,0),(8000,-8000) → a thin real triangle
            [0, 11, 2], // out of the guard band
            [7, 8, 9],  // covers the whole framebuffer
            [6, 1, 2],  // NaN depth
        ];
        let mut fb = vec![0u16; w * h];
        let mut zb = vec![DEPTH_FAR; w * h];
        let s = draw(
            &positions,
            &tris,
            [255; 3],
            Cull::None,
            &cam,
            &mut fb,
            &mut zb,
            w,
            h,
        );
        assert_eq!(s.skipped, 6);
        assert_eq!(s.drawn, 2);
        assert!(
            fb.iter().all(|&p| p == 0xFFFF),
            "the huge triangle covers every pixel"
        );
        // Out-of-range indices are a typed error, before drawing.
        let mut scratch = vec![ScreenVertex::default(); 3];
        let mut t = Target::new(w, h, Color::Rgb565(&mut fb), &mut zb).unwrap();
        let shading = Shading {
            color: [1, 2, 3],
            light: [f32::NAN; 3],
            ambient: 0.2,
            diffuse: 0.8,
            cull: Cull::Back,
        };
        assert_eq!(
            draw_mesh(
                &mut t,
                &cam,
                &positions[..3],
                None,
                &[[0, 1, 3]],
                &shading,
                &mut scratch
            )
            .unwrap_err(),
            Error::VertexOutOfRange {
                vertex: 3,
                vertices: 3
            }
        );
        assert_eq!(
            draw_mesh(&mut t, &cam, &positions, None, &[], &shading, &mut scratch).unwrap_err(),
            Error::CapacityExceeded { needed: 12, max: 3 }
        );
    }

    #[test]
    fn smooth_shading_interpolates_vertex_shades() {
        // One front triangle lit by a light along +x; vertex normals +z (unlit) at two corners and
        // +x (fully lit) at the third: shades rise towards that corner, RGB888 output.
        let (w, h) = (8usize, 8usize);
        let cam = unit_camera(w, h);
        let p = [[0.0, 0.0, 0.0], [0.0, -8.0, 0.0], [8.0, 0.0, 0.0]];
        let n = [[0.0, 0.0, 1.0], [0.0, 0.0, 1.0], [1.0, 0.0, 0.0]];
        let mut fb = vec![0u8; 3 * w * h];
        let mut zb = vec![DEPTH_FAR; w * h];
        let mut scratch = [ScreenVertex::default(); 3];
        let mut t = Target::new(w, h, Color::Rgb888(&mut fb), &mut zb).unwrap();
        let shading = Shading {
            color: [200, 100, 50],
            light: [2.0, 0.0, 0.0],
            ambient: 0.0,
            diffuse: 1.0,
            cull: Cull::Back,
        };
        let s = draw_mesh(
            &mut t,
            &cam,
            &p,
            Some(&n),
            &[[0, 1, 2]],
            &shading,
            &mut scratch,
        )
        .unwrap();
        assert_eq!(s.pixels, 28);
        let red = |x: usize, y: usize| fb[3 * (y * w + x)];
        // Pixel (x, 0) has the centre (x + .5, .5): the +x vertex's weight is (x + .5) / 8 there.
        for x in 0..7 {
            let expect = (255.0 * (x as f32 + 0.5) / 8.0) as u32;
            let expect = ((200 * expect + 127) / 255) as u8;
            assert!(
                red(x, 0).abs_diff(expect) <= 1,
                "x {x}: {} vs {expect}",
                red(x, 0)
            );
        }
        assert!(red(0, 0) < red(6, 0));
    }

    #[test]
    fn painted_triangles_blend_vertex_colours() {
        // Red, green and blue corners lit head-on with diffuse 1: every pixel is a blend of the
        // three, nearer the corner it is nearer; a wrong-length colour slice is refused.
        let (w, h) = (8usize, 8usize);
        let cam = unit_camera(w, h);
        let p = [[0.0, 0.0, 0.0], [0.0, -8.0, 0.0], [8.0, 0.0, 0.0]];
        let colors = [[255, 0, 0], [0, 255, 0], [0, 0, 255]];
        let mut fb = vec![0u8; 3 * w * h];
        let mut zb = vec![DEPTH_FAR; w * h];
        let mut scratch = [ScreenVertex::default(); 3];
        let shading = Shading {
            color: [1, 2, 3],
            light: [0.0, 0.0, 1.0],
            ambient: 0.0,
            diffuse: 1.0,
            cull: Cull::Back,
        };
        let mut t = Target::new(w, h, Color::Rgb888(&mut fb), &mut zb).unwrap();
        assert_eq!(
            draw_mesh_painted(
                &mut t,
                &cam,
                &p,
                None,
                Some(&colors[..2]),
                &[[0, 1, 2]],
                &shading,
                &mut scratch,
            )
            .unwrap_err(),
            Error::LengthMismatch {
                expected: 3,
                actual: 2
            }
        );
        let s = draw_mesh_painted(
            &mut t,
            &cam,
            &p,
            None,
            Some(&colors),
            &[[0, 1, 2]],
            &shading,
            &mut scratch,
        )
        .unwrap();
        assert_eq!(s.pixels, 28);
        let at = |x: usize, y: usize| {
            [
                fb[3 * (y * w + x)],
                fb[3 * (y * w + x) + 1],
                fb[3 * (y * w + x) + 2],
            ]
        };
        // Pixel (x, y) has the centre (x + .5, y + .5): weights (x + .5)/8 for the +x (blue)
        // corner, (y + .5)/8 for the −y (green) one, the rest red.
        for (x, y) in [(0, 0), (6, 0), (0, 6), (3, 2)] {
            let (wb, wg) = ((x as f32 + 0.5) / 8.0, (y as f32 + 0.5) / 8.0);
            let expect = [1.0 - wb - wg, wg, wb].map(|v| (255.0 * v + 0.5) as u8);
            let got = at(x, y);
            for k in 0..3 {
                assert!(
                    got[k].abs_diff(expect[k]) <= 1,
                    "({x}, {y}): {got:?} vs {expect:?}"
                );
            }
        }
    }

    #[test]
    fn vertex_normals_of_a_flat_quad() {
        let p = [
            [0.0, 0.0, 0.0],
            [1.0, 0.0, 0.0],
            [1.0, 1.0, 0.0],
            [0.0, 1.0, 0.0],
            [5.0; 3],
        ];
        let mut out = [[9.0; 3]; 5];
        vertex_normals(&p, &[[0u16, 1, 2], [0, 2, 3]][..], &mut out).unwrap();
        assert_eq!(&out[..4], &[[0.0, 0.0, 1.0]; 4]);
        assert_eq!(out[4], [0.0; 3], "unused vertex");
        assert_eq!(
            vertex_normals(&p, &[[0u16, 1, 5]][..], &mut out).unwrap_err(),
            Error::VertexOutOfRange {
                vertex: 5,
                vertices: 5
            }
        );
    }
}
