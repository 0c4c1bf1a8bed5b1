"""Speed of every mesh-force path through Exudyn on the paper's pair, with its error.

Run: python benchmarks/bench_speed.py [--duration-s 1.0] [--fault healthy broken]
                                      [--contact pairs] [--repeat 1] [--step-s 1.35e-5 1e-5]

One process, one stiffness table per case. Paths (``SolverSettings.kernel_backend``, RK44 at
the runner's step for each ``--step-s``, default the default ``SolverSettings.step_s``:
1.35e-5 s, i.e. 3 steps of 1/76800 s per 25.6 kHz sample; 1e-5 s gives 4 of 9.77e-6 s):

* ``python``: rigid-body gears (NodeRigidBodyRxyz), the connector's Python user function;
* ``numba``: the same with the force law compiled by numba (still a Python call per stage);
* ``compiled`` (default): lumped gears with the mesh deflection as a coordinate and the law
  without Python in a step, in its two implementations: ``native`` (C++, the default where it
  is built) and ``symbolic`` (one Exudyn symbolic expression tree), chosen per row with
  ``EXUDYN_BEVEL_COMPILED`` (:mod:`exudyn_bevel.multibody.compiled`);
* ``floor``: the compiled numba RK4 of the same equations (reference integrator, h = 1e-5 s,
  no event location): what a step costs without Exudyn.

A second table, "rig 10 s end to end" (``--rig``), runs the paper's rig case (82.4 N m, 25.6 kHz
record, solver output at 4x, 10 s) through :func:`exudyn_bevel.studies.simulation.run` on the
default path and splits its wall time into the solve (Exudyn's SolveDynamic) and everything
else (model and tree build, output processing: sensors, mesh force at the samples, the
measurement chain), with the ratio of the total to the solve; ``--cli`` adds the same case as
``exudyn-bevel simulate --format npz`` in a fresh process (start-up, table, files included).
The y1 error of that row is against the same case on the event-located reference integrator
(first second).

Wall seconds per simulated second are printed with the ratio to the floor of the same run, and
the relative RMS error of the y1 acceleration against the event-located reference integrator
at h = 1e-6 s (its own error there is below 1e-5, tests/test_reference.py). Compile and
tree-build times are reported separately (``setup s``), never inside the per-second figure.
``CPU s`` is the process time of the solve (Exudyn: ``meta["cpu_s"]``), less sensitive to
other load than wall time. The machine is shared: compare ratios, not seconds.
"""
from __future__ import annotations

import argparse
import dataclasses
import itertools
import math
import time

import numpy as np

from exudyn_bevel.config import RunConfig
from exudyn_bevel.gears.faults import ToothFault
from exudyn_bevel.gears.stiffness import mesh_stiffness_table
from exudyn_bevel.multibody import reference
from exudyn_bevel.multibody.model import solver_steps
from exudyn_bevel.multibody.compiled import compiled_implementation, using_implementation
from exudyn_bevel.multibody.parameters import MeshModel, SolverSettings
from exudyn_bevel.studies.simulation import run

#: (row label, kernel_backend, compiled implementation)
PATHS = (("python", "python", None), ("numba", "numba", None),
         ("compiled (symbolic)", "compiled", "symbolic"),
         ("compiled (native)", "compiled", "native"))


def rms_error(a: np.ndarray, b: np.ndarray) -> float:
    """Relative RMS difference of a against b."""
    n = min(a.size, b.size)
    return float(np.sqrt(np.mean((a[:n] - b[:n]) ** 2)) / np.sqrt(np.mean(b[:n] ** 2)))


