"""The benchmark command-line tools (``lfd-benchmark`` and ``scripts/bench_*.py``)."""
