#!/usr/bin/env python3
"""Fuzz the mocap importers with mutated real exports.

The code is in ``pipeline.benchmarks.cli.fuzz_mocap``; ``--help`` lists the options."""
import sys

from pipeline.benchmarks.cli.fuzz_mocap import main

if __name__ == "__main__":
    sys.exit(main())
