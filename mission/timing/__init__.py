"""The timed trajectory: jerk-limited and TOPP-style profiles, yaw, checks."""
