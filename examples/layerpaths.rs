//! Debug helper: `layerpaths FILE Z X Y [INDEX]` plans the layer at model height Z (one layer, default
//! profile) and prints every outer-wall path passing within 0.5 mm of (X, Y), segment by segment.
use nurbslice::geom2d::Point;
use nurbslice::slice::Slicer;
use nurbslice::toolpath::{LayerInput, Role, plan_layer};

fn main() {
    let a: Vec<String> = std::env::args().collect();
    let model = nurbslice::step::load(std::path::Path::new(&a[1])).expect("load");
    let slicer = Slicer::new(&model);
    let z: f64 = a[2].parse().unwrap();
    let q = Point::new(a[3].parse().unwrap(), a[4].parse().unwrap());
    let s = nurbslice::config::Settings::default();
    let regions =
        nurbslice::cli::pipeline::regions_at(&slicer, z, s.tolerance, s.merge_gap).unwrap();
    let index: usize = a.get(5).map_or(0, |x| x.parse().unwrap());
    let layers = vec![LayerInput {
        index,
        z,
        height: s.layer_height,
        regions,
    }];
    let lp = plan_layer(&layers, 0, &s).unwrap();
    for p in &lp.paths {
        if p.role != Role::OuterWall || !p.segments.iter().any(|g| g.distance(q) < 0.5) {
            continue;
        }
        println!("outer wall path, {} segments", p.segments.len());
        for g in &p.segments {
            println!("  {g:?}");
        }
    }
}
