"""A run holds BLAS to one thread (threadpoolctl), and gives the process its threads back at the
end: the controller's dot products are a few hundred samples, and split over threads at high
sample rates they waited on each other."""

from __future__ import annotations

import pytest
from threadpoolctl import threadpool_info

from rig.files.protocol import load_protocol
from rig.planning.plan import plan
from rig.run.records import InputBlock
from rig.session.assemble import run_protocol
from tests.rig.helpers import protocol_text


def _blas_threads() -> dict[str, int]:
    """Threads of each BLAS loaded, by its library file."""
    return {i["filepath"]: i["num_threads"] for i in threadpool_info() if i["user_api"] == "blas"}


def test_a_run_holds_blas_to_one_thread_and_gives_them_back(tmp_path):
    before = _blas_threads()
    assert before, "numpy's BLAS is not seen: the test could not tell"
    if set(before.values()) == {1}:
        pytest.skip("BLAS has one thread on this machine: a limit to one could not be seen")
    seen = []

    def spy(record):
        if isinstance(record, InputBlock) and not seen:
            seen.append(_blas_threads())

    path = tmp_path / "p.yaml"
    path.write_text(protocol_text(
        "- dwell: {frequency: 26 Hz, excitation: 1 mN, settle: 0.5 s, record: 1 s}\n"))
    result, _ = run_protocol(plan(load_protocol(path), predict=False), out=str(tmp_path / "r"),
                             subscribers=[spy])
    assert result.outcome == "completed", result.reason
    assert seen and set(seen[0].values()) == {1}, seen
    after = _blas_threads()  # (the run may load another BLAS, scipy's)
    assert {lib: after[lib] for lib in before} == before
