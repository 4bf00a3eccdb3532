"""seahinf: H-infinity model-matching impedance control for series elastic actuators."""

__version__ = "0.1.0"
