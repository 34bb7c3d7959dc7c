//! 3D curves as STEP defines them, each with STEP's own parametrisation.

use super::frame::{Frame, Transform};
use super::nurbs::Nurbs3;
use std::f64::consts::TAU;
use std::sync::Arc;
use truck_base::cgmath64::{InnerSpace, Point3, Vector3};

#[derive(Clone, Debug)]
pub enum Curve3 {
    /// p(t) = o + t d (d carries the VECTOR magnitude).
    Line {
        o: Point3,
        d: Vector3,
    },
    /// p(t) = o + r (cos t x + sin t y), t in radians.
    Circle {
        f: Frame,
        r: f64,
    },
    /// p(t) = o + a cos t x + b sin t y.
    Ellipse {
        f: Frame,
        a: f64,
        b: f64,
    },
    /// p(t) = o + a cosh t x + b sinh t y.
    Hyperbola {
        f: Frame,
        a: f64,
        b: f64,
    },
    /// p(t) = o + focal t^2 x + 2 focal t y.
    Parabola {
        f: Frame,
        focal: f64,
    },
    Nurbs(Arc<Nurbs3>),
    /// Vertices; t in [0, n-1], piece i on [i, i+1].
    Polyline(Arc<Vec<Point3>>),
    /// Pieces one after another; t in [0, n], piece i on [i, i+1].
    Composite(Arc<Vec<CompositePart>>),
}

/// One piece of a composite curve: `curve` from `t0` to `t1` (t1 < t0 runs it backwards).
#[derive(Clone, Debug)]
pub struct CompositePart {
    pub curve: Curve3,
    pub t0: f64,
    pub t1: f64,
}

