"""coland: coordinated landing of several thrust-vectoring aircraft on JSBSim.

Packages: ``coland.harness`` (simulation side: scenarios, FDM wrapper, fleet, telemetry, metrics,
CLI) and ``coland.controllers`` (control side: pure numpy, never imports jsbsim/pandas/matplotlib).
``coland.aircraft`` holds the JSBSim aircraft data.
"""

__version__ = "0.1.0"
