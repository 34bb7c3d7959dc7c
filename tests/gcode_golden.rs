//! Golden tests: which commands each shape becomes, the header and the per-layer comments.

mod gcode_support;

use gcode_support::*;
use nurbslice::config::{Dialect, G5Feed};
use nurbslice::gcode::fixtures::{self, HEIGHT};
use nurbslice::gcode::{self, Feature, Move, MoveKind, Program, g5};
use nurbslice::geom2d::{Point, Segment, Vec2};
use std::f64::consts::TAU;

fn walls(p: &Program) -> Vec<&Move> {
    p.moves
        .iter()
        .filter(|m| {
            m.is_extrusion() && matches!(m.feature, Feature::WallOuter | Feature::WallInner)
        })
        .collect()
}

#[test]
fn cylinder_walls_are_one_full_circle_arc_per_loop() {
    let f = fixtures::cylinder(10.0, 3);
    for d in [Dialect::Marlin, Dialect::Arcs] {
        let (text, stats) = write(&f, d);
        let p = gcode::parse(&text).unwrap();
        let w = walls(&p);
        assert_eq!(w.len(), f.loops_per_layer * f.layers.len(), "{d:?}");
        for (k, m) in w.iter().enumerate() {
            assert_eq!(m.kind, MoveKind::ArcCcw);
            let Some(Segment::Arc(a)) = m.path else {
                panic!()
            };
            assert!((a.sweep - TAU).abs() < 1e-12, "full circle");
            // X Y written equal to the start: Marlin's full-circle form.
            assert_eq!(m.from[..2], m.to[..2]);
            let r = if k % 2 == 0 {
                10.0 - 0.225
            } else {
                10.0 - 0.675
            };
            assert!((a.radius - r).abs() < 1.5e-4, "{}", a.radius);
            assert!((a.center - Point::new(100.0, 100.0)).hypot() < 1.5e-4);
        }
        assert_eq!(stats.counts.g5, 0);
        assert_eq!(stats.counts.g2 + stats.counts.g3, w.len());
        assert!(!stats.has_g5 && stats.warning.is_none());
        assert!(!text.contains("REQUIRES"));
    }
    // Lines: chords only.
    let (_, stats) = write(&f, Dialect::Lines);
    assert_eq!(stats.counts.g2 + stats.counts.g3 + stats.counts.g5, 0);
}

#[test]
fn box_is_lines_only_in_every_dialect() {
    let f = fixtures::boxed(20.0, 14.0, 3);
    for d in DIALECTS {
        let (text, stats) = write(&f, d);
        assert_eq!(
            stats.counts.g2 + stats.counts.g3 + stats.counts.g5,
            0,
            "{d:?}"
        );
        let p = gcode::parse(&text).unwrap();
        let w = walls(&p);
        // Four sides per loop.
        assert_eq!(w.len(), 4 * f.loops_per_layer * f.layers.len(), "{d:?}");
        assert!(w.iter().all(|m| m.kind == MoveKind::Linear));
    }
}

/// The uniform cubic B-spline with cyclic de Boor points `d`, by its basis functions.
fn bspline_eval(d: &[Point], i: usize, t: f64) -> Point {
    let n = d.len();
    let b = [
        (1.0 - t).powi(3) / 6.0,
        (3.0 * t.powi(3) - 6.0 * t * t + 4.0) / 6.0,
        (-3.0 * t.powi(3) + 3.0 * t * t + 3.0 * t + 1.0) / 6.0,
        t.powi(3) / 6.0,
    ];
    let mut p = Vec2::ZERO;
    for (k, w) in b.iter().enumerate() {
        p += d[(i + n - 1 + k) % n].to_vec2() * *w;
    }
    p.to_point()
}

