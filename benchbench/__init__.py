"""benchbench: benchmark of virtual point detection and tracking on the wheel and the rail."""

__version__ = "0.1.0"
