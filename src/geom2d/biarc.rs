//! Cubic Bezier to tangent-continuous circular arcs (biarcs) within a tolerance.
//!
//! Each cubic is split at its inflections, then every piece is replaced by a biarc that matches
//! both end points and end tangents (equal-distance joint). Where the biarc deviates from the
//! cubic by more than `tol` (two-sided, on samples refined by nearest-point search), the piece is
//! halved and the halves are fitted again. Nearly straight pieces become lines.

use super::{Arc, Cubic, Line, Point, Segment, Vec2, cross};

/// Samples per biarc used to measure the deviation (each side).
const CHECK_SAMPLES: usize = 12;
/// Deepest halving; 2^-20 of the parameter range is far below any tolerance of interest.
const MAX_DEPTH: u32 = 20;

/// Append to `out` lines and arcs, tangent-continuous, within `tol` (mm) of `c` both ways.
pub fn cubic_to_arcs(c: &Cubic, tol: f64, out: &mut Vec<Segment>) {
    let k = c.kurbo();
    let mut cuts: Vec<f64> = k
        .inflections()
        .into_iter()
        .filter(|t| *t > 1e-6 && *t < 1.0 - 1e-6)
        .collect();
    cuts.sort_by(f64::total_cmp);
    let mut t0 = 0.0;
    for t in cuts.into_iter().chain(std::iter::once(1.0)) {
        fit_piece(c, t0, t, tol, MAX_DEPTH, out);
        t0 = t;
    }
}

/// Tangent of `c` at t, robust at degenerate (coincident) control points.
fn tangent(c: &Cubic, t: f64) -> Vec2 {
    let d = c.deriv(t);
    if d.hypot() > 1e-12 {
        return d.normalize();
    }
    // Fall back to a difference.
    let e = 1e-6;
    let (a, b) = if t < 0.5 { (t, t + e) } else { (t - e, t) };
    let v = c.eval(b) - c.eval(a);
    if v.hypot() > 0.0 {
        v.normalize()
    } else {
        Vec2::new(1.0, 0.0)
    }
}

fn fit_piece(c: &Cubic, t0: f64, t1: f64, tol: f64, depth: u32, out: &mut Vec<Segment>) {
    let p0 = c.eval(t0);
    let p1 = c.eval(t1);
    let cand = biarc(p0, tangent(c, t0), p1, tangent(c, t1));
    if let Some(segs) = cand {
        if depth == 0 || deviation(c, t0, t1, &segs) <= tol {
            out.extend(segs);
            return;
        }
    } else if depth == 0 || (p1 - p0).hypot() < tol {
        out.push(Segment::line(p0, p1));
        return;
    }
    let tm = 0.5 * (t0 + t1);
    fit_piece(c, t0, tm, tol, depth - 1, out);
    fit_piece(c, tm, t1, tol, depth - 1, out);
}

/// Largest distance between the cubic on [t0, t1] and `segs`, both ways, on samples.
fn deviation(c: &Cubic, t0: f64, t1: f64, segs: &[Segment]) -> f64 {
    let mut worst: f64 = 0.0;
    for i in 1..CHECK_SAMPLES {
        let t = t0 + (t1 - t0) * i as f64 / CHECK_SAMPLES as f64;
        let p = c.eval(t);
        let d = segs
            .iter()
            .map(|s| s.distance(p))
            .fold(f64::INFINITY, f64::min);
        worst = worst.max(d);
    }
    let sub = c.subsegment(t0, t1);
    for s in segs {
        for i in 1..CHECK_SAMPLES {
            let p = s.eval(i as f64 / CHECK_SAMPLES as f64);
            worst = worst.max(sub.nearest(p).1);
        }
    }
    worst
}

/// Arc (or line) leaving `p` with unit tangent `t` and ending at `q`.
pub fn arc_from_tangent(p: Point, t: Vec2, q: Point) -> Segment {
    let d = q - p;
    let l2 = d.hypot2();
    if l2 == 0.0 {
        return Segment::line(p, q);
    }
    let k = 2.0 * cross(t, d) / l2; // signed curvature
    // Sagitta of the arc over the chord: below 1e-12 mm the arc is a line.
    let half = 0.5 * l2.sqrt();
    if (k * half * half * 0.5).abs() < 1e-12 {
        return Segment::line(p, q);
    }
    let r = 1.0 / k.abs();
    let n = Vec2::new(-t.y, t.x) * k.signum();
    let center = p + n * r;
    let sweep = 2.0 * cross(t, d).atan2(t.dot(d));
    let a0 = (p - center).atan2();
    Segment::Arc(Arc::new(center, r, a0, sweep))
}

