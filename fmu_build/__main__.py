"""``python -m fmu_build SCENARIO -o FILE.fmu``"""

import argparse
import sys
from pathlib import Path

from flexfmu.errors import FlexfmuError

from .build import build_fmu


def main(argv=None) -> int:
    p = argparse.ArgumentParser(prog="python -m fmu_build",
                                description="Build an FMI 2.0 co-simulation FMU of a flexfmu "
                                            "scene (its inputs in, its sensors out).")
    p.add_argument("scenario", type=Path, help="scenario file (.toml)")
    p.add_argument("-o", "--output", type=Path, required=True, help="FMU file to write (.fmu)")
    args = p.parse_args(argv)
    try:
        path = build_fmu(args.scenario, args.output)
    except FlexfmuError as exc:
        print(f"fmu_build: error: {exc}", file=sys.stderr)
        return 2
    print(f"wrote {path}")
    return 0


sys.exit(main()) if __name__ == "__main__" else None
