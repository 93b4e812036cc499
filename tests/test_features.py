"""The ap10-v1 and ap10-v2 features: hand-computed values, edge cases, framing and batching."""

from __future__ import annotations

import math

import numpy as np
import pytest

from antpoint.errors import ConfigError
from antpoint.signal.features import (
    DEFAULT_FRAME_LENGTH,
    DEFAULT_HOP,
    FEATURE_NAMES,
    FEATURE_SET,
    FEATURE_SETS,
    N_FEATURES,
    extract_features,
    feature_names,
    features_of_frames,
    frame_signals,
    n_frames,
)

FS = 10_000.0
IDX = {name: i for i, name in enumerate(FEATURE_NAMES)}


def feat(x, name, fs=FS):
    return features_of_frames(np.asarray(x, dtype=float), fs)[..., IDX[name]]


def test_the_set_is_named_versioned_and_ten():
    assert FEATURE_SET == "ap10-v1"
    assert N_FEATURES == len(FEATURE_NAMES) == 10
    assert len(set(FEATURE_NAMES)) == 10


def test_the_two_sets_differ_in_the_fifth_feature_alone():
    assert list(FEATURE_SETS) == ["ap10-v1", "ap10-v2"]
    v1, v2 = feature_names("ap10-v1"), feature_names("ap10-v2")
    assert v1 == FEATURE_NAMES and len(v2) == len(set(v2)) == N_FEATURES
    assert [i for i in range(N_FEATURES) if v1[i] != v2[i]] == [IDX["shape_factor"]]
    assert v2[IDX["shape_factor"]] == "dc_factor"
    with pytest.raises(
        ConfigError, match="feature set 'ap10-v0': expected one of ap10-v1, ap10-v2"
    ):
        features_of_frames(np.ones(50), FS, "ap10-v0")


def test_the_shape_factor_is_the_impulse_over_the_crest_factor():
    """Why ap10-v2 drops it: (p / mean|x|) / (p / rms) is rms / mean|x|, so it adds nothing."""
    rng = np.random.default_rng(5)
    x = rng.standard_normal((200, 50)) * rng.uniform(0.01, 10, (200, 1)) + rng.normal(size=(200, 1))
    x[::7, 20] += 30.0  # impacts, where the three ratios move most
    f = features_of_frames(x, FS)
    np.testing.assert_allclose(
        f[:, IDX["shape_factor"]], f[:, IDX["impulse_factor"]] / f[:, IDX["crest_factor"]],
        rtol=1e-12,
    )  # fmt: skip


def test_dc_factor_of_an_offset_sine_by_hand():
    # c + A sin over whole periods: mean c, sigma A/sqrt2, rms sqrt(c^2 + A^2/2), so
    # rms / sigma = sqrt(1 + 2 c^2 / A^2); 1 without the offset.
    m, periods, a = 20, 10, 2.0
    sine = a * np.sin(2 * np.pi * np.arange(m * periods) / m)
    for c in (0.0, 1.5, -1.5, 4.0):
        v1 = features_of_frames(c + sine, FS)
        v2 = features_of_frames(c + sine, FS, "ap10-v2")
        slot = IDX["shape_factor"]
        assert v2[slot] == pytest.approx(math.sqrt(1 + 2 * c * c / (a * a)), rel=1e-12), c
        others = [i for i in range(N_FEATURES) if i != slot]
        np.testing.assert_array_equal(v2[others], v1[others])


def test_dc_factor_is_free_of_scale_and_sign_and_zero_without_variance():
    x = np.random.default_rng(6).normal(size=(20, 50)) + 0.7
    dc = features_of_frames(x, FS, "ap10-v2")[:, IDX["shape_factor"]]
    assert np.all(dc > 1.0)
    # A record in other units, or a sensor mounted the other way round, reads the same.
    for factor in (9.80665, 1e-3, -1.0):
        np.testing.assert_allclose(
            features_of_frames(factor * x, FS, "ap10-v2")[:, IDX["shape_factor"]], dc, rtol=1e-12
        )
    # The documented convention: no variance, a ratio over zero, 0.
    assert features_of_frames(np.full(50, 0.1), FS, "ap10-v2")[IDX["shape_factor"]] == 0.0
    assert np.all(features_of_frames(np.zeros((2, 50)), FS, "ap10-v2") == 0.0)


def test_extract_features_computes_the_set_asked_for():
    x = np.random.default_rng(7).normal(size=(2, 200)) + 0.5
    v2 = extract_features(x, FS, feature_set="ap10-v2")
    np.testing.assert_array_equal(
        v2, features_of_frames(frame_signals(x, DEFAULT_FRAME_LENGTH, DEFAULT_HOP), FS, "ap10-v2")
    )
    assert not np.array_equal(v2, extract_features(x, FS))


