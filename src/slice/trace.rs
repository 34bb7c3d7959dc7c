//! Sections of free-form faces: the level set z(u, v) = h traced on the surface.
//!
//! From every boundary crossing that enters the face, the tracer walks along t = z x n (material
//! on the left) with a predictor step in (u, v) and a Newton corrector back onto z = h, adapting
//! the step to the turning of the curve, until it reaches a crossing that leaves the face. Closed
//! sections inside the face (a bump cut below its top) are found from sign changes on a grid over
//! the face's (u, v) box that no traced piece passed through. The traced points are exact (on the
//! surface and on the plane to 1e-12 mm); cubics are then fitted to the true curve within the
//! tolerance, the fitting source projecting interpolated (u, v) back onto the level set.

use super::debug_level;
use super::fit::{Source, fit_cubics_within};
use super::pieces::{FaceCrossing, FaceCtx, Piece};
use super::uvtest::UvBoundary;
use crate::brep::surface::{Surface, nearest_turn};
use crate::brep::topology::{Face, OrientedEdge, Solid};
use crate::geom2d::{Point, Segment, Vec2};
use truck_base::cgmath64::{InnerSpace, Point3, Vector3};

/// Largest turn of the tangent per step, radians.
const MAX_TURN: f64 = 0.12;
/// Largest gap between a face's boundary and its surface that a trace bridges (mm).
const EDGE_GAP: f64 = 0.07;
/// Steps per piece before the tracer gives up.
const MAX_STEPS: usize = 200_000;
/// Largest step of a trace in a periodic parameter, as a part of the period: the fitting source
/// interpolates (u, v) between trace points, which on a surface whose speed varies round its
/// period (a rounded-rectangle tube) must stay near the curve; and a closed trace closes only
/// where it meets its start within a step in (u, v) too.
const UV_STEP: f64 = 1.0 / 16.0;
/// How far the middle of a step's (u, v), projected onto the level set, may land from the middle
/// of its chord, in chords (see `walk`).
const MID_SLACK: f64 = 0.1;
/// Largest gap, in tolerances, that closes a closed trace onto its start.
const CLOSE_GAP: f64 = 20.0;
/// Cells per side of the grid over a face's (u, v) box whose sign changes seed closed sections.
pub const SEED_GRID: usize = 32;
/// Largest distance, in tolerances, between an entering and an exiting crossing of a face that a
/// failed trace joins by a null piece (see `null_piece_exit`).
const NULL_PIECE: f64 = 4.0;

/// Newton onto z = h along the (u, v) gradient. Returns the corrected point or None.
///
/// The iterate is kept inside the box where the surface is evaluated as itself
/// ([`Surface::eval_box`]; a B-spline is held constant past it, so a step out there would stall):
/// a parameter on a side of the box that the step pushes outward is held there and the step is
/// taken along the other one (projected Newton), so a crossing just past a B-spline's edge
/// corrects onto the plane along that edge instead of failing.
fn correct(
    s: &Surface,
    h: f64,
    mut u: f64,
    mut v: f64,
) -> Option<(f64, f64, Point3, Vector3, Vector3)> {
    let (bu, bv) = s.eval_box();
    u = u.clamp(bu.0, bu.1);
    v = v.clamp(bv.0, bv.1);
    for _ in 0..40 {
        let (p, su, sv) = s.ders(u, v);
        let f = p.z - h;
        if f.abs() < 1e-13 * (1.0 + h.abs()) {
            return Some((u, v, p, su, sv));
        }
        let (gu, gv) = (su.z, sv.z);
        let (mut wu, mut wv) = metric_gradient(su, sv);
        // Held sides: at the box edge with the Newton step pointing out of it. Along the other
        // parameter alone, the step is the plain one.
        let held = |x: f64, b: (f64, f64), w: f64| {
            (x <= b.0 && -f * w < 0.0) || (x >= b.1 && -f * w > 0.0)
        };
        if held(u, bu, wu) {
            (wu, wv) = (0.0, gv);
        }
        if held(v, bv, wv) {
            (wu, wv) = (if held(u, bu, gu) { 0.0 } else { gu }, 0.0);
        }
        let gw = gu * wu + gv * wv;
        if gw.is_nan() || gw.abs() < 1e-300 {
            return None;
        }
        u = (u - f * wu / gw).clamp(bu.0, bu.1);
        v = (v - f * wv / gw).clamp(bv.0, bv.1);
        if !(u.is_finite() && v.is_finite()) {
            return None;
        }
    }
    // Within 1e-9 mm, or within what the parameters' own resolution can reach: a HOOPS
    // SolidWorks extrusion spans 4 mm in 2e-7 of v, so one ulp of v moves z by 2.2e-9 mm.
    let (p, su, sv) = s.ders(u, v);
    let ulp = |x: f64| x.abs().max(f64::MIN_POSITIVE) * f64::EPSILON;
    let reach = 4.0 * (su.z.abs() * ulp(u) + sv.z.abs() * ulp(v));
    if (p.z - h).abs() < reach.max(1e-9) {
        Some((u, v, p, su, sv))
    } else {
        None
    }
}

/// The (u, v) direction of steepest ascent of z on the surface (G^-1 grad z, G the surface's
/// metric), as a multiple: a Newton step along it reaches the level set by the shortest way over
/// the surface, across the section curve. The plain (u, v) gradient moves along the curve where
/// the parameters' speeds differ: a SolidWorks chamfer band runs 1000 mm per unit of u and
/// 0.6 mm per unit of v, and corrections slid 80 um along its section and back, so the fitting
/// source between two trace points 1.6 mm apart ran back and forth (690 segments over 2 mm, no
/// outer wall on that layer). Where the metric is degenerate (a pole), the plain gradient.
fn metric_gradient(su: Vector3, sv: Vector3) -> (f64, f64) {
    let (a11, a12, a22) = (su.dot(su), su.dot(sv), sv.dot(sv));
    let det = a11 * a22 - a12 * a12;
    let (gu, gv) = (su.z, sv.z);
    let regular = det > 1e-10 * a11 * a22 && det > 1e-300;
    if !regular {
        return (gu, gv);
    }
    ((a22 * gu - a12 * gv) / det, (a11 * gv - a12 * gu) / det)
}

/// Unit direction of travel at a surface point and the (u, v) rate giving unit speed along it.
fn direction(su: Vector3, sv: Vector3, sign: f64) -> Option<(Vector3, f64, f64)> {
    let n = su.cross(sv) * sign;
    let t = Vector3::new(0.0, 0.0, 1.0).cross(n);
    let tm = t.magnitude();
    if tm < 1e-300 {
        return None;
    }
    let t = t / tm;
    // Solve [su sv] (du, dv) = t in the least-squares sense.
    let (a11, a12, a22) = (su.dot(su), su.dot(sv), sv.dot(sv));
    let (b1, b2) = (su.dot(t), sv.dot(t));
    let det = a11 * a22 - a12 * a12;
    if det.abs() < 1e-300 {
        return None;
    }
    Some((t, (b1 * a22 - b2 * a12) / det, (a11 * b2 - a12 * b1) / det))
}

/// A traced section curve: exact points with their (u, v).
pub struct Trace {
    pub pts: Vec<Point3>,
    pub uv: Vec<(f64, f64)>,
}

struct Domain {
    u: (f64, f64),
    v: (f64, f64),
    up: bool,
    vp: bool,
}

fn domain_of(cx: &FaceCtx) -> Domain {
    let d = cx.face.surface.domain();
    // Unbounded directions (planes, cylinders, cones, extrusions) are not a stop: the exit
    // crossings are.
    let clip = |r: (f64, f64)| (r.0.max(-1e9), r.1.min(1e9));
    Domain {
        u: clip(d.u),
        v: clip(d.v),
        up: d.u_period.is_some(),
        vp: d.v_period.is_some(),
    }
}

enum End {
    Crossing(usize),
    Closed,
    DomainEdge,
}

