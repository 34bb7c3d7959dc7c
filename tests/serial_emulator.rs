//! The Marlin emulator alone, fed bytes by hand: line numbers and checksums checked the way
//! Marlin's queue does (Marlin/src/gcode/queue.cpp), the 4-command buffer, the 127-byte receive
//! buffer, ok / Resend / Error / busy / temperatures / M109 waits, and the executed list. Also the
//! reply parser and the file reader the host puts in front of it.

use std::time::Duration;

use nurbslice::serial::emulator::{Marlin, MarlinConfig};
use nurbslice::serial::job::{Job, JobOptions};
use nurbslice::serial::program::Program;
use nurbslice::serial::reply::{Reply, parse};
use nurbslice::serial::wire::{MAX_LINE, checksum, numbered};

/// A printer that has finished booting, its banner read.
fn booted(cfg: MarlinConfig) -> Marlin {
    let boot = cfg.boot_time;
    let mut m = Marlin::new(cfg);
    m.advance(boot);
    let banner = String::from_utf8(m.take_output()).unwrap();
    assert!(banner.starts_with("start\n"), "{banner}");
    m
}

fn printer() -> Marlin {
    booted(MarlinConfig::default())
}

/// Send raw bytes, let `secs` pass, return what the printer printed, line by line.
fn talk(m: &mut Marlin, bytes: &str, secs: f64) -> Vec<String> {
    m.receive(bytes.as_bytes());
    let t = m.now() + Duration::from_secs_f64(secs);
    m.advance(t);
    String::from_utf8(m.take_output())
        .unwrap()
        .lines()
        .map(str::to_string)
        .collect()
}

fn line(n: i64, cmd: &str) -> String {
    format!("{}\n", numbered(n, cmd))
}

#[test]
fn checksum_is_the_xor_of_every_byte_before_the_star() {
    // Values worked out by hand (XOR of the ASCII codes), not with the code under test.
    assert_eq!(numbered(0, "M110 N0"), "N0 M110 N0*125");
    assert_eq!(numbered(1, "G1 X5"), "N1 G1 X5*100");
    assert_eq!(numbered(101, "M105"), "N101 M105*39");
    assert_eq!(checksum(b""), 0);
    assert_eq!(checksum(b"AA"), 0);
}

#[test]
fn numbered_line_with_the_next_number_and_its_checksum_runs() {
    let mut m = printer();
    assert_eq!(talk(&mut m, &line(0, "M110 N0"), 0.01), vec!["ok"]);
    assert_eq!(talk(&mut m, &line(1, "G1 X5 Y2"), 0.01), vec!["ok"]);
    assert_eq!(m.last_line(), 1);
    let ex = m.executed();
    assert_eq!(ex.len(), 2);
    assert_eq!(
        (ex[1].n, ex[1].text.as_str(), ex[1].known),
        (Some(1), "G1 X5 Y2", true)
    );
    assert_eq!(m.position()[..2], [5.0, 2.0]);
}

#[test]
fn line_number_is_checked_before_the_checksum() {
    let mut m = printer();
    talk(&mut m, &line(1, "G1 X1"), 0.01);
    // wrong number AND wrong checksum: Marlin reports the number
    let out = talk(&mut m, "N3 G1 X2*0\n", 0.01);
    assert_eq!(
        out,
        vec![
            "Error:Line Number is not Last Line Number+1, Last Line: 1",
            "Resend: 2"
        ]
    );
    assert_eq!((m.stats.line_errors, m.stats.checksum_errors), (1, 0));
    assert_eq!(m.executed().len(), 1, "a refused line must not run");
    assert_eq!(m.last_line(), 1);
}

#[test]
fn checksum_mismatch_and_missing_checksum_are_refused_with_resend() {
    let mut m = printer();
    talk(&mut m, &line(1, "G1 X1"), 0.01);
    let good = numbered(2, "G1 X2");
    let (body, cs) = good.rsplit_once('*').unwrap();
    let bad = format!("{body}*{}\n", cs.parse::<u8>().unwrap() ^ 1);
    assert_eq!(
        talk(&mut m, &bad, 0.01),
        vec!["Error:checksum mismatch, Last Line: 1", "Resend: 2"]
    );
    assert_eq!(
        talk(&mut m, "N2 G1 X2\n", 0.01),
        vec![
            "Error:No Checksum with line number, Last Line: 1",
            "Resend: 2"
        ]
    );
    // a comment before the checksum takes the checksum with it (Marlin drops `;...` first)
    let body = "N2 G1 X2 ;move";
    let with_comment = format!("{body}*{}\n", checksum(body.as_bytes()));
    assert_eq!(
        talk(&mut m, &with_comment, 0.01),
        vec![
            "Error:No Checksum with line number, Last Line: 1",
            "Resend: 2"
        ]
    );
    assert_eq!(
        (m.stats.checksum_errors, m.stats.no_checksum_errors),
        (1, 2)
    );
    // the right line is then accepted
    assert_eq!(talk(&mut m, &format!("{good}\n"), 0.01), vec!["ok"]);
    assert_eq!(m.executed().len(), 2);
}

