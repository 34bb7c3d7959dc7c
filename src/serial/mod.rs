//! Host side of the Marlin serial protocol: stream G-code to a printer.
