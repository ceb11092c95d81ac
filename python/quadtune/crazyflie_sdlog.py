"""A Crazyflie's SD-card log (the micro-SD deck's binary ``log00``) as a CSV
in quadtune's flight-log schema, for ``quadtune identify`` (docs/identify.md).

The binary format is the firmware's: decode it with its own decoder,
``cfusdlog.py`` from crazyflie-firmware's ``tools/usdlog`` (pass its folder
as ``--cfusdlog``), then::

    python -m quadtune.crazyflie_sdlog log00 --cfusdlog crazyflie-firmware/tools/usdlog --out flight.csv

The deck's ``config.txt`` must log, in any of its events (each keeps its own
rate and time stamps):

- ``motor.m1req`` … ``motor.m4req``: the motor commands *before* battery
  compensation (``motor.m1`` … are after it, and quadtune's
  ``thrust_linear`` motor is the command before it) — written as
  ``m1`` … ``m4`` unchanged (0 … 65535);
- ``gyro.x``, ``gyro.y``, ``gyro.z`` (deg/s) — written as ``p``, ``q``,
  ``r`` in rad/s;
- ``stateEstimate.qw``, ``.qx``, ``.qy``, ``.qz``, ``stateEstimate.x``,
  ``.y``, ``.z``, ``.vx``, ``.vy``, ``.vz`` — unchanged (the Crazyflie's
  body frame is FLU and its world frame z-up, as quadtune's);
- optionally ``acc.x``, ``.y``, ``.z`` (g) — written as ``ax`` … in m/s².

Motors and gyro at ≥ 100 Hz (the deck's ``fixedFrequency`` event at
500 Hz or 1 kHz), the state at ≥ 10 Hz. Time is the firmware's
``timestamp`` (ms), written in seconds from the log's first sample.
"""

import argparse
import importlib
import math
import os
import sys

G = 9.81  # m/s² per g: the firmware's GRAVITY_MAGNITUDE

# CSV column ← (firmware variable, factor)
COLUMNS = {
    **{f"m{i}": (f"motor.m{i}req", 1.0) for i in range(1, 5)},
    "p": ("gyro.x", math.pi / 180.0),
    "q": ("gyro.y", math.pi / 180.0),
    "r": ("gyro.z", math.pi / 180.0),
    **{f"q{c}": (f"stateEstimate.q{c}", 1.0) for c in "wxyz"},
    **{c: (f"stateEstimate.{c}", 1.0) for c in ("x", "y", "z", "vx", "vy", "vz")},
}
OPTIONAL = {f"a{c}": (f"acc.{c}", G) for c in "xyz"}


def convert(decoded):
    """``cfusdlog.decode``'s result ({event: {"timestamp": ms, variable:
    values}}) → (header, rows) of quadtune's CSV; raises ValueError naming
    the variables the log lacks."""
    where = {}
    for event, data in decoded.items():
        for var in data:
            if var != "timestamp":
                where.setdefault(var, event)
    missing = [var for var, _ in COLUMNS.values() if var not in where]
    if missing:
        raise ValueError(
            "the SD-card log lacks " + ", ".join(missing)
            + " (add them to the deck's config.txt: docs/identify.md)")
    columns = dict(COLUMNS)
    columns.update({c: v for c, v in OPTIONAL.items() if v[0] in where})
    header = ["t", *columns]
    starts = [d["timestamp"][0] for d in decoded.values() if len(d["timestamp"])]
    t0 = min(starts)
    rows = {}
    for k, (col, (var, factor)) in enumerate(columns.items(), start=1):
        data = decoded[where[var]]
        for ts, v in zip(data["timestamp"], data[var]):
            row = rows.setdefault(int(ts), [""] * len(header))
            row[k] = repr(float(v) * factor)
    out = []
    for ts in sorted(rows):
        row = rows[ts]
        row[0] = repr((ts - t0) / 1000.0)
        out.append(row)
    return header, out


def write_csv(path, header, rows):
    """Writes atomically: a failed write leaves no half-written CSV."""
    tmp = f"{path}.partial"
    with open(tmp, "w", encoding="utf-8") as f:
        f.write(",".join(header) + "\n")
        for row in rows:
            f.write(",".join(row) + "\n")
    os.replace(tmp, path)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("log", help="the deck's binary log (log00, …)")
    ap.add_argument("--cfusdlog", required=True,
                    help="the folder holding crazyflie-firmware's tools/usdlog/cfusdlog.py")
    ap.add_argument("--out", required=True, help="the CSV to write")
    a = ap.parse_args(argv)
    sys.path.insert(0, a.cfusdlog)
    try:
        cfusdlog = importlib.import_module("cfusdlog")
    except ImportError as e:
        ap.exit(2, f"crazyflie_sdlog: no cfusdlog.py in {a.cfusdlog} ({e})\n")
    try:
        header, rows = convert(cfusdlog.decode(a.log))
    except (ValueError, OSError) as e:
        ap.exit(2, f"crazyflie_sdlog: {e}\n")
    write_csv(a.out, header, rows)
    print(f"wrote {a.out} ({len(rows)} rows)")


if __name__ == "__main__":
    main()