def bench(fault: str, contact: str, duration: float, repeat: int,
          step_s: float | None = None) -> list[dict]:
    faults = (ToothFault(fault),) if fault != "healthy" else (ToothFault(),)
    solver = SolverSettings(duration_s=duration)
    if step_s is not None:
        solver = dataclasses.replace(solver, step_s=step_s)
    cfg = RunConfig(faults=faults, mesh=MeshModel(contact=contact), solver=solver)
    table = mesh_stiffness_table(cfg.gear_pair, cfg.faults, cfg.stiffness)
    ref = dataclasses.replace(cfg.solver, solver="reference")
    run(cfg.replace(solver=dataclasses.replace(ref, duration_s=0.01)), table=table)  # compile
    truth = run(cfg.replace(solver=dataclasses.replace(ref, step_s=1e-6)), table=table)
    y_ref = truth.response.y1_acceleration
    rows = []
    floor = []
    cpus = []
    model = reference.ReferenceModel(reference.MeshGeometry.from_gear_pair(cfg.gear_pair), table,
                                     cfg.inertia, cfg.bearings, cfg.operating, cfg.mesh)
    reference.simulate(model, dataclasses.replace(ref, duration_s=0.01), locate_events=False)
    for _ in range(repeat):
        c0 = time.process_time()
        out = reference.simulate(model, ref, locate_events=False)
        cpus.append(time.process_time() - c0)
        floor.append(out.info["wall_s"])
    # the floor's error through the same measurement chain as every other row (its raw point
    # samples against the anti-aliased truth would compare two different signals)
    floor_run = run(cfg.replace(solver=ref), table=table)
    rows.append(dict(path="floor (numba RK4)", per_s=min(floor) / duration,
                     cpu=min(cpus) / duration,
                     err=rms_error(floor_run.response.y1_acceleration, y_ref), setup=0.0))
    for label, path, impl in PATHS:
        solver = dataclasses.replace(cfg.solver, kernel_backend=path)
        with using_implementation(impl):
            # setup: a 1 ms run pays the numba compile / the symbolic tree build once
            t0 = time.perf_counter()
            run(cfg.replace(solver=dataclasses.replace(solver, duration_s=1e-3)), table=table)
            setup = time.perf_counter() - t0
            walls, cpus = [], []
            for _ in range(repeat):
                c0 = time.process_time()
                out = run(cfg.replace(solver=solver), table=table)
                cpus.append(time.process_time() - c0)
                walls.append(out.response.meta["wall_s"])
                cpus[-1] = out.response.meta.get("cpu_s", cpus[-1])
        rows.append(dict(path=label, per_s=min(walls) / duration, setup=setup,
                         cpu=min(cpus) / duration,
                         err=rms_error(out.response.y1_acceleration, y_ref)))
    base = rows[0]["per_s"]
    for r in rows:
        r["ratio"] = r["per_s"] / base
    return rows


def bench_rig(duration: float, repeat: int) -> dict:
    """The rig case end to end: run() wall, its solve / rest split, y1 error vs reference."""
    from exudyn_bevel.studies.paper import paper_cases

    case = paper_cases(RunConfig(), states=["rig_healthy"])[0]
    cfg = case.config.replace(solver=dataclasses.replace(case.config.solver,
                                                         duration_s=duration))
    t0 = time.perf_counter()
    table = mesh_stiffness_table(cfg.gear_pair, cfg.faults, cfg.stiffness)
    t_table = time.perf_counter() - t0
    t0 = time.perf_counter()
    run(cfg.replace(solver=dataclasses.replace(cfg.solver, duration_s=0.01)), table=table)
    first = time.perf_counter() - t0   # a process's first run: numba loads, imports
    rows = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        c0 = time.process_time()
        out = run(cfg, table=table)
        total = time.perf_counter() - t0
        cpu = time.process_time() - c0
        m = out.response.meta
        rows.append((total, m["wall_s"], cpu, m.get("cpu_s", math.nan)))
    total, solve, cpu, cpu_solve = min(rows)
    # the error on the first second (the reference at h = 1e-6 s costs ~3 s per simulated s)
    short = cfg.replace(solver=dataclasses.replace(cfg.solver, duration_s=min(duration, 1.0)))
    fast = run(short, table=table)
    ref = run(short.replace(solver=dataclasses.replace(short.solver, solver="reference",
                                                       step_s=1e-6)), table=table)
    err = rms_error(fast.response.y1_acceleration, ref.response.y1_acceleration)
    return dict(duration=duration, total=total, solve=solve, rest=total - solve,
                ratio=total / solve, table=t_table, first=first, err=err,
                samples=out.response.t_s.size, cpu=cpu, cpu_solve=cpu_solve,
                oversampling=out.response.meta.get("oversampling"))


