"""The generalisation benchmark: its shifts, which lie inside each built-in spec's training
ranges, and a seed per shift that adding another shift does not move (the docs' tables were
measured on datasets built with these seeds); its --workdir, which reuses a dataset or a model
only for the spec it was built from."""

import pytest

from antpoint.dataset import build_dataset, load_spec, scaled, with_seed
from bench_modules import bench_module


@pytest.fixture(scope="module")
def bench():
    yield from bench_module("bench_generalisation")


def test_every_shift_has_its_own_seed_and_the_first_thirteen_keep_theirs(bench):
    by_key = {s.key: s.seed_offset for s in bench.shifts()}
    assert len(set(by_key.values())) == len(by_key)
    first = ["seed", "snr30", "snr10", "snr0", "floor", "speed-30", "speed-20", "speed-10",
             "speed+10", "speed+20", "speed+30", "upper", "right"]  # fmt: skip
    assert [by_key[k] for k in first] == list(range(13))


def test_the_later_shifts_take_the_next_offsets(bench):
    by_key = {s.key: s.seed_offset for s in bench.shifts()}
    later = ["speed-25", "speed+25", "snr40", "floor-only"]
    assert [by_key[k] for k in later] == [13, 14, 15, 16]


def test_the_robust_spec_covers_its_speeds_to_25_percent_and_not_30(bench):
    robust = load_spec("paper-robust")
    inside = {s.key: s.inside(robust) for s in bench.shifts()}
    for key in ("speed-25", "speed-20", "speed-10", "speed+10", "speed+20", "speed+25"):
        assert inside[key], key
    for key in ("speed-30", "speed+30", "upper", "right"):
        assert not inside[key], key
    assert inside["snr10"] and inside["snr0"] and inside["floor"] and inside["seed"]


def test_the_robust_spec_covers_records_cleaner_than_30_db(bench):
    robust = load_spec("paper-robust")
    inside = {s.key: s.inside(robust) for s in bench.shifts()}
    assert inside["snr40"] and inside["snr30"]
    assert not inside["floor-only"]  # no spec draws a record without relative noise


def test_the_floor_only_shift_drops_the_relative_noise_and_keeps_the_rest(bench):
    paper = load_spec("paper")
    shifted = next(s for s in bench.shifts() if s.key == "floor-only").make(paper)
    assert shifted.noise_snr_db is None and shifted.noise_floor_g == bench.FLOOR_G
    assert shifted.random == paper.random and shifted.subsets == paper.subsets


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


def _tiny(seed: int):
    return with_seed(scaled(load_spec("paper"), 0.0005), seed)


def test_a_dataset_in_the_workdir_is_reused_for_its_own_spec(bench, tmp_path):
    path = tmp_path / "train.h5"
    build_dataset(_tiny(1), path, threads=1)
    before = path.stat().st_mtime_ns
    assert bench.build_once(_tiny(1), path, threads=1) == path
    assert path.stat().st_mtime_ns == before  # not built again


def test_a_dataset_in_the_workdir_built_from_another_spec_is_refused(bench, tmp_path):
    path = tmp_path / "train.h5"
    build_dataset(_tiny(1), path, threads=1)
    with pytest.raises(SystemExit, match="built from a different spec"):
        bench.build_once(_tiny(2), path, threads=1)


def test_a_model_name_follows_its_training_spec(bench):
    paper, robust = load_spec("paper"), load_spec("paper-robust")
    assert bench.spec_digest(paper) == bench.spec_digest(load_spec("paper"))
    assert bench.spec_digest(paper) != bench.spec_digest(robust)
    assert bench.spec_digest(paper) != bench.spec_digest(scaled(paper, 0.5))


def test_each_draw_of_a_training_spec_has_a_seed_no_shift_or_other_draw_has(bench):
    shift_seeds = {bench.SHIFT_SEED + s.seed_offset for s in bench.shifts()}
    for name in ("paper", "paper-robust"):
        spec = load_spec(name)
        seeds = [bench.draw_seed(spec, d) for d in range(4)]
        assert seeds[0] == spec.seed and len(set(seeds)) == 4
        assert not shift_seeds & set(seeds)
        assert spec.seed + 7_000_000 not in seeds  # study_record_kind's records


def test_the_draws_are_built_once_each_and_pool_for_training(bench, tmp_path):
    from antpoint.ml.data import load_datasets

    spec = _tiny(3)
    paths = bench.training_draws(spec, "tiny", 1.0, 2, tmp_path, threads=1)
    assert [p.name for p in paths] == ["train_tiny_s1.h5", "train_tiny_s1_draw1.h5"]
    pooled = load_datasets(paths)
    assert pooled.attrs["seeds"] == [3, bench.draw_seed(spec, 1)]
    again = bench.training_draws(spec, "tiny", 1.0, 2, tmp_path, threads=1)
    assert again == paths and all(
        p.stat().st_mtime == q.stat().st_mtime for p, q in zip(paths, again)
    )
