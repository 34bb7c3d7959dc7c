//! Circular arc: centre, radius, start angle and signed sweep (positive = counter-clockwise).

use super::{BBox, Point, Vec2};
use std::f64::consts::{PI, TAU};

#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Arc {
    pub center: Point,
    pub radius: f64,
    /// Angle of the start point, radians.
    pub start_angle: f64,
    /// Signed sweep, radians: positive counter-clockwise, |sweep| <= 2 pi.
    pub sweep: f64,
}

impl Arc {
    pub fn new(center: Point, radius: f64, start_angle: f64, sweep: f64) -> Arc {
        Arc {
            center,
            radius,
            start_angle,
            sweep,
        }
    }

    /// Full circle starting at `start_angle`.
    pub fn circle(center: Point, radius: f64, start_angle: f64, ccw: bool) -> Arc {
        Arc::new(center, radius, start_angle, if ccw { TAU } else { -TAU })
    }

    /// Arc from `from` to `to` around `center`, in the given direction. The radius is the
    /// distance from the centre to `from`; `to` is only used for its angle. Equal angles give a
    /// full circle when `full_if_equal`, otherwise a zero sweep.
    pub fn from_points(
        center: Point,
        from: Point,
        to: Point,
        ccw: bool,
        full_if_equal: bool,
    ) -> Arc {
        let a0 = (from - center).atan2();
        let a1 = (to - center).atan2();
        let mut sweep = a1 - a0;
        if ccw {
            while sweep < 0.0 {
                sweep += TAU;
            }
            while sweep > TAU {
                sweep -= TAU;
            }
        } else {
            while sweep > 0.0 {
                sweep -= TAU;
            }
            while sweep < -TAU {
                sweep += TAU;
            }
        }
        if sweep.abs() < 1e-15 && full_if_equal {
            sweep = if ccw { TAU } else { -TAU };
        }
        Arc::new(center, (from - center).hypot(), a0, sweep)
    }

    pub fn ccw(&self) -> bool {
        self.sweep > 0.0
    }
    pub fn end_angle(&self) -> f64 {
        self.start_angle + self.sweep
    }
    pub fn point_at_angle(&self, a: f64) -> Point {
        self.center + Vec2::new(a.cos(), a.sin()) * self.radius
    }
    pub fn from(&self) -> Point {
        self.point_at_angle(self.start_angle)
    }
    pub fn to(&self) -> Point {
        self.point_at_angle(self.end_angle())
    }
    pub fn eval(&self, t: f64) -> Point {
        self.point_at_angle(self.start_angle + t * self.sweep)
    }
    pub fn deriv(&self, t: f64) -> Vec2 {
        let a = self.start_angle + t * self.sweep;
        Vec2::new(-a.sin(), a.cos()) * (self.radius * self.sweep)
    }
    pub fn length(&self) -> f64 {
        self.radius * self.sweep.abs()
    }
    pub fn is_full_circle(&self) -> bool {
        (self.sweep.abs() - TAU).abs() < 1e-12
    }
    pub fn reversed(&self) -> Arc {
        Arc::new(self.center, self.radius, self.end_angle(), -self.sweep)
    }
    pub fn subsegment(&self, t0: f64, t1: f64) -> Arc {
        Arc::new(
            self.center,
            self.radius,
            self.start_angle + t0 * self.sweep,
            (t1 - t0) * self.sweep,
        )
    }
    /// Parameter t in [0, 1] of the angle `a` along this arc, if it lies on it.
    pub fn param_of_angle(&self, a: f64) -> Option<f64> {
        let mut d = a - self.start_angle;
        if self.sweep >= 0.0 {
            d = d.rem_euclid(TAU);
        } else {
            d = -(-d).rem_euclid(TAU);
        }
        let t = d / self.sweep;
        if (0.0..=1.0).contains(&t) {
            Some(t)
        } else if self.is_full_circle() {
            Some(0.0)
        } else {
            None
        }
    }
    pub fn bbox(&self) -> BBox {
        let mut b = BBox::EMPTY;
        b.add(self.from());
        b.add(self.to());
        for k in 0..4 {
            let a = k as f64 * PI / 2.0;
            if self.param_of_angle(a).is_some() {
                b.add(self.point_at_angle(a));
            }
        }
        b
    }
    /// Contribution to the signed area of a closed chain: 1/2 * integral of (x dy - y dx).
    pub fn area_term(&self) -> f64 {
        let (cx, cy, r) = (self.center.x, self.center.y, self.radius);
        let (a0, a1) = (self.start_angle, self.end_angle());
        0.5 * (r * cx * (a1.sin() - a0.sin()) - r * cy * (a1.cos() - a0.cos()) + r * r * self.sweep)
    }
    /// Parameter and distance of the point of the arc nearest to `p`.
    pub fn nearest(&self, p: Point) -> (f64, f64) {
        let v = p - self.center;
        let mut best = (0.0, (p - self.from()).hypot());
        let de = (p - self.to()).hypot();
        if de < best.1 {
            best = (1.0, de);
        }
        if v.hypot() > 0.0
            && let Some(t) = self.param_of_angle(v.atan2())
        {
            let d = (v.hypot() - self.radius).abs();
            if d < best.1 {
                best = (t, d);
            }
        }
        best
    }
    /// Number of equal pieces whose chords stay within `tol` of the arc.
    pub fn pieces_for_tolerance(&self, tol: f64) -> usize {
        if self.radius <= tol {
            return 1;
        }
        let max_step = 2.0 * (1.0 - tol / self.radius).clamp(-1.0, 1.0).acos();
        let n = (self.sweep.abs() / max_step.max(1e-9)).ceil();
        (n as usize).max(1)
    }
}
