use super::*;
use std::f64::consts::{PI, TAU};

fn p(x: f64, y: f64) -> Point {
    Point::new(x, y)
}

fn square(x0: f64, y0: f64, s: f64) -> Contour {
    let c = [p(x0, y0), p(x0 + s, y0), p(x0 + s, y0 + s), p(x0, y0 + s)];
    Contour::new(
        (0..4)
            .map(|i| Segment::line(c[i], c[(i + 1) % 4]))
            .collect(),
    )
}

fn circle(cx: f64, cy: f64, r: f64) -> Contour {
    Contour::new(vec![Segment::Arc(Arc::circle(p(cx, cy), r, 0.3, true))])
}

#[test]
fn areas_are_exact() {
    assert!((square(1.0, 2.0, 3.0).signed_area() - 9.0).abs() < 1e-12);
    assert!((circle(5.0, -3.0, 2.0).signed_area() - PI * 4.0).abs() < 1e-12);
    assert!((circle(5.0, -3.0, 2.0).reversed().signed_area() + PI * 4.0).abs() < 1e-12);
    // Half disc from two quarter arcs and a diameter.
    let c = p(1.0, 1.0);
    let a1 = Arc::new(c, 2.0, 0.0, PI / 2.0);
    let a2 = Arc::new(c, 2.0, PI / 2.0, PI / 2.0);
    let hd = Contour::new(vec![
        a1.into(),
        a2.into(),
        Segment::line(a2.to(), a1.from()),
    ]);
    assert!(hd.is_closed());
    assert!((hd.signed_area() - 2.0 * PI).abs() < 1e-12);
}

#[test]
fn cubic_quarter_circle_length_and_area() {
    // Standard quarter-circle cubic, k = 0.5522847498.
    let k = 4.0 / 3.0 * (2f64.sqrt() - 1.0);
    let c = Cubic::new(p(1.0, 0.0), p(1.0, k), p(k, 1.0), p(0.0, 1.0));
    let l = c.length();
    assert!((l - PI / 2.0).abs() < 1e-3, "{l}");
    let k_ref = c.kurbo();
    use kurbo::ParamCurveArclen;
    assert!((l - k_ref.arclen(1e-13)).abs() < 1e-10);
    let closed = Contour::new(vec![
        Segment::line(p(0.0, 0.0), p(1.0, 0.0)),
        c.into(),
        Segment::line(p(0.0, 1.0), p(0.0, 0.0)),
    ]);
    assert!((closed.signed_area() - PI / 4.0).abs() < 1e-3);
}

#[test]
fn arc_nearest_and_bbox() {
    let a = Arc::new(p(0.0, 0.0), 1.0, 0.0, PI);
    let (t, d) = a.nearest(p(0.0, 3.0));
    assert!((t - 0.5).abs() < 1e-12 && (d - 2.0).abs() < 1e-12);
    let (_, d) = a.nearest(p(0.0, -3.0));
    assert!((d - 10f64.sqrt()).abs() < 1e-12);
    let b = a.bbox();
    assert!((b.max.y - 1.0).abs() < 1e-12 && (b.min.y).abs() < 1e-12);
    let cw = Arc::new(p(0.0, 0.0), 1.0, 0.0, -PI / 2.0);
    assert!((cw.to() - p(0.0, -1.0)).hypot() < 1e-12);
    assert!(cw.param_of_angle(-PI / 4.0).is_some() && cw.param_of_angle(PI / 4.0).is_none());
    let f = Arc::from_points(p(0.0, 0.0), p(1.0, 0.0), p(1.0, 0.0), true, true);
    assert!((f.sweep - TAU).abs() < 1e-12);
}

#[test]
fn flatten_stays_within_tolerance() {
    let segs = [
        Segment::Arc(Arc::new(p(0.0, 0.0), 10.0, 0.1, 4.0)),
        Segment::Cubic(Cubic::new(
            p(0.0, 0.0),
            p(5.0, 10.0),
            p(10.0, -10.0),
            p(15.0, 0.0),
        )),
    ];
    for s in segs {
        let mut pts = vec![s.start()];
        s.flatten(1e-3, &mut |q| pts.push(q));
        for w in pts.windows(2) {
            for k in 1..10 {
                let m = w[0].lerp(w[1], k as f64 / 10.0);
                assert!(s.distance(m) <= 1e-3 + 1e-9);
            }
        }
    }
}

