"""The network's inputs (antpoint.ml.inputs.build_inputs): built block by block, they are the
very numbers of each window built on its own, in the documented layout."""

from __future__ import annotations

import numpy as np
import pytest

from antpoint.errors import ConfigError
from antpoint.ml.inputs import BLOCK_WINDOWS, InputSpec, build_inputs
from antpoint.signal.features import N_FEATURES, extract_features

CHANNELS = ("left_outer_x", "left_outer_y", "left_pedestal_y")


def _spec(kind: str = "features", log_rms: bool = False) -> InputSpec:
    return InputSpec(kind=kind, fs=10_000.0, window_samples=200, channels=CHANNELS,
                     log_rms=log_rms)  # fmt: skip


def _windows(n: int) -> np.ndarray:
    rng = np.random.default_rng(3)
    return (rng.standard_normal((n, 200, len(CHANNELS))) * rng.uniform(1e-3, 10, (n, 1, 1))).astype(
        np.float32
    )


@pytest.mark.parametrize("kind", ["features", "raw"])
@pytest.mark.parametrize("log_rms", [False, True])
def test_windows_over_several_blocks_are_the_numbers_of_each_window_alone(kind, log_rms):
    spec = _spec(kind, log_rms)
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
