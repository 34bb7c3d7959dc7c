//! Named test shapes (analytic and free-form), shared by the tests and the benchmark.
//!
//! Every fixture returns regions in the [`Region`] convention (outer counter-clockwise, holes
//! clockwise). Free-form fixtures are made of cubic Bezier pieces only.

use crate::geom2d::{Arc, Contour, Cubic, Point, Region, Segment};
use std::f64::consts::{FRAC_PI_2, PI, TAU};

fn p(x: f64, y: f64) -> Point {
    Point::new(x, y)
}

/// Closed polygon through `pts` (in order).
pub fn polygon(pts: &[Point]) -> Contour {
    let n = pts.len();
    Contour::new(
        (0..n)
            .map(|i| Segment::line(pts[i], pts[(i + 1) % n]))
            .collect(),
    )
}

/// Circle as one full arc, counter-clockwise, starting at angle `start`.
pub fn circle(cx: f64, cy: f64, r: f64, start: f64) -> Contour {
    Contour::new(vec![Segment::Arc(Arc::circle(p(cx, cy), r, start, true))])
}

/// Axis-aligned rectangle, counter-clockwise.
pub fn rect(x0: f64, y0: f64, w: f64, h: f64) -> Contour {
    polygon(&[p(x0, y0), p(x0 + w, y0), p(x0 + w, y0 + h), p(x0, y0 + h)])
}

/// Rectangle with corner radius `r` (lines and quarter arcs), counter-clockwise.
pub fn rounded_rect(x0: f64, y0: f64, w: f64, h: f64, r: f64) -> Contour {
    let (x1, y1) = (x0 + w, y0 + h);
    let s = vec![
        Segment::line(p(x0 + r, y0), p(x1 - r, y0)),
        Segment::Arc(Arc::new(p(x1 - r, y0 + r), r, -FRAC_PI_2, FRAC_PI_2)),
        Segment::line(p(x1, y0 + r), p(x1, y1 - r)),
        Segment::Arc(Arc::new(p(x1 - r, y1 - r), r, 0.0, FRAC_PI_2)),
        Segment::line(p(x1 - r, y1), p(x0 + r, y1)),
        Segment::Arc(Arc::new(p(x0 + r, y1 - r), r, FRAC_PI_2, FRAC_PI_2)),
        Segment::line(p(x0, y1 - r), p(x0, y0 + r)),
        Segment::Arc(Arc::new(p(x0 + r, y0 + r), r, PI, FRAC_PI_2)),
    ];
    Contour::new(s)
}

/// Slot (stadium): two half circles of radius `r` joined by lines, centres `len` apart.
pub fn slot(cx: f64, cy: f64, len: f64, r: f64) -> Contour {
    let (a, b) = (p(cx - len / 2.0, cy), p(cx + len / 2.0, cy));
    Contour::new(vec![
        Segment::line(p(a.x, cy - r), p(b.x, cy - r)),
        Segment::Arc(Arc::new(b, r, -FRAC_PI_2, PI)),
        Segment::line(p(b.x, cy + r), p(a.x, cy + r)),
        Segment::Arc(Arc::new(a, r, FRAC_PI_2, PI)),
    ])
}

/// Disc of radius `r`.
pub fn disc(r: f64) -> Vec<Region> {
    vec![Region {
        outer: circle(0.0, 0.0, r, 0.3),
        holes: vec![],
    }]
}

/// Washer: disc with a concentric hole.
pub fn washer(r_out: f64, r_in: f64) -> Vec<Region> {
    vec![Region {
        outer: circle(0.0, 0.0, r_out, 0.0),
        holes: vec![circle(0.0, 0.0, r_in, 1.0).reversed()],
    }]
}

/// Plate `w` x `h` with an `nx` x `ny` grid of round holes of radius `r`.
pub fn plate_with_holes(w: f64, h: f64, nx: usize, ny: usize, r: f64) -> Vec<Region> {
    let mut holes = Vec::new();
    for i in 0..nx {
        for j in 0..ny {
            let cx = w * (i as f64 + 0.5) / nx as f64;
            let cy = h * (j as f64 + 0.5) / ny as f64;
            holes.push(circle(cx, cy, r, 0.0).reversed());
        }
    }
    vec![Region {
        outer: rounded_rect(0.0, 0.0, w, h, 3.0),
        holes,
    }]
}

