//! Fit runs of offset arcs that came from tangent-continuous cubics back to cubics within a
//! tolerance.
//!
//! A run is tangent-continuous (the arcs are offsets of a tangent-continuous biarc chain, across
//! the joints of input cubics that meet smoothly), so it is a regular curve for kurbo's fitter.
//! Each fitted cubic is checked both ways on samples. From each joint the longest stretch that
//! one cubic fits is taken (greedy, binary search on the end joint); a stretch of a single arc
//! is kept as it is (it is within the biarc tolerance of the exact offset already).

use crate::geom2d::{Cubic, Segment};
use kurbo::{CurveFitSample, ParamCurveFit, Point, Vec2};

/// Share of the accuracy handed to kurbo's fitter (its error estimate is approximate; the
/// two-sided check below enforces the full accuracy).
const FIT_SHARE: f64 = 0.8;
/// Samples per fitted cubic for the two-sided check (each way).
const CHECK_SAMPLES: usize = 24;

/// A chain of lines and arcs parameterised by arc length over [0, 1].
struct ArcRun<'a> {
    segs: &'a [Segment],
    /// Cumulative length at the start of each segment, plus the total at the end.
    cum: Vec<f64>,
}

impl ArcRun<'_> {
    fn total(&self) -> f64 {
        *self.cum.last().unwrap()
    }
    fn locate(&self, t: f64) -> (usize, f64) {
        let s = t.clamp(0.0, 1.0) * self.total();
        let i = match self.cum.binary_search_by(|c| c.total_cmp(&s)) {
            Ok(i) => i,
            Err(i) => i.saturating_sub(1),
        }
        .min(self.segs.len() - 1);
        let len = self.cum[i + 1] - self.cum[i];
        let u = if len > 0.0 {
            ((s - self.cum[i]) / len).clamp(0.0, 1.0)
        } else {
            0.0
        };
        (i, u)
    }
}

impl ParamCurveFit for ArcRun<'_> {
    fn sample_pt_tangent(&self, t: f64, _sign: f64) -> CurveFitSample {
        let (p, d) = self.sample_pt_deriv(t);
        CurveFitSample { p, tangent: d }
    }
    fn sample_pt_deriv(&self, t: f64) -> (Point, Vec2) {
        let (i, u) = self.locate(t);
        let s = &self.segs[i];
        (s.eval(u), s.tangent(u) * self.total())
    }
    fn break_cusp(&self, _range: std::ops::Range<f64>) -> Option<f64> {
        None
    }
}

/// Replace the tangent-continuous run `segs` by cubics within `acc` of it (mm, both ways),
/// appended to `out`. Pieces that cannot be fitted stay as they are.
pub(crate) fn refit_run(segs: &[Segment], acc: f64, out: &mut Vec<Segment>) {
    if segs.len() <= 1 {
        out.extend_from_slice(segs);
        return;
    }
    // A straight input cubic offsets to collinear lines: one line, not a cubic.
    let (a, b) = (segs[0].start(), segs[segs.len() - 1].end());
    let chord = crate::geom2d::Line::new(a, b);
    if segs.iter().all(|g| {
        matches!(g, Segment::Line(_))
            && chord.nearest(g.start()).1 <= 1e-9
            && chord.nearest(g.end()).1 <= 1e-9
    }) && (b - a).hypot() > 0.0
    {
        out.push(Segment::line(a, b));
        return;
    }
    let mut cum = Vec::with_capacity(segs.len() + 1);
    let mut s = 0.0;
    cum.push(0.0);
    for g in segs {
        s += g.length();
        cum.push(s);
    }
    if s.is_nan() || s <= 0.0 {
        out.extend_from_slice(segs);
        return;
    }
    let run = ArcRun { segs, cum };
    fit_range(&run, 0, segs.len(), acc, out);
}

/// Greedy: from each start, the longest stretch of whole segments one cubic fits (the whole
/// rest first, up to [`MAX_STRETCH`] segments, then a binary search on the end), so a run that
/// no single cubic fits is covered by as few cubics as its joints allow. The search first asks
/// for speed-uniform cubics ([`UNIFORM_RATIO`]); where not even two segments have one, for any
/// cubic. A stretch of one segment stays as it is.
fn fit_range(run: &ArcRun, i0: usize, i1: usize, acc: f64, out: &mut Vec<Segment>) {
    let total = run.total();
    let fit = |a: usize, b: usize, uniform: bool| {
        fit_one(
            run,
            a,
            b,
            run.cum[a] / total,
            run.cum[b] / total,
            acc,
            uniform,
        )
    };
    let mut i = i0;
    while i < i1 {
        if i1 - i == 1 {
            out.push(run.segs[i]);
            return;
        }
        let end = i1.min(i + MAX_STRETCH);
        let mut next = None;
        for uniform in [true, false] {
            if let Some(c) = fit(i, end, uniform) {
                next = Some((end, c));
                break;
            }
            // `lo` fits (one segment always does, as itself), `hi` does not.
            let (mut lo, mut hi) = (i + 1, end);
            let mut best = None;
            while hi - lo > 1 {
                let mid = (lo + hi) / 2;
                match fit(i, mid, uniform) {
                    Some(c) => {
                        lo = mid;
                        best = Some(c);
                    }
                    None => hi = mid,
                }
            }
            if let Some(c) = best {
                next = Some((lo, c));
                break;
            }
        }
        match next {
            Some((j, c)) => {
                out.push(Segment::Cubic(c));
                i = j;
            }
            None => {
                out.push(run.segs[i]);
                i += 1;
            }
        }
    }
}

