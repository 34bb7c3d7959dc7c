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

fn with_faults(advanced: bool, faults: Faults, seed: u64) -> SimSetup {
    SimSetup {
        faults,
        seed,
        ..setup(advanced)
    }
}

fn std_job() -> nurbslice::serial::job::Job {
    job(&print_gcode(7, 6, 25, false), &JobOptions::default())
}

fn completes(run: &nurbslice::serial::sim::SimRun, inflation: usize) {
    let v = check(run, inflation).unwrap_or_else(|e| panic!("oracle: {e}"));
    match &run.result {
        Ok(s) => assert_eq!(s.outcome, Outcome::Completed, "{v}"),
        Err(e) => panic!("expected completion, got {e}"),
    }
}

#[test]
fn corrupted_bytes_to_printer_are_resent() {
    for advanced in [false, true] {
        let f = Faults {
            flip_to_printer: 0.15,
            ..Faults::default()
        };
        let run = simulate(&std_job(), &with_faults(advanced, f, 11));
        completes(&run, 0);
        let s = run.result.as_ref().unwrap();
        assert!(run.link.counts.flips_to_printer > 10);
        assert!(s.stats.resend_requests > 0, "flipped lines must be asked again");
        assert!(run.link.printer.stats.checksum_errors + run.link.printer.stats.line_errors > 0);
    }
}

#[test]
fn corrupted_bytes_to_host_are_survived() {
    for advanced in [false, true] {
        let f = Faults {
            flip_to_host: 0.1,
            ..Faults::default()
        };
        let run = simulate(&std_job(), &with_faults(advanced, f, 12));
        completes(&run, 0);
        assert!(run.link.counts.flips_to_host > 10);
    }
}

#[test]
fn dropped_lines_both_ways_recover_by_timeout_probe() {
    for advanced in [false, true] {
        let f = Faults {
            drop_to_printer: 0.03,
            drop_to_host: 0.03,
            ..Faults::default()
        };
        let run = simulate(&std_job(), &with_faults(advanced, f, 13));
        completes(&run, 0);
        let s = run.result.as_ref().unwrap();
        assert!(run.link.counts.drops_to_printer + run.link.counts.drops_to_host > 5);
        if !advanced {
            assert!(s.stats.timeouts > 0, "one line in flight: a loss shows only as a silence");
        }
    }
}

#[test]
fn duplicated_ok_never_duplicates_a_command() {
    for advanced in [false, true] {
        let f = Faults {
            dup_ok: 0.1,
            flip_to_printer: 0.05,
            ..Faults::default()
        };
        let run = simulate(&std_job(), &with_faults(advanced, f, 14));
        assert!(run.link.counts.dup_oks > 10);
        completes(&run, 0);
    }
}

#[test]
fn spurious_resend_is_harmless() {
    for advanced in [false, true] {
        let f = Faults {
            spurious_resend: 0.05,
            ..Faults::default()
        };
        let run = simulate(&std_job(), &with_faults(advanced, f, 15));
        assert!(run.link.counts.spurious_resends > 5);
        completes(&run, 0);
    }
}

#[test]
fn garbage_from_the_printer_is_ignored() {
    let f = Faults {
        garbage_to_host: 0.1,
        ..Faults::default()
    };
    let run = simulate(&std_job(), &with_faults(false, f, 16));
    assert!(run.link.counts.garbage > 10);
    completes(&run, 0);
}

#[test]
fn firmware_that_says_ok_after_resend() {
    let f = Faults {
        flip_to_printer: 0.15,
        ..Faults::default()
    };
    let mut s = with_faults(false, f, 17);
    s.marlin.ok_after_resend = true;
    let run = simulate(&std_job(), &s);
    completes(&run, 0);
}

#[test]
fn reset_mid_print_stops_with_the_resume_line() {
    for advanced in [false, true] {
        let f = Faults {
            reset_after: Some(60),
            ..Faults::default()
        };
        let run = simulate(&std_job(), &with_faults(advanced, f, 18));
        check(&run, 0).unwrap();
        let e = run.result.as_ref().unwrap_err();
        assert_eq!(e.kind, ErrorKind::Reset, "{e}");
        let r = e.resume.as_ref().expect("a resume line");
        // the reset came after the 60th command (59 job lines + the M110): the first file line
        // that did not run is the one to resume from
        let ran: Vec<_> = run.link.printer.executed().iter().filter(|x| x.n.is_some()).collect();
        assert_eq!(ran.len(), 60);
        let want = run.job.lines[59].file_line.unwrap();
        assert_eq!(r.line, want, "{e}");
        assert!(e.message.contains("restarted"));
        assert!(e.message.contains(&format!("test.gcode:{want}")));
    }
}

#[test]
fn reset_without_start_line_is_still_caught() {
    // `start` lost on the way: the requests below the numbering base give it away
    let f = Faults {
        reset_after: Some(40),
        drop_to_host: 0.0,
        ..Faults::default()
    };
    let mut s = with_faults(false, f, 19);
    s.marlin.boot_time = Duration::from_millis(10);
    let mut run_ok = false;
    for seed in 0..20 {
        s.seed = seed;
        let run = simulate(&std_job(), &s);
        check(&run, 0).unwrap();
        let e = run.result.as_ref().unwrap_err();
        assert_eq!(e.kind, ErrorKind::Reset);
        run_ok = true;
    }
    assert!(run_ok);
}

