"""The child process of :mod:`.ansys_binary`: ``python -m flexfmu.fe.readers.ansys_child
KIND FILE OUT.npz`` reads an ANSYS binary file with ansys-mapdl-reader and writes its
arrays to OUT.npz (no pickles). KIND is ``full``, ``rst`` or ``archive``. A reader error
is printed as one line on stderr (exit 3); a reader that crashes takes only this process."""

from __future__ import annotations

import sys

import numpy as np


def full(path: str) -> dict:
    from ansys.mapdl import reader
    f = reader.read_binary(path)
    dof_ref, k, m = f.load_km(as_sparse=True, sort=True)
    k, m = k.tocoo(), (m.tocoo() if m is not None else None)
    return {"dof_ref": np.asarray(dof_ref), "const": np.asarray(f.const).reshape(-1, 2),
            "numdof": np.array(int(f._header["numdof"])), "shape": np.array(k.shape),
            "k_row": k.row, "k_col": k.col, "k_data": k.data,
            "m_row": m.row if m is not None else np.zeros(0, int),
            "m_col": m.col if m is not None else np.zeros(0, int),
            "m_data": m.data if m is not None else np.zeros(0)}


def rst(path: str) -> dict:
    from ansys.mapdl import reader
    r = reader.read_binary(path)
    node_ids = np.asarray(r.mesh.nnum)
    sets = []
    for i in range(r.nsets):
        nn, d = r.nodal_solution(i)
        if not np.array_equal(nn, node_ids):
            order = {int(n): k for k, n in enumerate(nn)}
            d = d[[order[int(n)] for n in node_ids]]
        sets.append(np.asarray(d, float))
    return {"node_ids": node_ids, "coords": np.asarray(r.mesh.nodes, float)[:, :3],
            "frequencies_hz": np.asarray(r.time_values, float),
            "shapes": np.stack(sets, axis=2)}


def archive(path: str) -> dict:
    from ansys.mapdl import reader
    a = reader.Archive(path)
    # each element: material, type, real, section, coordinate system, death, solid model,
    # shape, element number, base element, then its nodes
    width = max((len(e) for e in a.elem), default=10)
    elements = np.full((len(a.elem), width), -1, dtype=np.int64)
    for k, e in enumerate(a.elem):
        elements[k, :len(e)] = e
    return {"node_ids": np.asarray(a.nnum), "coords": np.asarray(a.nodes, float)[:, :3],
            "elements": elements,
            "element_types": np.asarray(a.ekey, dtype=np.int64).reshape(-1, 2)}


def main(argv) -> int:
    kind, path, out = argv
    try:
        arrays = {"full": full, "rst": rst, "archive": archive}[kind](path)
    except Exception as exc:                  # the reader raises bare exceptions on bad files
        print(f"{type(exc).__name__}: {exc}".replace("\n", " "), file=sys.stderr)
        return 3
    np.savez(out, **arrays)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
