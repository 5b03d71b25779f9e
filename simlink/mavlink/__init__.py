"""simlink's MAVLink face: codec, telemetry, command, offboard, mission and parameter servers.

Each module is a pure protocol layer: it turns decoded messages into calls on the autopilot and
returns messages to send; none of them owns a socket or a clock (``simlink.harness.serve`` does).
"""
