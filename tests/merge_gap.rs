//! The merge gap (`merge_gap`, [`nurbslice::slice::material`]): parts whose boundaries face each
//! other across less than the gap print as one region; farther apart, or within one part,
//! nothing changes. Real geometry: rectangles, discs, a pin in a hole, and the two touching
//! parts of the Voron mini-stealthburner ADXL mount (solids #161 and #170).

use nurbslice::geom2d::{Arc, Contour, Point, Region, Segment};
use nurbslice::slice::{SliceOptions, Slicer, SolidSection, material};
use std::f64::consts::PI;
use std::path::Path;

const GAP: f64 = 0.049;
const TOL: f64 = 1e-3;

fn rect(x0: f64, y0: f64, x1: f64, y1: f64) -> Contour {
    let p = [
        Point::new(x0, y0),
        Point::new(x1, y0),
        Point::new(x1, y1),
        Point::new(x0, y1),
    ];
    Contour::new(
        (0..4)
            .map(|i| Segment::line(p[i], p[(i + 1) % 4]))
            .collect(),
    )
}

fn circle(c: Point, r: f64) -> Contour {
    Contour::new(vec![Segment::Arc(Arc::circle(c, r, 0.3, true))])
}

fn part(solid: u64, contours: Vec<Contour>) -> SolidSection {
    SolidSection {
        instance: 0,
        solid,
        contours,
    }
}

fn area(rs: &[Region]) -> f64 {
    rs.iter().map(|r| r.area()).sum()
}

fn loops(rs: &[Region]) -> usize {
    rs.iter().map(|r| 1 + r.holes.len()).sum()
}

#[test]
fn rectangles_10um_apart_merge_exactly() {
    let s = [
        part(1, vec![rect(0.0, 0.0, 1.0, 1.0)]),
        part(2, vec![rect(1.01, 0.0, 2.0, 1.0)]),
    ];
    let m = material(&s, TOL, GAP);
    assert_eq!(m.len(), 1, "{m:?}");
    assert_eq!(loops(&m), 1);
    // The two squares (1 and 0.99) and the 0.01 x 1 strip between them.
    assert!((area(&m) - 2.0).abs() < 1e-9, "{}", area(&m));
    assert!(
        m[0].outer
            .segments
            .iter()
            .all(|s| matches!(s, Segment::Line(_)))
    );
    let b = m[0].outer.bbox();
    assert!((b.min.x - 0.0).abs() < 1e-12 && (b.max.x - 2.0).abs() < 1e-12);
    assert!((b.min.y - 0.0).abs() < 1e-12 && (b.max.y - 1.0).abs() < 1e-12);
    // Merge off: the two squares as they are.
    let off = material(&s, TOL, 0.0);
    assert_eq!(off.len(), 2);
    assert!((area(&off) - 1.99).abs() < 1e-12);
}

#[test]
fn rectangles_0_2mm_apart_or_in_one_part_do_not_merge() {
    let s = [
        part(1, vec![rect(0.0, 0.0, 1.0, 1.0)]),
        part(2, vec![rect(1.2, 0.0, 2.2, 1.0)]),
    ];
    let m = material(&s, TOL, GAP);
    assert_eq!(m.len(), 2);
    assert!((area(&m) - 2.0).abs() < 1e-12);
    assert_eq!(m[0].outer, rect(0.0, 0.0, 1.0, 1.0));
    // 10 um apart but one solid (a slot in one part): its own geometry, untouched.
    let one = [
        part(1, vec![rect(0.0, 0.0, 1.0, 1.0), rect(1.01, 0.0, 2.0, 1.0)]),
        part(2, vec![rect(5.0, 0.0, 6.0, 1.0)]),
    ];
    let m = material(&one, TOL, GAP);
    assert_eq!(m.len(), 3);
    assert!((area(&m) - 2.99).abs() < 1e-12);
}

#[test]
fn rectangles_offset_merge_along_the_shared_stretch_only() {
    // B overlaps A's right side over y in [0.5, 1] only.
    let s = [
        part(1, vec![rect(0.0, 0.0, 1.0, 1.0)]),
        part(2, vec![rect(1.01, 0.5, 2.0, 1.5)]),
    ];
    let m = material(&s, TOL, GAP);
    assert_eq!(m.len(), 1);
    assert_eq!(loops(&m), 1);
    let extra = area(&m) - (1.0 + 0.99);
    // The strip 0.01 x 0.5, plus below B's corner the triangle where A's side still faces it
    // (direction within 60 degrees of A's normal): 0.01 x 0.01 tan 60 / 2.
    let expect = 0.005 + 0.5 * 0.01 * 0.01 * 3f64.sqrt();
    assert!((extra - expect).abs() < 1e-9, "{extra} vs {expect}");
}

