//! Straight segment.

use super::{BBox, Point, Vec2};

#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Line {
    pub from: Point,
    pub to: Point,
}

impl Line {
    pub fn new(from: Point, to: Point) -> Line {
        Line { from, to }
    }
    pub fn eval(&self, t: f64) -> Point {
        self.from.lerp(self.to, t)
    }
    /// Derivative with respect to t in [0, 1].
    pub fn deriv(&self, _t: f64) -> Vec2 {
        self.to - self.from
    }
    pub fn length(&self) -> f64 {
        (self.to - self.from).hypot()
    }
    pub fn reversed(&self) -> Line {
        Line::new(self.to, self.from)
    }
    pub fn subsegment(&self, t0: f64, t1: f64) -> Line {
        Line::new(self.eval(t0), self.eval(t1))
    }
    pub fn bbox(&self) -> BBox {
        let mut b = BBox::EMPTY;
        b.add(self.from);
        b.add(self.to);
        b
    }
    /// Contribution to the signed area of a closed chain: 1/2 * integral of (x dy - y dx).
    pub fn area_term(&self) -> f64 {
        0.5 * (self.from.x * self.to.y - self.to.x * self.from.y)
    }
    /// Parameter and distance of the point of the segment nearest to `p`.
    pub fn nearest(&self, p: Point) -> (f64, f64) {
        let d = self.to - self.from;
        let l2 = d.hypot2();
        let t = if l2 > 0.0 {
            ((p - self.from).dot(d) / l2).clamp(0.0, 1.0)
        } else {
            0.0
        };
        (t, (p - self.eval(t)).hypot())
    }
}
