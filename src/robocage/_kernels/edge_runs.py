"""Runs of allowed edges: each row's forward edges >= tau form about one run of samples.

Programmes that combine the rows of the allowed edges (sums of path counts, unions of
group masks) then combine a run in O(1) rows instead of one row per edge: counts by
suffix sums (`suffix_sums`, `add_runs`), unions by the ORs of blocks of
rows (`block_ors`, `or_run`). Used by `.tables` and
`.span_tables`.
"""

from __future__ import annotations

import numpy as np

from .jit import kernel
from .toplist import NEG

__all__: list[str] = []

#: Rows per block of `block_ors`.
OR_BLOCK = 16


@kernel(readonly=True)
def allowed_runs(W1, tau):
    """Each row's runs of allowed forward edges (``W1[j, nx] >= tau``, finite, nx > j):
    ``(lo, hi, ptr)``, row j's runs ``lo[p] .. hi[p]`` (inclusive) for p in
    ``ptr[j] .. ptr[j + 1]``."""
    n = W1.shape[0]
    lo = np.empty(n * n // 2 + n, np.int64)
    hi = np.empty(n * n // 2 + n, np.int64)
    ptr = np.zeros(n + 1, np.int64)
    p = 0
    for j in range(n):
        inside = False
        for nx in range(j + 1, n):
            w = W1[j, nx]
            if w >= tau and w > NEG:
                if not inside:
                    lo[p] = nx
                    inside = True
            elif inside:
                hi[p] = nx - 1
                p += 1
                inside = False
        if inside:
            hi[p] = n - 1
            p += 1
        ptr[j + 1] = p
    return lo, hi, ptr


@kernel
def suffix_sums(prev):
    """Turn ``prev`` into its suffix sums in place: ``prev[a, s] = sum_{nx >= a} prev[nx, s]``
    for s < a (the entries that the rows j < a read, s < j)."""
    n = prev.shape[0]
    for a in range(n - 2, 0, -1):
        pa = prev[a]
        pb = prev[a + 1]
        for s in range(a):
            pa[s] += pb[s]


@kernel
def add_runs(row, j, suf, lo, hi, ptr):
    """``row[s] = sum over row j's runs a .. b of suf[a, s] - suf[b + 1, s]`` for s < j
    (``suf[N] = 0``): the sum of the counts over the allowed nx, from the suffix sums of
    `suffix_sums` and the runs of `allowed_runs`."""
    n = suf.shape[0]
    for s in range(j):
        row[s] = 0
    for p in range(ptr[j], ptr[j + 1]):
        sa = suf[lo[p]]
        if hi[p] + 1 < n:
            sb = suf[hi[p] + 1]
            for s in range(j):
                row[s] += sa[s] - sb[s]
        else:
            for s in range(j):
                row[s] += sa[s]


@kernel
def block_ors(V, suf, pre):
    """The in-block ORs of the rows of ``V`` (N, N), blocks of ``OR_BLOCK`` rows.

    ``suf[q, s]`` (s < q) = OR of ``V[q .. end of q's block, s]``; ``pre[q, s]`` (s below
    the block's first row) = OR of ``V[first row of q's block .. q, s]``. Only the entries
    that `or_run` reads are written.
    """
    n = V.shape[0]
    for q in range(n - 1, -1, -1):
        row = suf[q]
        v = V[q]
        if (q + 1) % OR_BLOCK and q + 1 < n:
            nxt = suf[q + 1]
            for s in range(q):
                row[s] = v[s] | nxt[s]
        else:
            for s in range(q):
                row[s] = v[s]
    for q in range(n):
        b0 = q - q % OR_BLOCK
        row = pre[q]
        v = V[q]
        if q > b0:
            prv = pre[q - 1]
            for s in range(b0):
                row[s] = v[s] | prv[s]
        else:
            for s in range(b0):
                row[s] = v[s]


@kernel
def or_run(out, V, suf, pre, a, b, m):
    """``out[s] |= OR of V[a .. b, s]`` for s < m <= a, from `block_ors`: the
    suffix of a's block, the whole blocks between, the prefix of b's block (or the rows
    themselves within one block)."""
    if a // OR_BLOCK == b // OR_BLOCK:
        for q in range(a, b + 1):
            v = V[q]
            for s in range(m):
                out[s] |= v[s]
        return
    v = suf[a]
    for s in range(m):
        out[s] |= v[s]
    for c in range(a // OR_BLOCK + 1, b // OR_BLOCK):
        v = suf[c * OR_BLOCK]
        for s in range(m):
            out[s] |= v[s]
    v = pre[b]
    for s in range(m):
        out[s] |= v[s]
