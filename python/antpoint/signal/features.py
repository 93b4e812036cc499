"""The ten per-frame features the GRU sees: feature sets ``ap10-v1`` and ``ap10-v2``.

The paper (NOTES item 19) extracts ten time, frequency and time-frequency features from each
vibration record before the network, without listing them. This module fixes the choice as one
named, versioned set so that a dataset and a trained model can say which features they hold.
A signal is cut into overlapping frames (``frame_length``, ``hop``) and each frame gives ten
numbers, so the network receives a sequence of shape (n_frames, 10).

For a frame x_1..x_N (N = frame length), with mu = mean(x), sigma^2 = mean((x - mu)^2),
p = max |x_i|, m_abs = mean |x_i|, rms = sqrt(mean(x^2)):

Time domain (level and impulsiveness: impacts raise the peak and the tails before the RMS)

0. ``rms``             rms = sqrt(1/N sum x_i^2)
1. ``kurtosis``        1/N sum (x_i - mu)^4 / sigma^4          (3 for a Gaussian, 1.5 for a sine)
2. ``skewness``        1/N sum (x_i - mu)^3 / sigma^3
3. ``crest_factor``    p / rms
4. ``impulse_factor``  p / m_abs
5. ``shape_factor``    rms / m_abs                               (``ap10-v1``)
   ``dc_factor``       rms / sigma = sqrt(1 + mu^2 / sigma^2)       (``ap10-v2``, in its place)

   The shape factor is the impulse factor over the crest factor, (p / m_abs) / (p / rms), so it
   tells the network nothing the two do not. ``ap10-v2`` (``antpoint train --features``) puts in
   its slot the one thing no other feature keeps: the frame's mean. Every spectral and
   time-frequency feature removes it and the RMS mixes it with the variance, yet over a 5 ms
   frame it is the vibration below the first spectral bin (200 Hz: the unbalance, the rotor's
   slow modes, the ball pass), averaged over 50 samples, which lowers white noise by 17 dB. It
   lifts the wear model under noise (docs/learning.md, "The frame mean"). 1 for a frame of zero
   mean, a positive ratio like the crest and impulse factors.

Frequency domain, from the power spectrum P_k = |DFT(w (x - mu))_k|^2 at f_k = k fs / N,
k = 0..N/2, w a Hann window (a 50-sample frame leaks badly without one); the mean is removed
because over a frame it is the slow vibration, not a line of the frame's own spectrum (``rms``
and the DC factor keep it):

6. ``spectral_centroid``  c = sum f_k P_k / sum P_k                          (Hz)
7. ``spectral_spread``    sqrt(sum (f_k - c)^2 P_k / sum P_k)                (Hz)
   (chosen over the RMS frequency, which is sqrt(c^2 + spread^2) and so adds nothing)

Time-frequency, from a level-3 Haar wavelet-packet decomposition of x - mu (8 sub-bands of
width fs/16 each; the frame is zero-padded to a multiple of 8, which adds no energy). Haar,
because a 50-sample frame has room for no longer filter at three levels; the transform is
orthogonal, so the sub-band energies E_j sum to the frame's energy:

8. ``wp_high_band_ratio``  sum of E_j over the upper four sub-bands / sum E_j, i.e. the share
   of energy above fs/4. Bearing impacts ring the structure at its high resonances (what
   envelope analysis demodulates), so this share grows with a localized defect. For Haar it is
   exactly the energy of the level-1 detail coefficients.
9. ``wp_energy_entropy``   -sum q_j ln q_j / ln 8 with q_j = E_j / sum E_j, in [0, 1]: low when
   the energy sits in one sub-band (a clean tone), high when it spreads (noise, impacts).

Conventions for degenerate frames (no NaN ever comes out): a ratio whose denominator is zero is
0. So an all-zero frame gives ten zeros; a constant frame c != 0 gives rms |c|, crest, impulse
and shape factor 1, and 0 for the moments and the DC factor (no variance) and for every
spectral and time-frequency feature (nothing but the mean). A frame whose standard deviation
is below 1e-12 of its peak counts as constant, so floating-point residue of the mean is not
analysed. Non-finite input (NaN, Inf) raises :class:`antpoint.errors.ConfigError`.

Example
-------
>>> import numpy as np
>>> x = np.random.default_rng(0).normal(size=(4, 200))       # 4 signals of 200 samples
>>> extract_features(x, fs=10_000.0).shape                   # 7 frames of 50, hop 25
(4, 7, 10)
"""

from __future__ import annotations

import numpy as np

from antpoint.errors import ConfigError

