"""Standalone check of the aircraft with JSBSim's own program (see ``../README.md``)."""
