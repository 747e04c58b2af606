"""Benchmarks: the paper's figures, eSMC against SB3, and speed. Run as ``python -m benchmarks.<name>``."""
