"""Readers of FE data from other codes; each returns an :class:`~flexfmu.fe.FEModel`."""

from .ansys_binary import (read_archive_nodes, read_archive_solids, read_full, read_rst_modes,
                           with_solid_elements)
from .ansys_text import read_harwell_boeing, read_mapping, read_matrix_market, read_nlist

__all__ = ["read_archive_nodes", "read_archive_solids", "read_full", "read_harwell_boeing",
           "read_mapping", "read_matrix_market", "read_nlist", "read_rst_modes",
           "with_solid_elements"]
