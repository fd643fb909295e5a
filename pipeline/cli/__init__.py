"""The command-line tools (``lfd-run``, ``lfd-learn``, ``lfd-plan``, ``lfd-show``, ``lfd-make-demos``),
also run as ``scripts/*.py``. Exit codes: 0 done, 1 a stage or the planner failed, 2 bad input."""
