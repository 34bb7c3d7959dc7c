//! Exact 2D segments of a 3D curve's projection onto the xy plane (for sections of vertical
//! extrusions, whose section is the profile curve itself).
//!
//! Lines stay lines, circles in horizontal planes stay arcs, polynomial B-splines of degree <= 3
//! are split into their Bezier pieces by knot insertion (quadratics degree-elevated) and are exact;
//! rational quadratic pieces that are circular arcs become arcs. Anything else (ellipses, tilted
//! circles, higher degrees, other rational pieces) is fitted with cubics within the tolerance.

use super::fit::{Source, fit_cubics};
use crate::brep::curve::Curve3;
use crate::geom2d::{Arc, Cubic, Point, Segment, Vec2};

fn xy(p: truck_base::cgmath64::Point3) -> Point {
    Point::new(p.x, p.y)
}

/// A curve's xy projection over [a, b] as a fitting source.
struct Proj<'a> {
    c: &'a Curve3,
    a: f64,
    b: f64,
}

impl Source for Proj<'_> {
    fn eval(&self, t: f64) -> (Point, Vec2) {
        let (p, d, _) = self.c.eval2(self.a + t * (self.b - self.a));
        (xy(p), Vec2::new(d.x, d.y) * (self.b - self.a))
    }
}

/// Segments of the xy projection of `c` from parameter `a` to `b` (b < a runs backwards).
/// Returns the largest deviation of a fitted span that missed `tol` (0 when none did).
pub fn profile_segments(c: &Curve3, a: f64, b: f64, tol: f64, out: &mut Vec<Segment>) -> f64 {
    let mut worst: f64 = 0.0;
    segments_into(c, a, b, tol, out, &mut worst);
    worst
}

fn segments_into(c: &Curve3, a: f64, b: f64, tol: f64, out: &mut Vec<Segment>, worst: &mut f64) {
    match c {
        Curve3::Line { .. } => out.push(Segment::line(xy(c.eval(a)), xy(c.eval(b)))),
        Curve3::Circle { f, r } if f.z.z.abs() > 1.0 - 1e-12 => {
            let center = Point::new(f.o.x, f.o.y);
            let pa = xy(c.eval(a));
            let a0 = (pa - center).atan2();
            let sweep = (b - a) * f.z.z.signum();
            out.push(Segment::Arc(Arc::new(center, *r, a0, sweep)));
        }
        Curve3::Polyline(pts) => {
            let n = pts.len();
            let (lo, hi) = (a.min(b), a.max(b));
            let mut ts = vec![lo];
            let mut k = lo.floor() + 1.0;
            while k < hi {
                ts.push(k);
                k += 1.0;
            }
            ts.push(hi);
            let _ = n;
            let mut segs: Vec<Segment> = ts
                .windows(2)
                .map(|w| Segment::line(xy(c.eval(w[0])), xy(c.eval(w[1]))))
                .collect();
            if b < a {
                segs.reverse();
                for s in segs.iter_mut() {
                    *s = s.reversed();
                }
            }
            out.extend(segs);
        }
        Curve3::Composite(parts) => {
            let (lo, hi) = (a.min(b), a.max(b));
            let mut segs = Vec::new();
            for (i, p) in parts.iter().enumerate() {
                let (s0, s1) = (i as f64, i as f64 + 1.0);
                let (x0, x1) = (lo.max(s0), hi.min(s1));
                if x1 <= x0 {
                    continue;
                }
                let k = p.t1 - p.t0;
                segments_into(
                    &p.curve,
                    p.t0 + (x0 - s0) * k,
                    p.t0 + (x1 - s0) * k,
                    tol,
                    &mut segs,
                    worst,
                );
            }
            if b < a {
                segs.reverse();
                for s in segs.iter_mut() {
                    *s = s.reversed();
                }
            }
            out.extend(segs);
        }
        Curve3::Nurbs(n) => {
            let (lo, hi) = (a.min(b), a.max(b));
            let mut segs = Vec::new();
            for piece in n.bezier_pieces(lo, hi) {
                *worst = worst.max(bezier_piece(&piece, tol, &mut segs));
            }
            if b < a {
                segs.reverse();
                for s in segs.iter_mut() {
                    *s = s.reversed();
                }
            }
            out.extend(segs);
        }
        _ => *worst = worst.max(fit_cubics(&Proj { c, a, b }, tol, out)),
    }
}

