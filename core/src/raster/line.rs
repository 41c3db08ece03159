//! Skeleton overlay: joints as squares and bones as lines, drawn on top (no depth test).
//!
//! Points that are non-finite or outside the guard band are not drawn, nor is any edge touching
//! one, so a missing joint (NaN in a `.pose`) leaves a hole rather than a streak. Lines are
//! Bresenham's integer walk between the rounded endpoints: at most 2·[`GUARD_PX`] steps, each
//! plotting a `(2r + 1)²` square clipped to the framebuffer.

use super::target::{P565, P888, Pixels};
use super::{Camera, Color, Error, GUARD_PX, Target};

/// Largest line/point radius in pixels (bounds the work per step).
pub const MAX_RADIUS: u8 = 8;

/// Draws the bones `edges` (pairs of indices into `points`) in `rgb` with half-width `radius`
/// pixels (0 = one pixel wide, capped at [`MAX_RADIUS`]). Returns the number of edges drawn.
/// An index past `points` is [`Error::VertexOutOfRange`], reported before anything is drawn.
pub fn draw_lines(
    target: &mut Target<'_>,
    camera: &Camera,
    points: &[[f32; 3]],
    edges: &[(u8, u8)],
    rgb: [u8; 3],
    radius: u8,
) -> Result<usize, Error> {
    if let Some(vertex) = edges
        .iter()
        .flat_map(|&(a, b)| [a, b])
        .find(|&i| usize::from(i) >= points.len())
    {
        return Err(Error::VertexOutOfRange {
            vertex: usize::from(vertex),
            vertices: points.len(),
        });
    }
    let r = i64::from(radius.min(MAX_RADIUS));
    let (w, h) = (target.width, target.height);
    let mut drawn = 0;
    let mut each = |plot: &mut Plot<'_>| {
        for e in edges {
            let p = |i: u8| points.get(usize::from(i)).and_then(|p| screen(camera, *p));
            let (Some(a), Some(b)) = (p(e.0), p(e.1)) else {
                continue;
            };
            // Both ends beyond the same side: nothing to walk.
            let (lo, hi) = (-r, [w as i64 + r, h as i64 + r]);
            if (a[0] < lo && b[0] < lo)
                || (a[1] < lo && b[1] < lo)
                || (a[0] > hi[0] && b[0] > hi[0])
                || (a[1] > hi[1] && b[1] > hi[1])
            {
                continue;
            }
            bresenham(a, b, &mut *plot);
            drawn += 1;
        }
    };
    with_pixels(target, rgb, r, &mut each);
    Ok(drawn)
}

/// Draws every valid point as a `(2·radius + 1)²` square. Returns the number drawn.
pub fn draw_points(
    target: &mut Target<'_>,
    camera: &Camera,
    points: &[[f32; 3]],
    rgb: [u8; 3],
    radius: u8,
) -> usize {
    let r = i64::from(radius.min(MAX_RADIUS));
    let mut drawn = 0;
    let mut each = |plot: &mut Plot<'_>| {
        for p in points.iter().filter_map(|p| screen(camera, *p)) {
            plot(p[0], p[1]);
            drawn += 1;
        }
    };
    with_pixels(target, rgb, r, &mut each);
    drawn
}

/// A pixel plotter handed to the edge and point walks.
type Plot<'p> = dyn FnMut(i64, i64) + 'p;

/// Rounded pixel position, or `None` for non-finite or out-of-band points.
fn screen(camera: &Camera, p: [f32; 3]) -> Option<[i64; 2]> {
    let ([x, y], _) = camera.project(p);
    // In the band the rounded values fit i64 trivially (|v| ≤ 2^13).
    (x.abs() <= GUARD_PX && y.abs() <= GUARD_PX)
        .then(|| [libm::roundf(x) as i64, libm::roundf(y) as i64])
}