impl Curve3 {
    /// Point, first and second derivative at t.
    pub fn eval2(&self, t: f64) -> (Point3, Vector3, Vector3) {
        match self {
            Curve3::Line { o, d } => (o + d * t, *d, Vector3::new(0.0, 0.0, 0.0)),
            Curve3::Circle { f, r } => {
                let (s, c) = t.sin_cos();
                (
                    f.o + (f.x * c + f.y * s) * *r,
                    (f.y * c - f.x * s) * *r,
                    -(f.x * c + f.y * s) * *r,
                )
            }
            Curve3::Ellipse { f, a, b } => {
                let (s, c) = t.sin_cos();
                (
                    f.o + f.x * (a * c) + f.y * (b * s),
                    f.y * (b * c) - f.x * (a * s),
                    -(f.x * (a * c) + f.y * (b * s)),
                )
            }
            Curve3::Hyperbola { f, a, b } => {
                let (ch, sh) = (t.cosh(), t.sinh());
                (
                    f.o + f.x * (a * ch) + f.y * (b * sh),
                    f.x * (a * sh) + f.y * (b * ch),
                    f.x * (a * ch) + f.y * (b * sh),
                )
            }
            Curve3::Parabola { f, focal } => (
                f.o + f.x * (focal * t * t) + f.y * (2.0 * focal * t),
                f.x * (2.0 * focal * t) + f.y * (2.0 * focal),
                f.x * (2.0 * focal),
            ),
            Curve3::Nurbs(n) => {
                let (a, b) = n.domain();
                n.eval2(t.clamp(a, b))
            }
            Curve3::Polyline(pts) => {
                let n = pts.len();
                if n < 2 {
                    return (
                        pts.first().copied().unwrap_or(Point3::new(0.0, 0.0, 0.0)),
                        Vector3::new(0.0, 0.0, 0.0),
                        Vector3::new(0.0, 0.0, 0.0),
                    );
                }
                let i = (t.floor().max(0.0) as usize).min(n - 2);
                let d = pts[i + 1] - pts[i];
                (pts[i] + d * (t - i as f64), d, Vector3::new(0.0, 0.0, 0.0))
            }
            Curve3::Composite(parts) => {
                let n = parts.len();
                if n == 0 {
                    return (
                        Point3::new(0.0, 0.0, 0.0),
                        Vector3::new(0.0, 0.0, 0.0),
                        Vector3::new(0.0, 0.0, 0.0),
                    );
                }
                let i = (t.floor().max(0.0) as usize).min(n - 1);
                let part = &parts[i];
                let s = t - i as f64;
                let k = part.t1 - part.t0;
                let (p, d1, d2) = part.curve.eval2(part.t0 + s * k);
                (p, d1 * k, d2 * (k * k))
            }
        }
    }
    pub fn eval(&self, t: f64) -> Point3 {
        self.eval2(t).0
    }
    pub fn deriv(&self, t: f64) -> Vector3 {
        self.eval2(t).1
    }
    /// Natural parameter domain (infinite for lines and open conics).
    pub fn domain(&self) -> (f64, f64) {
        match self {
            Curve3::Line { .. } | Curve3::Hyperbola { .. } | Curve3::Parabola { .. } => {
                (f64::NEG_INFINITY, f64::INFINITY)
            }
            Curve3::Circle { .. } | Curve3::Ellipse { .. } => (0.0, TAU),
            Curve3::Nurbs(n) => n.domain(),
            Curve3::Polyline(p) => (0.0, (p.len().max(1) - 1) as f64),
            Curve3::Composite(p) => (0.0, p.len() as f64),
        }
    }
    /// Period of a periodic curve.
    pub fn period(&self) -> Option<f64> {
        match self {
            Curve3::Circle { .. } | Curve3::Ellipse { .. } => Some(TAU),
            _ => None,
        }
    }
    /// The period of the curve as a parameter of a surface swept from it: [`Curve3::period`],
    /// or for a B-spline whose ends meet (a closed profile, periodic or clamped) the length of
    /// its domain. A surface of extrusion or revolution of such a profile closes on itself.
    pub fn sweep_period(&self) -> Option<f64> {
        if let Some(p) = self.period() {
            return Some(p);
        }
        match self {
            Curve3::Nurbs(_) => {
                let (a, b) = self.domain();
                let (pa, pb) = (self.eval(a), self.eval(b));
                let scale = 1.0 + pa.x.abs().max(pa.y.abs()).max(pa.z.abs());
                ((pa - pb).magnitude() <= 1e-9 * scale && b > a).then_some(b - a)
            }
            _ => None,
        }
    }
    /// Is the curve closed over its natural domain (first point = last point)?
    pub fn is_closed(&self, tol: f64) -> bool {
        match self {
            Curve3::Circle { .. } | Curve3::Ellipse { .. } => true,
            Curve3::Line { .. } | Curve3::Hyperbola { .. } | Curve3::Parabola { .. } => false,
            _ => {
                let (a, b) = self.domain();
                (self.eval(a) - self.eval(b)).magnitude() <= tol
            }
        }
    }
    /// Parameter of the point of the curve nearest to `p`, searched within [a, b] (for periodic
    /// curves the result lies in [a, a + period)).
    pub fn project(&self, p: Point3, a: f64, b: f64) -> f64 {
        match self {
            Curve3::Line { o, d } => (p - o).dot(*d) / d.magnitude2(),
            Curve3::Circle { f, .. } => {
                let l = f.local(p);
                wrap_from(l.y.atan2(l.x), a)
            }
            Curve3::Ellipse { f, a: ea, b: eb } => {
                let l = f.local(p);
                // Start from the angle of the scaled point, then Newton.
                let t0 = wrap_from((l.y / eb).atan2(l.x / ea), a);
                wrap_from(
                    self.newton_project(p, t0, f64::NEG_INFINITY, f64::INFINITY),
                    a,
                )
            }
            // Unbounded conics: start from the parameter of the point's local y (exact on the
            // curve), then Newton; sampling an infinite domain finds nothing near a far vertex.
            Curve3::Hyperbola { f, b: hb, .. } => {
                let t0 = (f.local(p).y / hb).asinh();
                self.newton_project(p, t0, f64::NEG_INFINITY, f64::INFINITY)
            }
            Curve3::Parabola { f, focal } => {
                let t0 = f.local(p).y / (2.0 * focal);
                self.newton_project(p, t0, f64::NEG_INFINITY, f64::INFINITY)
            }
            _ => {
                let (da, db) = self.domain();
                let lo = if a.is_finite() { a.max(da) } else { da };
                let hi = if b.is_finite() { b.min(db) } else { db };
                let (lo, hi) = if lo.is_finite() && hi.is_finite() {
                    (lo, hi)
                } else {
                    (-1e3, 1e3)
                };
                // Coarse samples, then Newton from the best one.
                let n = match self {
                    Curve3::Nurbs(c) => (c.ctrl.len() * 8).clamp(16, 2000),
                    Curve3::Polyline(p) => p.len() * 2,
                    Curve3::Composite(p) => p.len() * 16,
                    _ => 64,
                };
                let mut best = (lo, f64::INFINITY);
                for i in 0..=n {
                    let t = lo + (hi - lo) * i as f64 / n as f64;
                    let d = (self.eval(t) - p).magnitude2();
                    if d < best.1 {
                        best = (t, d);
                    }
                }
                self.newton_project(p, best.0, lo, hi)
            }
        }
    }

