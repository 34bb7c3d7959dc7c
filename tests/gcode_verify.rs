//! The verifier on our output (every limit holds), on tampered output (each limit catches its
//! defect), and on a peer's G-code.

mod gcode_support;

use gcode_support::*;
use nurbslice::config::Dialect;
use nurbslice::gcode::fixtures::{self, Fixture};
use nurbslice::gcode::{self, Firmware, VerifyOptions, VerifyReport};
use nurbslice::geom2d::{Contour, Point, Region, Segment};

fn check(f: &Fixture, text: &str, firmware: bool) -> VerifyReport {
    let p = gcode::parse(text).unwrap();
    let mut o = VerifyOptions::for_program(&p);
    if firmware {
        o.firmware = Some(Firmware::Marlin);
    }
    gcode::verify(&p, &|z| f.section(z), &o)
}

#[test]
fn our_output_holds_every_limit() {
    eprintln!(
        "{:<16} {:<7} {:>7} {:>5} {:>5} {:>5} {:>5} {:>5} {:>9} {:>8} {:>15} {:>7}",
        "fixture",
        "dialect",
        "bytes",
        "G0",
        "G1",
        "G2/3",
        "G5",
        "other",
        "wall_um",
        "fw_um",
        "flow",
        "g5max"
    );
    for f in fixtures::all() {
        for d in DIALECTS {
            let (text, st) = write(&f, d);
            let r = check(&f, &text, true);
            let wall = r.wall_deviation_um.unwrap();
            let fw = r.firmware_deviation_um.unwrap();
            let (lo, hi) = (r.flow_min.unwrap(), r.flow_max.unwrap());
            let c = st.counts;
            eprintln!(
                "{:<16} {:<7} {:>7} {:>5} {:>5} {:>5} {:>5} {:>5} {:>9.4} {:>8.2} {:>7.4}..{:<7.4} {:>7}",
                f.name,
                format!("{d:?}"),
                st.bytes,
                c.g0,
                c.g1,
                c.g2 + c.g3,
                c.g5,
                c.other,
                wall,
                fw,
                lo,
                hi,
                r.g5_ratio_max.map_or("-".into(), |x| format!("{x:.4}"))
            );
            assert!(r.ok(), "{} {d:?}:\n{r}", f.name);
            // Every wall is there.
            assert_eq!(r.uncovered_mm, 0.0, "{} {d:?}", f.name);
            // Deviation in the G-code itself: 1 um for marlin and arcs, the tolerance for lines.
            assert!(wall <= 1.0, "{} {d:?}: {wall}", f.name);
            // Every layer and every outer wall was looked at.
            assert_eq!(r.layers.len(), f.layers.len());
            assert!(r.layers.iter().all(|l| l.samples > 100 && l.contours >= 1));
            // Flow: 1 % outside G5, 5 % inside.
            if st.counts.g5 == 0 {
                assert!(lo >= 0.99 && hi <= 1.01, "{} {d:?}", f.name);
            } else {
                assert!(lo >= 0.95 && hi <= 1.05, "{} {d:?}", f.name);
            }
            assert!(r.max_sent_line <= 95);
        }
    }
}

#[test]
fn off_grid_geometry_keeps_the_micrometre() {
    // Placement and rotation put every centre, radius and end point off the 0.1 um grid, so
    // rounding (start, I J, end point) is exercised on every arc and G5.
    let mut worst = [0.0f64; 3];
    for (k, f) in fixtures::all().into_iter().enumerate() {
        let angle = 0.3 + 0.17 * k as f64;
        let mut g = f.clone();
        for l in &mut g.layers {
            for p in &mut l.paths {
                for s in &mut p.segments {
                    *s = s.rotated(angle);
                }
            }
        }
        for r in &mut g.regions {
            for c in std::iter::once(&mut r.outer).chain(r.holes.iter_mut()) {
                for s in &mut c.segments {
                    *s = s.rotated(angle);
                }
            }
        }
        for (i, d) in DIALECTS.into_iter().enumerate() {
            let job = nurbslice::gcode::Job::new(g.name, [100.123456789, 99.876543211, 0.0]);
            let (text, _) = write_with(&g, &settings(d), &job);
            let r = check(&g, &text, false);
            assert!(r.ok(), "{} {d:?}:\n{r}", g.name);
            worst[i] = worst[i].max(r.wall_deviation_um.unwrap());
            eprintln!("  {} {d:?}: {:.4} um", g.name, r.wall_deviation_um.unwrap());
        }
    }
    eprintln!(
        "off-grid worst wall deviation (um): marlin {:.3}, arcs {:.3}, lines {:.3}",
        worst[0], worst[1], worst[2]
    );
    assert!(worst.iter().all(|w| *w <= 1.0));
}