/// Comb: a spine `len` long, 3 mm deep, with `n` teeth `tooth_w` wide and 10 mm long.
pub fn comb(n: usize, len: f64, tooth_w: f64) -> Vec<Region> {
    let mut pts = vec![p(0.0, 0.0), p(len, 0.0), p(len, 3.0)];
    let pitch = len / n as f64;
    for i in (0..n).rev() {
        let x0 = pitch * i as f64 + (pitch - tooth_w) / 2.0;
        let x1 = x0 + tooth_w;
        pts.push(p(x1, 3.0));
        pts.push(p(x1, 13.0));
        pts.push(p(x0, 13.0));
        pts.push(p(x0, 3.0));
    }
    pts.push(p(0.0, 3.0));
    vec![Region {
        outer: polygon(&pts),
        holes: vec![],
    }]
}

/// Ellipse with semi-axes `a`, `b` made of four cubic quarters.
pub fn ellipse_cubics(a: f64, b: f64) -> Vec<Region> {
    let k = 4.0 / 3.0 * (2f64.sqrt() - 1.0);
    let q = |sx: f64, sy: f64, swap: bool| {
        // Quarter from the x axis to the y axis, mirrored by sx, sy.
        let c = Cubic::new(
            p(a * sx, 0.0),
            p(a * sx, k * b * sy),
            p(k * a * sx, b * sy),
            p(0.0, b * sy),
        );
        if swap { c.reversed() } else { c }
    };
    let segs = vec![
        Segment::Cubic(q(1.0, 1.0, false)),
        Segment::Cubic(q(-1.0, 1.0, true)),
        Segment::Cubic(q(-1.0, -1.0, false)),
        Segment::Cubic(q(1.0, -1.0, true)),
    ];
    vec![Region {
        outer: Contour::new(segs),
        holes: vec![],
    }]
}

/// Closed uniform cubic B-spline through a wobbly circle of `n` control points (radius `r`),
/// decomposed into its Bezier pieces.
pub fn bspline_blob(n: usize, r: f64) -> Contour {
    let d: Vec<Point> = (0..n)
        .map(|i| {
            let a = TAU * i as f64 / n as f64;
            let rr = r * (1.0 + 0.25 * (3.0 * a).sin() + 0.1 * (5.0 * a + 0.7).cos());
            p(rr * a.cos(), rr * a.sin())
        })
        .collect();
    let at = |i: usize| d[i % n].to_vec2();
    let segs = (0..n)
        .map(|i| {
            let (dm, d0, d1, d2) = (at(i + n - 1), at(i), at(i + 1), at(i + 2));
            Segment::Cubic(Cubic::new(
                ((dm + d0 * 4.0 + d1) / 6.0).to_point(),
                ((d0 * 2.0 + d1) / 3.0).to_point(),
                ((d0 + d1 * 2.0) / 3.0).to_point(),
                ((d0 + d1 * 4.0 + d2) / 6.0).to_point(),
            ))
        })
        .collect();
    Contour::new(segs)
}

/// A B-spline blob with a round hole and a free-form hole.
pub fn blob_with_holes() -> Vec<Region> {
    let mut inner = bspline_blob(7, 4.0);
    for s in inner.segments.iter_mut() {
        *s = s.translated(kurbo::Vec2::new(6.0, 0.0));
    }
    vec![Region {
        outer: bspline_blob(9, 20.0),
        holes: vec![circle(-8.0, 0.0, 4.0, 0.0).reversed(), inner.reversed()],
    }]
}

/// Many small islands: an `n` x `n` grid of discs and squares.
pub fn islands(n: usize) -> Vec<Region> {
    let mut v = Vec::new();
    for i in 0..n {
        for j in 0..n {
            let (x, y) = (i as f64 * 8.0, j as f64 * 8.0);
            let outer = if (i + j) % 2 == 0 {
                circle(x, y, 3.0, 0.0)
            } else {
                rect(x - 3.0, y - 3.0, 6.0, 6.0)
            };
            v.push(Region {
                outer,
                holes: vec![],
            });
        }
    }
    v
}

/// Two nearly touching islands (gap `gap` mm) and a hole nearly touching its outer.
pub fn near_touching(gap: f64) -> Vec<Region> {
    vec![
        Region {
            outer: rect(0.0, 0.0, 10.0, 10.0),
            holes: vec![circle(5.0, 5.0, 5.0 - gap, 0.0).reversed()],
        },
        Region {
            outer: circle(15.0 + gap, 5.0, 5.0, 0.0),
            holes: vec![],
        },
    ]
}

/// Region with its contours reversed (then re-oriented by the planner) and every contour's
/// start segment rotated by `k`: the same shape described differently.
pub fn rotated_and_reversed(regions: &[Region], k: usize, reverse: bool) -> Vec<Region> {
    regions
        .iter()
        .map(|r| {
            let f = |c: &Contour| {
                let mut c = if reverse { c.reversed() } else { c.clone() };
                c.rotate_start(k);
                c
            };
            Region {
                outer: f(&r.outer),
                holes: r.holes.iter().map(f).collect(),
            }
        })
        .collect()
}