#[test]
fn m110_sets_the_line_counter() {
    let mut m = printer();
    assert_eq!(talk(&mut m, &line(100, "M110 N100"), 0.01), vec!["ok"]);
    assert_eq!(m.last_line(), 100);
    assert_eq!(talk(&mut m, &line(101, "G1 X1"), 0.01), vec!["ok"]);
    let out = talk(&mut m, &line(1, "G1 X2"), 0.01);
    assert_eq!(out[1], "Resend: 102");
}

#[test]
fn ok_after_resend_and_rs_variants() {
    let mut m = booted(MarlinConfig {
        ok_after_resend: true,
        ..MarlinConfig::default()
    });
    let out = talk(&mut m, "N5 G1 X2*0\n", 0.01);
    assert_eq!(out[1..], ["Resend: 1", "ok"]);
    let mut m = booted(MarlinConfig {
        rs_resend: true,
        ..MarlinConfig::default()
    });
    let out = talk(&mut m, "N5 G1 X2*0\n", 0.01);
    assert_eq!(out[1], "rs 1");
    assert_eq!(parse(&out[1]), Reply::Resend(1));
}

/// Text of an `M117` whose numbered line under `n` is exactly `len` characters.
fn m117_of_length(n: i64, len: usize) -> String {
    for pad in 0..120 {
        for last in ['A', 'B', 'C', 'D', 'E', 'F', 'G', 'H'] {
            let t = format!("M117 {}{last}", "A".repeat(pad));
            if numbered(n, &t).len() == len {
                return t;
            }
        }
    }
    panic!("no M117 of {len} characters");
}

#[test]
fn longest_line_is_95_characters_in_the_emulator_and_in_the_job() {
    let opts = JobOptions::default();
    let n = opts.line_base + 1;
    for (len, fits) in [
        (MAX_LINE - 1, true),
        (MAX_LINE, true),
        (MAX_LINE + 1, false),
        (MAX_LINE + 5, false),
    ] {
        let text = m117_of_length(n, len);
        // the firmware: 95 characters are kept, a longer line loses its checksum
        let mut m = printer();
        talk(&mut m, &line(n - 1, &format!("M110 N{}", n - 1)), 0.01);
        let out = talk(&mut m, &line(n, &text), 0.01);
        if fits {
            assert_eq!(out, vec!["ok"], "{len} characters");
        } else {
            // cut at 95: the checksum loses digits (mismatch) or goes altogether (no checksum)
            assert!(
                out[0].starts_with("Error:checksum mismatch")
                    || out[0].starts_with("Error:No Checksum"),
                "{len} characters: {out:?}"
            );
            assert_eq!(out[1], format!("Resend: {n}"));
            assert_eq!(m.executed().len(), 1, "only the M110 ran");
        }
        // the host: the same line is refused before anything is sent, naming the file line
        // the same length as job line 1 (N102), after a command and a comment line
        let text2 = m117_of_length(n + 1, len);
        let file = format!("G28\n; comment\n{text2}\nG1 X1\n");
        let prog = Program::parse("long.gcode", file.as_bytes()).unwrap();
        // first in the file, the line is sent as N<n>, as above
        let prog_first =
            Program::parse("long.gcode", format!("{text}\nG1 X1\n").as_bytes()).unwrap();
        let r = Job::new(&prog_first, &opts);
        assert_eq!(r.is_ok(), fits, "{len} characters: {:?}", r.err());
        if !fits {
            let e = Job::new(&prog, &opts).unwrap_err();
            assert_eq!(e.line, 3, "{e}");
            let msg = e.to_string();
            assert!(msg.starts_with("long.gcode:3: "), "{msg}");
            assert!(
                msg.contains("95") && msg.contains("Nothing was sent"),
                "{msg}"
            );
        }
    }
}

#[test]
fn buffer_holds_four_commands_and_reads_no_more_until_one_finishes() {
    let mut m = booted(MarlinConfig {
        exec_time: Duration::from_millis(100),
        ..MarlinConfig::default()
    });
    let mut all = String::new();
    for i in 1..=7 {
        all.push_str(&line(i, &format!("G1 X{i}")));
    }
    assert!(all.len() < 127);
    let out = talk(&mut m, &all, 0.05);
    assert!(out.is_empty(), "{out:?}");
    assert_eq!(
        m.stats.max_held, 4,
        "BUFSIZE 4, including the command running"
    );
    assert_eq!(m.last_line(), 4, "lines 5.. wait in the receive buffer");
    let out = talk(&mut m, "", 1.0);
    assert_eq!(out, vec!["ok"; 7]);
    assert_eq!(m.stats.max_held, 4);
    let ran: Vec<Option<i64>> = m.executed().iter().map(|e| e.n).collect();
    assert_eq!(ran, (1..=7).map(Some).collect::<Vec<_>>());
    // one at a time, 100 ms each
    let at: Vec<u128> = m.executed().iter().map(|e| e.at.as_millis()).collect();
    assert!(at.windows(2).all(|w| w[1] - w[0] >= 100), "{at:?}");
}

