//! Wall geometry against the exact contours, cavalier_contours style: every case re-run with
//! the contours reversed and their start segments rotated.

use nurbslice::config::Settings;
use nurbslice::geom2d::{Contour, Point, Region, Segment};
use nurbslice::toolpath::{fixtures, walls};

const SAMPLES: usize = 48;

fn dist(cs: &[Contour], p: Point) -> f64 {
    cs.iter()
        .map(|c| c.distance(p))
        .fold(f64::INFINITY, f64::min)
}

fn samples(c: &Contour) -> impl Iterator<Item = Point> + '_ {
    c.segments
        .iter()
        .flat_map(|s| (0..SAMPLES).map(move |i| s.eval(i as f64 / SAMPLES as f64)))
}

fn variants(regs: &[Region]) -> Vec<(String, Vec<Region>)> {
    let mut v = Vec::new();
    for reverse in [false, true] {
        for k in [0usize, 1, 3] {
            v.push((
                format!("reverse={reverse} rotate={k}"),
                fixtures::rotated_and_reversed(regs, k, reverse),
            ));
        }
    }
    v
}

/// Checks distance properties and returns (max outer-wall deviation, max neighbour deviation), mm.
fn check(name: &str, regs: &[Region], s: &Settings) -> (f64, f64) {
    let w = s.extrusion_width;
    let mut worst = (0.0f64, 0.0f64);
    let base: Vec<usize> = regs
        .iter()
        .map(|r| walls(r, s).unwrap().iter().map(|l| l.len()).sum())
        .collect();
    for (vname, vregs) in variants(regs) {
        for (ri, r) in vregs.iter().enumerate() {
            let cs: Vec<Contour> = r.contours().cloned().collect();
            let wl = walls(r, s).unwrap();
            assert_eq!(
                wl.iter().map(|l| l.len()).sum::<usize>(),
                base[ri],
                "{name} {vname}: loop count changed"
            );
            for lp in &wl[0] {
                assert!(
                    lp.is_closed(),
                    "{name} {vname}: outer wall loop not closed (gap {})",
                    lp.max_gap()
                );
                for p in samples(lp) {
                    let e = (dist(&cs, p) - w / 2.0).abs();
                    worst.0 = worst.0.max(e);
                    assert!(
                        e <= 1e-3,
                        "{name} {vname}: outer wall point {p:?} off by {e}"
                    );
                }
            }
            for k in 1..wl.len() {
                for lp in &wl[k] {
                    assert!(lp.is_closed());
                    for p in samples(lp) {
                        let e = (dist(&wl[k - 1], p) - w).abs();
                        worst.1 = worst.1.max(e);
                        assert!(
                            e <= 1e-3,
                            "{name} {vname}: wall {} point {p:?} is {e} off w from wall {k}",
                            k + 1
                        );
                        let e2 = (dist(&cs, p) - (k as f64 + 0.5) * w).abs();
                        assert!(
                            e2 <= 1e-3,
                            "{name} {vname}: wall {} point off the exact offset by {e2}",
                            k + 1
                        );
                    }
                }
            }
        }
    }
    println!(
        "{name}: outer wall max deviation {:.3} um, neighbour walls {:.3} um",
        worst.0 * 1e3,
        worst.1 * 1e3
    );
    worst
}

fn settings(perimeters: usize) -> Settings {
    Settings {
        perimeters,
        ..Settings::default()
    }
}

#[test]
fn analytic_fixtures_walls_at_exact_distances() {
    let s = settings(3);
    let cases: Vec<(&str, Vec<Region>)> = vec![
        ("disc", fixtures::disc(10.0)),
        ("washer", fixtures::washer(10.0, 4.0)),
        (
            "rect",
            vec![Region {
                outer: fixtures::rect(0.0, 0.0, 20.0, 10.0),
                holes: vec![],
            }],
        ),
        (
            "rounded rect",
            vec![Region {
                outer: fixtures::rounded_rect(0.0, 0.0, 30.0, 12.0, 2.0),
                holes: vec![],
            }],
        ),
        (
            "slot",
            vec![Region {
                outer: fixtures::slot(0.0, 0.0, 20.0, 3.0),
                holes: vec![],
            }],
        ),
        (
            "plate with holes",
            fixtures::plate_with_holes(60.0, 40.0, 5, 4, 2.5),
        ),
        ("comb", fixtures::comb(12, 48.0, 1.2)),
        ("islands", fixtures::islands(4)),
        ("near touching 0.05", fixtures::near_touching(0.05)),
        ("near touching 0.5", fixtures::near_touching(0.5)),
    ];
    for (name, regs) in cases {
        let (a, b) = check(name, &regs, &s);
        assert!(
            a < 1e-9 && b < 1e-9,
            "{name}: lines and arcs must be exact ({a}, {b})"
        );
    }
}

