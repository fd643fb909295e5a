#!/usr/bin/env python3
"""Transfer tasks beyond the demonstration against the pose-constraint scopes, the race and two
demonstrations (results/transfer_beyond.md).

The code is in ``pipeline.benchmarks.cli.transfer_beyond``; ``--help`` lists the options."""
import sys

from pipeline.benchmarks.cli.transfer_beyond import main

if __name__ == "__main__":
    sys.exit(main())
