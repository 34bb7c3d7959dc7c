//! The host against the emulated Marlin on a simulated clock: clean runs, each fault alone.

mod serial_common;

use std::time::Duration;

use nurbslice::serial::emulator::MarlinConfig;
use nurbslice::serial::faults::Faults;
use nurbslice::serial::host::{ErrorKind, Outcome};
use nurbslice::serial::job::JobOptions;
use nurbslice::serial::sim::{SimSetup, simulate};
use serial_common::{check, job, print_gcode};

fn setup(advanced: bool) -> SimSetup {
    SimSetup {
        marlin: MarlinConfig {
            advanced_ok: advanced,
            ..MarlinConfig::default()
        },
        ..SimSetup::default()
    }
}

#[test]
fn clean_run_plain_ok_executes_every_line_once() {
    let j = job(&print_gcode(1, 5, 20, false), &JobOptions::default());
    let run = simulate(&j, &setup(false));
    let verdict = check(&run, 0).unwrap();
    let s = run.result.as_ref().unwrap();
    assert_eq!(s.outcome, Outcome::Completed, "{verdict}");
    assert!(!s.stats.advanced_ok);
    assert_eq!(s.stats.resend_requests, 0);
    // every file command ran, numbered, in order
    let ran: Vec<&str> = run
        .link
        .printer
        .executed()
        .iter()
        .filter(|e| e.n.is_some_and(|n| n > j.line_base))
        .map(|e| e.text.as_str())
        .collect();
    let want: Vec<&str> = j.lines.iter().map(|l| l.text.as_str()).collect();
    assert_eq!(ran, want);
}

#[test]
fn clean_run_advanced_ok_uses_a_window() {
    let j = job(&print_gcode(2, 5, 20, false), &JobOptions::default());
    let plain = simulate(&j, &setup(false));
    let adv = simulate(&j, &setup(true));
    check(&plain, 0).unwrap();
    check(&adv, 0).unwrap();
    assert!(adv.result.as_ref().unwrap().stats.advanced_ok);
    assert_eq!(adv.link.printer.stats.rx_overflow_bytes, 0, "window must respect the RX buffer");
    assert!(
        adv.sim_time < plain.sim_time,
        "windowed {:?} should beat one-in-flight {:?}",
        adv.sim_time,
        plain.sim_time
    );
}
