"""Flutter of the Goland wing in the time domain: convergence, sea level, and the two-dimensional limit.

The standard verification of a UVLM + beam code (coupling/fixed_wing.py): the Goland wing
(semi-span 6.096 m, chord 1.8288 m, elastic axis at 33 % chord, centre of mass at 43 %,
35.71 kg/m, I_alpha 8.64 kg m, EI 9.77e6 N m^2, GJ 0.987e6 N m^2) in a steady stream; at
each speed a small disturbance is marched with the strong (IQN-ILS) coupling and the growth
rate of its least-damped mode fitted (matrix pencil on the tip twist); the flutter speed
is where the growth rate crosses zero (Brent's method in the bracket). References: strip theory with
Theodorsen's function on assumed modes (coupling/strip_flutter.py: 137 m/s at 70 rad/s at
rho = 1.225, 147 m/s at 1.02, as in Hodges & Pierce 2011) and SHARPy's UVLM + geometrically
exact beam (166-169 m/s at rho = 1.02, its regression test).

Runs (JSON on stdout, a Markdown table with --markdown FILE):

1. rho = 1.02, lattice / beam / wake refinement;
2. rho = 1.225 (sea level) on the finest lattice of 1;
3. longer wings of Goland sections, aspect ratios 10, 20, 40, at sea level: our flutter speed
   against strip theory for the same wing (the gap, the finite wing's tip relief, shrinks).

About 40 minutes on two cores (``--quick``: a coarse subset, a few minutes).
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from coupling.fixed_wing import GOLAND, disturbed_growth, flutter_speed, goland_wing  # noqa: E402
from coupling.strip_flutter import strip_flutter  # noqa: E402


def strip(semi_span: float, density: float):
    g = GOLAND
    return strip_flutter(semi_span, g["chord"], g["elastic_axis"], g["EI"], g["GJ"], g["mass"], g["I_alpha"],
                         g["cg_offset"], density, k_range=(0.005, 2.0))


def uvlm(chordwise, spanwise, elements, density, semi_span=GOLAND["semi_span"], wake=10.0, guess=None):
    """Flutter speed, frequency, evaluations and wall time of one discretisation."""
    wing = goland_wing(chordwise, spanwise, elements, semi_span)
    u_strip, w_strip = strip(semi_span, density)
    band = (0.4 * w_strip, 2.5 * w_strip)
    start = guess or (1.1 * u_strip, 1.25 * u_strip)
    t0 = time.perf_counter()
    speed, frequency, evaluations = flutter_speed(
        lambda u: disturbed_growth(wing, u, density, band, wake_chords=wake), start)
    return {"chordwise_panels": chordwise, "spanwise_panels": spanwise, "elements": elements, "wake_chords": wake,
            "density": density, "semi_span": semi_span, "aspect_ratio": 2 * semi_span / GOLAND["chord"],
            "flutter_speed": speed, "flutter_frequency": frequency, "strip_speed": u_strip,
            "strip_frequency": w_strip, "evaluations": [list(e) for e in evaluations],
            "wall_time_s": time.perf_counter() - t0}


def markdown(results: dict) -> str:
    lines = ["| run | lattice (c x s) | elements | wake [chords] | rho | U_F [m/s] | omega_F [rad/s] | "
             "strip U_F | UVLM / strip |", "|---|---|---|---|---|---|---|---|---|"]
    for name, rows in results.items():
        for r in rows:
            lines.append(f"| {name} (AR {r['aspect_ratio']:.1f}) | {r['chordwise_panels']} x {r['spanwise_panels']} | "
                         f"{r['elements']} | {r['wake_chords']:g} | {r['density']} | {r['flutter_speed']:.1f} | "
                         f"{r['flutter_frequency']:.1f} | {r['strip_speed']:.1f} | "
                         f"{r['flutter_speed'] / r['strip_speed']:.3f} |")
    return "\n".join(lines) + "\n"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--quick", action="store_true", help="coarse subset (a few minutes)")
    ap.add_argument("--markdown", help="write the results table to this file")
    args = ap.parse_args()
    if args.quick:
        refinement = [(4, 16, 16, 10.0), (8, 16, 16, 10.0)]
        aspect_ratios = (10.0, 20.0)
    else:
        refinement = [(4, 16, 16, 10.0), (8, 16, 16, 10.0), (8, 32, 16, 10.0), (8, 16, 32, 10.0), (8, 16, 16, 20.0),
                      (12, 32, 16, 10.0)]
        aspect_ratios = (10.0, 20.0, 40.0)
    results = {"rho 1.02": [], "sea level": [], "two-dimensional limit": []}
    for nc, ns, ne, wake in refinement:
        results["rho 1.02"].append(uvlm(nc, ns, ne, 1.02, wake=wake, guess=(165.0, 178.0)))
        print(json.dumps(results["rho 1.02"][-1]), file=sys.stderr, flush=True)
    nc, ns, ne, wake = refinement[-1]
    results["sea level"].append(uvlm(nc, ns, ne, 1.225, wake=wake, guess=(150.0, 165.0)))
    base = GOLAND["semi_span"] * 2 / GOLAND["chord"]
    results["two-dimensional limit"].append(uvlm(4, 16, 16, 1.225))
    for ar in aspect_ratios:
        semi_span = ar * GOLAND["chord"] / 2
        results["two-dimensional limit"].append(uvlm(4, int(round(16 * ar / base)), 16, 1.225, semi_span=semi_span))
        print(json.dumps(results["two-dimensional limit"][-1]), file=sys.stderr, flush=True)
    print(json.dumps(results, indent=1))
    if args.markdown:
        Path(args.markdown).write_text(markdown(results))


if __name__ == "__main__":
    main()
