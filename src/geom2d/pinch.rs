//! A contour that meets itself: split where it touches itself at a point into the two loops it
//! is made of, cut where it crosses itself into a lobe turned inside out, and cut where it
//! retraces a lens.

use super::{BBox, Contour, Segment};

/// The contour split into its lobes where it is a figure of eight: where it passes a point
/// twice (two segment starts within `eps`), and the loops before and after are side by side
/// (same orientation as the contour, each outside the other, each wider than `eps` on
/// average), or one is such a loop and the other a sliver no wider than `eps` (which comes
/// back too, for the caller to drop). A contour that touches itself any other way, or not at
/// all, comes back whole.
///
/// A Ploopy button's section (ST-Developer) stitched a round hole and a slit 0.46 mm long and
/// nanometres wide (13 um inside the outline) as one hole through the point where they meet
/// (18 nm apart). cavalier_contours' offset of it left the round hole out, and the outer wall
/// ran through the hole (225 um off).
/// A fold of an outline that runs within a micrometre of itself is no figure of eight: split
/// there, one loop would lie in the other.
pub fn split_figure_eights(c: &Contour, eps: f64) -> Vec<Contour> {
    let n = c.segments.len();
    if n < 4 {
        return vec![c.clone()];
    }
    let start = |k: usize| c.segments[k].start();
    let mut order: Vec<usize> = (0..n).collect();
    order.sort_by(|&a, &b| start(a).x.total_cmp(&start(b).x));
    let whole = c.signed_area();
    for (k, &i) in order.iter().enumerate() {
        for &j in &order[k + 1..] {
            if start(j).x - start(i).x > eps {
                break;
            }
            let (a, b) = (i.min(j), i.max(j));
            if b - a < 2 || n - (b - a) < 2 || (start(a) - start(b)).hypot() > eps {
                continue;
            }
            let first = closed(c.segments[a..b].to_vec());
            let second = closed(
                c.segments[b..]
                    .iter()
                    .chain(&c.segments[..a])
                    .copied()
                    .collect(),
            );
            if side_by_side(&first, &second, whole, eps) {
                let mut out = split_figure_eights(&first, eps);
                out.extend(split_figure_eights(&second, eps));
                return out;
            }
        }
    }
    vec![c.clone()]
}

/// The segments as a contour, closed by a line where they end apart from their start.
fn closed(mut segs: Vec<Segment>) -> Contour {
    let (s, e) = (segs[0].start(), segs[segs.len() - 1].end());
    if (e - s).hypot() > 0.0 {
        segs.push(Segment::line(e, s));
    }
    Contour::new(segs)
}

/// Are the loops the lobes of a figure of eight whose signed area is `whole`, or one such lobe
/// and a sliver (no wider than `eps` on average, which carries nothing)?
fn side_by_side(p: &Contour, q: &Contour, whole: f64, eps: f64) -> bool {
    let sliver = |c: &Contour| 2.0 * c.signed_area().abs() <= eps * c.length();
    let lobe = |c: &Contour| c.signed_area().signum() == whole.signum() && !sliver(c);
    let outside = |c: &Contour, other: &Contour| {
        let s = c.sample_point();
        other.distance(s) > eps && !other.contains(s, eps)
    };
    match (lobe(p), lobe(q)) {
        (true, true) => outside(p, q) && outside(q, p),
        (true, false) => sliver(q),
        (false, true) => sliver(p),
        (false, false) => false,
    }
}

/// The contour without lenses traced twice: where a segment is followed by a piece back to its
/// start and then by the same segment again (ends and the points at 1/4, 1/2 and 3/4 within
/// `eps`), the first two are cut. The lens they bound is covered twice by material or lies
/// outside it, so the region (points of positive winding) is the same without them.
///
/// A Fusion 360 keyboard case (totem tenting) has a fillet whose section the stitching went
/// along, back along its chord, and along again: cavalier_contours' wall offset left the lens
/// 225 um off on 18 layers.
pub fn drop_retraced_lenses(c: &Contour, eps: f64) -> Contour {
    let same = |a: &Segment, b: &Segment| {
        [0.0, 0.25, 0.5, 0.75, 1.0]
            .iter()
            .all(|&t| (a.eval(t) - b.eval(t)).hypot() <= eps)
    };
    let mut segs = c.segments.clone();
    let mut k = 0;
    while segs.len() >= 4 && k < segs.len() {
        let n = segs.len();
        let (s, t, s2) = (segs[k], segs[(k + 1) % n], segs[(k + 2) % n]);
        let back = (t.start() - s.end()).hypot() <= eps && (t.end() - s.start()).hypot() <= eps;
        if back && same(&s, &s2) {
            let (a, b) = (k, (k + 1) % n);
            segs.remove(a.max(b));
            segs.remove(a.min(b));
            k = k.saturating_sub(2);
        } else {
            k += 1;
        }
    }
    if segs.len() == c.segments.len() {
        c.clone()
    } else {
        Contour::new(segs)
    }
}

