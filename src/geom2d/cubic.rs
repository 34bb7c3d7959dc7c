//! Cubic Bezier segment.

use super::{BBox, Point, Vec2};
use kurbo::{
    CubicBez, ParamCurve, ParamCurveArclen, ParamCurveArea, ParamCurveExtrema, ParamCurveNearest,
};

#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Cubic {
    pub p: [Point; 4],
}

/// 16-point Gauss-Legendre nodes and weights on [-1, 1] (symmetric half).
const GL16: [(f64, f64); 8] = [
    (0.0950125098376374, 0.1894506104550685),
    (0.2816035507792589, 0.1826034150449236),
    (0.4580167776572274, 0.1691565193950025),
    (0.6178762444026438, 0.1495959888165767),
    (0.755_404_408_355_003, 0.1246289712555339),
    (0.8656312023878318, 0.0951585116824928),
    (0.9445750230732326, 0.0622535239386479),
    (0.9894009349916499, 0.0271524594117541),
];

impl Cubic {
    pub fn new(p0: Point, p1: Point, p2: Point, p3: Point) -> Cubic {
        Cubic {
            p: [p0, p1, p2, p3],
        }
    }
    pub fn kurbo(&self) -> CubicBez {
        CubicBez::new(self.p[0], self.p[1], self.p[2], self.p[3])
    }
    pub fn from_kurbo(c: CubicBez) -> Cubic {
        Cubic::new(c.p0, c.p1, c.p2, c.p3)
    }
    pub fn eval(&self, t: f64) -> Point {
        let mt = 1.0 - t;
        let [a, b, c, d] = self.p;
        (a.to_vec2() * (mt * mt * mt)
            + b.to_vec2() * (3.0 * mt * mt * t)
            + c.to_vec2() * (3.0 * mt * t * t)
            + d.to_vec2() * (t * t * t))
            .to_point()
    }
    pub fn deriv(&self, t: f64) -> Vec2 {
        let mt = 1.0 - t;
        let [a, b, c, d] = self.p;
        (b - a) * (3.0 * mt * mt) + (c - b) * (6.0 * mt * t) + (d - c) * (3.0 * t * t)
    }
    pub fn deriv2(&self, t: f64) -> Vec2 {
        let [a, b, c, d] = self.p;
        let e = c.to_vec2() - b.to_vec2() * 2.0 + a.to_vec2();
        let f = d.to_vec2() - c.to_vec2() * 2.0 + b.to_vec2();
        e * (6.0 * (1.0 - t)) + f * (6.0 * t)
    }
    /// Arc length over [t0, t1] by adaptive Gauss-Legendre quadrature, to `rel_acc` relative.
    pub fn arclen_range(&self, t0: f64, t1: f64, rel_acc: f64) -> f64 {
        fn gl(c: &Cubic, a: f64, b: f64) -> f64 {
            let h = 0.5 * (b - a);
            let m = 0.5 * (a + b);
            let mut s = 0.0;
            for &(x, w) in GL16.iter() {
                s += w * (c.deriv(m - h * x).hypot() + c.deriv(m + h * x).hypot());
            }
            s * h
        }
        fn rec(c: &Cubic, a: f64, b: f64, whole: f64, acc: f64, depth: u32) -> f64 {
            let m = 0.5 * (a + b);
            let l = gl(c, a, m);
            let r = gl(c, m, b);
            if depth == 0 || ((l + r) - whole).abs() <= acc {
                l + r
            } else {
                rec(c, a, m, l, acc * 0.5, depth - 1) + rec(c, m, b, r, acc * 0.5, depth - 1)
            }
        }
        let whole = gl(self, t0, t1);
        let acc = (whole.abs() * rel_acc).max(1e-15);
        rec(self, t0, t1, whole, acc, 24)
    }
    /// Exact arc length (to 1e-12 relative).
    pub fn length(&self) -> f64 {
        self.arclen_range(0.0, 1.0, 1e-12)
    }
    pub fn reversed(&self) -> Cubic {
        Cubic::new(self.p[3], self.p[2], self.p[1], self.p[0])
    }
    pub fn subsegment(&self, t0: f64, t1: f64) -> Cubic {
        Cubic::from_kurbo(self.kurbo().subsegment(t0..t1))
    }
    pub fn bbox(&self) -> BBox {
        let r = self.kurbo().bounding_box();
        BBox {
            min: Point::new(r.x0, r.y0),
            max: Point::new(r.x1, r.y1),
        }
    }
    /// Contribution to the signed area of a closed chain: 1/2 * integral of (x dy - y dx).
    pub fn area_term(&self) -> f64 {
        // kurbo's signed_area is the area between the curve and the origin with the same sign
        // convention (counter-clockwise positive).
        self.kurbo().signed_area()
    }
    /// Parameter and distance of the nearest point, to 1e-12 mm.
    pub fn nearest(&self, p: Point) -> (f64, f64) {
        let n = self.kurbo().nearest(p, 1e-12);
        (n.t, n.distance_sq.sqrt())
    }
    /// Ratio of the largest to the smallest parameter speed |B'(t)| over [0, 1] (sampled).
    pub fn speed_ratio(&self) -> f64 {
        let mut lo = f64::INFINITY;
        let mut hi: f64 = 0.0;
        for i in 0..=64 {
            let s = self.deriv(i as f64 / 64.0).hypot();
            lo = lo.min(s);
            hi = hi.max(s);
        }
        if lo <= 0.0 { f64::INFINITY } else { hi / lo }
    }
    /// Arc length parameter inverse: t with arclen(0, t) = s, to `acc` mm.
    pub fn inv_arclen(&self, s: f64, acc: f64) -> f64 {
        self.kurbo().inv_arclen(s, acc)
    }
    /// Is this cubic a straight segment (all control points within `tol` of the chord)?
    pub fn is_straight(&self, tol: f64) -> bool {
        let l = super::Line::new(self.p[0], self.p[3]);
        l.nearest(self.p[1]).1 <= tol && l.nearest(self.p[2]).1 <= tol
    }
}

/// The cubic from `a` to `b` with handles along the unit tangents `ta` (leaving `a`) and `tb`
/// (arriving at `b`) whose lengths fit the points `(u, q)` best in least squares (q close to
/// B(u)). None when the system is singular or a handle length is not positive and finite.
pub fn fit_handles(
    a: Point,
    ta: Vec2,
    b: Point,
    tb: Vec2,
    pts: impl IntoIterator<Item = (f64, Point)>,
) -> Option<Cubic> {
    let (mut m00, mut m01, mut m11, mut r0, mut r1) = (0.0, 0.0, 0.0, 0.0, 0.0);
    for (u, q) in pts {
        let mu = 1.0 - u;
        let base = a.to_vec2() * (mu * mu * mu + 3.0 * mu * mu * u)
            + b.to_vec2() * (3.0 * mu * u * u + u * u * u);
        let ea = ta * (3.0 * mu * mu * u);
        let eb = tb * (-3.0 * mu * u * u);
        let d = q.to_vec2() - base;
        m00 += ea.dot(ea);
        m01 += ea.dot(eb);
        m11 += eb.dot(eb);
        r0 += ea.dot(d);
        r1 += eb.dot(d);
    }
    let det = m00 * m11 - m01 * m01;
    if det.abs() < 1e-300 {
        return None;
    }
    let alpha = (r0 * m11 - r1 * m01) / det;
    let beta = (m00 * r1 - m01 * r0) / det;
    if !(alpha > 0.0 && beta > 0.0 && alpha.is_finite() && beta.is_finite()) {
        return None;
    }
    Some(Cubic::new(a, a + ta * alpha, b - tb * beta, b))
}
