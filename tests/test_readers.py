"""Readers of ANSYS binary and text files."""

import numpy as np
import pytest
import scipy.io
import scipy.linalg as sla
import scipy.sparse as sp

from flexfmu.errors import InputError
from flexfmu.fe import fix, rectangular_plate
from flexfmu.fe.readers import (read_full, read_harwell_boeing, read_mapping,
                                read_matrix_market, read_nlist, read_rst_modes)
from flexfmu.modal.eigen import normal_modes, rigid_body_vectors

reader = pytest.importorskip("ansys.mapdl.reader")
from ansys.mapdl.reader import examples  # noqa: E402

# the first frequencies of examples.fullfile as ansys-mapdl-reader's own example asserts
PUBLISHED_HZ = [1283.20036921, 1283.20036921, 5781.97486169, 6919.39887714, 6919.39887714,
                10172.61497694, 16497.85701889, 16497.85701889, 17343.9939669, 27457.18472747]


def test_full_file_frequencies_two_routes():
    model = read_full(examples.fullfile)
    ours = normal_modes(model, 10).frequencies_hz
    assert np.allclose(ours, PUBLISHED_HZ, rtol=1e-8)
    # second route: the raw matrices through LAPACK on the unconstrained rows
    _, k, m = reader.read_binary(examples.fullfile).load_km(as_sparse=True, sort=False)
    K, M = (k + sp.triu(k, 1).T).toarray(), (m + sp.triu(m, 1).T).toarray()
    free = np.diag(K) != 0
    w = sla.eigh(K[np.ix_(free, free)], M[np.ix_(free, free)], eigvals_only=True,
                 subset_by_index=[0, 9])
    # 1e-8: dense generalized LAPACK on this model moves by ~3e-9 with the DOF order alone
    assert np.allclose(ours, np.sqrt(w) / (2 * np.pi), rtol=1e-8)


def test_full_file_constraints_and_nodes():
    model = read_full(examples.fullfile)          # coordinates from file.rst beside it
    full = reader.read_binary(examples.fullfile)
    assert model.fixed.sum() == len(full.const) == 63
    assert model.n_nodes == 321 and model.n_dof == 963
    assert np.all(model.coords[model.dofs[model.fixed, 0], 2] == 0.0)   # the clamped face
    # rigid motions are null vectors of K away from the supports (the constrained face
    # z = 0 and the elements touching it): the coordinates sit on the right nodes, and a
    # shuffle of them does not pass
    K = model.stiffness
    rows = ~model.fixed & (model.coords[model.dofs[:, 0], 2] > 0.5)
    R = rigid_body_vectors(model)
    scale = abs(K).max() * np.abs(model.coords).max()
    assert rows.sum() > 500
    assert np.abs(K @ R)[rows].max() < 1e-12 * scale
    shuffled = model.coords[np.random.default_rng(0).permutation(model.n_nodes)]
    Rs = rigid_body_vectors(type(model)(model.node_ids, shuffled, model.dofs, model.stiffness,
                                        model.mass, model.fixed))
    assert np.abs(K @ Rs)[rows].max() > 1e-3 * scale


def test_rst_mode_shapes_on_the_right_nodes():
    res = read_rst_modes(examples.rstfile)
    arch = reader.Archive(examples.hexarchivefile)   # the mesh, read by another route
    order = {int(n): i for i, n in enumerate(arch.nnum)}
    assert np.allclose(res.coords, arch.nodes[[order[int(n)] for n in res.node_ids], :3])
    assert np.allclose(res.frequencies_hz[:3], [7366.49503969, 7366.49503969, 11504.89523664])
    # quadratic hexahedra: a mid-side node sits halfway between two corners, and a smooth
    # mode moves it almost by their mean; a wrong node map breaks that
    index = {int(n): i for i, n in enumerate(res.node_ids)}
    def midside_misfit(u):
        err, ref = [], []
        for e in reader.read_binary(examples.rstfile).mesh.elem:
            nodes = [index[int(n)] for n in e[10:30] if n > 0]
            corners, mids = nodes[:8], nodes[8:]
            for m in mids:
                x = res.coords[m]
                pairs = [(a, b) for a in corners for b in corners
                         if a < b and np.allclose((res.coords[a] + res.coords[b]) / 2, x)]
                for a, b in pairs:
                    err.append(np.linalg.norm(u[m] - (u[a] + u[b]) / 2))
                    ref.append(np.linalg.norm(u[m]))
        return np.median(err) / np.median(ref)
    u = res.translations[:, :, 0]
    assert midside_misfit(u) < 0.02
    assert midside_misfit(u[np.random.default_rng(0).permutation(len(u))]) > 0.3


