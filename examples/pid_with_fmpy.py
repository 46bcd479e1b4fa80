"""Close the P3 loop (SCENES.md) around the pendulum FMU with fmpy and plot the tip height,
as in Fig. 13 of the paper.

    python -m fmu_build scenarios/pendulum_free.toml -o pendulum.fmu
    python examples/pid_with_fmpy.py pendulum.fmu --out tip_height.png
"""

import argparse
import shutil
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from fmpy import extract, read_model_description  # noqa: E402
from fmpy.fmi2 import FMU2Slave  # noqa: E402


def closed_loop(fmu: str, end_time: float, h: float = 1e-3, reference: float = 0.05,
                kp: float = 5000.0, ki: float = 7000.0, kd: float = 1300.0, logging=False):
    """Discrete PID with zero-order hold at period h; returns t, tip_y, torque.

    ``fmu`` is an .fmu file or a folder it was extracted to; ``logging`` prints the FMU's
    log messages (fmpy's logger)."""
    md = read_model_description(fmu)
    vr = {v.name: v.valueReference for v in md.modelVariables}
    unzipped = fmu if Path(fmu).is_dir() else extract(fmu)
    slave = FMU2Slave(guid=md.guid, unzipDirectory=unzipped,
                      modelIdentifier=md.coSimulation.modelIdentifier, instanceName="pendulum")
    try:
        slave.instantiate(loggingOn=logging)
        slave.setupExperiment(startTime=0.0)
        slave.enterInitializationMode()
        slave.exitInitializationMode()
        n = int(round(end_time / h))
        t, y, tau = np.arange(n + 1) * h, np.zeros(n + 1), np.zeros(n + 1)
        integral, previous = 0.0, None
        for k in range(n + 1):
            y[k] = slave.getReal([vr["tip_y"]])[0]
            e = reference - y[k]
            integral += h * e
            derivative = 0.0 if previous is None else (e - previous) / h
            previous = e
            tau[k] = kp * e + ki * integral + kd * derivative
            if k < n:
                slave.setReal([vr["motor_torque"]], [tau[k]])
                slave.doStep(currentCommunicationPoint=k * h, communicationStepSize=h)
        slave.terminate()
    finally:
        slave.freeInstance()
        if unzipped != fmu:
            shutil.rmtree(unzipped, ignore_errors=True)
    return t, y, tau


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("fmu")
    p.add_argument("--end", type=float, default=10.0, help="end time [s]")
    p.add_argument("--out", default="tip_height.png", help="figure file")
    args = p.parse_args(argv)
    t, y, tau = closed_loop(args.fmu, args.end)
    fig, (a1, a2) = plt.subplots(2, 1, sharex=True, figsize=(7, 5))
    a1.plot(t, y, label="tip_y")
    a1.axhline(0.05, ls="--", color="k", lw=0.8, label="reference")
    a1.set_ylabel("tip height [m]")
    a1.legend()
    a2.plot(t, tau)
    a2.set_ylabel("motor torque [N m]")
    a2.set_xlabel("t [s]")
    fig.tight_layout()
    fig.savefig(args.out, dpi=120)
    print(f"tip_y({t[-1]:g} s) = {y[-1]:.6f} m; figure {args.out}")


if __name__ == "__main__":
    main()
