"""The default bearing's bifurcation diagram from Python, drawn with matplotlib.

    python examples/python/diagram.py [out.png]

Peak of x against the cage speed for every branch (solid: stable, dashed: unstable), with the
special points marked: the numbers come straight from `hbcont.branches()` as numpy arrays.
"""

import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

import hbcont


def main(out: str) -> None:
    d = hbcont.branches(progress=True)
    fig, ax = plt.subplots(figsize=(9, 5.5))
    for (id, b), colour in zip(d.branches.items(), ["tab:blue", "tab:red", "tab:green", "tab:purple"]):
        x = b.peak["x"] * 1e6
        # Stable and unstable runs drawn separately; each run shares its end point.
        change = np.flatnonzero(np.diff(b.stable.astype(int))) + 1
        for run in np.split(np.arange(len(b)), change):
            idx = np.r_[run, run[-1] + 1] if run[-1] + 1 < len(b) else run
            ax.plot(b.omega[idx], x[idx], color=colour, ls="-" if b.stable[run[0]] else "--",
                    label=id if run[0] == 0 else None)
    markers = {"pd": "o", "fold": "^", "ns": "s", "bp": "x"}
    for s in d.special_points:
        ax.plot(s.omega, s.peak["x"] * 1e6, markers[s.kind], color="k")
        ax.annotate(s.id, (s.omega, s.peak["x"] * 1e6), textcoords="offset points", xytext=(5, 5), fontsize=8)
    for z in d.zones:
        if not z["stable"]:
            ax.axvspan(z["from"], z["to"], color="red", alpha=0.1, lw=0)
    ax.set_xlabel("cage speed Ω (rad/s)")
    ax.set_ylabel("peak of x (µm)")
    ax.set_title("Rigid rotor in a ball bearing: branches from hbcont (shaded: no stable HB orbit)")
    ax.legend()
    fig.tight_layout()
    fig.savefig(out, dpi=110)
    print(f"{len(d.special_points)} special points; plot in {out}")


if __name__ == "__main__":
    main(sys.argv[1] if len(sys.argv) > 1 else "diagram.png")
