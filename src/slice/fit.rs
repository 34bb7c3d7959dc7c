//! Cubic Bezier fitting of exact curves within a tolerance.
//!
//! The source is any smooth parametric curve on [0, 1] that can be evaluated exactly (a traced
//! intersection projected back onto the surfaces, an ellipse, a high-degree B-spline). Each span is
//! fitted by one cubic with the source's end points and end tangents and least-squares handle
//! lengths (Schneider's method with Newton reparametrisation); the deviation is measured both ways
//! on samples refined by nearest-point search, and a span that misses the tolerance is halved.
//! A source that is a circular arc to within a thousandth of the tolerance (a torus cut through
//! its axis, a B-spline that is a rational circle) is one arc, as a straight span is one line.

use crate::geom2d::{Arc, Cubic, Point, Segment, Vec2};
use std::f64::consts::{FRAC_PI_2, PI, TAU};

/// An exactly evaluable curve: point and derivative at t in [0, 1].
pub trait Source {
    fn eval(&self, t: f64) -> (Point, Vec2);
}

/// Samples per fitted span used to fit and to measure.
const SAMPLES: usize = 24;
/// Deepest halving (2^-24 of the source).
const MAX_DEPTH: u32 = 24;

/// Fit `src` over [0, 1] with cubics within `tol` mm (two-sided). Appends to `out`.
/// Returns the largest deviation of a span that could not be brought within `tol` (0 when every
/// span is within it): callers turn a miss into an error rather than print it.
pub fn fit_cubics(src: &dyn Source, tol: f64, out: &mut Vec<Segment>) -> f64 {
    fit_cubics_within(src, tol, MAX_FITS, out)
}

/// [`fit_cubics`] with at most `budget` span fits (at least [`MAX_FITS`]): a long traced curve
/// across many C1 knot lines of its surface (each a curvature jump the fit halves down to)
/// needs more than a short one.
pub fn fit_cubics_within(src: &dyn Source, tol: f64, budget: usize, out: &mut Vec<Segment>) -> f64 {
    if let Some(a) = as_arc(src, tol * 1e-3) {
        out.push(Segment::Arc(a));
        return 0.0;
    }
    let mut budget = budget.max(MAX_FITS);
    let mut worst = 0.0;
    let first = out.len();
    fit_span(src, 0.0, 1.0, tol, MAX_DEPTH, &mut budget, &mut worst, out);
    merge_lines(out, first, tol * 1e-3);
    worst
}

/// Runs of lines in `out[first..]` that are one line to within `eps` (every inner vertex that
/// close to the run's chord, in order along it) become that line. Spans halved towards a kink
/// at a trace's end are each straight: a Fusion 360 case's planar B-spline wall came out as 25
/// lines of doubling length along one straight edge.
fn merge_lines(out: &mut Vec<Segment>, first: usize, eps: f64) {
    let mut merged: Vec<Segment> = Vec::with_capacity(out.len() - first);
    // Inner vertices of the run that ends `merged`.
    let mut inner: Vec<Point> = Vec::new();
    for s in out.drain(first..) {
        if let (Segment::Line(n), Some(Segment::Line(last))) = (&s, merged.last()) {
            let chord = crate::geom2d::Line::new(last.from, n.to);
            let d = n.to - last.from;
            let along = |p: Point| (p - last.from).dot(d);
            let on = |p: Point| chord.nearest(p).1 <= eps;
            let ordered = inner
                .iter()
                .chain([&last.to])
                .try_fold(0.0, |prev, &p| {
                    let a = along(p);
                    (a >= prev && on(p)).then_some(a)
                })
                .is_some_and(|a| a <= d.dot(d));
            if d.hypot() > 0.0 && ordered {
                inner.push(last.to);
                *merged.last_mut().unwrap() = Segment::line(last.from, n.to);
                continue;
            }
        }
        inner.clear();
        merged.push(s);
    }
    out.extend(merged);
}

/// Most spans fitted for one source. A source that no cubic fits (a trace that jumps because the
/// file's geometry is inconsistent) would otherwise be halved to the full depth everywhere: 2^24
/// spans, hours. Past the budget the remaining spans become chords and a miss is reported.
const MAX_FITS: usize = 512;

