#!/usr/bin/python3
"""Writes docs/paper-table.md from a cairn-bench-paper-table run.

usage: paper_table_doc.py TABLE.json FIG7.json OUT.md [NOTE [NOTES.md]]
TABLE.json is the bench's --json output (rows, metrics, commit), FIG7.json its -fig7.json. NOTE is a line about
the working tree (e.g. uncommitted changes) added under the commit; NOTES.md is appended as is.
"""
import json
import sys


def cell(v, fmt="{:.2f}"):
    return "–" if v is None else fmt.format(v)


def main():
    if len(sys.argv) < 4:
        sys.stderr.write(__doc__)
        return 2
    table = json.load(open(sys.argv[1]))
    fig7 = json.load(open(sys.argv[2]))
    note = sys.argv[4] if len(sys.argv) > 4 else ""
    m = table["metrics"]
    out = []
    out.append("# The paper's simulation study: cairn beside Table 1 and Fig. 7\n")
    out.append("Latest output of `toolchain/run bench paper-table` (tests/bench/paper-table/README.md; the study and "
               "every open choice: tools/sim/README.md). Regenerate this file with "
               "`tests/bench/paper-table/paper_table_doc.py build/bench/paper-table.json "
               "build/bench/paper-table-fig7.json docs/paper-table.md`.\n")
    out.append(f"- commit: `{table['commit']}`" + (f" ({note})" if note else ""))
    out.append(f"- runs per row: {int(m['runs_per_row'])} (seeds 1000·test + 1 … + {int(m['runs_per_row'])}); "
               f"the paper has 30. Wall time {m['seconds']:.0f} s on "
               + (f"{int(m['threads'])} thread(s) of " if 'threads' in m else "")
               + "the shared host.")
    out.append(f"- rows at or below the paper's mean error and failure %: {int(m['rows_at_or_below_paper'])} of "
               f"{int(m['rows'])} (a row counts when our failure % ≤ the paper's and, where the paper has a mean, "
               "our mean ≤ it).")
    out.append("- a run fails above 60, when the alignment scale collapses (< 0.01, a runaway estimate), or on a "
               "filter fault; mean and std are over the runs that did not fail.\n")
    out.append("| Path | Test | cairn mean | cairn std | cairn fail % | paper mean | paper std | paper fail % | at or below |")
    out.append("|---|---|---|---|---|---|---|---|---|")
    for r in table["rows"]:
        ok = r["fail_pct"] <= r["paper_fail_pct"] + 1e-9 and (
            r["paper_mean"] is None or (r["mean"] is not None and r["mean"] <= r["paper_mean"]))
        out.append(f"| {r['path']} | {r['test']} | {cell(r['mean'])} | {cell(r['std'])} | {r['fail_pct']:.1f} | "
                   f"{cell(r['paper_mean'])} | {cell(r['paper_std'])} | {r['paper_fail_pct']:.1f} | "
                   f"{'yes' if ok else 'no'} |")
    out.append("")
    out.append("## Fig. 7: predict + update time against the number of map features\n")
    out.append("![Fig. 7](paper-table-fig7.png)\n")
    out.append("| features | n point-only | n rigid-body | point ms | rigid ms | ratio | (n_rigid/n_point)² |")
    out.append("|---|---|---|---|---|---|---|")
    for s in fig7["series"]:
        out.append(f"| {s['features']} | {s['n_point']:.0f} | {s['n_rigid']:.0f} | {s['point_ms']:.3f} | "
                   f"{s['rigid_ms']:.3f} | {100 * s['ratio']:.2f}% | {100 * s['theory_ratio']:.2f}% |")
    out.append("")
    out.append(f"Ratio at the largest size (N = {int(m['fig7_features_largest'])}): "
               f"{100 * m['fig7_ratio_largest']:.2f}% (target ≤ 6%; the paper's limit 49/900 = 5.44%). "
               "Times are minimum thread-CPU times on a shared host.\n")
    if len(sys.argv) > 5:
        out.append(open(sys.argv[5]).read())
    with open(sys.argv[3], "w") as f:
        f.write("\n".join(out) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
