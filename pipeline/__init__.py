"""The stages of the pipeline (Li & Berenson, ISRR 2016): demonstration, learning, planning, retiming,
execution and the run; ``pipeline.benchmarks`` holds the measurements, ``pipeline.cli`` the tools."""
