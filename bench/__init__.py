"""Benchmarks of soft_arm (make bench). Results: bench/results.json and bench/results.md."""
