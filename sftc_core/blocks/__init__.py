"""Co-simulation blocks: the port tables and step functions that the FMUs wrap.

Each block maps FMI-style parameter/input/output attributes onto the core
objects. The FMU scripts in ``fmus/`` register these ports with pythonfmu; the
in-process reference loop drives the same blocks directly.
"""
