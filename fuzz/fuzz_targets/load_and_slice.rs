//! libFuzzer target: any bytes through the STEP loader and, when they load, a few layers of the
//! slicer. A panic that escapes, an abort (stack overflow) or a timeout is a finding; errors are
//! the expected outcome for almost every input. Seeds: `fuzz/seeds.sh` copies the small fixtures
//! into `fuzz/corpus/load_and_slice/`. Findings are minimised and kept in `tests/fuzz_regressions/`,
//! which `cargo test --test fuzz_regressions` replays.
#![no_main]

use libfuzzer_sys::fuzz_target;
use nurbslice::slice::{SliceOptions, Slicer};

fuzz_target!(|data: &[u8]| {
    let text = String::from_utf8_lossy(data);
    let Ok(model) = nurbslice::step::load_str(&text, "fuzz.step") else { return };
    let slicer = Slicer::new(&model);
    let (lo, hi) = slicer.z_range();
    if !(lo.is_finite() && hi.is_finite() && hi >= lo) {
        return;
    }
    let opts = SliceOptions::default();
    for k in 0..3 {
        let z = lo + (hi - lo) * (k as f64 + 0.37) / 3.0;
        let _ = slicer.section(z, &opts);
    }
});
