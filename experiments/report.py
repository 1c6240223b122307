"""Small helpers shared by the paper-reproduction experiments: report directory, tables, JSON, plots."""

from __future__ import annotations

import json
import math
import os
import pathlib
import tempfile
from collections.abc import Mapping, Sequence
from typing import Any

import matplotlib

matplotlib.use("Agg")  # no screen here; PNG only
import matplotlib.pyplot as plt
import numpy as np

__all__ = ["Report", "markdown_table", "plt"]


def _jsonable(value: Any) -> Any:
    if isinstance(value, Mapping):
        return {str(k): _jsonable(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_jsonable(v) for v in value]
    if isinstance(value, np.ndarray):
        return _jsonable(value.tolist())
    if isinstance(value, (np.floating, float)):
        f = float(value)
        return f if math.isfinite(f) else None
    if isinstance(value, np.integer):
        return int(value)
    if isinstance(value, pathlib.Path):
        return str(value)
    return value


def markdown_table(header: Sequence[str], rows: Sequence[Sequence[Any]], floatfmt: str = ".2f") -> str:
    """A GitHub Markdown table; floats formatted with ``floatfmt``."""

    def cell(v: Any) -> str:
        if isinstance(v, (float, np.floating)):
            return "n/a" if not math.isfinite(float(v)) else format(float(v), floatfmt)
        return str(v)

    lines = ["| " + " | ".join(header) + " |", "|" + "|".join("---" for _ in header) + "|"]
    lines += ["| " + " | ".join(cell(v) for v in row) + " |" for row in rows]
    return "\n".join(lines)


class Report:
    """A report directory: Markdown sections, PNG figures and one JSON file of metrics."""

    def __init__(self, directory: str | os.PathLike[str], title: str) -> None:
        self.directory = pathlib.Path(directory)
        self.directory.mkdir(parents=True, exist_ok=True)
        self.title = title
        self.sections: list[str] = []
        self.metrics: dict[str, Any] = {}

    def section(self, heading: str, body: str) -> None:
        """Append a Markdown section and rewrite the files, so an interrupted run keeps what it has."""
        self.sections.append(f"## {heading}\n\n{body.strip()}\n")
        self.flush()

    def figure(self, fig: Any, name: str, caption: str) -> str:
        """Save ``fig`` as ``name``.png, close it, and return the Markdown that shows it."""
        path = self.directory / f"{name}.png"
        fig.savefig(path, dpi=110, bbox_inches="tight")
        plt.close(fig)
        return f"![{caption}]({path.name})\n\n*{caption}*"

    def flush(self) -> None:
        """Write ``report.md`` and ``metrics.json`` atomically."""
        text = f"# {self.title}\n\n" + "\n".join(self.sections)
        self._atomic_write(self.directory / "report.md", text)
        self._atomic_write(self.directory / "metrics.json", json.dumps(_jsonable(self.metrics), indent=2) + "\n")

    @staticmethod
    def _atomic_write(path: pathlib.Path, text: str) -> None:
        fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.")
        with os.fdopen(fd, "w", encoding="utf-8") as fh:
            fh.write(text)
        os.replace(tmp, path)
