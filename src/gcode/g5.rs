//! G5 cubics: parameter speed, speed-uniform splitting, and Marlin 2.x's feed-rate defect.
//!
//! ## Why the parameter speed matters
//! Marlin's G5 (planner_bezier.cpp) walks the parameter t from 0 to 1 and interpolates E (and Z)
//! *linearly in t*, so the flow per mm at t is proportional to 1 / |B'(t)|. A cubic is emitted only
//! when max |B'| / min |B'| <= [`SPEED_RATIO_TARGET`] over it; longer ones are split (exactly, by
//! de Casteljau) at the largest t that keeps the ratio, greedily. The extrema of |B'|^2, a quartic
//! in t, are found exactly from the roots of d/dt |B'|^2 = 2 B'.B'' (a cubic).
//!
//! ## The feed-rate defect and its compensation
//! Marlin 2.x flattens a G5 into chords at steps dt in t (step doubled or halved so the chord's
//! midpoint stays within SIGMA = 0.1 mm in L1 norm, MIN_STEP 0.002, MAX_STEP 0.1) and hands each
//! chord to the planner with `millimeters = dt` (the planner's optional length argument), not the
//! chord length. The planner times a block as millimeters / F, so the chord of length
//! ~ |B'(t)| dt is covered at ~ F |B'(t)| mm/s: the feed is read in units of t, not mm
//! (Marlin issues #17606, #25162; Marlin 1.1 passed no length and was right). To move at the
//! wanted speed v the writer puts `F = v / sqrt(min |B'| max |B'|)` on every G5 (|B'| in mm per
//! unit t; about v / length for a uniform cubic). The speed then stays within
//! sqrt(ratio) - 1 = 2 % of v over the cubic (plus under 1 % from chord vs arc), inside the 5 %
//! the issue asks. The same defect scales the planner's acceleration by |B'|; F cannot undo that.

use crate::geom2d::{Cubic, Vec2};

/// Largest max|B'| / min|B'| the writer emits (the verifier's limit is 1.05).
pub const SPEED_RATIO_TARGET: f64 = 1.04;
/// Most G5 pieces one cubic may be split into before it is refitted as arcs instead.
pub const MAX_PIECES: usize = 16;
/// Shortest cubic written as G5, mm; shorter pieces become arcs or lines. (Rounding the control
/// points of shorter ones moves their speed ratio by over 0.5 %.)
pub const MIN_G5_LENGTH: f64 = 0.2;

/// Coefficients of B'(t) = a t^2 + b t + c.
fn deriv_poly(c: &Cubic) -> (Vec2, Vec2, Vec2) {
    let [p0, p1, p2, p3] = c.p;
    let d0 = p1 - p0;
    let d1 = p2 - p1;
    let d2 = p3 - p2;
    let a = (d0 - d1 * 2.0 + d2) * 3.0;
    let b = (d1 - d0) * 6.0;
    let cc = d0 * 3.0;
    (a, b, cc)
}

/// Smallest and largest parameter speed |B'(t)| (mm per unit t) over [t0, t1].
pub fn speed_range(c: &Cubic, t0: f64, t1: f64) -> (f64, f64) {
    let (a, b, cc) = deriv_poly(c);
    let speed = |t: f64| c.deriv(t).hypot();
    let mut lo = speed(t0).min(speed(t1));
    let mut hi = speed(t0).max(speed(t1));
    // d/dt |B'|^2 / 2 = B'.B'' = (a t^2 + b t + c).(2 a t + b)
    let k3 = 2.0 * a.dot(a);
    let k2 = 3.0 * a.dot(b);
    let k1 = b.dot(b) + 2.0 * a.dot(cc);
    let k0 = b.dot(cc);
    let mut consider = |t: f64| {
        if t > t0 && t < t1 {
            let s = speed(t);
            lo = lo.min(s);
            hi = hi.max(s);
        }
    };
    for t in kurbo::common::solve_cubic(k0, k1, k2, k3) {
        consider(t);
    }
    // Guard against an ill-conditioned root solve: a few samples never hurt.
    for i in 1..8 {
        consider(t0 + (t1 - t0) * i as f64 / 8.0);
    }
    (lo, hi)
}

/// max |B'| / min |B'| over [t0, t1] (infinite where the speed vanishes).
pub fn speed_ratio(c: &Cubic, t0: f64, t1: f64) -> f64 {
    let (lo, hi) = speed_range(c, t0, t1);
    if lo <= 1e-300 { f64::INFINITY } else { hi / lo }
}

