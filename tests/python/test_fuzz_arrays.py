"""Strategies of the fuzz tests (hostile array-likes), the outcome rule, and the case count.

The other ``test_fuzz_*`` modules import from here. ``arrays()`` draws what a careless or
hostile caller passes where an array is expected: any dtype (bool, ints, floats incl.
float16, complex), any shape (0-d, empty, wrong ndim) or the intended one, values with NaN,
inf, huge and tiny numbers, and layouts the bindings must handle (Fortran order, strided and
reversed views, read-only, torch tensors, nested lists, scalars, None, strings).

Every property runs in-process (a segfault kills pytest, which CI sees as a failure), and
``outcome`` lets only ``ValueError`` / ``TypeError`` through: any other exception fails the
property. ``MOTSLAM_FUZZ_EXAMPLES`` sets the examples per property (default 50; the
sanitizer run uses fewer).
"""

from __future__ import annotations

import functools
import math
import os
import subprocess
import sys
import warnings
from collections import Counter
from collections.abc import Callable, Iterator
from typing import Any

import numpy as np
import pytest
import torch
from hypothesis import HealthCheck, settings
from hypothesis import strategies as st

MAX_EXAMPLES = int(os.environ.get("MOTSLAM_FUZZ_EXAMPLES", "50"))
#: Settings of every fuzz property: no deadline (the sanitizer build is slow), no database
#: (CI starts clean anyway), derandomised so a run is reproducible from its seed.
FUZZ = settings(
    max_examples=MAX_EXAMPLES,
    deadline=None,
    database=None,
    derandomize=True,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large],
)

#: Cases run and how they ended, per property: {"name": Counter({"ok": n, "ValueError": m})}.
CASES: dict[str, Counter[str]] = {}
#: Known, reported defects the properties step around (text -> times seen); see ``known``.
KNOWN: Counter[str] = Counter()

SPECIAL_FLOATS = [
    0.0,
    -0.0,
    1.0,
    -1.0,
    0.5,
    math.nan,
    math.inf,
    -math.inf,
    1e300,
    -1e300,
    1e-300,
    3.4e38,
    2.0**31,
    2.0**63,
    -(2.0**63),
]
DTYPES: list[Any] = [
    np.bool_,
    np.uint8,
    np.int8,
    np.uint16,
    np.int16,
    np.int32,
    np.int64,
    np.uint64,
    np.float16,
    np.float32,
    np.float64,
    np.complex128,
]
FLOAT_DTYPES: list[Any] = [np.float64, np.float32, np.float16]
LAYOUTS = (
    "c",
    "c",
    "c",
    "fortran",
    "strided",
    "reversed",
    "readonly",
    "torch",
    "list",
    "scalar",
    "none",
    "string",
)


def outcome(
    name: str, call: Callable[[], Any], known_errors: dict[type[Exception], str] | None = None
) -> Any:
    """Runs ``call``; returns its result, or None after a ValueError / TypeError.

    Anything else (another exception type) propagates and fails the property, except the
    types in ``known_errors`` (type -> reported defect, recorded by :func:`known`). The
    outcome is counted under ``name``.
    """
    counter = CASES.setdefault(name, Counter())
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            result = call()
    except tuple(known_errors or ()) as error:
        assert known_errors is not None
        known(known_errors[type(error)], True)
        counter[f"known {type(error).__name__}"] += 1
        return None
    except (ValueError, TypeError) as error:
        counter[type(error).__name__] += 1
        message = str(error)
        assert message, f"{type(error).__name__} without a message"
        return None
    counter["ok"] += 1
    return result


def known(defect: str, present: bool) -> bool:
    """Records a known, reported defect (an accepted input it should refuse, say) when
    ``present``; returns ``present`` so the property can skip what depends on it. Each one
    is named in the module summary and in the engineers' report; once fixed it is never seen.
    """
    if present:
        KNOWN[defect] += 1
    return present


@functools.cache
def crash_fixed(reproducer: str) -> bool:
    """Whether a former crash stays fixed: runs its reproducer (Python code) once, in a child
    interpreter (a crash would kill this one); True when the child exits cleanly."""
    child = subprocess.run([sys.executable, "-c", reproducer], capture_output=True, timeout=120)
    return child.returncode == 0


def _fill(draw: st.DrawFn, shape: tuple[int, ...], dtype: Any) -> np.ndarray:
    n = int(np.prod(shape)) if shape else 1
    mode = draw(st.sampled_from(["normal", "special", "zeros", "uniform", "ints"]))
    rng = np.random.default_rng(draw(st.integers(0, 2**32 - 1)))
    if mode == "special":
        values = rng.choice(np.array(SPECIAL_FLOATS), size=n)
    elif mode == "zeros":
        values = np.zeros(n)
    elif mode == "uniform":
        values = rng.uniform(-2.0, 2.0, size=n)
    elif mode == "ints":
        values = rng.integers(-3, 300, size=n).astype(np.float64)
    else:
        values = rng.standard_normal(n) * draw(st.sampled_from([1.0, 10.0, 1e3, 1e9]))
    with np.errstate(all="ignore"), warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return values.astype(dtype).reshape(shape)