#[test]
fn firmware_deviation_matches_marlins_segmentation() {
    // Outer wall r = 9.775: under 72 mm of circumference, so 72 chords; chord error
    // r (1 - cos(pi/72)) = 9.30 um, and the small-angle rotation Marlin uses between corrections
    // shrinks the radius by up to 24 theta^4 / 24 r = 0.55 um more.
    let f = fixtures::cylinder(10.0, 2);
    let (text, _) = write(&f, Dialect::Marlin);
    let r = check(&f, &text, true);
    let fw = r.firmware_deviation_um.unwrap();
    let chord = 9.775 * (1.0 - (std::f64::consts::PI / 72.0).cos()) * 1000.0;
    assert!(fw >= chord - 0.01 && fw <= chord + 0.6, "{fw} vs {chord}");
    // G5: Marlin flattens with SIGMA 0.1 mm (L1) at the midpoint: tens of um, under 100.
    let f = fixtures::spline(2);
    let (text, _) = write(&f, Dialect::Marlin);
    let r = check(&f, &text, true);
    let fw = r.firmware_deviation_um.unwrap();
    assert!(fw > 5.0 && fw < 100.0, "{fw}");
    // The arcs dialect of the same walls runs closer to the curve.
    let (text, _) = write(&f, Dialect::Arcs);
    let fa = check(&f, &text, true).firmware_deviation_um.unwrap();
    assert!(fa < fw, "{fa} {fw}");
    // A firmware limit, when given, is enforced.
    let p = gcode::parse(&write(&f, Dialect::Marlin).0).unwrap();
    let mut o = VerifyOptions::for_program(&p);
    o.firmware = Some(Firmware::Marlin);
    o.max_firmware_deviation = Some(0.005);
    assert!(!gcode::verify(&p, &|z| f.section(z), &o).ok());
}

/// Replace the first line that starts with `prefix` (after `after`) using `edit`.
fn tamper(text: &str, after: &str, prefix: &str, edit: impl Fn(&str) -> String) -> String {
    let mut seen = false;
    let mut done = false;
    let mut out = String::new();
    for l in text.lines() {
        if l.starts_with(after) {
            seen = true;
        }
        if seen && !done && l.starts_with(prefix) {
            out.push_str(&edit(l));
            done = true;
        } else {
            out.push_str(l);
        }
        out.push('\n');
    }
    assert!(done, "nothing to tamper with");
    out
}

#[test]
fn each_limit_catches_its_defect() {
    let f = fixtures::plate_with_hole(2);
    let (text, _) = write(&f, Dialect::Marlin);
    assert!(check(&f, &text, false).ok());
    // The hole's arc wall moved 2 um off (radius grows through I).
    let t = tamper(&text, ";LAYER:1", "G2 ", |l| {
        let i = l.find(" I").unwrap();
        let end = l[i + 2..].find(' ').unwrap() + i + 2;
        let v: f64 = l[i + 2..end].parse().unwrap();
        format!("{} I{:.4}{}", &l[..i], v - 0.002, &l[end..])
    });
    let r = check(&f, &t, false);
    assert!(!r.ok());
    assert!(
        r.violations.iter().any(|v| v.what.contains("outer wall")),
        "{r}"
    );
    // 2 % too much filament on one line.
    let t = tamper(&text, ";TYPE:SKIN", "G1 X", |l| {
        let i = l.find(" E").unwrap();
        let end = l[i + 2..].find(' ').map_or(l.len(), |k| k + i + 2);
        let v: f64 = l[i + 2..end].parse().unwrap();
        format!("{} E{:.5}{}", &l[..i], v * 1.02, &l[end..])
    });
    let r = check(&f, &t, false);
    assert!(
        r.violations.iter().any(|v| v.what.contains("extrusion")),
        "{r}"
    );
    // A line too long for Marlin's buffer once numbered.
    let t = text.replacen("M107\n", &format!("M117 {}\n", "x".repeat(90)), 1);
    let r = check(&f, &t, false);
    assert!(
        r.violations.iter().any(|v| v.what.contains("characters")),
        "{r}"
    );
    // A G5 whose parameter speed varies 2x.
    let s = fixtures::spline(1);
    let (text, _) = write(&s, Dialect::Marlin);
    let t = tamper(&text, ";TYPE:WALL-INNER", "G5 ", |l| {
        // b1 pulled to 30 % of its distance from b0: slow start, fast finish.
        let i = l.find(" I").unwrap();
        let j = l.find(" J").unwrap();
        let p = l.find(" P").unwrap();
        let vi: f64 = l[i + 2..j].parse().unwrap();
        let vj: f64 = l[j + 2..p].parse().unwrap();
        format!("{} I{:.4} J{:.4}{}", &l[..i], vi * 0.3, vj * 0.3, &l[p..])
    });
    let r = check(&s, &t, false);
    assert!(
        r.violations
            .iter()
            .any(|v| v.what.contains("G5 parameter speed")),
        "{r}"
    );
    // The hole's outer wall printed as an inner wall: at the right distance wherever a wall is
    // printed, and only the coverage check sees that the hole has none.
    let (text, _) = write(&f, Dialect::Marlin);
    let mut t = String::new();
    let (mut layer1, mut in_outer, mut state) = (false, false, 0);
    for l in text.lines() {
        layer1 |= l.starts_with(";LAYER:1");
        if l.starts_with(";TYPE:") {
            in_outer = l == ";TYPE:WALL-OUTER";
        }
        let arc = l.starts_with("G2 ") || l.starts_with("G3 ");
        if layer1 && in_outer && arc && state == 0 {
            t.push_str(";TYPE:WALL-INNER\n");
            state = 1;
        } else if state == 1 && !arc {
            t.push_str(";TYPE:WALL-OUTER\n");
            state = 2;
        }
        t.push_str(l);
        t.push('\n');
    }
    assert_eq!(state, 2, "no arc wall to relabel");
    let r = check(&f, &t, false);
    assert!(
        !r.violations
            .iter()
            .any(|v| v.what.contains("from the exact contour offset")),
        "{r}"
    );
    // All of the hole (r = 5, 5 mm from the sides) and nothing else.
    let l1 = r.layers.iter().find(|l| l.index == 1).unwrap();
    let hole = std::f64::consts::TAU * 5.0;
    assert!((l1.uncovered_mm - hole).abs() < 1e-6, "{r}");
    assert!(r.layers.iter().filter(|l| l.uncovered_mm > 0.0).count() == 1);
    assert!(
        r.violations
            .iter()
            .any(|v| v.what.contains("has no outer wall")),
        "{r}"
    );
    // Walls where the model has no section.
    let p = gcode::parse(&write(&f, Dialect::Marlin).0).unwrap();
    let r = gcode::verify(&p, &|_| Vec::new(), &VerifyOptions::default());
    assert!(
        r.violations.iter().any(|v| v.what.contains("no section")),
        "{r}"
    );
}

