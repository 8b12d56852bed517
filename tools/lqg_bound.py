"""The LQG bound on a gusty scenario's horizontal RMS (rctfc/study/lqg_bound.py), as a table.

    python tools/lqg_bound.py [--scenario gusty] [--out docs/results/lqg_bound]

For each cap on the saturated share of the control cycles, the least horizontal RMS (sqrt(x^2 + y^2), m)
that the optimal linear controller with exact knowledge of the true plant reaches, with the scenario's
sensors and with exact sensing, and for two gust smoothness models. Writes OUT/bound.json and OUT/bound.md
and prints the markdown.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import sys
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

CAPS = (0.005, 0.01, 0.02, 0.05)


def rows(scenario: str) -> list[dict[str, Any]]:
    from rctfc.study.lqg_bound import axis_models, bound
    from sim.scenario import load_scenario

    sc = load_scenario(scenario)
    out = []
    for label, smooth in (("w_s = 3 / grid_s (no rougher than the gust to 11.5 rad/s)", None),
                          ("w_s = 12 rad/s (rougher)", 12.0)):
        for sensors in ("stated", "exact"):
            models = axis_models(sc, smooth)
            if sensors == "exact":
                models = tuple(dataclasses.replace(m, pos_std_m=0.0, vel_std_m_s=0.0, att_std_rad=0.0,
                                                   rate_std_rad_s=0.0) for m in models)
            for cap in CAPS:
                b = bound(models, cap)
                out.append({"scenario": scenario, "gust_model": label, "smooth_rad_s": models[0].smooth_rad_s,
                            "sensors": sensors, "cap": cap, **dataclasses.asdict(b),
                            "authority_x_rad_s2": models[0].authority_rad_s2,
                            "authority_y_rad_s2": models[1].authority_rad_s2})
    return out


def markdown(table: list[dict[str, Any]]) -> str:
    lines = ["| gust model | sensors | saturated cap | horizontal RMS bound (m) | x / y (m) | "
             "RMS angular acc. x / y (rad/s^2) |", "|---|---|---|---|---|---|"]
    for r in table:
        lines.append(f"| {r['gust_model']} | {r['sensors']} | {100 * r['cap']:g} % | {r['rms_3d_m']:.4f} | "
                     f"{r['rms_x_m']:.4f} / {r['rms_y_m']:.4f} | "
                     f"{r['rms_u_x_rad_s2']:.2f} / {r['rms_u_y_rad_s2']:.2f} |")
    a = table[0]
    lines.append("")
    lines.append(f"Authority (rotor pair, thrust held): x (pitch) {a['authority_x_rad_s2']:.2f}, "
                 f"y (roll) {a['authority_y_rad_s2']:.2f} rad/s^2.")
    return "\n".join(lines) + "\n"


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scenario", default="gusty", help="scenario name or file (default: gusty)")
    ap.add_argument("--out", type=Path, default=None, help="folder for bound.json and bound.md")
    args = ap.parse_args(argv)
    from rctfc.errors import InputError

    try:
        table = rows(args.scenario)
    except (InputError, ValueError) as e:
        print(str(e), file=sys.stderr)
        return 2
    md = markdown(table)
    if args.out is not None:
        args.out.mkdir(parents=True, exist_ok=True)
        (args.out / "bound.json").write_text(json.dumps(table, indent=1) + "\n")
        (args.out / "bound.md").write_text(md)
    print(md, end="")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