#[test]
fn receive_buffer_drops_what_overflows() {
    let mut m = printer();
    let junk = "G4 P0\n".repeat(40); // 240 bytes at once
    m.receive(junk.as_bytes());
    assert_eq!(m.stats.rx_overflow_bytes, 240 - 127);
}

#[test]
fn advanced_ok_reports_line_planner_and_buffer() {
    let mut m = booted(MarlinConfig {
        advanced_ok: true,
        ..MarlinConfig::default()
    });
    let out = talk(&mut m, &line(1, "G1 X1"), 0.01);
    assert_eq!(out, vec!["ok N1 P15 B3"]);
    match parse(&out[0]) {
        Reply::Ok { n, p, b, temps } => {
            assert_eq!((n, p, b, temps), (Some(1), Some(15), Some(3), None))
        }
        r => panic!("{r:?}"),
    }
}

#[test]
fn m105_answers_with_temperatures_on_its_ok() {
    let mut m = printer();
    talk(&mut m, &line(1, "M104 S210"), 0.01);
    let out = talk(&mut m, &line(2, "M105"), 0.01);
    assert_eq!(out.len(), 1);
    assert!(out[0].starts_with("ok T:"), "{out:?}");
    match parse(&out[0]) {
        Reply::Ok { temps: Some(t), .. } => assert_eq!(t.hotend.unwrap().1, 210.0),
        r => panic!("{r:?}"),
    }
}

#[test]
fn m109_waits_printing_temperatures_every_second_then_answers_ok() {
    let mut m = printer(); // 4 °C/s, 10 s residency
    let t0 = m.now().as_secs_f64();
    let out = talk(&mut m, &line(1, "M109 S60"), 25.0);
    let temps: Vec<&String> = out.iter().filter(|l| l.starts_with(" T:")).collect();
    // (60 - 22) / 4 = 9.5 s to heat, 10 s residency: a line a second
    assert!((18..=21).contains(&temps.len()), "{out:?}");
    assert!(temps.iter().all(|l| l.contains(" W:")));
    assert_eq!(out.last().unwrap(), "ok", "ok only once the wait is over");
    assert_eq!(out.iter().filter(|l| *l == "ok").count(), 1);
    match parse(temps[0]) {
        Reply::Temperature { temps, waiting } => {
            assert!(waiting);
            assert_eq!(temps.hotend.unwrap().1, 60.0);
        }
        r => panic!("{r:?}"),
    }
    let done = m.executed()[0].at.as_secs_f64() - t0;
    assert!((19.0..20.5).contains(&done), "{done}");
}

#[test]
fn long_command_prints_busy_every_two_seconds() {
    let mut m = booted(MarlinConfig {
        home_time: Duration::from_secs(7),
        ..MarlinConfig::default()
    });
    let out = talk(&mut m, &line(1, "G28"), 10.0);
    assert_eq!(
        out.iter().filter(|l| *l == "echo:busy: processing").count(),
        3,
        "{out:?}"
    );
    assert_eq!(out.last().unwrap(), "ok");
    assert_eq!(parse("echo:busy: processing"), Reply::Busy);
}

#[test]
fn auto_report_prints_temperatures_without_ok() {
    let mut m = printer();
    talk(&mut m, &line(1, "M155 S1"), 0.01);
    let out = talk(&mut m, "", 3.5);
    assert_eq!(out.len(), 3, "{out:?}");
    assert!(
        out.iter()
            .all(|l| matches!(parse(l), Reply::Temperature { waiting: false, .. }))
    );
}

#[test]
fn g5_is_unknown_without_bezier_support_and_moves_with_it() {
    let g5 = "G5 I0 J3 P0 Q-3 X1 Y1 E0.1";
    let mut m = printer();
    let out = talk(&mut m, &line(1, g5), 0.01);
    assert_eq!(
        out,
        vec![format!("echo:Unknown command: \"{g5}\""), "ok".to_string()]
    );
    assert_eq!(parse(&out[0]), Reply::Unknown(g5.to_string()));
    assert!(!m.executed()[0].known);
    assert_eq!(m.position(), [0.0; 4], "the move is silently skipped");
    let mut m = booted(MarlinConfig {
        bezier: true,
        ..MarlinConfig::default()
    });
    assert_eq!(talk(&mut m, &line(1, g5), 0.01), vec!["ok"]);
    assert_eq!(m.position(), [1.0, 1.0, 0.0, 0.1]);
    // the host's probe: a parameterless G5 moves and extrudes nothing
    talk(&mut m, &line(2, "G5"), 0.01);
    assert_eq!(m.position(), [1.0, 1.0, 0.0, 0.1]);
}

