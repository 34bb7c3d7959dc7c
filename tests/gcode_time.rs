//! The header's time estimate against the Marlin-like planner simulation, and what the
//! simulated firmware makes of G5 feeds.

mod gcode_support;

use gcode_support::*;
use nurbslice::config::{Dialect, G5Feed};
use nurbslice::gcode::estimate::estimate_program;
use nurbslice::gcode::fixtures;
use nurbslice::gcode::marlin::{self, Block};
use nurbslice::gcode::planner::{self, MachineModel};
use nurbslice::gcode::{self, MoveKind, g5};
use nurbslice::geom2d::Segment;

#[test]
fn estimate_is_within_ten_percent_of_the_planner_simulation() {
    let mut jobs = fixtures::all();
    jobs.push(fixtures::cylinder(30.0, 12));
    jobs.push(fixtures::ellipse_spline(12));
    jobs.push(fixtures::boxed(40.0, 30.0, 12));
    let m = MachineModel::default();
    let mut worst: f64 = 0.0;
    for f in &jobs {
        for d in DIALECTS {
            let (text, st) = write(f, d);
            let p = gcode::parse(&text).unwrap();
            let sim = planner::simulate(&p, &m);
            let err = st.estimated_seconds / sim.seconds - 1.0;
            eprintln!(
                "{:<16} {:<7} estimate {:>8.2} s  simulation {:>8.2} s ({} blocks)  {:+.2} %",
                f.name,
                format!("{d:?}"),
                st.estimated_seconds,
                sim.seconds,
                sim.blocks,
                err * 100.0
            );
            assert!(err.abs() <= 0.10, "{} {d:?}: {err}", f.name);
            worst = worst.max(err.abs());
            // The same model on the parsed file gives the header's number.
            let again = estimate_program(&p, &m);
            assert!(
                (again / st.estimated_seconds - 1.0).abs() < 0.01,
                "{} {d:?}: {again} vs {}",
                f.name,
                st.estimated_seconds
            );
        }
    }
    eprintln!("worst estimate error {:.2} %", worst * 100.0);
}

fn g5_blocks(text: &str, defect: bool) -> Vec<(Block, f64)> {
    let p = gcode::parse(text).unwrap();
    let mut out = Vec::new();
    for (i, mv) in p.moves.iter().enumerate() {
        if mv.kind != MoveKind::Bezier || !mv.is_extrusion() {
            continue;
        }
        let Some(Segment::Cubic(c)) = mv.path else {
            panic!()
        };
        let mut blocks = Vec::new();
        marlin::expand(mv, i, defect, &mut blocks);
        let (lo, hi) = g5::speed_range(&c, 0.0, 1.0);
        // The speed the writer wanted: F |B'| under compensation.
        let wanted = mv.feed / 60.0 * (lo * hi).sqrt();
        out.extend(blocks.into_iter().map(|b| (b, wanted)));
    }
    out
}

#[test]
fn compensated_g5_runs_at_the_requested_speed_on_marlin_2() {
    for f in [fixtures::spline(2), fixtures::ellipse_spline(2)] {
        let (text, _) = write(&f, Dialect::Marlin);
        let blocks = g5_blocks(&text, true);
        assert!(blocks.len() > 100);
        let mut worst: f64 = 0.0;
        for (b, wanted) in &blocks {
            let r = b.real_speed() / wanted;
            worst = worst.max((r - 1.0).abs());
        }
        eprintln!(
            "{}: {} G5 blocks, speed within {:.2} % of requested",
            f.name,
            blocks.len(),
            worst * 100.0
        );
        assert!(worst <= 0.05, "{} {worst}", f.name);
    }
}

#[test]
fn plain_g5_feed_runs_far_too_fast_on_marlin_2() {
    let f = fixtures::spline(1);
    let mut s = settings(Dialect::Marlin);
    s.g5_feed = G5Feed::Plain;
    let (text, _) = write_with(&f, &s, &job(&f));
    let p = gcode::parse(&text).unwrap();
    let mut ratios = Vec::new();
    for (i, mv) in p.moves.iter().enumerate() {
        if mv.kind == MoveKind::Bezier && mv.is_extrusion() {
            let mut blocks = Vec::new();
            marlin::expand(mv, i, true, &mut blocks);
            for b in blocks {
                ratios.push(b.real_speed() / (mv.feed / 60.0));
            }
        }
    }
    let min = ratios.iter().copied().fold(f64::INFINITY, f64::min);
    // The lobed loop's pieces are about 5 mm long: |B'| ~ 5 mm per unit t.
    assert!(min > 3.0, "{min}");
    // Without the defect (Marlin 1.1, or g5_feed = plain for such firmware) F is mm/min.
    let blocks = g5_blocks(&text, false);
    for (b, _) in blocks {
        assert!((b.real_speed() / b.feed - 1.0).abs() < 1e-9);
    }
}

#[test]
fn quarter_circle_g5_runs_about_fifteen_times_too_fast_uncompensated() {
    // The note's example: a 10 mm-radius quarter circle as one G5, F1800.
    let k = 0.5522847498 * 10.0;
    let text = format!("G1 X10 Y0 F1800\nG5 I0 J{k:.4} P{k:.4} Q0 X0 Y10 E1\n");
    let p = gcode::parse(&text).unwrap();
    let mut blocks = Vec::new();
    marlin::expand(&p.moves[1], 1, true, &mut blocks);
    let mean = blocks.iter().map(|b| b.real_speed()).sum::<f64>() / blocks.len() as f64 / 30.0;
    assert!(mean > 13.0 && mean < 18.0, "{mean}");
}

#[test]
fn simulation_of_a_single_line_is_the_closed_form() {
    let p = gcode::parse("G1 X100 Y0 F3000\n").unwrap();
    let m = MachineModel::default();
    let t = planner::simulate(&p, &m).seconds;
    // 100 mm at 50 mm/s, a = 1000: two 0.05 s ramps (2.5 mm) and 97.5 mm cruising.
    assert!((t - (0.1 + 97.5 / 50.0)).abs() < 1e-3, "{t}");
    assert!((estimate_program(&p, &m) - t).abs() < 1e-3);
}
