"""Design studies: sweeps of a scenario's numbers and controller tuning, run as tasks on
dask.distributed (``flexfmu sweep``, ``flexfmu tune``; the study format in
docs/study_format.md)."""
