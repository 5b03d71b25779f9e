"""MAVLink without a vehicle: connection URLs, mission items, flight clocks."""