/// Walk from (u, v) until an exit crossing, the start (closed), or the domain edge. `aims[k]` is
/// exit k's foot on the traced level set (see [`level_foot`]).
fn walk(
    cx: &FaceCtx,
    start: (f64, f64),
    exits: &[FaceCrossing],
    aims: &[Aim],
    closed_seed: bool,
    size: f64,
) -> Result<(Trace, End), String> {
    let s = &cx.face.surface;
    let h = cx.h;
    let dom = domain_of(cx);
    let (mut u, mut v, mut p, mut su, mut sv) = match correct(s, h, start.0, start.1) {
        Some(x) => x,
        None => {
            if debug_level() >= 1 {
                let (p0, su0, sv0) = s.ders(start.0, start.1);
                let d = s.domain();
                eprintln!(
                    "face #{} ({}): start uv ({:.9}, {:.9}) dom {:?} {:?} p {:?} z-h {:.3e} su {:?} sv {:?}",
                    cx.face.id,
                    s.kind(),
                    start.0,
                    start.1,
                    d.u,
                    d.v,
                    p0,
                    p0.z - h,
                    su0,
                    sv0
                );
            }
            return Err(NOT_ON_PLANE.into());
        }
    };
    let mut tr = Trace {
        pts: vec![p],
        uv: vec![(u, v)],
    };
    // The surface's periods, and the largest step in a periodic parameter: UV_STEP of the
    // period (None: not periodic).
    let periods = {
        let d = s.domain();
        (d.u_period, d.v_period)
    };
    let uv_max = (
        periods.0.map(|p| p * UV_STEP),
        periods.1.map(|p| p * UV_STEP),
    );
    let uv_ok = |cu: f64, cv: f64, u: f64, v: f64| {
        uv_max.0.is_none_or(|m| (cu - u).abs() <= m) && uv_max.1.is_none_or(|m| (cv - v).abs() <= m)
    };
    // The fitting source takes the curve between two trace points from their interpolated
    // (u, v), projected onto the level set: on a long step of a rational surface whose speed
    // varies (a 1.3 m SolidWorks part took 20 mm steps) that lands away from the arc between
    // them. A step is kept where the middle (u, v) lands within MID_SLACK of the chord's length
    // from the chord's middle (an arc turning MAX_TURN is 0.015 chords off it).
    let mid_ok = |(u, v, p): (f64, f64, Point3), (cu, cv, cp): (f64, f64, Point3)| {
        let chord = (cp - p).magnitude();
        if chord <= 50.0 * cx.tol {
            return true;
        }
        match correct(s, h, 0.5 * (u + cu), 0.5 * (v + cv)) {
            Some((_, _, mp, _, _)) => (mp - (p + (cp - p) * 0.5)).magnitude() <= MID_SLACK * chord,
            None => false,
        }
    };
    let l_max = (size / 16.0).max(cx.tol * 20.0);
    let l_min = 1e-9 * size.max(1.0);
    let mut l = (size / 64.0).max(cx.tol * 4.0).min(l_max);
    let mut travelled = 0.0;
    let p_start = p;
    // Off the parameter domain since trace point k (the domain edge point, its uv), since when.
    let mut outside: Option<(usize, Point3, (f64, f64))> = None;
    let mut outside_from = 0.0;
    let outside_max = (0.05 * size).max(20.0 * cx.tol).min(2.0);
    for _ in 0..MAX_STEPS {
        let (t0, du, dv) =
            direction(su, sv, cx.pf.sign).ok_or("the surface is singular along the section")?;
        // Predictor-corrector with step control on the turn of the tangent.
        let next = loop {
            let (nu, nv) = (u + du * l, v + dv * l);
            if let Some((cu, cv, cp, csu, csv)) = correct(s, h, nu, nv)
                && let Some((t1, _, _)) = direction(csu, csv, cx.pf.sign)
            {
                let turn = t0.dot(t1).clamp(-1.0, 1.0).acos();
                let chord = (cp - p).magnitude();
                // Ahead along the tangent: Newton from a predicted point past a domain edge can
                // land on the level set behind the step's start, where the tangent agrees (a
                // SolidWorks corner patch whose level set runs along its edge: the trace went
                // back and forth 0.15 mm twelve times, 30 um off at the wall).
                if turn <= MAX_TURN
                    && (cp - p).dot(t0) > 0.5 * chord
                    && chord > 0.25 * l
                    && chord < 2.0 * l
                    && uv_ok(cu, cv, u, v)
                    && mid_ok((u, v, p), (cu, cv, cp))
                {
                    break Some((cu, cv, cp, csu, csv, turn));
                }
            }
            if l <= l_min {
                break None;
            }
            l = (l * 0.5).max(l_min);
        };
        let Some((nu, nv, np, nsu, nsv, turn)) = next else {
            if let Some((k, ep, euv)) = outside {
                // Stalled on the extrapolated surface: where the face's boundary is there, within
                // what STEP writers leave between a face's edges and its surface (real files:
                // up to ~0.07 mm), the exit is that crossing.
                let near = exits
                    .iter()
                    .enumerate()
                    .map(|(i, x)| (i, (x.p - p).magnitude()))
                    .min_by(|a, b| a.1.total_cmp(&b.1));
                if let Some((i, d)) = near.filter(|n| n.1 <= EDGE_GAP) {
                    if debug_level() >= 1 {
                        eprintln!(
                            "face #{}: outside the domain, joined exit crossing {} at {:.2e} mm",
                            cx.face.id, exits[i].id, d
                        );
                    }
                    let x = exits[i];
                    let (xu, xv) = s.inverse(x.p, Some((u, v)));
                    tr.pts.push(x.p);
                    tr.uv.push((xu, xv));
                    return Ok((tr, End::Crossing(i)));
                }
                // Otherwise end on the domain edge after all.
                if debug_level() >= 1 {
                    eprintln!(
                        "face #{}: stalled outside the domain at ({:.6}, {:.6})",
                        cx.face.id, p.x, p.y
                    );
                }
                tr.pts.truncate(k);
                tr.uv.truncate(k);
                tr.pts.push(ep);
                tr.uv.push(euv);
                return Ok((tr, End::DomainEdge));
            }
            return Err(format!(
                "{STALLED} at ({:.6}, {:.6}, {:.6}), (u, v) = ({u:.9}, {v:.9}) in [{:.6}, {:.6}] x [{:.6}, {:.6}], |Su| = {:.3e}, |Sv| = {:.3e}",
                p.x,
                p.y,
                p.z,
                dom.u.0,
                dom.u.1,
                dom.v.0,
                dom.v.1,
                su.magnitude(),
                sv.magnitude()
            ));
        };
        // Left the parameter domain?
        let out_u = !dom.up && (nu < dom.u.0 || nu > dom.u.1);
        let out_v = !dom.vp && (nv < dom.v.0 || nv > dom.v.1);
        // Exit crossing on this step?
        let (a, b) = (p, np);
        let ab = b - a;
        let ab2 = ab.magnitude2();
        // (lam, exit, by its aim)
        let mut hit: Option<(f64, usize, bool)> = None;
        for (k, x) in exits.iter().enumerate() {
            // The crossing itself or its foot on the level set: a face's edges lie off its
            // surface by the writer's tolerance, which can be more than the test's slack.
            let near = |q: Point3| {
                let lam = if ab2 > 0.0 {
                    ((q - a).dot(ab) / ab2).clamp(0.0, 1.0)
                } else {
                    0.0
                };
                (lam, (a + ab * lam - q).magnitude())
            };
            let (l0, d0) = near(x.p);
            let (l1, d1) = aims.get(k).map_or((l0, d0), |q| near(q.0));
            let (lam, d) = if d1 < d0 { (l1, d1) } else { (l0, d0) };
            let thr = 0.05 * ab2.sqrt() + 1e-7;
            if d <= thr && (travelled > 0.0 || lam > 1e-9) && hit.is_none_or(|hh| lam < hh.0) {
                hit = Some((lam, k, d1 < d0));
            }
        }
        // Met off the step by more than the writer's gap, where the section runs against the
        // step: the exit lies on a branch of the section that comes back, and the section runs
        // on past it and turns (a CimatronE chair's seat: a 50 mm step jumped the section's
        // 1.6 mm tongue to the exit 2.4 mm past its end, and the fitting source followed the
        // tongue with its tangents reversed). The step is taken again shorter.
        if let Some((lam, k, by_aim)) = hit
            && l > l_min
        {
            let q = if by_aim { aims[k].0 } else { exits[k].p };
            if (q - (a + ab * lam)).magnitude() > EDGE_GAP {
                // Its (u, v): from where it lies along the step, or from anywhere (a sharp
                // turn folds the surface near the step onto the other branch's side).
                let guess = (u + (nu - u) * lam, v + (nv - v) * lam);
                let (qu, qv) = [s.inverse(q, Some(guess)), s.inverse(q, None)]
                    .into_iter()
                    .min_by(|x, y| {
                        let d = |w: &(f64, f64)| (s.eval(w.0, w.1) - q).magnitude();
                        d(x).total_cmp(&d(y))
                    })
                    .expect("two");
                let (_, qsu, qsv) = s.ders(qu, qv);
                if direction(qsu, qsv, cx.pf.sign).is_some_and(|t| t.0.dot(ab) < 0.0) {
                    l = (l * 0.5).max(l_min);
                    continue;
                }
            }
        }
        if let Some((lam, k, by_aim)) = hit {
            let x = exits[k];
            // Met at the boundary's foot, off the crossing by more than the tolerance (the edge
            // off the surface by the writer's gap): the trace ends on the foot, and the stitcher
            // bridges the gap. Ended on the crossing, the last span would run along the level
            // set to where the crossing's own (u, v) corrects onto it (a SolidWorks fillet of
            // voron0_rpi: 35 um past the foot and back in a line, 9 um off OCCT's section).
            if by_aim
                && let Some((ap, Some(auv))) = aims.get(k).copied()
                && (ap - x.p).magnitude() > cx.tol
            {
                if debug_level() >= 1 {
                    eprintln!(
                        "face #{}: exit {} at its boundary foot, {:.2e} mm off it",
                        cx.face.id,
                        x.id,
                        (ap - x.p).magnitude()
                    );
                }
                tr.pts.push(ap);
                tr.uv.push(auv);
                return Ok((tr, End::Crossing(k)));
            }
            // (u, v) of the crossing, started from where it lies along the step (from the step's
            // end, Newton may settle past a seam or on the extrapolated surface).
            let guess = (u + (nu - u) * lam, v + (nv - v) * lam);
            let (xu, xv) = {
                let inv = s.inverse(x.p, Some(guess));
                // Keep the guess when Newton went astray (a closed B-spline's seam).
                if (s.eval(inv.0, inv.1) - x.p).magnitude()
                    <= (s.eval(guess.0, guess.1) - x.p).magnitude()
                {
                    inv
                } else {
                    guess
                }
            };
            if debug_level() >= 1 {
                let q = s.eval(xu, xv);
                eprintln!(
                    "face #{}: exit {} at lam {lam:.3}, uv ({xu:.6}, {xv:.6}) from ({:.6}, {:.6}), {:.2e} mm off, domain {:?}",
                    cx.face.id,
                    x.id,
                    guess.0,
                    guess.1,
                    (q - x.p).magnitude(),
                    s.domain()
                );
            }
            tr.pts.push(x.p);
            tr.uv.push((xu, xv));
            return Ok((tr, End::Crossing(k)));
        }
        if (out_u || out_v) && outside.is_none() {
            // Where the step leaves the domain: bisect it.
            let (mut lo, mut hi) = (0.0, 1.0);
            let inside = |f: f64| {
                let (uu, vv) = (u + (nu - u) * f, v + (nv - v) * f);
                (dom.up || (uu >= dom.u.0 && uu <= dom.u.1))
                    && (dom.vp || (vv >= dom.v.0 && vv <= dom.v.1))
            };
            for _ in 0..60 {
                let m = 0.5 * (lo + hi);
                if inside(m) { lo = m } else { hi = m }
            }
            let (eu, ev) = (
                (u + (nu - u) * lo).clamp(dom.u.0, dom.u.1),
                (v + (nv - v) * lo).clamp(dom.v.0, dom.v.1),
            );
            let ep = s.eval(eu, ev);
            let ep = Point3::new(ep.x, ep.y, h);
            if exits.is_empty() {
                tr.pts.push(ep);
                tr.uv.push((eu, ev));
                return Ok((tr, End::DomainEdge));
            }
            // Writers trim faces with edges that lie a little past the surface's parameter
            // domain (within their modelling tolerance): go on along the extrapolated surface
            // (the B-spline's end polynomials) for a short way, looking for the exit crossing.
            outside = Some((tr.pts.len(), ep, (eu, ev)));
            outside_from = travelled;
        } else if !(out_u || out_v) {
            outside = None;
        }
        if let Some((k, ep, euv)) = outside
            && travelled - outside_from > outside_max
        {
            if debug_level() >= 1 {
                eprintln!(
                    "face #{}: {:.4} mm outside the domain without an exit, at ({:.6}, {:.6}), uv ({nu:.6}, {nv:.6})",
                    cx.face.id,
                    travelled - outside_from,
                    np.x,
                    np.y
                );
            }
            tr.pts.truncate(k);
            tr.uv.truncate(k);
            tr.pts.push(ep);
            tr.uv.push(euv);
            return Ok((tr, End::DomainEdge));
        }
        // Back at the start on this step? (As for an exit: the start's distance from the step's
        // chord; a long step can straddle the start with both ends more than half a step away.)
        let passes_start = closed_seed && travelled > 0.0 && {
            let lam = if ab2 > 0.0 {
                ((p_start - a).dot(ab) / ab2).clamp(0.0, 1.0)
            } else {
                0.0
            };
            lam > 0.0 && (a + ab * lam - p_start).magnitude() <= 0.05 * ab2.sqrt() + 1e-7
        };
        travelled += (np - p).magnitude();
        let to_start = (np - p_start).magnitude();
        // The start in (u, v) too, its periodic parameters next to this step's end: a surface
        // can touch itself (the windings of a coil), where the level set meets the start's
        // point on another sheet.
        let start_uv = {
            let (mut u0, mut v0) = tr.uv[0];
            if let Some(per) = periods.0 {
                u0 += per * ((nu - u0) / per).round();
            }
            if let Some(per) = periods.1 {
                v0 += per * ((nv - v0) / per).round();
            }
            (u0, v0)
        };
        // Only closed traces look for their start.
        let same_sheet = closed_seed
            && (uv_ok(start_uv.0, start_uv.1, nu, nv) || uv_ok(start_uv.0, start_uv.1, u, v));
        let passes_start = passes_start && same_sheet;
        let near_start = closed_seed
            && same_sheet
            && travelled > 3.0 * l
            && !passes_start
            && to_start < 0.5 * l.max((np - p).magnitude());
        if near_start && to_start > CLOSE_GAP * cx.tol {
            // Near the start but not on it: closing here would leave a step that long, whose
            // (u, v) chord the fitting source projects back onto the level set (on a seamless
            // tube a 0.9 mm closing step ran half a period round it and projected onto the far
            // side). Go on with steps no longer than the distance left, onto the start.
            l = l.min(to_start);
        } else if closed_seed && travelled > 3.0 * l && (passes_start || near_start) {
            // The start again, its periodic parameters unwrapped next to the last point so the
            // closing step does not run back around the surface.
            let (u0, v0) = start_uv;
            if !passes_start {
                tr.pts.push(np);
                tr.uv.push((nu, nv));
            }
            tr.pts.push(p_start);
            tr.uv.push((u0, v0));
            return Ok((tr, End::Closed));
        }
        u = nu;
        v = nv;
        p = np;
        su = nsu;
        sv = nsv;
        tr.pts.push(p);
        tr.uv.push((u, v));
        if turn < MAX_TURN * 0.3 && !near_start {
            l = (l * 1.5).min(l_max);
        }
        if travelled > 1e3 * size.max(1.0) {
            return Err("trace did not end (runaway)".into());
        }
    }
    Err("trace exceeded its step budget".into())
}

/// The error of a trace whose start cannot be put on the plane.
const NOT_ON_PLANE: &str = "trace start is not on the plane";

