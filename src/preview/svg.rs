//! One layer as SVG: exact contours and toolpaths, never flattened.
//!
//! Lines are `L`, arcs `A` (a full circle as two halves), cubics `C`. The drawing is in model
//! millimetres inside a group flipped to y-up, so SVG's arc sweep flag means counter-clockwise
//! in model space, and extrusions are stroked at their real width. Travels are dashed;
//! retracting travels darker. A legend names every role drawn.

use crate::geom2d::{BBox, Region, Segment};
use crate::toolpath::{LayerPaths, Role};
use std::fmt::Write;

/// Drawing width in pixels (the height follows the aspect ratio).
const WIDTH_PX: f64 = 1000.0;
/// Legend strip height, pixels.
const LEGEND_PX: f64 = 70.0;

fn colour(role: Role) -> &'static str {
    match role {
        Role::OuterWall => "#d62728",
        Role::InnerWall => "#ff9f1c",
        Role::GapFill => "#9467bd",
        Role::SolidSkin => "#2ca02c",
        Role::SparseInfill => "#1f77b4",
        Role::Travel => "#888888",
    }
}

fn num(v: f64) -> String {
    let s = format!("{v:.6}");
    let s = s.trim_end_matches('0').trim_end_matches('.');
    if s == "-0" { "0".into() } else { s.into() }
}

/// Joints between consecutive segments closer than this (mm) are drawn joined.
const JOIN_GAP: f64 = 1e-3;

/// ` Z` when `d` is one sub-path, else an explicit line back to the first point (a Z would close
/// only the last sub-path, drawing a diagonal across the layer).
fn close(d: &str, segs: &[Segment]) -> String {
    if d.matches('M').count() <= 1 {
        return " Z".into();
    }
    match segs.first() {
        Some(s) => format!(" L{} {}", num(s.start().x), num(s.start().y)),
        None => String::new(),
    }
}

/// SVG path data for a chain of segments (starting with M at the first segment's start).
pub fn path_data(segs: &[Segment]) -> String {
    let mut d = String::new();
    let mut at: Option<crate::geom2d::Point> = None;
    for s in segs {
        let a = s.start();
        match at {
            None => {
                let _ = write!(d, "M{} {} ", num(a.x), num(a.y));
            }
            // A joint that misses by rounding (well under a pixel) stays in the same sub-path,
            // so that a closing Z goes back to the path's start, not to a later M.
            Some(p) if (p - a).hypot() > 1e-9 && (p - a).hypot() <= JOIN_GAP => {
                let _ = write!(d, "L{} {} ", num(a.x), num(a.y));
            }
            Some(p) if (p - a).hypot() > JOIN_GAP => {
                let _ = write!(d, "M{} {} ", num(a.x), num(a.y));
            }
            Some(_) => {}
        }
        match s {
            Segment::Line(l) => {
                let _ = write!(d, "L{} {} ", num(l.to.x), num(l.to.y));
            }
            Segment::Arc(arc) => {
                let halves = if arc.sweep.abs() > std::f64::consts::PI * 1.999 {
                    2
                } else {
                    1
                };
                for k in 0..halves {
                    let part =
                        arc.subsegment(k as f64 / halves as f64, (k + 1) as f64 / halves as f64);
                    let e = part.to();
                    let large = (part.sweep.abs() > std::f64::consts::PI) as u8;
                    let sweep = (part.sweep > 0.0) as u8;
                    let r = num(part.radius);
                    let _ = write!(d, "A{r} {r} 0 {large} {sweep} {} {} ", num(e.x), num(e.y));
                }
            }
            Segment::Cubic(c) => {
                let [_, p1, p2, p3] = c.p;
                let _ = write!(
                    d,
                    "C{} {} {} {} {} {} ",
                    num(p1.x),
                    num(p1.y),
                    num(p2.x),
                    num(p2.y),
                    num(p3.x),
                    num(p3.y)
                );
            }
        }
        at = Some(s.end());
    }
    d.trim_end().to_string()
}

