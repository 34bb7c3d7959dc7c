//! The merge gap: parts of one print whose boundaries come closer than a small gap print as one
//! region. Two solids of an assembly that touch along a face have sections whose boundaries agree
//! only to the modelling precision (a chamfer drawn a few degrees off, vertices 1e-9 apart); the
//! exact union then leaves hairline slivers of empty space between them (a wedge a few um wide, a
//! cusp), and walls printed around those would overlap the other part's walls.
//!
//! The rule, in one sentence: where the boundary of one part faces the boundary of another part
//! across empty space narrower than `gap`, that space is material. Concretely
//! ([`gap_fills`]): for every boundary stretch of region A whose nearest point on a contour of a
//! region B of another solid is closer than `gap` and faces it (the short segment between them
//! leaves A on A's empty side and reaches B on B's empty side), the strip between the stretch
//! and its nearest points on B is a fill region bounded by exact sub-segments of the two
//! boundaries (lines stay lines, arcs keep centre and radius, cubics are split by de Casteljau)
//! and two straight connectors, each shorter than `gap`, where the facing stops. The fills are
//! then united with the parts exactly ([`super::union_regions`]). A hole of the result that no
//! input had and whose convex hull is narrower than `gap` (a remnant of a sliver between three
//! boundaries) is closed ([`close_thin_holes`]). Nothing changes where no two parts come within
//! `gap` of each other: the union is then exactly the union of the parts.
//!
//! Boundaries closer than `touch` (a few times the section tolerance: two fits of one shared
//! face) are touching, not a gap: no fill starts there, the union resolves them.
//!
//! Where stretches are found: probes along A at most gap / 4 apart wherever the distance to B
//! allows a gap (coarse steps of at most 1/256 of a segment elsewhere, skipped by the
//! 1-Lipschitz bound on the distance), the ends of a stretch refined by bisection to 1e-12 in
//! the parameter. A stretch shorter than the probe spacing can be missed; it is then at most
//! gap / 4 long and gap wide.

use super::{BBox, Contour, Point, Region, Segment, cross};

/// Below this (mm) two boundaries always touch (the union resolves them), they leave no gap.
const TOUCH_EPS: f64 = 1e-7;
/// Endpoints closer than this (mm) are one point ([`super::JOIN_EPS`]).
const JOIN_EPS: f64 = super::JOIN_EPS;
/// A stretch faces the other boundary when the direction to its nearest point there is within
/// 60 degrees of the stretch's outward normal (sin of the angle to the tangent above 0.5).
const FACING: f64 = 0.5;

/// The nearest point of contour `c` to `p` among segments whose box, grown by `reach`, holds p:
/// (segment index, parameter, point, distance).
fn nearest_on(
    c: &Contour,
    boxes: &[BBox],
    p: Point,
    reach: f64,
) -> Option<(usize, f64, Point, f64)> {
    let mut best: Option<(usize, f64, Point, f64)> = None;
    for (k, s) in c.segments.iter().enumerate() {
        let b = &boxes[k];
        if p.x < b.min.x - reach
            || p.x > b.max.x + reach
            || p.y < b.min.y - reach
            || p.y > b.max.y + reach
        {
            continue;
        }
        let (u, d) = s.nearest(p);
        if best.is_none_or(|b| d < b.3) {
            best = Some((k, u, s.eval(u), d));
        }
    }
    best
}

/// Where on B a point of A faces it: Some((segment, parameter, point)) when the gap is in
/// (TOUCH_EPS, gap) and faces both boundaries' empty sides.
fn facing(
    b: &Contour,
    boxes: &[BBox],
    p: Point,
    ta: super::Vec2,
    gap: f64,
    touch: f64,
) -> Option<(usize, f64, Point)> {
    let (k, u, q, d) = nearest_on(b, boxes, p, gap)?;
    if !(d > touch && d < gap) {
        return None;
    }
    let dir = (q - p) / d;
    // Empty side = right of the travel direction (material is on the left).
    if cross(ta, dir) > -FACING {
        return None;
    }
    let tb = b.segments[k].tangent(u);
    if cross(tb, -dir) >= 0.0 {
        return None;
    }
    Some((k, u, q))
}

