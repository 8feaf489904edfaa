"""Link fault-injection proxy: sits between a host and the controller's link pty and drops, corrupts,
duplicates, delays and reorders bytes at configurable, seeded rates, counting what it did."""

from .faults import ByteFaults, FaultCounters, LinkFaults
from .proxy import LinkProxy, ProxyError

__all__ = ["ByteFaults", "FaultCounters", "LinkFaults", "LinkProxy", "ProxyError"]
