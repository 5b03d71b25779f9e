"""The simulated airframe: dynamics, parameters, wind, collision, the stepped vehicle and closed-
loop flight without MAVLink.
"""