def bench_cli(duration: float) -> float:
    """Wall of ``exudyn-bevel simulate --format npz`` on the rig case in a fresh process."""
    import os
    import subprocess
    import sys
    import tempfile
    from pathlib import Path

    import exudyn_bevel

    root = Path(exudyn_bevel.__file__).resolve().parents[1]   # the package this run imports
    text = (root / "examples" / "paper.toml").read_text()
    text = text.replace("load_torque_nm = 32.0", "load_torque_nm = 82.4")
    with tempfile.TemporaryDirectory() as tmp:
        conf = Path(tmp) / "rig.toml"
        conf.write_text(text)
        cmd = [sys.executable, "-m", "exudyn_bevel", "simulate", "--config", str(conf),
               "--out", str(Path(tmp) / "out"), "--duration-s", str(duration),
               "--sample-rate-hz", "25600", "--format", "npz", "--quiet"]
        env = dict(os.environ, PYTHONPATH=str(root) + os.pathsep + os.environ.get("PYTHONPATH",
                                                                                    ""))
        t0 = time.perf_counter()
        subprocess.run(cmd, check=True, env=env)
        return time.perf_counter() - t0


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--duration-s", type=float, default=1.0)
    ap.add_argument("--fault", nargs="+", default=["healthy", "broken"])
    ap.add_argument("--contact", nargs="+", default=["pairs"])
    ap.add_argument("--repeat", type=int, default=1)
    ap.add_argument("--step-s", type=float, nargs="+", default=[None],
                    help="requested solver steps of the pair tables (default: the default "
                         "SolverSettings.step_s)")
    ap.add_argument("--rig", action="store_true", help="also the rig 10 s end-to-end row")
    ap.add_argument("--rig-only", action="store_true", help="only the rig row")
    ap.add_argument("--rig-duration-s", type=float, default=10.0)
    ap.add_argument("--cli", action="store_true", help="with --rig: also `simulate` in a "
                    "fresh process")
    args = ap.parse_args()
    if args.rig or args.rig_only:
        r = bench_rig(args.rig_duration_s, args.repeat)
        print(f"### rig {r['duration']:g} s end to end (82.4 N m, 25.6 kHz record, "
              f"{r['oversampling']}x solver output, {r['samples']} samples; min over "
              f"{args.repeat}; compiled implementation {compiled_implementation()})\n")
        print("| what | wall s | share | CPU s |")
        print("|---|---|---|---|")
        print(f"| run() total | {r['total']:.2f} | {r['ratio']:.2f} x solve | {r['cpu']:.2f} |")
        print(f"| solve (SolveDynamic) | {r['solve']:.2f} | 1.00 | {r['cpu_solve']:.2f} |")
        print(f"| rest (build, output processing) | {r['rest']:.2f} | "
              f"{r['rest'] / r['solve']:.2f} x solve | {r['cpu'] - r['cpu_solve']:.2f} |")
        print(f"| stiffness table (once, not in total) | {r['table']:.2f} | | |")
        print(f"| first 0.01 s run of the process (loads, not in total) | {r['first']:.2f} | | |")
        if args.cli:
            print(f"| `exudyn-bevel simulate --format npz` (fresh process) | "
                  f"{bench_cli(args.rig_duration_s):.2f} | | |")
        print(f"\ny1 acc. RMS error vs event-located reference (h = 1e-6 s, first "
              f"{min(r['duration'], 1.0):g} s): {r['err']:.2e}\n",
              flush=True)
        if args.rig_only:
            return
    print(f"Paper pair (300 rpm, 32 N m), {args.duration_s:g} s simulated; wall = Exudyn solve "
          "only (min over repeats); error = y1 acceleration RMS vs event-located reference at "
          "h = 1e-6 s\n")
    for contact, fault, step in itertools.product(args.contact, args.fault, args.step_s):
        rows = bench(fault, contact, args.duration_s, args.repeat, step)
        h = solver_steps(SolverSettings() if step is None else
                         SolverSettings(step_s=step))[0]
        print(f"### contact = {contact}, {fault}, RK44 at h = {h:.4g} s\n")
        print("| path | wall s per simulated s | ratio to floor | CPU s per simulated s "
              "(solve) | y1 acc. RMS error | setup s |")
        print("|---|---|---|---|---|---|")
        for r in rows:
            print(f"| {r['path']} | {r['per_s']:.3f} | {r['ratio']:.1f} | {r['cpu']:.3f} | "
                  f"{r['err']:.2e} | {r['setup']:.2f} |")
        print(flush=True)


if __name__ == "__main__":
    main()
