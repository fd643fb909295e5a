"""The generators of what ships with the tasks: the paper tasks' synthetic demonstrations
(:mod:`~tasks.generators.paper_demos`, from :mod:`~tasks.generators.demo_script` and
:mod:`~tasks.generators.demo_capture`) and the two example user tasks (:mod:`~tasks.generators.examples`).
Nothing a user's own task needs lives here; the tools ``make_demos.py`` and ``make_example_tasks.py`` run them."""
from tasks.generators.demo_script import DemoConfig, PassageExit, generator_clearance_m, passage_exit
from tasks.generators.paper_demos import (DEMO_SEEDS, SECOND_DEMOS, noiseless_path, synthesize_demo, write_demo,
                                          write_second_demo)

__all__ = ["DemoConfig", "PassageExit", "passage_exit", "generator_clearance_m", "DEMO_SEEDS", "SECOND_DEMOS",
           "noiseless_path", "synthesize_demo", "write_demo", "write_second_demo"]
