"""The paper's Tables 1-2, printed beside our figures."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

from evaluation.stats import wilson_interval


@dataclass(frozen=True)
class PaperRow:
    """One row of the paper's tables: success rate, average samples, microseconds per sample."""

    success_rate: float
    avg_samples: float
    us_per_sample: float


#: keyed by (kind, n_primitives) for min-dispersion and by shipped skill name for skills
PAPER_ROWS: dict[object, PaperRow] = {
    ("min-dispersion", 10): PaperRow(0.86, 140.5, 5.0),  # Table 1 (1) and Table 2
    ("min-dispersion", 50): PaperRow(0.912, 341.5, 5.0),  # Table 2
    ("min-dispersion", 100): PaperRow(0.930, 523.2, 5.0),  # Table 2
    "diayn": PaperRow(0.961, 155.1, 23.0),  # Table 1 (2), DIAYN
    "diayn_prior": PaperRow(0.971, 90.2, 23.0),  # Table 1 (3), DIAYN + prior (Ours)
}


def paper_row(record: dict) -> PaperRow | None:
    """The paper's row matching a result record, if the paper reports one."""
    if record["kind"] == "min-dispersion":
        return PAPER_ROWS.get(("min-dispersion", record["n_primitives"]))
    return PAPER_ROWS.get(record.get("shipped_name"))


def _fmt_interval(record: dict) -> str:
    # The record's own interval; computed again only for records written before it was stored.
    low, high = record.get("success_ci95") or wilson_interval(record["successes"], record["episodes"])
    return f"{100 * record['success_rate']:.1f}% [{100 * low:.1f}, {100 * high:.1f}]"


def _fmt_samples(record: dict) -> str:
    if record["avg_samples"] is None:
        return "-"
    ci = record.get("samples_ci95")  # absent in records written before the interval was added
    return f"{record['avg_samples']:.1f}" + ("" if ci is None else f" [{ci[0]:.1f}, {ci[1]:.1f}]")


def _cell(name: str) -> str:
    """A set's name as a table cell: its pipes escaped, so that they do not split the row, and characters
    that do not print (a newline would end the row) written as Python escapes, ``\\n``."""
    shown = "".join(c if c.isprintable() else c.encode("unicode_escape").decode("ascii") for c in name)
    return shown.replace("|", "\\|")


def _fmt_paper(value: float | None, fmt: str, unit: str = "") -> str:
    return "-" if value is None else format(value, fmt) + unit


def format_table(records: list[dict], title: str) -> str:
    """A markdown table of ``records`` with the paper's figures beside ours."""
    header = (
        "| Skills | Success (95% CI) | paper | Avg samples (95% CI) | paper | us/sample (primitives) "
        "| paper | us/sample (planner total) | wall s |"
    )
    lines = [f"**{title}**", "", header, "|" + "---|" * 9]
    for r in records:
        p = paper_row(r)
        lines.append(
            f"| {_cell(r['name'])} | {_fmt_interval(r)} "
            f"| {_fmt_paper(None if p is None else 100 * p.success_rate, '.1f', '%')} "
            f"| {_fmt_samples(r)} | {_fmt_paper(None if p is None else p.avg_samples, '.1f')} | {r['us_per_sample']:.1f} "
            f"| {_fmt_paper(None if p is None else p.us_per_sample, '.0f')} | {r['us_per_sample_total']:.1f} "
            f"| {r['wall_s']:.1f} |"
        )
    return "\n".join(lines)


def format_distance_table(records: list[dict]) -> str:
    """Success and average samples per solved episode of every set, split by lane distance."""
    distances = sorted({int(d) for r in records for d in r.get("by_lane_distance", {})})
    lines = [
        "**By lane distance (not in the paper): success / samples per solved episode, "
        "for goals 1, 2, ... lanes from the start**",
        "",
        "| Skills | " + " | ".join(f"{d} lane{'s' if d > 1 else ''} (episodes)" for d in distances) + " |",
        "|" + "---|" * (len(distances) + 1),
    ]
    for r in records:
        split, cells = r.get("by_lane_distance", {}), []
        for d in distances:
            o = split.get(str(d))
            if o is None:
                cells.append("-")
                continue
            avg = "-" if o["avg_samples"] is None else f"{o['avg_samples']:.1f}"
            cells.append(f"{100 * o['success_rate']:.1f}% / {avg} ({o['episodes']})")
        lines.append(f"| {_cell(r['name'])} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def format_comparison_table(comparisons: Sequence[dict]) -> str:
    """Each pair of sets on the same episodes: who solved what, and samples where both solved."""
    lines = [
        "**Paired comparisons (not in the paper): A and B on the same episodes; samples on the "
        "episodes both solved, B - A with its 95% bootstrap CI**",
        "",
        "| A | B | only A / only B solved (McNemar p) | both solved | samples A / B | B - A (95% CI) "
        "| fewer samples: A / B |",
        "|" + "---|" * 7,
    ]
    for c in comparisons:
        if c["both_solved"]:
            samples = f"{c['mean_samples_a']:.1f} / {c['mean_samples_b']:.1f}"
            ci = c["difference_ci95"]
            diff = f"{c['mean_difference']:+.1f}" + ("" if ci is None else f" [{ci[0]:+.1f}, {ci[1]:+.1f}]")
        else:
            samples = diff = "-"
        lines.append(
            f"| {_cell(c['a'])} | {_cell(c['b'])} | {c['only_a_solved']} / {c['only_b_solved']} ({c['success_p']:.2g}) "
            f"| {c['both_solved']} | {samples} | {diff} | {c['a_fewer']} / {c['b_fewer']} |"
        )
    return "\n".join(lines)


def format_tables(records: list[dict], settings: dict, comparisons: Sequence[dict] = ()) -> str:
    """Table 1 (one row per primitive set, min-dispersion at its smallest n) and, when several
    min-dispersion sizes ran, Table 2; then every set by lane distance, the paired comparisons
    of Table 1's sets, and the settings every row shared."""
    mindisp = sorted((r for r in records if r["kind"] == "min-dispersion"), key=lambda r: r["n_primitives"])
    others = [r for r in records if r["kind"] != "min-dispersion"]
    table1 = mindisp[:1] + others
    parts = [format_table(table1, "Table 1. Performance of the planner under different skill repertoires")]
    if len(mindisp) > 1:
        parts.append(format_table(mindisp, "Table 2. The min-dispersion path sampler under different numbers of paths"))
    parts.append(format_distance_table(table1 + mindisp[1:]))
    in_table1 = {r["name"] for r in table1}
    pairs = [c for c in comparisons if c["a"] in in_table1 and c["b"] in in_table1]
    if pairs:
        parts.append(format_comparison_table(pairs))
    parts.append("Settings: " + ", ".join(f"{k}={v}" for k, v in settings.items()))
    return "\n\n".join(parts)