#[allow(clippy::too_many_arguments)]
fn fit_span(
    src: &dyn Source,
    t0: f64,
    t1: f64,
    tol: f64,
    depth: u32,
    budget: &mut usize,
    worst: &mut f64,
    out: &mut Vec<Segment>,
) {
    let (c, err) = fit_one(src, t0, t1, tol);
    *budget = budget.saturating_sub(1);
    let last = depth == 0 || *budget == 0;
    if last && err > tol {
        // Subdivision bottomed out (a source that is not smooth at this scale: the span is
        // 2^-24 of the source, so its chord is within a few nm) or the budget is spent: a chord
        // rather than a cubic that may stray. A spent budget is a real miss: report it.
        let chord = Segment::line(c.p[0], c.p[3]);
        if *budget == 0 {
            let dev = (0..=16)
                .map(|i| chord.distance(src.eval(t0 + (t1 - t0) * i as f64 / 16.0).0))
                .fold(0.0, f64::max);
            if dev > tol {
                *worst = worst.max(dev);
            }
        }
        out.push(chord);
        return;
    }
    if err <= tol || last {
        if c.is_straight(tol * 1e-3) {
            out.push(Segment::line(c.p[0], c.p[3]));
        } else {
            out.push(Segment::Cubic(c));
        }
        return;
    }
    let tm = 0.5 * (t0 + t1);
    fit_span(src, t0, tm, tol, depth - 1, budget, worst, out);
    fit_span(src, tm, t1, tol, depth - 1, budget, worst, out);
}

/// Largest radius (mm) of an arc recognised in a fitted source.
const MAX_ARC_RADIUS: f64 = 1e4;

/// Samples of the source the arc test checks (both ends included).
const ARC_SAMPLES: usize = 2 * SAMPLES;

/// The whole source as one circular arc, when it is one within `eps`: the circle through its
/// ends and middle (its thirds when it closes), every sample within `eps` of it, turning about
/// the centre one way by less than a right angle per step, bulging from its chord by more than
/// 10 eps, on a radius up to [`MAX_ARC_RADIUS`] (else it is a line or a cubic). The arc starts at the source's start
/// and ends at its end's angle (a closed source gives the whole circle).
fn as_arc(src: &dyn Source, eps: f64) -> Option<Arc> {
    let p0 = src.eval(0.0).0;
    let p1 = src.eval(1.0).0;
    let pm = src.eval(0.5).0;
    let size = (pm - p0).hypot().max((p1 - p0).hypot());
    if size <= 0.0 {
        return None;
    }
    let closed = (p1 - p0).hypot() <= eps;
    let (b, c) = if closed {
        (src.eval(1.0 / 3.0).0, src.eval(2.0 / 3.0).0)
    } else {
        (pm, p1)
    };
    let center = circumcenter(p0, b, c)?;
    let r = (p0 - center).hypot();
    if !r.is_finite() || r <= eps {
        return None;
    }
    let mut prev = (p0 - center).atan2();
    let a0 = prev;
    let mut sweep = 0.0;
    for i in 1..=ARC_SAMPLES {
        let p = if i == ARC_SAMPLES {
            p1
        } else {
            src.eval(i as f64 / ARC_SAMPLES as f64).0
        };
        if ((p - center).hypot() - r).abs() > eps {
            return None;
        }
        let a = (p - center).atan2();
        let mut d = a - prev;
        if d > PI {
            d -= TAU;
        } else if d <= -PI {
            d += TAU;
        }
        if d.abs() >= FRAC_PI_2 || d * sweep < 0.0 || d == 0.0 {
            return None;
        }
        sweep += d;
        prev = a;
    }
    if closed {
        if (sweep.abs() - TAU).abs() > 0.1 {
            return None;
        }
        sweep = TAU.copysign(sweep);
    }
    // A straight source passes the test on a huge circle (a line 1 mm long on a radius of
    // 5.5e8 mm; a B-spline edge 477 mm long bowed by 13 nm, on 2.2e9 mm): an arc must bulge
    // from its chord by clearly more than eps, on a radius a printer can draw (and whose
    // centre does not swamp the area sums).
    let sagitta = r * (1.0 - (0.5 * sweep.abs().min(PI)).cos());
    if sagitta <= 10.0 * eps || r > MAX_ARC_RADIUS {
        return None;
    }
    Some(Arc::new(center, r, a0, sweep))
}

/// Centre of the circle through three points; None when they are (nearly) on one line.
fn circumcenter(a: Point, b: Point, c: Point) -> Option<Point> {
    let (ab, ac) = (b - a, c - a);
    let det = 2.0 * (ab.x * ac.y - ab.y * ac.x);
    let scale = ab.dot(ab).max(ac.dot(ac));
    if det.abs() <= 1e-12 * scale {
        return None;
    }
    let (l1, l2) = (ab.dot(ab), ac.dot(ac));
    let ux = (ac.y * l1 - ab.y * l2) / det;
    let uy = (ab.x * l2 - ac.x * l1) / det;
    Some(Point::new(a.x + ux, a.y + uy))
}

