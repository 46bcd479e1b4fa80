"""``python -m fmu_build SCENARIO -o FILE.fmu``"""

import argparse
import sys
from pathlib import Path

from flexfmu.errors import FlexfmuError

from .build import RUNTIMES, build_fmu


def main(argv=None) -> int:
    p = argparse.ArgumentParser(prog="python -m fmu_build",
                                description="Build an FMI 2.0 co-simulation FMU of a flexfmu "
                                            "scene (its inputs in, its sensors out).")
    p.add_argument("scenario", type=Path, help="scenario file (.toml)")
    p.add_argument("-o", "--output", type=Path, required=True, help="FMU file to write (.fmu)")
    p.add_argument("--runtime", choices=RUNTIMES, default="native",
                   help="native (default): the compiled kernel, no dependency beyond the C "
                        "runtime; python: flexfmu's Python code inside the FMU (pythonfmu), "
                        "for scenes the kernel does not cover")
    args = p.parse_args(argv)
    notes = []
    try:
        path = build_fmu(args.scenario, args.output, runtime=args.runtime, notes=notes)
    except FlexfmuError as exc:
        print(f"fmu_build: error: {exc}", file=sys.stderr)
        return 2
    for note in notes:
        print(f"note: {note}")
    print(f"wrote {path}")
    return 0


sys.exit(main()) if __name__ == "__main__" else None
