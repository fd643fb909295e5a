"""The stages of the pipeline (Li & Berenson, ISRR 2016): demonstration, learning, planning, retiming,
execution and the run; ``pipeline.benchmarks`` holds the measurements, ``pipeline.cli`` the tools."""
from ._quiet import import_pybullet_quietly

import_pybullet_quietly()  # the first import of PyBullet in any process that uses the pipeline
