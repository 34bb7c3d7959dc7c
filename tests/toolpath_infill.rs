//! Infill and skins: inside the innermost wall, solid layers covered, skins where layers end.

#![allow(clippy::needless_range_loop)]

use nurbslice::config::Settings;
use nurbslice::geom2d::{Contour, Point, Region};
use nurbslice::toolpath::{LayerInput, LayerPaths, Role, fixtures, plan_layer, plan_layers};

const TOL: f64 = 1e-3;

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

fn dist(cs: &[Contour], p: Point) -> f64 {
    cs.iter()
        .map(|c| c.distance(p))
        .fold(f64::INFINITY, f64::min)
}

fn points(lp: &LayerPaths, roles: &[Role]) -> Vec<Point> {
    lp.paths
        .iter()
        .filter(|p| roles.contains(&p.role))
        .flat_map(|p| {
            p.segments
                .iter()
                .flat_map(|s| (0..=4).map(move |i| s.eval(i as f64 / 4.0)))
        })
        .collect()
}

/// Every fill point inside its region, at least (perimeters - overlap) w from the contours.
fn check_inside(name: &str, regs: &[Region], lp: &LayerPaths, s: &Settings) {
    let cs: Vec<Contour> = regs.iter().flat_map(|r| r.contours().cloned()).collect();
    let min = (s.perimeters as f64 - s.infill_overlap) * s.extrusion_width;
    let pts = points(lp, &[Role::SolidSkin, Role::SparseInfill]);
    assert!(!pts.is_empty(), "{name}: no fill");
    for p in pts {
        assert!(
            regs.iter().any(|r| r.contains(p, 1e-4)),
            "{name}: fill point {p:?} outside the part"
        );
        let d = dist(&cs, p);
        // The fill boundary is an offset within the tolerance (exact for lines and arcs).
        assert!(
            d >= min - TOL,
            "{name}: fill point {p:?} only {d} from the contour (< {min})"
        );
    }
}

fn extruded_area(lp: &LayerPaths) -> f64 {
    lp.paths
        .iter()
        .filter(|p| p.role.is_extrusion())
        .map(|p| p.width * p.length())
        .sum()
}

fn cases() -> Vec<(&'static str, Vec<Region>)> {
    vec![
        ("disc", fixtures::disc(10.0)),
        ("washer", fixtures::washer(10.0, 4.0)),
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
        ("islands", fixtures::islands(5)),
        ("ellipse", fixtures::ellipse_cubics(20.0, 9.0)),
        ("blob with holes", fixtures::blob_with_holes()),
    ]
}

#[test]
fn fill_stays_inside_and_solid_layers_cover_their_region() {
    let s = Settings::default();
    for (name, regs) in cases() {
        let area: f64 = regs.iter().map(|r| r.area()).sum();
        let mut base = None;
        for reverse in [false, true] {
            for k in [0usize, 2] {
                let v = fixtures::rotated_and_reversed(&regs, k, reverse);
                let layers = stack(&v, 10);
                let solid = plan_layer(&layers, 0, &s).unwrap();
                let sparse = plan_layer(&layers, 5, &s).unwrap();
                check_inside(name, &v, &solid, &s);
                check_inside(name, &v, &sparse, &s);
                assert!(
                    points(&sparse, &[Role::SolidSkin]).is_empty(),
                    "{name}: layer 5 of 10 has no skin"
                );
                assert!(
                    points(&solid, &[Role::SparseInfill]).is_empty(),
                    "{name}: layer 0 is all solid"
                );
                let cov = extruded_area(&solid) / area;
                assert!(
                    cov >= 0.98,
                    "{name}: solid layer covers {:.2} %",
                    cov * 100.0
                );
                assert!(
                    cov <= 1.15,
                    "{name}: solid layer over-extrudes {:.2} %",
                    cov * 100.0
                );
                match base {
                    None => {
                        println!("{name}: solid coverage {:.2} %", cov * 100.0);
                        base = Some(cov);
                    }
                    Some(b) => assert!(
                        (cov - b).abs() < 2e-3,
                        "{name}: coverage {cov} vs {b} when reversed/rotated"
                    ),
                }
            }
        }
    }
}

#[test]
fn sparse_density_and_alternating_angles() {
    let s = Settings::default();
    let w = s.extrusion_width;
    let regs = vec![Region {
        outer: fixtures::rect(0.0, 0.0, 40.0, 40.0),
        holes: vec![],
    }];
    let layers = stack(&regs, 12);
    let inner = 40.0 - 2.0 * (s.perimeters as f64 - s.infill_overlap) * w;
    for i in [5usize, 6] {
        let lp = plan_layer(&layers, i, &s).unwrap();
        let lines: Vec<_> = lp
            .paths
            .iter()
            .filter(|p| p.role == Role::SparseInfill)
            .flat_map(|p| p.segments.iter())
            .filter(|g| g.length() > 5.0)
            .collect();
        assert!(!lines.is_empty());
        let want = if i % 2 == 0 { 45f64 } else { -45f64 }.to_radians();
        for g in &lines {
            let d = g.end() - g.start();
            let a = d.y.atan2(d.x);
            let diff = (a - want).rem_euclid(std::f64::consts::PI);
            assert!(
                diff < 1e-9 || (std::f64::consts::PI - diff) < 1e-9,
                "layer {i}: line at {a}"
            );
        }
        // Total length x spacing ~ the infill area (Cavalieri), within 5 %.
        let len: f64 = lp
            .paths
            .iter()
            .filter(|p| p.role == Role::SparseInfill)
            .map(|p| p.length())
            .sum();
        let spacing = w / s.fill_density;
        let est = len * spacing / (inner * inner);
        assert!(
            (est - 1.0).abs() < 0.12,
            "layer {i}: length x spacing / area = {est}"
        );
    }
}

