"""The fault's kind and a spall's width: the rule, the heads, their checkpoint, evaluate and
predict (antpoint.ml.kinds)."""

from __future__ import annotations

import json

import numpy as np
import pytest

pytest.importorskip("torch")

from antpoint.errors import ModelError  # noqa: E402
from antpoint.ml.kinds import (  # noqa: E402
    AMBIGUOUS,
    KIND_HEAD,
    KINDS,
    WIDTH_HEAD,
    FaultHeads,
    KindRule,
    kind_labels,
)


def _labels(vis, depth):
    return {
        "fault_visibility_db": np.asarray(vis, dtype=float),
        "wear_depth_um": np.asarray(depth, dtype=float),
    }


def test_the_rule_follows_what_the_record_shows():
    rule = KindRule(
        spall_shows_db=0.0, spall_hidden_db=-30.0, wear_shows_um=2.8, wear_hidden_um=1.1
    )
    vis = [-200.0, -30.0, -10.0, 0.0, 45.0, np.nan]
    got = kind_labels("inner", _labels(vis, np.zeros(6)), rule)
    none, inner = KINDS.index("none"), KINDS.index("inner")
    assert got.tolist() == [none, none, AMBIGUOUS, inner, inner, AMBIGUOUS]
    assert kind_labels("outer", _labels([50.0], [0.0]), rule).tolist() == [KINDS.index("outer")]
    depth = [0.0, 1.1, 2.0, 2.8, 12.0, np.nan]
    got = kind_labels("wear", _labels(np.full(6, -200.0), depth), rule)
    wear = KINDS.index("wear")
    assert got.tolist() == [none, none, AMBIGUOUS, wear, wear, AMBIGUOUS]


def test_the_rule_refuses_reversed_bounds_and_files_without_the_labels():
    with pytest.raises(ModelError, match="reversed"):
        KindRule(spall_shows_db=-40.0, spall_hidden_db=-30.0)
    with pytest.raises(ModelError, match="rebuild"):
        kind_labels("inner", {"total_arcsec": np.zeros(3)})
    with pytest.raises(ModelError, match="subset kind"):
        kind_labels("ball", _labels([0.0], [0.0]))


def test_fault_heads_round_trip_through_the_header():
    heads = FaultHeads(KINDS, KindRule(wear_shows_um=3.0), 0.5, 8.0)
    header = heads.header()
    assert set(header) == {KIND_HEAD, WIDTH_HEAD}
    assert FaultHeads.from_header(json.loads(json.dumps(header))) == heads
    assert FaultHeads.from_header({"head": {"outputs": 1}}) is None
    w = np.array([0.5, 4.25, 8.0])
    assert np.allclose(heads.unscale_width(heads.scale_width(w)), w)


def test_a_model_learns_the_kind_and_the_width(kind_model):
    from antpoint.ml.evaluate import classification_metrics, classify

    model, _, data = kind_model
    assert model.net.head_names == ("head", KIND_HEAD, WIDTH_HEAD)
    top, per_subset = classification_metrics(classify(model, data))
    assert top["accuracy"] > 0.9, top
    assert all(r is not None and r > 0.8 for r in top["recall"].values()), top["recall"]
    assert np.sum(top["confusion_matrix"]["counts"]) == top["n"]
    assert per_subset["S1"]["defect_width_rmse_mm"] < 2.0  # the widths span 0.5-8 mm
    assert per_subset["S3"]["defect_width_rmse_mm"] is None
    assert "val_kind_ce" in model.history and "val_mse" in model.history


