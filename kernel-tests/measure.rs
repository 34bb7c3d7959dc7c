//! Distances between curves made of segments: a grid index for nearest-segment queries and a
//! sampled, locally refined, one-sided Hausdorff distance.

use nurbslice::geom2d::{BBox, Point, Segment};
use std::collections::HashMap;

/// Segments with a uniform grid over their bounding boxes.
pub struct Index {
    pub segs: Vec<Segment>,
    boxes: Vec<BBox>,
    cell: f64,
    origin: Point,
    grid: HashMap<(i64, i64), Vec<usize>>,
    /// Segments spanning too many cells: checked on every query.
    big: Vec<usize>,
    span: (i64, i64),
}

fn bbox_dist(b: &BBox, p: Point) -> f64 {
    let dx = (b.min.x - p.x).max(p.x - b.max.x).max(0.0);
    let dy = (b.min.y - p.y).max(p.y - b.max.y).max(0.0);
    dx.hypot(dy)
}

impl Index {
    pub fn new(segs: Vec<Segment>) -> Index {
        let boxes: Vec<BBox> = segs.iter().map(|s| s.bbox()).collect();
        let all = boxes.iter().fold(BBox::EMPTY, |a, b| a.union(b));
        let size = all.width().max(all.height()).max(1e-6);
        let n = segs.len().max(1) as f64;
        let cell = (size / n.sqrt()).max(size / 4096.0).max(1e-6);
        let origin = all.min;
        let mut grid: HashMap<(i64, i64), Vec<usize>> = HashMap::new();
        let mut big = Vec::new();
        for (i, b) in boxes.iter().enumerate() {
            let (x0, y0) = (
                ((b.min.x - origin.x) / cell).floor() as i64,
                ((b.min.y - origin.y) / cell).floor() as i64,
            );
            let (x1, y1) = (
                ((b.max.x - origin.x) / cell).floor() as i64,
                ((b.max.y - origin.y) / cell).floor() as i64,
            );
            if (x1 - x0 + 1) * (y1 - y0 + 1) > 64 {
                big.push(i);
                continue;
            }
            for x in x0..=x1 {
                for y in y0..=y1 {
                    grid.entry((x, y)).or_default().push(i);
                }
            }
        }
        let span = (
            ((all.width()) / cell).ceil() as i64 + 1,
            ((all.height()) / cell).ceil() as i64 + 1,
        );
        Index {
            segs,
            boxes,
            cell,
            origin,
            grid,
            big,
            span,
        }
    }

    /// (segment index, parameter, distance) of the point nearest to `p`.
    pub fn nearest(&self, p: Point) -> (usize, f64, f64) {
        let mut best = (usize::MAX, 0.0, f64::INFINITY);
        let visit = |i: usize, best: &mut (usize, f64, f64)| {
            if bbox_dist(&self.boxes[i], p) < best.2 {
                let (t, d) = self.segs[i].nearest(p);
                if d < best.2 {
                    *best = (i, t, d);
                }
            }
        };
        for &i in &self.big {
            visit(i, &mut best);
        }
        let cx = ((p.x - self.origin.x) / self.cell).floor() as i64;
        let cy = ((p.y - self.origin.y) / self.cell).floor() as i64;
        // Rings of cells around the query cell, clamped to the grid; ring r holds nothing nearer
        // than (r - 1) cells. Rings before the grid starts are skipped.
        let (sx, sy) = self.span;
        let r0 = 0.max(-cx).max(cx - sx).max(-cy).max(cy - sy);
        let rmax = cx
            .abs()
            .max((cx - sx).abs())
            .max(cy.abs())
            .max((cy - sy).abs())
            + 1;
        let cell = |x: i64, y: i64, best: &mut (usize, f64, f64)| {
            if let Some(v) = self.grid.get(&(x, y)) {
                for &i in v {
                    visit(i, best);
                }
            }
        };
        for r in r0..=rmax {
            if (r - 1) as f64 * self.cell > best.2 {
                break;
            }
            if r == 0 {
                cell(cx, cy, &mut best);
                continue;
            }
            let (x0, x1) = ((cx - r).max(-1), (cx + r).min(sx + 1));
            for x in x0..=x1 {
                cell(x, cy - r, &mut best);
                cell(x, cy + r, &mut best);
            }
            let (y0, y1) = ((cy - r + 1).max(-1), (cy + r - 1).min(sy + 1));
            for y in y0..=y1 {
                cell(cx - r, y, &mut best);
                cell(cx + r, y, &mut best);
            }
        }
        best
    }
}

/// Largest distance from points of `from` to the curve indexed by `to`, less `slack(point)`, with
/// the point where it is reached. Each segment is sampled at about `spacing` (at least 8 steps) and every local
/// maximum above `refine_above` is refined by golden-section search between its neighbours.
pub fn one_sided(
    from: &[Segment],
    to: &Index,
    spacing: f64,
    refine_above: f64,
    slack: &dyn Fn(Point) -> f64,
) -> (f64, Point) {
    let mut worst = (0.0f64, Point::ORIGIN);
    for s in from {
        let n = ((s.length() / spacing).ceil() as usize).clamp(8, 20_000);
        let ts: Vec<f64> = (0..=n).map(|i| i as f64 / n as f64).collect();
        let d_at = |t: f64| {
            let p = s.eval(t);
            to.nearest(p).2 - slack(p)
        };
        let ds: Vec<f64> = ts.iter().map(|&t| d_at(t)).collect();
        for i in 0..=n {
            let d = ds[i];
            if d > worst.0 {
                worst = (d, s.eval(ts[i]));
            }
            let left = if i > 0 { ds[i - 1] } else { f64::NEG_INFINITY };
            let right = if i < n { ds[i + 1] } else { f64::NEG_INFINITY };
            if d > refine_above && d >= left && d >= right {
                let (a, b) = (ts[i.saturating_sub(1)], ts[(i + 1).min(n)]);
                let (d, t) = golden_max(d_at, a, b);
                if d > worst.0 {
                    worst = (d, s.eval(t));
                }
            }
        }
    }
    worst
}

/// Same as [`one_sided`] for points given directly (a reference polyline's vertices and chord
/// midpoints).
pub fn points_to(points: &[Point], to: &Index, slack: &dyn Fn(Point) -> f64) -> (f64, Point) {
    let mut worst = (0.0f64, Point::ORIGIN);
    for &p in points {
        let d = to.nearest(p).2 - slack(p);
        if d > worst.0 {
            worst = (d, p);
        }
    }
    worst
}

fn golden_max(f: impl Fn(f64) -> f64, mut a: f64, mut b: f64) -> (f64, f64) {
    let g = 0.618_033_988_749_895;
    let mut c = b - g * (b - a);
    let mut d = a + g * (b - a);
    let (mut fc, mut fd) = (f(c), f(d));
    for _ in 0..40 {
        if fc > fd {
            b = d;
            d = c;
            fd = fc;
            c = b - g * (b - a);
            fc = f(c);
        } else {
            a = c;
            c = d;
            fc = fd;
            d = a + g * (b - a);
            fd = f(d);
        }
        if b - a < 1e-12 {
            break;
        }
    }
    if fc > fd { (fc, c) } else { (fd, d) }
}