/// One stretch of A: pieces (segment, t0, t1) in order along A.
type Stretch = Vec<(usize, f64, f64)>;

/// Parameters at which segment `s` is probed: coarse steps (at most 256 per segment, at least
/// gap / 4 apart), refined to gap / 4 where the distance to B allows a gap between `touch` and
/// `gap` (d is 1-Lipschitz along the segment, so a step of length h whose ends are both farther
/// than gap + h / 2 holds none; a step whose ends both touch B on one segment is taken as
/// touching throughout: two fits of one surface's section).
fn probes(s: &Segment, b: &Contour, b_boxes: &[BBox], gap: f64, touch: f64) -> Vec<f64> {
    let len = s.length();
    let mc = ((len / (0.25 * gap)).ceil() as usize).clamp(8, 256);
    let h = len / mc as f64;
    let d: Vec<Option<(usize, f64)>> = (0..=mc)
        .map(|i| {
            nearest_on(b, b_boxes, s.eval(i as f64 / mc as f64), gap + h).map(|(k, _, _, d)| (k, d))
        })
        .collect();
    let fine = ((h / (0.25 * gap)).ceil() as usize).clamp(1, 64);
    let mut ts = Vec::with_capacity(mc + 1);
    for i in 0..mc {
        ts.push(i as f64 / mc as f64);
        let refine = match (d[i], d[i + 1]) {
            (None, None) => false,
            (Some((ka, da)), Some((kb, db))) => {
                da.min(db) - 0.5 * h < gap && !(ka == kb && da < touch && db < touch)
            }
            (Some((_, x)), None) | (None, Some((_, x))) => x - 0.5 * h < gap,
        };
        if refine && fine > 1 {
            for j in 1..fine {
                ts.push((i as f64 + j as f64 / fine as f64) / mc as f64);
            }
        }
    }
    ts.push(1.0);
    ts
}

/// The stretches of contour `a` that face contour `b` across a gap in (`touch`, `gap`).
fn stretches(a: &Contour, b: &Contour, b_boxes: &[BBox], gap: f64, touch: f64) -> Vec<Stretch> {
    let n = a.segments.len();
    let bb = b.bbox().inflate(gap);
    // Intervals per segment: (segment, t0, t1).
    let mut ivs: Vec<(usize, f64, f64)> = Vec::new();
    for (k, s) in a.segments.iter().enumerate() {
        let sb = s.bbox();
        if sb.min.x > bb.max.x || sb.max.x < bb.min.x || sb.min.y > bb.max.y || sb.max.y < bb.min.y
        {
            continue;
        }
        let ok = |t: f64| facing(b, b_boxes, s.eval(t), s.tangent(t), gap, touch);
        let mut prev: Option<(f64, Point, Point)> = None; // (t, p, q) of the previous good sample
        let mut start: Option<f64> = None;
        let mut last_bad = 0.0;
        for (i, &t) in probes(s, b, b_boxes, gap, touch).iter().enumerate() {
            let p = s.eval(t);
            let f = ok(t);
            // A jump of the nearest point (two separate parts of B) ends the interval.
            let jump = match (&f, &prev) {
                (Some((_, _, q)), Some((_, pp, pq))) => {
                    (*q - *pq).hypot() > 3.0 * (p - *pp).hypot() + gap
                }
                _ => false,
            };
            match (f, start) {
                (Some((_, _, q)), None) => {
                    // Refine the start between the last bad sample and t.
                    let t0 = if i == 0 {
                        0.0
                    } else {
                        bisect(&ok, last_bad, t)
                    };
                    start = Some(t0);
                    prev = Some((t, p, q));
                }
                (Some((_, _, q)), Some(t0)) => {
                    if jump {
                        let tp = prev.map(|x| x.0).unwrap_or(t0);
                        ivs.push((k, t0, tp));
                        start = Some(t);
                    }
                    prev = Some((t, p, q));
                }
                (None, Some(t0)) => {
                    let tp = prev.map(|x| x.0).unwrap_or(t0);
                    ivs.push((k, t0, bisect_end(&ok, tp, t)));
                    start = None;
                    prev = None;
                    last_bad = t;
                }
                (None, None) => last_bad = t,
            }
        }
        if let Some(t0) = start {
            ivs.push((k, t0, 1.0));
        }
    }
    // Chain intervals that meet at segment joints (and around the end of the contour).
    let mut out: Vec<Stretch> = Vec::new();
    for iv in ivs {
        if let Some(last) = out.last_mut()
            && let Some(&(lk, _, lt1)) = last.last()
            && lt1 == 1.0
            && iv.1 == 0.0
            && iv.0 == lk + 1
        {
            last.push(iv);
            continue;
        }
        out.push(vec![iv]);
    }
    if out.len() > 1 {
        let first = out[0][0];
        let last = *out.last().and_then(|s| s.last()).expect("non-empty");
        if first.0 == 0 && first.1 == 0.0 && last.0 == n - 1 && last.2 == 1.0 {
            let head = out.remove(0);
            out.last_mut().expect("non-empty").extend(head);
        }
    }
    out
}

