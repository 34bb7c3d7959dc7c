//! Host side of the Marlin serial protocol: stream G-code to a printer.
//!
//! Data flows one way through this module:
//! [`program`] (read a G-code file: strip comments, keep file line numbers, layers)
//! -> [`job`] (number every line, check the 95-character limit, add the resume prelude, the G5
//! probe and the final sentinel) -> [`host`] (the protocol engine: handshake, flow control by
//! `ok`, resends, timeouts, Ctrl-C) over a [`transport::Transport`] (a serial port, a pty, or the
//! simulated link of [`sim`]).
//!
//! For tests and benchmarks: [`emulator`] is a Marlin model (line numbers and checksums exactly as
//! Marlin's queue, a 4-command buffer, ok / Resend / busy / temperatures / M109 waits, optional
//! ADVANCED_OK and BEZIER_CURVE_SUPPORT) that records every command it executed; [`faults`]
//! injects link faults; [`sim`] runs host and emulator on a simulated clock; [`pty`] runs the
//! emulator on a pseudo-terminal.
//!
//! [`cli`] holds the `send` subcommand's arguments and entry point.

pub mod cli;
pub mod emulator;
pub mod faults;
pub mod host;
pub mod job;
pub mod machine;
pub mod program;
pub mod progress;
pub mod pty;
pub mod reply;
pub mod signal;
pub mod sim;
pub mod transport;
pub mod wire;
