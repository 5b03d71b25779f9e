"""The simulated vehicle: the airframe with its flight controller, stepped at a fixed rate;
closed-loop flight without MAVLink.
"""
