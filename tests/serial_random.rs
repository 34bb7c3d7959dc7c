//! Thousands of random fault combinations on the simulated link, from a few fixed seeds. For
//! every run the oracle in serial_common::check must hold: each job line ran once, in order, up
//! to the end for a completed run, or up to a point that agrees with the resume line the host
//! reported.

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
        flip_nth: Vec::new(),
        flip_reply_exact: Vec::new(),
        flip_host_line_exact: Vec::new(),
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

/// What one seed's runs came to.
#[derive(Default)]
struct Tally {
    completed: usize,
    stopped: usize,
    errors: std::collections::BTreeMap<String, usize>,
    faults_seen: usize,
    gave_up: usize,
    /// (run, what went wrong) for every run that broke the oracle or gave up for no reason.
    failures: Vec<(u64, String)>,
}

/// Run `RUNS` random fault combinations drawn from `seed` (only run `only` when given, with a
/// trace). Failures are collected, not raised, so a sweep can count them.
fn run_seed(seed: u64, only: Option<u64>) -> Tally {
    let mut rng = Rng::new(seed);
    let mut t = Tally::default();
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
        t.faults_seen += c.flips_to_printer
            + c.flips_to_host
            + c.drops_to_printer
            + c.drops_to_host
            + c.dup_oks
            + c.garbage
            + c.spurious_resends
            + c.resets;
        // The one inherent limit of the protocol: without ADVANCED_OK an `ok` carries no line
        // number, so a duplicated `ok` cannot be told from a real one and a stop may name a
        // resume line ahead by as many lines as oks were duplicated. Nothing else may put the
        // resume line ahead (with ADVANCED_OK nothing at all).
        let inflation = if setup.marlin.advanced_ok {
            0
        } else {
            c.dup_oks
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
            t.failures.push((
                run_no,
                format!(
                    "{e}\nfaults {:?}\ninjected {:?}\nadvanced_ok {} ok_after_resend {}\nresult {:?}",
                    setup.faults,
                    run.link.counts,
                    setup.marlin.advanced_ok,
                    setup.marlin.ok_after_resend,
                    run.result
                        .as_ref()
                        .map(|s| &s.outcome)
                        .map_err(|e| e.to_string())
                ),
            ));
            continue;
        }
        match &run.result {
            Ok(s) if s.outcome == Outcome::Completed => t.completed += 1,
            Ok(_) => t.stopped += 1,
            Err(e) => {
                // Stopping with a clear error and a correct resume line (checked above) is
                // allowed under any faults; without a reset or a vanishing port it must stay rare.
                let fatal =
                    setup.faults.reset_after.is_some() || setup.faults.vanish_after.is_some();
                if !fatal {
                    t.gave_up += 1;
                    if t.gave_up <= 3 {
                        eprintln!("seed {seed} run {run_no} gave up: {e}");
                    }
                    if !matches!(
                        e.kind,
                        ErrorKind::NoAnswer | ErrorKind::Retries | ErrorKind::Ambiguous
                    ) {
                        t.failures
                            .push((run_no, format!("stopped without a fatal fault: {e}")));
                    }
                }
                *t.errors.entry(format!("{:?}", e.kind)).or_default() += 1;
            }
        }
    }
    t
}

/// Every check for one seed: no failure, most runs complete, giving up stays rare, and the
/// faults were really there.
fn assert_seed(seed: u64, t: &Tally) {
    eprintln!(
        "seed {seed}: {RUNS} runs: {} completed, {} stopped by Ctrl-C, errors {:?} \
         ({} without reset or vanishing port); {} faults injected",
        t.completed, t.stopped, t.errors, t.gave_up, t.faults_seen
    );
    if let Some((run_no, e)) = t.failures.first() {
        panic!(
            "seed {seed}: {} failing runs; first, run {run_no}: {e}\n(replay: SERIAL_SEED={seed} \
             SERIAL_RUN={run_no})",
            t.failures.len()
        );
    }
    assert!(t.completed > RUNS as usize / 2);
    assert!(
        t.gave_up * 50 < RUNS as usize,
        "seed {seed}: {} runs gave up without a fatal fault",
        t.gave_up
    );
    assert!(t.faults_seen > RUNS as usize * 3);
}