    fn newton_project(&self, p: Point3, mut t: f64, lo: f64, hi: f64) -> f64 {
        for _ in 0..30 {
            let (q, d1, d2) = self.eval2(t);
            let r = q - p;
            let g = r.dot(d1);
            let h = d1.magnitude2() + r.dot(d2);
            if h.abs() < 1e-300 {
                break;
            }
            let step = g / h;
            let nt = (t - step).clamp(lo, hi);
            if (nt - t).abs() < 1e-15 * (1.0 + t.abs()) {
                t = nt;
                break;
            }
            t = nt;
        }
        t
    }

    pub fn transformed(&self, tr: &Transform) -> Curve3 {
        match self {
            Curve3::Line { o, d } => Curve3::Line {
                o: tr.point(*o),
                d: tr.vector(*d),
            },
            Curve3::Circle { f, r } => Curve3::Circle {
                f: f.transformed(tr),
                r: r * tr.scale(),
            },
            Curve3::Ellipse { f, a, b } => Curve3::Ellipse {
                f: f.transformed(tr),
                a: a * tr.scale(),
                b: b * tr.scale(),
            },
            Curve3::Hyperbola { f, a, b } => Curve3::Hyperbola {
                f: f.transformed(tr),
                a: a * tr.scale(),
                b: b * tr.scale(),
            },
            Curve3::Parabola { f, focal } => Curve3::Parabola {
                f: f.transformed(tr),
                focal: focal * tr.scale(),
            },
            Curve3::Nurbs(n) => {
                let mut m = (**n).clone();
                m.transform(|p| tr.point(p));
                Curve3::Nurbs(Arc::new(m))
            }
            Curve3::Polyline(p) => {
                Curve3::Polyline(Arc::new(p.iter().map(|q| tr.point(*q)).collect()))
            }
            Curve3::Composite(p) => Curve3::Composite(Arc::new(
                p.iter()
                    .map(|c| CompositePart {
                        curve: c.curve.transformed(tr),
                        t0: c.t0,
                        t1: c.t1,
                    })
                    .collect(),
            )),
        }
    }

    /// Frames and frames' scale: the frame of a conic (None for other curves).
    pub fn frame(&self) -> Option<&Frame> {
        match self {
            Curve3::Circle { f, .. }
            | Curve3::Ellipse { f, .. }
            | Curve3::Hyperbola { f, .. }
            | Curve3::Parabola { f, .. } => Some(f),
            _ => None,
        }
    }
}

/// `a` shifted by whole turns into [from, from + 2 pi).
pub fn wrap_from(a: f64, from: f64) -> f64 {
    if !from.is_finite() {
        return a;
    }
    let mut x = (a - from).rem_euclid(TAU) + from;
    if x >= from + TAU {
        x -= TAU;
    }
    x
}

#[cfg(test)]
mod tests {
    use super::*;
    use truck_base::cgmath64::EuclideanSpace;

    /// Far along a hyperbola or a parabola (an edge where a plane cuts a cone, written by OCCT
    /// with a semi-axis of 74 mm), projection finds the point's parameter: a coarse sampling of
    /// the unbounded domain does not.
    #[test]
    fn unbounded_conics_project_far_points_exactly() {
        let f = Frame::from_axis_ref(
            Point3::new(-7.75, 0.0, 133.2),
            Some(Vector3::new(1.0, 0.0, 0.0)),
            Some(Vector3::new(0.0, 0.0, -1.0)),
        )
        .unwrap();
        let curves = [
            Curve3::Hyperbola {
                f,
                a: 73.6,
                b: 7.75,
            },
            Curve3::Parabola { f, focal: 0.37 },
        ];
        for c in &curves {
            for t in [-3.1, -1.07, 0.0, 0.4, 1.07, 2.5, 6.0] {
                let p = c.eval(t);
                let s = c.project(p, f64::NEG_INFINITY, f64::INFINITY);
                let back = c.eval(s);
                assert!(
                    (back - p).magnitude() < 1e-9 * (1.0 + p.to_vec().magnitude()),
                    "{c:?}: t {t} projected to {s} ({:?} vs {:?})",
                    back,
                    p
                );
            }
        }
    }
}