#[test]
fn spline_walls_are_g5_with_the_bspline_bezier_control_points() {
    let f = fixtures::spline(3);
    let d = fixtures::lobed_points();
    let pieces = fixtures::uniform_bspline_pieces(&d);
    // The pieces are the B-spline (independent evaluation through its basis).
    for (i, c) in pieces.iter().enumerate() {
        for k in 0..=10 {
            let t = k as f64 / 10.0;
            assert!((c.eval(t) - bspline_eval(&d, i, t)).hypot() < 1e-12);
        }
        assert!(g5::speed_ratio(c, 0.0, 1.0) <= g5::SPEED_RATIO_TARGET);
    }
    let (text, stats) = write(&f, Dialect::Marlin);
    let p = gcode::parse(&text).unwrap();
    let outer: Vec<&Move> = walls(&p)
        .into_iter()
        .filter(|m| m.feature == Feature::WallOuter)
        .collect();
    assert_eq!(outer.len(), pieces.len() * f.layers.len());
    let shift = Vec2::new(PLACEMENT[0], PLACEMENT[1]);
    for (k, m) in outer.iter().enumerate() {
        assert_eq!(m.kind, MoveKind::Bezier);
        let Some(Segment::Cubic(c)) = m.path else {
            panic!()
        };
        let want = pieces[k % pieces.len()];
        for j in 0..4 {
            // Each control point is the rounded start plus a rounded offset: within 2 x 0.71 q.
            let e = (c.p[j] - (want.p[j] + shift)).hypot();
            assert!(e <= 1.5e-4, "piece {k} point {j}: {e}");
        }
    }
    assert!(stats.has_g5);
    assert!(text.contains("\n;REQUIRES: BEZIER_CURVE_SUPPORT\n"));
    let w = stats.warning.as_deref().unwrap();
    assert!(w.contains("BEZIER_CURVE_SUPPORT") && w.contains("arcs") && !w.contains('\n'));
    // The arcs dialect has neither G5 nor the requirement.
    let (text, stats) = write(&f, Dialect::Arcs);
    assert_eq!(stats.counts.g5, 0);
    assert!(stats.counts.g2 + stats.counts.g3 > 0);
    assert!(!text.contains("REQUIRES") && stats.warning.is_none());
}

#[test]
fn uneven_cubics_become_speed_uniform_g5() {
    let f = fixtures::ellipse_spline(2);
    let (text, stats) = write(&f, Dialect::Marlin);
    let p = gcode::parse(&text).unwrap();
    let g5s: Vec<&Move> = p
        .moves
        .iter()
        .filter(|m| m.kind == MoveKind::Bezier)
        .collect();
    assert!(g5s.len() > 24 * 2, "split or refitted: {}", g5s.len());
    for m in &g5s {
        let Some(Segment::Cubic(c)) = m.path else {
            panic!()
        };
        let r = g5::speed_ratio(&c, 0.0, 1.0);
        assert!(r <= 1.05, "line {}: ratio {r}", m.line);
        assert!(c.length() >= g5::MIN_G5_LENGTH * 0.99);
    }
    assert!(stats.g5_refitted > 0);
}

#[test]
fn g5_feed_is_compensated_for_the_marlin_defect_or_plain() {
    let f = fixtures::spline(2);
    let s = settings(Dialect::Marlin);
    let wanted = [
        s.first_layer_speed,
        s.external_perimeter_speed,
        s.perimeter_speed,
    ];
    for mode in [G5Feed::Compensate, G5Feed::Plain] {
        let mut s = settings(Dialect::Marlin);
        s.g5_feed = mode;
        let (text, _) = write_with(&f, &s, &job(&f));
        let p = gcode::parse(&text).unwrap();
        let mut n = 0;
        for m in p.moves.iter().filter(|m| m.kind == MoveKind::Bezier) {
            let Some(Segment::Cubic(c)) = m.path else {
                panic!()
            };
            let (lo, hi) = g5::speed_range(&c, 0.0, 1.0);
            let v = match mode {
                // Marlin 2.x runs F in units of t: F |B'| mm/min.
                G5Feed::Compensate => m.feed * (lo * hi).sqrt() / 60.0,
                G5Feed::Plain => m.feed / 60.0,
            };
            assert!(
                wanted.iter().any(|w| (v / w - 1.0).abs() < 1e-4),
                "line {}: {v} mm/s",
                m.line
            );
            n += 1;
        }
        assert!(n > 0);
        assert_eq!(text.contains("compensated"), mode == G5Feed::Compensate);
    }
}

