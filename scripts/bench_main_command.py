#!/usr/bin/env python3
"""The README's main command timed from start to exit, cold and warm (results/main_command.json).

The code is in ``pipeline.benchmarks.cli.main_command``; ``--help`` lists the options."""
import sys

from pipeline.benchmarks.cli.main_command import main

if __name__ == "__main__":
    sys.exit(main())
