"""Running the simulator: clocks, the UDP server loop, in-process use."""
