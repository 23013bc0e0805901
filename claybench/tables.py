"""Rich tables shared by the CLI and the benchmark scripts."""

from __future__ import annotations

from rich.table import Table

EVAL_COLUMNS = (
    ("Model", "{}"),
    ("ElementCount", "{:,}"),
    ("BlockCount", "{:,}"),
    ("BlockEvalCount", "{:,}"),
    ("VoxelCount", "{:,}"),
    ("EvaluatorTime", "{:.3f} s"),
    ("ClusterCount", "{:,}"),
    ("BrickCount", "{:,}"),
    ("TimePerPrimPerBlock", "{:.2e} s"),
    ("CullingEfficiency", "{:.2%}"),
)


def eval_table(rows: list[dict], title: str = "evaluator", extra: tuple[tuple[str, str], ...] = ()) -> Table:
    """The seed's evaluator columns (plus ``extra``), one row per model; missing values print as '-'."""
    columns = EVAL_COLUMNS + extra
    table = Table(title=title)
    for name, _ in columns:
        table.add_column(name, justify="left" if name == "Model" else "right")
    for row in rows:
        table.add_row(*(fmt.format(row[name]) if row.get(name) is not None else "-" for name, fmt in columns))
    return table