#[test]
fn nesting_orients_and_groups() {
    // Outer square with a hole and an island in the hole, plus a separate circle.
    let outer = square(0.0, 0.0, 10.0).reversed();
    let hole = square(2.0, 2.0, 6.0);
    let island = circle(5.0, 5.0, 1.0).reversed();
    let other = circle(20.0, 0.0, 1.0);
    for rot in 0..3 {
        let mut v = vec![island.clone(), other.clone(), hole.clone(), outer.clone()];
        v.rotate_left(rot);
        let regions = nest_contours(v, 1e-4);
        assert_eq!(regions.len(), 3);
        let big = regions
            .iter()
            .find(|r| (r.outer.area() - 100.0).abs() < 1e-9)
            .unwrap();
        assert!(big.outer.is_ccw());
        assert_eq!(big.holes.len(), 1);
        assert!(!big.holes[0].is_ccw());
        assert!((big.area() - 64.0).abs() < 1e-9);
        assert!(regions.iter().all(|r| r.outer.is_ccw()));
        assert!(big.contains(p(1.0, 1.0), 1e-4) && !big.contains(p(3.0, 3.0), 1e-4));
    }
}

/// A group of overlapping regions whose union cannot be cut as a whole (here one region's
/// boundary does not close: its pieces cannot chain) is united one region at a time: the two
/// squares that can be united are, and only the bad region stays apart (before, all three came
/// back separate: a cabinet door assembly's 23 parts, for one countersunk screw among them).
#[test]
fn a_region_that_cannot_be_united_leaves_the_rest_of_its_group_united() {
    let region = |outer: Contour| Region {
        outer,
        holes: vec![],
    };
    let a = region(square(0.0, 0.0, 10.0));
    let b = region(square(5.0, 5.0, 10.0));
    // Overlaps a only; its last side stops 0.01 mm short of its start.
    let bad = region(Contour::new(vec![
        Segment::line(p(-2.0, 1.0), p(2.0, 1.0)),
        Segment::line(p(2.0, 1.0), p(2.0, 3.0)),
        Segment::line(p(2.0, 3.0), p(-2.0, 3.0)),
        Segment::line(p(-2.0, 3.0), p(-2.0, 1.01)),
    ]));
    let (u, ok) = union_regions_checked(vec![a, bad.clone(), b], 1e-3);
    assert!(!ok);
    assert_eq!(u.len(), 2);
    let areas: Vec<f64> = u.iter().map(|r| r.outer.area()).collect();
    assert!(areas.iter().any(|x| (x - 175.0).abs() < 1e-9), "{areas:?}");
    assert!(u.iter().any(|r| r.outer == bad.outer));
}

