"""Monte-Carlo study: 200 bearings with the clearance scattered by +-20 % (uniform) around the
default 20 um, run through `hbcont.study` (local processes, or a Dask cluster with
`--scheduler ADDRESS`), and the distribution of the first period-doubling speed.

    python examples/python/monte_carlo.py [--samples 200] [--scheduler tcp://...] [--out first-pd.png]

Writes the histogram picture and prints the statistics. Seeded: the same numbers every run.
"""

import argparse
import json
import pathlib
import time

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

import hbcont

ROOT = pathlib.Path(__file__).resolve().parents[2]


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--samples", type=int, default=200)
    p.add_argument("--scheduler", help="a dask.distributed scheduler address (default: local processes)")
    p.add_argument("--out", default=str(ROOT / "examples/python/first-pd.png"))
    a = p.parse_args()
    base = json.loads((ROOT / "data/bearing.json").read_text())
    rng = np.random.default_rng(2026)
    clearances = base["clearance"] * rng.uniform(0.8, 1.2, a.samples)
    models = [hbcont.Model({**base, "clearance": float(c)}) for c in clearances]
    client = None
    if a.scheduler:
        from distributed import Client

        client = Client(a.scheduler)
    t0 = time.perf_counter()
    # Period 1 is enough for its first PD point; the default range 480..1000 rad/s.
    results = hbcont.study(models, "branches", client=client, max_period=1)
    elapsed = time.perf_counter() - t0
    first = np.full(a.samples, np.nan)
    failed = 0
    for i, r in enumerate(results):
        if isinstance(r, Exception):
            failed += 1
            continue
        pds = [s.omega for s in r.special_points if s.kind == "pd"]
        if pds:
            first[i] = min(pds)
    ok = ~np.isnan(first)
    print(f"{a.samples} bearings in {elapsed:.1f} s: {ok.sum()} with a PD point in 480..1000 rad/s, {failed} failed")
    print(f"first PD speed: mean {np.nanmean(first):.2f} rad/s, std {np.nanstd(first):.2f}, "
          f"min {np.nanmin(first):.2f}, max {np.nanmax(first):.2f}")
    fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(11, 4.5))
    ax1.hist(first[ok], bins=25, color="tab:blue", edgecolor="white")
    ax1.set_xlabel("first period-doubling speed Ω (rad/s)")
    ax1.set_ylabel("bearings")
    ax1.set_title(f"{ok.sum()} of {a.samples} bearings, clearance 20 µm ± 20 %")
    ax2.plot(clearances[ok] * 1e6, first[ok], ".", color="tab:blue")
    ax2.set_xlabel("clearance (µm)")
    ax2.set_ylabel("first PD speed (rad/s)")
    ax2.set_title("the speed falls as the clearance grows")
    fig.tight_layout()
    fig.savefig(a.out, dpi=100)
    print(f"histogram in {a.out}")


if __name__ == "__main__":
    main()
