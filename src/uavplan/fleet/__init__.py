"""Fleets: many flights in one airspace, planned in priority order against each other's 4D
intents, with an independent separation check (file.py reads the fleet file, planner.py plans
it, summary.py writes fleet.json and fleet.md)."""