def test_the_checkpoint_gives_the_heads_as_torch_does(kind_model):
    from antpoint.ml.checkpoint import load_model, read_header
    from antpoint.ml.inputs import build_inputs

    model, path, data = kind_model
    loaded = load_model(path)
    assert loaded.fault_heads == model.fault_heads
    heads = read_header(path)["network"]["heads"]
    assert heads[KIND_HEAD]["classes"] == list(KINDS)
    assert heads[KIND_HEAD]["rule"] == KindRule().to_dict()
    assert heads[WIDTH_HEAD]["of"] == "defect_width_mm"
    sub = data.subsets["S1"]
    inputs = build_inputs(sub.signals[sub.test[:20]], model.spec)
    want, got = model.heads(inputs), loaded.heads(inputs)
    for name in (KIND_HEAD, WIDTH_HEAD, "head"):
        np.testing.assert_allclose(got[name], want[name], rtol=1e-5, atol=1e-5)


def test_a_checkpoint_whose_kind_head_does_not_fit_is_refused(kind_model, tmp_path):
    from antpoint.ml.checkpoint import load_model
    from ml_fixtures import rewrite_checkpoint

    _, path, _ = kind_model

    def drop_a_class(h):
        h["network"]["heads"][KIND_HEAD]["classes"] = ["none", "inner", "outer"]
        h["network"]["heads"][KIND_HEAD]["outputs"] = 3

    bad = rewrite_checkpoint(path, tmp_path / "bad.pt", header=drop_a_class)
    with pytest.raises(ModelError, match="kind head"):
        load_model(bad)

    def no_rule(h):
        del h["network"]["heads"][KIND_HEAD]["rule"]

    bad = rewrite_checkpoint(path, tmp_path / "bad2.pt", header=no_rule)
    with pytest.raises(ModelError, match="kind head is malformed"):
        load_model(bad)


def test_a_dataset_without_the_labels_trains_the_axis_error_alone(trained_model):
    from antpoint.ml.checkpoint import read_header

    model, path, _ = trained_model
    assert model.fault_heads is None
    assert list(read_header(path)["network"]["heads"]) == ["head"]


def run(capsys, *args):
    from antpoint.cli.app import main

    code = main([str(a) for a in args])
    out, err = capsys.readouterr()
    assert code == 0, err
    return out, err


def test_evaluate_and_predict_json_carry_the_fault(capsys, tmp_path, kind_model):
    from ml_fixtures import CHANNELS, FS

    _, path, data = kind_model
    out, _ = run(capsys, "evaluate", "--model", path, "--dataset", data.path, "--json",
                 "--no-baseline")  # fmt: skip
    out = json.loads(out)
    c = out["classification"]
    assert set(c["recall"]) == set(KINDS) and c["accuracy"] > 0.9
    assert len(c["confusion_matrix"]["counts"]) == len(KINDS)
    assert out["subsets"]["S1"]["classification"]["accuracy"] > 0.8
    assert "defect_width_rmse_mm" in out["subsets"]["S2"]["classification"]

    # A record of S1 whose spall shows, as a CSV with the model's channel names.
    sub = data.subsets["S1"]
    i = next(int(j) for j in sub.test if sub.all_labels["fault_visibility_db"][j] > 0)
    x = np.tile(sub.signals[i], (3, 1))
    t = np.arange(x.shape[0]) / FS
    csv = tmp_path / "rec.csv"
    np.savetxt(csv, np.column_stack([t, x]), delimiter=",", header="time," + ",".join(CHANNELS),
               comments="", fmt="%.17g")  # fmt: skip
    out, _ = run(capsys, "predict", "--model", path, csv, "--json")
    fault = json.loads(out)["fault"]
    assert fault["kind"] in KINDS and 0.0 < fault["probability"] <= 1.0
    assert set(fault["probabilities"]) == set(KINDS)
    if fault["kind"] in ("inner", "outer"):
        assert 0.0 < fault["defect_width_mm"] < 12.0


def test_evaluate_table_shows_the_confusion_matrix(capsys, kind_model):
    _, path, data = kind_model
    text, _ = run(capsys, "evaluate", "--model", path, "--dataset", data.path, "--no-baseline")
    assert "confusion matrix" in text and "recall" in text and "defect width RMSE" in text
