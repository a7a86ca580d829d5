#!/usr/bin/python3
"""The demo's report: build/demo/report.md, trajectory.png and summary.json from what the demo measured.

Inputs are the outputs of the ground-side tools on one run: cairn-eval --json for the estimate and for dead
reckoning, cairn-ground's --summary JSON and --csv health log, the TUM poses cairn-ground recorded, the map
cairn-fsw wrote at exit (--map-out), and the recording (groundtruth.tum, rocks.csv). Nothing here is measured
again: it collects, checks against the demo's targets and plots."""
import argparse
import csv
import json
import math
import os
import re
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

# The end-to-end targets of the demo (tools/demo/README.md), checked and reported, never used to decide anything else.
TARGETS = {"min_distance_m": 100.0, "max_final_error_pct": 1.0, "max_ate_rmse_m": 0.5, "min_gain_over_dr": 2.0}


def read_tum(path):
    rows = []
    with open(path, encoding="utf-8") as f:
        for line in f:
            line = line.strip()
            if not line or line.startswith("#"):
                continue
            rows.append([float(v) for v in line.split()[:8]])
    return np.array(rows).reshape(-1, 8)


def aligned(tum, ev):
    """Positions of an estimate in the ground-truth frame, with cairn-eval's alignment (gt = s R est + t)."""
    r = np.array(ev["rotation"]).reshape(3, 3)
    t = np.array(ev["translation"])
    return (ev.get("scale", 1.0) * (r @ tum[:, 1:4].T)).T + t


def read_csv_rows(path):
    if not path or not os.path.exists(path):
        return []
    with open(path, encoding="utf-8", newline="") as f:
        return list(csv.DictReader(row for row in f if not row.startswith("#")))


def health_figures(csv_path):
    rows = read_csv_rows(csv_path)
    if not rows:
        return {}
    last = rows[-1]
    max_task_ns = 0
    for row in rows:
        for key, value in row.items():
            if key and key.startswith("task") and key.endswith("_max_ns") and value:
                max_task_ns = max(max_task_ns, int(float(value)))
    return {
        "max_task_time_ms": max_task_ns / 1e6,
        "frame_max_ms": max(int(float(r["frame_max_ns"])) for r in rows) / 1e6,
        "landmarks_inverse_depth": int(last["landmarks_inverse_depth"]),
        "landmarks_xyz": int(last["landmarks_xyz"]),
        "landmarks_rigid_body": int(last["landmarks_rigid_body"]),
        "nis_mean": float(last["nis_mean"]),
    }


def fsw_counters(log_path):
    """key=value pairs of cairn-fsw's closing summary line on stderr."""
    found = {}
    if not log_path or not os.path.exists(log_path):
        return found
    with open(log_path, encoding="utf-8", errors="replace") as f:
        for line in f:
            for key, value in re.findall(r"([a-z_]+)=(-?[0-9.]+)", line):
                found[key] = float(value) if "." in value else int(value)
    return found


def plot(out_png, gt, slam, dr, landmarks, rocks, title):
    # The view: the drive and a margin. Inverse-depth landmarks far away (small inverse depth) stay off it.
    lo = gt[:, 1:3].min(axis=0) - 8.0
    hi = gt[:, 1:3].max(axis=0) + 8.0
    span = hi - lo
    fig, ax = plt.subplots(figsize=(12, min(10.0, max(4.5, 8.0 * span[1] / span[0] + 1.0))))
    inside = lambda xy: lo[0] <= xy[0] <= hi[0] and lo[1] <= xy[1] <= hi[1]  # noqa: E731
    for r in rocks:
        radius = max(float(r.get("radius_x") or 0.2), float(r.get("radius_y") or 0.0))
        ax.add_patch(plt.Circle((float(r["x"]), float(r["y"])), radius, color="0.72", lw=0, zorder=0))
    if rocks:
        ax.plot([], [], "o", color="0.72", label=f"rocks of the scene ({len(rocks)})")
    styles = {
        "inverse_depth": dict(marker=".", ms=3, color="tab:cyan", alpha=0.6, label="inverse-depth landmarks"),
        "xyz": dict(marker="o", ms=3, color="tab:blue", alpha=0.8, label="XYZ landmarks"),
        "rigid_body": dict(marker="^", ms=7, color="tab:orange", mec="k", label="rigid bodies"),
    }
    for kind, style in styles.items():
        xy = [p["xy"] for p in landmarks if p["kind"] == kind]
        shown = [p for p in xy if inside(p)]
        if not xy:
            continue
        label = f"{style.pop('label')} ({len(shown)}" + (f", {len(xy) - len(shown)} off the view)" if len(shown) < len(xy) else ")")
        pts = np.array(shown).reshape(-1, 2)
        ax.plot(pts[:, 0], pts[:, 1], ls="none", label=label, **style)
    ax.plot(gt[:, 1], gt[:, 2], "k-", lw=1.8, label="ground truth")
    ax.plot(dr[:, 0], dr[:, 1], "--", color="tab:purple", lw=1.2, label="dead reckoning (wheels + gyro)")
    ax.plot(slam[:, 0], slam[:, 1], "-", color="tab:red", lw=1.2, label="cairn estimate")
    ax.plot(gt[0, 1], gt[0, 2], "go", ms=8, label="start")
    ax.set_xlim(lo[0], hi[0])
    ax.set_ylim(lo[1], hi[1])
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_aspect("equal", adjustable="box")
    ax.grid(True, alpha=0.3)
    ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=8)
    ax.set_title(title, fontsize=9)
    fig.tight_layout()
    fig.savefig(out_png, dpi=120)