/// For a crossing whose trace cannot start (no point of the surface near it is on the plane):
/// the nearest free exit within the writer's gap of it (EDGE_GAP, or twice the face's largest
/// loop gap), which a line then joins. A Fusion 360 keyboard case's face has a loop gap of
/// 0.65 mm between two edges; a plane through the gap put a crossing on the end of the lower
/// edge, 0.1 mm below the plane, and the whole layer failed.
fn gap_bridge_exit(cx: &FaceCtx, c: &FaceCrossing, avail: &[FaceCrossing]) -> Option<FaceCrossing> {
    let reach = gap_reach(cx);
    let x = avail
        .iter()
        .map(|x| (x, (x.p - c.p).magnitude()))
        .filter(|(_, d)| *d <= reach)
        .min_by(|a, b| a.1.total_cmp(&b.1))?;
    if debug_level() >= 1 {
        eprintln!(
            "face #{}: trace from crossing {} cannot start; bridged to exit {} {:.3} mm away",
            cx.face.id, c.id, x.0.id, x.1
        );
    }
    Some(*x.0)
}

/// How far from a crossing (or from where a trace left its face) an exit may be joined by a
/// line: the writer's gap, EDGE_GAP or twice the face's largest loop gap ([`loop_gap`]).
fn gap_reach(cx: &FaceCtx) -> f64 {
    EDGE_GAP.max(2.0 * loop_gap(cx.solid, cx.face))
}

/// The largest gap in 3D between one edge's end and the next edge's start in a face's loops:
/// writers leave a vertex off the curves that meet there (a SolidWorks 2025 battery
/// compartment: a fillet corner's vertex 0.17 mm off both its edges).
fn loop_gap(solid: &Solid, face: &Face) -> f64 {
    let ends = |oe: &OrientedEdge| oe.ends(&solid.edges);
    let mut gap: f64 = 0.0;
    for l in &face.loops {
        let n = l.edges.len();
        for i in 0..n {
            let (a, b) = (ends(&l.edges[i]).1, ends(&l.edges[(i + 1) % n]).0);
            gap = gap.max((a - b).magnitude());
        }
    }
    gap
}

/// A trace that ended on no crossing, having left the face's loops in (u, v) and run on along
/// the untrimmed surface (the SolidWorks corner of [`loop_gap`]: the level set leaves the face
/// through the gap between two edges, where the exit crossing lies off it, and ran 4.3 mm on
/// beside the next edge): cut where it left the loops for good and end on the nearest free
/// exit, where that lies within the writer's gap of the point it left by (EDGE_GAP, or twice
/// the face's largest loop gap). Returns that exit's index in `avail`.
fn rejoin_after_leaving(
    cx: &FaceCtx,
    uvb: &UvBoundary,
    tr: &mut Trace,
    avail: &[FaceCrossing],
) -> Option<usize> {
    let n = tr.uv.len();
    if n < 2 || avail.is_empty() {
        return None;
    }
    let inside = |q: (f64, f64)| uvb.contains(q.0, q.1);
    // The last point inside: the trace is outside after it. A trace outside from its start (the
    // level set crosses the face's corner only beyond the gap) leaves at its start.
    let k = (0..n - 1)
        .rev()
        .find(|&i| inside(tr.uv[i]) == Some(true))
        .unwrap_or(0);
    let (a, b) = (tr.uv[k], tr.uv[k + 1]);
    let (mut lo, mut hi) = (0.0, 1.0);
    if inside(a) == Some(true) {
        for _ in 0..40 {
            let m = 0.5 * (lo + hi);
            if inside((a.0 + (b.0 - a.0) * m, a.1 + (b.1 - a.1) * m)) == Some(true) {
                lo = m
            } else {
                hi = m
            }
        }
    }
    let p = tr.pts[k] + (tr.pts[k + 1] - tr.pts[k]) * lo;
    let reach = gap_reach(cx);
    let (i, d) = avail
        .iter()
        .enumerate()
        .map(|(i, x)| (i, (x.p - p).magnitude()))
        .min_by(|a, b| a.1.total_cmp(&b.1))?;
    if d > reach {
        return None;
    }
    if debug_level() >= 1 {
        eprintln!(
            "face #{}: trace left its loops at ({:.6}, {:.6}), {:.4} mm on; joined exit {} {:.2e} mm away",
            cx.face.id,
            p.x,
            p.y,
            tr.pts[k + 1..]
                .windows(2)
                .map(|w| (w[1] - w[0]).magnitude())
                .sum::<f64>(),
            avail[i].id,
            d
        );
    }
    let x = avail[i];
    // An exit behind the trace's start: it went the wrong way from the start (its first
    // steps only seemed inside, beside the crossed loop), and the piece is the bridge.
    let back = (x.p - tr.pts[0]).dot(tr.pts[1] - tr.pts[0]) < 0.0;
    if back && (x.p - tr.pts[0]).magnitude() > reach {
        return None;
    }
    let (k, lo) = if back { (0, 0.0) } else { (k, lo) };
    let xuv = cx.face.surface.inverse(x.p, Some(a));
    tr.pts.truncate(k + 1);
    tr.uv.truncate(k + 1);
    if d > cx.tol && lo > 0.0 {
        tr.pts.push(p);
        tr.uv.push((a.0 + (b.0 - a.0) * lo, a.1 + (b.1 - a.1) * lo));
    }
    tr.pts.push(x.p);
    tr.uv.push(xuv);
    Some(i)
}

/// How far along a trace from its ends (in tolerances) a hairpin is cut off, see
/// [`trim_hairpins`].
const HAIRPIN_REACH_TOLS: f64 = 50.0;

/// A trace between two crossings that leaves one of them the wrong way and turns back past it
/// (a hairpin of the level set just outside a face whose boundary edge lies microns off its
/// surface: a SolidWorks corner blend went 9 um away from its crossing and came back 3.7 um
/// beside it) would put a spike into the section, which the wall offsets cannot take. Within
/// `reach` of travel from either end, where a later step passes the end closer than half the
/// travel to it, the trace goes from the end straight to that step's nearest point instead.
fn trim_hairpins(tr: &mut Trace, reach: f64) {
    fn trim_start(tr: &mut Trace, reach: f64) {
        let n = tr.pts.len();
        if n < 3 {
            return;
        }
        let p0 = tr.pts[0];
        let mut travelled = 0.0;
        let mut cut: Option<(usize, f64, f64)> = None; // (step k: pts[k] -> pts[k + 1], lam, distance)
        for k in 1..n - 1 {
            travelled += (tr.pts[k] - tr.pts[k - 1]).magnitude();
            if travelled > reach {
                break;
            }
            let (a, b) = (tr.pts[k], tr.pts[k + 1]);
            let ab = b - a;
            let l2 = ab.magnitude2();
            if l2 <= 0.0 {
                continue;
            }
            let lam = ((p0 - a).dot(ab) / l2).clamp(0.0, 1.0);
            let d = (a + ab * lam - p0).magnitude();
            if lam < 1.0 && d < 0.5 * travelled && cut.is_none_or(|c| d < c.2) {
                cut = Some((k, lam, d));
            }
        }
        if let Some((k, lam, _)) = cut {
            let q = tr.pts[k] + (tr.pts[k + 1] - tr.pts[k]) * lam;
            let (u0, v0) = tr.uv[k];
            let (u1, v1) = tr.uv[k + 1];
            let quv = (u0 + (u1 - u0) * lam, v0 + (v1 - v0) * lam);
            let mut pts = vec![tr.pts[0]];
            let mut uv = vec![tr.uv[0]];
            if lam > 0.0 {
                pts.push(q);
                uv.push(quv);
            } else {
                pts.push(tr.pts[k]);
                uv.push(tr.uv[k]);
            }
            pts.extend_from_slice(&tr.pts[k + 1..]);
            uv.extend_from_slice(&tr.uv[k + 1..]);
            tr.pts = pts;
            tr.uv = uv;
        }
    }
    trim_start(tr, reach);
    tr.pts.reverse();
    tr.uv.reverse();
    trim_start(tr, reach);
    tr.pts.reverse();
    tr.uv.reverse();
}

/// The traced curve as an exact fitting source: interpolated (u, v) projected onto z = h.
struct TraceSource<'a> {
    s: &'a Surface,
    h: f64,
    sign: f64,
    /// The fitting tolerance (mm).
    tol: f64,
    tr: &'a Trace,
    cum: Vec<f64>,
}

impl Source for TraceSource<'_> {
    fn eval(&self, t: f64) -> (Point, Vec2) {
        let total = *self.cum.last().unwrap();
        let sv = (t.clamp(0.0, 1.0)) * total;
        let i = match self.cum.binary_search_by(|x| x.total_cmp(&sv)) {
            Ok(i) => i.min(self.cum.len() - 2),
            Err(i) => i.saturating_sub(1).min(self.cum.len() - 2),
        };
        let seg = self.cum[i + 1] - self.cum[i];
        let lam = if seg > 0.0 {
            (sv - self.cum[i]) / seg
        } else {
            0.0
        };
        let (p, tan) = if lam <= 0.0 {
            (self.tr.pts[i], None)
        } else if lam >= 1.0 {
            (self.tr.pts[i + 1], None)
        } else {
            let (u0, v0) = self.tr.uv[i];
            let (u1, v1) = self.tr.uv[i + 1];
            // A step across a periodic seam: interpolate to the other end's representative
            // nearest this one, not round the whole period (a closed B-spline of a Ploopy
            // button: v from -5.839 to 0.0 in a period of 5.881, the fitting source 4.5 mm off).
            let d = self.s.domain();
            let (u1, v1) = (
                nearest_turn(u1, u0, d.u_period),
                nearest_turn(v1, v0, d.v_period),
            );
            let (a, b) = (self.tr.pts[i], self.tr.pts[i + 1]);
            let on_chord = a + (b - a) * lam;
            match correct(self.s, self.h, u0 + (u1 - u0) * lam, v0 + (v1 - v0) * lam) {
                // The curve between two trace points stays near their chord (the walk bounds
                // its turn): a projection that lands farther from it than the chord is long
                // went off along a fold of the surface (a SolidWorks corner blend just past
                // its boundary: a 9 um step's source reached 0.17 mm back along the wall,
                // and the fitted section doubled back over it, 41 um off at the wall).
                Some((_, _, p, su, sv))
                    if (p - on_chord).magnitude() <= (b - a).magnitude().max(self.tol) =>
                {
                    (p, direction(su, sv, self.sign).map(|d| d.0))
                }
                _ => (on_chord, Some((b - a) / (b - a).magnitude().max(1e-300))),
            }
        };
        let tan = tan.unwrap_or_else(|| {
            // Tangent at a stored point: from the surface there.
            let k = if lam >= 1.0 { i + 1 } else { i };
            let (u, v) = self.tr.uv[k];
            let (_, su, sv) = self.s.ders(u, v);
            direction(su, sv, self.sign)
                .map(|d| d.0)
                .unwrap_or_else(|| {
                    let d = self.tr.pts[(i + 1).min(self.tr.pts.len() - 1)] - self.tr.pts[i];
                    d / d.magnitude().max(1e-300)
                })
        });
        // Along the trace: where the surface's normal turns over between two trace points (a
        // degenerate row of a rational B-spline), the level set's direction from the surface
        // points back along the curve (a 1.3 m SolidWorks part: 12 % of a trace reversed,
        // no cubic fitted).
        let chord = self.tr.pts[i + 1] - self.tr.pts[i];
        let tan = if tan.dot(chord) < 0.0 { -tan } else { tan };
        (Point::new(p.x, p.y), Vec2::new(tan.x, tan.y) * total)
    }
}