/// A 10 mm square whose bottom edge runs 3 um past the corner's vertex and back in short
/// steps that cross it (two faces' sections out to a vertex off both surfaces): the spike is
/// cut to one line and the contour is the square again within the spike's size; a notch
/// 10 um wide and deep (turns of 90 degrees) and a fillet in short steps stay.
#[test]
fn spikes_of_short_segments_are_cut_and_notches_stay() {
    let short = 0.02;
    let mut segs = vec![Segment::line(p(0.0, 0.0), p(10.0, 0.0))];
    // Out past the corner and back, crossing the way out, then up the right side.
    segs.push(Segment::line(p(10.0, 0.0), p(10.003, 0.0007)));
    segs.push(Segment::line(p(10.003, 0.0007), p(9.9999, 0.0001)));
    segs.push(Segment::line(p(9.9999, 0.0001), p(10.0, -0.0004)));
    segs.push(Segment::line(p(10.0, -0.0004), p(10.0, 0.0)));
    segs.push(Segment::line(p(10.0, 0.0), p(10.0, 10.0)));
    segs.push(Segment::line(p(10.0, 10.0), p(0.0, 10.0)));
    segs.push(Segment::line(p(0.0, 10.0), p(0.0, 0.0)));
    let c = Contour::new(segs).despiked(short);
    assert!(c.is_closed());
    assert_eq!(c.segments.len(), 4, "{:?}", c.segments);
    assert!((c.signed_area() - 100.0).abs() < 1e-9);
    // A notch 10 um wide and deep in the top edge stays.
    let notch = Contour::new(vec![
        Segment::line(p(0.0, 0.0), p(10.0, 0.0)),
        Segment::line(p(10.0, 0.0), p(10.0, 10.0)),
        Segment::line(p(10.0, 10.0), p(5.01, 10.0)),
        Segment::line(p(5.01, 10.0), p(5.01, 9.99)),
        Segment::line(p(5.01, 9.99), p(5.0, 9.99)),
        Segment::line(p(5.0, 9.99), p(5.0, 10.0)),
        Segment::line(p(5.0, 10.0), p(0.0, 10.0)),
        Segment::line(p(0.0, 10.0), p(0.0, 0.0)),
    ]);
    assert_eq!(notch.despiked(short).segments, notch.segments);
    // A quarter-circle fillet of radius 0.01 in 8 arcs: no turn, it stays.
    let mut f = vec![Segment::line(p(0.0, 0.0), p(9.99, 0.0))];
    for k in 0..8 {
        let a = -PI / 2.0 + PI / 2.0 * k as f64 / 8.0;
        f.push(Segment::Arc(Arc::new(p(9.99, 0.01), 0.01, a, PI / 16.0)));
    }
    f.push(Segment::line(p(10.0, 0.01), p(10.0, 10.0)));
    f.push(Segment::line(p(10.0, 10.0), p(0.0, 10.0)));
    f.push(Segment::line(p(0.0, 10.0), p(0.0, 0.0)));
    let fc = Contour::new(f);
    assert_eq!(fc.despiked(short).segments, fc.segments);
}

/// The contour through the points, as lines.
fn poly(pts: &[(f64, f64)]) -> Contour {
    let n = pts.len();
    Contour::new(
        (0..n)
            .map(|i| {
                Segment::line(
                    p(pts[i].0, pts[i].1),
                    p(pts[(i + 1) % n].0, pts[(i + 1) % n].1),
                )
            })
            .collect(),
    )
}

#[test]
fn edges_run_both_ways_are_cut_and_their_contours_spliced() {
    // Two unit squares side by side: one 2 x 1 outline of six segments.
    let out = cancel_reversed(vec![square(0.0, 0.0, 1.0), square(1.0, 0.0, 1.0)], 1e-9);
    assert_eq!(out.len(), 1);
    assert_eq!(out[0].segments.len(), 6);
    assert!(out[0].is_closed());
    assert!((out[0].signed_area() - 2.0).abs() < 1e-12);
    // A hole whose edge the outline runs along the other way: a notch of the outline.
    let outer = poly(&[
        (0.0, 0.0),
        (4.0, 0.0),
        (4.0, 4.0),
        (2.5, 4.0),
        (1.5, 4.0),
        (0.0, 4.0),
    ]);
    let hole = poly(&[(1.5, 4.0), (2.5, 4.0), (2.0, 1.0)]);
    let out = cancel_reversed(vec![outer, hole], 1e-9);
    assert_eq!(out.len(), 1);
    assert_eq!(out[0].segments.len(), 7);
    assert!(out[0].is_closed());
    assert!((out[0].signed_area() - (16.0 - 1.5)).abs() < 1e-12);
    // A slit (an edge there and back) splits a contour in two; apart, nothing changes.
    let slit = poly(&[
        (0.0, 0.0),
        (1.0, 0.0),
        (1.0, 1.0),
        (1.0, 2.0),
        (2.0, 2.0),
        (2.0, 3.0),
        (1.0, 3.0),
        (1.0, 2.0),
        (1.0, 1.0),
        (0.0, 1.0),
    ]);
    let out = cancel_reversed(vec![slit], 1e-9);
    assert_eq!(out.len(), 2);
    let mut areas: Vec<f64> = out.iter().map(|c| c.signed_area()).collect();
    areas.sort_by(f64::total_cmp);
    assert!((areas[0] - 1.0).abs() < 1e-12 && (areas[1] - 1.0).abs() < 1e-12);
    let apart = vec![square(0.0, 0.0, 1.0), square(1.0 + 1e-6, 0.0, 1.0)];
    assert_eq!(cancel_reversed(apart.clone(), 1e-9), apart);
    // A corner reached in steps of 0.02 nm (a traced curve's last steps into a vertex): any two
    // of them are within a nanometre both ways, and none is cut.
    let mut pts = vec![(0.0, 0.0), (1.0, 0.0)];
    pts.extend((0..6).map(|k| (1.0, 1.0 - 2e-8 * (5 - k) as f64)));
    pts.push((0.0, 1.0));
    let tail = vec![poly(&pts)];
    assert_eq!(cancel_reversed(tail.clone(), 1e-6), tail);
}

