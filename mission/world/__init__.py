"""The world map (occupancy grid, distance transform) and shortest paths in it."""
