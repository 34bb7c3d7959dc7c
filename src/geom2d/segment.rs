//! The one segment type every stage shares.

use super::{Arc, BBox, Cubic, Line, Point, Vec2};

#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Segment {
    Line(Line),
    Arc(Arc),
    Cubic(Cubic),
}

macro_rules! dispatch {
    ($s:expr, $x:ident => $e:expr) => {
        match $s {
            Segment::Line($x) => $e,
            Segment::Arc($x) => $e,
            Segment::Cubic($x) => $e,
        }
    };
}

impl Segment {
    /// The segment from `a` to `b` with a bulge polyline vertex's `bulge` (the tangent of a
    /// quarter of the arc's sweep, counter-clockwise positive; 0: a line); None for a chord
    /// shorter than 1e-12 mm.
    pub fn from_bulge(a: Point, b: Point, bulge: f64) -> Option<Segment> {
        let chord = b - a;
        let c = chord.hypot();
        if c.is_nan() || c <= 1e-12 {
            return None;
        }
        if bulge.abs() < 1e-12 {
            return Some(Segment::line(a, b));
        }
        let sweep = 4.0 * bulge.atan();
        let half = 0.5 * sweep;
        let r = c / (2.0 * half.sin().abs());
        let n = Vec2::new(-chord.y, chord.x) / c;
        let mid = a.midpoint(b);
        let center = mid + n * (r * half.cos() * sweep.signum());
        Some(Segment::Arc(Arc::new(
            center,
            r,
            (a - center).atan2(),
            sweep,
        )))
    }
    pub fn line(from: Point, to: Point) -> Segment {
        Segment::Line(Line::new(from, to))
    }
    pub fn start(&self) -> Point {
        match self {
            Segment::Line(l) => l.from,
            Segment::Arc(a) => a.from(),
            Segment::Cubic(c) => c.p[0],
        }
    }
    pub fn end(&self) -> Point {
        match self {
            Segment::Line(l) => l.to,
            Segment::Arc(a) => a.to(),
            Segment::Cubic(c) => c.p[3],
        }
    }
    /// Point at parameter t in [0, 1].
    pub fn eval(&self, t: f64) -> Point {
        dispatch!(self, s => s.eval(t))
    }
    /// Derivative with respect to t.
    pub fn deriv(&self, t: f64) -> Vec2 {
        dispatch!(self, s => s.deriv(t))
    }
    /// Unit tangent at t (zero for a degenerate segment).
    pub fn tangent(&self, t: f64) -> Vec2 {
        let d = self.deriv(t);
        let l = d.hypot();
        if l > 0.0 { d / l } else { Vec2::ZERO }
    }
    /// Exact length (cubics to 1e-12 relative).
    pub fn length(&self) -> f64 {
        dispatch!(self, s => s.length())
    }
    pub fn reversed(&self) -> Segment {
        match self {
            Segment::Line(l) => Segment::Line(l.reversed()),
            Segment::Arc(a) => Segment::Arc(a.reversed()),
            Segment::Cubic(c) => Segment::Cubic(c.reversed()),
        }
    }
    pub fn subsegment(&self, t0: f64, t1: f64) -> Segment {
        match self {
            Segment::Line(l) => Segment::Line(l.subsegment(t0, t1)),
            Segment::Arc(a) => Segment::Arc(a.subsegment(t0, t1)),
            Segment::Cubic(c) => Segment::Cubic(c.subsegment(t0, t1)),
        }
    }
    pub fn split(&self, t: f64) -> (Segment, Segment) {
        (self.subsegment(0.0, t), self.subsegment(t, 1.0))
    }
    pub fn bbox(&self) -> BBox {
        dispatch!(self, s => s.bbox())
    }
    /// 1/2 * integral of (x dy - y dx) along the segment; summed over a closed chain this is
    /// its signed area (counter-clockwise positive).
    pub fn area_term(&self) -> f64 {
        dispatch!(self, s => s.area_term())
    }
    /// (t, distance) of the point nearest to `p`.
    pub fn nearest(&self, p: Point) -> (f64, f64) {
        dispatch!(self, s => s.nearest(p))
    }
    pub fn distance(&self, p: Point) -> f64 {
        self.nearest(p).1
    }
    pub fn kind(&self) -> &'static str {
        match self {
            Segment::Line(_) => "line",
            Segment::Arc(_) => "arc",
            Segment::Cubic(_) => "cubic",
        }
    }
    /// Calls `f` with points along the segment, start excluded, end included, such that the
    /// polyline through them stays within `tol` of the segment.
    pub fn flatten(&self, tol: f64, f: &mut impl FnMut(Point)) {
        let n = match self {
            Segment::Line(_) => 1,
            Segment::Arc(a) => a.pieces_for_tolerance(tol),
            Segment::Cubic(c) => {
                let [a, b, cc, d] = c.p;
                let (a, b, cc, d) = (a.to_vec2(), b.to_vec2(), cc.to_vec2(), d.to_vec2());
                let m = (a - b * 2.0 + cc).hypot().max((b - cc * 2.0 + d).hypot());
                // Uniform steps h: chord error <= h^2 / 8 * max|B''| <= h^2 / 8 * 6 m.
                let n = (6.0 * m / (8.0 * tol.max(1e-12))).sqrt().ceil();
                (n as usize).clamp(1, 100_000)
            }
        };
        for i in 1..=n {
            f(self.eval(i as f64 / n as f64));
        }
    }
    /// Points at `n` equal parameter steps, both ends included (n + 1 points).
    pub fn sample(&self, n: usize) -> Vec<Point> {
        (0..=n).map(|i| self.eval(i as f64 / n as f64)).collect()
    }
    /// Are all its defining numbers finite (points, centre, radius, angles)?
    pub fn is_finite(&self) -> bool {
        match self {
            Segment::Line(l) => l.from.is_finite() && l.to.is_finite(),
            Segment::Arc(a) => {
                a.center.is_finite()
                    && a.radius.is_finite()
                    && a.start_angle.is_finite()
                    && a.sweep.is_finite()
            }
            Segment::Cubic(c) => c.p.iter().all(|p| p.is_finite()),
        }
    }
    /// Translate by `d`.
    pub fn translated(&self, d: Vec2) -> Segment {
        match *self {
            Segment::Line(l) => Segment::Line(Line::new(l.from + d, l.to + d)),
            Segment::Arc(a) => {
                Segment::Arc(Arc::new(a.center + d, a.radius, a.start_angle, a.sweep))
            }
            Segment::Cubic(c) => {
                Segment::Cubic(Cubic::new(c.p[0] + d, c.p[1] + d, c.p[2] + d, c.p[3] + d))
            }
        }
    }
    /// Rotate about the origin by `angle` radians.
    pub fn rotated(&self, angle: f64) -> Segment {
        let (s, c) = angle.sin_cos();
        let r = |p: Point| Point::new(c * p.x - s * p.y, s * p.x + c * p.y);
        match *self {
            Segment::Line(l) => Segment::Line(Line::new(r(l.from), r(l.to))),
            Segment::Arc(a) => Segment::Arc(Arc::new(
                r(a.center),
                a.radius,
                a.start_angle + angle,
                a.sweep,
            )),
            Segment::Cubic(q) => {
                Segment::Cubic(Cubic::new(r(q.p[0]), r(q.p[1]), r(q.p[2]), r(q.p[3])))
            }
        }
    }
}

impl From<Line> for Segment {
    fn from(l: Line) -> Segment {
        Segment::Line(l)
    }
}
impl From<Arc> for Segment {
    fn from(a: Arc) -> Segment {
        Segment::Arc(a)
    }
}
impl From<Cubic> for Segment {
    fn from(c: Cubic) -> Segment {
        Segment::Cubic(c)
    }
}
