"""A finished run's engine, backend and subscribers are freed as soon as nothing refers to them,
without waiting for Python's cyclic garbage collector: a campaign's worker makes hundreds of
runs, and buffers held by a reference cycle wait for a full collection (its peak memory grew
with every run)."""

import gc
import weakref

import pytest

from tests.rig.helpers import make_run, protocol_text

SHORT = """\
    - dwell: {frequency: 26 Hz, excitation: 5 mN, settle: 0.5 s, record: 1 s}
    """


def test_a_run_leaves_no_cycle_holding_its_engine_or_its_backend(tmp_path):
    runner, backend, _ = make_run(tmp_path, protocol_text(SHORT))
    runner.run()
    refs = {"engine": weakref.ref(runner), "backend": weakref.ref(backend),
            "stream": weakref.ref(runner.stream),
            "subscribers": [weakref.ref(s) for s in runner.stream.subscribers]}
    assert refs["subscribers"]
    gc.collect()
    gc.disable()
    try:
        del runner, backend
        alive = [k for k in ("engine", "backend", "stream") if refs[k]() is not None]
        alive += [type(r()).__name__ for r in refs["subscribers"] if r() is not None]
    finally:
        gc.enable()
    assert not alive, f"kept alive by reference cycles: {alive}"


def test_a_callback_of_a_freed_run_says_so():
    from rig.run.stream import Stream, weak_call

    stream = Stream()
    publish = weak_call(stream.publish)
    del stream
    with pytest.raises(ReferenceError, match=r"Stream\.publish: the run it belongs to has ended"):
        publish(None)