#[test]
fn header_layers_and_comments() {
    let f = fixtures::plate_with_hole(3);
    let (text, stats) = write(&f, Dialect::Marlin);
    let p = gcode::parse(&text).unwrap();
    for key in [
        "FLAVOR",
        "TIME",
        "Filament used",
        "Layer height",
        "LAYER_COUNT",
        "DIALECT",
        "TOLERANCE",
    ] {
        assert!(p.header_value(key).is_some(), "{key}");
    }
    assert_eq!(p.header_value("FLAVOR"), Some("Marlin"));
    assert_eq!(p.header_value("LAYER_COUNT"), Some("3"));
    assert_eq!(p.placement, Some(PLACEMENT));
    let t: f64 = p.header_value("TIME").unwrap().parse().unwrap();
    assert!((t - stats.estimated_seconds).abs() <= 0.5);
    let fil = p.header_value("Filament used").unwrap();
    let m: f64 = fil.trim_end_matches('m').trim().parse().unwrap();
    assert!((m * 1000.0 - stats.filament_mm).abs() < 0.01);
    // Filament used = the sum of the E of the extrusion moves.
    let e: f64 = p
        .moves
        .iter()
        .filter(|m| m.is_extrusion())
        .map(|m| m.e)
        .sum();
    assert!(
        (e - stats.filament_mm).abs() < 1e-6,
        "{e} {}",
        stats.filament_mm
    );
    assert!(stats.filament_grams > 0.0);
    assert_eq!(p.layers.len(), 3);
    for (i, l) in p.layers.iter().enumerate() {
        assert_eq!(l.index, i as i64);
        assert!((l.z.unwrap() - (i + 1) as f64 * HEIGHT).abs() < 1e-9);
        assert_eq!(l.height, Some(HEIGHT));
    }
    for tag in [
        ";LAYER_CHANGE",
        ";TYPE:WALL-OUTER",
        ";TYPE:SKIN",
        ";TIME_ELAPSED:",
        ";WIDTH:0.45",
    ] {
        assert!(text.contains(tag), "{tag}");
    }
    // Full settings at the end.
    assert_eq!(p.setting("layer_height"), Some("0.15"));
    assert_eq!(p.setting("dialect"), Some("marlin"));
    assert!(p.setting("start_gcode").unwrap().contains("\\n"));
}

#[test]
fn machine_control_heating_retraction_fan_and_first_layer() {
    let f = fixtures::cylinder(10.0, 3);
    let mut s = settings(Dialect::Marlin);
    s.retract_lift = 0.4;
    s.temperature = 205.0;
    s.first_layer_temperature = 215.0;
    s.start_gcode = "G28 ; home\nG1 Z5 F3000\n".into();
    let (text, _) = write_with(&f, &s, &job(&f));
    let lines: Vec<&str> = text.lines().collect();
    let pos = |w: &str| lines.iter().position(|l| l.starts_with(w));
    // Heating added before a template that has none, and before the first move.
    let first_move = pos("G0 ").unwrap();
    assert!(pos("M190 S60").unwrap() < pos("G28").unwrap());
    assert!(pos("M109 S215").unwrap() < first_move);
    // Second layer: print temperature and fan.
    let l1 = pos(";LAYER:1").unwrap();
    assert!(pos("M104 S205").unwrap() > l1);
    assert!(pos("M106 S255").unwrap() > l1);
    // G90 then M83 (G90 would reset E to absolute).
    assert!(pos("M83").unwrap() > pos("G90").unwrap());
    let p = gcode::parse(&text).unwrap();
    // Retractions are undone before the next extrusion; z-hop travels at z + 0.4.
    let mut net = 0.0;
    let mut hop = false;
    for m in &p.moves {
        if m.path.is_none() && m.e != 0.0 {
            net += m.e;
            assert!(net.abs() < 1e-9 || (net + s.retract_length).abs() < 1e-9);
        }
        if m.is_extrusion() {
            assert!(
                net.abs() < 1e-9,
                "line {}: extruding while retracted",
                m.line
            );
        }
        if let (MoveKind::Rapid, Some(_), Some(layer)) = (m.kind, m.path, m.layer) {
            let z = p.layers[layer].z.unwrap();
            if (m.from[2] - z - 0.4).abs() < 1e-9 {
                hop = true;
            }
        }
    }
    assert!(hop, "some travel is lifted");
    // First layer at first-layer speed (20 mm/s = F1200), later layers faster.
    for m in p.moves.iter().filter(|m| m.is_extrusion()) {
        let layer = m.layer.unwrap();
        if layer == 0 {
            assert!(m.feed <= 1200.0 + 1e-9, "line {}", m.line);
        }
    }
    assert!(
        p.moves
            .iter()
            .any(|m| m.is_extrusion() && m.layer == Some(1) && m.feed > 1200.0)
    );
}

