"""The QGroundControl ``.plan`` and the waypoints PX4 flies in Mission mode."""