fn fit_trace(
    cx: &FaceCtx,
    tr: &Trace,
    out: &mut Vec<crate::geom2d::Segment>,
) -> Result<(), String> {
    if debug_level() >= 3 {
        for (q, uv) in tr.pts.iter().zip(&tr.uv) {
            eprintln!(
                "TRACE #{} {:.6} {:.6} {:.3e} uv {:.7} {:.7}",
                cx.face.id,
                q.x,
                q.y,
                q.z - cx.h,
                uv.0,
                uv.1
            );
        }
    }
    let mut cum = vec![0.0];
    for w in tr.pts.windows(2) {
        let l = cum.last().unwrap() + (w[1] - w[0]).magnitude();
        cum.push(l);
    }
    if *cum.last().unwrap() <= 0.0 {
        return Ok(());
    }
    let src = TraceSource {
        s: &cx.face.surface,
        h: cx.h,
        sign: cx.pf.sign,
        tol: cx.tol,
        tr,
        cum,
    };
    // Budget: 32 span fits per trace point (the trace's steps follow its turning).
    let n0 = out.len();
    let worst = fit_cubics_within(&src, cx.tol, 32 * tr.pts.len(), out);
    if debug_level() >= 3 {
        for g in &out[n0..] {
            eprintln!(
                "FIT #{} {:?} -> {:?} len {:.3e}",
                cx.face.id,
                g.start(),
                g.end(),
                g.length()
            );
        }
    }
    if worst > cx.tol {
        if debug_level() >= 1 {
            for (k, w) in tr.pts.windows(2).enumerate() {
                let d = (w[1] - w[0]).magnitude();
                if d > 0.3 {
                    eprintln!(
                        "  unfittable trace of face #{}: step {k} of {} is {d:.4} mm, uv {:?} -> {:?}",
                        cx.face.id,
                        tr.pts.len(),
                        tr.uv[k],
                        tr.uv[k + 1]
                    );
                }
            }
        }
        let p = tr.pts[0];
        return Err(format!(
            "face #{}: the section from ({:.6}, {:.6}) cannot be fitted within the tolerance {} mm (a span stays {:.6} mm off: the surface is not smooth there)",
            cx.face.id, p.x, p.y, cx.tol, worst
        ));
    }
    Ok(())
}

/// Parameters of a crossing to start a trace from: the inverse from the nearest boundary sample,
/// or, where that lands away from the point (a sample on a degenerate edge, whose (u, v) is any
/// point of a pole line, sends Newton to the wrong place), from a grid over the surface.
fn start_uv(s: &Surface, p: Point3, hint: Option<(f64, f64)>, size: f64) -> (f64, f64) {
    let a = s.inverse(p, hint);
    let da = (s.eval(a.0, a.1) - p).magnitude();
    if da <= 1e-6 * size.max(1.0) || hint.is_none() {
        return a;
    }
    let b = s.inverse(p, None);
    let db = (s.eval(b.0, b.1) - p).magnitude();
    if db < da { b } else { a }
}

/// Where the face's boundary meets the level set z = h next to a boundary crossing `p` of an edge
/// running along `dir`: the surface point on the plane that lies in the plane through `p`
/// spanned by the edge direction and the surface normal, i.e. where the edge projected onto the
/// surface crosses z = h. Newton from `(u, v)` (the projection of `p`) on those two conditions.
///
/// An edge lies off its face's surface by the writer's tolerance δ; on a nearly flat face every
/// point of the level set is then far from `p` (the nearest, the gradient foot, by δ over the
/// surface's slope; this one by δ over the edge's slope, along the edge). This one is where the
/// trace leaves or enters the face. None where the conditions are singular (the level set runs
/// along the boundary) or Newton does not converge.
fn boundary_foot(
    s: &Surface,
    h: f64,
    p: Point3,
    dir: Vector3,
    start: (f64, f64),
) -> Option<(f64, f64, Point3)> {
    let (bu, bv) = s.eval_box();
    let (mut u, mut v) = (start.0.clamp(bu.0, bu.1), start.1.clamp(bv.0, bv.1));
    let (_, su, sv) = s.ders(u, v);
    let n = su.cross(sv);
    let w = dir.cross(n);
    let wm = w.magnitude();
    if wm.is_nan() || wm <= 1e-300 {
        return None;
    }
    let w = w / wm;
    let scale = 1.0 + h.abs() + (p - Point3::new(0.0, 0.0, 0.0)).magnitude();
    for _ in 0..40 {
        let (q, su, sv) = s.ders(u, v);
        let (f1, f2) = (q.z - h, (q - p).dot(w));
        if f1.abs() < 1e-13 * (1.0 + h.abs()) && f2.abs() < 1e-12 * scale {
            return Some((u, v, q));
        }
        // det = -w . (z x (Su x Sv)): zero where the level set runs along w's plane.
        let (a, b, c, d) = (su.z, sv.z, su.dot(w), sv.dot(w));
        let det = a * d - b * c;
        let floor = 1e-12 * su.cross(sv).magnitude();
        if det.is_nan() || det.abs() <= floor {
            return None;
        }
        u = (u - (f1 * d - b * f2) / det).clamp(bu.0, bu.1);
        v = (v - (a * f2 - c * f1) / det).clamp(bv.0, bv.1);
        if !(u.is_finite() && v.is_finite()) {
            return None;
        }
    }
    None
}

/// The edge's tangent line stands for the edge this far from the crossing (mm).
const FOOT_ALONG: f64 = 1.0;

/// The start of a walk's error where no step could be taken.
const STALLED: &str = "trace stalled";

/// A walk from entering crossing `c` that stalled, taken again from the level set a little way
/// into the parameter domain from its start `(u, v)` (1e-4, 1e-3, 1e-2 of the domain, in u, v
/// or both), where that lies within [`EDGE_GAP`] of the crossing: the first walk that ends at
/// all. A Fusion 360 keyboard case has a cubic patch whose last two control rows are 0.17 um
/// apart, so at its side u = 0 the surface turns 90 degrees within that length (|Su| = 5e-4):
/// from a crossing there no step kept its turn within bounds.
fn nudged_walk(
    cx: &FaceCtx,
    c: &FaceCrossing,
    (u, v): (f64, f64),
    avail: &[FaceCrossing],
    aims: &[Aim],
    size: f64,
) -> Option<Result<(Trace, End), String>> {
    let s = &cx.face.surface;
    let d = s.domain();
    // The step into the domain along one parameter: toward its middle, a fraction of its width.
    let inward = |x: f64, r: (f64, f64), per: Option<f64>, f: f64| -> Option<f64> {
        let w = r.1 - r.0;
        (per.is_none() && w.is_finite() && w > 0.0)
            .then(|| if x < 0.5 * (r.0 + r.1) { f * w } else { -f * w })
    };
    for f in [1e-4, 1e-3, 1e-2] {
        let du = inward(u, d.u, d.u_period, f);
        let dv = inward(v, d.v, d.v_period, f);
        for (a, b) in [(du, Some(0.0)), (Some(0.0), dv), (du, dv)] {
            let (Some(a), Some(b)) = (a, b) else { continue };
            let Some((cu, cv, cp, _, _)) = correct(s, cx.h, u + a, v + b) else {
                continue;
            };
            if (cp - c.p).magnitude() > EDGE_GAP {
                continue;
            }
            if let Ok(w) = walk(cx, (cu, cv), avail, aims, false, size) {
                if debug_level() >= 1 {
                    eprintln!(
                        "face #{}: stalled at crossing {}, walked from ({cu:.9}, {cv:.9})",
                        cx.face.id, c.id
                    );
                }
                return Some(Ok(w));
            }
        }
    }
    None
}

/// Where the face's boundary meets the level set at crossing `x` ([`boundary_foot`]), with its
/// (u, v): accepted where the edge lies within [`EDGE_GAP`] of the surface there and the foot
/// within [`EDGE_GAP`] of the edge's tangent line and [`FOOT_ALONG`] along it.
fn boundary_level_foot(
    cx: &FaceCtx,
    x: &FaceCrossing,
    hint: Option<(f64, f64)>,
    size: f64,
) -> Option<(Point3, (f64, f64))> {
    let s = &cx.face.surface;
    let p = x.p;
    let (u, v) = start_uv(s, p, hint, size);
    if (s.eval(u, v) - p).magnitude() > EDGE_GAP {
        return None;
    }
    let (fu, fv, f) = boundary_foot(s, cx.h, p, x.dir, (u, v))?;
    let d = x.dir / x.dir.magnitude().max(1e-300);
    let off = f - p;
    let along = off.dot(d);
    ((off - d * along).magnitude() <= EDGE_GAP && along.abs() <= FOOT_ALONG)
        .then_some((f, (fu, fv)))
}

/// Where the level set z = h passes a boundary crossing `x`: [`boundary_level_foot`]; else `x`
/// projected onto the surface and corrected onto the plane along the gradient (the edge may lie
/// off the surface by the writer's tolerance, so the traced curve passes beside `x`, not through
/// it); `x` itself where both fail or land further than [`EDGE_GAP`]. With its (u, v) where
/// it is the boundary's foot.
fn level_foot(cx: &FaceCtx, x: &FaceCrossing, hint: Option<(f64, f64)>, size: f64) -> Aim {
    if let Some((f, uv)) = boundary_level_foot(cx, x, hint, size) {
        return (f, Some(uv));
    }
    let s = &cx.face.surface;
    let (u, v) = start_uv(s, x.p, hint, size);
    let p = correct(s, cx.h, u, v)
        .map(|r| r.2)
        .filter(|q| (q - x.p).magnitude() <= EDGE_GAP)
        .unwrap_or(x.p);
    (p, None)
}

/// An exit's foot on the traced level set ([`level_foot`]), with its (u, v) where it is where the
/// face's boundary meets the level set.
type Aim = (Point3, Option<(f64, f64)>);

/// The exit that closes a null piece of the face from entering crossing `c`, if any: the
/// nearest available exit within NULL_PIECE tolerances of `c`, where either of the two is in the
/// gap between a curve's end and its vertex (`gap_only`), or any such exit (after a trace from
/// `c` found none).
///
/// A layer that passes within the file's own gap of a vertex (the writer left the vertex micrometres
/// off the curves: the face's corner is not where its edges' curves are) crosses the face's
/// boundary twice side by side, on the curve and in the gap, and the corner refinement puts both
/// crossings on the one point where the two faces meet the plane. The face's section between
/// them is a null piece; the level set of its surface past the corner runs outside the face, where
/// the approximate inside test near the corner can let a trace wander (out and back, or off any
/// crossing). The straight line joining the two is within their distance of the face's section.
///
/// Two crossings in the gaps of one vertex (the plane passes between the vertex and both its
/// curves' ends: a Creo corner whose vertex lies 5.7 um below the three curves meeting there) cut
/// only that corner off the face: a null piece too, however far the corner refinement moved the
/// two apart (up to [`EDGE_GAP`] each).
fn null_piece_exit(
    cx: &FaceCtx,
    c: &FaceCrossing,
    avail: &[FaceCrossing],
    gap_only: bool,
) -> Option<FaceCrossing> {
    let same_vertex = |x: &FaceCrossing| matches!((c.gap, x.gap), (Some(a), Some(b)) if a == b);
    if let Some(x) = avail
        .iter()
        .filter(|x| same_vertex(x) && (x.p - c.p).magnitude() <= 2.0 * EDGE_GAP)
        .min_by(|a, b| (a.p - c.p).magnitude().total_cmp(&(b.p - c.p).magnitude()))
    {
        return Some(*x);
    }
    avail
        .iter()
        .filter(|x| !gap_only || c.gap.is_some() || x.gap.is_some())
        .map(|x| (x, (x.p - c.p).magnitude()))
        .filter(|(_, d)| *d <= NULL_PIECE * cx.tol)
        .min_by(|a, b| a.1.total_cmp(&b.1))
        .map(|(x, _)| *x)
}

/// Whether the face's surface passes under or over the plane at crossing `x` without reaching
/// it: the surface point nearest to `x` lies within [`EDGE_GAP`] of `x` but no point on the plane
/// can be reached from it along the surface's gradient (inside the surface's box).
///
/// A layer within the writer's gap of a nearly horizontal face: its boundary edges lie off its
/// surface by that gap (a Creo fillet 6 um tall whose edge climbs 5.7 um above it to a vertex),
/// so the plane crosses the edges while the surface stays below the plane. The face's section is
/// then no curve of its surface; the line joining its two crossings stands for it (both lie on
/// the neighbouring faces' sections, within the gap of this face).
fn grazes(cx: &FaceCtx, x: &FaceCrossing, hint: Option<(f64, f64)>, size: f64) -> bool {
    let s = &cx.face.surface;
    let (u, v) = start_uv(s, x.p, hint, size);
    (s.eval(u, v) - x.p).magnitude() <= EDGE_GAP && correct(s, cx.h, u, v).is_none()
}