/// The fill between two discs by the documented rule, computed independently: the stretch of
/// A's circle closer than `gap` to B and facing it, its nearest points on B, two connectors.
fn two_disc_fill(r: f64, d: f64, gap: f64) -> f64 {
    let cb = Point::new(2.0 * r + d, 0.0);
    let dist = |th: f64| (Point::new(r * th.cos(), r * th.sin()) - cb).hypot() - r;
    // d(theta) grows with |theta|: the stretch ends where it reaches gap.
    let (mut lo, mut hi) = (0.0, 1.0);
    for _ in 0..200 {
        let m = 0.5 * (lo + hi);
        if dist(m) < gap { lo = m } else { hi = m }
    }
    let th1 = lo;
    // Boundary: A's arc from -th1 to th1, connector, B's arc back, connector (shoelace on a
    // the chords, less the circular segments).
    let pa1 = Point::new(r * th1.cos(), r * th1.sin());
    let qb1 = cb + (pa1 - cb) * (r / (pa1 - cb).hypot());
    let phi1 = (qb1 - cb).y.atan2((qb1 - cb).x); // about pi - something
    // Quadrilateral pa0, pa1 (chord of A's arc), qb1, qb0 (chord of B's arc).
    let pa0 = Point::new(pa1.x, -pa1.y);
    let qb0 = Point::new(qb1.x, -qb1.y);
    let poly = [pa0, pa1, qb1, qb0];
    let mut a = 0.0;
    for i in 0..4 {
        let (p, q) = (poly[i], poly[(i + 1) % 4]);
        a += 0.5 * (p.x * q.y - p.y * q.x);
    }
    let seg = |half: f64| 0.5 * r * r * (2.0 * half - (2.0 * half).sin());
    // Both arcs bulge into the quadrilateral (each towards the other disc): the circular
    // segments between chord and arc are not gap.
    a.abs() - seg(th1) - seg(PI - phi1)
}

#[test]
fn discs_10um_apart_merge_with_exact_arcs() {
    let (r, d) = (1.0, 0.01);
    let s = [
        part(1, vec![circle(Point::new(0.0, 0.0), r)]),
        part(2, vec![circle(Point::new(2.0 * r + d, 0.0), r)]),
    ];
    let m = material(&s, TOL, GAP);
    assert_eq!(m.len(), 1);
    assert_eq!(loops(&m), 1);
    let fill = two_disc_fill(r, d, GAP);
    let got = area(&m) - 2.0 * PI * r * r;
    assert!((got - fill).abs() < 1e-9, "fill {got} vs {fill}");
    assert!(fill > 0.0 && fill < GAP * 2.0 * (GAP * r).sqrt() * 2.0);
    // Away from the bridge the circles are the circles: concentric arcs, exact radius.
    let arcs: Vec<&Arc> = m[0]
        .outer
        .segments
        .iter()
        .filter_map(|s| match s {
            Segment::Arc(a) => Some(a),
            _ => None,
        })
        .collect();
    assert!(arcs.iter().all(|a| a.radius == r));
    let lines = m[0].outer.segments.len() - arcs.len();
    assert_eq!(lines, 2, "two connectors");
    // 0.2 mm apart: two discs.
    let s = [
        part(1, vec![circle(Point::new(0.0, 0.0), r)]),
        part(2, vec![circle(Point::new(2.2, 0.0), r)]),
    ];
    let m = material(&s, TOL, GAP);
    assert_eq!(m.len(), 2);
    assert!((area(&m) - 2.0 * PI).abs() < 1e-9);
}

#[test]
fn pin_in_a_hole_with_10um_clearance_fills_the_hole() {
    let plate = |hole: f64| {
        part(
            1,
            vec![
                rect(-2.0, -2.0, 2.0, 2.0),
                circle(Point::new(0.0, 0.0), hole),
            ],
        )
    };
    let pin = part(2, vec![circle(Point::new(0.0, 0.0), 1.0)]);
    let m = material(&[plate(1.01), pin.clone()], TOL, GAP);
    assert_eq!(m.len(), 1, "{m:?}");
    assert_eq!(loops(&m), 1);
    assert!((area(&m) - 16.0).abs() < 1e-9, "{}", area(&m));
    // 0.2 mm clearance: plate with its hole, pin inside.
    let m = material(&[plate(1.2), pin], TOL, GAP);
    assert_eq!(m.len(), 2);
    assert_eq!(loops(&m), 3);
    assert!((area(&m) - (16.0 - PI * 1.44 + PI)).abs() < 1e-9);
}

