"""What the integration tests and the reliability bench both run against the emulated controller:
a controller brought to a known state, runs of segments through a faulty link (the Python client
and braced), bus faults injected in the simulator and process faults (host killed, controller
restarted), each measured the same way for a test's assertions and a bench's table."""
