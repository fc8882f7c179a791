//! A fixed-capacity convex polygon in a plane, clipped by half-planes (Sutherland–Hodgman),
//! no heap. The hierarchical clamp clips between two buffers it owns (no polygon is copied),
//! and the host's feasible-set analysis uses the same clipper for `fig:feasInputs`.

use crate::scalar::Real;

/// Capacity: a box (4) plus one vertex per clipping half-plane (at most 16 are used).
pub const CAPACITY: usize = 20;

/// A convex polygon with at most [`CAPACITY`] vertices.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Polygon<T> {
    pts: [[T; 2]; CAPACITY],
    len: usize,
}

impl<T: Real> Polygon<T> {
    /// The empty polygon.
    pub fn empty() -> Self {
        Polygon {
            pts: [[T::zero(); 2]; CAPACITY],
            len: 0,
        }
    }

    /// Makes this polygon the box `[x0, x1] × [y0, y1]` (counter-clockwise).
    pub fn set_rectangle(&mut self, x0: T, x1: T, y0: T, y1: T) {
        self.pts[0] = [x0, y0];
        self.pts[1] = [x1, y0];
        self.pts[2] = [x1, y1];
        self.pts[3] = [x0, y1];
        self.len = 4;
    }

    /// The box `[x0, x1] × [y0, y1]`.
    pub fn rectangle(x0: T, x1: T, y0: T, y1: T) -> Self {
        let mut p = Self::empty();
        p.set_rectangle(x0, x1, y0, y1);
        p
    }

    /// Whether no vertex is left.
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    /// The vertices.
    pub fn vertices(&self) -> &[[T; 2]] {
        self.pts.get(..self.len).unwrap_or(&self.pts)
    }

    /// Writes into `out` the part of this polygon with `a x + b y + c ≥ −tol`
    /// (Sutherland–Hodgman: the vertices on the non-negative side, and a vertex where an edge
    /// crosses strictly).
    pub fn clip_into(&self, out: &mut Polygon<T>, a: T, b: T, c: T, tol: T) {
        let offset = c + tol;
        let side = |p: &[T; 2]| a * p[0] + b * p[1] + offset;
        let vertices = self.vertices();
        let Some(first) = vertices.first() else {
            out.len = 0;
            return;
        };
        let mut len = 0;
        let mut push = |p: [T; 2]| {
            if let Some(slot) = out.pts.get_mut(len) {
                *slot = p;
                len += 1;
            }
        };
        // Each vertex's side is evaluated once: the edge (cur, next) reuses the previous
        // edge's `next`, the closing edge the first vertex's.
        let s_first = side(first);
        let mut sc = s_first;
        for (k, cur) in vertices.iter().enumerate() {
            let (next, sn) = match vertices.get(k + 1) {
                Some(q) => (q, side(q)),
                None => (first, s_first),
            };
            if sc >= T::zero() {
                push(*cur);
            }
            // A crossing strictly inside the edge (an endpoint on the line is kept as a vertex):
            // sides of strictly opposite signs, one product and one compare (the sides are
            // far from underflow: the rows are scaled and the tolerance is added).
            if sc * sn < T::zero() {
                let t = sc / (sc - sn);
                push([
                    cur[0] + t * (next[0] - cur[0]),
                    cur[1] + t * (next[1] - cur[1]),
                ]);
            }
            sc = sn;
        }
        out.len = len;
    }

    /// Whether every vertex has `a x + b y + c ≥ −tol` (clipping would keep them all, in
    /// order: [`Polygon::clip_into`] would copy the polygon).
    fn keeps_every_vertex(&self, a: T, b: T, c: T, tol: T) -> bool {
        // The same side as `clip_into`'s, to the bit.
        let offset = c + tol;
        self.vertices()
            .iter()
            .all(|p| a * p[0] + b * p[1] + offset >= T::zero())
    }

    /// `[min x, max x]` over the polygon (`(0, 0)` when empty).
    pub fn x_range(&self) -> (T, T) {
        let first = self.vertices().first().map_or(T::zero(), |p| p[0]);
        self.vertices().iter().fold((first, first), |(lo, hi), p| {
            (lo.smaller(p[0]), hi.larger(p[0]))
        })
    }

    /// Largest `y` of the polygon on the vertical line at `x` (which must cross it; else the
    /// `y` of the vertex nearest in `x`).
    pub fn max_y_at(&self, x: T) -> T {
        let vertices = self.vertices();
        let first = vertices.first().copied();
        let mut best: Option<T> = None;
        let mut take = |y: T| best = Some(best.map_or(y, |b: T| b.larger(y)));
        for (k, p) in vertices.iter().copied().enumerate() {
            let Some(q) = vertices.get(k + 1).copied().or(first) else {
                break;
            };
            if p[0] == x {
                take(p[1]);
            }
            if (p[0] - x) * (q[0] - x) < T::zero() {
                let t = (x - p[0]) / (q[0] - p[0]);
                take(p[1] + t * (q[1] - p[1]));
            }
        }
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
        let first = self.vertices().first().copied().unwrap_or([T::zero(); 2]);
        let ymax = self.vertices().iter().fold(first[1], |m, p| m.larger(p[1]));
        let (mut lo, mut hi) = (first[0], first[0]);
        let mut any = false;
        for p in self.vertices() {
            if p[1] >= ymax - tol {
                if !any {
                    lo = p[0];
                    hi = p[0];
                    any = true;
                }
                lo = lo.smaller(p[0]);
                hi = hi.larger(p[0]);
            }
        }
        (ymax, lo, hi)
    }

