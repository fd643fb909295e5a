#!/usr/bin/env python3
"""Mocap import speed and memory on a long Motive take, against a bare read_csv.

The code is in ``pipeline.benchmarks.cli.mocap_io``; ``--help`` lists the options."""
import sys

from pipeline.benchmarks.cli.mocap_io import main

if __name__ == "__main__":
    sys.exit(main())
