"""The decorator of every kernel: numba's ``njit(cache=True)``, one specialisation per call.

numba compiles a function once per argument-type signature. Called from another kernel,
a constant argument (``f(1, ...)``, or a counter set to 0 before a loop while its type is
still being inferred) is typed as a literal (``Literal[int](1)``), and numba compiles a
specialisation for it beside the ``int64`` one: the same function compiled two or three
times (the span search's level builder, 8.9 s of compile for its two). `Kernel`
compiles calls from other kernels for the non-literal types instead (a literal converts
to them), and, for the kernels declared ``readonly``, for read-only arrays (a writable
array converts to a read-only one; the planner's tables are read-only, its work arrays
are not). Calls from Python are typed from their values as numba does.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from numba import njit, types
from numba.core.registry import CPUDispatcher

__all__ = ["Kernel", "kernel"]


class Kernel(CPUDispatcher):
    """A CPU dispatcher that types the calls from other kernels without literals.

    With ``_readonly_args`` the array arguments are typed read-only too (the kernel must
    not write into them).
    """

    _readonly_args = False

    def get_call_template(self, args: Any, kws: Any) -> Any:
        """numba's call template for the non-literal (and read-only) argument types."""
        return super().get_call_template(tuple(self._normal(a) for a in args),
                                         {k: self._normal(v) for k, v in kws.items()})

    def _normal(self, t: Any) -> Any:
        t = types.unliteral(t)
        if self._readonly_args and isinstance(t, types.Array) and t.mutable:
            t = t.copy(readonly=True)
        return t


class _ReadonlyKernel(Kernel):
    _readonly_args = True


def kernel(fn: Callable | None = None, *, readonly: bool = False, **options: Any) -> Any:
    """Compile ``fn`` with ``njit(cache=True, **options)`` as a `Kernel`.

    ``@kernel``, ``@kernel(inline="always")``; ``readonly=True``: the kernel only reads its
    array arguments, which other kernels then pass read-only (one specialisation for the
    planner's read-only tables and for work arrays).
    """
    def wrap(f: Callable) -> Any:
        disp = njit(cache=True, **options)(f)
        disp.__class__ = _ReadonlyKernel if readonly else Kernel
        return disp

    return wrap if fn is None else wrap(fn)
