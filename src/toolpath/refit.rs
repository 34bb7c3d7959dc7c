//! Fit runs of offset arcs that came from one cubic back to cubics within a tolerance.
//!
//! A run is tangent-continuous (the arcs are offsets of a tangent-continuous biarc chain), so
//! it is a regular curve for kurbo's fitter. Each fitted cubic is checked both ways on samples;
//! where the check fails the run is halved at a segment joint, down to single arcs, which are
//! kept as they are (they are within the biarc tolerance of the exact offset already).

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

fn fit_range(run: &ArcRun, i0: usize, i1: usize, acc: f64, out: &mut Vec<Segment>) {
    if i1 - i0 == 1 {
        out.push(run.segs[i0]);
        return;
    }
    let total = run.total();
    let (t0, t1) = (run.cum[i0] / total, run.cum[i1] / total);
    if let Some(c) = fit_one(run, i0, i1, t0, t1, acc) {
        out.push(Segment::Cubic(c));
        return;
    }
    let im = (i0 + i1) / 2;
    fit_range(run, i0, im, acc, out);
    fit_range(run, im, i1, acc, out);
}

fn fit_one(run: &ArcRun, i0: usize, i1: usize, t0: f64, t1: f64, acc: f64) -> Option<Cubic> {
    let (c, _) = kurbo::fit_to_cubic(run, t0..t1, acc * FIT_SHARE)?;
    let mut q = Cubic::from_kurbo(c);
    // Pin the ends to the run's own joints (the fitter samples them; make them bit-exact).
    let a = run.segs[i0].start();
    let b = run.segs[i1 - 1].end();
    q.p[1] += a - q.p[0];
    q.p[0] = a;
    q.p[2] += b - q.p[3];
    q.p[3] = b;
    let part = &run.segs[i0..i1];
    for k in 0..CHECK_SAMPLES {
        let p = q.eval((k as f64 + 0.5) / CHECK_SAMPLES as f64);
        let d = part
            .iter()
            .map(|s| s.distance(p))
            .fold(f64::INFINITY, f64::min);
        if d.is_nan() || d > acc {
            return None;
        }
    }
    let per = (CHECK_SAMPLES / part.len()).max(2);
    for s in part {
        for k in 0..per {
            let p = s.eval((k as f64 + 0.5) / per as f64);
            let e = q.nearest(p).1;
            if e.is_nan() || e > acc {
                return None;
            }
        }
    }
    Some(q)
}