def test_sine_has_the_textbook_time_features():
    # 10 whole periods of A sin, M = 20 samples a period (M divisible by 4, so the peak A is
    # sampled): rms A/sqrt2, kurtosis 3/2, skew 0, crest sqrt2; the sampled mean |x| is
    # (1/M) sum_k |A sin(2 pi k/M)| = 2 A cot(pi/M) / M (-> 2A/pi as M grows).
    m, periods, a = 20, 10, 2.5
    x = a * np.sin(2 * np.pi * np.arange(m * periods) / m)
    mean_abs = 2 * a / (m * math.tan(math.pi / m))
    rms = a / math.sqrt(2)
    f = features_of_frames(x, FS)
    assert f[IDX["rms"]] == pytest.approx(rms, rel=1e-12)
    assert f[IDX["kurtosis"]] == pytest.approx(1.5, rel=1e-12)
    assert f[IDX["skewness"]] == pytest.approx(0.0, abs=1e-12)
    assert f[IDX["crest_factor"]] == pytest.approx(math.sqrt(2), rel=1e-12)
    assert f[IDX["impulse_factor"]] == pytest.approx(a / mean_abs, rel=1e-12)
    assert f[IDX["shape_factor"]] == pytest.approx(rms / mean_abs, rel=1e-12)


def test_sine_centroid_is_its_frequency():
    n = 200
    f0 = 10 * FS / n  # 500 Hz, on a bin
    x = np.sin(2 * np.pi * f0 * np.arange(n) / FS)
    assert feat(x, "spectral_centroid") == pytest.approx(f0, rel=1e-3)
    # Hann main lobe: the spread is about one bin, far below the frequency.
    assert feat(x, "spectral_spread") < FS / n


def test_two_tones_centroid_and_spread_by_hand():
    # Equal-power tones at f1, f2 (on bins, far apart): centroid (f1+f2)/2, spread |f2-f1|/2
    # up to the Hann main lobe's own width.
    n = 400
    f1, f2 = 20 * FS / n, 140 * FS / n
    t = np.arange(n) / FS
    x = np.sin(2 * np.pi * f1 * t) + np.sin(2 * np.pi * f2 * t)
    assert feat(x, "spectral_centroid") == pytest.approx((f1 + f2) / 2, rel=1e-3)
    assert feat(x, "spectral_spread") == pytest.approx((f2 - f1) / 2, rel=2e-3)


def test_single_spike_by_hand():
    # One sample A in N zeros: rms A/sqrt N, crest sqrt N, impulse N, shape sqrt N,
    # kurtosis ((N-1)^3 + 1) / (N (N-1)), skewness (N-2) / sqrt(N-1).
    n, a = 50, 3.0
    x = np.zeros(n)
    x[17] = a
    f = features_of_frames(x, FS)
    assert f[IDX["rms"]] == pytest.approx(a / math.sqrt(n))
    assert f[IDX["crest_factor"]] == pytest.approx(math.sqrt(n))
    assert f[IDX["impulse_factor"]] == pytest.approx(n)
    assert f[IDX["shape_factor"]] == pytest.approx(math.sqrt(n))
    assert f[IDX["kurtosis"]] == pytest.approx(((n - 1) ** 3 + 1) / (n * (n - 1)))
    assert f[IDX["skewness"]] == pytest.approx((n - 2) / math.sqrt(n - 1))
    # A spike is broadband: energy spreads over all packet bands, about half above fs/4.
    assert f[IDX["wp_energy_entropy"]] > 0.9
    assert 0.3 < f[IDX["wp_high_band_ratio"]] < 0.7
    assert np.all(np.isfinite(f))


def test_wavelet_packet_features_by_hand():
    # Alternating +1 -1 (Nyquist): all energy in the level-1 detail, in one level-3 node.
    x = np.tile([1.0, -1.0], 32)
    assert feat(x, "wp_high_band_ratio") == pytest.approx(1.0)
    assert feat(x, "wp_energy_entropy") == pytest.approx(0.0, abs=1e-12)
    # Pairs (+1 +1 -1 -1 ...): mean 0, all energy in the approximation band.
    y = np.tile([1.0, 1.0, -1.0, -1.0], 16)
    assert feat(y, "wp_high_band_ratio") == pytest.approx(0.0, abs=1e-12)
    # Impulses one every 8 samples equal in every node's share: entropy 1 (uniform).
    z = np.zeros(64)
    z[::8] = 1.0
    z_c = z - z.mean()
    # Energy per node computed here from the Walsh-Hadamard definition of the Haar packet.
    h = np.array([[1.0]])
    for _ in range(3):
        h = np.block([[h, h], [h, -h]]) / math.sqrt(2)
    e = np.sum((z_c.reshape(8, 8) @ h.T) ** 2, axis=0)
    q = e / e.sum()
    expected = -np.sum(q[q > 0] * np.log(q[q > 0])) / math.log(8)
    assert feat(z, "wp_energy_entropy") == pytest.approx(expected)


