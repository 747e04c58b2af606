"""The version of esmc_agent (a module of its own, so that persistence needs no import of the package)."""

__version__ = "0.1.0"
