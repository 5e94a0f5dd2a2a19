"""``robocage report RESULTS``: rebuild the HTML / Markdown report from a results file."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

from .._json import SCHEMA_VERSION
from .common import check_output_dir, print_json

__all__ = ["register", "run", "print_verdicts"]


def register(subparsers: Any) -> None:
    p = subparsers.add_parser(
        "report", help="build the report (HTML + Markdown) from a results file",
        description="Rebuild the HTML report (with report.css and figures/), the Markdown "
                    "summary and the raw results (JSONL + CSV) from a sweep's results file.")
    p.add_argument("results", metavar="RESULTS", help="results file (JSON Lines)")
    p.add_argument("--out", default=None, metavar="DIR",
                   help="output folder (default: the folder of RESULTS)")
    p.add_argument("--no-figures", action="store_true", help="tables and verdicts only")
    p.add_argument("--json", action="store_true", help="print the analysis as JSON")
    p.set_defaults(func=run)


def print_verdicts(analysis: Any) -> None:
    """One line per claim the results test (verdict, id, text, controller), then the rest."""
    from ..experiments.report import reduced_text, untested_text

    tested = {v.claim.id for v in analysis.verdicts if str(v.verdict) != "untested"}
    for v in analysis.verdicts:
        if v.claim.id not in tested:
            continue
        mode = getattr(v, "controller", None)
        tag = f" [{mode}]" if mode else ""
        print(f"  {v.verdict:<9} {v.claim.id}{tag}: {v.claim.text}")
    for text in (untested_text(analysis), reduced_text(analysis)):
        if text:
            print(f"  {text}")


def run(args: argparse.Namespace) -> int:
    from ..experiments.report import build_report

    out = args.out if args.out is not None else str(Path(args.results).parent)
    check_output_dir(out)
    rep = build_report(args.results, args.out, figures=not args.no_figures)
    if args.json:
        doc = rep.to_json()
        if isinstance(doc, dict):
            doc.setdefault("schema_version", SCHEMA_VERSION)
        print_json(doc)
        return 0
    c = rep.analysis.counts
    lines = c.get("skipped_lines", c.get("dropped", 0))
    skipped = f"{lines} unreadable line(s)"
    if c.get("skipped_rows"):
        skipped += f", {c['skipped_rows']} malformed row(s)"
    if c.get("duplicate_rows"):
        skipped += f", {c['duplicate_rows']} duplicate row(s)"
    print(f"report: {rep.html_path} (+ {rep.markdown_path}); {c['episodes']} episodes, "
          f"{c['errors']} error rows, {skipped} skipped, {len(rep.figures)} figures")
    print_verdicts(rep.analysis)
    return 0
