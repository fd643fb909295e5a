#!/usr/bin/env python3
"""Regenerate the committed demonstrations of the paper tasks (``lfd-make-demos``).

The code is in ``pipeline.cli.make_demos``; ``--help`` lists the options."""
import sys

from pipeline.cli.make_demos import main

if __name__ == "__main__":
    sys.exit(main())