    /// Whether `point` lies inside (within `tol` of every edge), for a counter-clockwise
    /// polygon.
    pub fn contains(&self, point: [T; 2], tol: T) -> bool {
        let vertices = self.vertices();
        let Some(first) = vertices.first() else {
            return false;
        };
        vertices.iter().enumerate().all(|(k, a)| {
            let b = vertices.get(k + 1).unwrap_or(first);
            let cross = (b[0] - a[0]) * (point[1] - a[1]) - (b[1] - a[1]) * (point[0] - a[0]);
            let len = ((b[0] - a[0]) * (b[0] - a[0]) + (b[1] - a[1]) * (b[1] - a[1])).square_root();
            cross >= -tol * len
        })
    }
}

/// Clips `poly` by every half-plane `a x + b y + c ≥ −tol` of `planes` and returns the buffer
/// that holds the result (`poly` or `scratch`: the two swap roles at each clip, by reference,
/// so no polygon is ever copied). A plane that keeps every vertex leaves the polygon as it
/// is and costs only its side tests; an empty result ends the clipping.
pub fn clip_all<'a, T: Real>(
    poly: &'a mut Polygon<T>,
    scratch: &'a mut Polygon<T>,
    planes: impl Iterator<Item = (T, T, T, T)>,
) -> &'a Polygon<T> {
    let (mut src, mut dst) = (poly, scratch);
    for (a, b, c, tol) in planes {
        if src.keeps_every_vertex(a, b, c, tol) {
            continue;
        }
        src.clip_into(dst, a, b, c, tol);
        core::mem::swap(&mut src, &mut dst);
        if src.is_empty() {
            break;
        }
    }
    src
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_clipped_unit_square_keeps_its_upper_left_triangle() {
        let mut p = Polygon::<f64>::rectangle(0.0, 1.0, 0.0, 1.0);
        let mut s = Polygon::empty();
        let p = clip_all(&mut p, &mut s, [(-1.0, 1.0, 0.0, 0.0)].into_iter());
        assert_eq!(p.vertices().len(), 3);
        assert_eq!(p.x_range(), (0.0, 1.0));
        assert!((p.max_y_at(0.25) - 1.0).abs() < 1e-15);
        let (ymax, lo, hi) = p.top(1e-12);
        assert_eq!((ymax, lo, hi), (1.0, 0.0, 1.0));
        assert!(p.contains([0.2, 0.8], 0.0) && !p.contains([0.8, 0.2], 1e-12));
    }

    #[test]
    fn clipping_everything_away_leaves_nothing() {
        let mut p = Polygon::<f64>::rectangle(0.0, 1.0, 0.0, 1.0);
        let mut s = Polygon::empty();
        let p = clip_all(
            &mut p,
            &mut s,
            [(1.0, 0.0, -2.0, 0.0), (0.0, 1.0, 0.0, 0.0)].into_iter(),
        );
        assert!(p.is_empty());
    }

    #[test]
    fn two_clips_give_the_quarter_whichever_buffer_holds_it() {
        let mut p = Polygon::<f64>::rectangle(-1.0, 1.0, -1.0, 1.0);
        let mut s = Polygon::empty();
        let q = clip_all(
            &mut p,
            &mut s,
            [(1.0, 0.0, 0.0, 0.0), (0.0, 1.0, 0.0, 0.0)].into_iter(),
        );
        // The quarter [0, 1]².
        assert_eq!(q.x_range(), (0.0, 1.0));
        assert_eq!(q.top(1e-12).0, 1.0);
        assert_eq!(q.vertices().len(), 4);
    }

    #[test]
    fn a_plane_that_keeps_every_vertex_changes_nothing_and_one_that_cuts_clips() {
        // Skipping a plane must give what clipping by it gives: the same vertices in order.
        let square = Polygon::<f64>::rectangle(0.0, 1.0, 0.0, 1.0);
        let mut clipped = Polygon::empty();
        square.clip_into(&mut clipped, 1.0, 1.0, 0.5, 0.0);
        assert_eq!(clipped, square);
        let (mut p, mut s) = (square, Polygon::empty());
        let q = clip_all(
            &mut p,
            &mut s,
            [
                (1.0, 1.0, 0.5, 0.0),
                (-1.0, 0.0, 0.5, 0.0),
                (0.0, -1.0, 2.0, 0.0),
            ]
            .into_iter(),
        );
        // Only x ≤ 0.5 cuts: [0, 0.5] × [0, 1], one clip (in the scratch buffer).
        assert_eq!(q.x_range(), (0.0, 0.5));
        assert_eq!(q.vertices().len(), 4);
        assert_eq!(q.top(0.0), (1.0, 0.0, 0.5));
    }
}
