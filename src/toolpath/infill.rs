//! Rectilinear fill of an area, clipped exactly, with neighbouring lines joined along the
//! boundary (zig-zag) where that saves a travel.
//!
//! Lines come from [`hatch::scan`]; a `keep` mask (1D intervals per line, e.g. "where this
//! layer is solid") cuts them further. Line ends on the area's boundary are *ports*; every
//! crossing of the boundary by a hatch line is an *event* on its contour. Two ports that follow
//! each other along a contour, with no event between them, on neighbouring lines, can be joined
//! by the boundary stretch between them: it crosses no hatch line, so it stays in the band
//! between the two lines. Joins are taken greedily, shortest first, never closing a cycle; the
//! joined chains become single paths whose connectors are exact pieces of the boundary.

use super::hatch::{self, Crossing, Frame};
use crate::geom2d::{Contour, Point, Segment};

/// One fill line piece: a part of an inside interval of a hatch line.
struct Piece {
    a: Point,
    b: Point,
}

/// A boundary event: (segment + t along the contour, line, crossing, segment, t).
type Event = (f64, i64, usize, u32, f64);

/// Parameters of one fill.
pub(crate) struct FillSpec {
    pub angle: f64,
    pub spacing: f64,
    /// Pieces shorter than this are dropped (mm).
    pub min_len: f64,
    /// Longest boundary connector (mm).
    pub max_connect: f64,
}

/// Open paths filling `area` (closed contours, material on the left) with lines at `spec`,
/// restricted to `keep(j)` on line j (sorted disjoint x intervals in the rotated frame).
pub(crate) fn fill(
    area: &[Contour],
    spec: &FillSpec,
    keep: &dyn Fn(i64) -> Option<Vec<(f64, f64)>>,
) -> Vec<Vec<Segment>> {
    let frame = Frame {
        angle: spec.angle,
        spacing: spec.spacing,
        phase: 0.5 * spec.spacing,
    };
    let rot = hatch::rotate_in(area, spec.angle);
    let Some((j0, j1)) = frame.line_range(&rot) else {
        return Vec::new();
    };
    let lines = hatch::scan(&rot, &frame, j0, j1);
    let model_pt = |c: &Crossing| area[c.contour as usize].segments[c.seg as usize].eval(c.t);
    // Pieces.
    let mut pieces: Vec<Piece> = Vec::new();
    // port[(line, crossing)] = (piece, end)
    let mut port: std::collections::HashMap<(i64, usize), (usize, usize)> = Default::default();
    for (li, line) in lines.iter().enumerate() {
        let j = j0 + li as i64;
        let y = frame.y_of(j);
        let mask = keep(j);
        for (ea, eb) in hatch::intervals(line) {
            let (xa, xb) = (line[ea].x, line[eb].x);
            let parts = match &mask {
                None => vec![(xa, xb)],
                Some(m) => hatch::intersect(&[(xa, xb)], m),
            };
            for (x0, x1) in parts {
                if x1 - x0 < spec.min_len {
                    continue;
                }
                let e0 = (x0 == xa).then_some(ea);
                let e1 = (x1 == xb).then_some(eb);
                let a = e0
                    .map(|e| model_pt(&line[e]))
                    .unwrap_or_else(|| frame.to_model(x0, y));
                let b = e1
                    .map(|e| model_pt(&line[e]))
                    .unwrap_or_else(|| frame.to_model(x1, y));
                let id = pieces.len();
                if let Some(e) = e0 {
                    port.insert((j, e), (id, 0));
                }
                if let Some(e) = e1 {
                    port.insert((j, e), (id, 1));
                }
                pieces.push(Piece { a, b });
            }
        }
    }
    if pieces.is_empty() {
        return Vec::new();
    }
    // Boundary events per contour: (segment + t, line, crossing).
    let mut events: Vec<Vec<Event>> = vec![Vec::new(); area.len()];
    for (li, line) in lines.iter().enumerate() {
        for (k, c) in line.iter().enumerate() {
            events[c.contour as usize].push((c.seg as f64 + c.t, j0 + li as i64, k, c.seg, c.t));
        }
    }
    // Candidate connectors.
    struct Cand {
        len: f64,
        from: (usize, usize),
        to: (usize, usize),
        contour: usize,
        a: (u32, f64),
        b: (u32, f64),
    }
    let mut cands: Vec<Cand> = Vec::new();
    for (ci, ev) in events.iter_mut().enumerate() {
        ev.sort_by(|a, b| a.0.total_cmp(&b.0));
        let n = ev.len();
        if n < 2 {
            continue;
        }
        for k in 0..n {
            let e1 = ev[k];
            let e2 = ev[(k + 1) % n];
            if (e1.1 - e2.1).abs() != 1 {
                continue;
            }
            let (Some(&p1), Some(&p2)) = (port.get(&(e1.1, e1.2)), port.get(&(e2.1, e2.2))) else {
                continue;
            };
            let len = stretch_len(&area[ci], (e1.3, e1.4), (e2.3, e2.4), spec.max_connect);
            if len <= spec.max_connect {
                cands.push(Cand {
                    len,
                    from: p1,
                    to: p2,
                    contour: ci,
                    a: (e1.3, e1.4),
                    b: (e2.3, e2.4),
                });
            }
        }
    }
    cands.sort_by(|a, b| a.len.total_cmp(&b.len));
    // Greedy joins.
    let np = pieces.len();
    let mut link: Vec<[Option<(usize, usize, usize)>; 2]> = vec![[None, None]; np];
    let mut uf: Vec<usize> = (0..np).collect();
    fn find(uf: &mut [usize], mut i: usize) -> usize {
        while uf[i] != i {
            uf[i] = uf[uf[i]];
            i = uf[i];
        }
        i
    }
    for (ci, c) in cands.iter().enumerate() {
        let ((pa, ea), (pb, eb)) = (c.from, c.to);
        if link[pa][ea].is_some() || link[pb][eb].is_some() {
            continue;
        }
        let (ra, rb) = (find(&mut uf, pa), find(&mut uf, pb));
        if ra == rb {
            continue;
        }
        uf[ra] = rb;
        link[pa][ea] = Some((pb, eb, ci));
        link[pb][eb] = Some((pa, ea, ci));
    }
    // Walk chains from pieces with a free end.
    let mut used = vec![false; np];
    let mut out = Vec::new();
    for start in 0..np {
        if used[start] {
            continue;
        }
        let free_end = if link[start][0].is_none() {
            0
        } else if link[start][1].is_none() {
            1
        } else {
            continue; // inside a chain; reached from its end
        };
        let mut path = Vec::new();
        let (mut p, mut enter) = (start, free_end);
        loop {
            used[p] = true;
            let pc = &pieces[p];
            let (from, to) = if enter == 0 {
                (pc.a, pc.b)
            } else {
                (pc.b, pc.a)
            };
            path.push(Segment::line(from, to));
            let exit = 1 - enter;
            match link[p][exit] {
                Some((q, qe, ci)) if !used[q] => {
                    let c = &cands[ci];
                    // Connector from this piece's exit end to q's entry end.
                    let forward = c.from == (p, exit);
                    let mut conn = stretch(&area[c.contour], c.a, c.b);
                    if !forward {
                        conn.reverse();
                        for s in conn.iter_mut() {
                            *s = s.reversed();
                        }
                    }
                    path.extend(conn);
                    p = q;
                    enter = qe;
                }
                _ => break,
            }
        }
        out.push(path);
    }
    out
}