fn env_u64(name: &str) -> Option<u64> {
    std::env::var(name).ok().and_then(|v| v.parse().ok())
}

#[test]
fn thousands_of_random_fault_combinations() {
    // SERIAL_SEED=<n> runs another seed (the default is the fixed one CI checks); SERIAL_RUN=<n>
    // replays one run of it and prints what happened (for debugging a failure):
    // `SERIAL_SEED=7 SERIAL_RUN=612 cargo test --release --test serial_random
    // thousands_of_random_fault_combinations -- --nocapture`.
    let seed = env_u64("SERIAL_SEED").unwrap_or(20_240_601);
    let t = run_seed(seed, env_u64("SERIAL_RUN"));
    if env_u64("SERIAL_RUN").is_some() {
        if let Some((run_no, e)) = t.failures.first() {
            panic!("seed {seed} run {run_no}: {e}");
        }
        return;
    }
    assert_seed(seed, &t);
}

/// More fixed seeds, each its own test so that they run in parallel: ones that found host bugs
/// (seed 7 run 612, seed 99 run 1654, seed 12345 run 654; see tests/serial_sim.rs).
macro_rules! fixed_seed {
    ($name:ident, $seed:expr) => {
        #[test]
        fn $name() {
            assert_seed($seed, &run_seed($seed, None));
        }
    };
}
fixed_seed!(seed_7, 7);
fixed_seed!(seed_99, 99);
fixed_seed!(seed_12345, 12_345);

/// A sweep over many seeds, for hunting host bugs: `SERIAL_SWEEP=<first>..<end>` (or a
/// comma-separated list) `cargo test --release --test serial_random sweep -- --ignored
/// --nocapture`. Prints every failing run and a summary, fails if any run failed.
#[test]
#[ignore]
fn sweep() {
    let spec = std::env::var("SERIAL_SWEEP").unwrap_or_else(|_| "1..31".into());
    let seeds: Vec<u64> = match spec.split_once("..") {
        Some((a, b)) => (a.trim().parse().unwrap()..b.trim().parse().unwrap()).collect(),
        None => spec.split(',').map(|s| s.trim().parse().unwrap()).collect(),
    };
    let mut total = Tally::default();
    let mut failing = Vec::new();
    let t0 = std::time::Instant::now();
    for &seed in &seeds {
        let t = run_seed(seed, None);
        for (run_no, e) in &t.failures {
            eprintln!(
                "FAIL seed {seed} run {run_no}: {}",
                e.lines().next().unwrap_or("")
            );
            failing.push((seed, *run_no));
        }
        eprintln!(
            "seed {seed}: {} completed, {} stopped, errors {:?}, {} gave up, {} faults, {} failures",
            t.completed,
            t.stopped,
            t.errors,
            t.gave_up,
            t.faults_seen,
            t.failures.len()
        );
        total.completed += t.completed;
        total.stopped += t.stopped;
        total.gave_up += t.gave_up;
        total.faults_seen += t.faults_seen;
        for (k, v) in t.errors {
            *total.errors.entry(k).or_default() += v;
        }
        total.failures.extend(t.failures);
    }
    eprintln!(
        "SWEEP {} seeds x {RUNS} runs in {:.1} s: {} completed, {} stopped by Ctrl-C, errors {:?} \
         ({} gave up without reset or vanishing port); {} faults injected; {} failures {:?}",
        seeds.len(),
        t0.elapsed().as_secs_f64(),
        total.completed,
        total.stopped,
        total.errors,
        total.gave_up,
        total.faults_seen,
        total.failures.len(),
        failing
    );
    assert!(failing.is_empty());
}
