"""Compile the FMU's own FMI 2.0 binary (native/fmi2_python.c) against this Python.

Needs a C compiler (``cc``) and the Python headers; the binary links libpython, so the
receiving machine needs the same Python version's shared library (found through the
recorded rpath, or on the library path).
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sysconfig
from pathlib import Path

import fmpy

from flexfmu.errors import FlexfmuError

SOURCE = Path(__file__).resolve().parent / "native" / "fmi2_python.c"


def python_library() -> tuple[str, str]:
    """(library folder, soname) of this interpreter's shared libpython."""
    if not sysconfig.get_config_var("Py_ENABLE_SHARED"):
        raise FlexfmuError("this Python has no shared libpython (built without "
                           "--enable-shared): the FMU binary cannot embed it")
    return sysconfig.get_config_var("LIBDIR"), sysconfig.get_config_var("INSTSONAME")


def compile_binary(identifier: str, folder: Path) -> Path:
    """Build ``<folder>/<identifier>.so``; raises FlexfmuError with the compiler's output."""
    compiler = os.environ.get("CC") or shutil.which("cc") or shutil.which("gcc")
    if compiler is None:
        raise FlexfmuError("building the FMU binary needs a C compiler (cc or gcc)")
    libdir, soname = python_library()
    version = sysconfig.get_config_var("LDVERSION") or sysconfig.get_python_version()
    out = Path(folder) / f"{identifier}.so"
    command = [compiler, "-shared", "-fPIC", "-O2", "-Wall", "-Wextra",
               f"-I{sysconfig.get_paths()['include']}",
               f"-I{Path(fmpy.__file__).parent / 'c-code'}",
               f'-DLIBPYTHON_SONAME="{soname}"', str(SOURCE), "-o", str(out),
               f"-L{libdir}", f"-lpython{version}", f"-Wl,-rpath,{libdir}", "-ldl"]
    proc = subprocess.run(command, capture_output=True, text=True)
    if proc.returncode != 0:
        raise FlexfmuError(f"compiling the FMU binary failed:\n{proc.stderr}")
    return out
