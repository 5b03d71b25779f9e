"""The simulated airframe's physics: rigid-body dynamics, parameters, wind, collision."""