#[test]
fn absolute_and_relative_e_feed_the_same_filament() {
    let f = fixtures::ellipse_spline(2);
    let mut s = settings(Dialect::Marlin);
    let (rel, _) = write_with(&f, &s, &job(&f));
    s.use_relative_e_distances = false;
    let (abs, _) = write_with(&f, &s, &job(&f));
    assert!(abs.contains("\nM82\n") && rel.contains("\nM83\n"));
    let a = gcode::parse(&abs).unwrap();
    let r = gcode::parse(&rel).unwrap();
    let ea: Vec<f64> = a
        .moves
        .iter()
        .filter(|m| m.path.is_some())
        .map(|m| m.e)
        .collect();
    let er: Vec<f64> = r
        .moves
        .iter()
        .filter(|m| m.path.is_some())
        .map(|m| m.e)
        .collect();
    assert_eq!(ea.len(), er.len());
    // Each side is within 2e-4 of the exact amount (rounding to 0.01 % of the amount, plus the
    // carried remainder in relative mode, or the previous rounding in absolute mode).
    for (x, y) in ea.iter().zip(&er) {
        assert!((x - y).abs() <= 4e-4 * y.abs() + 2e-9, "{x} {y}");
    }
    let (sa, sr): (f64, f64) = (ea.iter().sum(), er.iter().sum());
    assert!((sa - sr).abs() < 1e-6, "totals {sa} {sr}");
}

#[test]
fn bad_templates_and_settings_are_errors_and_write_nothing() {
    let f = fixtures::boxed(10.0, 10.0, 1);
    let mut s = settings(Dialect::Marlin);
    s.start_gcode = "M104 S{hotend}\n".into();
    let mut out = Vec::new();
    let e = gcode::write_gcode(&f.layers, &s, &job(&f), &mut out).unwrap_err();
    assert!(e.to_string().contains("hotend"), "{e}");
    assert!(out.is_empty());
    s.start_gcode = "G1 X1 X2\n".into();
    let e = gcode::write_gcode(&f.layers, &s, &job(&f), &mut out).unwrap_err();
    assert!(e.to_string().contains("start G-code template"), "{e}");
    s = settings(Dialect::Marlin);
    s.filament_diameter = 0.0;
    let e = gcode::write_gcode(&f.layers, &s, &job(&f), &mut out).unwrap_err();
    assert!(e.to_string().contains("filament_diameter"), "{e}");
    let mut bad = f.layers.clone();
    bad[0].paths[0].segments[0] = Segment::line(Point::new(f64::NAN, 0.0), Point::new(1.0, 1.0));
    let e = gcode::write_gcode(&bad, &settings(Dialect::Marlin), &job(&f), &mut out).unwrap_err();
    assert!(e.to_string().contains("not a finite"), "{e}");
    assert!(out.is_empty());
}

/// The dialect conversion runs for several layers at a time in parallel ahead of the writer:
/// the text must not depend on the number of threads (nor on where the layer groups end: the
/// 40-layer fixtures span several groups of 4 x threads layers).
#[test]
fn output_is_the_same_on_one_and_on_two_threads() {
    let one = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .unwrap();
    let two = rayon::ThreadPoolBuilder::new()
        .num_threads(2)
        .build()
        .unwrap();
    for base in [
        fixtures::spline(40),
        fixtures::ellipse_spline(40),
        fixtures::plate_with_hole(40),
    ] {
        for d in [Dialect::Marlin, Dialect::Arcs, Dialect::Lines] {
            let a = one.install(|| write(&base, d).0);
            let b = two.install(|| write(&base, d).0);
            assert!(
                a.lines().count() > 400,
                "{} {d:?}: too small a job",
                base.name
            );
            assert_eq!(a, b, "{} {d:?}", base.name);
        }
    }
}