/// Shoelace area of a polygon.
fn shoelace(pts: &[(f64, f64)]) -> f64 {
    let n = pts.len();
    0.5 * (0..n)
        .map(|i| {
            let (a, b) = (pts[i], pts[(i + 1) % n]);
            a.0 * b.1 - b.0 * a.1
        })
        .sum::<f64>()
}

#[test]
fn a_small_lobe_twisted_off_where_a_contour_crosses_itself_is_cut_out() {
    // A 10 mm square whose bottom side runs on past x = 5, down 10 um and back up across
    // itself at x = 4.995: a clockwise triangle 10 um tall (26 um round) hangs off the
    // counter-clockwise loop.
    let twisted = |depth: f64| {
        poly(&[
            (0.0, 0.0),
            (5.0, 0.0),
            (5.0, -depth),
            (5.0 - depth, depth),
            (10.0, depth),
            (10.0, 10.0),
            (0.0, 10.0),
        ])
    };
    let c = twisted(0.01);
    let out = drop_twisted_lobes(&c, 0.04);
    // The crossing (4.995, 0) becomes a corner of the loop, the triangle is gone.
    let expect = [
        (0.0, 0.0),
        (4.995, 0.0),
        (4.99, 0.01),
        (10.0, 0.01),
        (10.0, 10.0),
        (0.0, 10.0),
    ];
    assert_eq!(out.segments.len(), expect.len());
    for (g, e) in out.segments.iter().zip(&expect) {
        assert!((g.start() - p(e.0, e.1)).hypot() < 1e-12, "{g:?}");
    }
    assert!(out.is_closed());
    assert!((out.signed_area() - shoelace(&expect)).abs() < 1e-12);
    // So does a hole's (the same, clockwise, with a counter-clockwise lobe).
    let hole = drop_twisted_lobes(&c.reversed(), 0.04);
    assert!((hole.signed_area() + shoelace(&expect)).abs() < 1e-12);
    // A lobe longer than the limit stays (a triangle 1 mm tall: it may be material, or a notch
    // the walls go round), and so does a contour that does not cross itself.
    let wide = twisted(1.0);
    assert_eq!(drop_twisted_lobes(&wide, 0.04), wide);
    let sq = square(0.0, 0.0, 3.0);
    assert_eq!(drop_twisted_lobes(&sq, 0.04), sq);
}

