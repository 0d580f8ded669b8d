"""The peer benchmark (`python -m bench.peers`): other libraries' optimizers and OMPL's planners
against uavplan's pipeline on the same problems, budgets and seeds (run.py drives it; methods.py
lists the methods, help.py gives them the same seeds and polish, tables.py renders the tables)."""
