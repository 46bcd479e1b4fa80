"""Benchmarks: run time against error, written as CSV and plots (not timed assertions)."""