#[test]
fn port_vanishing_stops_with_the_resume_line() {
    for advanced in [false, true] {
        let f = Faults {
            vanish_after: Some(80),
            ..Faults::default()
        };
        let run = simulate(&std_job(), &with_faults(advanced, f, 20));
        check(&run, 0).unwrap();
        let e = run.result.as_ref().unwrap_err();
        assert_eq!(e.kind, ErrorKind::Link, "{e}");
        assert!(e.resume.is_some());
    }
}

#[test]
fn thirty_second_busy_period_needs_no_wall_time() {
    for advanced in [false, true] {
        let f = Faults {
            slow_command: Some((70, Duration::from_secs(30))),
            ..Faults::default()
        };
        let wall = std::time::Instant::now();
        let run = simulate(&std_job(), &with_faults(advanced, f, 21));
        completes(&run, 0);
        let s = run.result.as_ref().unwrap();
        assert_eq!(s.stats.timeouts, 0, "busy: processing must keep the link alive");
        assert!(run.sim_time >= Duration::from_secs(30));
        assert!(wall.elapsed() < Duration::from_secs(10));
    }
}

#[test]
fn silent_printer_is_given_up_after_bounded_probes() {
    let f = Faults {
        slow_command: Some((50, Duration::from_secs(100_000))),
        ..Faults::default()
    };
    let mut s = with_faults(false, f, 22);
    s.marlin.busy_interval = Duration::from_secs(1_000_000); // no keepalive at all
    let run = simulate(&std_job(), &s);
    check(&run, 0).unwrap();
    let e = run.result.as_ref().unwrap_err();
    assert_eq!(e.kind, ErrorKind::NoAnswer, "{e}");
    assert_eq!(e.stats.timeouts as u32, s.host.max_timeouts + 1);
    assert!(e.message.contains("stopped answering"));
    assert!(e.resume.is_some());
}

#[test]
fn long_heat_wait_with_temperature_lines_is_not_a_timeout() {
    let text = "M104 S0\nM109 S240\nG1 X5 Y5\nM190 S100\nG1 X6 Y6\n";
    let j = job(text, &JobOptions::default());
    let mut s = setup(false);
    s.marlin.heat_rate = 1.0; // 220 s to heat
    let run = simulate(&j, &s);
    completes(&run, 0);
    assert!(run.sim_time > Duration::from_secs(200));
    assert_eq!(run.result.as_ref().unwrap().stats.timeouts, 0);
}

#[test]
fn auto_reported_temperatures_do_not_hide_a_lost_line() {
    let text = "M155 S1\nG1 X1\nG1 X2\nG1 X3\nG1 X4\nG1 X5\n";
    let j = job(text, &JobOptions::default());
    // lose the first transmission of `G1 X2`
    let f = Faults {
        drop_exact: vec![j.n_of(2)],
        ..Faults::default()
    };
    let run = simulate(&j, &with_faults(false, f, 23));
    completes(&run, 0);
    let s = run.result.as_ref().unwrap();
    assert_eq!(s.stats.timeouts, 1, "the once-a-second reports must not reset the timeout");
    assert!(run.sim_time >= Duration::from_secs(30));
}

/// Job indices of lines that move the head (so the position tells whether they ran).
fn moving_lines(j: &nurbslice::serial::job::Job) -> Vec<usize> {
    (1..j.lines.len())
        .filter(|&i| {
            let (a, b) = (j.lines[i - 1].pos_after, j.lines[i].pos_after);
            (0..4).any(|k| match (a[k], b[k]) {
                (Some(x), Some(y)) => (x - y).abs() > 0.01,
                _ => false,
            }) && (0..4).all(|k| a[k].is_some() == b[k].is_some())
        })
        .collect()
}

#[test]
fn garbled_line_number_that_runs_unchecked_is_not_run_twice() {
    // Flip bit 5 of the first byte of a line: `N123 G1 ...` becomes `n123 G1 ...`, which
    // Marlin's case-insensitive parser runs without any check, while its line counter stays.
    let j = std_job();
    let moving = moving_lines(&j);
    for advanced in [false, true] {
        for &idx in &[moving[0], moving[5], moving[20], moving[40], moving[moving.len() - 1]] {
            let f = Faults {
                flip_exact: vec![(j.n_of(idx), 0, 5)],
                ..Faults::default()
            };
            let run = simulate(&j, &with_faults(advanced, f, 24));
            let v = check(&run, 0).unwrap_or_else(|e| panic!("line {idx}: {e}"));
            let unchecked: Vec<_> = run
                .link
                .printer
                .executed()
                .iter()
                .filter(|e| e.n.is_none() && e.known && e.text != "M105" && e.text != "M114")
                .collect();
            assert_eq!(unchecked.len(), 1, "the flip must make Marlin run a line unchecked");
            assert_eq!(unchecked[0].text, j.lines[idx].text);
            let s = run.result.as_ref().unwrap_or_else(|e| panic!("line {idx}: {e}"));
            assert_eq!(s.outcome, Outcome::Completed);
            assert_eq!(s.stats.replaced, vec![idx], "{v}");
        }
    }
}

#[test]
fn garbled_line_that_cannot_be_placed_is_repeated_only_when_harmless() {
    // `G1 Z0.30 F600` right after `G1 Z0.3`: the position cannot tell whether it ran.
    let j = std_job();
    let idx = j.lines.iter().position(|l| l.text == "G1 Z0.30 F600").unwrap();
    let f = Faults {
        flip_exact: vec![(j.n_of(idx), 0, 5)],
        ..Faults::default()
    };
    let run = simulate(&j, &with_faults(false, f, 25));
    let v = check(&run, 0).unwrap();
    assert!(v.contains("1 harmless repeats"), "{v}");
}
