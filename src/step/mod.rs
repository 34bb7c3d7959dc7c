//! STEP reading: Part 21 syntax, units, product structure, geometry and topology.
