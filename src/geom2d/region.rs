//! Regions: an outer contour (counter-clockwise) and its holes (clockwise).

use super::{Contour, Point};

#[derive(Clone, Debug, Default, PartialEq)]
pub struct Region {
    pub outer: Contour,
    pub holes: Vec<Contour>,
}

impl Region {
    /// Net area: outer minus holes.
    pub fn area(&self) -> f64 {
        self.outer.area() - self.holes.iter().map(|h| h.area()).sum::<f64>()
    }
    /// All contours, outer first.
    pub fn contours(&self) -> impl Iterator<Item = &Contour> {
        std::iter::once(&self.outer).chain(self.holes.iter())
    }
    /// Is `p` inside the region (inside the outer, outside every hole)? Judged on polygons
    /// within `tol`.
    pub fn contains(&self, p: Point, tol: f64) -> bool {
        self.outer.contains(p, tol) && !self.holes.iter().any(|h| h.contains(p, tol))
    }
}

/// Nest closed contours by containment into regions: even depth = outer (made counter-clockwise),
/// odd depth = hole of its parent (made clockwise). Islands inside holes become regions of their
/// own. `tol` is the polygon tolerance used only to classify containment.
pub fn nest_contours(contours: Vec<Contour>, tol: f64) -> Vec<Region> {
    let mut items: Vec<(f64, Contour, Vec<Point>)> = contours
        .into_iter()
        .filter(|c| !c.is_empty())
        .map(|c| {
            let poly = c.polygon(tol);
            (c.area(), c, poly)
        })
        .collect();
    // Largest first: a parent always precedes its children.
    items.sort_by(|a, b| b.0.total_cmp(&a.0));
    let n = items.len();
    let mut parent: Vec<Option<usize>> = vec![None; n];
    let mut depth = vec![0usize; n];
    for i in 0..n {
        let probe = items[i].1.sample_point();
        let bb = items[i].1.bbox();
        // Smallest earlier contour that contains this one.
        for j in (0..i).rev() {
            let bj = items[j].1.bbox();
            if bb.min.x < bj.min.x - tol
                || bb.max.x > bj.max.x + tol
                || bb.min.y < bj.min.y - tol
                || bb.max.y > bj.max.y + tol
            {
                continue;
            }
            if super::contour::winding_number(&items[j].2, probe) != 0 {
                parent[i] = Some(j);
                depth[i] = depth[j] + 1;
                break;
            }
        }
    }
    let mut region_of: Vec<Option<usize>> = vec![None; n];
    let mut regions: Vec<Region> = Vec::new();
    for i in 0..n {
        let mut c = std::mem::take(&mut items[i].1);
        if depth[i].is_multiple_of(2) {
            if !c.is_ccw() {
                c.reverse();
            }
            region_of[i] = Some(regions.len());
            regions.push(Region {
                outer: c,
                holes: Vec::new(),
            });
        } else {
            if c.is_ccw() {
                c.reverse();
            }
            let r =
                region_of[parent[i].expect("odd depth has a parent")].expect("parent is an outer");
            regions[r].holes.push(c);
        }
    }
    regions
}
