"""The native kernel: the compiled plant in C (``src/``, contract ``src/flexfmu_kernel.h``)
and its thin Python binding (:mod:`.binding`)."""
