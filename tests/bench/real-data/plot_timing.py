"""Per-scan EKF-SLAM cost against map size for Victoria Park (cairn-bench-real-data): CSV in, PNG out."""
import csv
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402


def main(src, dst):
    lm, us = [], []
    with open(src) as f:
        for row in csv.DictReader(f):
            lm.append(int(row["landmarks"]))
            us.append(int(row["ns"]) / 1e3)
    fig, ax = plt.subplots(figsize=(7, 4.5), dpi=110)
    ax.scatter(lm, us, s=3, alpha=0.35, label="one scan (association + update + new landmarks)")
    bins = {}
    for n, t in zip(lm, us):
        bins.setdefault(n // 10 * 10, []).append(t)
    xs = sorted(bins)
    ax.plot([x + 5 for x in xs], [sorted(bins[x])[len(bins[x]) // 2] for x in xs], "r-", lw=2, label="median per 10 landmarks")
    ax.set_xlabel("landmarks in the map")
    ax.set_ylabel("time per scan [µs]")
    ax.set_yscale("log")
    ax.set_title("Victoria Park, cairn planar EKF-SLAM: per-scan cost vs map size")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(loc="upper left", fontsize=8)
    fig.tight_layout()
    fig.savefig(dst)


if __name__ == "__main__":
    main(sys.argv[1], sys.argv[2])