/// The contour without hairpins: where it turns back at a vertex (the tangents at least 134
/// degrees apart) and the shorter of the two segments there lies within `eps` of the other
/// (9 points), the shorter is cut out and the longer ends where the shorter did, a line of at
/// most `eps` closing the gap; repeated until none is left. The material changes by at most
/// `eps` across the hairpin's length. A pair whose shorter segment is under `shortest` is left
/// alone: spikes of short segments are [`Contour::despiked`]'s (cut here first, the
/// nanometre steps of a NIST part's fillets were left as crumbs the offset ran 3.7 um off on).
///
/// A CimatronE chair (Spatial InterOp) has a tube face whose edge stops 0.117 mm short of the
/// bar it meets (OCCT's section has the gap too): the stitched contour runs 0.115 mm along the
/// tube's circle past the bar's edge and back in a line, and cavalier_contours' inward offset
/// of the whole 800 mm frame came out empty at every distance (its raw offset's segment there
/// runs backwards): five layers printed no outer wall.
pub fn cut_hairpins(c: &Contour, eps: f64, shortest: f64) -> Contour {
    hairpins_cut(c, eps, shortest, false)
}

/// [`cut_hairpins`], of the hairpins whose shorter segment lies on the material side of the
/// longer (its left: the contour is oriented with the material on its left) only: spikes of
/// material, never cracks into it, so the material only loses points within `eps` of where it
/// ends. Where a fold is a spike next to a crack (a zigzag), the spike's cut takes the crack
/// away too.
pub fn cut_material_spikes(c: &Contour, eps: f64, shortest: f64) -> Contour {
    hairpins_cut(c, eps, shortest, true)
}

fn hairpins_cut(c: &Contour, eps: f64, shortest: f64, spikes_only: bool) -> Contour {
    let along = |s: &Segment, on: &Segment| {
        (0..=8).all(|q| on.distance(s.eval(q as f64 / 8.0)) <= eps)
            && (!spikes_only || {
                let m = s.eval(0.5);
                let (t, _) = on.nearest(m);
                crate::geom2d::cross(on.tangent(t), m - on.eval(t)) > 0.0
            })
    };
    let mut segs = c.segments.clone();
    let mut cut = false;
    let mut k = 0;
    let mut budget = 4 * segs.len() + 8;
    while segs.len() >= 3 && k < segs.len() && budget > 0 {
        budget -= 1;
        let n = segs.len();
        let (i, j) = (k, (k + 1) % n);
        let (a, b) = (segs[i], segs[j]);
        let (ta, tb) = (a.tangent(1.0), b.tangent(0.0));
        if ta.dot(tb) >= -0.7 * ta.hypot() * tb.hypot() || a.length().min(b.length()) < shortest {
            k += 1;
            continue;
        }
        // The pair (i, j) becomes `keep` plus, where it does not meet the next one, a closing
        // line: the longer segment trimmed to where the shorter one ends.
        let replacement = if b.length() <= a.length() && along(&b, &a) {
            let (t, _) = a.nearest(b.end());
            let kept = (t > 1e-9).then(|| a.subsegment(0.0, t));
            let from = kept.map_or(a.start(), |g| g.end());
            let close = ((b.end() - from).hypot() > 1e-12).then(|| Segment::line(from, b.end()));
            kept.into_iter().chain(close).collect::<Vec<_>>()
        } else if a.length() < b.length() && along(&a, &b) {
            let (t, _) = b.nearest(a.start());
            let kept = (t < 1.0 - 1e-9).then(|| b.subsegment(t, 1.0));
            let to = kept.map_or(b.end(), |g| g.start());
            let close = ((to - a.start()).hypot() > 1e-12).then(|| Segment::line(a.start(), to));
            close.into_iter().chain(kept).collect::<Vec<_>>()
        } else {
            k += 1;
            continue;
        };
        cut = true;
        if j == 0 {
            // The pair wraps round the contour's start: put it at the end.
            segs.rotate_left(1);
            let m = segs.len();
            segs.splice(m - 2..m, replacement);
        } else {
            segs.splice(i..=j, replacement);
        }
        // The segment before may now turn back onto what is left.
        k = k.saturating_sub(1);
    }
    if cut { Contour::new(segs) } else { c.clone() }
}

