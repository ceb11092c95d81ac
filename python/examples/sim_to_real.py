"""Sim-to-real, the loop closed (docs/identify.md, docs/measurements.md):
a vehicle that is not its datasheet, tuned on the datasheet and tuned on
what its flight log says it is, and both flown on the vehicle itself.

1. The "real" x500: PX4's gz x500 with +20 % mass, 0.9x thrust, 1.5x
   motor lag and an inertia off by +15 % / -10 % (``[truth]``, which the
   controller does not know). ``synth_log`` flies it under PX4's cascade
   and writes the ULog a flight would (noise, gyro bias, a one-sample
   delay, jitter, a dropout).
2. ``identify`` finds its airframe from that log (the weighed mass given).
3. Two robust tunes with the px4-robust preset: one on the datasheet x500,
   one on the identified airframe with its ensemble.toml laid over the
   preset (``tune --airframe ID/airframe.toml --config ID/ensemble.toml
   --preset px4-robust``).
4. Both tuned gains, and PX4's defaults, fly the real x500 on the same
   held-out draws: the preset's flights, winds, gusts, noise, steps and
   starts, the vehicle itself not drawn (it is the one vehicle).
5. The control (``with_oracle``): the same robust tune on the real x500
   itself, its flights drawn as in 4 (different draws: the training
   seed's) — what identification could give at best.

Run ``python sim_to_real.py OUT_DIR`` for the full budget (the preset's);
``main(..., particles=8, iterations=1, ...)`` is the test's small one.
"""

import json
import pathlib
import sys

import numpy as np

import quadtune

X500_MASS = 2.0643077  # kg: config/airframes/x500.toml
TRUTH = {
    "mass_scale": 1.2,
    "thrust_coeff_scale": 0.9,
    "motor_tau_scale": 1.5,
    "inertia_scale": [1.15, 0.9, 1.0],
    "drag_coeff_scale": 1.0,
    "arm_length_scale": 1.0,
}
# The vehicle is the truth: its parameters are not drawn, everything the
# preset draws about a flight is.
ON_THE_TRUTH = {
    "truth": TRUTH,
    "ensemble": {
        "mass": [1.0, 1.0],
        "inertia": [1.0, 1.0],
        "thrust_coeff": [1.0, 1.0],
        "motor_tau_scale": [1.0, 1.0],
        "drag_translational": [0.0, 0.0],
    },
}


def nearest_rank(v, q):
    v = np.sort(np.asarray(v))
    k = min(max(int(np.ceil(q * len(v))), 1), len(v))
    return float(v[k - 1])


def summary(costs, diverged):
    return {
        "median": nearest_rank(costs, 0.5),
        "p90": nearest_rank(costs, 0.9),
        "diverged": int(np.count_nonzero(diverged)),
    }


def robust_point(results):
    (key,) = [k for k in results["swarms"] if k.endswith("(robust)")]
    return results["swarms"][key]["x"]


def main(work, particles=None, iterations=None, ensemble=None, holdout=None,
         device="cpu", log=False, identify_config=None, with_oracle=True):
    work = pathlib.Path(work)
    work.mkdir(parents=True, exist_ok=True)
    flight = work / "flight.ulg"
    quadtune.synth_log(flight, {"truth": TRUTH}, airframe="x500")
    ident = quadtune.identify(flight, "x500", mass=1.2 * X500_MASS,
                              config=identify_config, out=work / "id",
                              device=device)

    knobs = dict(particles=particles, iterations=iterations, ensemble=ensemble,
                 holdout=holdout, device=device, log=log)
    datasheet = quadtune.tune(preset="px4-robust", out=work / "datasheet", **knobs)
    identified = quadtune.tune(work / "id" / "ensemble.toml", preset="px4-robust",
                               airframe=str(work / "id" / "airframe.toml"),
                               out=work / "identified", **knobs)

    # The control: the same robust tune on the truth itself (what a perfect
    # identification with no uncertainty would give).
    oracle = quadtune.tune(ON_THE_TRUTH, preset="px4-robust", out=work / "oracle",
                           **knobs) if with_oracle else None

    with quadtune.Problem(ON_THE_TRUTH, preset="px4-robust", space="px4",
                          scenarios="holdout", holdout=holdout,
                          device=device) as truth:
        points = {
            "PX4 defaults": truth.x0,
            "datasheet, robust": robust_point(datasheet),
            "identified, robust": robust_point(identified),
        }
        if oracle is not None:
            points["the truth itself, robust"] = robust_point(oracle)
        flown = truth.evaluate_status(np.array(list(points.values())))
        table = {
            name: summary(flown["flight_cost"][i], flown["diverged"][i])
            for i, name in enumerate(points)
        }
        ds, idf = flown["flight_cost"][1], flown["flight_cost"][2]
        paired = {"identified better": int(np.count_nonzero(idf < ds)),
                  "datasheet better": int(np.count_nonzero(ds < idf))}
        draws = truth.n_scenarios
    out = {
        "on_the_truth": table,
        "paired": paired,
        "draws": draws,
        "identify": {
            "wall_s": ident["search"]["wall_s"],
            "evaluations": ident["search"]["evaluations"],
            "replay_steps": ident["search"]["replay_steps"],
            "held_out": ident["cost"]["held_out"],
        },
    }
    (work / "sim_to_real.json").write_text(json.dumps(out, indent=2) + "\n")
    return out


if __name__ == "__main__":
    print(json.dumps(main(sys.argv[1] if len(sys.argv) > 1 else "out/sim_to_real",
                          log=True), indent=2))
