"""numba's ``njit`` as the hot path uses it, typed for mypy: a compiled function keeps its Python signature.

Every compiled kernel is cached on disk (``cache=True``: a core starts in well under a second once the
machine has built them). ``kernel(sig)`` compiles eagerly for the one signature the loop calls it with
and never again: a caller with other types (a tuple holding an int) gets them converted when numba can
and a ``TypeError`` when it cannot, never a compilation of seconds inside a step.
"""

from __future__ import annotations

from typing import Any, Callable, TypeVar, cast

from numba import njit

F = TypeVar("F", bound=Callable[..., Any])


def compiled(fn: F) -> F:
    """``fn`` compiled lazily for the types it is first called with (helpers of the kernels)."""
    return cast(F, njit(cache=True)(fn))


def kernel(signature: str) -> Callable[[F], F]:
    """``fn`` compiled now for ``signature`` only (numba's notation, e.g. ``"void(float64[::1], int64)"``:
    the entry points Python calls every step)."""

    def wrap(fn: F) -> F:
        return cast(F, njit([signature], cache=True)(fn))

    return wrap


class BufferViews:
    """A holder of arrays that reads and writes them from Python through their buffers (``struct`` on a
    ``memoryview``: tuples out and any numbers in, cheaper than ``tolist`` or slice assignment). Those handles do
    not pickle: ``_views()`` makes them (call it once the arrays exist), a pickle leaves them out and unpickling
    makes them again, so the holder pickles as it did with its arrays alone."""

    _VIEWS: tuple[str, ...] = ()  # the attributes ``_views`` sets

    def _views(self) -> None:
        raise NotImplementedError

    def __getstate__(self) -> dict[str, Any]:
        return {k: v for k, v in self.__dict__.items() if k not in self._VIEWS}

    def __setstate__(self, state: dict[str, Any]) -> None:
        self.__dict__.update(state)
        self._views()
