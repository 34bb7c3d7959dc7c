//! Where a straight line meets a segment: exact for lines and arcs (closed form), cubics by the
//! roots of the cubic polynomial n . (B(t) - a) = 0, polished by Newton steps to ~1e-13.

use super::{Point, Segment, Vec2, cross};

/// One meeting point of the line through `a`, `b` with a segment.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LineHit {
    /// Parameter on the segment, in [0, 1].
    pub t: f64,
    /// Parameter on the line: the point is `a + s (b - a)`.
    pub s: f64,
}

/// Parameters within this of [0, 1] count as on the segment (then clamped).
const PARAM_EPS: f64 = 1e-12;

/// Every point where the (infinite) line through `a` and `b` meets `seg`, appended to `out`.
/// Tangent contacts of arcs are reported once; a segment lying on the line reports nothing.
pub fn line_hits(a: Point, b: Point, seg: &Segment, out: &mut Vec<LineHit>) {
    let d = b - a;
    let l2 = d.hypot2();
    if l2.is_nan() || l2 <= 0.0 {
        return;
    }
    let s_of = |p: Point| (p - a).dot(d) / l2;
    match seg {
        Segment::Line(l) => {
            let e = l.to - l.from;
            let den = cross(d, e);
            if den == 0.0 {
                return;
            }
            // a + s d = from + t e
            let w = l.from - a;
            let t = cross(w, d) / den;
            if (-PARAM_EPS..=1.0 + PARAM_EPS).contains(&t) {
                let t = t.clamp(0.0, 1.0);
                out.push(LineHit {
                    t,
                    s: s_of(l.eval(t)),
                });
            }
        }
        Segment::Arc(arc) => {
            let len = l2.sqrt();
            let u = d / len;
            let h = cross(u, arc.center - a);
            let r = arc.radius;
            if h.abs() > r {
                return;
            }
            let sc = (arc.center - a).dot(u);
            let k = (r * r - h * h).max(0.0).sqrt();
            let mut push = |sl: f64| {
                let p = a + u * sl;
                if let Some(t) = arc.param_of_angle((p - arc.center).atan2()) {
                    out.push(LineHit { t, s: sl / len });
                }
            };
            push(sc - k);
            if k > 0.0 {
                push(sc + k);
            }
        }
        Segment::Cubic(c) => {
            let n = Vec2::new(-d.y, d.x);
            let [p0, p1, p2, p3] = c.p;
            let (p0, p1, p2, p3) = (p0.to_vec2(), p1.to_vec2(), p2.to_vec2(), p3.to_vec2());
            let c0 = n.dot(p0 - a.to_vec2());
            let c1 = n.dot((p1 - p0) * 3.0);
            let c2 = n.dot((p2 - p1 * 2.0 + p0) * 3.0);
            let c3 = n.dot(p3 - p2 * 3.0 + p1 * 3.0 - p0);
            let f = |t: f64| ((c3 * t + c2) * t + c1) * t + c0;
            let df = |t: f64| (3.0 * c3 * t + 2.0 * c2) * t + c1;
            for mut t in kurbo::common::solve_cubic(c0, c1, c2, c3) {
                if !(-1e-9..=1.0 + 1e-9).contains(&t) {
                    continue;
                }
                for _ in 0..3 {
                    let g = df(t);
                    if g == 0.0 {
                        break;
                    }
                    let nt = t - f(t) / g;
                    if !nt.is_finite() {
                        break;
                    }
                    t = nt;
                }
                let t = t.clamp(0.0, 1.0);
                if out.iter().any(|h| (h.t - t).abs() < 1e-12) {
                    continue;
                }
                out.push(LineHit {
                    t,
                    s: s_of(c.eval(t)),
                });
            }
        }
    }
}

/// Does the straight segment from `a` to `b` touch or cross `seg`?
pub fn segment_meets(a: Point, b: Point, seg: &Segment) -> bool {
    let mut hits = Vec::new();
    line_hits(a, b, seg, &mut hits);
    hits.iter()
        .any(|h| (-PARAM_EPS..=1.0 + PARAM_EPS).contains(&h.s))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geom2d::{Arc, Cubic};

    #[test]
    fn line_arc_cubic_hits_lie_on_both() {
        let a = Point::new(-5.0, 0.3);
        let b = Point::new(5.0, 0.7);
        let segs = [
            Segment::line(Point::new(0.0, -2.0), Point::new(1.0, 3.0)),
            Segment::Arc(Arc::circle(Point::new(0.5, 0.5), 2.0, 0.1, true)),
            Segment::Arc(Arc::new(Point::new(0.5, 0.5), 2.0, -1.0, -2.5)),
            Segment::Cubic(Cubic::new(
                Point::new(-3.0, -2.0),
                Point::new(-1.0, 6.0),
                Point::new(1.0, -6.0),
                Point::new(3.0, 2.0),
            )),
        ];
        let counts = [1, 2, 1, 3];
        for (seg, n) in segs.iter().zip(counts) {
            let mut out = Vec::new();
            line_hits(a, b, seg, &mut out);
            assert_eq!(out.len(), n, "{seg:?}");
            for h in out {
                let p = seg.eval(h.t);
                let q = a.lerp(b, h.s);
                assert!((p - q).hypot() < 1e-10, "{p:?} {q:?}");
            }
        }
    }
}