/// The layer as a standalone SVG document.
pub fn layer_svg(regions: &[Region], paths: Option<&LayerPaths>, title: &str) -> String {
    let mut bb = BBox::EMPTY;
    for r in regions {
        for c in r.contours() {
            bb = bb.union(&c.bbox());
        }
    }
    if let Some(lp) = paths {
        for p in &lp.paths {
            for s in &p.segments {
                bb = bb.union(&s.bbox());
            }
        }
    }
    if bb.is_empty() {
        bb = BBox {
            min: kurbo::Point::new(0.0, 0.0),
            max: kurbo::Point::new(1.0, 1.0),
        };
    }
    let bb = bb.inflate(0.05 * bb.width().max(bb.height()).max(1.0));
    let scale = WIDTH_PX / bb.width();
    let h_px = bb.height() * scale;
    let mut o = String::new();
    let _ = writeln!(
        o,
        r#"<svg xmlns="http://www.w3.org/2000/svg" width="{}" height="{}" viewBox="0 0 {} {}">"#,
        num(WIDTH_PX),
        num(h_px + LEGEND_PX),
        num(WIDTH_PX),
        num(h_px + LEGEND_PX)
    );
    let _ = writeln!(o, r#"<title>{}</title>"#, escape(title));
    let _ = writeln!(o, r#"<rect width="100%" height="100%" fill="white"/>"#);
    let _ = writeln!(
        o,
        r#"<g transform="translate({} {}) scale({} {})" fill="none" stroke-linecap="round" stroke-linejoin="round">"#,
        num(-bb.min.x * scale),
        num(bb.max.y * scale),
        num(scale),
        num(-scale)
    );
    let thin = 1.0 / scale;
    // Regions: filled, exact outlines.
    for r in regions {
        let d: Vec<String> = r
            .contours()
            .map(|c| {
                let d = path_data(&c.segments);
                let z = close(&d, &c.segments);
                d + &z
            })
            .collect();
        let _ = writeln!(
            o,
            r##"<path class="contour" d="{}" fill="#eeeeee" fill-rule="evenodd" stroke="black" stroke-width="{}"/>"##,
            d.join(" "),
            num(thin)
        );
    }
    let mut used: Vec<(Role, bool)> = Vec::new();
    if let Some(lp) = paths {
        for p in &lp.paths {
            if p.segments.is_empty() {
                continue;
            }
            let mut d = path_data(&p.segments);
            if p.closed {
                let z = close(&d, &p.segments);
                d.push_str(&z);
            }
            if p.role == Role::Travel {
                let col = if p.retract {
                    "#333333"
                } else {
                    colour(Role::Travel)
                };
                let _ = writeln!(
                    o,
                    r#"<path class="travel" d="{d}" stroke="{col}" stroke-width="{}" stroke-dasharray="{} {}"/>"#,
                    num(1.2 * thin),
                    num(6.0 * thin),
                    num(4.0 * thin)
                );
            } else {
                let _ = writeln!(
                    o,
                    r#"<path class="{}" d="{d}" stroke="{}" stroke-width="{}" stroke-opacity="0.75"/>"#,
                    p.role.name().replace(' ', "-"),
                    colour(p.role),
                    num(p.width.max(thin))
                );
                // Centre line on top, so that joins and curve kinds stay visible.
                let _ = writeln!(
                    o,
                    r#"<path d="{d}" stroke="black" stroke-opacity="0.35" stroke-width="{}"/>"#,
                    num(0.5 * thin)
                );
            }
            let key = (p.role, p.role == Role::Travel && p.retract);
            if !used.contains(&key) {
                used.push(key);
            }
        }
    }
    let _ = writeln!(o, "</g>");
    // Legend.
    used.sort();
    let y0 = h_px + 10.0;
    let _ = writeln!(o, r#"<g font-family="sans-serif" font-size="14">"#);
    let _ = writeln!(
        o,
        r#"<text x="10" y="{}" font-weight="bold">{}</text>"#,
        num(y0 + 12.0),
        escape(title)
    );
    let mut x = 10.0;
    let entries: Vec<(String, String, bool)> =
        std::iter::once(("contour".to_string(), "black".to_string(), false))
            .chain(used.iter().map(|(r, ret)| {
                let name = if *ret {
                    "travel (retract)".to_string()
                } else {
                    r.name().to_string()
                };
                let col = if *ret {
                    "#333333".to_string()
                } else {
                    colour(*r).to_string()
                };
                (name, col, *r == Role::Travel)
            }))
            .collect();
    for (name, col, dashed) in entries {
        let dash = if dashed {
            r#" stroke-dasharray="6 4""#
        } else {
            ""
        };
        let _ = writeln!(
            o,
            r#"<line x1="{}" y1="{}" x2="{}" y2="{}" stroke="{col}" stroke-width="{}"{dash}/>"#,
            num(x),
            num(y0 + 38.0),
            num(x + 30.0),
            num(y0 + 38.0),
            if dashed { 2 } else { 6 }
        );
        let _ = writeln!(
            o,
            r#"<text x="{}" y="{}">{}</text>"#,
            num(x + 36.0),
            num(y0 + 43.0),
            escape(&name)
        );
        x += 46.0 + 8.0 * name.len() as f64;
    }
    let _ = writeln!(o, "</g>\n</svg>");
    o
}

fn escape(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geom2d::{Line, Point};

    fn line(a: (f64, f64), b: (f64, f64)) -> Segment {
        Segment::Line(Line::new(Point::new(a.0, a.1), Point::new(b.0, b.1)))
    }

    #[test]
    fn a_rounding_gap_stays_in_one_sub_path_and_z_closes_to_the_start() {
        // A square whose third joint misses by 1e-7 mm.
        let segs = [
            line((0.0, 0.0), (1.0, 0.0)),
            line((1.0, 0.0), (1.0, 1.0)),
            line((1.0, 1.0 + 1e-7), (0.0, 1.0)),
            line((0.0, 1.0), (0.0, 0.0)),
        ];
        let d = path_data(&segs);
        assert_eq!(d.matches('M').count(), 1, "{d}");
        assert_eq!(close(&d, &segs), " Z");
    }

    #[test]
    fn a_real_gap_starts_a_sub_path_and_the_loop_is_closed_to_its_first_point() {
        let segs = [
            line((0.0, 0.0), (1.0, 0.0)),
            line((1.0, 0.5), (1.0, 1.0)),
            line((1.0, 1.0), (0.0, 1.0)),
        ];
        let d = path_data(&segs);
        assert_eq!(d.matches('M').count(), 2, "{d}");
        assert_eq!(close(&d, &segs), " L0 0");
    }
}
