"""The stages of the pipeline (Li & Berenson, ISRR 2016), one sub-package each, lowest first:

- :mod:`pipeline.core`: the ground floor every stage stands on (errors, caches, PyBullet, TSRs, tables);
- :mod:`pipeline.learning`: demonstration -> learned constraints (the paper's Section 4);
- :mod:`pipeline.planning`: the planners (Section 5), pure numpy behind small protocols;
- :mod:`pipeline.execution`: retiming, the physics run with compliance, the video;
- :mod:`pipeline.outputs`: what a run leaves for people (report page, plots, recording, TSR files);
- :mod:`pipeline.plan_stage`, :mod:`pipeline.placement`, :mod:`pipeline.run`: the stages joined;
- :mod:`pipeline.cli` (the tools) and :mod:`pipeline.benchmarks` (the measurements) on top.

This package imports none of them: ``import pipeline.planning`` loads the planners alone.
"""
