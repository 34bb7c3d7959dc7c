//! Debug helper: `cargo run --release --example slice_layer -- FILE Z [Z...]` prints, per solid,
//! the contours (or the error) of the section at each height, with timings.
//! NURBSLICE_DEBUG=1/2 adds the slicer's own per-face output.

use nurbslice::slice::{SliceOptions, Slicer};
use std::time::Instant;

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let t0 = Instant::now();
    let model = nurbslice::step::load(std::path::Path::new(&args[1])).expect("load");
    let t1 = Instant::now();
    let slicer = Slicer::new(&model);
    println!(
        "load {:.0} ms, prepare {:.0} ms, z range {:?}",
        (t1 - t0).as_secs_f64() * 1e3,
        t1.elapsed().as_secs_f64() * 1e3,
        slicer.z_range()
    );
    let opts = SliceOptions { tolerance: 0.001 };
    for z in &args[2..] {
        let z: f64 = z.parse().expect("z");
        for s in &slicer.solids {
            let t = Instant::now();
            match s.section(z, &opts) {
                Ok(c) => {
                    for (k, cc) in c.iter().enumerate() {
                        for sg in &cc.segments {
                            let b = sg.bbox();
                            if b.width().max(b.height()) > 1e3 {
                                println!("  contour {k}: suspicious {sg:?}");
                            }
                        }
                    }
                    if !c.is_empty() {
                        let a: f64 = c.iter().map(|c| c.signed_area()).sum();
                        println!(
                            "z={z} solid #{}: {} contours, net area {a:.9}, {:.1} ms",
                            s.solid.id,
                            c.len(),
                            t.elapsed().as_secs_f64() * 1e3
                        );
                    }
                }
                Err(e) => println!(
                    "z={z} ERROR {e} ({:.1} ms)",
                    t.elapsed().as_secs_f64() * 1e3
                ),
            }
        }
    }
}
