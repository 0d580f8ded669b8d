"""uavplan benchmarks: run from the repository root as `python -m bench.NAME` (see BENCHMARKS.md)."""
