"""Build a native FMU: the plant image, the kernel compiled with the generic FMI 2.0
wrapper (native/fmi2_kernel.c) into a binary that needs only the C runtime, and the
sources a receiver compiles for another platform (listed in <SourceFiles>)."""

from __future__ import annotations

import os
import shutil
import struct
import subprocess
import zipfile
from importlib.metadata import version
from pathlib import Path

import fmpy

from flexfmu.errors import FlexfmuError
from flexfmu.native.binding import SOURCES as KERNEL_SOURCES

from .model_description import model_description

WRAPPER = Path(__file__).resolve().parent / "native" / "fmi2_kernel.c"
FMI_HEADERS = [Path(fmpy.__file__).parent / "c-code" / name
               for name in ("fmi2Functions.h", "fmi2FunctionTypes.h", "fmi2TypesPlatform.h")]
# the flags the binary is built with (unrolled loops: 2 % off P3's step); any optimization
# level gives the same numbers (no reassociation, no contraction in ISO C)
CFLAGS = ["-std=c99", "-O3", "-funroll-loops", "-fPIC", "-fvisibility=hidden", "-Wall", "-Wextra"]


def source_files() -> list[Path]:
    """Every file of the FMU's sources/ folder: kernel, wrapper, FMI headers."""
    return sorted(KERNEL_SOURCES.glob("*.[ch]")) + [WRAPPER] + FMI_HEADERS


def guid(image: bytes) -> str:
    """The FMU's GUID: the plant image's checksum (native/fmi2_kernel.c forms it alike)."""
    return "{flexfmu-plant-%08x}" % struct.unpack_from("<I", image, len(image) - 8)[0]


def compile_library(folder: Path, out: Path) -> Path:
    """Compile the .c files of ``folder`` into the shared library ``out``."""
    compiler = os.environ.get("CC") or shutil.which("cc") or shutil.which("gcc")
    if compiler is None:
        raise FlexfmuError("building a native FMU needs a C compiler (cc or gcc)")
    command = [compiler, *CFLAGS, "-shared", f"-I{folder}",
               *sorted(str(p) for p in Path(folder).glob("*.c")), "-o", str(out), "-lm"]
    proc = subprocess.run(command, capture_output=True, text=True)
    if proc.returncode != 0:
        raise FlexfmuError(f"compiling the FMU binary failed:\n{proc.stderr}")
    return out


def write_native_fmu(output: Path, *, image: bytes, spec: dict, ident: str, name: str,
                     documentation: Path, stop_time: float, step_size: float, work: Path) -> Path:
    sources = work / "sources"
    sources.mkdir()
    for path in source_files():
        shutil.copy2(path, sources / path.name)
    binary = compile_library(sources, work / f"{ident}.so")
    description = model_description(
        spec, name=name, ident=ident, guid=guid(image),
        sources=[p.name for p in source_files() if p.suffix == ".c"], stop_time=stop_time,
        step_size=step_size, version=version("flexfmu"))
    output.parent.mkdir(parents=True, exist_ok=True)
    with zipfile.ZipFile(output, "w", zipfile.ZIP_DEFLATED) as fmu:
        fmu.writestr("modelDescription.xml", description)
        fmu.write(binary, f"binaries/linux64/{ident}.so")
        fmu.writestr("resources/plant.img", image)
        for path in sorted(sources.iterdir()):
            fmu.write(path, f"sources/{path.name}")
        for path in sorted(documentation.rglob("*")):
            if path.is_file():
                fmu.write(path, f"documentation/{path.relative_to(documentation)}")
    return output