/// First parameter in (bad, good] where `ok` holds (ok(bad) fails, ok(good) holds).
fn bisect<T>(ok: &dyn Fn(f64) -> Option<T>, mut bad: f64, mut good: f64) -> f64 {
    for _ in 0..45 {
        let m = 0.5 * (bad + good);
        if ok(m).is_some() {
            good = m;
        } else {
            bad = m;
        }
        if (good - bad).abs() < 1e-12 {
            break;
        }
    }
    good
}

/// Last parameter in [good, bad) where `ok` holds.
fn bisect_end<T>(ok: &dyn Fn(f64) -> Option<T>, good: f64, bad: f64) -> f64 {
    bisect(ok, bad, good)
}

/// The fill between stretch `st` of A and its nearest points on B, counter-clockwise.
fn fill_of(a: &Contour, b: &Contour, b_boxes: &[BBox], st: &Stretch, gap: f64) -> Option<Region> {
    let mut segs: Vec<Segment> = Vec::new();
    for &(k, t0, t1) in st {
        if t1 - t0 > 1e-12 {
            segs.push(a.segments[k].subsegment(t0, t1));
        }
    }
    let (pa0, pa1) = (segs.first()?.start(), segs.last()?.end());
    let alen: f64 = segs.iter().map(|s| s.length()).sum();
    if alen < JOIN_EPS {
        return None;
    }
    let reach = 2.0 * gap;
    let (k1, u1, q1, d1) = nearest_on(b, b_boxes, pa1, reach)?;
    let (k0, u0, q0, d0) = nearest_on(b, b_boxes, pa0, reach)?;
    if d1 > gap * (1.0 + 1e-9) || d0 > gap * (1.0 + 1e-9) {
        return None;
    }
    // B forward from (k1, u1) to (k0, u0): A and B run against each other across the gap.
    let nb = b.segments.len();
    let mut bsegs: Vec<Segment> = Vec::new();
    let mut blen = 0.0;
    let mut push = |s: Segment, out: &mut Vec<Segment>| {
        let l = s.length();
        if l > 1e-12 {
            blen += l;
            out.push(s);
        }
    };
    if k1 == k0 && u1 <= u0 {
        push(b.segments[k1].subsegment(u1, u0), &mut bsegs);
    } else {
        push(b.segments[k1].subsegment(u1, 1.0), &mut bsegs);
        let mut k = (k1 + 1) % nb;
        let mut steps = 0;
        while k != k0 {
            push(b.segments[k], &mut bsegs);
            k = (k + 1) % nb;
            steps += 1;
            if steps > nb {
                return None;
            }
        }
        push(b.segments[k0].subsegment(0.0, u0), &mut bsegs);
    }
    // The nearest points run along B about as far as the stretch runs along A; a walk round
    // most of B means the nearest points went the other way (not a strip).
    if blen > 3.0 * alen + 2.0 * gap {
        return None;
    }
    let mut loop_: Vec<Segment> = segs;
    if (pa1 - q1).hypot() >= JOIN_EPS {
        loop_.push(Segment::line(pa1, q1));
    }
    loop_.extend(bsegs);
    if (q0 - pa0).hypot() >= JOIN_EPS {
        loop_.push(Segment::line(q0, pa0));
    }
    let mut c = Contour::new(loop_);
    // Gap on the right of both boundaries: the loop runs clockwise round the strip.
    if c.signed_area() >= -1e-15 {
        return None;
    }
    c.reverse();
    Some(Region {
        outer: c,
        holes: Vec::new(),
    })
}