# --- ANSYS text exports --------------------------------------------------------------

LABELS = ["UX", "UY", "UZ", "ROTX", "ROTY", "ROTZ"]


def write_exports(model, tmp_path, fmt):
    """K and M as ANSYS writes them (one triangle, symmetric), plus .mapping and NLIST."""
    free = model.free
    K = model.stiffness[free][:, free]
    M = model.mass[free][:, free]
    paths = {}
    for name, A in (("stiff", K), ("mass", M)):
        lower = sp.tril(A).tocsc()
        if fmt == "hb":
            p = tmp_path / f"{name}.matrix"
            scipy.io.hb_write(p, lower)
            text = p.read_text().splitlines()
            text[2] = "RSA" + text[2][3:]
            p.write_text("\n".join(text) + "\n")
        else:
            p = tmp_path / f"{name}.mtx"
            scipy.io.mmwrite(p, A, symmetry="symmetric")
        paths[name] = p
    with open(tmp_path / "model.mapping", "w") as fh:
        fh.write(" Matrix Eqn   Node   DOF\n")
        for eq, row in enumerate(free, start=1):
            node, comp = model.dofs[row]
            fh.write(f"{eq:>10d} {model.node_ids[node]:>8d}   {LABELS[comp]}\n")
    with open(tmp_path / "nodes.lis", "w") as fh:
        fh.write(" LIST ALL SELECTED NODES.   DSYS=      0\n\n")
        fh.write("    NODE        X             Y             Z           THXY     THYZ     THZX\n")
        for i, (n, p) in enumerate(zip(model.node_ids, model.coords)):
            if i and i % 20 == 0:
                fh.write("\n *** ANSYS - ENGINEERING ANALYSIS SYSTEM  RELEASE 2024 R1 ***\n")
                fh.write("    NODE        X             Y             Z           THXY     THYZ     THZX\n")
            fh.write(f"{n:>8d} {p[0]:>14.8E} {p[1]:>14.8E} {p[2]:>14.8E}   0.00     0.00     0.00\n")
    return paths["stiff"], paths["mass"], tmp_path / "model.mapping", tmp_path / "nodes.lis"


@pytest.mark.parametrize("fmt, read", [("hb", read_harwell_boeing), ("mm", read_matrix_market)])
def test_text_exports_round_trip(steel, tmp_path, fmt, read):
    plate = rectangular_plate([0, 0, 0], [1, 1], [6, 6], 0.01, steel)
    plate = fix(plate, plate.node_set("boundary"))
    model = read(*write_exports(plate, tmp_path, fmt))
    assert model.n_dof == plate.free.size
    f_ref = normal_modes(plate, 5).frequencies_hz
    modes = normal_modes(model, 5)
    assert modes.n_rigid == 0        # the omitted (clamped) DOFs leave no rigid-body mode
    assert np.allclose(modes.frequencies_hz, f_ref, rtol=1e-8)


@pytest.mark.parametrize("read, name, text, message", [
    (read_mapping, "bad.mapping", " Matrix Eqn Node DOF\n 1 1 UX\n 2 1 TEMP\n", r"bad.mapping:3.*TEMP"),
    (read_mapping, "gap.mapping", " 1 1 UX\n 3 1 UY\n", "1..n"),
    (read_nlist, "nan.lis", "    NODE   X   Y   Z\n  1  0.0 0.0 0.0\n  2  nan 0.0 0.0\n", r"nan.lis:3"),
    (read_nlist, "twice.lis", "  1 0 0 0\n  1 1 0 0\n", "node listed twice"),
    (read_nlist, "missing.lis", None, "missing.lis: file not found"),
])
def test_mapping_and_nlist_errors(tmp_path, read, name, text, message):
    path = tmp_path / name
    if text is not None:
        path.write_text(text)
    with pytest.raises(InputError, match=message):
        read(path)


def test_size_mismatch_and_nan_matrix(steel, tmp_path):
    plate = fix(rectangular_plate([0, 0, 0], [1, 1], [2, 2], 0.01, steel),
                [0])
    k, m, mapping, nodes = write_exports(plate, tmp_path, "mm")
    short = tmp_path / "short.mapping"
    short.write_text("\n".join(mapping.read_text().splitlines()[:-1]) + "\n")
    with pytest.raises(InputError, match="mapping lists"):
        read_matrix_market(k, m, short, nodes)
    text = m.read_text().splitlines()
    text[-1] = " ".join(text[-1].split()[:2] + ["nan"])
    m.write_text("\n".join(text) + "\n")
    with pytest.raises(InputError, match="non-finite"):
        read_matrix_market(k, m, mapping, nodes)
    with pytest.raises(InputError, match="missing.lis: file not found"):
        read_matrix_market(k, k, mapping, tmp_path / "missing.lis")