/// The exit that closes the section of a face grazed at entering crossing `c` ([`grazes`]): the
/// nearest available exit where the face is grazed too, or within NULL_PIECE tolerances of `c`.
fn grazed_exit(
    cx: &FaceCtx,
    c: &FaceCrossing,
    avail: &[FaceCrossing],
    uvb: &UvBoundary,
    size: f64,
) -> Option<FaceCrossing> {
    if !grazes(cx, c, uvb.hint(c.p), size) {
        return None;
    }
    avail
        .iter()
        .map(|x| (x, (x.p - c.p).magnitude()))
        .filter(|(x, d)| *d <= NULL_PIECE * cx.tol || grazes(cx, x, uvb.hint(x.p), size))
        .min_by(|a, b| a.1.total_cmp(&b.1))
        .map(|(x, _)| *x)
}

/// Pieces of a free-form face.
pub fn traced_pieces(
    cx: &FaceCtx,
    crossings: &[FaceCrossing],
    out: &mut Vec<Piece>,
) -> Result<(), String> {
    // This face's pieces are out[n0..].
    let n0 = out.len();
    let uvb = cx.pf.uv(cx.solid, cx.face);
    let (bu0, bv0, bu1, bv1) = uvb.bbox;
    // Face size in mm, for step control.
    let size = {
        let mut b = (
            f64::INFINITY,
            f64::NEG_INFINITY,
            f64::INFINITY,
            f64::NEG_INFINITY,
        );
        for pts in &uvb.points {
            for p in pts {
                b = (b.0.min(p.x), b.1.max(p.x), b.2.min(p.y), b.3.max(p.y));
            }
        }
        if uvb.points.iter().all(|l| l.is_empty())
            && bu0.is_finite()
            && bu1.is_finite()
            && bv0.is_finite()
            && bv1.is_finite()
        {
            // No boundary samples (a face bounded by VERTEX_LOOPs only): the surface over its box.
            for i in 0..=8 {
                for j in 0..=8 {
                    let p = cx.face.surface.eval(
                        bu0 + (bu1 - bu0) * i as f64 / 8.0,
                        bv0 + (bv1 - bv0) * j as f64 / 8.0,
                    );
                    b = (b.0.min(p.x), b.1.max(p.x), b.2.min(p.y), b.3.max(p.y));
                }
            }
        }
        ((b.1 - b.0).powi(2) + (b.3 - b.2).powi(2)).sqrt().max(1e-3)
    };
    let exits: Vec<FaceCrossing> = crossings.iter().copied().filter(|c| !c.entering).collect();
    let aims: Vec<Aim> = exits
        .iter()
        .map(|x| level_foot(cx, x, uvb.hint(x.p), size))
        .collect();
    let mut used_exit = vec![false; exits.len()];
    let mut traces: Vec<Trace> = Vec::new();
    for c in crossings.iter().filter(|c| c.entering) {
        let hint = uvb.hint(c.p);
        let avail: Vec<FaceCrossing> = exits
            .iter()
            .zip(&used_exit)
            .filter(|(_, u)| !**u)
            .map(|(x, _)| *x)
            .collect();
        let avail_aims: Vec<Aim> = aims
            .iter()
            .zip(&used_exit)
            .filter(|(_, u)| !**u)
            .map(|(x, _)| *x)
            .collect();
        let mut null_exit = null_piece_exit(cx, c, &avail, true);
        let walked = if null_exit.is_some() {
            None
        } else {
            // From where the boundary meets the level set (on a nearly flat face the gradient
            // foot of the crossing can lie well outside the face).
            let (u, v) = boundary_level_foot(cx, c, hint, size)
                .map(|f| f.1)
                .unwrap_or_else(|| start_uv(&cx.face.surface, c.p, hint, size));
            let w = walk(cx, (u, v), &avail, &avail_aims, false, size);
            let w = match w {
                Err(e) if e.starts_with(STALLED) => {
                    nudged_walk(cx, c, (u, v), &avail, &avail_aims, size).unwrap_or(Err(e))
                }
                w => w,
            };
            Some(w.map_err(|e| format!("face #{}: {e}", cx.face.id)))
        };
        if matches!(&walked, Some(w) if !matches!(w, Ok((_, End::Crossing(_))))) {
            null_exit = null_piece_exit(cx, c, &avail, false);
        }
        if null_exit.is_none() && matches!(&walked, Some(Err(_))) {
            null_exit = grazed_exit(cx, c, &avail, uvb, size);
        }
        if null_exit.is_none()
            && let Some(Err(e)) = &walked
            && e.ends_with(NOT_ON_PLANE)
        {
            null_exit = gap_bridge_exit(cx, c, &avail);
        }
        if let Some(x) = null_exit {
            if let Some(i) = exits.iter().position(|e| e.id == x.id) {
                used_exit[i] = true;
            }
            out.push(Piece {
                segs: vec![Segment::line(
                    Point::new(c.p.x, c.p.y),
                    Point::new(x.p.x, x.p.y),
                )],
                start: Some(c.id),
                end: Some(x.id),
                face: cx.face.id,
            });
            continue;
        }
        let Some(walked) = walked else { continue };
        let (mut tr, end) = walked?;
        // First point exactly on the crossing.
        tr.pts[0] = c.p;
        // Rejoined from its start ([`rejoin_after_leaving`]): a line.
        let mut bridged = false;
        let end_id = match end {
            End::Crossing(k) => {
                let x = avail[k];
                if let Some(i) = exits.iter().position(|e| e.id == x.id) {
                    used_exit[i] = true;
                }
                Some(x.id)
            }
            _ if let Some(k) = rejoin_after_leaving(cx, uvb, &mut tr, &avail) => {
                bridged = tr.pts.len() == 2;
                let x = avail[k];
                if let Some(i) = exits.iter().position(|e| e.id == x.id) {
                    used_exit[i] = true;
                }
                Some(x.id)
            }
            _ => {
                let last = *tr.pts.last().unwrap();
                let near = avail
                    .iter()
                    .map(|x| (x, (x.p - last).magnitude()))
                    .min_by(|a, b| a.1.total_cmp(&b.1));
                if debug_level() >= 1 {
                    eprintln!(
                        "face #{}: trace from crossing {} ended off any crossing at ({:.6}, {:.6}); nearest exit {:?}",
                        cx.face.id,
                        c.id,
                        last.x,
                        last.y,
                        near.map(|(x, d)| (x.id, x.p.x, x.p.y, d))
                    );
                }
                None
            }
        };
        if bridged {
            // Rejoined from the start: the face's corner reaches this plane only past the
            // writer's gap, and the piece bridges it.
            let (a, b) = (tr.pts[0], tr.pts[1]);
            out.push(Piece {
                segs: vec![Segment::line(Point::new(a.x, a.y), Point::new(b.x, b.y))],
                start: Some(c.id),
                end: end_id,
                face: cx.face.id,
            });
            traces.push(tr);
            continue;
        }
        trim_hairpins(&mut tr, HAIRPIN_REACH_TOLS * cx.tol);
        let mut segs = Vec::new();
        fit_trace(cx, &tr, &mut segs)?;
        if !segs.is_empty() {
            out.push(Piece {
                segs,
                start: Some(c.id),
                end: end_id,
                face: cx.face.id,
            });
        }
        traces.push(tr);
    }
    // Closed sections inside the face: sign changes on a grid no trace passed through.
    let n = SEED_GRID;
    let (du, dv) = ((bu1 - bu0) / n as f64, (bv1 - bv0) / n as f64);
    if !(du > 0.0 && dv > 0.0 && du.is_finite() && dv.is_finite()) {
        return Ok(());
    }
    let d = cx.face.surface.domain();
    // Grid cell of (u, v), periodic parameters brought into the box first.
    let cell = |mut u: f64, mut v: f64| -> Option<(usize, usize)> {
        if let Some(p) = d.u_period {
            u = bu0 + (u - bu0).rem_euclid(p);
        }
        if let Some(p) = d.v_period {
            v = bv0 + (v - bv0).rem_euclid(p);
        }
        let i = ((u - bu0) / du).floor();
        let j = ((v - bv0) / dv).floor();
        if i >= 0.0 && j >= 0.0 && (i as usize) < n && (j as usize) < n {
            Some((i as usize, j as usize))
        } else {
            None
        }
    };
    let mut marked = vec![false; n * n];
    let mark = |tr: &Trace, marked: &mut Vec<bool>| {
        for w in tr.uv.windows(2) {
            let steps = ((((w[1].0 - w[0].0) / du).abs() + ((w[1].1 - w[0].1) / dv).abs()) * 2.0)
                .ceil()
                .clamp(1.0, 1e4) as usize;
            for k in 0..=steps {
                let f = k as f64 / steps as f64;
                if let Some((i, j)) = cell(
                    w[0].0 + (w[1].0 - w[0].0) * f,
                    w[0].1 + (w[1].1 - w[0].1) * f,
                ) {
                    marked[i * n + j] = true;
                }
            }
        }
    };
    for tr in &traces {
        mark(tr, &mut marked);
    }
    // Is a point already on a traced curve? On the pieces fitted so far (within the tolerance
    // of the true curve), or near a traced polyline (its chords can cut a bend by more than a
    // tolerance: a closed trace round a seamless tube took 1.4 mm steps).
    let on_trace = |p: Point3, traces: &[Trace], out: &[Piece]| -> bool {
        let q = Point::new(p.x, p.y);
        if out[n0..]
            .iter()
            .any(|pc| pc.segs.iter().any(|s| s.distance(q) <= 10.0 * cx.tol))
        {
            return true;
        }
        traces.iter().any(|tr| {
            tr.pts.windows(2).any(|w| {
                let ab = w[1] - w[0];
                let l2 = ab.magnitude2();
                let lam = if l2 > 0.0 {
                    ((p - w[0]).dot(ab) / l2).clamp(0.0, 1.0)
                } else {
                    0.0
                };
                (w[0] + ab * lam - p).magnitude() <= 0.02 * l2.sqrt() + 10.0 * cx.tol
            })
        })
    };
    let s = &cx.face.surface;
    let z = cx.pf.grid_z(cx.face, uvb.bbox, n);
    let zat = |i: usize, j: usize| z[i * (n + 1) + j] - cx.h;
    for i in 0..n {
        for j in 0..n {
            if marked[i * n + j] {
                continue;
            }
            // A sign change on the cell's bottom or left edge.
            let cands = [((i, j), (i + 1, j)), ((i, j), (i, j + 1))];
            for ((a0, a1), (b0, b1)) in cands {
                if marked[i * n + j] {
                    break;
                }
                let (za, zb) = (zat(a0, a1), zat(b0, b1));
                if za * zb >= 0.0 {
                    continue;
                }
                // The level point on the cell's edge, by regula falsi (Illinois) between the
                // two corners: Newton from the linear guess alone can jump far off the cell
                // where the surface's speed varies (a seamless coil tube), onto another curve.
                let at = |f: f64| {
                    (
                        bu0 + du * (a0 as f64 + (b0 as f64 - a0 as f64) * f),
                        bv0 + dv * (a1 as f64 + (b1 as f64 - a1 as f64) * f),
                    )
                };
                let f = edge_root(
                    |f| {
                        let (u, v) = at(f);
                        s.eval(u, v).z - cx.h
                    },
                    za,
                    zb,
                );
                let (su, sv) = at(f);
                let Some((cu, cv, cp, _, _)) = correct(s, cx.h, su, sv) else {
                    dbg_grid(cx, "correct failed", su, sv);
                    continue;
                };
                if uvb.contains(cu, cv) != Some(true) || on_trace(cp, &traces, out) {
                    dbg_grid(
                        cx,
                        &format!(
                            "outside {:?} or on trace ({cu:.4}, {cv:.4}) bbox {:?}",
                            uvb.contains(cu, cv),
                            uvb.bbox
                        ),
                        su,
                        sv,
                    );
                    marked[i * n + j] = true;
                    continue;
                }
                let (tr, end) = match walk(cx, (cu, cv), &[], &[], true, size) {
                    Ok(x) => x,
                    Err(e) => {
                        dbg_grid(cx, &format!("walk failed: {e}"), su, sv);
                        continue;
                    }
                };
                mark(&tr, &mut marked);
                marked[i * n + j] = true;
                keep_closed(cx, uvb, &tr, &end, (su, sv), out)?;
                traces.push(tr);
            }
        }
    }
    // A closed section around an interior extreme (the bottom of a tilted dome just above the
    // plane) may be smaller than a grid cell: march from the extreme along u and v to the level
    // and trace from there.
    for &(eu, ev) in &cx.pf.extremes {
        let ze = s.eval(eu, ev).z - cx.h;
        // Only where the grid cannot see it: all four corners of the extreme's cell on the other
        // side of the plane (else a cell edge has a sign change and the grid seeds the curve).
        let Some((i, j)) = cell(eu, ev) else { continue };
        let corners = [zat(i, j), zat(i + 1, j), zat(i, j + 1), zat(i + 1, j + 1)];
        if !corners.iter().all(|&c| c * ze < 0.0) {
            continue;
        }
        for (du1, dv1) in [(1.0, 0.0), (-1.0, 0.0), (0.0, 1.0), (0.0, -1.0)] {
            let (stu, stv) = (du1 * du / 16.0, dv1 * dv / 16.0);
            let mut seed = None;
            for k in 1..=16 * n {
                let (u, v) = (eu + stu * k as f64, ev + stv * k as f64);
                if !(bu0..=bu1).contains(&u) && d.u_period.is_none()
                    || !(bv0..=bv1).contains(&v) && d.v_period.is_none()
                {
                    break;
                }
                if (s.eval(u, v).z - cx.h) * ze < 0.0 {
                    seed = Some((u, v));
                    break;
                }
            }
            let Some((su, sv)) = seed else { continue };
            let Some((cu, cv, cp, _, _)) = correct(s, cx.h, su, sv) else {
                continue;
            };
            if uvb.contains(cu, cv) != Some(true) || on_trace(cp, &traces, out) {
                break;
            }
            let Ok((tr, end)) = walk(cx, (cu, cv), &[], &[], true, size) else {
                continue;
            };
            keep_closed(cx, uvb, &tr, &end, (su, sv), out)?;
            traces.push(tr);
            break;
        }
    }
    Ok(())
}