/// One Bezier piece (homogeneous control points) projected to xy, exactly where possible.
fn bezier_piece(h: &[[f64; 4]], tol: f64, out: &mut Vec<Segment>) -> f64 {
    let p: Vec<Point> = h
        .iter()
        .map(|c| Point::new(c[0] / c[3], c[1] / c[3]))
        .collect();
    let w: Vec<f64> = h.iter().map(|c| c[3]).collect();
    let rational = w.iter().any(|x| (x - w[0]).abs() > 1e-12 * w[0].abs());
    let deg = p.len() - 1;
    if !rational {
        match deg {
            1 => {
                out.push(Segment::line(p[0], p[1]));
                return 0.0;
            }
            2 => {
                let c = Cubic::new(
                    p[0],
                    p[0] + (p[1] - p[0]) * (2.0 / 3.0),
                    p[2] + (p[1] - p[2]) * (2.0 / 3.0),
                    p[2],
                );
                push_cubic(c, out);
                return 0.0;
            }
            3 => {
                push_cubic(Cubic::new(p[0], p[1], p[2], p[3]), out);
                return 0.0;
            }
            _ => {}
        }
    } else if deg == 2
        && let Some(a) = circular_arc(&p, &w)
    {
        out.push(Segment::Arc(a));
        return 0.0;
    }
    // Fit the exact rational / high-degree piece.
    struct Bz<'a>(&'a [[f64; 4]]);
    impl Source for Bz<'_> {
        fn eval(&self, t: f64) -> (Point, Vec2) {
            // de Casteljau on the homogeneous points, with the derivative from the last level
            let n = self.0.len() - 1;
            let mut q: Vec<[f64; 4]> = self.0.to_vec();
            for r in 1..n {
                for j in 0..=n - r {
                    q[j] = [0, 1, 2, 3].map(|m| (1.0 - t) * q[j][m] + t * q[j + 1][m]);
                }
            }
            let (a, b) = (q[0], q[1]);
            let pt = [0, 1, 2, 3].map(|m| (1.0 - t) * a[m] + t * b[m]);
            let dh = [0, 1, 2, 3].map(|m| n as f64 * (b[m] - a[m]));
            let wv = pt[3];
            let x = Point::new(pt[0] / wv, pt[1] / wv);
            let d = Vec2::new((dh[0] - x.x * dh[3]) / wv, (dh[1] - x.y * dh[3]) / wv);
            (x, d)
        }
    }
    fit_cubics(&Bz(h), tol, out)
}

fn push_cubic(c: Cubic, out: &mut Vec<Segment>) {
    if c.is_straight(1e-12) {
        out.push(Segment::line(c.p[0], c.p[3]));
    } else {
        out.push(Segment::Cubic(c));
    }
}

/// A rational quadratic Bezier that is a circular arc (to 1e-9 relative), as an arc.
fn circular_arc(p: &[Point], w: &[f64]) -> Option<Arc> {
    let (t0, t1) = (p[1] - p[0], p[2] - p[1]);
    let (l0, l1) = (t0.hypot(), t1.hypot());
    if l0 <= 0.0 || l1 <= 0.0 || (l0 - l1).abs() > 1e-9 * l0 {
        return None;
    }
    // Standard form weight: w1 / sqrt(w0 w2) = cos(half angle).
    let ws = w[1] / (w[0] * w[2]).sqrt();
    let cos_half = (t0.dot(p[2] - p[0])) / (l0 * (p[2] - p[0]).hypot());
    if (ws - cos_half).abs() > 1e-9 {
        return None;
    }
    // Centre: from p0 along the normal of t0.
    let n0 = Vec2::new(-t0.y, t0.x) / l0;
    let chord = p[2] - p[0];
    let k = chord.dot(chord) / (2.0 * n0.dot(chord));
    if !k.is_finite() {
        return None;
    }
    let center = p[0] + n0 * k;
    let r = (p[0] - center).hypot();
    let a0 = (p[0] - center).atan2();
    let mut sweep = (p[2] - center).atan2() - a0;
    let ccw = crate::geom2d::cross(t0, t1) > 0.0;
    let tau = std::f64::consts::TAU;
    if ccw {
        while sweep <= 0.0 {
            sweep += tau;
        }
    } else {
        while sweep >= 0.0 {
            sweep -= tau;
        }
    }
    let arc = Arc::new(center, r, a0, sweep);
    Some(arc)
}

/// Parameter of the point of `c` whose xy projection is nearest to `p` (within [a, b]).
pub fn project_xy(c: &Curve3, p: Point, a: f64, b: f64) -> f64 {
    let (lo, hi) = (a.min(b), a.max(b));
    let n = match c {
        Curve3::Nurbs(nc) => (nc.ctrl.len() * 8).clamp(16, 4000),
        Curve3::Polyline(pp) => pp.len() * 4,
        Curve3::Composite(pp) => pp.len() * 32,
        _ => 128,
    };
    let mut best = (lo, f64::INFINITY);
    for i in 0..=n {
        let t = lo + (hi - lo) * i as f64 / n as f64;
        let d = (xy(c.eval(t)) - p).hypot2();
        if d < best.1 {
            best = (t, d);
        }
    }
    let mut t = best.0;
    for _ in 0..40 {
        let (q, d1, d2) = c.eval2(t);
        let r = Vec2::new(q.x - p.x, q.y - p.y);
        let d1 = Vec2::new(d1.x, d1.y);
        let d2 = Vec2::new(d2.x, d2.y);
        let g = r.dot(d1);
        let hh = d1.dot(d1) + r.dot(d2);
        if hh.abs() < 1e-300 {
            break;
        }
        let nt = (t - g / hh).clamp(lo, hi);
        if (nt - t).abs() < 1e-15 * (1.0 + t.abs()) {
            t = nt;
            break;
        }
        t = nt;
    }
    t
}