/// Runs `body` with a plotter that fills a radius-`r` square in the target's pixel format.
fn with_pixels(target: &mut Target<'_>, rgb: [u8; 3], r: i64, body: &mut dyn FnMut(&mut Plot<'_>)) {
    /// The held rows are image rows `top..top + rows`.
    struct Rows {
        w: usize,
        top: i64,
        bottom: i64,
    }
    fn square<P: Pixels>(px: &mut P, packed: u32, rows: &Rows, r: i64, x: i64, y: i64) {
        let (x0, x1) = ((x - r).max(0), (x + r).min(rows.w as i64 - 1));
        let (y0, y1) = ((y - r).max(rows.top), (y + r).min(rows.bottom));
        for yy in y0..=y1 {
            for xx in x0..=x1 {
                // Non-negative and inside the held rows by the clamps above.
                px.put((yy - rows.top) as usize * rows.w + xx as usize, packed);
            }
        }
    }
    let rows = Rows {
        w: target.width,
        top: target.top as i64,
        bottom: (target.top + target.rows) as i64 - 1,
    };
    match &mut target.color {
        Color::Rgb565(c) => {
            let mut px = P565(c);
            let packed = P565::pack(rgb);
            body(&mut |x, y| square(&mut px, packed, &rows, r, x, y));
        }
        Color::Rgb888(c) => {
            let mut px = P888(c);
            let packed = P888::pack(rgb);
            body(&mut |x, y| square(&mut px, packed, &rows, r, x, y));
        }
    }
}

/// Integer line walk from `a` to `b` inclusive (error term form, all octants).
fn bresenham(a: [i64; 2], b: [i64; 2], plot: &mut Plot<'_>) {
    let (dx, dy) = ((b[0] - a[0]).abs(), -(b[1] - a[1]).abs());
    let (sx, sy) = (
        if a[0] < b[0] { 1 } else { -1 },
        if a[1] < b[1] { 1 } else { -1 },
    );
    let (mut x, mut y, mut err) = (a[0], a[1], dx + dy);
    loop {
        plot(x, y);
        if x == b[0] && y == b[1] {
            break;
        }
        let e2 = 2 * err;
        if e2 >= dy {
            err += dy;
            x += sx;
        }
        if e2 <= dx {
            err += dx;
            y += sy;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::super::Bounds;
    use super::*;

    #[test]
    fn lines_hit_the_expected_pixels_and_skip_bad_joints() {
        let (w, h) = (8usize, 6usize);
        let mut fb = vec![0u16; w * h];
        let mut zb = vec![0u16; w * h];
        // Identity-like camera: world (x, −y) = pixel (x, y).
        let mut cam = Camera::frame(&Bounds::EMPTY, &Bounds::EMPTY, w, h, 0.0);
        cam.center = [w as f32 / 2.0, -(h as f32) / 2.0];
        let pts = [
            [1.0, -1.0, 0.0],
            [6.0, -1.0, 0.0],
            [6.0, -4.0, 0.0],
            [f32::NAN; 3],
        ];
        {
            let mut t = Target::new(w, h, Color::Rgb565(&mut fb), &mut zb).unwrap();
            let edges = [(0, 1), (1, 2), (2, 3)];
            let n = draw_lines(&mut t, &cam, &pts, &edges, [255; 3], 0).unwrap();
            assert_eq!(n, 2, "the edge to the NaN joint is skipped");
            assert_eq!(
                draw_lines(&mut t, &cam, &pts, &[(0, 4)], [0; 3], 0).unwrap_err(),
                Error::VertexOutOfRange {
                    vertex: 4,
                    vertices: 4
                }
            );
        }
        let lit: Vec<(usize, usize)> = (0..w * h)
            .filter(|&k| fb[k] == 0xFFFF)
            .map(|k| (k % w, k / w))
            .collect();
        let mut expect: Vec<(usize, usize)> = (1..=6).map(|x| (x, 1)).collect();
        expect.extend((2..=4).map(|y| (6, y)));
        expect.sort_by_key(|&(x, y)| (y, x));
        assert_eq!(lit, expect);
        // Far off-screen lines and huge radii neither panic nor write.
        let far = [
            [-5000.0, 5000.0, 0.0],
            [-6000.0, -5000.0, 0.0],
            [1e30, 0.0, 0.0],
        ];
        {
            let mut t = Target::new(w, h, Color::Rgb565(&mut fb), &mut zb).unwrap();
            t.clear([0; 3]);
            let n = draw_lines(&mut t, &cam, &far, &[(0, 1), (1, 2)], [9; 3], 255).unwrap();
            assert_eq!(n, 0);
            assert_eq!(draw_points(&mut t, &cam, &far, [9; 3], 255), 2);
        }
        assert!(fb.iter().all(|&p| p == 0));
    }
}
