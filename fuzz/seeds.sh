#!/bin/sh
# Seed corpus for the load_and_slice target: the small fixtures.
set -e
cd "$(dirname "$0")"
mkdir -p corpus/load_and_slice
for f in box box_holes cone cylinder extruded_spline inch_part loft revolve_spline sphere tilted_cylinder torus void_box assembly_nested; do
    cp "../models/fixtures/$f.step" "corpus/load_and_slice/$f.step"
done
