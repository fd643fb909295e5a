"""Benchmarks and fuzz campaigns: measurement code kept out of the product modules; the scripts in
``scripts/`` call it."""
