#!/usr/bin/python3
"""Fig. 7 of the paper from cairn-bench-paper-table's timing JSON: predict+update time against the number of map
features, point-only against rigid-body landmarks, and their ratio beside the 49/900 = 5.44% limit of Eq. 50.

usage: plot_fig7.py FIG7.json OUT.png   (system Python with matplotlib: /usr/bin/python3)
"""
import json
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402


def main():
    if len(sys.argv) != 3:
        sys.stderr.write(__doc__)
        return 2
    with open(sys.argv[1]) as f:
        data = json.load(f)
    rows = data["series"]
    if not rows:
        sys.stderr.write("plot_fig7: no timing rows\n")
        return 1
    n = [r["features"] for r in rows]
    fig, (ax_t, ax_r) = plt.subplots(1, 2, figsize=(10, 4))
    ax_t.plot(n, [r["point_ms"] for r in rows], "o-", label="point-like landmarks (XYZ)")
    ax_t.plot(n, [r["rigid_ms"] for r in rows], "s-", label="rigid bodies (10 points each)")
    ax_t.set_xlabel("features in the map")
    ax_t.set_ylabel("predict + update time [ms]")
    ax_t.set_title("EKF predict + update time")
    ax_t.grid(True, alpha=0.3)
    ax_t.legend()
    ax_r.plot(n, [100.0 * r["ratio"] for r in rows], "o-", label="measured rigid / point")
    ax_r.plot(n, [100.0 * r["theory_ratio"] for r in rows], "--", label="(n_rigid / n_point)²")
    ax_r.axhline(100.0 * data["asymptote"], color="k", linestyle=":", label="limit 49/900 = 5.44%")
    ax_r.set_xlabel("features in the map")
    ax_r.set_ylabel("time ratio [%]")
    ax_r.set_title("rigid-body / point-only time")
    ax_r.set_ylim(bottom=0)
    ax_r.grid(True, alpha=0.3)
    ax_r.legend()
    fig.tight_layout()
    fig.savefig(sys.argv[2], dpi=120)
    return 0


if __name__ == "__main__":
    sys.exit(main())
