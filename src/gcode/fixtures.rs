//! Synthetic jobs from exact shapes, for tests and benchmarks: prisms whose every section is the
//! same region, with walls planned by hand (exact offsets) and a few infill lines.
//!
//! - [`cylinder`]: concentric full-circle walls (one arc per loop);
//! - [`boxed`]: rectangular walls of lines;
//! - [`plate_with_hole`]: a rectangle with a round hole (a clockwise arc wall);
//! - [`spline`]: walls that are the Bezier pieces of a closed uniform cubic B-spline (a
//!   three-lobed loop whose pieces have parameter-speed ratio under 1.04, so none is split);
//! - [`ellipse_spline`]: a B-spline ellipse whose pieces vary up to 1.3x in speed (split).
//!
//! Each [`Fixture`] carries the exact model section (`regions`): for the B-spline loops the model
//! contour is the wall's outward offset by w/2, as a polyline within 0.01 um of it.

use crate::geom2d::{Arc, Contour, Cubic, Point, Region, Segment, Vec2};
use crate::toolpath::{LayerPaths, Path, Role};
use std::f64::consts::TAU;

/// Line width, layer height and the number of layers every fixture uses.
pub const WIDTH: f64 = 0.45;
pub const HEIGHT: f64 = 0.15;

#[derive(Clone, Debug)]
pub struct Fixture {
    pub name: &'static str,
    pub layers: Vec<LayerPaths>,
    /// The model section at every height within `0..=top` (model coordinates).
    pub regions: Vec<Region>,
    pub top: f64,
    /// Wall loops per layer.
    pub loops_per_layer: usize,
}

impl Fixture {
    /// The exact section at model height z (empty outside the prism).
    pub fn section(&self, z: f64) -> Vec<Region> {
        if (0.0..=self.top).contains(&z) {
            self.regions.clone()
        } else {
            Vec::new()
        }
    }
}

fn path(role: Role, segments: Vec<Segment>) -> Path {
    Path {
        role,
        width: WIDTH,
        speed: 0.0,
        segments,
        closed: role != Role::SparseInfill,
        retract: false,
    }
}

fn layers(n: usize, paths: Vec<Path>) -> Vec<LayerPaths> {
    (0..n)
        .map(|i| LayerPaths {
            index: i,
            z: (i + 1) as f64 * HEIGHT,
            height: HEIGHT,
            paths: paths.clone(),
        })
        .collect()
}

/// Horizontal infill lines across a disc of radius `r` at centre `c`, `spacing` apart.
fn disc_infill(c: Point, r: f64, spacing: f64) -> Vec<Path> {
    let mut out = Vec::new();
    let mut y = -r + spacing / 2.0;
    let mut flip = false;
    while y < r {
        let x = (r * r - y * y).sqrt();
        let (a, b) = (Point::new(c.x - x, c.y + y), Point::new(c.x + x, c.y + y));
        let (a, b) = if flip { (b, a) } else { (a, b) };
        out.push(path(Role::SparseInfill, vec![Segment::line(a, b)]));
        flip = !flip;
        y += spacing;
    }
    out
}

fn rect(x0: f64, y0: f64, x1: f64, y1: f64, ccw: bool) -> Vec<Segment> {
    let p = [
        Point::new(x0, y0),
        Point::new(x1, y0),
        Point::new(x1, y1),
        Point::new(x0, y1),
    ];
    let mut s: Vec<Segment> = (0..4)
        .map(|i| Segment::line(p[i], p[(i + 1) % 4]))
        .collect();
    if !ccw {
        s = s.iter().rev().map(|x| x.reversed()).collect();
    }
    s
}

/// A cylinder of radius `r`, `n` layers, two walls.
pub fn cylinder(r: f64, n: usize) -> Fixture {
    let c = Point::new(0.0, 0.0);
    let mut paths = vec![
        path(
            Role::OuterWall,
            vec![Segment::Arc(Arc::circle(c, r - WIDTH / 2.0, 0.0, true))],
        ),
        path(
            Role::InnerWall,
            vec![Segment::Arc(Arc::circle(c, r - 1.5 * WIDTH, 0.0, true))],
        ),
    ];
    paths.extend(disc_infill(c, r - 2.0 * WIDTH, 2.0));
    Fixture {
        name: "cylinder",
        layers: layers(n, paths),
        regions: vec![Region {
            outer: Contour::new(vec![Segment::Arc(Arc::circle(c, r, 0.0, true))]),
            holes: vec![],
        }],
        top: n as f64 * HEIGHT,
        loops_per_layer: 2,
    }
}

/// A `w` x `h` box centred on the origin, `n` layers, two walls.
pub fn boxed(w: f64, h: f64, n: usize) -> Fixture {
    let (x0, y0, x1, y1) = (-w / 2.0, -h / 2.0, w / 2.0, h / 2.0);
    let mut paths = Vec::new();
    for (k, role) in [(0.5, Role::OuterWall), (1.5, Role::InnerWall)] {
        let o = k * WIDTH;
        paths.push(path(role, rect(x0 + o, y0 + o, x1 - o, y1 - o, true)));
    }
    let i = 2.0 * WIDTH;
    let mut y = y0 + i + 1.0;
    let mut flip = false;
    while y < y1 - i {
        let (a, b) = (Point::new(x0 + i, y), Point::new(x1 - i, y));
        let (a, b) = if flip { (b, a) } else { (a, b) };
        paths.push(path(Role::SparseInfill, vec![Segment::line(a, b)]));
        flip = !flip;
        y += 2.0;
    }
    Fixture {
        name: "box",
        layers: layers(n, paths),
        regions: vec![Region {
            outer: Contour::new(rect(x0, y0, x1, y1, true)),
            holes: vec![],
        }],
        top: n as f64 * HEIGHT,
        loops_per_layer: 2,
    }
}

