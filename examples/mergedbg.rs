//! Debug helper: `cargo run --release --example mergedbg -- FILE Z` prints the regions of each
//! solid at model height Z, the gap fills between solids and the merged material.
use nurbslice::geom2d::Segment;
use nurbslice::slice::Slicer;

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let model = nurbslice::step::load(std::path::Path::new(&args[1])).expect("load");
    let slicer = Slicer::new(&model);
    let z: f64 = args[2].parse().unwrap();
    let tol = 0.001;
    let secs = slicer
        .section(z, &nurbslice::slice::SliceOptions { tolerance: tol })
        .unwrap();
    for s in &secs {
        println!(
            "solid #{} inst {}: {} contours",
            s.solid,
            s.instance,
            s.contours.len()
        );
        for c in &s.contours {
            let b = c.bbox();
            let kinds: Vec<&str> = c
                .segments
                .iter()
                .map(|g| match g {
                    Segment::Line(_) => "L",
                    Segment::Arc(_) => "A",
                    Segment::Cubic(_) => "C",
                })
                .collect();
            println!(
                "   area {:.6} bbox ({:.4},{:.4})-({:.4},{:.4}) {}",
                c.signed_area(),
                b.min.x,
                b.min.y,
                b.max.x,
                b.max.y,
                kinds.join("")
            );
        }
    }
    let m = nurbslice::slice::material(&secs, tol, 0.049);
    println!("material: {} regions", m.len());
    for r in &m {
        let b = r.outer.bbox();
        println!(
            "  region {} contours, outer bbox ({:.4},{:.4})-({:.4},{:.4}) area {:.6}",
            r.contours().count(),
            b.min.x,
            b.min.y,
            b.max.x,
            b.max.y,
            r.contours()
                .map(|c| c.signed_area().abs() * if std::ptr::eq(c, &r.outer) { 1.0 } else { -1.0 })
                .sum::<f64>()
        );
    }
}