def _layout(draw: st.DrawFn, array: np.ndarray, layouts: tuple[str, ...]) -> Any:
    layout = draw(st.sampled_from(layouts))
    if layout == "fortran":
        return np.asfortranarray(array)
    if layout == "strided" and array.ndim >= 1:
        doubled = np.repeat(array, 2, axis=-1)
        return doubled[..., ::2]
    if layout == "reversed" and array.ndim >= 1:
        return np.ascontiguousarray(array[::-1])[::-1]
    if layout == "readonly":
        array = array.copy()
        array.setflags(write=False)
        return array
    if layout == "torch":
        try:
            return torch.from_numpy(np.ascontiguousarray(array))
        except TypeError:  # a dtype torch lacks
            return array
    if layout == "list":
        return array.tolist()
    if layout == "scalar":
        return draw(st.sampled_from([0, 1, -1.5, math.nan, True]))
    if layout == "none":
        return None
    if layout == "string":
        return draw(st.sampled_from(["", "abc", b"\x00\x01"]))
    return array


@st.composite
def arrays(
    draw: st.DrawFn,
    shape: tuple[int, ...] | None = None,
    dtypes: list[Any] | None = None,
    max_side: int = 6,
    layouts: tuple[str, ...] = LAYOUTS,
) -> Any:
    """An array-like: the intended ``shape`` (-1 = any length) about 2/3 of the time, else
    any shape; dtype from ``dtypes`` (default: all of DTYPES) about half the time, else any."""
    if shape is not None and draw(st.integers(0, 2)) > 0:
        dims = tuple(draw(st.integers(0, max_side)) if s < 0 else s for s in shape)
    else:
        ndim = draw(st.integers(0, 4))
        dims = tuple(draw(st.integers(0, max_side)) for _ in range(ndim))
    pool = dtypes if dtypes is not None and draw(st.booleans()) else DTYPES
    dtype = draw(st.sampled_from(pool))
    return _layout(draw, _fill(draw, dims, dtype), layouts)


def finite_or_special() -> st.SearchStrategy[float]:
    """Floats, often special (NaN, inf, huge, tiny, signed zero)."""
    return st.one_of(
        st.sampled_from(SPECIAL_FLOATS), st.floats(allow_nan=True, allow_infinity=True)
    )


def mostly(value: Any, other: st.SearchStrategy[Any]) -> st.SearchStrategy[Any]:
    """``value`` about 3/4 of the time, else a draw of ``other`` (so a call with several
    arguments has a fair chance of all but one being valid)."""
    return st.one_of(st.just(value), st.just(value), st.just(value), other)


def scalars() -> st.SearchStrategy[Any]:
    """What a careless caller passes for a number: floats, ints (huge ones too), others."""
    return st.one_of(
        finite_or_special(),
        st.integers(-(2**70), 2**70),
        st.sampled_from([None, "1", True, np.float32(2.5), np.int64(3), np.array(1.0)]),
    )


_PRINTED: set[str] = set()


@pytest.fixture(scope="module", autouse=True)
def fuzz_summary() -> Iterator[None]:
    """Prints the cases each property of the module ran and how they ended (shown with -s
    or -rA); a module imports this fixture to get it."""
    yield
    names = sorted(set(CASES) - _PRINTED)
    if not names:
        return
    _PRINTED.update(names)
    total = sum(sum(CASES[n].values()) for n in names)
    lines = [f"fuzz: {total} cases over {len(names)} properties"]
    for name in names:
        counts = ", ".join(f"{k} {v}" for k, v in sorted(CASES[name].items()))
        lines.append(f"  {name}: {counts}")
    for defect, count in sorted(KNOWN.items()):
        lines.append(f"  known defect seen {count} times: {defect}")
    KNOWN.clear()
    print("\n" + "\n".join(lines))


# --- the strategies themselves ----------------------------------------------------------------


def test_layouts_are_what_they_claim() -> None:
    base = np.arange(12.0).reshape(3, 4)
    seen: dict[str, Any] = {}
    for layout in set(LAYOUTS) - {"scalar", "string"}:
        pick: Any = lambda _strategy, layout=layout: layout  # noqa: E731  (a fake draw)
        seen[layout] = _layout(pick, base, (layout,))
    assert seen["fortran"].flags.f_contiguous and not seen["fortran"].flags.c_contiguous
    assert not seen["strided"].flags.c_contiguous and np.array_equal(seen["strided"], base)
    assert seen["reversed"].strides[0] < 0 and np.array_equal(seen["reversed"], base)
    assert not seen["readonly"].flags.writeable
    assert isinstance(seen["torch"], torch.Tensor)
    assert seen["list"] == base.tolist()
    assert seen["none"] is None


def test_outcome_lets_only_value_and_type_errors_through() -> None:
    assert outcome("self-test", lambda: 3) == 3
    assert outcome("self-test", lambda: int("x")) is None
    with pytest.raises(ZeroDivisionError):
        outcome("self-test", lambda: 1 / 0)
    assert CASES.pop("self-test") == Counter({"ok": 1, "ValueError": 1})
