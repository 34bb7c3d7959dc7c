//! The preview draws exact curves (A and C commands), every role, a legend.

use nurbslice::config::Settings;
use nurbslice::preview::layer_svg;
use nurbslice::toolpath::{LayerInput, fixtures, plan_layers};

fn layer(regions: Vec<nurbslice::geom2d::Region>, n: usize) -> Vec<LayerInput> {
    (0..n)
        .map(|i| LayerInput {
            index: i,
            z: 0.15 * (i + 1) as f64,
            height: 0.15,
            regions: regions.clone(),
        })
        .collect()
}

#[test]
fn svg_has_arcs_cubics_travels_and_legend() {
    let mut regs = fixtures::blob_with_holes();
    regs.extend(
        fixtures::plate_with_holes(30.0, 20.0, 3, 2, 2.0)
            .into_iter()
            .map(|mut r| {
                for c in std::iter::once(&mut r.outer).chain(r.holes.iter_mut()) {
                    for s in c.segments.iter_mut() {
                        *s = s.translated(kurbo::Vec2::new(25.0, -10.0));
                    }
                }
                r
            }),
    );
    let layers = layer(regs.clone(), 12);
    let s = Settings::default();
    let planned = plan_layers(&layers, &s).unwrap();
    for (k, name) in [(0usize, "solid"), (6, "sparse")] {
        let svg = layer_svg(&regs, Some(&planned[k]), &format!("layer {k}"));
        assert!(svg.contains(" A"), "arcs drawn as A");
        assert!(svg.contains(" C") || svg.contains("C"), "cubics drawn as C");
        assert!(svg.contains("stroke-dasharray"), "travels dashed");
        assert!(svg.contains("outer wall") && svg.contains("inner wall"));
        if let Ok(dir) = std::env::var("NURBSLICE_PREVIEW_DIR") {
            std::fs::write(format!("{dir}/{name}.svg"), &svg).unwrap();
        }
    }
}

#[test]
fn comb_preview_with_gap_fill() {
    let regs = fixtures::comb(8, 40.0, 1.2);
    let layers = layer(regs.clone(), 10);
    let planned = plan_layers(&layers, &Settings::default()).unwrap();
    let svg = layer_svg(&regs, Some(&planned[5]), "comb layer 5");
    assert!(svg.contains("gap fill"));
    if let Ok(dir) = std::env::var("NURBSLICE_PREVIEW_DIR") {
        std::fs::write(format!("{dir}/comb.svg"), &svg).unwrap();
    }
}
