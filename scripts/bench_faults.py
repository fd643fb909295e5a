#!/usr/bin/env python3
"""Execution against a world that differs from the planning model (results/faults/).

The code is in ``pipeline.benchmarks.cli.faults``; ``--help`` lists the options."""
import sys

from pipeline.benchmarks.cli.faults import main

if __name__ == "__main__":
    sys.exit(main())