/// Biarc from (p0, t0) to (p1, t1) with equal tangent distances; None when it does not exist
/// (tangents pointing away from the chord).
pub fn biarc(p0: Point, t0: Vec2, p1: Point, t1: Vec2) -> Option<Vec<Segment>> {
    let v = p1 - p0;
    let vv = v.hypot2();
    if vv == 0.0 {
        return None;
    }
    let t = t0 + t1;
    let vt = v.dot(t);
    let a = 2.0 * (1.0 - t0.dot(t1));
    let d = if a.abs() < 1e-12 {
        let vt1 = v.dot(t1);
        if vt1 <= 0.0 {
            return None;
        }
        vv / (4.0 * vt1)
    } else {
        let disc = vt * vt + a * vv;
        if disc < 0.0 {
            return None;
        }
        (-vt + disc.sqrt()) / a
    };
    if d.is_nan() || d <= 0.0 || !d.is_finite() {
        return None;
    }
    // Straight: both tangents along the chord.
    let vn = v / vv.sqrt();
    if cross(t0, vn).abs() < 1e-12
        && cross(t1, vn).abs() < 1e-12
        && t0.dot(vn) > 0.0
        && t1.dot(vn) > 0.0
    {
        return Some(vec![Segment::Line(Line::new(p0, p1))]);
    }
    let j = ((p0 + t0 * d).to_vec2() + (p1 - t1 * d).to_vec2()) * 0.5;
    let j = j.to_point();
    let s1 = arc_from_tangent(p0, t0, j);
    let s2 = arc_from_tangent(j, s1.tangent(1.0), p1);
    Some(vec![s1, s2])
}

/// Lines and arcs for any segment: lines and arcs pass through, cubics become biarcs.
pub fn to_arcs(s: &Segment, tol: f64, out: &mut Vec<Segment>) {
    match s {
        Segment::Cubic(c) => cubic_to_arcs(c, tol, out),
        other => out.push(*other),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn check(c: Cubic, tol: f64) -> usize {
        let mut out = Vec::new();
        cubic_to_arcs(&c, tol, &mut out);
        // Chained, tangent-continuous, within tol on dense samples both ways.
        assert!((out[0].start() - c.p[0]).hypot() < 1e-9);
        assert!((out.last().unwrap().end() - c.p[3]).hypot() < 1e-9);
        for w in out.windows(2) {
            assert!((w[0].end() - w[1].start()).hypot() < 1e-9);
            assert!((w[0].tangent(1.0) - w[1].tangent(0.0)).hypot() < 1e-6);
        }
        for i in 0..=400 {
            let p = c.eval(i as f64 / 400.0);
            let d = out
                .iter()
                .map(|s| s.distance(p))
                .fold(f64::INFINITY, f64::min);
            assert!(d <= tol * 1.05, "cubic->arcs {d}");
        }
        for s in &out {
            for i in 0..=40 {
                let d = c.nearest(s.eval(i as f64 / 40.0)).1;
                assert!(d <= tol * 1.05, "arcs->cubic {d}");
            }
        }
        out.len()
    }

    #[test]
    fn s_curve_and_tolerance_sweep() {
        let c = Cubic::new(
            Point::new(0.0, 0.0),
            Point::new(10.0, 10.0),
            Point::new(20.0, -10.0),
            Point::new(30.0, 0.0),
        );
        let mut last = 0;
        for k in 1..=4 {
            let n = check(c, 10f64.powi(-k));
            assert!(n >= last);
            last = n;
        }
    }

    #[test]
    fn quarter_circle_cubic_needs_few_arcs() {
        let k = 0.5522847498 * 10.0;
        let c = Cubic::new(
            Point::new(10.0, 0.0),
            Point::new(10.0, k),
            Point::new(k, 10.0),
            Point::new(0.0, 10.0),
        );
        let n = check(c, 1e-3);
        assert!(n <= 8, "{n} arcs");
    }

    #[test]
    fn straight_cubic_is_a_line() {
        let c = Cubic::new(
            Point::new(0.0, 0.0),
            Point::new(1.0, 1.0),
            Point::new(2.0, 2.0),
            Point::new(3.0, 3.0),
        );
        let mut out = Vec::new();
        cubic_to_arcs(&c, 1e-3, &mut out);
        assert!(out.iter().all(|s| matches!(s, Segment::Line(_))));
    }
}