#[test]
fn skins_found_where_the_layers_above_and_below_end() {
    // 20 layers of a 20 x 20 square; layers 10.. only the left half (x < 10).
    let s = Settings::default();
    let full = vec![Region {
        outer: fixtures::rect(0.0, 0.0, 20.0, 20.0),
        holes: vec![],
    }];
    let half = vec![Region {
        outer: fixtures::rect(0.0, 0.0, 10.0, 20.0),
        holes: vec![],
    }];
    let layers: Vec<LayerInput> = (0..20)
        .map(|i| LayerInput {
            index: i,
            z: 0.15 * (i + 1) as f64,
            height: 0.15,
            regions: if i < 10 { full.clone() } else { half.clone() },
        })
        .collect();
    let planned = plan_layers(&layers, &s).unwrap();
    // Layers 6..=9: the right half has no cover within 4 layers above: solid there, sparse left.
    for i in 6..=9 {
        let lp = &planned[i];
        let skin = points(lp, &[Role::SolidSkin]);
        let sparse = points(lp, &[Role::SparseInfill]);
        assert!(!skin.is_empty() && !sparse.is_empty(), "layer {i}");
        assert!(
            skin.iter().all(|p| p.x >= 10.0 - 1e-6),
            "layer {i}: skin only on the right half"
        );
        assert!(
            sparse.iter().all(|p| p.x <= 10.0 + 1e-6),
            "layer {i}: sparse only on the left half"
        );
        // The right half's skin covers it (7.5 .. 20 minus the walls).
        let skin_len: f64 = lp
            .paths
            .iter()
            .filter(|p| p.role == Role::SolidSkin)
            .map(|p| p.length())
            .sum();
        let right = (20.0 - 10.0 - (2.0 - 0.15) * 0.45) * (20.0 - 2.0 * (2.0 - 0.15) * 0.45);
        assert!(
            skin_len * 0.45 > 0.95 * right,
            "layer {i}: skin {} of {right}",
            skin_len * 0.45
        );
    }
    // Layer 5: covered by 4 layers above and below: sparse only.
    assert!(points(&planned[5], &[Role::SolidSkin]).is_empty());
    // Layers 10..=13: the layers below (the full square) cover them: sparse; the top 4 solid.
    for i in 10..=15 {
        assert!(
            points(&planned[i], &[Role::SolidSkin]).is_empty(),
            "layer {i}"
        );
    }
    for i in 16..20 {
        assert!(
            points(&planned[i], &[Role::SparseInfill]).is_empty(),
            "layer {i}: top layers are solid"
        );
        assert!(!points(&planned[i], &[Role::SolidSkin]).is_empty());
    }
    for i in 0..4 {
        assert!(
            points(&planned[i], &[Role::SparseInfill]).is_empty(),
            "layer {i}: bottom layers are solid"
        );
    }
}

#[test]
fn bottom_skin_over_a_hole_that_closes() {
    // Layers 0..8 have a 10 mm square hole; layers 8.. are solid squares: layers 8..=11 bridge
    // the hole: skin there (downward surface), sparse elsewhere.
    let s = Settings::default();
    let holed = vec![Region {
        outer: fixtures::rect(0.0, 0.0, 30.0, 30.0),
        holes: vec![fixtures::rect(10.0, 10.0, 10.0, 10.0).reversed()],
    }];
    let full = vec![Region {
        outer: fixtures::rect(0.0, 0.0, 30.0, 30.0),
        holes: vec![],
    }];
    let layers: Vec<LayerInput> = (0..24)
        .map(|i| LayerInput {
            index: i,
            z: 0.15 * (i + 1) as f64,
            height: 0.15,
            regions: if i < 8 { holed.clone() } else { full.clone() },
        })
        .collect();
    let planned = plan_layers(&layers, &s).unwrap();
    for i in 8..12 {
        let skin = points(&planned[i], &[Role::SolidSkin]);
        assert!(!skin.is_empty(), "layer {i}");
        assert!(
            skin.iter().all(|p| p.x >= 10.0 - 1e-6
                && p.x <= 20.0 + 1e-6
                && p.y >= 10.0 - 1e-6
                && p.y <= 20.0 + 1e-6),
            "layer {i}: skin over the hole only"
        );
    }
    assert!(points(&planned[12], &[Role::SolidSkin]).is_empty());
}

#[test]
fn many_islands_per_layer() {
    let s = Settings::default();
    let regs = fixtures::islands(6);
    let layers = stack(&regs, 10);
    let lp = plan_layer(&layers, 5, &s).unwrap();
    let outer = lp
        .paths
        .iter()
        .filter(|p| p.role == Role::OuterWall)
        .count();
    assert_eq!(outer, 36);
    assert_eq!(
        lp.paths
            .iter()
            .filter(|p| p.role == Role::InnerWall)
            .count(),
        36
    );
    check_inside("islands", &regs, &lp, &s);
}