#[test]
fn free_form_fixtures_walls_within_tolerance_as_cubics() {
    let s = settings(3);
    for (name, regs) in [
        ("ellipse", fixtures::ellipse_cubics(20.0, 9.0)),
        (
            "b-spline blob",
            vec![Region {
                outer: fixtures::bspline_blob(11, 15.0),
                holes: vec![],
            }],
        ),
        ("blob with holes", fixtures::blob_with_holes()),
    ] {
        check(name, &regs, &s);
        for r in &regs {
            let wl = walls(r, &s).unwrap();
            let cubics = wl[0]
                .iter()
                .flat_map(|c| &c.segments)
                .filter(|g| matches!(g, Segment::Cubic(_)))
                .count();
            assert!(cubics > 0, "{name}: free-form walls are cubics");
        }
    }
    // The ellipse is all cubics: its walls are all cubics, and few of them.
    let wl = walls(&fixtures::ellipse_cubics(20.0, 9.0)[0], &s).unwrap();
    for lp in &wl {
        assert_eq!(lp.len(), 1);
        assert!(
            lp[0]
                .segments
                .iter()
                .all(|g| matches!(g, Segment::Cubic(_))),
            "{:?}",
            lp[0].segments.iter().map(|g| g.kind()).collect::<Vec<_>>()
        );
        assert!(
            lp[0].segments.len() <= 40,
            "{} cubics",
            lp[0].segments.len()
        );
    }
}

#[test]
fn circles_give_concentric_arcs() {
    let s = settings(3);
    let w = s.extrusion_width;
    for (reverse, k) in [(false, 0), (true, 0), (false, 1)] {
        let regs = fixtures::rotated_and_reversed(&fixtures::washer(10.0, 4.0), k, reverse);
        let wl = walls(&regs[0], &s).unwrap();
        for (lvl, loops) in wl.iter().enumerate() {
            let d = (lvl as f64 + 0.5) * w;
            assert_eq!(loops.len(), 2);
            let mut radii: Vec<f64> = loops
                .iter()
                .map(|c| {
                    assert_eq!(c.segments.len(), 1, "a circle's wall is one full arc");
                    let Segment::Arc(a) = c.segments[0] else {
                        panic!("not an arc")
                    };
                    assert!(a.center.to_vec2().hypot() < 1e-9, "centre {:?}", a.center);
                    assert!(a.is_full_circle());
                    a.radius
                })
                .collect();
            radii.sort_by(f64::total_cmp);
            assert!((radii[0] - (4.0 + d)).abs() < 1e-9, "{radii:?}");
            assert!((radii[1] - (10.0 - d)).abs() < 1e-9, "{radii:?}");
        }
    }
    // Plate holes: every hole wall is centred on its hole.
    let regs = fixtures::plate_with_holes(60.0, 40.0, 5, 4, 2.5);
    let wl = walls(&regs[0], &s).unwrap();
    for loops in &wl {
        let arcs = loops.iter().filter(|c| c.segments.len() == 1).count();
        assert_eq!(arcs, 20);
        for c in loops.iter().filter(|c| c.segments.len() == 1) {
            let Segment::Arc(a) = c.segments[0] else {
                panic!()
            };
            let hole = regs[0].holes.iter().find(|h| {
                let Segment::Arc(b) = h.segments[0] else {
                    return false;
                };
                (b.center - a.center).hypot() < 1e-9
            });
            assert!(
                hole.is_some(),
                "hole wall centre {:?} is a hole centre",
                a.center
            );
        }
    }
}

#[test]
fn convex_corners_of_holes_get_round_joins() {
    // A square hole: its inward offset (into the material) rounds the corners with radius d.
    let s = settings(2);
    let w = s.extrusion_width;
    let r = Region {
        outer: fixtures::rect(0.0, 0.0, 20.0, 20.0),
        holes: vec![fixtures::rect(7.0, 7.0, 6.0, 6.0).reversed()],
    };
    let wl = walls(&r, &s).unwrap();
    for (k, loops) in wl.iter().enumerate() {
        let d = (k as f64 + 0.5) * w;
        let hole_wall = loops.iter().find(|c| !c.is_ccw()).unwrap();
        let arcs: Vec<_> = hole_wall
            .segments
            .iter()
            .filter_map(|g| {
                if let Segment::Arc(a) = g {
                    Some(*a)
                } else {
                    None
                }
            })
            .collect();
        assert_eq!(arcs.len(), 4);
        for a in arcs {
            assert!((a.radius - d).abs() < 1e-9);
            assert!((a.sweep.abs() - std::f64::consts::FRAC_PI_2).abs() < 1e-9);
        }
        // The outer's inward offset keeps sharp corners: lines only.
        let outer_wall = loops.iter().find(|c| c.is_ccw()).unwrap();
        assert!(
            outer_wall
                .segments
                .iter()
                .all(|g| matches!(g, Segment::Line(_)))
        );
        assert_eq!(outer_wall.segments.len(), 4);
    }
}

