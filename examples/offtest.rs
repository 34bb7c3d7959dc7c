//! Debug helper: `offtest FILE D` reads a closed bulge polyline ("V x y bulge" lines), offsets
//! the region it bounds by D like the walls do, and prints the result's net area.
use nurbslice::geom2d::{Contour, Point, Segment, nest_contours};

fn main() {
    let a: Vec<String> = std::env::args().collect();
    let v: Vec<(f64, f64, f64)> = std::fs::read_to_string(&a[1])
        .unwrap()
        .lines()
        .filter_map(|l| l.strip_prefix("V "))
        .map(|r| {
            let x: Vec<f64> = r.split_whitespace().map(|t| t.parse().unwrap()).collect();
            (x[0], x[1], x[2])
        })
        .collect();
    let d: f64 = a[2].parse().unwrap();
    let n = v.len();
    let segs: Vec<Segment> = (0..n)
        .filter_map(|i| {
            let (p, q) = (v[i], v[(i + 1) % n]);
            Segment::from_bulge(Point::new(p.0, p.1), Point::new(q.0, q.1), p.2)
        })
        .collect();
    let c = Contour::new(segs);
    let Some(region) = nest_contours(vec![c], 1e-3).into_iter().next() else {
        println!("nan");
        return;
    };
    let s = nurbslice::config::Settings::default();
    let one = nurbslice::config::Settings {
        perimeters: 1,
        extrusion_width: 2.0 * d,
        ..s
    };
    match nurbslice::toolpath::walls(&region, &one) {
        Ok(w) => println!("{}", w[0].iter().map(|c| c.signed_area()).sum::<f64>()),
        Err(_) => println!("nan"),
    }
}
