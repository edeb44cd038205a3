"""Data package: the built-in robot descriptions (installed as ``parallel_ctc.robots``)."""
