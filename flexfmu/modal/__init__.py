"""Modal reduction: normal modes, Craig-Bampton, inertia invariants, reduced bodies.

Consumes :class:`flexfmu.fe.FEModel`; knows nothing of scenes or multibody systems.
"""
