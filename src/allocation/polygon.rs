//! A fixed-capacity convex polygon in a plane, clipped by half-planes (Sutherland–Hodgman).
//! Used by the hierarchical clamp for its exact 2-D reductions; no heap.

use crate::scalar::Real;

/// Capacity: a box (4) plus one vertex per clipping half-plane (at most 14 are used).
const CAPACITY: usize = 20;

/// A convex polygon with at most [`CAPACITY`] vertices.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Polygon<T> {
    pts: [[T; 2]; CAPACITY],
    len: usize,
}

impl<T: Real> Polygon<T> {
    /// The box `[x0, x1] × [y0, y1]`.
    pub fn rectangle(x0: T, x1: T, y0: T, y1: T) -> Self {
        let mut pts = [[T::zero(); 2]; CAPACITY];
        pts[0] = [x0, y0];
        pts[1] = [x1, y0];
        pts[2] = [x1, y1];
        pts[3] = [x0, y1];
        Polygon { pts, len: 4 }
    }

    /// Whether no vertex is left.
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    /// The vertices.
    pub fn vertices(&self) -> &[[T; 2]] {
        &self.pts[..self.len]
    }

    /// Keeps the part with `a x + b y + c ≥ −tol`.
    pub fn clip(&self, a: T, b: T, c: T, tol: T) -> Self {
        let mut out = Polygon {
            pts: [[T::zero(); 2]; CAPACITY],
            len: 0,
        };
        let side = |p: &[T; 2]| a * p[0] + b * p[1] + c + tol;
        for k in 0..self.len {
            let cur = self.pts[k];
            let next = self.pts[(k + 1) % self.len];
            let (sc, sn) = (side(&cur), side(&next));
            if sc >= T::zero() && out.len < CAPACITY {
                out.pts[out.len] = cur;
                out.len += 1;
            }
            // A crossing strictly inside the edge (an endpoint on the line is kept as a vertex).
            let crosses = (sc > T::zero() && sn < T::zero()) || (sc < T::zero() && sn > T::zero());
            if crosses && out.len < CAPACITY {
                let t = sc / (sc - sn);
                out.pts[out.len] = [
                    cur[0] + t * (next[0] - cur[0]),
                    cur[1] + t * (next[1] - cur[1]),
                ];
                out.len += 1;
            }
        }
        out
    }

    /// `[min x, max x]` over the polygon.
    pub fn x_range(&self) -> (T, T) {
        self.vertices()
            .iter()
            .fold((self.pts[0][0], self.pts[0][0]), |(lo, hi), p| {
                (lo.min(p[0]), hi.max(p[0]))
            })
    }

    /// Largest `y` of the polygon on the vertical line at `x` (which must cross it).
    pub fn max_y_at(&self, x: T) -> T {
        let mut best: Option<T> = None;
        let mut take = |y: T| best = Some(best.map_or(y, |b: T| b.max(y)));
        for k in 0..self.len {
            let p = self.pts[k];
            let q = self.pts[(k + 1) % self.len];
            if p[0] == x {
                take(p[1]);
            }
            if (p[0] - x) * (q[0] - x) < T::zero() {
                let t = (x - p[0]) / (q[0] - p[0]);
                take(p[1] + t * (q[1] - p[1]));
            }
        }
        // The line touches only a vertex within rounding: take the nearest vertex.
        best.unwrap_or_else(|| {
            let mut nearest = self.pts[0];
            for p in self.vertices() {
                if (p[0] - x).abs() < (nearest[0] - x).abs() {
                    nearest = *p;
                }
            }
            nearest[1]
        })
    }

    /// Largest `y`, and the `x` range of the vertices within `tol` of it.
    pub fn top(&self, tol: T) -> (T, T, T) {
        let ymax = self
            .vertices()
            .iter()
            .fold(self.pts[0][1], |m, p| m.max(p[1]));
        let mut lo = None::<T>;
        let mut hi = None::<T>;
        for p in self.vertices() {
            if p[1] >= ymax - tol {
                lo = Some(lo.map_or(p[0], |l: T| l.min(p[0])));
                hi = Some(hi.map_or(p[0], |h: T| h.max(p[0])));
            }
        }
        (
            ymax,
            lo.unwrap_or(self.pts[0][0]),
            hi.unwrap_or(self.pts[0][0]),
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_clipped_unit_square_keeps_its_upper_left_triangle() {
        let p = Polygon::<f64>::rectangle(0.0, 1.0, 0.0, 1.0).clip(-1.0, 1.0, 0.0, 0.0);
        assert_eq!(p.vertices().len(), 3);
        assert_eq!(p.x_range(), (0.0, 1.0));
        assert!((p.max_y_at(0.25) - 1.0).abs() < 1e-15);
        let (ymax, lo, hi) = p.top(1e-12);
        assert_eq!((ymax, lo, hi), (1.0, 0.0, 1.0));
    }

    #[test]
    fn clipping_everything_away_leaves_nothing() {
        let p = Polygon::<f64>::rectangle(0.0, 1.0, 0.0, 1.0).clip(1.0, 0.0, -2.0, 0.0);
        assert!(p.is_empty());
    }
}
