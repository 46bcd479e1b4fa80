"""flexfmu: flexible multibody dynamics in the floating frame of reference.

The package follows one data flow (see ``docs`` and the README):
finite element model (:mod:`flexfmu.fe`) -> reduced flexible body
(:mod:`flexfmu.modal`) -> multibody system -> integrator -> results.
"""

__version__ = "0.1.0"