/// Parameters within this of a segment's ends are not inside it (a crossing there is a vertex).
const INSIDE_EPS: f64 = 1e-9;

/// The contour without the small lobes it twists into where it crosses itself: where two of its
/// segments cross inside both, it is cut there into the two loops it is made of, and a loop that
/// runs against the contour and is no longer than `max_len` is dropped. The material (positive
/// winding) changes by at most its area, within `max_len` / 2 of where it was, and the offsets
/// get a simple loop. Crossings that twist off a longer loop are left as they are: a lens 11 um
/// wide and 3.6 mm long stitched as a notch of an outline crosses itself nanometres from its
/// tip, and it is a notch the walls go round. A loop that runs with the contour is dropped where
/// it lies inside the rest of it and is at most [`NESTED_LOBE`] `max_len` long: the points it
/// bounds are covered twice, and the material is the same without it.
///
/// A SolidWorks 2024 shell (engicad part58) has an edge whose B-spline ends 0.27 mm from its
/// vertex; the face loop closed across the gap crosses the neighbouring face's section in a lobe
/// 6 um across, and cavalier_contours' offset of the 493 mm hole it is part of came out empty:
/// the hole's wall was lost on that layer.
pub fn drop_twisted_lobes(c: &Contour, max_len: f64) -> Contour {
    let whole = c.signed_area();
    if whole == 0.0 {
        return c.clone();
    }
    let mut segs = c.segments.clone();
    let mut cut = false;
    // Lobes that share a segment wait for the next pass. A contour that crosses itself more
    // than MAX_CROSSINGS times runs along itself (two fits of one face, a SolidWorks endcap's
    // 125 segments crossing 736 times): no lobe of it is a stray, and it is left as it is.
    for _ in 0..4 {
        let n = segs.len();
        let Some(cuts) = crossing_cuts(&segs, MAX_CROSSINGS) else {
            break;
        };
        if cuts.is_empty() {
            break;
        }
        let lens: Vec<f64> = segs.iter().map(|g| g.length()).collect();
        let mut before = vec![0.0; n + 1];
        for k in 0..n {
            before[k + 1] = before[k] + lens[k];
        }
        // A short loop across the contour's start (the rest of a crossing's lobe): the lobe is
        // the contour then.
        let total = before[n];
        let across = cuts.iter().find_map(|&(i, t, j, u)| {
            let inner = before[j] - before[i] - t * lens[i] + u * lens[j];
            if total - inner > 2.0 * max_len {
                return None;
            }
            let rest = rest(&segs, i, t, j, u);
            (rest.signed_area().signum() != whole.signum() && rest.length() <= max_len)
                .then(|| lobe(&segs, i, t, j, u))
        });
        if let Some(l) = across {
            segs = l.segments;
            cut = true;
            continue;
        }
        // Short lobes against the contour, and lobes with it that lie in the rest of it (the
        // points between are covered twice: the material is the same without the lobe), up to
        // NESTED_LOBE times as long; shortest first (the parameter share of a segment's length
        // is exact for lines and arcs, near for cubics: the lobe's own length decides).
        let mut short: Vec<(f64, usize, f64, usize, f64)> = cuts
            .into_iter()
            .filter(|&(i, t, j, u)| {
                before[j] - before[i] - t * lens[i] + u * lens[j] <= 2.0 * NESTED_LOBE * max_len
            })
            .filter_map(|(i, t, j, u)| {
                let lobe = lobe(&segs, i, t, j, u);
                let a = lobe.signed_area();
                let l = lobe.length();
                let against = a.signum() != whole.signum() && l <= max_len;
                let nested = || {
                    let rest = rest(&segs, i, t, j, u);
                    let mid = lobe.segments[lobe.segments.len() / 2].eval(0.5);
                    super::contour::winding_number(&rest.polygon(1e-3 * max_len), mid) != 0
                };
                let within = a.signum() == whole.signum() && l <= NESTED_LOBE * max_len && nested();
                (against || within).then_some((l, i, t, j, u))
            })
            .collect();
        if short.is_empty() {
            break;
        }
        short.sort_by(|a, b| a.0.total_cmp(&b.0));
        let mut taken: Vec<(usize, f64, usize, f64)> = Vec::new();
        for &(_, i, t, j, u) in &short {
            if taken.iter().all(|&(a, _, b, _)| j < a || i > b) {
                taken.push((i, t, j, u));
            }
        }
        taken.sort_by_key(|x| x.0);
        let mut out = Vec::with_capacity(n);
        let mut next = 0;
        for &(i, t, j, u) in &taken {
            out.extend_from_slice(&segs[next..i]);
            out.push(segs[i].subsegment(0.0, t));
            out.push(segs[j].subsegment(u, 1.0));
            next = j + 1;
        }
        out.extend_from_slice(&segs[next..]);
        segs = out;
        cut = true;
    }
    if cut { Contour::new(segs) } else { c.clone() }
}

