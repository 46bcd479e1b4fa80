"""Compiles the native kernel (flexfmu/native/src) at install time; everything else is in
pyproject.toml. Without a C compiler the install goes on without it, and the plant steps
in Python (``Plant.engine`` says why)."""

from pathlib import Path

from setuptools import Extension, setup
from setuptools.command.build_ext import build_ext

SOURCES = sorted(str(p) for p in Path("flexfmu/native/src").glob("*.c"))


class PlainLibrary(build_ext):
    """The kernel is a plain C library loaded with ctypes, not a CPython module: it exports
    its own fx_* functions and no module init function."""

    def get_export_symbols(self, ext):
        return []


setup(
    ext_modules=[Extension("flexfmu.native._kernel", sources=SOURCES, libraries=["m"],
                           extra_compile_args=["-std=c99", "-O3", "-funroll-loops",
                                               "-fvisibility=hidden"],
                           optional=True)],
    cmdclass={"build_ext": PlainLibrary},
)
