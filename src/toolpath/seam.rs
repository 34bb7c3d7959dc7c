//! Where a closed wall loop starts (its seam), chosen deterministically.
//!
//! - `rear`: the point of the loop with the largest y (ties: smallest x), found exactly on
//!   lines (ends), arcs (the top of the circle when on the arc) and cubics (y extrema).
//! - `aligned`: the rear-most sharp corner (tangent turn above [`CORNER_ANGLE`]); a loop
//!   without corners falls back to `rear`. The rule looks at the loop alone, so prismatic
//!   parts get the same seam on every layer although layers are planned in parallel.
//! - `nearest`: the point of the loop nearest to the nozzle.

use crate::config::Seam;
use crate::geom2d::{Point, Segment, cross};
use kurbo::ParamCurveExtrema;

/// A joint whose tangents turn by more than this (radians) is a corner for `aligned`.
pub const CORNER_ANGLE: f64 = 0.35;

/// Points closer than this (mm) in y count as equally far back.
const TIE_EPS: f64 = 1e-9;

/// (segment index, parameter) of the seam of the closed loop `segs`.
pub fn seam_point(segs: &[Segment], seam: Seam, nozzle: Point) -> (usize, f64) {
    match seam {
        Seam::Nearest => nearest(segs, nozzle),
        Seam::Rear => rear(segs),
        Seam::Aligned => corner(segs).unwrap_or_else(|| rear(segs)),
    }
}

fn better(p: Point, q: Point) -> bool {
    p.y > q.y + TIE_EPS || ((p.y - q.y).abs() <= TIE_EPS && p.x < q.x)
}

fn rear(segs: &[Segment]) -> (usize, f64) {
    let mut best = (0, 0.0);
    let mut bp = Point::new(f64::NAN, f64::NEG_INFINITY);
    let consider = |i: usize, t: f64, bp: &mut Point, best: &mut (usize, f64)| {
        let p = segs[i].eval(t);
        if bp.x.is_nan() || better(p, *bp) {
            *bp = p;
            *best = (i, t);
        }
    };
    for (i, s) in segs.iter().enumerate() {
        consider(i, 0.0, &mut bp, &mut best);
        match s {
            Segment::Arc(a) => {
                if let Some(t) = a.param_of_angle(std::f64::consts::FRAC_PI_2) {
                    consider(i, t, &mut bp, &mut best);
                }
            }
            Segment::Cubic(c) => {
                for t in c.kurbo().extrema() {
                    if c.deriv(t).y.abs() <= 1e-9 * c.deriv(t).hypot().max(1.0) {
                        consider(i, t, &mut bp, &mut best);
                    }
                }
            }
            Segment::Line(_) => {}
        }
    }
    normalize(segs, best)
}

fn corner(segs: &[Segment]) -> Option<(usize, f64)> {
    let n = segs.len();
    let mut best: Option<(usize, Point)> = None;
    for i in 0..n {
        let a = segs[(i + n - 1) % n].tangent(1.0);
        let b = segs[i].tangent(0.0);
        let turn = cross(a, b).atan2(a.dot(b)).abs();
        if turn > CORNER_ANGLE {
            let p = segs[i].start();
            if best.is_none_or(|(_, q)| better(p, q)) {
                best = Some((i, p));
            }
        }
    }
    best.map(|(i, _)| (i, 0.0))
}

fn nearest(segs: &[Segment], p: Point) -> (usize, f64) {
    let mut best = (0, 0.0, f64::INFINITY);
    for (i, s) in segs.iter().enumerate() {
        let (t, d) = s.nearest(p);
        if d < best.2 - 1e-12 {
            best = (i, t, d);
        }
    }
    normalize(segs, (best.0, best.1))
}

/// A seam at the very end of a segment is the start of the next one.
fn normalize(segs: &[Segment], (i, t): (usize, f64)) -> (usize, f64) {
    if t >= 1.0 - 1e-12 {
        ((i + 1) % segs.len(), 0.0)
    } else {
        (i, t.max(0.0))
    }
}

/// The closed loop `segs` re-started at (segment `i`, parameter `t`).
pub fn start_at(segs: &[Segment], (i, t): (usize, f64)) -> Vec<Segment> {
    let n = segs.len();
    let mut out = Vec::with_capacity(n + 1);
    if t <= 1e-12 {
        out.extend_from_slice(&segs[i..]);
        out.extend_from_slice(&segs[..i]);
        return out;
    }
    let (a, b) = segs[i].split(t);
    out.push(b);
    out.extend_from_slice(&segs[i + 1..]);
    out.extend_from_slice(&segs[..i]);
    out.push(a);
    out
}

/// The seam of the loop as a point (for ordering).
pub fn seam_pos(segs: &[Segment], at: (usize, f64)) -> Point {
    segs[at.0].eval(at.1)
}
