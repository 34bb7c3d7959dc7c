//! A uniform grid over segment bounding boxes, for "which segments are near this point / box".

use crate::geom2d::{BBox, Point};

/// Most cells a grid allocates; the cell size grows to respect it.
const MAX_CELLS: usize = 1 << 14;

/// Items (by index) registered in every cell their inflated box touches (CSR layout).
pub(crate) struct Grid {
    min: Point,
    cell: f64,
    nx: usize,
    ny: usize,
    start: Vec<u32>,
    items: Vec<u32>,
}

impl Grid {
    /// Grid over `boxes`, each inflated by `pad`, with cells about `cell` wide.
    pub fn new(boxes: &[BBox], pad: f64, cell: f64) -> Grid {
        let all = boxes
            .iter()
            .fold(BBox::EMPTY, |a, b| a.union(b))
            .inflate(pad + 1e-9);
        if all.is_empty() {
            return Grid {
                min: Point::ORIGIN,
                cell: 1.0,
                nx: 1,
                ny: 1,
                start: vec![0, 0],
                items: Vec::new(),
            };
        }
        let area = (all.width() * all.height()).max(1e-18);
        let cell = cell.max((area / MAX_CELLS as f64).sqrt()).max(1e-6);
        let nx = ((all.width() / cell).ceil() as usize).clamp(1, MAX_CELLS);
        let ny = ((all.height() / cell).ceil() as usize).clamp(1, MAX_CELLS);
        let mut g = Grid {
            min: all.min,
            cell,
            nx,
            ny,
            start: vec![0; nx * ny + 1],
            items: Vec::new(),
        };
        for pass in 0..2 {
            let mut fill = if pass == 1 {
                g.start.clone()
            } else {
                Vec::new()
            };
            if pass == 1 {
                g.items = vec![0; g.start[nx * ny] as usize];
            }
            for (i, b) in boxes.iter().enumerate() {
                let (x0, y0, x1, y1) = g.span(&b.inflate(pad));
                for y in y0..=y1 {
                    for x in x0..=x1 {
                        let c = y * nx + x;
                        if pass == 0 {
                            g.start[c + 1] += 1;
                        } else {
                            g.items[fill[c] as usize] = i as u32;
                            fill[c] += 1;
                        }
                    }
                }
            }
            if pass == 0 {
                for c in 0..nx * ny {
                    g.start[c + 1] += g.start[c];
                }
            }
        }
        g
    }

    fn span(&self, b: &BBox) -> (usize, usize, usize, usize) {
        let f = |v: f64, lo: f64, n: usize| {
            (((v - lo) / self.cell).floor().max(0.0) as usize).min(n - 1)
        };
        (
            f(b.min.x, self.min.x, self.nx),
            f(b.min.y, self.min.y, self.ny),
            f(b.max.x, self.min.x, self.nx),
            f(b.max.y, self.min.y, self.ny),
        )
    }

    /// Items whose inflated box may contain `p` (possibly with repeats across cells: none here,
    /// a point is in one cell).
    pub fn at(&self, p: Point) -> &[u32] {
        let (x, y, _, _) = self.span(&BBox { min: p, max: p });
        let c = y * self.nx + x;
        &self.items[self.start[c] as usize..self.start[c + 1] as usize]
    }

    /// Items whose inflated box may meet `b`, each once, appended to `out` (sorted, deduplicated).
    pub fn query(&self, b: &BBox, out: &mut Vec<u32>) {
        let n0 = out.len();
        let (x0, y0, x1, y1) = self.span(b);
        for y in y0..=y1 {
            for x in x0..=x1 {
                let c = y * self.nx + x;
                out.extend_from_slice(
                    &self.items[self.start[c] as usize..self.start[c + 1] as usize],
                );
            }
        }
        out[n0..].sort_unstable();
        let mut w = n0;
        for r in n0..out.len() {
            if w == n0 || out[r] != out[w - 1] {
                out[w] = out[r];
                w += 1;
            }
        }
        out.truncate(w);
    }
}
