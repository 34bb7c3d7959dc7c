//! Distance of a point to a face's surface: `ptdist MODEL FACE X Y Z`.
use truck_base::cgmath64::{InnerSpace, Point3};
fn main() {
    let a: Vec<String> = std::env::args().collect();
    let m = nurbslice::step::load(std::path::Path::new(&a[1])).unwrap();
    let fid: u64 = a[2].parse().unwrap();
    let p = Point3::new(
        a[3].parse().unwrap(),
        a[4].parse().unwrap(),
        a[5].parse().unwrap(),
    );
    for (_, s) in m.placed_solids() {
        for f in s.faces() {
            if f.id != fid {
                continue;
            }
            let d = f.surface.domain();
            let (u, v) = f.surface.inverse(p, None);
            let q = f.surface.eval(u, v);
            println!(
                "{} dom {:?} {:?} per {:?} {:?} box {:?}",
                f.surface.kind(),
                d.u,
                d.v,
                d.u_period,
                d.v_period,
                f.surface.eval_box()
            );
            println!(
                "p -> ({u}, {v}) q {:?} dist {:.3e} dz {:.3e}",
                q,
                (q - p).magnitude(),
                q.z - p.z
            );
        }
    }
}
