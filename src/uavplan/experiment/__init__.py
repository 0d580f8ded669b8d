"""Experiments: campaigns of many seeded runs, their store and executors, typed run records,
statistics, tables and output files, and reference costs."""
