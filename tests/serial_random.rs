//! Thousands of random fault combinations on the simulated link, fixed seed. For every run the
//! oracle in serial_common::check must hold: each job line ran once, in order, up to the end for
//! a completed run, or up to a point that agrees with the resume line the host reported.

mod serial_common;

use std::time::Duration;

use nurbslice::serial::emulator::MarlinConfig;
use nurbslice::serial::faults::{Faults, Rng};
use nurbslice::serial::host::{ErrorKind, Outcome};
use nurbslice::serial::job::JobOptions;
use nurbslice::serial::sim::{SimSetup, simulate};
use serial_common::{check, job, print_gcode_e};

const RUNS: u64 = 2000;

fn random_setup(rng: &mut Rng, seed: u64) -> SimSetup {
    let p = |max: f64, rng: &mut Rng| {
        if rng.chance(0.4) {
            rng.unit() * max
        } else {
            0.0
        }
    };
    let faults = Faults {
        flip_to_printer: p(0.12, rng),
        flip_to_host: p(0.06, rng),
        drop_to_printer: p(0.03, rng),
        drop_to_host: p(0.03, rng),
        dup_ok: p(0.08, rng),
        garbage_to_host: p(0.04, rng),
        spurious_resend: p(0.04, rng),
        reset_after: rng.chance(0.08).then(|| 5 + rng.below(60)),
        vanish_after: rng.chance(0.08).then(|| 5 + rng.below(60)),
        slow_command: rng
            .chance(0.1)
            .then(|| (rng.below(60), Duration::from_secs(5 + rng.below(40) as u64))),
        flip_exact: Vec::new(),
        drop_exact: Vec::new(),
        garble_reply_exact: Vec::new(),
        spurious_resend_after: Vec::new(),
    };
    let marlin = MarlinConfig {
        advanced_ok: rng.chance(0.5),
        ok_after_resend: rng.chance(0.15),
        bezier: true,
        exec_time: Duration::from_micros(50 + rng.below(400) as u64),
        boot_time: Duration::from_millis(200 + rng.below(2000) as u64),
        // heating is not what this test is about: keep the simulated waits short
        heat_rate: 100.0,
        residency: Duration::from_secs(1),
        // some firmware ask with `rs n`; native-USB boards neither reset nor say `start`
        rs_resend: rng.chance(0.15),
        announce_start: !rng.chance(0.15),
        ..MarlinConfig::default()
    };
    SimSetup {
        marlin,
        faults,
        seed,
        ctrl_c_after: rng.chance(0.1).then(|| rng.below(50)),
        ..SimSetup::default()
    }
}

#[test]
fn thousands_of_random_fault_combinations() {
    let mut rng = Rng::new(20_240_601);
    let mut completed = 0;
    let mut stopped = 0;
    let mut errors: std::collections::BTreeMap<String, usize> = Default::default();
    let mut faults_seen = 0usize;
    let mut gave_up = 0usize;
    // SERIAL_RUN=<n> replays one run and prints what happened (for debugging a failure).
    let only: Option<u64> = std::env::var("SERIAL_RUN")
        .ok()
        .and_then(|v| v.parse().ok());
    for run_no in 0..RUNS {
        let setup = random_setup(&mut rng, run_no);
        if only.is_some_and(|o| o != run_no) {
            continue;
        }
        let mut setup = setup;
        setup.host.trace = only.is_some();
        let text = print_gcode_e(
            run_no,
            2,
            14 + (run_no % 9) as usize,
            run_no % 3 == 0,
            run_no % 2 == 1,
        );
        let j = job(&text, &JobOptions::default());
        let run = simulate(&j, &setup);
        let c = &run.link.counts;
        faults_seen += c.flips_to_printer
            + c.flips_to_host
            + c.drops_to_printer
            + c.drops_to_host
            + c.dup_oks
            + c.garbage
            + c.spurious_resends
            + c.resets;
        let inflation = if setup.marlin.advanced_ok {
            0
        } else {
            c.dup_oks
                + if setup.marlin.ok_after_resend {
                    c.flips_to_printer
                } else {
                    0
                }
        };
        if only.is_some() {
            for x in run.link.printer.executed() {
                eprintln!("{:?} {} {}", x.n, x.text, x.known);
            }
            match &run.result {
                Ok(s) => eprintln!("{:?}\n{:#?}", s.stats, s.warnings),
                Err(e) => eprintln!("{e}\n{:?}", e.stats),
            }
        }
        if let Err(e) = check(&run, inflation) {
            panic!(
                "run {run_no}: {e}\nfaults {:?}\ninjected {:?}\nadvanced_ok {} ok_after_resend {}\nresult {:?}",
                setup.faults,
                run.link.counts,
                setup.marlin.advanced_ok,
                setup.marlin.ok_after_resend,
                run.result
                    .as_ref()
                    .map(|s| &s.outcome)
                    .map_err(|e| e.to_string())
            );
        }
        match &run.result {
            Ok(s) if s.outcome == Outcome::Completed => completed += 1,
            Ok(_) => stopped += 1,
            Err(e) => {
                // Stopping with a clear error and a correct resume line (checked above) is
                // allowed under any faults; without a reset or a vanishing port it must stay rare.
                let fatal =
                    setup.faults.reset_after.is_some() || setup.faults.vanish_after.is_some();
                if !fatal {
                    gave_up += 1;
                    if gave_up <= 3 {
                        eprintln!("run {run_no} gave up: {e}");
                    }
                    assert!(
                        matches!(
                            e.kind,
                            ErrorKind::NoAnswer | ErrorKind::Retries | ErrorKind::Ambiguous
                        ),
                        "run {run_no}: {e}"
                    );
                }
                *errors.entry(format!("{:?}", e.kind)).or_default() += 1;
            }
        }
    }
    eprintln!(
        "{RUNS} runs: {completed} completed, {stopped} stopped by Ctrl-C, errors {errors:?} \
         ({gave_up} without reset or vanishing port); {faults_seen} faults injected"
    );
    assert!(completed > RUNS as usize / 2);
    assert!(
        gave_up * 50 < RUNS as usize,
        "{gave_up} runs gave up without a fatal fault"
    );
    assert!(faults_seen > RUNS as usize * 3);
}
