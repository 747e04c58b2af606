"""Helpers shared by the tests (fixtures are in conftest.py)."""

import numpy as np

_ZOO_KEYS = ("TimeLimit.truncated", "_TimeLimit.truncated")


def assert_same(a, b, path="") -> None:
    """Equal bit for bit: the same keys, dtypes and values, nested dicts of arrays included."""
    if isinstance(a, dict):
        # rl_zoo3 (imported by test_bench_zoo in the same xdist worker) replaces Gymnasium's TimeLimit by one that
        # adds info["TimeLimit.truncated"] (rl_zoo3/gym_patches.py); the vector env has no such key
        a, b = ({k: v for k, v in d.items() if k not in _ZOO_KEYS} for d in (a, b))
        assert isinstance(b, dict) and set(a) == set(b), (path, sorted(set(a) ^ set(b)))
        for key in a:
            assert_same(a[key], b[key], f"{path}/{key}")
    elif isinstance(a, tuple):  # reset's (obs, info), step's five
        assert isinstance(b, tuple) and len(a) == len(b), path
        for k, (x, y) in enumerate(zip(a, b)):
            assert_same(x, y, f"{path}[{k}]")
    else:
        a, b = np.asarray(a), np.asarray(b)
        assert a.dtype == b.dtype, (path, a.dtype, b.dtype)
        np.testing.assert_array_equal(a, b, err_msg=path, strict=True)


def default_sighup() -> None:
    """``preexec_fn`` of a child that a test stops with SIGHUP: SIGHUP at its default action. A test run
    under ``nohup`` has it ignored, the child would inherit that, and the code under test rightly keeps
    an ignored SIGHUP ignored."""
    import signal

    signal.signal(signal.SIGHUP, signal.SIG_DFL)
