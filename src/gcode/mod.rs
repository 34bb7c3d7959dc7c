//! Marlin G-code: dialects, extrusion, writer, parser, verifier.
