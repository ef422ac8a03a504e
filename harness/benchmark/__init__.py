"""The speed benchmark (harness/bench.py)."""