#[test]
fn figures_of_eight_are_split_and_folds_stay_whole() {
    // Two squares meeting at a corner, traced as one contour through it: two squares.
    let eight = poly(&[
        (0.0, 0.0),
        (1.0, 0.0),
        (1.0, 1.0),
        (2.0, 1.0),
        (2.0, 2.0),
        (1.0, 2.0),
        (1.0 + 1e-9, 1.0),
        (0.0, 1.0),
    ]);
    let out = split_figure_eights(&eight, 1e-4);
    assert_eq!(out.len(), 2);
    for c in &out {
        assert!(c.is_closed());
        assert!((c.signed_area() - 1.0).abs() < 1e-8);
    }
    // A square with a slit of no width hung from its corner: the square and the slit.
    let hung = poly(&[
        (0.0, 0.0),
        (1.0, 0.0),
        (1.0, 1.0),
        (1.5, 1.5),
        (1.0 + 1e-9, 1.0),
        (0.0, 1.0),
    ]);
    assert_eq!(split_figure_eights(&hung, 1e-4).len(), 2);
    // A square whose side folds in round a triangle that touches it at a point, either way
    // round: one loop lies in the other, so it stays whole; so does a plain square.
    let hole = poly(&[
        (0.0, 0.0),
        (4.0, 0.0),
        (4.0, 4.0),
        (2.0, 4.0),
        (3.0, 2.0),
        (1.0, 2.0),
        (2.0, 4.0),
        (0.0, 4.0),
    ]);
    assert!((hole.signed_area() - 14.0).abs() < 1e-12);
    assert_eq!(split_figure_eights(&hole, 1e-4), vec![hole.clone()]);
    let fold = poly(&[
        (0.0, 0.0),
        (4.0, 0.0),
        (4.0, 4.0),
        (2.0, 4.0),
        (1.0, 2.0),
        (3.0, 2.0),
        (2.0, 4.0),
        (0.0, 4.0),
    ]);
    assert_eq!(split_figure_eights(&fold, 1e-4), vec![fold.clone()]);
    assert_eq!(split_figure_eights(&square(0.0, 0.0, 1.0), 1e-4).len(), 1);
}

#[test]
fn lenses_traced_twice_are_cut() {
    // A unit square whose top runs along a bulging cubic, back along its chord and along the
    // cubic again: the square with the cubic top.
    let top = Segment::Cubic(Cubic {
        p: [p(1.0, 1.0), p(0.7, 1.3), p(0.3, 1.3), p(0.0, 1.0)],
    });
    let sides = |mid: Vec<Segment>| {
        let mut v = vec![
            Segment::line(p(0.0, 0.0), p(1.0, 0.0)),
            Segment::line(p(1.0, 0.0), p(1.0, 1.0)),
        ];
        v.extend(mid);
        v.push(Segment::line(p(0.0, 1.0), p(0.0, 0.0)));
        Contour::new(v)
    };
    let once = sides(vec![top]);
    let thrice = sides(vec![top, Segment::line(p(0.0, 1.0), p(1.0, 1.0)), top]);
    let out = drop_retraced_lenses(&thrice, 1e-9);
    assert_eq!(out, once);
    assert!((out.signed_area() - once.signed_area()).abs() < 1e-15);
    // Along, back along something else, and on: nothing is cut.
    let other = sides(vec![
        top,
        Segment::line(p(0.0, 1.0), p(1.0, 1.0)),
        Segment::line(p(1.0, 1.0), p(0.0, 1.0)),
    ]);
    assert_eq!(drop_retraced_lenses(&other, 1e-9), other);
}

