//! Ordering, travels, retraction, seams, speeds and gap fill.

use nurbslice::config::{Seam, Settings};
use nurbslice::geom2d::{Contour, Point, Region, Segment};
use nurbslice::toolpath::{LayerInput, LayerPaths, Role, fixtures, plan_layer};

fn stack(regions: &[Region], n: usize) -> Vec<LayerInput> {
    (0..n)
        .map(|i| LayerInput {
            index: i,
            z: 0.15 * (i + 1) as f64,
            height: 0.15,
            regions: regions.to_vec(),
        })
        .collect()
}

fn plan(regs: &[Region], i: usize, s: &Settings) -> LayerPaths {
    plan_layer(&stack(regs, 10), i, s).unwrap()
}

/// Independent crossing test: does the straight travel pass from inside to outside (or over a
/// hole) anywhere along dense samples?
fn leaves_part(regs: &[Region], a: Point, b: Point) -> bool {
    let n = (((b - a).hypot() / 0.02).ceil() as usize).max(2);
    let inside = |p: Point| regs.iter().any(|r| r.contains(p, 1e-4));
    (0..=n).any(|k| !inside(a.lerp(b, k as f64 / n as f64)))
}

#[test]
fn travels_join_extrusions_and_retract_when_leaving_the_part() {
    let s = Settings::default();
    let mut regs = fixtures::plate_with_holes(40.0, 30.0, 3, 2, 3.0);
    regs.extend(fixtures::islands(2).into_iter().map(|mut r| {
        for c in std::iter::once(&mut r.outer).chain(r.holes.iter_mut()) {
            for g in c.segments.iter_mut() {
                *g = g.translated(kurbo::Vec2::new(55.0, 5.0));
            }
        }
        r
    }));
    let lp = plan(&regs, 5, &s);
    let mut retracts = 0;
    for w in lp.paths.windows(2) {
        if w[0].role.is_extrusion() && w[1].role.is_extrusion() {
            assert!(
                (w[0].end().unwrap() - w[1].start().unwrap()).hypot() < 1e-9,
                "no gap without a travel"
            );
        }
        if w[1].role == Role::Travel {
            assert!((w[0].end().unwrap() - w[1].start().unwrap()).hypot() < 1e-9);
        }
        if w[0].role == Role::Travel {
            assert!((w[0].end().unwrap() - w[1].start().unwrap()).hypot() < 1e-9);
            assert!(w[1].role.is_extrusion(), "one travel between extrusions");
        }
    }
    for p in lp.paths.iter().filter(|p| p.role == Role::Travel) {
        let (a, b) = (p.start().unwrap(), p.end().unwrap());
        let leaves = leaves_part(&regs, a, b);
        let long = p.length() > s.retract_before_travel;
        if p.retract {
            retracts += 1;
            assert!(long, "short travel retracts");
        }
        if leaves && long {
            assert!(
                p.retract,
                "travel {a:?} -> {b:?} leaves the part without retracting"
            );
        }
        if !p.retract && long {
            assert!(!leaves, "travel {a:?} -> {b:?}");
        }
        assert_eq!(p.width, 0.0);
        assert_eq!(p.speed, s.travel_speed);
    }
    assert!(retracts > 0);
}

#[test]
fn walls_inner_first_then_outer_then_fill_per_island() {
    let s = Settings::default();
    let regs = fixtures::islands(3);
    let lp = plan(&regs, 5, &s);
    let roles: Vec<Role> = lp
        .paths
        .iter()
        .map(|p| p.role)
        .filter(|r| r.is_extrusion())
        .collect();
    // Per island: inner wall, outer wall, then fill; 9 islands.
    let mut islands = 0;
    let mut i = 0;
    while i < roles.len() {
        assert_eq!(roles[i], Role::InnerWall, "{roles:?}");
        assert_eq!(roles[i + 1], Role::OuterWall);
        i += 2;
        while i < roles.len() && roles[i] != Role::InnerWall {
            assert!(matches!(
                roles[i],
                Role::SparseInfill | Role::SolidSkin | Role::GapFill
            ));
            i += 1;
        }
        islands += 1;
    }
    assert_eq!(islands, 9);
}

#[test]
fn speeds_by_role_and_first_layer() {
    let s = Settings::default();
    let regs = fixtures::plate_with_holes(40.0, 30.0, 3, 2, 3.0);
    let first = plan(&regs, 0, &s);
    for p in first.paths.iter().filter(|p| p.role.is_extrusion()) {
        assert_eq!(p.speed, s.first_layer_speed);
    }
    let mid = plan(&regs, 5, &s);
    for p in &mid.paths {
        let want = match p.role {
            Role::OuterWall => s.external_perimeter_speed,
            Role::InnerWall => s.perimeter_speed,
            Role::GapFill => s.gap_fill_speed,
            Role::SolidSkin => s.solid_infill_speed,
            Role::SparseInfill => s.infill_speed,
            Role::Travel => s.travel_speed,
        };
        assert_eq!(p.speed, want, "{:?}", p.role);
        if p.role.is_extrusion() {
            assert_eq!(
                p.width,
                if p.role == Role::GapFill {
                    p.width
                } else {
                    s.extrusion_width
                }
            );
        }
    }
}

