"""The paper's fuzzy control allocator: Gaussian Mamdani FIS for the elevator and the TVC nozzle.

``spec`` defines the two FIS (sets, rule bases, the 10 decision variables and their bounds),
``engine`` evaluates them fast and batched (numba), ``reference`` through scikit-fuzzy (slow, the
reference implementation), ``allocator`` is the controller that flies them.
"""
