"""``robocage report RESULTS``: rebuild the HTML / Markdown report from a results file."""

from __future__ import annotations

import argparse

from .common import print_json

__all__ = ["register", "run", "print_verdicts"]


def register(subparsers) -> None:
    p = subparsers.add_parser(
        "report", help="build the report (HTML + Markdown) from a results file",
        description="Rebuild the self-contained HTML report, the Markdown summary and the raw "
                    "results (JSONL + CSV) from a sweep's results file.")
    p.add_argument("results", metavar="RESULTS", help="results file (JSON Lines)")
    p.add_argument("--out", default=None, metavar="DIR",
                   help="output folder (default: the folder of RESULTS)")
    p.add_argument("--no-figures", action="store_true", help="tables and verdicts only")
    p.add_argument("--json", action="store_true", help="print the analysis as JSON")
    p.set_defaults(func=run)


def print_verdicts(analysis) -> None:
    for v in analysis.verdicts:
        print(f"  {v.verdict:<9} {v.claim.id}: {v.claim.text}")


def run(args: argparse.Namespace) -> int:
    from ..experiments.report import build_report

    rep = build_report(args.results, args.out, figures=not args.no_figures)
    if args.json:
        print_json(rep.to_json())
        return 0
    c = rep.analysis.counts
    print(f"report: {rep.html_path} (+ {rep.markdown_path}); {c['episodes']} episodes, "
          f"{c['errors']} error rows, {len(rep.figures)} figures")
    print_verdicts(rep.analysis)
    return 0
