"""Many loops on a Dask cluster: ``python -m nomsens.fleet MANIFEST --workers N``.

The manifest is that of ``nomsens assess-batch`` (``[[loop]]`` tables with ``name`` and
``config``), read and checked by the same code. Each loop is one Dask task, which runs
its config through :func:`nomsens.assess_config` (the code of ``nomsens assess``) on a
worker; a loop that fails is a row with its error, and the others go on. The rows are
gathered into one summary table in manifest order, written as ``summary.csv`` and
``summary.parquet``. Retries of tasks lost with a worker are Dask's (``retries``); a
loop's own error is deterministic and is not retried.

By default a :class:`distributed.LocalCluster` of ``workers`` single-threaded worker
processes runs the tasks and is shut down at the end; ``scheduler`` (an address such as
``tcp://10.0.0.5:8786``) uses a running cluster instead.
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path
from typing import Any, Dict, List, Optional, Sequence

COLUMNS = [
    "loop",
    "status",
    "n_samples",
    "ivar",
    "matched_ivar",
    "matched_ivar_lower",
    "matched_ivar_upper",
    "effect",
    "error",
    "config",
]


def assess_loop(name: str, config: str, out: Optional[str] = None) -> Dict[str, Any]:
    """One loop's summary row: its numbers, or its error (never raised).

    With ``out``, the loop's reports are written to ``out/<name>/`` as ``nomsens
    assess-batch`` writes them."""
    import nomsens

    row: Dict[str, Any] = {column: None for column in COLUMNS}
    row.update(loop=name, config=config)
    try:
        target = None if out is None else os.path.join(out, name)
        result = nomsens.assess_config(config, target)
    except (ValueError, OSError) as error:
        row.update(status="failed", error=str(error))
        return row
    # As `nomsens assess-batch` sums a loop up: its largest defined Ivar (and that CV's
    # matched Ivar) and the loop's verdict; one CV for a 1 x 1 loop.
    report = result.to_dict()
    cvs = report["cvs"]
    defined = [(cv["ivar"], i) for i, cv in enumerate(cvs) if cv["ivar"] is not None]
    worst = max(defined)[1] if defined else None
    matched = (cvs[worst]["matched_ivar"] if worst is not None else None) or {}
    row.update(
        status="ok",
        n_samples=report["n_samples"],
        ivar=cvs[worst]["ivar"] if worst is not None else None,
        matched_ivar=matched.get("index"),
        matched_ivar_lower=matched.get("lower"),
        matched_ivar_upper=matched.get("upper"),
        effect=report["verdict"]["effect"],
        error="",
    )
    return row


class _Progress:
    """A one-line text progress bar on a stream (stderr by default)."""

    def __init__(self, total: int, stream=None, width: int = 30) -> None:
        self.total, self.done, self.failed = total, 0, 0
        self.stream = sys.stderr if stream is None else stream
        self.width = width
        self.start = time.monotonic()

    def advance(self, failed: bool) -> None:
        self.done += 1
        self.failed += int(failed)
        filled = self.width * self.done // max(self.total, 1)
        elapsed = time.monotonic() - self.start
        self.stream.write(
            f"\r[{'#' * filled}{'.' * (self.width - filled)}] {self.done}/{self.total} loops"
            f", {self.failed} failed, {elapsed:.1f} s"
        )
        if self.done == self.total:
            self.stream.write("\n")
        self.stream.flush()


def assess_fleet(
    manifest: Any,
    *,
    workers: int = 2,
    scheduler: Optional[str] = None,
    out: Any = None,
    reports: bool = False,
    retries: int = 1,
    progress: bool = True,
):
    """Assesses every loop of ``manifest`` on a Dask cluster; returns the summary as a
    pandas DataFrame (columns :data:`COLUMNS`, one row per loop in manifest order).

    ``workers`` sizes the default LocalCluster; ``scheduler`` connects to a running one
    instead. With ``out``, ``summary.csv`` and ``summary.parquet`` are written there (and,
    with ``reports``, each loop's reports under ``out/<name>/``). ``retries`` is passed to
    Dask for tasks lost with a worker. Raises ``ValueError``/``OSError`` only for a bad
    manifest, with the message of ``nomsens assess-batch``."""
    import pandas as pd
    from distributed import Client, LocalCluster, as_completed

    import nomsens

    entries = nomsens.read_manifest(str(manifest))
    if workers < 1:
        raise ValueError(f"workers must be at least 1, got {workers}")
    out_dir = None if out is None else Path(out)
    if out_dir is not None:
        out_dir.mkdir(parents=True, exist_ok=True)
    report_dir = str(out_dir) if (reports and out_dir is not None) else None

    cluster = None
    if scheduler is None:
        cluster = LocalCluster(
            n_workers=workers,
            threads_per_worker=1,
            processes=True,
            dashboard_address=None,
        )
    client = Client(cluster if cluster is not None else scheduler)
    try:
        futures = {
            client.submit(
                assess_loop,
                name,
                str(config),
                report_dir,
                key=f"nomsens-loop-{index}",
                pure=False,
                retries=retries,
            ): index
            for index, (name, config) in enumerate(entries)
        }
        bar = _Progress(len(futures)) if progress else None
        rows: List[Optional[Dict[str, Any]]] = [None] * len(entries)
        for future in as_completed(futures):
            index = futures[future]
            try:
                row = future.result()
            except Exception as error:  # a task Dask gave up on (a lost worker, …)
                name, config = entries[index]
                row = {column: None for column in COLUMNS}
                row.update(loop=name, config=str(config), status="failed", error=f"{type(error).__name__}: {error}")
            rows[index] = row
            if bar is not None:
                bar.advance(row["status"] != "ok")
    finally:
        client.close()
        if cluster is not None:
            cluster.close()

    summary = pd.DataFrame(rows, columns=COLUMNS)
    summary["n_samples"] = summary["n_samples"].astype("Int64")
    for column in ("ivar", "matched_ivar", "matched_ivar_lower", "matched_ivar_upper"):
        summary[column] = summary[column].astype("float64")
    if out_dir is not None:
        summary.to_csv(out_dir / "summary.csv", index=False)
        summary.to_parquet(out_dir / "summary.parquet", index=False, engine="pyarrow")
    return summary


def main(argv: Optional[Sequence[str]] = None) -> int:
    """The command line; exit code 0 when every loop succeeded, 1 when some failed, 2 for
    a bad manifest or command line."""
    parser = argparse.ArgumentParser(
        prog="python -m nomsens.fleet",
        description="Assess the loops of a nomsens assess-batch manifest on a Dask cluster.",
    )
    parser.add_argument("manifest", help="the batch manifest ([[loop]] tables with name and config)")
    parser.add_argument("--workers", type=int, default=2, help="LocalCluster worker processes (default 2)")
    parser.add_argument("--scheduler", help="address of a running Dask scheduler instead of a LocalCluster")
    parser.add_argument("-o", "--out", default="nomsens-fleet", help="output directory (default ./nomsens-fleet)")
    parser.add_argument("--reports", action="store_true", help="also write each loop's reports under OUT/<name>/")
    parser.add_argument("--retries", type=int, default=1, help="Dask retries of a task lost with a worker")
    args = parser.parse_args(argv)
    try:
        summary = assess_fleet(
            args.manifest,
            workers=args.workers,
            scheduler=args.scheduler,
            out=args.out,
            reports=args.reports,
            retries=args.retries,
        )
    except (ValueError, OSError) as error:
        print(f"nomsens.fleet: error: {error}", file=sys.stderr)
        return 2
    failed = int((summary["status"] != "ok").sum())
    print(
        f"{len(summary)} loops, {failed} failed: {Path(args.out) / 'summary.csv'}, "
        f"{Path(args.out) / 'summary.parquet'}"
    )
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