/// A closed contour of A that faces one contour of B all round (a pin in a hole, a ring in a
/// ring, closer than `gap` everywhere): the annulus between them.
fn annulus(a: &Contour, b: &Contour, gap: f64) -> Option<Region> {
    let (big, small) = if a.area() > b.area() { (a, b) } else { (b, a) };
    let boxes: Vec<BBox> = big.segments.iter().map(|s| s.bbox()).collect();
    // Every point of the inner contour within the gap of the outer one.
    for s in &small.segments {
        for p in s.sample(16) {
            let (_, _, _, d) = nearest_on(big, &boxes, p, gap)?;
            if d >= gap {
                return None;
            }
        }
    }
    let mut outer = big.clone();
    if !outer.is_ccw() {
        outer.reverse();
    }
    let mut hole = small.clone();
    if hole.is_ccw() {
        hole.reverse();
    }
    Some(Region {
        outer,
        holes: vec![hole],
    })
}

/// Fill regions for the gaps narrower than `gap` between regions of different solids
/// (`solid_of[i]` names region i's solid). Empty when no two solids come that close.
/// Boundaries closer than `touch` (two fits of one shared face: a few times the section
/// tolerance) touch: the union resolves them and no fill starts there; the sliver between the
/// fill's end and the touching point is then a hole that [`close_thin_holes`] closes.
pub fn gap_fills(regions: &[Region], solid_of: &[usize], gap: f64, touch: f64) -> Vec<Region> {
    let touch = touch.max(TOUCH_EPS);
    let mut fills = Vec::new();
    if gap.is_nan() || gap <= 0.0 || regions.len() < 2 {
        return fills;
    }
    let boxes: Vec<BBox> = regions.iter().map(|r| r.outer.bbox()).collect();
    for i in 0..regions.len() {
        for j in i + 1..regions.len() {
            if solid_of[i] == solid_of[j] || !near(&boxes[i], &boxes[j], gap) {
                continue;
            }
            for ca in regions[i].contours() {
                let ba = ca.bbox();
                for cb in regions[j].contours() {
                    if !near(&ba, &cb.bbox(), gap) {
                        continue;
                    }
                    let b_boxes: Vec<BBox> = cb.segments.iter().map(|s| s.bbox()).collect();
                    let sts = stretches(ca, cb, &b_boxes, gap, touch);
                    // One stretch all round A: an annulus.
                    let whole = sts.len() == 1
                        && sts[0].len() == ca.segments.len()
                        && sts[0].iter().all(|&(_, t0, t1)| t0 == 0.0 && t1 == 1.0);
                    if whole {
                        if let Some(r) = annulus(ca, cb, gap) {
                            fills.push(r);
                        }
                        continue;
                    }
                    for st in &sts {
                        if let Some(r) = fill_of(ca, cb, &b_boxes, st, gap) {
                            fills.push(r);
                        }
                    }
                }
            }
        }
    }
    fills
}

fn near(a: &BBox, b: &BBox, pad: f64) -> bool {
    a.min.x <= b.max.x + pad
        && b.min.x <= a.max.x + pad
        && a.min.y <= b.max.y + pad
        && b.min.y <= a.max.y + pad
}