def map_landmarks(map_csv, ev):
    """Map landmarks in the ground-truth frame for the plot: points and rigid-body origins. cairn-fsw's map file
    (--map-out) has rows `id,type,x,y,z[,...]` after a '#' header; a rigid body's row goes on with its attitude
    and body points, which the top view does not need."""
    r = np.array(ev["rotation"]).reshape(3, 3)
    t = np.array(ev["translation"])
    s = ev.get("scale", 1.0)
    out = []
    if not map_csv or not os.path.exists(map_csv):
        return out
    with open(map_csv, encoding="utf-8") as f:
        for row in csv.reader(line for line in f if line.strip() and not line.startswith("#")):
            try:
                p = np.array([float(row[2]), float(row[3]), float(row[4])])
            except (IndexError, ValueError):
                continue
            kind = row[1].strip().lower().replace("-", "_")
            q = s * (r @ p) + t
            out.append({"kind": "rigid_body" if "rigid" in kind else kind, "xy": q[:2]})
    return out


def main():
    ap = argparse.ArgumentParser(description=__doc__)
    for name in ("out", "recording", "slam-eval", "dr-eval", "ground", "slam-tum", "dr-tum"):
        ap.add_argument("--" + name, required=True)
    ap.add_argument("--map", default="")
    ap.add_argument("--fsw-log", default="")
    ap.add_argument("--station-url", default="", help="the Open MCT station of the run (toolchain/run demo --serve)")
    a = ap.parse_args()

    with open(a.slam_eval, encoding="utf-8") as f:
        slam_ev = json.load(f)
    with open(a.dr_eval, encoding="utf-8") as f:
        dr_ev = json.load(f)
    with open(a.ground, encoding="utf-8") as f:
        ground = json.load(f)
    gt = read_tum(os.path.join(a.recording, "groundtruth.tum"))
    slam = aligned(read_tum(a.slam_tum), slam_ev)
    dr = aligned(read_tum(a.dr_tum), dr_ev)
    health = health_figures(os.path.splitext(a.ground)[0].replace(".ground", "") + ".health.csv")
    counters = fsw_counters(a.fsw_log)
    landmarks = map_landmarks(a.map, slam_ev)
    rocks = read_csv_rows(os.path.join(a.recording, "rocks.csv"))

    distance = float(slam_ev["path_length_m"])
    ate, dr_ate = float(slam_ev["ate_rmse_m"]), float(dr_ev["ate_rmse_m"])
    final_pct, dr_final_pct = float(slam_ev["final_error_pct"]), float(dr_ev["final_error_pct"])
    rigid_created = counters.get("rigid_bodies_created")
    if rigid_created is None:
        rigid_created = sum(1 for p in landmarks if p["kind"] == "rigid_body")
    summary = {
        "recording": os.path.basename(os.path.normpath(a.recording)),
        "distance_m": distance,
        "ate_rmse_m": ate,
        "final_error_m": float(slam_ev["final_error_m"]),
        "final_error_pct": final_pct,
        "dr_ate_rmse_m": dr_ate,
        "dr_final_error_pct": dr_final_pct,
        "ate_gain_over_dr": dr_ate / ate if ate > 0 else math.inf,
        "final_gain_over_dr": dr_final_pct / final_pct if final_pct > 0 else math.inf,
        "rigid_bodies_created": int(rigid_created),
        "landmarks_inverse_depth": health.get("landmarks_inverse_depth"),
        "landmarks_xyz": health.get("landmarks_xyz"),
        "landmarks_rigid_body": health.get("landmarks_rigid_body"),
        "max_task_time_ms": health.get("max_task_time_ms"),
        "overruns": ground.get("overruns"),
        "slips": ground.get("slips"),
        "heap_allocs_after_init": ground.get("heap_allocs_after_init"),
        "packets": ground.get("packets"),
        "crc_errors": ground.get("crc_errors"),
        "sequence_gaps": ground.get("sequence_gaps"),
    }
    checks = [
        ("drive of at least 100 m", distance >= TARGETS["min_distance_m"], f"{distance:.1f} m"),
        ("final error at most 1 % of distance", final_pct <= TARGETS["max_final_error_pct"], f"{final_pct:.2f} %"),
        ("ATE RMSE at most 0.5 m", ate <= TARGETS["max_ate_rmse_m"], f"{ate:.3f} m"),
        ("ATE at least 2x better than dead reckoning", summary["ate_gain_over_dr"] >= TARGETS["min_gain_over_dr"],
         f"{summary['ate_gain_over_dr']:.2f}x"),
        ("final error at least 2x better than dead reckoning",
         summary["final_gain_over_dr"] >= TARGETS["min_gain_over_dr"], f"{summary['final_gain_over_dr']:.2f}x"),
        ("rigid bodies created", summary["rigid_bodies_created"] > 0, str(summary["rigid_bodies_created"])),
        ("0 overruns", summary["overruns"] == 0, str(summary["overruns"])),
        ("0 heap allocations after init", summary["heap_allocs_after_init"] == 0,
         str(summary["heap_allocs_after_init"])),
    ]
    summary["targets_met"] = all(ok for _, ok, _ in checks)
    os.makedirs(a.out, exist_ok=True)
    with open(os.path.join(a.out, "summary.json"), "w", encoding="utf-8") as f:
        json.dump(summary, f, indent=2)
        f.write("\n")

    title = (f"cairn on {summary['recording']}: {distance:.0f} m, ATE {ate:.2f} m (dead reckoning {dr_ate:.2f} m), "
             f"final error {final_pct:.2f} %")
    plot(os.path.join(a.out, "trajectory.png"), gt, slam, dr, landmarks, rocks, title)

    fmt = lambda v, unit="": "n/a" if v is None else (f"{v:.3f}{unit}" if isinstance(v, float) else f"{v}{unit}")
    lines = [
        "# cairn demo report",
        "",
        f"Recording `{summary['recording']}`, replayed through cairn-fsw; poses received by cairn-ground over UDP; "
        "errors by cairn-eval after an SE(3) alignment to the simulator's ground truth.",
        "",
        "| figure | cairn | dead reckoning |",
        "|---|---|---|",
        f"| distance driven | {distance:.1f} m | |",
        f"| ATE RMSE | {ate:.3f} m | {dr_ate:.3f} m |",
        f"| final position error | {summary['final_error_m']:.3f} m ({final_pct:.2f} %) | {dr_final_pct:.2f} % |",
        f"| landmarks at the end (inverse depth / XYZ / rigid body) | {fmt(summary['landmarks_inverse_depth'])} / "
        f"{fmt(summary['landmarks_xyz'])} / {fmt(summary['landmarks_rigid_body'])} | |",
        f"| rigid bodies created | {summary['rigid_bodies_created']} | |",
        f"| max task time | {fmt(summary['max_task_time_ms'], ' ms')} | |",
        f"| overruns / slips | {fmt(summary['overruns'])} / {fmt(summary['slips'])} | |",
        f"| heap allocations after init | {fmt(summary['heap_allocs_after_init'])} | |",
        f"| telemetry packets / CRC errors / sequence gaps | {fmt(summary['packets'])} / "
        f"{fmt(summary['crc_errors'])} / {fmt(summary['sequence_gaps'])} | |",
        "",
    ]
    if a.station_url:
        lines += [f"Ground station (Open MCT, served by cairn-ground while the demo runs): <{a.station_url}>", ""]
    lines += [
        "## Targets",
        "",
    ]
    lines += [f"- [{'x' if ok else ' '}] {name}: {value}" for name, ok, value in checks]
    lines += ["", "![trajectory](trajectory.png)", ""]
    with open(os.path.join(a.out, "report.md"), "w", encoding="utf-8") as f:
        f.write("\n".join(lines))

    print(f"  distance driven      {distance:8.1f} m")
    print(f"  ATE RMSE             {ate:8.3f} m    (dead reckoning {dr_ate:.3f} m, {summary['ate_gain_over_dr']:.1f}x)")
    print(f"  final error          {final_pct:8.2f} %    (dead reckoning {dr_final_pct:.2f} %)")
    print(f"  landmarks ID/XYZ/RB  {fmt(summary['landmarks_inverse_depth'])} / {fmt(summary['landmarks_xyz'])} / "
          f"{fmt(summary['landmarks_rigid_body'])}; rigid bodies created {summary['rigid_bodies_created']}")
    print(f"  max task time        {fmt(summary['max_task_time_ms'], ' ms')}; overruns {fmt(summary['overruns'])}, "
          f"slips {fmt(summary['slips'])}; heap allocations after init {fmt(summary['heap_allocs_after_init'])}")
    for name, ok, value in checks:
        print(f"  {'ok  ' if ok else 'MISS'} {name}: {value}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