/// A closed level curve traced from a seed inside the face becomes a piece if it closed and lies
/// inside the face's boundary all the way round (the boundary does not cross this height, so a
/// curve partly outside means the seed was outside).
/// Root in [0, 1] of g, whose values at 0 and 1 are ga and gb of opposite signs: regula falsi
/// with the Illinois step, to 1e-12 of the interval.
fn edge_root(g: impl Fn(f64) -> f64, ga: f64, gb: f64) -> f64 {
    let (mut a, mut b, mut fa, mut fb) = (0.0, 1.0, ga, gb);
    let mut side = 0i8;
    let mut x = fa / (fa - fb);
    for _ in 0..60 {
        x = a + (b - a) * fa / (fa - fb);
        let fx = g(x);
        if fx == 0.0 || b - a < 1e-12 {
            break;
        }
        if (fx < 0.0) == (fa < 0.0) {
            a = x;
            fa = fx;
            if side == -1 {
                fb *= 0.5;
            }
            side = -1;
        } else {
            b = x;
            fb = fx;
            if side == 1 {
                fa *= 0.5;
            }
            side = 1;
        }
    }
    x
}

fn keep_closed(
    cx: &FaceCtx,
    uvb: &UvBoundary,
    tr: &Trace,
    end: &End,
    seed: (f64, f64),
    out: &mut Vec<Piece>,
) -> Result<(), String> {
    let inside_all = tr
        .uv
        .iter()
        .step_by((tr.uv.len() / 24).max(1))
        .all(|&(u, v)| uvb.contains(u, v) == Some(true));
    if debug_level() == 2 {
        for (k, (&(u, v), p)) in tr.uv.iter().zip(&tr.pts).enumerate() {
            let d = uvb
                .points
                .iter()
                .flatten()
                .map(|q| (q - p).magnitude())
                .fold(f64::INFINITY, f64::min);
            eprintln!(
                "  closed trace {k}: uv ({u:.6}, {v:.6}) ({:.5}, {:.5}, {:.6}) inside {:?}, {d:.5} mm from the nearest boundary sample",
                p.x,
                p.y,
                p.z,
                uvb.contains(u, v)
            );
        }
    }
    dbg_grid(
        cx,
        &format!(
            "closed {} inside_all {inside_all}, {} points",
            matches!(end, End::Closed),
            tr.pts.len()
        ),
        seed.0,
        seed.1,
    );
    if matches!(end, End::Closed) && inside_all {
        let mut segs = Vec::new();
        fit_trace(cx, tr, &mut segs)?;
        if !segs.is_empty() {
            out.push(Piece {
                segs,
                start: None,
                end: None,
                face: cx.face.id,
            });
        }
    }
    Ok(())
}