def test_zeros_give_all_zero_features():
    f = features_of_frames(np.zeros((3, 50)), FS)
    assert f.shape == (3, 10)
    assert np.all(f == 0.0)


def test_constant_signal_convention():
    f = features_of_frames(np.full(50, 0.1), FS)  # 0.1 is not exact in binary: residue test
    assert f[IDX["rms"]] == pytest.approx(0.1)
    for name in ("crest_factor", "impulse_factor", "shape_factor"):
        assert f[IDX[name]] == pytest.approx(1.0)
    for name in (
        "kurtosis",
        "skewness",
        "spectral_centroid",
        "spectral_spread",
        "wp_high_band_ratio",
        "wp_energy_entropy",
    ):
        assert f[IDX[name]] == 0.0, name


def test_gaussian_noise_has_gaussian_moments():
    x = np.random.default_rng(0).normal(size=200_000)
    f = features_of_frames(x, FS)
    assert f[IDX["kurtosis"]] == pytest.approx(3.0, abs=0.05)
    assert f[IDX["skewness"]] == pytest.approx(0.0, abs=0.02)
    assert f[IDX["impulse_factor"]] / f[IDX["crest_factor"]] == pytest.approx(
        f[IDX["shape_factor"]]
    )
    assert f[IDX["shape_factor"]] == pytest.approx(math.sqrt(math.pi / 2), rel=0.01)
    assert f[IDX["wp_high_band_ratio"]] == pytest.approx(0.5, abs=0.01)
    assert f[IDX["spectral_centroid"]] == pytest.approx(FS / 4, rel=0.02)


@pytest.mark.parametrize("bad", [np.nan, np.inf])
def test_non_finite_is_rejected(bad):
    x = np.zeros((2, 200))
    x[1, 40] = bad
    with pytest.raises(ConfigError, match=r"first at index \(1, 40\)"):
        extract_features(x, FS)  # located in the signal, not in its (overlapping) frames
    with pytest.raises(ConfigError, match="NaN/Inf"):
        features_of_frames(frame_signals(x), FS)


def test_framing():
    x = np.arange(200.0)
    frames = frame_signals(x, 50, 25)
    assert frames.shape == (7, 50) == (n_frames(200, 50, 25), 50)
    assert frames[3, 0] == 75 and frames[-1, -1] == 199
    assert frame_signals(np.zeros((4, 3, 130)), 50, 40).shape == (4, 3, 3, 50)
    with pytest.raises(ConfigError, match="shorter than one frame"):
        frame_signals(np.zeros(40), 50, 25)
    with pytest.raises(ConfigError, match="hop"):
        frame_signals(np.zeros(100), 50, 0)


def test_batch_equals_one_by_one():
    rng = np.random.default_rng(5)
    x = rng.normal(size=(3, 4, 200))
    batch = extract_features(x, FS)
    assert batch.shape == (3, 4, 7, 10)
    assert (DEFAULT_FRAME_LENGTH, DEFAULT_HOP) == (50, 25)
    for i in range(3):
        for j in range(4):
            for k in range(7):
                one = features_of_frames(x[i, j, 25 * k : 25 * k + 50], FS)
                np.testing.assert_allclose(batch[i, j, k], one, rtol=1e-12, atol=1e-12)


def test_odd_frame_length_keeps_energy_shares_consistent():
    x = np.random.default_rng(2).normal(size=(10, 51))
    f = features_of_frames(x, FS)
    assert np.all((0 <= f[:, 8]) & (f[:, 8] <= 1))
    assert np.all((0 <= f[:, 9]) & (f[:, 9] <= 1))


def test_scaling_and_fs():
    x = np.random.default_rng(1).normal(size=(5, 50))
    f1, f2 = features_of_frames(x, FS), features_of_frames(7.0 * x, 2 * FS)
    np.testing.assert_allclose(f2[:, 0], 7.0 * f1[:, 0])  # rms scales with amplitude
    np.testing.assert_allclose(f2[:, 1:6], f1[:, 1:6])  # shape ratios do not
    np.testing.assert_allclose(f2[:, 6:8], 2 * f1[:, 6:8])  # Hz scale with fs
    np.testing.assert_allclose(f2[:, 8:], f1[:, 8:])
