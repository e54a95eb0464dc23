"""The imitation comparison on :mod:`humanlike.parallel`: the same numbers on 1 and 2 workers."""

from __future__ import annotations

import json

from humanlike.nav.imitation.run import preset, run_comparison
from humanlike.parallel import Backend

_WHERE = ("timing", "wall_s", "load_average_start", "load_average_end")


def _numbers(x):
    """``x`` without the wall times, CPU times and load averages (they depend on the machine)."""
    if isinstance(x, dict):
        return {k: _numbers(v) for k, v in x.items() if k not in _WHERE}
    if isinstance(x, list):
        return [_numbers(v) for v in x]
    return x


def test_a_smoke_comparison_gives_the_same_results_on_one_and_two_local_workers(tmp_path):
    p = preset("smoke", iterations=2, steps_per_task=12, width=40, height=30)
    kw = {"algos": ("bc", "dagger"), "models": ("smil",), "baselines": ()}
    one = run_comparison(tmp_path / "one", p, backend=Backend("local", workers=1), **kw)
    two = run_comparison(tmp_path / "two", p, backend=Backend("local", workers=2), **kw)
    assert list(one["runs"]) == ["bc-smil", "dagger-smil"]
    assert _numbers(one) == _numbers(two)
    for run in one["runs"]:  # each run's own file: every episode and training loss
        a, b = (
            json.loads((tmp_path / d / run / "results.json").read_text()) for d in ("one", "two")
        )
        assert _numbers(a) == _numbers(b)
        assert a["collection"][-1]["epochs"] and a["episodes"]
    # DAgger's policy drove iteration 1: its data differ from BC's, so the check compares runs
    # that did different things
    fp = {k: v["totals"]["data_fingerprint"] for k, v in one["runs"].items()}
    assert fp["bc-smil"] != fp["dagger-smil"]