/// Length of the contour stretch from (seg, t) forward to (seg, t), stopping early past `cap`.
fn stretch_len(c: &Contour, a: (u32, f64), b: (u32, f64), cap: f64) -> f64 {
    let n = c.segments.len();
    let (sa, ta) = (a.0 as usize, a.1);
    let (sb, tb) = (b.0 as usize, b.1);
    if sa == sb && tb >= ta {
        return piece_len(&c.segments[sa], ta, tb);
    }
    let mut len = piece_len(&c.segments[sa], ta, 1.0);
    let mut i = (sa + 1) % n;
    let mut guard = 0;
    while i != sb {
        len += c.segments[i].length();
        if len > cap || guard > n {
            return f64::INFINITY;
        }
        i = (i + 1) % n;
        guard += 1;
    }
    len + piece_len(&c.segments[sb], 0.0, tb)
}

fn piece_len(s: &Segment, t0: f64, t1: f64) -> f64 {
    if t1 - t0 <= 0.0 {
        return 0.0;
    }
    match s {
        Segment::Cubic(c) => c.arclen_range(t0, t1, 1e-9),
        _ => s.length() * (t1 - t0),
    }
}

/// The contour stretch from (seg, t) forward to (seg, t) as segments.
fn stretch(c: &Contour, a: (u32, f64), b: (u32, f64)) -> Vec<Segment> {
    let n = c.segments.len();
    let (sa, ta) = (a.0 as usize, a.1);
    let (sb, tb) = (b.0 as usize, b.1);
    let mut out = Vec::new();
    let mut push = |s: Segment| {
        if s.length() > 1e-9 {
            out.push(s);
        }
    };
    if sa == sb && tb >= ta {
        push(c.segments[sa].subsegment(ta, tb));
        return out;
    }
    push(c.segments[sa].subsegment(ta, 1.0));
    let mut i = (sa + 1) % n;
    while i != sb {
        push(c.segments[i]);
        i = (i + 1) % n;
    }
    push(c.segments[sb].subsegment(0.0, tb));
    out
}