#: The default set, the one every model trained before ``ap10-v2`` reads.
FEATURE_SET = "ap10-v1"
FEATURE_NAMES = (
    "rms",
    "kurtosis",
    "skewness",
    "crest_factor",
    "impulse_factor",
    "shape_factor",
    "spectral_centroid",
    "spectral_spread",
    "wp_high_band_ratio",
    "wp_energy_entropy",
)
#: Every set this antpoint computes, by name: ``ap10-v2`` differs in slot 5 alone.
FEATURE_SETS = {
    FEATURE_SET: FEATURE_NAMES,
    "ap10-v2": FEATURE_NAMES[:5] + ("dc_factor",) + FEATURE_NAMES[6:],
}
N_FEATURES = len(FEATURE_NAMES)
_SLOT5 = 5  # shape_factor (ap10-v1) or dc_factor (ap10-v2)

# 50 samples = 5 ms at 10 kHz: enough for stable moments and a 200 Hz-bin spectrum, short
# enough that a 20 ms record (200 samples) becomes a sequence of 7 frames at 50 % overlap.
DEFAULT_FRAME_LENGTH = 50
DEFAULT_HOP = 25

_WP_LEVEL = 3
_FLAT = 1e-12  # relative std below which a frame is constant


def n_frames(
    n_samples: int, frame_length: int = DEFAULT_FRAME_LENGTH, hop: int = DEFAULT_HOP
) -> int:
    """Number of frames :func:`frame_signals` cuts from ``n_samples`` samples."""
    _check_framing(n_samples, frame_length, hop)
    return 1 + (n_samples - frame_length) // hop


def _check_framing(n_samples: int, frame_length: int, hop: int) -> None:
    if frame_length < 2:
        raise ConfigError(f"frame_length: need at least 2 samples, got {frame_length}")
    if hop < 1:
        raise ConfigError(f"hop: need at least 1 sample, got {hop}")
    if n_samples < frame_length:
        raise ConfigError(
            f"signal of {n_samples} samples is shorter than one frame ({frame_length})"
        )


def frame_signals(
    x: np.ndarray, frame_length: int = DEFAULT_FRAME_LENGTH, hop: int = DEFAULT_HOP
) -> np.ndarray:
    """Cut the last axis into overlapping frames: (..., n) -> (..., n_frames, frame_length).

    Frames start at 0, hop, 2 hop, ...; a tail shorter than a frame is dropped. The result is a
    read-only view (no copy).
    """
    x = np.asarray(x)
    _check_framing(x.shape[-1], frame_length, hop)
    windows = np.lib.stride_tricks.sliding_window_view(x, frame_length, axis=-1)
    return windows[..., ::hop, :]


def _ratio(num: np.ndarray, den: np.ndarray) -> np.ndarray:
    """num / den, with 0 where den is 0 (the documented convention for undefined ratios)."""
    out = np.zeros(np.broadcast(num, den).shape)
    np.divide(num, den, out=out, where=den > 0)
    return out


def _haar_packet_energies(x: np.ndarray, level: int = _WP_LEVEL) -> np.ndarray:
    """Energies of the 2**level Haar wavelet-packet nodes of the last axis: (..., 2**level).

    Each level splits every node into (a + b)/sqrt2 and (a - b)/sqrt2 of neighbouring samples.
    Each level's split becomes the most significant bit of the node index, so bit 0 (odd
    nodes) marks the level-1 detail branch, the band fs/4..fs/2. Beyond that the node order is
    not the frequency order, which the energy features do not need.
    """
    block = 2**level
    pad = (-x.shape[-1]) % block
    if pad:
        x = np.concatenate([x, np.zeros(x.shape[:-1] + (pad,))], axis=-1)
    nodes = x[..., None, :]  # (..., n_nodes, n_coeffs)
    for _ in range(level):
        even, odd = nodes[..., 0::2], nodes[..., 1::2]
        nodes = np.concatenate([(even + odd), (even - odd)], axis=-2) / np.sqrt(2.0)
    return np.sum(nodes * nodes, axis=-1)


def check_finite(x: np.ndarray) -> None:
    """A ConfigError naming how many values are NaN or Inf, and the index of the first."""
    finite = np.isfinite(x)
    if not finite.all():
        first = tuple(int(i) for i in np.argwhere(~finite)[0])
        raise ConfigError(
            f"features: {int((~finite).sum())} NaN/Inf value(s) in the input, the first at "
            f"index {first}; clean or drop those signals first"
        )


