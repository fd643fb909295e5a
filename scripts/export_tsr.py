#!/usr/bin/env python3
"""Write the learned constraints as standard TSR files (``lfd-export-tsr``).

The code is in ``pipeline.cli.export_tsr``; ``--help`` lists the options."""
import sys

from pipeline.cli.export_tsr import main

if __name__ == "__main__":
    sys.exit(main())