/// How many times `max_len` a lobe that runs with its contour and lies inside the rest of it may
/// be and still be cut ([`drop_twisted_lobes`]). A CimatronE chair's tube face stops 0.085 mm
/// short of the leg it meets: the stitched contour runs along the tube's circle, 0.085 mm into
/// it and out across its end in the leg's curve, a lobe 0.4 mm round that cavalier_contours'
/// offset of the frame came out empty with.
const NESTED_LOBE: f64 = 50.0;

/// The contour without the lobe of [`lobe`]: segments up to i and from j, joined at the crossing.
fn rest(segs: &[Segment], i: usize, t: f64, j: usize, u: f64) -> Contour {
    let mut rest: Vec<Segment> = segs[..i].to_vec();
    rest.push(segs[i].subsegment(0.0, t));
    rest.push(segs[j].subsegment(u, 1.0));
    rest.extend_from_slice(&segs[j + 1..]);
    Contour::new(rest)
}

/// Most self-crossings of a contour whose lobes are cut ([`drop_twisted_lobes`]).
const MAX_CROSSINGS: usize = 8;

/// Crossings (i, t, j, u), i < j, of non-adjacent segments of a closed chain inside both
/// (segment i at t, segment j at u); None where there are more than `max`.
fn crossing_cuts(segs: &[Segment], max: usize) -> Option<Vec<(usize, f64, usize, f64)>> {
    let n = segs.len();
    let mut out = Vec::new();
    if n < 4 {
        return Some(out);
    }
    let boxes: Vec<BBox> = segs.iter().map(|s| s.bbox()).collect();
    let mut order: Vec<usize> = (0..n).collect();
    order.sort_by(|&a, &b| boxes[a].min.x.total_cmp(&boxes[b].min.x));
    let inside = |t: f64| t > INSIDE_EPS && t < 1.0 - INSIDE_EPS;
    let mut hits = Vec::new();
    for (k, &a) in order.iter().enumerate() {
        for &b in &order[k + 1..] {
            if boxes[b].min.x > boxes[a].max.x {
                break;
            }
            let (i, j) = (a.min(b), a.max(b));
            if j - i < 2 || (i == 0 && j == n - 1) {
                continue;
            }
            if boxes[b].min.y > boxes[a].max.y || boxes[a].min.y > boxes[b].max.y {
                continue;
            }
            hits.clear();
            super::boolean::crossings(&segs[i], &segs[j], &mut hits);
            out.extend(
                hits.iter()
                    .filter(|(t, u)| inside(*t) && inside(*u))
                    .map(|&(t, u)| (i, t, j, u)),
            );
            if out.len() > max {
                return None;
            }
        }
    }
    Some(out)
}

/// The loop from where segment i at t crosses segment j at u (i < j) along segments i..=j back
/// to the crossing.
fn lobe(segs: &[Segment], i: usize, t: f64, j: usize, u: f64) -> Contour {
    let mut lobe = vec![segs[i].subsegment(t, 1.0)];
    lobe.extend_from_slice(&segs[i + 1..j]);
    lobe.push(segs[j].subsegment(0.0, u));
    Contour::new(lobe)
}