fn loop_points(segs: &[Segment]) -> Vec<Point> {
    segs.iter()
        .flat_map(|g| (0..200).map(move |i| g.eval(i as f64 / 200.0)))
        .collect()
}

#[test]
fn seams_rear_aligned_nearest() {
    let regs = fixtures::blob_with_holes();
    let s = Settings {
        seam: Seam::Rear,
        ..Settings::default()
    };
    let lp = plan(&regs, 5, &s);
    for p in lp.paths.iter().filter(|p| p.closed) {
        let start = p.start().unwrap();
        let top = loop_points(&p.segments)
            .iter()
            .map(|q| q.y)
            .fold(f64::NEG_INFINITY, f64::max);
        assert!(
            start.y >= top - 1e-6,
            "rear seam at y {} below the loop top {top}",
            start.y
        );
        assert!((p.end().unwrap() - start).hypot() < 1e-6, "closed loop");
    }
    // Aligned on a rectangle: a corner, the same on every layer.
    let rect = vec![Region {
        outer: fixtures::rect(0.0, 0.0, 20.0, 10.0),
        holes: vec![],
    }];
    let s = Settings {
        seam: Seam::Aligned,
        ..Settings::default()
    };
    let layers = stack(&rect, 10);
    let seams: Vec<Point> = (0..10)
        .map(|i| {
            plan_layer(&layers, i, &s)
                .unwrap()
                .paths
                .iter()
                .find(|p| p.role == Role::OuterWall)
                .unwrap()
                .start()
                .unwrap()
        })
        .collect();
    for q in &seams {
        assert!(
            (*q - seams[0]).hypot() < 1e-9,
            "aligned seams differ: {q:?} vs {:?}",
            seams[0]
        );
    }
    // The rear-most corner of the outer wall (rear = largest y, then smallest x).
    assert!(
        (seams[0] - Point::new(0.225, 9.775)).hypot() < 1e-9,
        "{:?}",
        seams[0]
    );
    // Nearest: each loop starts at its point nearest to where the nozzle was.
    let s = Settings {
        seam: Seam::Nearest,
        ..Settings::default()
    };
    let lp = plan(&fixtures::washer(10.0, 4.0), 5, &s);
    let mut pos: Option<Point> = None;
    for p in &lp.paths {
        if p.closed
            && let Some(q) = pos
        {
            let c = Contour::new(p.segments.clone());
            let d = c.distance(q);
            assert!(
                ((p.start().unwrap() - q).hypot() - d).abs() < 1e-6,
                "nearest seam"
            );
        }
        pos = p.end();
    }
}

#[test]
fn gap_fill_centred_in_narrow_teeth() {
    // Teeth 1.2 mm wide: wall 1 fits (its loop runs up each tooth), wall 2 does not; the strip
    // left in each tooth is 1.2 - 2 x 0.45 = 0.3 mm >= 0.6 x 0.45 = 0.27: one gap-fill line per
    // tooth on its centre line.
    let s = Settings::default();
    let n = 8;
    let regs = fixtures::comb(n, 40.0, 1.2);
    let lp = plan(&regs, 5, &s);
    let gaps: Vec<_> = lp
        .paths
        .iter()
        .filter(|p| p.role == Role::GapFill)
        .collect();
    let pitch = 40.0 / n as f64;
    let mut teeth = vec![0usize; n];
    for g in &gaps {
        assert!(g.width >= 0.6 * s.extrusion_width - 1e-9 && g.width < s.extrusion_width);
        for seg in &g.segments {
            for k in 0..=4 {
                let p = seg.eval(k as f64 / 4.0);
                if p.y > 4.0 && p.y < 12.0 {
                    let i = (p.x / pitch).floor() as usize;
                    let cx = pitch * (i as f64 + 0.5);
                    assert!(
                        (p.x - cx).abs() < 0.01,
                        "gap fill at x {} off the tooth centre {cx}",
                        p.x
                    );
                    teeth[i] += 1;
                }
            }
        }
        assert!((g.width - 0.3).abs() < 0.01, "gap width {}", g.width);
    }
    assert!(
        teeth.iter().all(|&t| t > 0),
        "every tooth gets gap fill: {teeth:?}"
    );
    // A rib too narrow for any wall (0.8 w) still gets its centre line.
    let rib = vec![Region {
        outer: fixtures::rect(0.0, 0.0, 10.0, 0.36),
        holes: vec![],
    }];
    let lp = plan(&rib, 5, &s);
    let g: Vec<_> = lp
        .paths
        .iter()
        .filter(|p| p.role == Role::GapFill)
        .collect();
    assert_eq!(g.len(), 1);
    assert!(g[0].length() > 8.0);
    assert!(
        g[0].segments
            .iter()
            .all(|seg| (seg.start().y - 0.18).abs() < 1e-9 && (seg.end().y - 0.18).abs() < 1e-9)
    );
    assert!(lp.paths.iter().all(|p| p.role != Role::OuterWall));
}
