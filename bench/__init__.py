"""Benchmarks of the farm fleet manager: figures against the issue's limits, never pass/fail."""