fn unit(v: Vec2) -> Vec2 {
    let l = v.hypot();
    if l > 0.0 { v / l } else { v }
}

/// One cubic for [t0, t1] and its measured deviation. The measurement stops at the first
/// sample over `stop` (the span is split anyway): the deviation returned is then some value
/// over `stop`, not the largest.
fn fit_one(src: &dyn Source, t0: f64, t1: f64, stop: f64) -> (Cubic, f64) {
    let (p0, d0) = src.eval(t0);
    let (p3, d3) = src.eval(t1);
    let (tan0, tan1) = (unit(d0), unit(d3));
    let qd: Vec<(Point, Vec2)> = (0..=SAMPLES)
        .map(|i| src.eval(t0 + (t1 - t0) * i as f64 / SAMPLES as f64))
        .collect();
    let q: Vec<Point> = qd.iter().map(|x| x.0).collect();
    // Chord-length parameters of the samples.
    let mut s: Vec<f64> = vec![0.0];
    for i in 1..q.len() {
        let l = s[i - 1] + (q[i] - q[i - 1]).hypot();
        s.push(l);
    }
    let total = *s.last().unwrap();
    if total <= 0.0 {
        return (Cubic::new(p0, p0, p3, p3), (p3 - p0).hypot());
    }
    for x in s.iter_mut() {
        *x /= total;
    }
    let chord = (p3 - p0).hypot();
    let mut c = Cubic::new(p0, p0 + tan0 * (chord / 3.0), p3 - tan1 * (chord / 3.0), p3);
    for _iter in 0..4 {
        // Least squares for the handle lengths (a, b).
        let (mut c11, mut c12, mut c22, mut x1, mut x2) = (0.0, 0.0, 0.0, 0.0, 0.0);
        for (i, qi) in q.iter().enumerate() {
            let u = s[i];
            let mu = 1.0 - u;
            let b0 = mu * mu * mu;
            let b1 = 3.0 * mu * mu * u;
            let b2 = 3.0 * mu * u * u;
            let b3 = u * u * u;
            let a1 = tan0 * b1;
            let a2 = -tan1 * b2;
            c11 += a1.dot(a1);
            c12 += a1.dot(a2);
            c22 += a2.dot(a2);
            let base = p0.to_vec2() * (b0 + b1) + p3.to_vec2() * (b2 + b3);
            let r = qi.to_vec2() - base;
            x1 += a1.dot(r);
            x2 += a2.dot(r);
        }
        let det = c11 * c22 - c12 * c12;
        let (mut a, mut b) = if det.abs() > 1e-300 {
            ((x1 * c22 - x2 * c12) / det, (c11 * x2 - c12 * x1) / det)
        } else {
            (chord / 3.0, chord / 3.0)
        };
        let eps = 1e-6 * chord;
        // A handle longer than the arc itself is never a fit of a smooth piece: it comes from
        // an ill-conditioned solve (nearly parallel or opposed end tangents on a tiny span).
        if a.is_nan()
            || b.is_nan()
            || a <= eps
            || b <= eps
            || !a.is_finite()
            || !b.is_finite()
            || a > total
            || b > total
        {
            a = chord / 3.0;
            b = chord / 3.0;
        }
        c = Cubic::new(p0, p0 + tan0 * a, p3 - tan1 * b, p3);
        // Newton reparametrisation of the samples onto the new cubic.
        for (i, qi) in q.iter().enumerate().skip(1).take(q.len() - 2) {
            let u = s[i];
            let d = c.eval(u) - *qi;
            let d1 = c.deriv(u);
            let d2 = c.deriv2(u);
            let den = d1.dot(d1) + d.dot(d2);
            if den.abs() > 1e-300 {
                s[i] = (u - d.dot(d1) / den).clamp(0.0, 1.0);
            }
        }
    }
    // Deviation: source samples (and midpoints) to the cubic, cubic samples to the source polyline
    // refined by the sample's own parameter.
    // The even source samples are the fitted ones (q), evaluated already.
    let mut err: f64 = 0.0;
    for i in 0..=2 * SAMPLES {
        let p = if i % 2 == 0 {
            q[i / 2]
        } else {
            src.eval(t0 + (t1 - t0) * i as f64 / (2 * SAMPLES) as f64).0
        };
        err = err.max(c.nearest(p).1);
        if err > stop {
            return (c, err);
        }
    }
    for i in 1..SAMPLES {
        let u = i as f64 / SAMPLES as f64;
        let p = c.eval(u);
        err = err.max(dist_to_source(src, p, t0, t1, &qd));
        if err > stop {
            return (c, err);
        }
    }
    (c, err)
}