fn dbg_grid(cx: &FaceCtx, what: &str, u: f64, v: f64) {
    if debug_level() >= 1 {
        eprintln!("face #{} grid seed ({u:.5}, {v:.5}): {what}", cx.face.id);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::brep::frame::Frame;
    use crate::brep::topology::{Face, Solid};
    use crate::slice::face::PreparedFace;

    /// A leaving crossing at `p`.
    fn exit_at(p: Point3) -> FaceCrossing {
        FaceCrossing {
            id: 7,
            p,
            entering: false,
            dir: Vector3::new(0.0, 0.0, 1.0),
            gap: None,
        }
    }

    /// The height field z = v - 200 u^2 over [-2.5, 2.5] x [0, 1250]: at z = 0 its section is
    /// the parabola v = 200 u^2, 1000 mm down one branch to its tip and back up the other. An
    /// exit on the way back at v = 3, 0.24 mm across from the first branch, lay within 5 % of a
    /// long step taken down it: the walk ended there and skipped the tip (as on a CimatronE
    /// chair's seat, where the fitted section then ran round the tip with reversed tangents).
    /// It is reached round the tip, on the section throughout.
    #[test]
    fn an_exit_on_the_returning_branch_is_reached_round_the_turn() {
        let a = 200.0;
        // Rows u = -2.5, 0, 2.5 (quadratic Bezier of -a u^2: -1250, 1250, -1250), v = 0, 1250.
        let row = |x: f64, z: f64| [[x, 0.0, z, 1.0], [x, 1250.0, z + 1250.0, 1.0]];
        let ctrl = [row(-2.5, -1250.0), row(0.0, 1250.0), row(2.5, -1250.0)].concat();
        let (face, solid) = lone_face_solid(Surface::patch(2, (-2.5, 2.5), (0.0, 1250.0), ctrl));
        let pf = PreparedFace::new(&solid, 0, &face, &[]);
        let cx = FaceCtx::lone(&solid, &pf, 0.0);
        let x = exit_at(Point3::new((3.0f64 / a).sqrt(), 3.0, 0.0));
        let u0 = -(1000.0f64 / a).sqrt();
        let (tr, end) = walk(&cx, (u0, 1000.0), &[x], &[], false, 1250.0).expect("walked");
        assert!(matches!(end, End::Crossing(0)));
        let tip = tr.pts.iter().map(|p| p.y).fold(f64::INFINITY, f64::min);
        assert!(tip < 0.05, "lowest trace point at v = {tip}");
        for p in &tr.pts {
            assert!((p.y - a * p.x * p.x).abs() < 1e-6, "{p:?}");
        }
    }

    /// A Fusion 360 keyboard case's cubic patch (its control points): the last two control rows
    /// are 0.17 um apart, so at u = 0 the surface turns 90 degrees within that length. From the
    /// crossing on that side no step is possible; walked from a little way in, the section
    /// reaches the exit on the far side.
    #[test]
    fn a_walk_stalled_at_a_collapsed_side_starts_again_a_little_way_in() {
        let c = |x: f64, y: f64, z: f64| [x, y, z, 1.0];
        let ctrl = vec![
            c(19.9386714929098, 11.6463749336389, -20.7678546500173),
            c(19.9386714929098, 11.7064433530562, -20.2714759790525),
            c(20.9172523326, 9.21747349444556, -20.473925279343),
            c(20.9172523326, 9.27754191386288, -19.9775466083783),
            c(21.8958331722902, -7.28610932224008, -18.4767723142599),
            c(21.8958331722902, -7.22604090282276, -17.9803936432951),
            c(21.8960038681252, -7.28611192930998, -18.4767719987697),
            c(21.8960038681252, -7.22604350989266, -17.980393327805),
        ];
        let (face, solid) =
            lone_face_with(Surface::patch(3, (-1.0, 0.0), (0.0, 0.05), ctrl), false);
        let pf = PreparedFace::new(&solid, 0, &face, &[]);
        let h = -18.348039;
        let cx = FaceCtx::lone(&solid, &pf, h);
        let start = FaceCrossing {
            id: 3,
            entering: true,
            ..exit_at(Point3::new(21.8960038681252, -7.2705335247264005, h))
        };
        let x = exit_at(Point3::new(21.699051089279024, -4.187983379123439, h));
        let uv = face.surface.inverse(start.p, Some((0.0, 0.013)));
        let first = walk(&cx, uv, &[x], &[], false, 20.0);
        assert!(matches!(&first, Err(e) if e.starts_with(STALLED)));
        let again = nudged_walk(&cx, &start, uv, &[x], &[], 20.0).expect("walked");
        let (tr, end) = again.expect("no error");
        assert!(matches!(end, End::Crossing(0)));
        assert!((tr.pts[0] - start.p).magnitude() < EDGE_GAP);
        assert!((*tr.pts.last().unwrap() - x.p).magnitude() < 1e-9);
    }

    /// A vertical plane patch 4 mm tall whose v runs over [0.5, 0.5 + 2e-7], as a HOOPS
    /// SolidWorks servo case writes an extrusion: one ulp of v is 2.2e-9 mm of z, so Newton
    /// cannot come within 1e-9 mm of most levels. Every level corrects onto its plane as near as
    /// v allows (without the resolution bound, 1 in 4 levels failed and the trace stalled).
    #[test]
    fn a_level_corrects_onto_a_surface_as_near_as_its_parameters_resolve() {
        let (v0, v1) = (0.5, 0.5 + 2e-7);
        let s = Surface::patch(
            1,
            (0.0, 1.0),
            (v0, v1),
            vec![
                [-3.0, -2.0, -33.5, 1.0],
                [-3.0, -2.0, -29.5, 1.0],
                [-3.2, -2.7, -33.5, 1.0],
                [-3.2, -2.7, -29.5, 1.0],
            ],
        );
        let mut worst: f64 = 0.0;
        for k in 0..200 {
            let h = -33.4 + 3.8 * (k as f64 + 0.37) / 200.0;
            let (_, v, p, _, _) =
                correct(&s, h, 0.3, v0).unwrap_or_else(|| panic!("level {h} not reached"));
            assert!((v0..=v1).contains(&v));
            worst = worst.max((p.z - h).abs());
        }
        assert!(worst < 1e-8, "{worst:e}");
    }

    /// A chamfer band parametrised as a SolidWorks 2016 endcap's is: 1000 mm per unit of u along
    /// its length (rising 5 mm per unit), 0.6 mm per unit of v across it. A point off the level
    /// corrects onto it by the shortest way over the surface, across the level line: the plain
    /// (u, v) gradient put nearly all of the step into u, 150 times as far along the line (the
    /// fitting source between two trace points ran back and forth, 690 segments over 2 mm).
    #[test]
    fn a_point_corrects_onto_the_level_across_it_on_a_surface_of_unequal_speeds() {
        let s = Surface::patch(
            1,
            (0.0, 0.002),
            (0.0, 1.0),
            vec![
                [0.0, 0.0, 0.0, 1.0],
                [0.0, -0.4, -0.467, 1.0],
                [2.0, 0.0, 0.01, 1.0],
                [2.0, -0.4, -0.457, 1.0],
            ],
        );
        // The plane z = 0.005 x + 1.1675 y; z's gradient within it is sqrt(1 - nz^2) long.
        let n = Vector3::new(0.005, 1.1675, -1.0).normalize();
        let slope = (1.0 - n.z * n.z).sqrt();
        let h = -0.2;
        let mut worst: f64 = 0.0;
        for i in 0..20 {
            for j in 0..20 {
                let u = 0.0005 + 0.001 * i as f64 / 19.0;
                let v = 0.25 + 0.4 * j as f64 / 19.0;
                let q = s.eval(u, v);
                let (_, _, p, _, _) = correct(&s, h, u, v).expect("on the patch");
                assert!((p.z - h).abs() < 1e-12);
                // The nearest point of the level line is |z - h| / slope away.
                let want = (q.z - h).abs() / slope;
                worst = worst.max((p - q).magnitude() - want);
            }
        }
        assert!(
            worst < 1e-9,
            "moved {worst:e} mm farther than the level line is"
        );
    }

    /// A face on the plane z = 0.05 x (slope 0.05, as flat as nist_ctc_02's face #13788) and a
    /// boundary crossing at z = 1 of an edge running along the surface 4 um above it. The
    /// nearest point of the level line x = 20 is 0.08 mm away (over EDGE_GAP: the exit was the
    /// crossing itself, which the trace passed 53 um off and missed); the boundary's foot is where
    /// the edge, dropped onto the surface, meets the level line: on it, and taken.
    #[test]
    fn the_level_foot_of_an_edge_above_a_nearly_flat_face_is_on_its_boundary() {
        let sl = 0.05;
        let n = Vector3::new(-sl, 0.0, 1.0).normalize();
        let xd = Vector3::new(1.0, 0.0, sl).normalize();
        let f = Frame {
            o: Point3::new(0.0, 0.0, 0.0),
            x: xd,
            y: n.cross(xd),
            z: n,
        };
        let face = Face {
            id: 1,
            surface: Surface::Plane(f),
            same_sense: true,
            loops: Vec::new(),
        };
        let solid = Solid::of_face(face.clone(), Vec::new());
        let pf = PreparedFace::new(&solid, 0, &face, &[]);
        let h = 1.0;
        let cx = FaceCtx::lone(&solid, &pf, h);
        let p = Point3::new(h / sl - 0.08, 3.0, h);
        let dir = Vector3::new(1.0, -1.0, sl);
        let x = FaceCrossing {
            id: 0,
            p,
            entering: false,
            dir,
            gap: None,
        };
        // The gradient foot is too far for the old rule.
        let (u, v) = face.surface.inverse(p, None);
        let g = correct(&face.surface, h, u, v).unwrap().2;
        assert!((g - p).magnitude() > EDGE_GAP, "{}", (g - p).magnitude());
        // Along the edge by 0.08 / (1 + sl^2) in x: onto x = 20 at z = h, on the surface.
        let a = 0.08 / (1.0 + sl * sl);
        let want = Point3::new(h / sl, 3.0 - a, h);
        let got = level_foot(&cx, &x, None, 100.0).0;
        assert!((got - want).magnitude() < 1e-9, "{got:?} != {want:?}");
        let (fu, fv) = face.surface.inverse(got, None);
        assert!((face.surface.eval(fu, fv) - got).magnitude() < 1e-12);
    }

    /// A bent lead: a torus band (major 0.2, minor 0.06, axis horizontal) between the
    /// meridian circles u = -0.3 and u = 0.9, across the torus's seam, as a Wurth choke's
    /// winding leads are written. The plane z = 0.1 cuts the whole torus in two ovals, one at u
    /// in [0.40, 0.80] inside the band and its mirror at u in [2.35, 2.75] outside it; no
    /// boundary edge crosses the plane. The band's loops are unwrapped each from its own start
    /// (u = 2 pi - 0.3 and u = 0.9), and the box the seeding grid covers was u in [0.9,
    /// 2 pi - 0.3], the band's complement: the lead's section was lost.
    #[test]
    fn a_closed_section_of_a_torus_band_between_two_meridians_is_found() {
        use crate::brep::curve::Curve3;
        use crate::brep::topology::{Edge, Loop, OrientedEdge};
        use std::f64::consts::TAU;
        let (major, minor) = (0.2, 0.06);
        let f = Frame {
            o: Point3::new(0.0, 0.0, 0.0),
            x: Vector3::new(1.0, 0.0, 0.0),
            y: Vector3::new(0.0, 0.0, 1.0),
            z: Vector3::new(0.0, -1.0, 0.0),
        };
        let meridian = |u: f64| {
            let radial = f.x * u.cos() + f.y * u.sin();
            let c = f.o + radial * major;
            let cf = Frame {
                o: c,
                x: radial,
                y: f.z,
                z: radial.cross(f.z),
            };
            let p = c + radial * minor;
            Edge {
                id: 0,
                curve: Curve3::Circle { f: cf, r: minor },
                t0: 0.0,
                t1: TAU,
                start: p,
                end: p,
                vertices: [p, p],
            }
        };
        let edges = vec![meridian(-0.3), meridian(0.9)];
        let ranges: Vec<(f64, f64)> = edges
            .iter()
            .map(|e| (e.start.z - minor, e.start.z + minor))
            .collect();
        let face = Face {
            id: 7,
            surface: Surface::Torus { f, major, minor },
            same_sense: true,
            loops: vec![
                Loop {
                    id: 1,
                    edges: vec![OrientedEdge {
                        edge: 0,
                        forward: false,
                    }],
                    vertex: None,
                },
                Loop {
                    id: 2,
                    edges: vec![OrientedEdge {
                        edge: 1,
                        forward: true,
                    }],
                    vertex: None,
                },
            ],
        };
        let solid = Solid::of_face(face.clone(), edges);
        let pf = PreparedFace::new(&solid, 0, &face, &ranges);
        let cx = FaceCtx::lone(&solid, &pf, 0.1);
        let mut out = Vec::new();
        traced_pieces(&cx, &[], &mut out).unwrap();
        assert_eq!(out.len(), 1, "{out:?}");
        assert_eq!((out[0].start, out[0].end), (None, None));
        let segs = &out[0].segs;
        assert!((segs[0].start() - segs[segs.len() - 1].end()).hypot() < 1e-9);
        // On the torus, inside the band.
        for g in segs {
            for i in 0..=8 {
                let q = g.eval(i as f64 / 8.0);
                let p = Point3::new(q.x, q.y, 0.1);
                let (u, v) = face.surface.inverse(p, None);
                let d = (face.surface.eval(u, v) - p).magnitude();
                assert!(d < 1e-3, "{q:?} {d}");
                assert!((0.39..0.81).contains(&u.rem_euclid(TAU)), "u {u} at {q:?}");
            }
        }
    }

    /// A face 7 on `surface` bounded by the lines a -> b, b -> c and d -> a (a gap from c to d
    /// where they differ), as one loop; with the edges' z ranges.
    fn triangle_face(
        surface: Surface,
        [a, b, c, d]: [Point3; 4],
    ) -> (Face, Solid, Vec<(f64, f64)>) {
        use crate::brep::topology::{Edge, Loop};
        let edges = vec![
            Edge::line(a, b, a, b),
            Edge::line(b, c, b, c),
            Edge::line(d, a, d, a),
        ];
        let ranges = edges
            .iter()
            .map(|e| (e.start.z.min(e.end.z), e.start.z.max(e.end.z)))
            .collect();
        let face = Face {
            id: 7,
            surface,
            same_sense: true,
            loops: vec![Loop::of_edges(1, 3)],
        };
        (face.clone(), Solid::of_face(face, edges), ranges)
    }

    fn lone_face_solid(surface: Surface) -> (Face, Solid) {
        lone_face_with(surface, true)
    }

    /// [`lone_face_solid`] with the face's sense given.
    fn lone_face_with(surface: Surface, same_sense: bool) -> (Face, Solid) {
        let face = Face {
            id: 7,
            surface,
            same_sense,
            loops: Vec::new(),
        };
        (face.clone(), Solid::of_face(face, Vec::new()))
    }

    /// A 1 x 1 mm bilinear patch falling from z = -2 um (its edge u = 0) to -6 um, cut at
    /// z = 0: its boundary edge along u = 0 lies 2 um above it (the writer's gap) and crosses the
    /// plane twice, 0.4 mm apart, while no point of the surface reaches the plane (the Creo
    /// fillet 6 um tall of creo_gp1247ai at z = -1.0534, which failed the file: "trace start is
    /// not on the plane"). The face's section is the line joining its two crossings.
    #[test]
    fn a_face_below_the_plane_whose_edge_crosses_it_is_joined_by_a_line() {
        let z = |u: f64| -0.002 - 0.004 * u;
        let ctrl = vec![
            [0.0, 0.0, z(0.0), 1.0],
            [0.0, 1.0, z(0.0), 1.0],
            [1.0, 0.0, z(1.0), 1.0],
            [1.0, 1.0, z(1.0), 1.0],
        ];
        let (face, solid) = lone_face_solid(Surface::bilinear(ctrl));
        let pf = PreparedFace::new(&solid, 0, &face, &[]);
        let cx = FaceCtx::lone(&solid, &pf, 0.0);
        let along = Vector3::new(0.0, 1.0, 0.0);
        let xs = [
            FaceCrossing {
                id: 0,
                p: Point3::new(0.0, 0.3, 0.0),
                entering: true,
                dir: along,
                gap: None,
            },
            FaceCrossing {
                id: 1,
                p: Point3::new(0.0, 0.7, 0.0),
                entering: false,
                dir: along,
                gap: None,
            },
        ];
        assert!(grazes(&cx, &xs[0], None, 1.0));
        let mut out = Vec::new();
        traced_pieces(&cx, &xs, &mut out).unwrap();
        assert_eq!(out.len(), 1);
        assert_eq!((out[0].start, out[0].end), (Some(0), Some(1)));
        let want = Segment::line(Point::new(0.0, 0.3), Point::new(0.0, 0.7));
        assert_eq!(out[0].segs.len(), 1);
        let got = &out[0].segs[0];
        assert!((got.start() - want.start()).length() < 1e-12);
        assert!((got.end() - want.end()).length() < 1e-12);
        // Lifted 4 um, the surface reaches the plane at u = 0.5: not grazed.
        let lifted = Surface::Nurbs(std::sync::Arc::new({
            let mut m = match &face.surface {
                Surface::Nurbs(n) => (**n).clone(),
                _ => unreachable!(),
            };
            m.ctrl.iter_mut().for_each(|c| c[2] += 0.004);
            m
        }));
        let (face2, solid2) = lone_face_solid(lifted);
        let pf2 = PreparedFace::new(&solid2, 0, &face2, &[]);
        let cx2 = FaceCtx::lone(&solid2, &pf2, 0.0);
        assert!(!grazes(&cx2, &xs[0], None, 1.0));
    }

    /// A corner-like patch: a 141 degree rational arc in u (middle weight 1/3) swept 5 mm in y
    /// over a v range 0.0052 long (SolidWorks writes such v knots: |Sv| ~ 1000 mm), shrinking,
    /// twisting and rising as it goes. The level set z = 1.45 runs into the edge v = v1 at a
    /// shallow angle. Predicted past the edge, Newton from the held point landed on the level set
    /// 0.11 mm behind the step's start, where the tangent agrees, and the trace went back and
    /// forth (a SolidWorks foot: twelve times, 30 um off at its wall). It only goes forward.
    #[test]
    fn a_trace_into_a_domain_edge_at_a_shallow_angle_never_steps_back() {
        use crate::brep::nurbs::NurbsSurf;
        let c = 70.5f64.to_radians();
        let r = 2.0;
        let (v0, v1) = (-0.0517, -0.0465);
        let mut ctrl = Vec::new();
        let rows = [
            (-r * c.sin(), r * c.cos(), 1.0),
            (0.0, r / c.cos(), c.cos()),
            (r * c.sin(), r * c.cos(), 1.0),
        ];
        for (ui, (x, z, w)) in rows.into_iter().enumerate() {
            for j in 0..4 {
                let y = 5.0 * j as f64 / 3.0;
                let sc = 1.0 - 0.1 * j as f64;
                let xx = x * sc + y * (ui as f64 - 1.0) * 0.1;
                let zz = z * sc + 0.02 * y;
                ctrl.push([xx * w, y * w, zz * w, w]);
            }
        }
        let n = NurbsSurf {
            udeg: 2,
            vdeg: 3,
            uknots: vec![0.0, 0.0, 0.0, 1.0, 1.0, 1.0],
            vknots: vec![v0, v0, v0, v0, v1, v1, v1, v1],
            nu: 3,
            nv: 4,
            ctrl,
            rational: true,
            closed: [false, false],
        };
        let (face, solid) = lone_face_solid(Surface::Nurbs(std::sync::Arc::new(n)));
        let pf = PreparedFace::new(&solid, 0, &face, &[]);
        let h = 1.45;
        let cx = FaceCtx::lone(&solid, &pf, h);
        let (u, v, ..) = correct(&face.surface, h, 0.7, v0 + 0.7 * (v1 - v0)).unwrap();
        let (tr, end) = walk(&cx, (u, v), &[], &[], false, 8.0).unwrap();
        assert!(matches!(end, End::DomainEdge));
        let last = *tr.uv.last().unwrap();
        assert!((last.1 - v1).abs() < 1e-9, "ends at v = {}", last.1);
        assert!(tr.pts.len() >= 5);
        for w in tr.pts.windows(3) {
            assert!(
                (w[1] - w[0]).dot(w[2] - w[1]) > 0.0,
                "a step back at {:?} -> {:?} -> {:?}",
                w[0],
                w[1],
                w[2]
            );
        }
        for q in &tr.pts {
            assert!((q.z - h).abs() < 1e-9);
        }
    }

    /// Two crossings of a face in the gaps of one vertex (the plane between the vertex and both
    /// curves' ends there) 50 um apart, where the corner refinement moved one: a null piece.
    /// Crossings 50 um apart at different vertices, or off any gap, are not.
    #[test]
    fn crossings_in_the_gaps_of_one_vertex_close_a_null_piece() {
        let (face, solid) = lone_face_solid(Surface::Plane(Frame {
            o: Point3::new(0.0, 0.0, 0.0),
            x: Vector3::new(1.0, 0.0, 0.0),
            y: Vector3::new(0.0, 0.0, 1.0),
            z: Vector3::new(0.0, -1.0, 0.0),
        }));
        let pf = PreparedFace::new(&solid, 0, &face, &[]);
        let cx = FaceCtx::lone(&solid, &pf, 0.0);
        let v = Point3::new(0.0, 0.0, -0.005);
        let up = Vector3::new(0.0, 0.0, 1.0);
        let c = FaceCrossing {
            id: 0,
            p: Point3::new(0.05, 0.0, 0.0),
            entering: true,
            dir: up,
            gap: Some(v),
        };
        let x = FaceCrossing {
            id: 1,
            p: Point3::new(0.0, 0.0, 0.0),
            entering: false,
            dir: -up,
            gap: Some(v),
        };
        assert_eq!(null_piece_exit(&cx, &c, &[x], true).map(|e| e.id), Some(1));
        let other = FaceCrossing {
            gap: Some(Point3::new(0.0, 0.0, -0.004)),
            ..x
        };
        assert!(null_piece_exit(&cx, &c, &[other], true).is_none());
        let plain = FaceCrossing { gap: None, ..x };
        assert!(null_piece_exit(&cx, &FaceCrossing { gap: None, ..c }, &[plain], false).is_none());
    }

    /// A triangle on the plane z = y / 10 (a bilinear B-spline patch 10 x 10 mm) whose top
    /// vertex is written 0.4 mm apart on its two edges: B -> C ends at C (4.8, 5.2), D -> A
    /// starts at D (5.2, 5.2), so the loop crosses itself at X (5, 4.9375) and runs the lobe
    /// X C D clockwise (a SolidWorks battery compartment's fillet corner, its vertex 0.17 mm
    /// off both edges). Cut at z = 0.51 (y = 5.1), through the lobe only: the trace from the
    /// entering crossing on D -> A runs into the triangle's side of the level line, out of the
    /// loops, 4.9 mm to the patch's edge; it is cut where it left and joined by a line to the
    /// exit on B -> C 0.25 mm away. An exit 0.9 mm away (beyond twice the gap) is not joined.
    #[test]
    fn a_trace_that_leaves_its_loops_through_a_corner_gap_is_joined_to_the_exit_there() {
        let on = |x: f64, y: f64| Point3::new(x, y, y / 10.0);
        let (a, b, c, d) = (on(2.0, 1.0), on(8.0, 1.0), on(4.8, 5.2), on(5.2, 5.2));
        let surface = Surface::bilinear(vec![
            [0.0, 0.0, 0.0, 1.0],
            [0.0, 10.0, 1.0, 1.0],
            [10.0, 0.0, 0.0, 1.0],
            [10.0, 10.0, 1.0, 1.0],
        ]);
        let (face, solid, ranges) = triangle_face(surface, [a, b, c, d]);
        let pf = PreparedFace::new(&solid, 0, &face, &ranges);
        let h = 0.51;
        let cx = FaceCtx::lone(&solid, &pf, h);
        // On D -> A and on B -> C at y = 5.1.
        let cp = d + (a - d) * (0.1 / 4.2);
        let xp = b + (c - b) * (4.1 / 4.2);
        let run = |xp: Point3| {
            let xs = [
                FaceCrossing {
                    id: 0,
                    p: cp,
                    entering: true,
                    dir: a - d,
                    gap: None,
                },
                FaceCrossing {
                    id: 1,
                    p: xp,
                    entering: false,
                    dir: c - b,
                    gap: None,
                },
            ];
            let mut out = Vec::new();
            traced_pieces(&cx, &xs, &mut out).unwrap();
            out
        };
        let out = run(xp);
        assert_eq!(out.len(), 1, "{out:?}");
        assert_eq!((out[0].start, out[0].end), (Some(0), Some(1)));
        let want = Segment::line(Point::new(cp.x, cp.y), Point::new(xp.x, xp.y));
        assert_eq!(out[0].segs.len(), 1);
        assert!((out[0].segs[0].start() - want.start()).hypot() < 1e-12);
        assert!((out[0].segs[0].end() - want.end()).hypot() < 1e-12);
        let far = Point3::new(cp.x - 0.9, 5.1, h);
        let out = run(far);
        assert_eq!(out.len(), 1);
        assert_eq!(out[0].end, None, "{out:?}");
    }

    /// A patch 10 x 10 mm rising from z = -0.1 to 0.35, whose loop has a gap of 0.3 mm at
    /// its top (a Fusion 360 keyboard case's face: 0.65 mm), cut at z = 0.5, which it never
    /// reaches: the crossings at the gap lie 0.15 mm above it, so no trace can start there.
    /// The crossing is bridged by a line to the exit 0.25 mm away, within twice the gap (it
    /// failed the layer, "trace start is not on the plane"); one 0.7 mm away is not, and
    /// the error stands.
    #[test]
    fn a_crossing_whose_trace_cannot_start_is_bridged_across_the_loop_gap() {
        let z = |y: f64| -0.1 + 0.045 * y;
        let p3 = |x: f64, y: f64| Point3::new(x, y, z(y));
        let (a, b, c) = (p3(2.0, 0.0), p3(8.0, 0.0), p3(5.0, 10.0));
        let d = Point3::new(5.3, 10.0, z(10.0));
        let surface = Surface::bilinear(vec![
            [0.0, 0.0, z(0.0), 1.0],
            [0.0, 10.0, z(10.0), 1.0],
            [10.0, 0.0, z(0.0), 1.0],
            [10.0, 10.0, z(10.0), 1.0],
        ]);
        let (face, solid, ranges) = triangle_face(surface, [a, b, c, d]);
        let pf = PreparedFace::new(&solid, 0, &face, &ranges);
        let h = 0.5;
        let cx = FaceCtx::lone(&solid, &pf, h);
        let up = Vector3::new(0.0, 0.0, 1.0);
        let run = |xp: Point3| {
            let xs = [
                FaceCrossing {
                    id: 0,
                    p: Point3::new(5.05, 10.0, h),
                    entering: true,
                    dir: -up,
                    gap: None,
                },
                FaceCrossing {
                    id: 1,
                    p: xp,
                    entering: false,
                    dir: up,
                    gap: None,
                },
            ];
            let mut out = Vec::new();
            traced_pieces(&cx, &xs, &mut out).map(|_| out)
        };
        let out = run(Point3::new(5.3, 10.0, h)).unwrap();
        assert_eq!(out.len(), 1, "{out:?}");
        assert_eq!((out[0].start, out[0].end), (Some(0), Some(1)));
        assert_eq!(
            out[0].segs,
            vec![Segment::line(Point::new(5.05, 10.0), Point::new(5.3, 10.0))]
        );
        let e = run(Point3::new(5.75, 10.0, h)).unwrap_err();
        assert!(e.contains(NOT_ON_PLANE), "{e}");
    }

    /// Two trace points either side of a cylinder's seam (u = 2 pi - 0.05 and u = 0.05, as
    /// a trace stores them, wrapped into the domain): the fitting source between them runs
    /// across the seam, not round the cylinder (a Ploopy button's closed B-spline: a span 4.5 mm
    /// off, "cannot be fitted").
    /// The trace points of a SolidWorks corner blend at z = 9.975, leaving its crossing 9 um the
    /// wrong way and coming back 3.7 um beside it: the trace goes from the crossing straight
    /// to the nearest point of the step back, and on from there; the far end, with no hairpin,
    /// is left alone.
    #[test]
    fn a_trace_that_leaves_its_crossing_the_wrong_way_is_cut_at_the_turn() {
        let pts = [
            (-235.890726, 85.802124),
            (-235.882062, 85.798436),
            (-236.126445, 85.798480),
            (-236.494171, 85.809976),
            (-237.048113, 85.850375),
            (-237.145633, 85.860007),
        ];
        let mut tr = Trace {
            pts: pts.iter().map(|&(x, y)| Point3::new(x, y, 9.975)).collect(),
            uv: (0..pts.len()).map(|k| (k as f64, 0.0)).collect(),
        };
        trim_hairpins(&mut tr, 0.05);
        assert_eq!(tr.pts.len(), pts.len());
        assert_eq!((tr.pts[0].x, tr.pts[0].y), pts[0]);
        // The foot of the crossing on the step back, 3.7 um below it.
        assert!((tr.pts[1].x - pts[0].0).abs() < 1e-6, "{:?}", tr.pts[1]);
        assert!((tr.pts[1].y - 85.798437).abs() < 1e-6, "{:?}", tr.pts[1]);
        assert!(tr.uv[1].0 > 1.0 && tr.uv[1].0 < 2.0);
        // Every later point ahead, to the left of the crossing.
        assert!(tr.pts[2..].iter().all(|p| p.x < pts[0].0));
        assert_eq!((tr.pts[5].x, tr.pts[5].y), pts[5]);
        // A trace with no hairpin stays as it is.
        let straight: Vec<Point3> = (0..6)
            .map(|k| Point3::new(0.01 * k as f64, 0.0, 0.0))
            .collect();
        let mut tr = Trace {
            pts: straight.clone(),
            uv: vec![(0.0, 0.0); 6],
        };
        trim_hairpins(&mut tr, 0.05);
        assert_eq!(tr.pts, straight);
    }

    #[test]
    fn the_fitting_source_of_a_step_across_a_seam_stays_between_its_ends() {
        use std::f64::consts::TAU;
        let f = Frame {
            o: Point3::new(0.0, 0.0, 0.0),
            x: Vector3::new(1.0, 0.0, 0.0),
            y: Vector3::new(0.0, 1.0, 0.0),
            z: Vector3::new(0.0, 0.0, 1.0),
        };
        let s = Surface::Cylinder { f, r: 5.0 };
        let h = 1.0;
        let uv = vec![(TAU - 0.05, h), (0.05, h)];
        let pts: Vec<Point3> = uv.iter().map(|&(u, v)| s.eval(u, v)).collect();
        let cum = vec![0.0, (pts[1] - pts[0]).magnitude()];
        let tr = Trace { pts, uv };
        let src = TraceSource {
            s: &s,
            h,
            sign: 1.0,
            tol: 0.001,
            tr: &tr,
            cum,
        };
        for k in 1..8 {
            let (p, _) = src.eval(k as f64 / 8.0);
            assert!(p.x > 4.99 && p.y.abs() < 0.26, "{p:?}");
            // On the circle, not on the chord (6 um inside it at the middle).
            assert!((p.x.hypot(p.y) - 5.0).abs() < 1e-9, "{p:?}");
        }
    }
}