/// Split `c` into consecutive sub-cubics (exact) whose speed ratio is at most `max_ratio`;
/// None when that takes more than `max_pieces` pieces (a cusp or a near-degenerate end).
pub fn split_uniform(c: &Cubic, max_ratio: f64, max_pieces: usize) -> Option<Vec<Cubic>> {
    let mut cuts = vec![0.0];
    let mut t0 = 0.0;
    while t0 < 1.0 {
        if cuts.len() > max_pieces {
            return None;
        }
        if speed_ratio(c, t0, 1.0) <= max_ratio {
            cuts.push(1.0);
            break;
        }
        // Largest t1 with ratio(t0, t1) <= max_ratio: the ratio grows with t1.
        let (mut lo, mut hi) = (t0, 1.0);
        for _ in 0..48 {
            let m = 0.5 * (lo + hi);
            if speed_ratio(c, t0, m) <= max_ratio {
                lo = m;
            } else {
                hi = m;
            }
        }
        if lo - t0 < 1e-9 {
            return None;
        }
        cuts.push(lo);
        t0 = lo;
    }
    if cuts.len() - 1 > max_pieces {
        return None;
    }
    Some(cuts.windows(2).map(|w| c.subsegment(w[0], w[1])).collect())
}

/// A cubic over [t0, t1] of `c` with near arc-length parametrisation: same end points and end
/// tangent directions, handle lengths by least squares against points at equal arc length.
/// Accepted when it is within `tol` of `c` both ways (dense samples, nearest points) and its
/// speed ratio is at most `max_ratio`.
pub fn refit_piece(c: &Cubic, t0: f64, t1: f64, tol: f64, max_ratio: f64) -> Option<Cubic> {
    const N: usize = 24;
    let sub = c.subsegment(t0, t1);
    let len = sub.length();
    if len.is_nan() || len <= 0.0 {
        return None;
    }
    let b0 = sub.p[0];
    let b3 = sub.p[3];
    let ta = sub.deriv(0.0);
    let tb = sub.deriv(1.0);
    if ta.hypot() < 1e-12 || tb.hypot() < 1e-12 {
        return None;
    }
    let (ta, tb) = (ta.normalize(), tb.normalize());
    let samples = (0..=N).map(|k| {
        let u = k as f64 / N as f64;
        let t = if k == 0 {
            0.0
        } else if k == N {
            1.0
        } else {
            sub.inv_arclen(len * u, len * 1e-10)
        };
        (u, sub.eval(t))
    });
    let fit = crate::geom2d::fit_handles(b0, ta, b3, tb, samples)?;
    if speed_ratio(&fit, 0.0, 1.0) > max_ratio {
        return None;
    }
    // Two-sided deviation on samples (targets and their midpoints; the fit at 4 N points).
    for k in 0..=2 * N {
        let t = k as f64 / (2 * N) as f64;
        if fit.nearest(sub.eval(t)).1 > tol {
            return None;
        }
    }
    for k in 0..=4 * N {
        let p = fit.eval(k as f64 / (4 * N) as f64);
        if sub.nearest(p).1 > tol {
            return None;
        }
    }
    Some(fit)
}

/// Cover `c` with refitted speed-uniform cubics ([`refit_piece`]), halving the parameter range
/// where one does not fit; None when that takes more than `max_pieces`.
pub fn refit_uniform(c: &Cubic, tol: f64, max_ratio: f64, max_pieces: usize) -> Option<Vec<Cubic>> {
    #[allow(clippy::too_many_arguments)]
    fn rec(
        c: &Cubic,
        t0: f64,
        t1: f64,
        tol: f64,
        r: f64,
        max: usize,
        depth: u32,
        out: &mut Vec<Cubic>,
    ) -> bool {
        if out.len() >= max {
            return false;
        }
        if let Some(f) = refit_piece(c, t0, t1, tol, r) {
            out.push(f);
            return true;
        }
        if depth == 0 {
            return false;
        }
        let tm = 0.5 * (t0 + t1);
        rec(c, t0, tm, tol, r, max, depth - 1, out) && rec(c, tm, t1, tol, r, max, depth - 1, out)
    }
    let mut out = Vec::new();
    rec(c, 0.0, 1.0, tol, max_ratio, max_pieces, 6, &mut out).then_some(out)
}

