//! Orthographic camera looking along −z, +y up, fitted to a bounding box.

/// An axis-aligned box over the finite points given to it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Bounds {
    /// Smallest coordinate per axis.
    pub min: [f32; 3],
    /// Largest coordinate per axis.
    pub max: [f32; 3],
}

impl Bounds {
    /// The empty box (`min > max`); [`Bounds::is_empty`] holds until a finite point is included.
    pub const EMPTY: Bounds = Bounds {
        min: [f32::INFINITY; 3],
        max: [f32::NEG_INFINITY; 3],
    };

    /// Box around the finite points of `points`; non-finite points are ignored.
    pub fn of(points: &[[f32; 3]]) -> Bounds {
        let mut b = Bounds::EMPTY;
        points.iter().for_each(|p| b.include(*p));
        b
    }

    /// Grows the box to contain `p` if every coordinate of `p` is finite.
    pub fn include(&mut self, p: [f32; 3]) {
        if p.iter().all(|v| v.is_finite()) {
            for ((lo, hi), v) in self.min.iter_mut().zip(&mut self.max).zip(p) {
                *lo = crate::math::min(*lo, v);
                *hi = crate::math::max(*hi, v);
            }
        }
    }

    /// The smallest box containing both.
    pub fn union(mut self, other: &Bounds) -> Bounds {
        if !other.is_empty() {
            self.include(other.min);
            self.include(other.max);
        }
        self
    }

    /// Whether no finite point has been included.
    pub fn is_empty(&self) -> bool {
        // Only finite points are ever included, so min is +∞ exactly when nothing was.
        self.min[0] > self.max[0]
    }
}

/// World → screen mapping: `sx = cx_px + s·(x − cx)`, `sy = cy_px − s·(y − cy)` (screen y down),
/// depth `(z_near − z) / (z_near − z_far)` scaled to `0..=65534` (0 nearest, +z towards the viewer).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Camera {
    /// World point at the framebuffer centre (x, y).
    pub center: [f32; 2],
    /// Pixels per world unit.
    pub scale: f32,
    /// Framebuffer centre in pixels.
    pub center_px: [f32; 2],
    /// World z mapped to depth 0 (nearest).
    pub z_near: f32,
    /// World z mapped to the farthest depth.
    pub z_far: f32,
}

/// Largest depth value a vertex can get; one below the cleared value so that it still draws.
const DEPTH_MAX: f32 = 65534.0;

impl Camera {
    /// Fits the x/y extent of `frame` into `width × height` with a `margin` (fraction of each side,
    /// clamped to `0..0.45`) and keeps the aspect ratio; depth spans the z extent of `depth`
    /// (typically the whole posed mesh, so nothing is clamped). Empty or flat boxes give a defined
    /// camera (unit scale, or unit depth range) rather than a division by zero.
    pub fn frame(
        frame: &Bounds,
        depth: &Bounds,
        width: usize,
        height: usize,
        margin: f32,
    ) -> Camera {
        let m = if margin.is_finite() {
            margin.clamp(0.0, 0.45)
        } else {
            0.0
        };
        let (w, h) = (width as f32, height as f32);
        let center_px = [w * 0.5, h * 0.5];
        let (center, scale) = if frame.is_empty() {
            ([0.0, 0.0], 1.0)
        } else {
            let dx = frame.max[0] - frame.min[0];
            let dy = frame.max[1] - frame.min[1];
            let sx = if dx > 0.0 {
                w * (1.0 - 2.0 * m) / dx
            } else {
                f32::INFINITY
            };
            let sy = if dy > 0.0 {
                h * (1.0 - 2.0 * m) / dy
            } else {
                f32::INFINITY
            };
            let s = sx.min(sy);
            let s = if s.is_finite() && s > 0.0 { s } else { 1.0 };
            (
                [
                    0.5 * (frame.min[0] + frame.max[0]),
                    0.5 * (frame.min[1] + frame.max[1]),
                ],
                s,
            )
        };
        let (z_near, z_far) = if depth.is_empty() {
            (1.0, -1.0)
        } else if depth.max[2] > depth.min[2] {
            (depth.max[2], depth.min[2])
        } else {
            (depth.max[2] + 0.5, depth.max[2] - 0.5)
        };
        Camera {
            center,
            scale,
            center_px,
            z_near,
            z_far,
        }
    }

    /// Screen position in pixels (not yet fixed point) and depth in `0..=65534`. Depth outside the
    /// camera's z range is clamped; non-finite input gives non-finite x/y, which callers reject.
    #[inline(always)]
    pub fn project(&self, p: [f32; 3]) -> ([f32; 2], f32) {
        let sx = self.center_px[0] + self.scale * (p[0] - self.center[0]);
        let sy = self.center_px[1] - self.scale * (p[1] - self.center[1]);
        let t = (self.z_near - p[2]) / (self.z_near - self.z_far);
        let d = (t * DEPTH_MAX).clamp(0.0, DEPTH_MAX);
        ([sx, sy], d)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn frame_fits_the_box_and_keeps_aspect() {
        // A 2 × 1 box into 100 × 100 with 10% margins: 80 px across 2 units → 40 px/unit.
        let b = Bounds::of(&[[-1.0, 0.0, 0.0], [1.0, 1.0, 0.5], [f32::NAN, 9.0, 9.0]]);
        assert_eq!(b.min, [-1.0, 0.0, 0.0]);
        assert_eq!(b.max, [1.0, 1.0, 0.5]);
        let c = Camera::frame(&b, &b, 100, 100, 0.1);
        assert_eq!(c.scale, 40.0);
        let ([x, y], d) = c.project([1.0, 1.0, 0.5]);
        assert_eq!((x, y, d), (90.0, 30.0, 0.0));
        let ([x, y], d) = c.project([-1.0, 0.0, 0.0]);
        assert_eq!((x, y, d), (10.0, 70.0, 65534.0));
    }

    #[test]
    fn empty_and_flat_boxes_are_defined() {
        let c = Camera::frame(&Bounds::EMPTY, &Bounds::EMPTY, 10, 10, f32::NAN);
        assert_eq!(c.scale, 1.0);
        let p = Bounds::of(&[[3.0, 3.0, 3.0]]);
        let c = Camera::frame(&p, &p, 10, 10, 0.0);
        assert_eq!(c.scale, 1.0);
        let (xy, d) = c.project([3.0, 3.0, 3.0]);
        assert_eq!(xy, [5.0, 5.0]);
        assert!(d.is_finite());
    }
}
