"""The case library: pedestrian, lane change, left turn, Alice intersections."""
