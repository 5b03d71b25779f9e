"""Talking to a vehicle: link state, mission protocol, offboard, Mission mode, the flight report."""
