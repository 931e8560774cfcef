"""The paper's Tables 1-2, printed beside our figures."""

from __future__ import annotations

from dataclasses import dataclass

from evaluation.stats import wilson_interval


@dataclass(frozen=True)
class PaperRow:
    """One row of the paper's tables: success rate, average samples, microseconds per sample."""

    label: str
    success_rate: float
    avg_samples: float
    us_per_sample: float


#: keyed by (kind, n_primitives) for min-dispersion and by shipped skill name for skills
PAPER_ROWS: dict[object, PaperRow] = {
    ("min-dispersion", 10): PaperRow("Min-Dispersion (n=10)", 0.86, 140.5, 5.0),
    ("min-dispersion", 50): PaperRow("Min-Dispersion (n=50)", 0.912, 341.5, 5.0),
    ("min-dispersion", 100): PaperRow("Min-Dispersion (n=100)", 0.930, 523.2, 5.0),
    "diayn": PaperRow("DIAYN", 0.961, 155.1, 23.0),
    "diayn_prior": PaperRow("DIAYN + prior (Ours)", 0.971, 90.2, 23.0),
}


def paper_row(record: dict) -> PaperRow | None:
    """The paper's row matching a result record, if the paper reports one."""
    if record["kind"] == "min-dispersion":
        return PAPER_ROWS.get(("min-dispersion", record["n_primitives"]))
    return PAPER_ROWS.get(record.get("shipped_name"))


def _fmt_interval(record: dict) -> str:
    low, high = wilson_interval(record["successes"], record["episodes"])
    return f"{100 * record['success_rate']:.1f}% [{100 * low:.1f}, {100 * high:.1f}]"


def _fmt_paper(value: float | None, fmt: str, unit: str = "") -> str:
    return "-" if value is None else format(value, fmt) + unit


def format_table(records: list[dict], title: str) -> str:
    """A markdown table of ``records`` with the paper's figures beside ours."""
    header = (
        "| Skills | Success (95% CI) | paper | Avg samples | paper | us/sample (primitives) "
        "| paper | us/sample (planner total) | wall s |"
    )
    lines = [f"**{title}**", "", header, "|" + "---|" * 9]
    for r in records:
        p = paper_row(r)
        avg = "-" if r["avg_samples"] is None else f"{r['avg_samples']:.1f}"
        lines.append(
            f"| {r['name']} | {_fmt_interval(r)} | {_fmt_paper(p and 100 * p.success_rate, '.1f', '%')} "
            f"| {avg} | {_fmt_paper(p and p.avg_samples, '.1f')} | {r['us_per_sample']:.1f} "
            f"| {_fmt_paper(p and p.us_per_sample, '.0f')} | {r['us_per_sample_total']:.1f} | {r['wall_s']:.1f} |"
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
        lines.append(f"| {r['name']} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def format_tables(records: list[dict], settings: dict) -> str:
    """Table 1 (one row per primitive set, min-dispersion at its smallest n) and, when several
    min-dispersion sizes ran, Table 2; then every set by lane distance and the settings every
    row shared."""
    mindisp = sorted((r for r in records if r["kind"] == "min-dispersion"), key=lambda r: r["n_primitives"])
    others = [r for r in records if r["kind"] != "min-dispersion"]
    table1 = mindisp[:1] + others
    parts = [format_table(table1, "Table 1. Performance of the planner under different skill repertoires")]
    if len(mindisp) > 1:
        parts.append(format_table(mindisp, "Table 2. The min-dispersion path sampler under different numbers of paths"))
    parts.append(format_distance_table(table1 + mindisp[1:]))
    parts.append("Settings: " + ", ".join(f"{k}={v}" for k, v in settings.items()))
    return "\n\n".join(parts)
