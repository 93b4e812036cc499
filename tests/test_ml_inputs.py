"""The network's inputs (antpoint.ml.inputs.build_inputs): built block by block, they are the
very numbers of each window built on its own, in the documented layout."""

from __future__ import annotations

import numpy as np
import pytest

from antpoint.errors import ConfigError, ModelError
from antpoint.ml.inputs import BLOCK_WINDOWS, InputSpec, build_inputs
from antpoint.signal.features import N_FEATURES, extract_features, feature_names

CHANNELS = ("left_outer_x", "left_outer_y", "left_pedestal_y")


def _spec(kind: str = "features", log_rms: bool = False, feature_set: str = "ap10-v1") -> InputSpec:
    return InputSpec(kind=kind, fs=10_000.0, window_samples=200, channels=CHANNELS,
                     log_rms=log_rms, feature_set=feature_set)  # fmt: skip


def _windows(n: int) -> np.ndarray:
    rng = np.random.default_rng(3)
    # An offset per window and channel, so that the frame mean (ap10-v2) is not zero.
    x = rng.standard_normal((n, 200, len(CHANNELS))) + rng.uniform(-1, 1, (n, 1, len(CHANNELS)))
    return (x * rng.uniform(1e-3, 10, (n, 1, 1))).astype(np.float32)


@pytest.mark.parametrize(
    "kind, feature_set", [("features", "ap10-v1"), ("features", "ap10-v2"), ("raw", "ap10-v1")]
)
@pytest.mark.parametrize("log_rms", [False, True])
def test_windows_over_several_blocks_are_the_numbers_of_each_window_alone(
    kind, feature_set, log_rms
):
    spec = _spec(kind, log_rms, feature_set)
    x = _windows(2 * BLOCK_WINDOWS + 3)
    together = build_inputs(x, spec)
    assert together.shape == (x.shape[0], spec.n_frames, spec.n_inputs)
    assert together.dtype == np.float32
    for i in (0, BLOCK_WINDOWS - 1, BLOCK_WINDOWS, 2 * BLOCK_WINDOWS + 2):
        np.testing.assert_array_equal(together[i], build_inputs(x[i : i + 1], spec)[0])


def test_a_step_holds_each_channels_ten_features_in_channel_order():
    x = _windows(2)
    steps = build_inputs(x, _spec())
    for c in range(len(CHANNELS)):
        alone = extract_features(x[1, :, c].astype(float), fs=10_000.0)  # (frames, 10)
        np.testing.assert_allclose(
            steps[1, :, c * N_FEATURES : (c + 1) * N_FEATURES], alone, rtol=1e-6
        )


@pytest.mark.parametrize("feature_set", ["ap10-v1", "ap10-v2"])
def test_a_step_holds_the_models_feature_set(feature_set):
    x = _windows(2)
    steps = build_inputs(x, _spec(feature_set=feature_set))
    for c in range(len(CHANNELS)):
        alone = extract_features(x[0, :, c].astype(float), 10_000.0, feature_set=feature_set)
        np.testing.assert_allclose(
            steps[0, :, c * N_FEATURES : (c + 1) * N_FEATURES], alone, rtol=1e-6
        )


def test_ap10_v2_inputs_differ_from_ap10_v1_in_the_fifth_feature_alone():
    x = _windows(3)
    v1, v2 = build_inputs(x, _spec()), build_inputs(x, _spec(feature_set="ap10-v2"))
    slot = np.arange(len(CHANNELS)) * N_FEATURES + feature_names("ap10-v2").index("dc_factor")
    others = np.setdiff1d(np.arange(v1.shape[-1]), slot)
    np.testing.assert_array_equal(v2[..., others], v1[..., others])
    assert not np.allclose(v2[..., slot], v1[..., slot])


def test_the_feature_set_is_checked_when_made_and_when_read_from_a_checkpoint():
    with pytest.raises(
        ConfigError, match="feature set 'ap10-v9': expected one of ap10-v1, ap10-v2"
    ):
        _spec(feature_set="ap10-v9")
    stored = _spec(feature_set="ap10-v2").to_dict()
    assert InputSpec.from_dict(stored) == _spec(feature_set="ap10-v2")
    with pytest.raises(ModelError, match="trained on feature set 'ap10-v9'.*retrain"):
        InputSpec.from_dict({**stored, "feature_set": "ap10-v9"})


def test_log_rms_replaces_the_rms_by_its_logarithm_and_nothing_else():
    x = _windows(3)
    plain, logged = build_inputs(x, _spec()), build_inputs(x, _spec(log_rms=True))
    rms = np.arange(len(CHANNELS)) * N_FEATURES
    np.testing.assert_allclose(logged[..., rms], np.log10(plain[..., rms]), rtol=1e-6, atol=1e-6)
    others = np.setdiff1d(np.arange(plain.shape[-1]), rms)
    np.testing.assert_array_equal(logged[..., others], plain[..., others])


def test_a_nan_beyond_the_first_block_is_reported_at_its_index_in_the_batch():
    x = _windows(BLOCK_WINDOWS + 10)
    x[BLOCK_WINDOWS + 4, 17, 2] = np.nan
    # The index is in (window, channel, sample) order, the features' own layout.
    with pytest.raises(ConfigError, match=rf"first at index \({BLOCK_WINDOWS + 4}, 2, 17\)"):
        build_inputs(x, _spec())


def test_no_windows_give_an_empty_sequence_batch():
    spec = _spec()
    assert build_inputs(np.empty((0, 200, 3), np.float32), spec).shape == (
        0, spec.n_frames, spec.n_inputs,
    )  # fmt: skip