/// A 30 x 20 plate with a hole of radius 5 in the middle, `n` layers, one wall per contour.
pub fn plate_with_hole(n: usize) -> Fixture {
    let (x0, y0, x1, y1) = (-15.0, -10.0, 15.0, 10.0);
    let c = Point::new(0.0, 0.0);
    let rh = 5.0;
    let o = WIDTH / 2.0;
    let mut paths = vec![
        path(Role::OuterWall, rect(x0 + o, y0 + o, x1 - o, y1 - o, true)),
        path(
            Role::OuterWall,
            vec![Segment::Arc(Arc::circle(c, rh + o, 0.0, false))],
        ),
    ];
    for y in [-8.0, -7.0, 7.0, 8.0] {
        paths.push(path(
            Role::SolidSkin,
            vec![Segment::line(
                Point::new(x0 + WIDTH, y),
                Point::new(x1 - WIDTH, y),
            )],
        ));
    }
    Fixture {
        name: "plate_with_hole",
        layers: layers(n, paths),
        regions: vec![Region {
            outer: Contour::new(rect(x0, y0, x1, y1, true)),
            holes: vec![Contour::new(vec![Segment::Arc(Arc::circle(
                c, rh, 0.0, false,
            ))])],
        }],
        top: n as f64 * HEIGHT,
        loops_per_layer: 2,
    }
}

/// Bezier pieces of the closed uniform cubic B-spline with de Boor points `d` (piece i spans
/// the knot interval between d_i and d_(i+1)).
pub fn uniform_bspline_pieces(d: &[Point]) -> Vec<Cubic> {
    let n = d.len();
    let v = |i: usize| d[i % n].to_vec2();
    (0..n)
        .map(|i| {
            let (a, b, c, e) = (v(i + n - 1), v(i), v(i + 1), v(i + 2));
            Cubic::new(
                ((a + b * 4.0 + c) / 6.0).to_point(),
                ((b * 2.0 + c) / 3.0).to_point(),
                ((b + c * 2.0) / 3.0).to_point(),
                ((b + c * 4.0 + e) / 6.0).to_point(),
            )
        })
        .collect()
}

/// The outward offset of a counter-clockwise loop of cubics by `dist`, as a polyline with
/// `per_piece` chords per cubic.
pub fn offset_polyline(pieces: &[Cubic], dist: f64, per_piece: usize) -> Contour {
    let mut pts = Vec::new();
    for c in pieces {
        for k in 0..per_piece {
            let t = k as f64 / per_piece as f64;
            let tan = c.deriv(t).normalize();
            let n = Vec2::new(tan.y, -tan.x);
            pts.push(c.eval(t) + n * dist);
        }
    }
    let m = pts.len();
    Contour::new(
        (0..m)
            .map(|i| Segment::line(pts[i], pts[(i + 1) % m]))
            .collect(),
    )
}

fn spline_fixture(name: &'static str, d: Vec<Point>, n: usize, infill_r: f64) -> Fixture {
    let outer = uniform_bspline_pieces(&d);
    // Inner wall: the loop shrunk towards the centre (not an exact offset; only outer walls are
    // checked against the model).
    let mean = d.iter().map(|p| p.to_vec2().hypot()).sum::<f64>() / d.len() as f64;
    let k = 1.0 - WIDTH / mean;
    let inner_d: Vec<Point> = d.iter().map(|p| (p.to_vec2() * k).to_point()).collect();
    let inner = uniform_bspline_pieces(&inner_d);
    let mut paths = vec![
        path(
            Role::OuterWall,
            outer.iter().copied().map(Segment::Cubic).collect(),
        ),
        path(
            Role::InnerWall,
            inner.iter().copied().map(Segment::Cubic).collect(),
        ),
    ];
    paths.extend(disc_infill(Point::ORIGIN, infill_r, 2.0));
    Fixture {
        name,
        layers: layers(n, paths),
        regions: vec![Region {
            outer: offset_polyline(&outer, WIDTH / 2.0, 600),
            holes: vec![],
        }],
        top: n as f64 * HEIGHT,
        loops_per_layer: 2,
    }
}

/// De Boor points of the three-lobed loop: radius 10 + sin(3 theta) at 12 angles.
pub fn lobed_points() -> Vec<Point> {
    (0..12)
        .map(|i| {
            let a = TAU * i as f64 / 12.0;
            let r = 10.0 + (3.0 * a).sin();
            Point::new(r * a.cos(), r * a.sin())
        })
        .collect()
}

/// Walls that are exact B-spline pieces, each with a speed ratio under 1.04.
pub fn spline(n: usize) -> Fixture {
    spline_fixture("spline", lobed_points(), n, 6.0)
}

/// A B-spline ellipse (12 x 7 control polygon) whose pieces need splitting for G5.
pub fn ellipse_spline(n: usize) -> Fixture {
    let d = (0..12)
        .map(|i| {
            let a = TAU * i as f64 / 12.0;
            Point::new(12.0 * a.cos(), 7.0 * a.sin())
        })
        .collect();
    spline_fixture("ellipse_spline", d, n, 4.0)
}

/// Every fixture, 3 layers each.
pub fn all() -> Vec<Fixture> {
    vec![
        cylinder(10.0, 3),
        boxed(20.0, 14.0, 3),
        plate_with_hole(3),
        spline(3),
        ellipse_spline(3),
    ]
}