def test_cdb_nodes_are_the_rst_nodes():
    """HexBeam.cdb is the archive of the model of file.full and file.rst: its node reader
    gives the node numbers and coordinates the result file holds."""
    from flexfmu.fe.readers.ansys_binary import read_archive_nodes
    ids, coords = read_archive_nodes(examples.hexarchivefile)
    rst = reader.read_binary(examples.rstfile)
    assert np.array_equal(ids, rst.mesh.nnum)
    assert np.abs(coords - np.asarray(rst.mesh.nodes)[:, :3]).max() < 1e-12


def test_full_file_with_nodes_from_an_archive(tmp_path, capsys):
    """read_full(nodes=...) and `flexfmu modes --nodes`: the .full file copied alone (no
    .rst beside it) takes its coordinates from the .cdb, and gives the model that the .rst
    beside the original gives."""
    import shutil
    from flexfmu.cli import main
    alone = tmp_path / "model.full"
    shutil.copy(examples.fullfile, alone)
    with pytest.raises(InputError, match="node coordinates"):
        read_full(alone)
    model = read_full(alone, nodes=examples.hexarchivefile)
    reference = read_full(examples.fullfile)
    assert np.abs(model.coords - reference.coords).max() < 1e-12      # text against binary
    assert (model.stiffness != reference.stiffness).nnz == 0
    assert main(["modes", str(alone), "--nodes", examples.hexarchivefile, "--count", "3"]) == 0
    text = capsys.readouterr().out
    assert "1283.200369" in text and "5781.974862" in text


@pytest.mark.parametrize("name, nodes, message, named", [
    ("file.full", None, "not a readable ANSYS .full file", "cut"),
    ("file.rst", "nodes", "not a readable ANSYS result file", "cut"),   # its reader aborts
    ("HexBeam.cdb", "nodes", "have no coordinates", "full")])  # it reads its first 10 nodes
def test_truncated_binary_files_are_one_line_errors(tmp_path, name, nodes, message, named):
    """The first 1000 bytes of a file: the native reader, which can abort its process on
    such input, runs in a child process, so the command answers one line and exit 2 (a cut
    archive still holds its first nodes: the model then lacks the others)."""
    import subprocess
    import sys
    from pathlib import Path
    source = Path(examples.fullfile).parent / name
    cut = tmp_path / f"cut{source.suffix}"
    cut.write_bytes(source.read_bytes()[:1000])
    full = tmp_path / "model.full"
    full.write_bytes(Path(examples.fullfile).read_bytes())
    args = [str(cut)] if nodes is None else [str(full), "--nodes", str(cut)]
    proc = subprocess.run([sys.executable, "-m", "flexfmu", "modes", *args],
                          capture_output=True, text=True, timeout=300)
    assert proc.returncode == 2, proc.stderr
    assert message in proc.stderr and str(cut if named == "cut" else full) in proc.stderr
    assert len(proc.stderr.strip().splitlines()) == 1 and "Traceback" not in proc.stderr


def test_export_problems_are_named_with_their_own_file(steel, tmp_path):
    """A 1e308 entry in K (which used to end in a LinAlgError) and an asymmetric M (which
    used to be reported against the stiffness file) name the file and matrix at fault."""
    plate = fix(rectangular_plate([0, 0, 0], [1, 1], [2, 2], 0.01, steel), [0])
    k, m, mapping, nodes = write_exports(plate, tmp_path, "mm")
    good_k = k.read_text()
    lines = good_k.splitlines()
    lines[-1] = " ".join(lines[-1].split()[:2] + ["1e308"])
    k.write_text("\n".join(lines) + "\n")
    with pytest.raises(InputError, match=r"stiff.mtx: stiffness = None: holds an entry of magnitude 1e\+308"):
        read_matrix_market(k, m, mapping, nodes)
    k.write_text(good_k)
    text = m.read_text().replace("symmetric", "general")
    m.write_text(text.rstrip("\n") + "\n1 2 5.0\n")
    lines = m.read_text().splitlines()
    header = next(i for i, l in enumerate(lines) if not l.startswith("%"))
    rows, cols, nnz = lines[header].split()
    lines[header] = f"{rows} {cols} {int(nnz) + 1}"
    m.write_text("\n".join(lines) + "\n")
    with pytest.raises(InputError, match=r"mass.mtx: mass = None: is not symmetric"):
        read_matrix_market(k, m, mapping, nodes)
