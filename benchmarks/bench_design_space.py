"""Design spaces and load cases: the default fidelity's rate with eight variables in three
load cases, side by side with the paper's four variables in one case.

    python benchmarks/bench_design_space.py [--n 20000] [--run-study]

The public call an optimisation makes per generation (``evaluate_objectives``: the metrics,
the constraints) for N designs: (a) the paper's four stiffnesses, one case (the default
study's path); (b) eight vehicle-file keys through a design space (the four, both dampers, the
front lateral-force compliance steer, the roll inertia), one case; (c) the same eight in three
cases (two speeds, a laden car); (d) the four and the tyre's LKY, one case: a tyre that
varies over the designs runs on the numpy paths (the kernels take one tyre per batch).
Rates in design-cases per second, best of three. With ``--run-study``, (e): the wall time of
``rollmatch run --study docs/examples/study-cases.toml`` (pop 100, gen 200: springs, bars and
dampers in four cases) in a fresh process, against the 60 s asked.
"""

from __future__ import annotations

import argparse

import numpy as np
from _common import best_of, machine_line


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=20000)
    ap.add_argument("--run-study", action="store_true",
                    help="(e): time rollmatch run on the example study with cases")
    args = ap.parse_args(argv)
    import rollmatch as rm
    from rollmatch.inputs.cases import Case, Mass
    from rollmatch.inputs.design_space import PAPER_KEYS, design_space
    from rollmatch.studies.optimization import Constraints, evaluate_objectives

    print(machine_line())
    veh = rm.load_vehicle("paper-sedan")
    space = design_space(veh, {
        **{k: {"relative": [0.5, 2.0]} for k in PAPER_KEYS},
        "front.damper_rate_ns_per_m": {"relative": [0.5, 2.0]},
        "rear.damper_rate_ns_per_m": {"relative": [0.5, 2.0]},
        "front.lateral_force_steer_deg_per_kn": [0.0, 0.3],
        "vehicle.roll_inertia_kgm2": {"relative": [0.8, 1.2]}})
    cases = (Case("driver"), Case("60 km/h", speed_kmh=60.0),
             Case("laden", payload=(Mass(150.0, 2.0, 0.52), Mass(100.0, 3.2, 0.6))))
    cons = Constraints(ride_frequency_front_hz=(0.9, 2.0), ride_frequency_rear_hz=(0.9, 2.0))
    rng = np.random.default_rng(12345)
    X8 = space.lower + (space.upper - space.lower) * rng.uniform(size=(args.n, 8))
    X4 = X8[:, :4]
    evaluate_objectives(veh, X4[:128], constraints=cons)  # compiled before the timed calls
    evaluate_objectives(veh, X8[:128], constraints=cons, space=space, cases=cases)
    t4, _ = best_of(lambda: evaluate_objectives(veh, X4, constraints=cons))
    t8, _ = best_of(lambda: evaluate_objectives(veh, X8, constraints=cons, space=space))
    t83, _ = best_of(lambda: evaluate_objectives(veh, X8, constraints=cons, space=space,
                                                 cases=cases))
    tyre = design_space(veh, {**{k: {"relative": [0.5, 2.0]} for k in PAPER_KEYS},
                              "tire.scaling.LKY": {"relative": [0.9, 1.1]}})
    X5 = np.concatenate([X4, tyre.baseline[4] * rng.uniform(0.9, 1.1, (args.n, 1))], axis=1)
    m = min(args.n, 2000)  # (the numpy path: a smaller batch, the same rate)
    t5, _ = best_of(lambda: evaluate_objectives(veh, X5[:m], constraints=cons, space=tyre))
    n = args.n
    print(f"(a) 4 variables, 1 case:  {n / t4:10,.0f} design-cases/s")
    print(f"(b) 8 variables, 1 case:  {n / t8:10,.0f} design-cases/s ({t4 / t8:.2f} x (a))")
    print(f"(c) 8 variables, 3 cases: {3 * n / t83:10,.0f} design-cases/s "
          f"({3 * n / t83 / (n / t4):.2f} x (a)), {n / t83:,.0f} designs/s")
    print(f"(d) 4 + tyre LKY, 1 case:  {m / t5:10,.0f} design-cases/s ({t4 / n * m / t5:.2f} "
          "x (a): the numpy paths)")
    if args.run_study:
        import json
        import subprocess
        import sys
        import tempfile
        import time
        from pathlib import Path

        study = Path(__file__).resolve().parents[1] / "docs" / "examples" / "study-cases.toml"
        with tempfile.TemporaryDirectory() as out:
            t0 = time.perf_counter()
            subprocess.run([sys.executable, "-m", "rollmatch.cli", "run", "--study", str(study),
                            "--out", out, "--quiet"], check=True, capture_output=True)
            wall = time.perf_counter() - t0
            t = json.loads((Path(out) / "run.json").read_text())["timings_s"]
        print(f"(e) rollmatch run --study {study.name} (pop 100, gen 200, 4 cases): {wall:.1f} s "
              f"wall (optimise {t['optimize_s']:.1f} s, re-simulation and tests "
              f"{t['total_s'] - t['optimize_s']:.1f} s, files {t['write_s']:.1f} s; asked: "
              "<= 60 s)")


if __name__ == "__main__":
    main()