/// Width of the convex hull of `pts`: the smallest distance between two parallel lines that
/// hold them all (rotating calipers over the hull's edges).
fn hull_width(pts: &[Point]) -> f64 {
    let mut p: Vec<Point> = pts.to_vec();
    p.sort_by(|a, b| a.x.total_cmp(&b.x).then(a.y.total_cmp(&b.y)));
    p.dedup();
    if p.len() < 3 {
        return 0.0;
    }
    let mut h: Vec<Point> = Vec::with_capacity(2 * p.len());
    for pass in 0..2 {
        let start = h.len();
        let it: Box<dyn Iterator<Item = &Point>> = if pass == 0 {
            Box::new(p.iter())
        } else {
            Box::new(p.iter().rev())
        };
        for &q in it {
            while h.len() >= start + 2
                && cross(h[h.len() - 1] - h[h.len() - 2], q - h[h.len() - 2]) <= 0.0
            {
                h.pop();
            }
            h.push(q);
        }
        h.pop();
    }
    let n = h.len();
    if n < 3 {
        return 0.0;
    }
    let mut best = f64::INFINITY;
    for i in 0..n {
        let (a, b) = (h[i], h[(i + 1) % n]);
        let e = b - a;
        let l = e.hypot();
        if l <= 0.0 {
            continue;
        }
        let far = h
            .iter()
            .map(|&q| cross(e, q - a).abs() / l)
            .fold(0.0, f64::max);
        best = best.min(far);
    }
    best
}

/// Close the holes of `regions` that none of `input` had and whose convex hull is narrower than
/// `gap` (slivers left where three boundaries meet), with any island inside them. `tol` is the
/// polygon tolerance for the width and containment tests.
pub fn close_thin_holes(regions: Vec<Region>, input: &[Region], gap: f64, tol: f64) -> Vec<Region> {
    if gap.is_nan() || gap <= 0.0 {
        return regions;
    }
    let same = |h: &Contour| {
        let (bh, ah) = (h.bbox(), h.signed_area());
        input.iter().flat_map(|r| r.holes.iter()).any(|g| {
            let bg = g.bbox();
            (g.signed_area() - ah).abs() <= 1e-9 * ah.abs().max(1e-9)
                && (bg.min - bh.min).hypot() < 1e-9
                && (bg.max - bh.max).hypot() < 1e-9
        })
    };
    let mut closed: Vec<Contour> = Vec::new();
    let mut out: Vec<Region> = regions
        .into_iter()
        .map(|mut r| {
            r.holes.retain(|h| {
                // Narrower than gap everywhere needs area <= gap * half the perimeter.
                let thin = h.area() <= gap * 0.5 * h.length()
                    && !same(h)
                    && hull_width(&h.polygon(tol.min(0.1 * gap))) < gap;
                if thin {
                    closed.push(h.clone());
                }
                !thin
            });
            r
        })
        .collect();
    if !closed.is_empty() {
        out.retain(|r| {
            let p = r.outer.sample_point();
            let b = r.outer.bbox();
            !closed.iter().any(|h| {
                let hb = h.bbox();
                hb.contains(b.min) && hb.contains(b.max) && h.contains(p, tol)
            })
        });
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn hull_width_of_a_rectangle_and_a_sliver() {
        let r = [
            Point::new(0.0, 0.0),
            Point::new(3.0, 0.0),
            Point::new(3.0, 1.0),
            Point::new(0.0, 1.0),
            Point::new(1.5, 0.5),
        ];
        assert!((hull_width(&r) - 1.0).abs() < 1e-12);
        // A wedge 0.02 wide at its mouth, tilted.
        let (c, s) = (0.6f64.cos(), 0.6f64.sin());
        let w: Vec<Point> = [(0.0, 0.0), (1.0, 0.0), (1.0, 0.02)]
            .iter()
            .map(|&(x, y)| Point::new(c * x - s * y, s * x + c * y))
            .collect();
        let hw = hull_width(&w);
        assert!(hw < 0.02 && hw > 0.019, "{hw}");
    }
}
