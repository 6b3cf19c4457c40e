"""Experiments: benchmarks and the reproduction of the paper's results."""
