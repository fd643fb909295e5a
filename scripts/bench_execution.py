#!/usr/bin/env python3
"""End-to-end runs for tasks x seeds x retimers, one CSV row per run.

The code is in ``pipeline.benchmarks.cli.execution``; ``--help`` lists the options."""
import sys

from pipeline.benchmarks.cli.execution import main

if __name__ == "__main__":
    sys.exit(main())