#[test]
fn unnumbered_line_runs_unchecked_even_in_lower_case() {
    // The protocol's blind spot the host guards against: `N12` with bit 5 flipped is `n12`.
    let mut m = printer();
    talk(&mut m, &line(1, "G1 X1"), 0.01);
    assert_eq!(talk(&mut m, "n2 G1 X7*0\n", 0.01), vec!["ok"]);
    assert_eq!(m.last_line(), 1, "the counter did not move");
    assert_eq!(m.executed()[1].n, None);
    assert_eq!(m.position()[0], 7.0);
}

#[test]
fn reset_loses_the_queue_and_the_bytes_sent_while_booting() {
    let mut m = printer();
    talk(&mut m, &line(5, "M110 N5"), 0.01);
    m.reset();
    assert!(talk(&mut m, &line(6, "G1 X1"), 0.5).is_empty());
    assert_eq!(m.stats.bytes_lost_booting, line(6, "G1 X1").len());
    let out = talk(&mut m, "", 1.5);
    assert_eq!(out[0], "start");
    assert_eq!(m.last_line(), 0);
    assert_eq!(
        m.executed().len(),
        1,
        "the executed list is kept across resets"
    );
}

#[test]
fn m112_halts_at_once() {
    let mut m = printer();
    let out = talk(&mut m, "M112\n", 0.01);
    assert_eq!(out, vec!["Error:Printer halted. kill() called!"]);
    assert!(m.halted());
    assert!(matches!(parse(&out[0]), Reply::Error { fatal: true, .. }));
    assert!(talk(&mut m, &line(1, "G1 X1"), 1.0).is_empty());
}

#[test]
fn replies_the_host_understands() {
    assert_eq!(parse("Resend: 12"), Reply::Resend(12));
    assert_eq!(parse("Resend:N12"), Reply::Resend(12));
    assert_eq!(parse("rs 12"), Reply::Resend(12));
    assert_eq!(parse("rs N12"), Reply::Resend(12));
    assert!(
        matches!(parse("Resend: 1x2"), Reply::Other(_)),
        "a garbled number is no request"
    );
    assert!(matches!(
        parse("Error:checksum mismatch, Last Line: 5"),
        Reply::Error { fatal: false, .. }
    ));
    assert!(matches!(
        parse("Error:Thermal Runaway, system stopped! Heater_ID: 0"),
        Reply::Error { fatal: true, .. }
    ));
    match parse("ok T:210.00 /210.00 B:60.00 /60.00 @:127 B@:0") {
        Reply::Ok {
            n: None,
            temps: Some(t),
            ..
        } => {
            assert_eq!(t.hotend, Some((210.0, 210.0)));
            assert_eq!(t.bed, Some((60.0, 60.0)));
        }
        r => panic!("{r:?}"),
    }
    assert_eq!(parse("start"), Reply::Start);
    assert_eq!(
        parse("X:10.00 Y:5.00 Z:0.20 E:3.00 Count X:800 Y:400 Z:80"),
        Reply::Position([10.0, 5.0, 0.2, 3.0])
    );
}

#[test]
fn file_reader_strips_comments_blank_lines_and_old_numbering() {
    let text = ";FLAVOR:Marlin\n\nG28 ; home\n   \nN7 G1 X1 Y2*99\n;LAYER:0\nM110 N0\nG1 X3 ;; two\n\
                ;LAYER:1\r\nG1 X4\r\n";
    let p = Program::parse("t.gcode", text.as_bytes()).unwrap();
    let got: Vec<(usize, &str, Option<i64>)> = p
        .commands
        .iter()
        .map(|c| (c.line, c.text.as_str(), c.layer))
        .collect();
    assert_eq!(
        got,
        vec![
            (3, "G28", None),
            (5, "G1 X1 Y2", None),
            (8, "G1 X3", Some(0)),
            (10, "G1 X4", Some(1)),
        ]
    );
    assert_eq!(p.total_lines, 10);
    assert_eq!(p.layer_count, Some(2));
    assert!(p.warnings.iter().any(|w| w.contains("M110")));
    // what goes on the wire: numbered, checksummed, no comment
    let j = Job::new(&p, &JobOptions::default()).unwrap();
    assert_eq!(j.wire(0), "N101 G28*19\n"); // XOR worked out by hand
    assert!(
        j.lines
            .iter()
            .all(|l| !l.text.contains(';') && !l.text.is_empty())
    );
}
