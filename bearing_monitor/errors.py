"""Project exception types shared by the core, the nodes and the CLI."""


class BearingMonitorError(Exception):
    """Base class of every error this package raises on purpose."""


class ConfigError(BearingMonitorError, ValueError):
    """A configuration value is invalid; the message names it and its value."""


class InputError(BearingMonitorError, ValueError):
    """Input data (a file, a bag, a block of samples) is unusable; says why."""


class SimulationError(BearingMonitorError, RuntimeError):
    """The integrator diverged or produced non-finite samples."""
