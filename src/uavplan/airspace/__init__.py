"""Airspace: polygon zones and their compiled kernels, the exact shortest path around zones and
threat disks, and the readers of airspace files (GeoJSON, KML, QGroundControl .plan). Nothing
here knows about scenarios' costs, optimizers or planning."""
