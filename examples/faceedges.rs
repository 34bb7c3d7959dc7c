//! Edges of a face with their z range and crossings: `faceedges MODEL FACE Z`.
use nurbslice::slice::crossing::{ZProfile, edge_crossings};
fn main() {
    let a: Vec<String> = std::env::args().collect();
    let m = nurbslice::step::load(std::path::Path::new(&a[1])).unwrap();
    let fid: u64 = a[2].parse().unwrap();
    let h: f64 = a[3].parse().unwrap();
    for (_, s) in m.placed_solids() {
        for f in s.faces() {
            if f.id != fid {
                continue;
            }
            for l in &f.loops {
                for oe in &l.edges {
                    let e = &s.edges[oe.edge];
                    let prof = ZProfile::new(e);
                    let mut out = Vec::new();
                    edge_crossings(oe.edge, e, &prof, h, &mut out);
                    println!(
                        "edge #{} {:?} z [{:.12}, {:.12}] samples {} start {:?} end {:?} crossings {:?}",
                        e.id,
                        std::mem::discriminant(&e.curve),
                        prof.zmin,
                        prof.zmax,
                        prof.ts.len(),
                        e.start,
                        e.end,
                        out.iter().map(|c| (c.s, c.p)).collect::<Vec<_>>()
                    );
                }
            }
        }
    }
}
