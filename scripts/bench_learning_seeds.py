#!/usr/bin/env python3
"""Planning on the constraints of several learning seeds.

The code is in ``pipeline.benchmarks.cli.learning_seeds``; ``--help`` lists the options."""
import sys

from pipeline.benchmarks.cli.learning_seeds import main

if __name__ == "__main__":
    sys.exit(main())
