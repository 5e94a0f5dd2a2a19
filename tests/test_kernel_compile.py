"""Compiling the kernels: one specialisation per call, the cold-cache notice, the warm-up."""

from __future__ import annotations

import io

import numpy as np
from numba import njit, types
from numba.core import event

from robocage import _kernels as K
from robocage._kernels.jit import Kernel, _ReadonlyKernel
from robocage.cli.compile_notice import NOTICE, compile_notice


def _pair(cls):
    """A callee and a caller that passes it a constant and a counter set to 0 (no cache)."""
    def callee(a, m):
        return a[m]

    callee = njit(callee)
    if cls is not None:
        callee.__class__ = cls

    def caller(a):
        s = callee(a, 1)  # a constant: typed Literal[int](1)
        n = 0  # a counter: Literal[int](0) until the loop's type is known
        for _ in range(2):
            s += callee(a, n)
            n += 1
        return s

    return callee, njit(caller)


def test_kernel_compiles_calls_from_kernels_once_without_literals():
    a = np.arange(4.0)
    plain, plain_caller = _pair(None)
    assert plain_caller(a) == 2.0
    # numba alone: a literal specialisation beside the int64 one (what Kernel avoids)
    assert any(isinstance(t, types.Literal) for sig in plain.signatures for t in sig)
    assert len(plain.signatures) >= 2
    one, caller = _pair(Kernel)
    assert caller(a) == 2.0
    assert one.signatures == [(types.Array(types.float64, 1, "C"), types.int64)]


def test_readonly_kernel_takes_writable_and_readonly_arrays_as_one():
    def total(a):
        s = 0.0
        for x in a:
            s += x
        return s

    callee = njit(total)
    callee.__class__ = _ReadonlyKernel

    @njit
    def both(a, b):
        return callee(a) + callee(b)

    ro = np.ones(3)
    ro.setflags(write=False)
    assert both(np.arange(3.0), ro) == 6.0
    assert callee.signatures == [(types.Array(types.float64, 1, "C", readonly=True),)]


def _fake_compile(dispatcher):
    """numba's compile event for ``dispatcher``, without compiling."""
    with event.trigger_event("numba:compile", data={"dispatcher": dispatcher, "args": (),
                                                    "return_type": None}):
        pass


def test_compile_notice_one_line_only_when_a_kernel_compiles():
    out = io.StringIO()
    with compile_notice(out):
        pass  # nothing compiled (warm cache): nothing said
    assert out.getvalue() == ""

    @njit
    def not_ours(x):
        return x

    with compile_notice(out):
        _fake_compile(not_ours)  # another package's function: not our wait
        assert out.getvalue() == ""
        _fake_compile(K.enumerate_cycles)
        _fake_compile(K.span_cycles)
    assert out.getvalue() == NOTICE + "\n"
    _fake_compile(K.enumerate_cycles)  # outside the block: the listener is gone
    assert out.getvalue() == NOTICE + "\n"


def test_warm_up_fills_the_cache():
    from robocage.warmup import ShapeWarmUp, warm_up

    first = warm_up([["rect:0.8,0.3"]], jobs=1)
    assert len(first) == 1 and isinstance(first[0], ShapeWarmUp)
    assert first[0].shapes == ["rect:0.8,0.3"] and first[0].seconds > 0
    # whatever the first one compiled is cached now: the same plan compiles nothing
    assert warm_up([["rect:0.8,0.3"]], jobs=1)[0].compiled == 0