def feature_names(feature_set: str = FEATURE_SET) -> tuple[str, ...]:
    """The names of a set's ten features, in order; a ConfigError for a set not computed here."""
    try:
        return FEATURE_SETS[feature_set]
    except KeyError:
        raise ConfigError(
            f"feature set {feature_set!r}: expected one of {', '.join(FEATURE_SETS)}"
        ) from None


def features_of_frames(frames: np.ndarray, fs: float, feature_set: str = FEATURE_SET) -> np.ndarray:
    """The ten features of each frame: (..., frame_length) -> (..., 10).

    Parameters
    ----------
    frames : array_like
        Frames on the last axis (any leading batch shape).
    fs : float
        Sample rate in Hz (scales the two spectral features).
    feature_set : str
        ``ap10-v1`` (the default) or ``ap10-v2`` (:data:`FEATURE_SETS`).
    """
    names = feature_names(feature_set)
    x = np.asarray(frames, dtype=float)
    if x.ndim < 1 or x.shape[-1] < 2:
        raise ConfigError(f"frames: need a last axis of at least 2 samples, got shape {x.shape}")
    if not (np.isfinite(fs) and fs > 0):
        raise ConfigError(f"fs: must be a positive sample rate in Hz, got {fs}")
    check_finite(x)
    n = x.shape[-1]
    out = np.empty(x.shape[:-1] + (N_FEATURES,))

    # Time domain.
    mu = x.mean(axis=-1, keepdims=True)
    c = x - mu
    peak = np.abs(x).max(axis=-1)
    var = np.mean(c * c, axis=-1)
    flat = var <= (_FLAT * peak) ** 2
    var = np.where(flat, 0.0, var)
    c = np.where(flat[..., None], 0.0, c)
    c2 = c * c
    rms = np.sqrt(np.mean(x * x, axis=-1))
    mabs = np.mean(np.abs(x), axis=-1)
    out[..., 0] = rms
    out[..., 1] = _ratio(np.mean(c2 * c2, axis=-1), var * var)
    out[..., 2] = _ratio(np.mean(c2 * c, axis=-1), var**1.5)
    out[..., 3] = _ratio(peak, rms)
    out[..., 4] = _ratio(peak, mabs)
    if names[_SLOT5] == "shape_factor":
        out[..., _SLOT5] = _ratio(rms, mabs)
    else:  # dc_factor
        out[..., _SLOT5] = _ratio(rms, np.sqrt(var))

    # Frequency domain.
    window = np.hanning(n + 2)[1:-1]  # Hann without its two zero end points: every sample counts
    power = np.abs(np.fft.rfft(c * window, axis=-1)) ** 2
    f = np.fft.rfftfreq(n, 1.0 / fs)
    total = power.sum(axis=-1)
    centroid = _ratio(power @ f, total)
    spread2 = _ratio(power @ (f * f), total) - centroid**2  # E[f^2] - E[f]^2
    out[..., 6] = centroid
    out[..., 7] = np.sqrt(np.clip(spread2, 0.0, None))

    # Time-frequency: Haar wavelet packet, level 3.
    energies = _haar_packet_energies(c)
    e_total = energies.sum(axis=-1)
    # Node j comes from the level-1 detail (upper half band) when j is odd: see the helper.
    e_high = energies[..., 1::2].sum(axis=-1)
    out[..., 8] = _ratio(e_high, e_total)
    q = _ratio(energies, e_total[..., None])
    plogq = np.where(q > 0, q * np.log(np.where(q > 0, q, 1.0)), 0.0)
    out[..., 9] = 0.0 - plogq.sum(axis=-1) / np.log(energies.shape[-1])  # 0.0 - : no -0.0
    return out


def extract_features(
    x: np.ndarray,
    fs: float,
    frame_length: int = DEFAULT_FRAME_LENGTH,
    hop: int = DEFAULT_HOP,
    feature_set: str = FEATURE_SET,
) -> np.ndarray:
    """Signals -> frames -> features: (..., n_samples) -> (..., n_frames, 10).

    Parameters
    ----------
    x : array_like
        One signal (n_samples,) or a batch (..., n_samples).
    fs : float
        Sample rate in Hz.
    frame_length, hop : int
        Frame length and step in samples (defaults 50 and 25).
    feature_set : str
        ``ap10-v1`` (the default) or ``ap10-v2``.

    Returns
    -------
    np.ndarray
        Features in the order of ``feature_names(feature_set)``.
    """
    x = np.asarray(x, dtype=float)
    # Checked here too so that the error gives the index in the signal, not in a frame.
    check_finite(x)
    return features_of_frames(frame_signals(x, frame_length, hop), fs, feature_set)