/// Most segments one refitted cubic spans: a trial costs time in proportion to its segments,
/// and a loop of thousands of biarcs is not tried whole at every piece. (Biarcs are within
/// tol / 8 of their cubic, so one cubic rarely spans more than a few dozen.)
const MAX_STRETCH: usize = 256;

/// Largest max |B'| / min |B'| (sampled) of a cubic the greedy search prefers. Marlin's G5
/// interpolates E linearly in the parameter, so the G-code writer splits a cubic whose
/// parameter speed varies more than 4 %; a wall made of cubics within this ratio is written
/// as it is.
const UNIFORM_RATIO: f64 = 1.035;

/// Sampled max |B'| / min |B'| of `c`.
fn speed_ratio(c: &Cubic) -> f64 {
    let (mut lo, mut hi) = (f64::INFINITY, 0.0f64);
    for k in 0..=16 {
        let s = c.deriv(k as f64 / 16.0).hypot();
        lo = lo.min(s);
        hi = hi.max(s);
    }
    if lo > 0.0 { hi / lo } else { f64::INFINITY }
}

/// A cubic from the run's joint `i0` to joint `i1` within `acc` both ways, or None: kurbo's
/// geometric fit, and with `uniform` also a least-squares fit at equal arc-length steps (which
/// gives near-uniform parameter speed); with `uniform` the cubic must be within
/// [`UNIFORM_RATIO`].
fn fit_one(
    run: &ArcRun,
    i0: usize,
    i1: usize,
    t0: f64,
    t1: f64,
    acc: f64,
    uniform: bool,
) -> Option<Cubic> {
    let a = run.segs[i0].start();
    let b = run.segs[i1 - 1].end();
    let geometric = || {
        let (c, _) = kurbo::fit_to_cubic(run, t0..t1, acc * FIT_SHARE)?;
        let mut q = Cubic::from_kurbo(c);
        // Pin the ends to the run's own joints (the fitter samples them; make them bit-exact).
        q.p[1] += a - q.p[0];
        q.p[0] = a;
        q.p[2] += b - q.p[3];
        q.p[3] = b;
        Some(q)
    };
    let part = &run.segs[i0..i1];
    let geo = geometric();
    if !uniform {
        return geo.filter(|q| within(q, part, acc));
    }
    if let Some(q) = geo.filter(|q| speed_ratio(q) <= UNIFORM_RATIO) {
        return within(&q, part, acc).then_some(q);
    }
    // The handles between the geometric fit's (best shape) and the arc-length fit's (uniform
    // speed): the one nearest the geometric fit that is uniform enough (bisection).
    let uni = arclen_fit(run, i0, i1, t0, t1)?;
    if speed_ratio(&uni) > UNIFORM_RATIO {
        return None;
    }
    let Some(g) = geo else {
        return within(&uni, part, acc).then_some(uni);
    };
    let (ta, tb) = (run.segs[i0].tangent(0.0), run.segs[i1 - 1].tangent(1.0));
    let (ga, gb) = ((g.p[1] - a).dot(ta), (b - g.p[2]).dot(tb));
    let (ua, ub) = ((uni.p[1] - a).dot(ta), (b - uni.p[2]).dot(tb));
    let blend = |l: f64| {
        let (al, be) = (ga + (ua - ga) * l, gb + (ub - gb) * l);
        Cubic::new(a, a + ta * al, b - tb * be, b)
    };
    let (mut lo, mut hi) = (0.0, 1.0);
    for _ in 0..12 {
        let m = 0.5 * (lo + hi);
        if speed_ratio(&blend(m)) <= UNIFORM_RATIO {
            hi = m;
        } else {
            lo = m;
        }
    }
    let q = blend(hi);
    within(&q, part, acc).then_some(q)
}

/// `q` and the segments `part` are within `acc` of each other both ways (on samples).
fn within(q: &Cubic, part: &[Segment], acc: f64) -> bool {
    for k in 0..CHECK_SAMPLES {
        let p = q.eval((k as f64 + 0.5) / CHECK_SAMPLES as f64);
        let d = part
            .iter()
            .map(|s| s.distance(p))
            .fold(f64::INFINITY, f64::min);
        if d.is_nan() || d > acc {
            return false;
        }
    }
    let per = (CHECK_SAMPLES / part.len()).max(2);
    for s in part {
        for k in 0..per {
            let p = s.eval((k as f64 + 0.5) / per as f64);
            let e = q.nearest(p).1;
            if e.is_nan() || e > acc {
                return false;
            }
        }
    }
    true
}

/// Least-squares cubic through the run's points at equal arc-length steps over [t0, t1] (the
/// run is parameterised by arc length), ends pinned to the joints, handles along the end
/// tangents.
fn arclen_fit(run: &ArcRun, i0: usize, i1: usize, t0: f64, t1: f64) -> Option<Cubic> {
    const N: usize = 24;
    let a = run.segs[i0].start();
    let b = run.segs[i1 - 1].end();
    let ta = run.segs[i0].tangent(0.0);
    let tb = run.segs[i1 - 1].tangent(1.0);
    let pts = (1..N).map(|k| {
        let u = k as f64 / N as f64;
        let (p, _) = run.sample_pt_deriv(t0 + (t1 - t0) * u);
        (u, crate::geom2d::Point::new(p.x, p.y))
    });
    crate::geom2d::fit_handles(a, ta, b, tb, pts)
}
