"""The release number of elastic-pin, in one place (the facade re-exports it as ``__version__``;
saved simulation results record it)."""

__version__ = "0.1.0"