/// An OCCT thread on a shaft at z = 154.575: the thread's section (a cubic leaves the root
/// circle r = 17.325 at 10 degrees to it) crosses the shaft's whole circle r = 17.5. Subdivision
/// ran out of its budget there, the crossing was missed and the union kept the parts apart.
#[test]
fn a_cubic_crossing_a_whole_circle_at_a_shallow_angle_is_cut_there() {
    let cu = |q: [(f64, f64); 4]| {
        Segment::Cubic(Cubic::new(
            p(q[0].0, q[0].1),
            p(q[1].0, q[1].1),
            p(q[2].0, q[2].1),
            p(q[3].0, q[3].1),
        ))
    };
    let o = p(0.0, 0.0);
    let root = cu([
        (10.839191042147107, 14.00666162125579),
        (11.120567784932476, 13.660855962851372),
        (11.37911829150087, 13.288843085909791),
        (11.577404872214913, 12.888728464236275),
    ]);
    let thread = Contour::new(vec![
        cu([
            (7.730013182237599, 16.66995864429282),
            (8.49994937671633, 16.18067083396698),
            (9.2358845020888, 15.627391631149935),
            (9.901904703644796, 15.003231734890907),
        ]),
        cu([
            (9.901904703644796, 15.003231734890907),
            (10.234609753693581, 14.691437664623736),
            (10.551302600856715, 14.360470009973202),
            (10.839191042147107, 14.00666162125579),
        ]),
        root,
        Segment::Arc(Arc::new(o, 17.325, 0.8389444290696899, 0.5433563378707862)),
        Segment::line(
            p(3.2463812860728227, 17.018126616799986),
            p(3.4431316670434615, 18.049528229940044),
        ),
        Segment::Arc(Arc::new(
            o,
            18.375,
            -4.900884540238918,
            -0.24570027235805725,
        )),
    ])
    .reversed();
    assert!(thread.is_closed() && thread.is_ccw());
    let shaft = Segment::Arc(Arc::circle(o, 17.5, TAU, true));
    // One crossing with the root's cubic, on the circle to the last bits.
    let mut xs = Vec::new();
    boolean::crossings(&shaft, &root, &mut xs);
    assert_eq!(xs.len(), 1, "{xs:?}");
    let (t, u) = xs[0];
    assert!(((root.eval(u) - o).hypot() - 17.5).abs() < 1e-12);
    assert!((shaft.eval(t) - root.eval(u)).hypot() < 1e-9);
    // The shaft (a ring 16.1..17.5) and the thread are one region, the thread's part inside the
    // ring counted once.
    let ring = Region {
        outer: Contour::new(vec![shaft]),
        holes: vec![circle(0.0, 0.0, 16.1).reversed()],
    };
    let t_region = Region {
        outer: thread.clone(),
        holes: vec![],
    };
    let u = union_regions(vec![ring.clone(), t_region], 1e-3);
    assert_eq!(u.len(), 1);
    assert_eq!(u[0].holes.len(), 1);
    assert!(u[0].area() > ring.area() + 0.5 * thread.area());
    assert!(u[0].area() < ring.area() + thread.area());
    assert!((u[0].outer.bbox().max.y - 18.049528229940044).abs() < 1e-9);
}

/// A 10 mm square (counter-clockwise: material inside) whose bottom edge has, at x = 5, a fold
/// 1 mm long and 0.5 um wide: pointing out of the square (`out`, a spike of material) or into it
/// (a crack).
fn square_with_fold(out: bool) -> Contour {
    let tip = if out { -1.0 } else { 1.0 };
    poly(&[
        (0.0, 0.0),
        (5.0, 0.0),
        (5.0, tip),
        (5.0005, 0.0),
        (10.0, 0.0),
        (10.0, 10.0),
        (0.0, 10.0),
    ])
}

#[test]
fn material_spikes_are_cut_and_cracks_are_kept() {
    let (eps, shortest) = (1e-3, 0.02);
    // The fold encloses 0.00025 mm^2: counter-clockwise (material) out of the square,
    // clockwise (a crack) into it.
    let spike = square_with_fold(true);
    let crack = square_with_fold(false);
    assert!((spike.signed_area() - 100.00025).abs() < 1e-9);
    assert!((crack.signed_area() - 99.99975).abs() < 1e-9);

    let cut = cut_material_spikes(&spike, eps, shortest);
    assert_ne!(cut, spike);
    assert!(
        (cut.signed_area() - 100.0).abs() < 1e-6,
        "{}",
        cut.signed_area()
    );
    // What is left is the square's boundary, within the fold's width.
    let whole = square(0.0, 0.0, 10.0);
    for s in &cut.segments {
        for k in 0..=8 {
            let q = s.eval(k as f64 / 8.0);
            assert!(whole.distance(q) <= 5e-4 + 1e-12, "{q:?}");
        }
    }

    // A crack into the material is kept by the spike cut; the two-sided cut takes it.
    assert_eq!(cut_material_spikes(&crack, eps, shortest), crack);
    let both = cut_hairpins(&crack, eps, shortest);
    assert_ne!(both, crack);
    assert!(
        (both.signed_area() - 100.0).abs() < 1e-6,
        "{}",
        both.signed_area()
    );
}