/// F to write on a G5 so that Marlin 2.x (speed ~ F |B'(t)|) moves at `feed` (same units).
pub fn compensated_feed(feed: f64, c: &Cubic) -> f64 {
    let (lo, hi) = speed_range(c, 0.0, 1.0);
    let s = (lo * hi).sqrt();
    if s > 0.0 { feed / s } else { feed }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geom2d::Point;

    fn sampled(c: &Cubic, t0: f64, t1: f64) -> (f64, f64) {
        let mut lo = f64::INFINITY;
        let mut hi: f64 = 0.0;
        for i in 0..=20000 {
            let s = c.deriv(t0 + (t1 - t0) * i as f64 / 20000.0).hypot();
            lo = lo.min(s);
            hi = hi.max(s);
        }
        (lo, hi)
    }

    #[test]
    fn exact_speed_extrema_match_dense_sampling() {
        let cs = [
            Cubic::new(
                Point::new(0.0, 0.0),
                Point::new(10.0, 10.0),
                Point::new(20.0, -10.0),
                Point::new(30.0, 0.0),
            ),
            Cubic::new(
                Point::new(0.0, 0.0),
                Point::new(0.0, 5.0),
                Point::new(1.0, 5.0),
                Point::new(9.0, 1.0),
            ),
        ];
        for c in cs {
            for (t0, t1) in [(0.0, 1.0), (0.2, 0.7), (0.5, 0.51)] {
                let (lo, hi) = speed_range(&c, t0, t1);
                let (slo, shi) = sampled(&c, t0, t1);
                assert!(
                    lo <= slo + 1e-9 && (lo - slo).abs() < 1e-6 * shi,
                    "{lo} {slo}"
                );
                assert!(
                    hi >= shi - 1e-9 && (hi - shi).abs() < 1e-6 * shi,
                    "{hi} {shi}"
                );
            }
        }
    }

    #[test]
    fn split_pieces_are_uniform_and_chain_exactly() {
        let c = Cubic::new(
            Point::new(0.0, 0.0),
            Point::new(0.5, 6.0),
            Point::new(2.0, 6.0),
            Point::new(12.0, 1.0),
        );
        assert!(speed_ratio(&c, 0.0, 1.0) > 1.5);
        let pieces = split_uniform(&c, SPEED_RATIO_TARGET, 64).unwrap();
        assert!(pieces.len() > 1);
        for w in pieces.windows(2) {
            assert!((w[0].p[3] - w[1].p[0]).hypot() < 1e-12);
        }
        for p in &pieces {
            let (lo, hi) = sampled(p, 0.0, 1.0);
            assert!(hi / lo <= SPEED_RATIO_TARGET + 1e-6, "{}", hi / lo);
        }
        let total: f64 = pieces.iter().map(|p| p.length()).sum();
        assert!((total - c.length()).abs() < 1e-9);
        // A cusp-like start (b1 = b0): speed 0 at t = 0, cannot be made uniform.
        let d = Cubic::new(
            Point::new(0.0, 0.0),
            Point::new(0.0, 0.0),
            Point::new(2.0, 6.0),
            Point::new(12.0, 1.0),
        );
        assert!(split_uniform(&d, SPEED_RATIO_TARGET, MAX_PIECES).is_none());
    }

    #[test]
    fn refit_is_uniform_and_within_tolerance() {
        // A quarter of an ellipse as one cubic: speed varies, geometry is smooth.
        let c = Cubic::new(
            Point::new(12.0, 0.0),
            Point::new(12.0, 3.9),
            Point::new(6.6, 7.0),
            Point::new(0.0, 7.0),
        );
        assert!(speed_ratio(&c, 0.0, 1.0) > 1.1);
        let tol = 0.7e-3;
        let exact = split_uniform(&c, SPEED_RATIO_TARGET, 64).unwrap();
        let fit = refit_uniform(&c, tol, SPEED_RATIO_TARGET, 64).unwrap();
        assert!(fit.len() < exact.len(), "{} vs {}", fit.len(), exact.len());
        for f in &fit {
            assert!(speed_ratio(f, 0.0, 1.0) <= SPEED_RATIO_TARGET);
            for i in 0..=200 {
                assert!(c.nearest(f.eval(i as f64 / 200.0)).1 <= tol * 1.01);
            }
        }
        for i in 0..=400 {
            let p = c.eval(i as f64 / 400.0);
            let d = fit
                .iter()
                .map(|f| f.nearest(p).1)
                .fold(f64::INFINITY, f64::min);
            assert!(d <= tol * 1.01, "{d}");
        }
        // Ends and end tangents kept: G1 continuity with the neighbours.
        assert_eq!(fit[0].p[0], c.p[0]);
        assert_eq!(fit.last().unwrap().p[3], c.p[3]);
        let t0 = (fit[0].p[1] - fit[0].p[0]).normalize();
        assert!((t0 - (c.p[1] - c.p[0]).normalize()).hypot() < 1e-12);
    }

    #[test]
    fn compensation_keeps_speed_within_two_percent() {
        // A piece with ratio 1.04: F |B'| stays within sqrt(1.04) of the wanted feed.
        let c = Cubic::new(
            Point::new(0.0, 0.0),
            Point::new(3.0, 0.0),
            Point::new(6.2, 0.3),
            Point::new(9.0, 1.5),
        );
        let r = speed_ratio(&c, 0.0, 1.0);
        assert!(r > 1.0 && r < 1.2, "{r}");
        let f = compensated_feed(1800.0, &c);
        let (lo, hi) = sampled(&c, 0.0, 1.0);
        let worst = ((f * lo / 1800.0).ln().abs()).max((f * hi / 1800.0).ln().abs());
        assert!((worst.exp() - r.sqrt()).abs() < 1e-6);
    }
}
