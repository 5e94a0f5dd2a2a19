"""Speed benchmarks, run on demand with ``make bench`` (never part of the test suite).

Each ``bench_*.py`` module has a ``main()`` that measures ratios against a baseline run in
the same process, prints a short table and returns a dict that is written to
``out/bench/<name>.json``.
"""