#[test]
fn lines_dialect_is_held_to_its_tolerance() {
    let f = fixtures::cylinder(10.0, 1);
    let mut s = settings(Dialect::Lines);
    s.tolerance = 0.01;
    let (text, st) = write_with(&f, &s, &job(&f));
    let r = check(&f, &text, false);
    assert!(r.ok(), "{r}");
    let w = r.wall_deviation_um.unwrap();
    assert!(w > 1.0 && w <= 10.0, "{w}");
    // Coarser tolerance, fewer chords than at 1 um.
    let (_, fine) = write(&f, Dialect::Lines);
    assert!(st.counts.g1 < fine.counts.g1);
    // Held to 1 um it fails.
    let p = gcode::parse(&text).unwrap();
    let o = VerifyOptions {
        max_wall_deviation: 0.001,
        ..VerifyOptions::default()
    };
    assert!(!gcode::verify(&p, &|z| f.section(z), &o).ok());
}

#[test]
fn peer_gcode_is_read_and_measured() {
    // PrusaSlicer 2.5 with the shared profile, a 6 x 6 x 1.5 mm cube centred at (100, 100).
    let text = include_str!("data/gcode/prusa_cube_6mm.gcode");
    let p = gcode::parse(text).unwrap();
    assert_eq!(p.layers.len(), 10);
    assert!(p.counts.g1 > 300 && p.counts.g2 + p.counts.g3 + p.counts.g5 == 0);
    let sq = |a: f64, b: f64| {
        let c = [
            Point::new(a, a),
            Point::new(b, a),
            Point::new(b, b),
            Point::new(a, b),
        ];
        Contour::new(
            (0..4)
                .map(|i| Segment::line(c[i], c[(i + 1) % 4]))
                .collect(),
        )
    };
    let cube = vec![Region {
        outer: sq(97.0, 103.0),
        holes: vec![],
    }];
    let r = gcode::verify(
        &p,
        &|z| {
            if (0.0..=1.5).contains(&z) {
                cube.clone()
            } else {
                vec![]
            }
        },
        &VerifyOptions::default(),
    );
    eprintln!("{r}");
    assert_eq!(r.layers.len(), 10);
    assert!(r.layers.iter().all(|l| l.wall_deviation_um.is_some()));
    // Flat faces: the mesh is exact, and so are its external perimeters (at w/2 from the
    // sides, w from its ;WIDTH:). Curved faces are where a mesh slicer loses.
    let w = r.wall_deviation_um.unwrap();
    assert!(w < 1.0, "{w}");
    // Its external perimeters are all there.
    assert_eq!(r.uncovered_mm, 0.0, "{r}");
}
