//! Bad and near-degenerate input: clear errors naming the layer, never a panic.

use nurbslice::config::Settings;
use nurbslice::geom2d::{Arc, Contour, Point, Region, Segment};
use nurbslice::toolpath::{LayerInput, PlanError, Role, fixtures, plan_layers};

fn one(regions: Vec<Region>, index: usize) -> Vec<LayerInput> {
    vec![LayerInput {
        index,
        z: 1.5,
        height: 0.15,
        regions,
    }]
}

fn p(x: f64, y: f64) -> Point {
    Point::new(x, y)
}

#[test]
fn open_contour_is_an_error_naming_layer_and_contour() {
    let mut c = fixtures::rect(0.0, 0.0, 10.0, 10.0);
    c.segments.pop();
    let e = plan_layers(
        &one(
            vec![Region {
                outer: c,
                holes: vec![],
            }],
            7,
        ),
        &Settings::default(),
    )
    .unwrap_err();
    assert!(
        matches!(
            e,
            PlanError::BadContour {
                layer: 7,
                region: 0,
                contour: 0,
                ..
            }
        ),
        "{e}"
    );
    let msg = e.to_string();
    assert!(
        msg.contains("layer 7") && msg.contains("not closed"),
        "{msg}"
    );
}

#[test]
fn non_finite_coordinates_are_an_error() {
    let mut c = fixtures::rect(0.0, 0.0, 10.0, 10.0);
    c.segments[1] = Segment::line(p(10.0, 0.0), p(f64::NAN, 10.0));
    let hole = fixtures::rect(2.0, 2.0, 2.0, 2.0).reversed();
    let e = plan_layers(
        &one(
            vec![
                Region {
                    outer: fixtures::rect(20.0, 0.0, 5.0, 5.0),
                    holes: vec![],
                },
                Region {
                    outer: c,
                    holes: vec![hole],
                },
            ],
            3,
        ),
        &Settings::default(),
    )
    .unwrap_err();
    assert!(
        matches!(
            e,
            PlanError::BadContour {
                layer: 3,
                region: 1,
                contour: 0,
                ..
            }
        ),
        "{e}"
    );
}

#[test]
fn bad_settings_are_an_error() {
    let s = Settings {
        extrusion_width: 0.0,
        ..Settings::default()
    };
    assert!(matches!(
        plan_layers(&one(fixtures::disc(5.0), 0), &s),
        Err(PlanError::Settings(_))
    ));
}

#[test]
fn near_degenerate_shapes_plan_without_panic() {
    let s = Settings::default();
    let mut shapes: Vec<(&str, Vec<Region>)> = Vec::new();
    // Smaller than one line width: nothing to print, no error.
    shapes.push(("speck", fixtures::disc(0.05)));
    // Zero-length segments and repeated points.
    shapes.push((
        "repeated points",
        vec![Region {
            outer: fixtures::polygon(&[
                p(0.0, 0.0),
                p(0.0, 0.0),
                p(10.0, 0.0),
                p(10.0, 10.0),
                p(10.0, 10.0),
                p(0.0, 10.0),
            ]),
            holes: vec![],
        }],
    ));
    // Two holes touching each other tangentially, and a hole tangent to the outer.
    shapes.push((
        "tangent holes",
        vec![Region {
            outer: fixtures::circle(0.0, 0.0, 10.0, 0.0),
            holes: vec![
                fixtures::circle(-3.0, 0.0, 3.0, 0.0).reversed(),
                fixtures::circle(3.0, 0.0, 3.0, 0.0).reversed(),
                fixtures::circle(0.0, 8.0, 2.0, 0.0).reversed(),
            ],
        }],
    ));
    // Hair-thin sliver (0.01 mm) and a needle triangle.
    shapes.push((
        "sliver",
        vec![Region {
            outer: fixtures::rect(0.0, 0.0, 10.0, 0.01),
            holes: vec![],
        }],
    ));
    shapes.push((
        "needle",
        vec![Region {
            outer: fixtures::polygon(&[p(0.0, 0.0), p(30.0, 0.5), p(0.0, 1.0)]),
            holes: vec![],
        }],
    ));
    // A tiny arc segment (1e-8 rad) in a loop, and islands 1 um apart.
    shapes.push((
        "tiny arc",
        vec![Region {
            outer: Contour::new(vec![
                Segment::line(p(0.0, 0.0), p(10.0, 0.0)),
                Segment::Arc(Arc::new(
                    p(10.0, 5.0),
                    5.0,
                    -std::f64::consts::FRAC_PI_2,
                    std::f64::consts::PI,
                )),
                Segment::line(p(10.0, 10.0), p(0.0, 10.0)),
                Segment::line(p(0.0, 10.0), p(0.0, 0.0)),
            ]),
            holes: vec![],
        }],
    ));
    shapes.push(("islands 1 um apart", fixtures::near_touching(0.001)));
    // Wrong orientations (outer clockwise, hole counter-clockwise) are normalised.
    shapes.push((
        "wrong orientation",
        vec![Region {
            outer: fixtures::rect(0.0, 0.0, 10.0, 10.0).reversed(),
            holes: vec![fixtures::rect(3.0, 3.0, 4.0, 4.0)],
        }],
    ));
    for (name, regs) in shapes {
        let layers: Vec<LayerInput> = (0..6)
            .map(|i| LayerInput {
                index: i,
                z: 0.15 * i as f64,
                height: 0.15,
                regions: regs.clone(),
            })
            .collect();
        let out = plan_layers(&layers, &s);
        assert!(out.is_ok(), "{name}: {:?}", out.err());
        let out = out.unwrap();
        for lp in &out {
            for path in &lp.paths {
                for g in &path.segments {
                    assert!(g.start().is_finite() && g.end().is_finite(), "{name}");
                }
            }
        }
        if name == "wrong orientation" {
            assert_eq!(
                out[3]
                    .paths
                    .iter()
                    .filter(|p| p.role == Role::OuterWall)
                    .count(),
                2
            );
        }
        if name == "speck" || name == "sliver" {
            assert!(
                out[3]
                    .paths
                    .iter()
                    .all(|p| !p.role.is_extrusion() || p.role == Role::GapFill),
                "{name}"
            );
        }
    }
}
