"""The Newton & Clark (1979) wheel-flat test: impact force against speed and flat length.

Case: ``railvib example newton-clark`` (TRACK_v3.0's set-up of the test: one wheel of 500 kg
unsprung mass under an 82 kN wheel load on a sleepered track, Hertz contact, one-sided), run at
30-160 km/h with new flats of 20-100 mm (the chord), the largest contact force over the line per
wheel. Writes ``docs/newton_clark.png`` and ``docs/newton_clark.csv``
(``python examples/newton_clark.py [--quick] [--out DIR]``; about two minutes on two cores).

What you should see: the impact grows with the flat's length at every speed (at 117 km/h and
50 mm about 340 kN per wheel, four times the static load); with speed it rises steeply up to
about 80 km/h and more slowly after, the 20 and 40 mm flats reaching their largest impact near
130-140 km/h; the wheel loses contact at each turn from about 30 km/h (100 mm) to 70 km/h
(40 mm) on, for up to 2 ms; the 20 mm flat never lifts it. The small wiggles are where each turn's
impact falls relative to the sleepers. docs/choices.md says what was compared.
"""

from __future__ import annotations

import argparse
import warnings
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np

import railvib
from railvib.errors import RailvibWarning


def impact(args: tuple[float, float]) -> tuple[float, float, float, float]:
    """``(speed km/h, flat m, peak per wheel N, contact-loss time ms)``."""
    kmh, length = args
    case = railvib.example_case("newton-clark").with_overrides({"train.speed": kmh / 3.6, "train.wheel_defects[0].length": length})
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RailvibWarning)
        res = railvib.simulate(case)
    x = res.wheelset_position[:, 0]
    inside = (x > 2.0) & (x < case.track.length - 2.0)
    ev = res.events
    lost = float(ev.duration.max()) if len(ev) else 0.0
    return kmh, length, 0.5 * float(res.contact_force[inside, 0].max()), 1e3 * lost


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--quick", action="store_true", help="three speeds and two flats")
    ap.add_argument("--out", default="docs", help="folder for newton_clark.png and .csv")
    args = ap.parse_args()
    speeds = [30.0, 80.0, 130.0] if args.quick else list(np.arange(30.0, 161.0, 10.0))
    lengths = [0.05, 0.1] if args.quick else [0.02, 0.04, 0.06, 0.08, 0.1]
    grid = [(v, l) for l in lengths for v in speeds]
    with ProcessPoolExecutor(2) as pool:
        rows = list(pool.map(impact, grid))
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    with open(out / "newton_clark.csv", "w") as f:
        f.write("speed_kmh,flat_length_m,impact_force_per_wheel_kN,longest_contact_loss_ms\n")
        for v, l, p, lost in rows:
            f.write(f"{v:g},{l:g},{p / 1e3:.2f},{lost:.3f}\n")

    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(8, 4.6), layout="constrained")
    for k, l in enumerate(lengths):
        pts = [(v, p) for v, ll, p, _ in rows if ll == l]
        ax.plot([v for v, _ in pts], [p / 1e3 for _, p in pts], "o-", ms=3.5, color=f"C{k}", label=f"{1e3 * l:.0f} mm")
    ax.axhline(82.0, color="0.4", lw=0.8, ls="--", label="static wheel load 82 kN")
    ax.set_xlabel("speed [km/h]")
    ax.set_ylabel("largest wheel-rail force per wheel [kN]")
    ax.set_title("Newton & Clark (1979) test as TRACK_v3.0 sets it up: new flats, one-sided Hertz contact", fontsize=9)
    ax.set_ylim(bottom=0.0)
    ax.grid(alpha=0.3)
    ax.legend(title="flat length (chord)", fontsize=8, title_fontsize=8, loc="upper left", bbox_to_anchor=(1.01, 1.0), borderaxespad=0.0)
    fig.savefig(out / "newton_clark.png", dpi=120)
    for v, l, p, lost in rows:
        print(f"{v:5.0f} km/h  {1e3 * l:4.0f} mm  {p / 1e3:7.1f} kN per wheel  contact lost up to {lost:.2f} ms")


if __name__ == "__main__":
    main()
