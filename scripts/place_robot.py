#!/usr/bin/env python3
"""Find a base pose for a robot on a task (``lfd-place-robot``).

The code is in ``pipeline.cli.place_robot``; ``--help`` lists the options."""
import sys

from pipeline.cli.place_robot import main

if __name__ == "__main__":
    sys.exit(main())
