#!/usr/bin/env python3
"""Plan a task with its learned constraints, or a baseline, and validate the path (``lfd-plan``).

The code is in ``pipeline.cli.plan``; ``--help`` lists the options."""
import sys

from pipeline.cli.plan import main

if __name__ == "__main__":
    sys.exit(main())
