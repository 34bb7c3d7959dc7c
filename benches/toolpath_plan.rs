//! Toolpath planning time per layer on synthetic layers (run: `cargo bench --bench toolpath_plan`
//! or `scripts/bench_toolpath.sh`). Prints one line per fixture: ms per layer planned one by
//! one (one thread) and through `plan_layers` (rayon, all cores), for a 30-layer stack whose
//! first and last 4 layers are solid.

use nurbslice::config::Settings;
use nurbslice::geom2d::Region;
use nurbslice::toolpath::{LayerInput, fixtures, plan_layer, plan_layers};
use std::time::Instant;

const LAYERS: usize = 30;
const REPEATS: usize = 3;

fn stack(regions: &[Region]) -> Vec<LayerInput> {
    (0..LAYERS)
        .map(|i| LayerInput {
            index: i,
            z: 0.15 * (i + 1) as f64,
            height: 0.15,
            regions: regions.to_vec(),
        })
        .collect()
}

fn main() {
    let s = Settings::default();
    let cases: Vec<(&str, Vec<Region>)> = vec![
        ("disc r20", fixtures::disc(20.0)),
        (
            "plate 100x80, 48 holes",
            fixtures::plate_with_holes(100.0, 80.0, 8, 6, 3.0),
        ),
        ("comb 40 teeth", fixtures::comb(40, 120.0, 1.2)),
        ("islands 8x8", fixtures::islands(8)),
        ("ellipse (cubics)", fixtures::ellipse_cubics(40.0, 25.0)),
        ("b-spline blob + holes", fixtures::blob_with_holes()),
    ];
    println!(
        "{:<26} {:>10} {:>14} {:>14} {:>10}",
        "fixture", "paths/lyr", "ms/layer 1thr", "ms/layer par", "threads"
    );
    for (name, regs) in cases {
        let layers = stack(&regs);
        let mut best_seq = f64::INFINITY;
        let mut best_par = f64::INFINITY;
        let mut paths = 0;
        for _ in 0..REPEATS {
            let t = Instant::now();
            let mut n = 0;
            for i in 0..LAYERS {
                n += plan_layer(&layers, i, &s).expect("plan").paths.len();
            }
            best_seq = best_seq.min(t.elapsed().as_secs_f64());
            paths = n / LAYERS;
            let t = Instant::now();
            let out = plan_layers(&layers, &s).expect("plan");
            best_par = best_par.min(t.elapsed().as_secs_f64());
            assert_eq!(out.len(), LAYERS);
        }
        println!(
            "{:<26} {:>10} {:>14.2} {:>14.2} {:>10}",
            name,
            paths,
            best_seq * 1e3 / LAYERS as f64,
            best_par * 1e3 / LAYERS as f64,
            rayon::current_num_threads()
        );
    }
}
