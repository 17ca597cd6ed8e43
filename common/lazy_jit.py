"""`@lazy_njit(...)`: numba's `njit`, imported and applied on the function's first call, so that
importing a module with compiled kernels does not import numba (a command that never runs a kernel
starts faster). The compiled dispatcher then replaces the stand-in in its module, and kernels
that call other lazy kernels, or use `numba.prange`, compile as if decorated at import."""

from __future__ import annotations

import functools
from collections.abc import Callable
from typing import Any


class LazyKernel:
    """A stand-in for a numba kernel until its first call."""

    def __init__(self, func: Callable, options: dict[str, Any]):
        self.func = func
        self.options = options
        self.compiled: Any = None
        functools.update_wrapper(self, func)

    def compile(self) -> Any:
        if self.compiled is None:
            import numba

            scope = self.func.__globals__
            scope.setdefault("numba", numba)  # for `numba.prange` in the kernel's body
            for name in self.func.__code__.co_names:  # kernels it calls must be numba's first
                callee = scope.get(name)
                if isinstance(callee, LazyKernel):
                    scope[name] = callee.compile()
            self.compiled = numba.njit(**self.options)(self.func)
            scope[self.func.__name__] = self.compiled
        return self.compiled

    def __call__(self, *args: Any, **kwargs: Any) -> Any:
        return self.compile()(*args, **kwargs)


def lazy_njit(**options: Any) -> Callable[[Callable], LazyKernel]:
    """`numba.njit(**options)`, applied when the function is first called."""

    def wrap(func: Callable) -> LazyKernel:
        return LazyKernel(func, options)

    return wrap


def compiled_for(kernel: Any, *args: Any) -> Callable:
    """The compiled function of a (lazy) numba kernel for the types of `args`, compiled now if need
    be. Calling it skips the dispatcher's type resolution (0.3-1 us a call, measured): give it
    arguments of exactly these types only."""
    dispatcher = kernel.compile() if isinstance(kernel, LazyKernel) else kernel
    signature = tuple(dispatcher.typeof_pyval(a) for a in args)
    return dispatcher.compile(signature)
