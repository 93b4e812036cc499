"""The kind head's temperature for the experts' mixture (antpoint.ml.temperature): the one
that makes its probabilities calibrated, fitted by the log loss."""

from __future__ import annotations

import numpy as np
import pytest

from antpoint.ml.kinds import softmax
from antpoint.ml.temperature import MIN_WINDOWS, fit_temperature, log_loss, tempered


def _labelled(true_temperature: float, n: int = 20_000, seed: int = 0):
    """Logits of a head overconfident by ``true_temperature``: each window's kind is drawn from
    softmax(logits / true_temperature), so that temperature calibrates them exactly."""
    rng = np.random.default_rng(seed)
    logits = rng.normal(0.0, 3.0, size=(n, 4))
    p = softmax(logits / true_temperature)
    kinds = (rng.random(n)[:, None] > np.cumsum(p, axis=1)).sum(axis=1)
    return logits, kinds


@pytest.mark.parametrize("true_temperature", [0.7, 1.0, 1.4, 2.5])
def test_the_fit_recovers_the_temperature_that_calibrates_the_head(true_temperature):
    logits, kinds = _labelled(true_temperature)
    fit = fit_temperature(logits, kinds)
    assert fit is not None and fit.n == kinds.size
    assert fit.temperature == pytest.approx(true_temperature, rel=0.05)
    assert fit.log_loss_after <= fit.log_loss_before


def test_the_fitted_temperature_minimises_the_log_loss():
    logits, kinds = _labelled(1.6, seed=1)
    fit = fit_temperature(logits, kinds)
    assert fit is not None
    for t in (fit.temperature * 0.95, fit.temperature * 1.05):
        assert log_loss(logits, kinds, t) > fit.log_loss_after
    assert fit.log_loss_after == pytest.approx(log_loss(logits, kinds, fit.temperature))


def test_the_log_loss_is_the_mean_negative_log_probability_of_each_windows_kind():
    logits = np.log(np.array([[0.5, 0.25, 0.25, 1e-300], [0.1, 0.1, 0.1, 0.7]]))
    assert log_loss(logits, np.array([0, 3])) == pytest.approx(-(np.log(0.5) + np.log(0.7)) / 2)


def test_windows_of_an_ambiguous_kind_do_not_count():
    logits, kinds = _labelled(1.4, seed=2)
    noisy = kinds.copy()
    noisy[::3] = -1
    with_ambiguous = np.concatenate([logits, np.full((5000, 4), 0.0)])
    fit = fit_temperature(with_ambiguous, np.concatenate([noisy, np.full(5000, -1)]))
    alone = fit_temperature(logits[noisy >= 0], noisy[noisy >= 0])
    assert fit is not None and alone is not None
    assert fit.temperature == pytest.approx(alone.temperature, rel=1e-6)
    assert fit.n == int((noisy >= 0).sum())


@pytest.mark.parametrize(
    "kinds",
    [np.zeros(1000, dtype=int), np.full(1000, -1), np.arange(MIN_WINDOWS - 1) % 4],
    ids=["one-kind", "all-ambiguous", "too-few"],
)
def test_no_temperature_is_fitted_where_the_part_cannot_tell(kinds):
    logits = np.random.default_rng(3).normal(size=(kinds.size, 4))
    assert fit_temperature(logits, kinds) is None


def test_a_temperature_above_one_softens_the_probabilities_and_keeps_their_order():
    logits = np.array([[4.0, 1.0, 0.0, -2.0]])
    p1, p2 = tempered(logits, 1.0), tempered(logits, 2.0)
    np.testing.assert_allclose(p1, softmax(logits))
    np.testing.assert_allclose(p2, softmax(logits / 2))
    assert p2.max() < p1.max() and (np.argsort(p2) == np.argsort(p1)).all()
