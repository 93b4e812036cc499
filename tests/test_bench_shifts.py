"""The generalisation benchmark's shifts: which lie inside each built-in spec's training ranges,
and a seed per shift that adding another shift does not move (the docs' tables were measured
on datasets built with these seeds)."""

import importlib.util
import sys
from pathlib import Path

import pytest

from antpoint.dataset import load_spec

BENCH = Path(__file__).resolve().parents[1] / "benches" / "bench_generalisation.py"


@pytest.fixture(scope="module")
def bench():
    spec = importlib.util.spec_from_file_location("bench_generalisation", BENCH)
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module  # its dataclasses look their module up while it loads
    spec.loader.exec_module(module)
    yield module
    del sys.modules[spec.name]


def test_every_shift_has_its_own_seed_and_the_first_thirteen_keep_theirs(bench):
    by_key = {s.key: s.seed_offset for s in bench.shifts()}
    assert len(set(by_key.values())) == len(by_key)
    first = ["seed", "snr30", "snr10", "snr0", "floor", "speed-30", "speed-20", "speed-10",
             "speed+10", "speed+20", "speed+30", "upper", "right"]  # fmt: skip
    assert [by_key[k] for k in first] == list(range(13))


def test_the_robust_spec_covers_its_speeds_to_25_percent_and_not_30(bench):
    robust = load_spec("paper-robust")
    inside = {s.key: s.inside(robust) for s in bench.shifts()}
    for key in ("speed-25", "speed-20", "speed-10", "speed+10", "speed+20", "speed+25"):
        assert inside[key], key
    for key in ("speed-30", "speed+30", "upper", "right"):
        assert not inside[key], key
    assert inside["snr10"] and inside["snr0"] and inside["floor"] and inside["seed"]


def test_the_paper_spec_covers_only_its_own_operating_point(bench):
    paper = load_spec("paper")
    inside = [s.key for s in bench.shifts() if s.inside(paper)]
    assert inside == ["seed"]


def test_a_speed_shift_fixes_the_speed_and_changes_nothing_else(bench):
    paper = load_spec("paper")
    shift = next(s for s in bench.shifts() if s.key == "speed+25")
    shifted = shift.make(paper)
    assert shifted.random["operation.speed_rpm"] == (375.0, 375.0)
    assert {k: v for k, v in shifted.random.items() if k != "operation.speed_rpm"} == paper.random
    assert shifted.subsets == paper.subsets and shifted.seed == paper.seed
