//! Helpers shared by the gcode integration tests.
#![allow(dead_code)]

use nurbslice::config::{Dialect, Settings};
use nurbslice::gcode::fixtures::Fixture;
use nurbslice::gcode::{GcodeStats, Job, write_gcode};

pub const DIALECTS: [Dialect; 3] = [Dialect::Marlin, Dialect::Arcs, Dialect::Lines];
pub const PLACEMENT: [f64; 3] = [100.0, 100.0, 0.0];

pub fn settings(d: Dialect) -> Settings {
    Settings {
        dialect: d,
        layer_height: nurbslice::gcode::fixtures::HEIGHT,
        first_layer_height: nurbslice::gcode::fixtures::HEIGHT,
        ..Settings::default()
    }
}

pub fn job(f: &Fixture) -> Job {
    Job::new(f.name, PLACEMENT)
}

pub fn write_with(f: &Fixture, s: &Settings, job: &Job) -> (String, GcodeStats) {
    let mut out = Vec::new();
    let stats = write_gcode(&f.layers, s, job, &mut out).expect("write");
    (String::from_utf8(out).expect("utf8"), stats)
}

pub fn write(f: &Fixture, d: Dialect) -> (String, GcodeStats) {
    write_with(f, &settings(d), &job(f))
}