#[test]
fn collapsing_and_nearly_touching_loops() {
    let s = settings(3);
    // A disc of radius 0.8: wall 1 at 0.225 and wall 2 at 0.675 exist, wall 3 (1.125) collapses.
    let wl = walls(&fixtures::disc(0.8)[0], &s).unwrap();
    assert_eq!(
        wl.iter().map(|l| l.len()).collect::<Vec<_>>(),
        vec![1, 1, 0]
    );
    // Round hole 0.05 mm from all four sides of a square: the first wall cannot pass the
    // necks, so the material splits into four corner pockets, one loop each.
    let regs = fixtures::near_touching(0.05);
    let wl = walls(&regs[0], &s).unwrap();
    assert_eq!(wl[0].len(), 4, "the wall cannot pass the 0.05 mm necks");
    // Necks 1.0 mm wide: wall 1 (0.225 from each side) passes, giving an outer and a hole
    // loop; wall 2 (0.675 from each side, 1.35 > 1.0) does not: four pockets again.
    let regs = fixtures::near_touching(1.0);
    let wl = walls(&regs[0], &s).unwrap();
    assert_eq!(wl[0].len(), 2);
    assert_eq!(wl[1].len(), 4);
    // The island beside it, 1.0 mm away, keeps its own single loops.
    let wl = walls(&regs[1], &s).unwrap();
    assert_eq!(
        wl.iter().map(|l| l.len()).collect::<Vec<_>>(),
        vec![1, 1, 1]
    );
}

#[test]
fn straight_cubics_offset_to_lines() {
    // A square whose sides are straight cubics (as a B-spline of degree 3 may give): walls are
    // lines, at exactly w/2.
    use nurbslice::geom2d::Cubic;
    let c = |a: Point, b: Point| {
        Segment::Cubic(Cubic::new(a, a.lerp(b, 1.0 / 3.0), a.lerp(b, 2.0 / 3.0), b))
    };
    let q = [
        Point::new(0.0, 0.0),
        Point::new(10.0, 0.0),
        Point::new(10.0, 10.0),
        Point::new(0.0, 10.0),
    ];
    let r = Region {
        outer: Contour::new((0..4).map(|i| c(q[i], q[(i + 1) % 4])).collect()),
        holes: vec![],
    };
    let s = settings(2);
    let wl = walls(&r, &s).unwrap();
    for lp in &wl {
        assert_eq!(lp.len(), 1);
        assert!(
            lp[0].segments.iter().all(|g| matches!(g, Segment::Line(_))),
            "{:?}",
            lp[0].segments
        );
        assert_eq!(lp[0].segments.len(), 4);
    }
    check("straight cubics", &[r], &s);
}

#[test]
fn free_form_walls_are_few_speed_uniform_cubics_across_input_joints() {
    // A wall along a smooth curve given as many tangent-continuous cubics is refitted across
    // their joints, with cubics whose parameter speed is near-uniform (Marlin's G5 spreads E
    // evenly in the parameter, so the writer would otherwise split them).
    use nurbslice::gcode::g5::{SPEED_RATIO_TARGET, speed_ratio};
    let s = settings(2);
    for (name, outer) in [
        (
            "ellipse",
            fixtures::ellipse_cubics(20.0, 9.0)[0].outer.clone(),
        ),
        ("b-spline blob", fixtures::bspline_blob(11, 15.0)),
    ] {
        // The input split into twice as many cubics (exactly, at t = 1/2): same curve.
        let halves: Vec<Segment> = outer
            .segments
            .iter()
            .flat_map(|g| match g {
                Segment::Cubic(c) => {
                    let (a, b) = (c.subsegment(0.0, 0.5), c.subsegment(0.5, 1.0));
                    vec![Segment::Cubic(a), Segment::Cubic(b)]
                }
                g => vec![*g],
            })
            .collect();
        let r1 = Region {
            outer: outer.clone(),
            holes: vec![],
        };
        let r2 = Region {
            outer: Contour::new(halves.clone()),
            holes: vec![],
        };
        let w1 = walls(&r1, &s).unwrap();
        let w2 = walls(&r2, &s).unwrap();
        let count = |w: &Vec<Vec<Contour>>| w[0][0].segments.len();
        let (n1, n2) = (count(&w1), count(&w2));
        // Twice the input joints, (nearly) the same wall: the fit is not held at input joints.
        assert!(
            n2 <= n1 + n1 / 10 + 1,
            "{name}: {} input cubics give {n1} wall pieces, {} give {n2}",
            outer.segments.len(),
            halves.len()
        );
        for w in [&w1, &w2] {
            for g in &w[0][0].segments {
                let Segment::Cubic(c) = g else {
                    panic!("{name}: a {} in a wall along a smooth curve", g.kind());
                };
                let r = speed_ratio(c, 0.0, 1.0);
                assert!(r <= SPEED_RATIO_TARGET, "{name}: speed ratio {r}");
            }
        }
        check(name, std::slice::from_ref(&r2), &s);
    }
}