#[test]
fn wedge_between_two_parts_is_closed() {
    // A chamfer drawn 4 degrees off: a hairline wedge hole between two touching parts.
    let a = Contour::new(vec![
        Segment::line(Point::new(0.0, 0.0), Point::new(4.0, 0.0)),
        Segment::line(Point::new(4.0, 0.0), Point::new(4.0, 2.0)),
        Segment::line(Point::new(4.0, 2.0), Point::new(0.0, 2.0)),
        Segment::line(Point::new(0.0, 2.0), Point::new(0.0, 0.0)),
    ]);
    // B sits on A's top edge, its lower-left corner cut by a 4 degree wedge from x = 1 to 1.5.
    let t = (4f64).to_radians().tan();
    let b = Contour::new(vec![
        Segment::line(Point::new(1.0, 2.0), Point::new(1.5, 2.0 + 0.5 * t)),
        Segment::line(Point::new(1.5, 2.0 + 0.5 * t), Point::new(1.5, 2.0)),
        Segment::line(Point::new(1.5, 2.0), Point::new(3.0, 2.0)),
        Segment::line(Point::new(3.0, 2.0), Point::new(3.0, 3.0)),
        Segment::line(Point::new(3.0, 3.0), Point::new(1.0, 3.0)),
        Segment::line(Point::new(1.0, 3.0), Point::new(1.0, 2.0)),
    ]);
    let s = [part(1, vec![a.clone()]), part(2, vec![b.clone()])];
    let open = material(&s, TOL, 0.0);
    assert_eq!(open.len(), 1);
    let wedge = 0.5 * 0.5 * 0.5 * t;
    let b_area = b.area();
    assert!((b_area - (2.0 - wedge)).abs() < 1e-12);
    let m = material(&s, TOL, GAP);
    assert_eq!(m.len(), 1);
    assert_eq!(loops(&m), 1, "{m:?}");
    assert!((area(&m) - 10.0).abs() < 1e-9, "{}", area(&m));
}

/// Layer planes as `slice` places them: 0.15 mm layers, the plane at mid-layer.
fn planes(zmin: f64, n: usize) -> Vec<f64> {
    let mut out = Vec::new();
    let mut bottom = 0.0f64;
    for _ in 0..n {
        out.push(zmin + bottom + 0.075);
        bottom += 0.15;
    }
    out
}

#[test]
fn minisb_mount_and_strain_relief_plate_print_as_one_region() {
    let m = nurbslice::step::load(Path::new(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/models/real/voron0_minisb_adxl_mount_ldo_asm.step"
    )))
    .unwrap();
    let sl = Slicer::new(&m);
    let (zmin, _) = sl.z_range();
    let zs = planes(zmin, 260);
    for (k, &z) in zs.iter().enumerate().take(260).skip(205) {
        let secs = sl.section(z, &SliceOptions { tolerance: TOL }).unwrap();
        let plain = material(&secs, TOL, 0.0);
        let merged = material(&secs, TOL, GAP);
        // Only slivers are added: at most 0.5 mm^2 per layer, never any material removed.
        let extra = area(&merged) - area(&plain);
        assert!((-1e-9..0.5).contains(&extra), "layer {k}: {extra}");
        // Every point of either part lies in the merged material.
        for s in &secs {
            for c in &s.contours {
                for seg in &c.segments {
                    let p = seg.eval(0.5);
                    let d = merged
                        .iter()
                        .flat_map(|r| r.contours())
                        .map(|c| c.distance(p))
                        .fold(f64::INFINITY, f64::min);
                    let inside = merged.iter().any(|r| r.contains(p, 1e-4));
                    assert!(
                        inside || d < 1e-6,
                        "layer {k}: {p:?} of solid {} lost",
                        s.solid
                    );
                }
            }
        }
        if (229..=238).contains(&k) {
            // The mount (#161) and the plate (#170) meet with a wedge up to 31 um wide: one
            // region holding both, and no hole narrower than the gap.
            let inside_of = |solid: u64| {
                let s = secs.iter().find(|s| s.solid == solid).unwrap();
                let c = s
                    .contours
                    .iter()
                    .max_by(|a, b| a.area().total_cmp(&b.area()))
                    .unwrap();
                // A point just inside the contour's longest segment.
                let seg = c
                    .segments
                    .iter()
                    .max_by(|a, b| a.length().total_cmp(&b.length()))
                    .unwrap();
                let t = seg.tangent(0.5);
                let n =
                    nurbslice::geom2d::Vec2::new(-t.y, t.x) * if c.is_ccw() { 1e-3 } else { -1e-3 };
                seg.eval(0.5) + n
            };
            let which = |p: Point| merged.iter().position(|r| r.contains(p, 1e-5));
            let (a, b) = (which(inside_of(161)), which(inside_of(170)));
            assert!(a.is_some() && a == b, "layer {k}: {a:?} {b:?}");
            let plain_holes: usize = plain.iter().map(|r| r.holes.len()).sum();
            let merged_holes: usize = merged.iter().map(|r| r.holes.len()).sum();
            assert_eq!(
                merged_holes + 1,
                plain_holes,
                "layer {k}: the wedge hole is closed"
            );
        }
    }
}