/// Distance from `p` to the source on [t0, t1], from its samples `q` (points and derivatives
/// at n + 1 even steps): the nearest sample, the foot on the cubic Hermite interpolant of the
/// samples either side of it (no source evaluation), then Newton on t on the source itself.
/// Every distance taken is to a real source point, so the result is never below the true one.
fn dist_to_source(src: &dyn Source, p: Point, t0: f64, t1: f64, q: &[(Point, Vec2)]) -> f64 {
    let n = q.len() - 1;
    let (mut k, mut best) = (0, f64::INFINITY);
    for (i, qi) in q.iter().enumerate() {
        let d = (qi.0 - p).hypot2();
        if d < best {
            best = d;
            k = i;
        }
    }
    let h = (t1 - t0) / n as f64;
    let tk = t0 + h * k as f64;
    let (lo, hi) = ((tk - h).max(t0), (tk + h).min(t1));
    // Foot on the Hermite pieces [k-1, k] and [k, k+1].
    let mut t = tk;
    let mut dh = f64::INFINITY;
    for j in [k.wrapping_sub(1), k] {
        if j >= n {
            continue;
        }
        let (a, b) = (q[j], q[j + 1]);
        let c = Cubic::new(a.0, a.0 + a.1 * (h / 3.0), b.0 - b.1 * (h / 3.0), b.0);
        let mut u: f64 = if j == k { 0.0 } else { 1.0 };
        for _ in 0..6 {
            let r = c.eval(u) - p;
            let d1 = c.deriv(u);
            let den = d1.dot(d1) + r.dot(c.deriv2(u));
            if den.abs() <= 1e-300 {
                break;
            }
            u = (u - r.dot(d1) / den).clamp(0.0, 1.0);
        }
        let d = (c.eval(u) - p).hypot();
        if d < dh {
            dh = d;
            t = t0 + h * (j as f64 + u);
        }
    }
    let mut d = best.sqrt();
    for _ in 0..12 {
        let (x, dx) = src.eval(t);
        let r = x - p;
        d = d.min(r.hypot());
        let den = dx.dot(dx);
        if den <= 1e-300 {
            return d;
        }
        let nt = (t - r.dot(dx) / den).clamp(lo, hi);
        // Converged when the step moves the point by under a picometre (the distance then
        // changes by far less).
        if (nt - t).abs() * den.sqrt() < 1e-9 {
            return d;
        }
        t = nt;
    }
    d.min((src.eval(t).0 - p).hypot())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Lines of doubling length along one straight edge (as halving towards a kink leaves
    /// them) become one line; the corner after them stays, and so do a fold back along the
    /// same line and a vertex 1 um off it (eps 0.1 um).
    #[test]
    fn straight_runs_of_lines_are_one_line() {
        let p = |x: f64, y: f64| Point::new(x, y);
        let mut out = vec![Segment::line(p(-1.0, 0.0), p(0.0, 0.0))];
        let mut y = -7.0;
        for k in 0..25 {
            let ny = -7.0 - 3.6e-8 * 2f64.powi(k);
            out.push(Segment::line(p(3.0, y), p(3.0, ny)));
            y = ny;
        }
        out.push(Segment::line(p(3.0, y), p(4.0, y)));
        merge_lines(&mut out, 1, 1e-7);
        assert_eq!(out.len(), 3, "{out:?}");
        assert_eq!(out[1], Segment::line(p(3.0, -7.0), p(3.0, y)));
        let mut fold = vec![
            Segment::line(p(0.0, 0.0), p(2.0, 0.0)),
            Segment::line(p(2.0, 0.0), p(1.0, 0.0)),
        ];
        merge_lines(&mut fold, 0, 1e-7);
        assert_eq!(fold.len(), 2);
        let mut bent = vec![
            Segment::line(p(0.0, 0.0), p(1.0, 1e-6)),
            Segment::line(p(1.0, 1e-6), p(2.0, 0.0)),
        ];
        merge_lines(&mut bent, 0, 1e-7);
        assert_eq!(bent.len(), 2);
    }

    struct Ellipse {
        a: f64,
        b: f64,
        t0: f64,
        t1: f64,
    }
    impl Source for Ellipse {
        fn eval(&self, t: f64) -> (Point, Vec2) {
            let th = self.t0 + t * (self.t1 - self.t0);
            let k = self.t1 - self.t0;
            (
                Point::new(self.a * th.cos(), self.b * th.sin()),
                Vec2::new(-self.a * th.sin() * k, self.b * th.cos() * k),
            )
        }
    }

    /// A circle travelled at an uneven speed (the meridian a torus's axial plane cuts, traced
    /// and projected back): one arc on the exact circle, open or closed, in its direction.
    /// An ellipse 1.00001 : 1 (0.1 um off the circle at r = 10) is not one.
    #[test]
    fn a_source_on_a_circle_is_one_arc() {
        struct Circle {
            c: Point,
            r: f64,
            th0: f64,
            k: f64,
        }
        impl Source for Circle {
            fn eval(&self, t: f64) -> (Point, Vec2) {
                // Uneven speed: th = th0 + k (t + 0.3 t^2) / 1.3.
                let th = self.th0 + self.k * (t + 0.3 * t * t) / 1.3;
                let dth = self.k * (1.0 + 0.6 * t) / 1.3;
                (
                    Point::new(self.c.x + self.r * th.cos(), self.c.y + self.r * th.sin()),
                    Vec2::new(-self.r * th.sin() * dth, self.r * th.cos() * dth),
                )
            }
        }
        for (k, th0) in [(2.5, 0.4), (-1.2, 3.0), (TAU, 1.0), (-TAU, -2.0)] {
            let src = Circle {
                c: Point::new(4.2, -4.67),
                r: 0.03,
                th0,
                k,
            };
            let mut segs = Vec::new();
            assert_eq!(fit_cubics(&src, 1e-3, &mut segs), 0.0);
            let [Segment::Arc(a)] = segs[..] else {
                panic!("sweep {k}: {segs:?}");
            };
            assert!((a.center - src.c).hypot() < 1e-12, "{a:?}");
            assert!((a.radius - 0.03).abs() < 1e-12, "{a:?}");
            assert!((a.sweep - k).abs() < 1e-9, "sweep {} for {k}", a.sweep);
            assert!((a.from() - src.eval(0.0).0).hypot() < 1e-12);
            assert!((a.to() - src.eval(1.0).0).hypot() < 1e-12);
        }
        let e = Ellipse {
            a: 10.0001,
            b: 10.0,
            t0: 0.2,
            t1: 2.0,
        };
        let mut segs = Vec::new();
        fit_cubics(&e, 1e-3, &mut segs);
        assert!(
            segs.iter().all(|s| matches!(s, Segment::Cubic(_))),
            "{segs:?}"
        );
        // A straight source is a line, not an arc on a huge circle through its samples.
        let flat = Ellipse {
            a: 6.0,
            b: 1e-9,
            t0: 0.5,
            t1: 2.5,
        };
        let mut segs = Vec::new();
        fit_cubics(&flat, 1e-3, &mut segs);
        assert!(matches!(segs[..], [Segment::Line(_)]), "{segs:?}");
    }

    #[test]
    fn ellipse_within_tolerance_both_ways() {
        let e = Ellipse {
            a: 20.0,
            b: 7.0,
            t0: 0.2,
            t1: 5.9,
        };
        for tol in [1e-2, 1e-3, 1e-4] {
            let mut segs = Vec::new();
            fit_cubics(&e, tol, &mut segs);
            // chained
            for w in segs.windows(2) {
                assert!((w[0].end() - w[1].start()).hypot() < 1e-12);
            }
            // dense check against the exact ellipse
            for i in 0..=4000 {
                let p = e.eval(i as f64 / 4000.0).0;
                let d = segs
                    .iter()
                    .map(|s| s.distance(p))
                    .fold(f64::INFINITY, f64::min);
                assert!(d <= tol * 1.01, "tol {tol}: {d}");
            }
            for s in &segs {
                for i in 0..=50 {
                    let p = s.eval(i as f64 / 50.0);
                    // exact distance to the ellipse by dense search + refinement
                    let (mut bk, mut best) = (0usize, f64::INFINITY);
                    for k in 0..=20000 {
                        let q = e.eval(k as f64 / 20000.0).0;
                        if (q - p).hypot() < best {
                            best = (q - p).hypot();
                            bk = k;
                        }
                    }
                    // refine the nearest sample by Newton on the ellipse parameter
                    let mut t = bk as f64 / 20000.0;
                    for _ in 0..30 {
                        let (q, dq) = e.eval(t);
                        let h = 1e-7;
                        let dq2 = (e.eval(t + h).1 - e.eval(t - h).1) / (2.0 * h);
                        let r = q - p;
                        let den = dq.dot(dq) + r.dot(dq2);
                        if den.abs() < 1e-300 {
                            break;
                        }
                        t = (t - r.dot(dq) / den).clamp(0.0, 1.0);
                        best = best.min((e.eval(t).0 - p).hypot());
                    }
                    assert!(best <= tol * 1.05, "tol {tol}: back {best}");
                }
            }
        }
    }
}
